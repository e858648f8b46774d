//! Where the fleet's processes run (`--cpus auto|all|LIST`).
//!
//! A lockstep tick is a chain of hand-offs (truth → vehicles → reports →
//! coordinator → setpoints → vehicles → commands → world): each hop wakes
//! the next process, whose work takes microseconds. Waking a process on a
//! core that sleeps costs far more than switching on a core that is awake
//! (on a 2-core VM an event round trip between two processes is about
//! 6.5 µs on one core against 84 µs across cores), so the serial chain runs
//! fastest with the whole fleet on one core, as long as the vehicles'
//! share of a tick is small. With many vehicles their work, done side by
//! side, outweighs the wake-ups: on a 2-core VM one core ran N = 5 at
//! 1.76× the unpinned rate and N = 12 at 1.13×, while N = 16 was 0.95× and
//! N = 32 0.71×. `auto` therefore puts a lockstep fleet of up to
//! [`ONE_CORE_UP_TO`] vehicles on one core, and leaves larger ones, a
//! realtime fleet (woken by the clock, where pinning did not lower the
//! latency) and the one-process reference loop where the system puts them.
//! `./launch.sh bench` measures every placement side by side, so a user
//! can check the choice on their own machine and pass `--cpus` instead.
//! The launcher applies the choice to itself while the fleet runs; every
//! process it starts inherits it.

use crate::cli::UsageError;
use fleet_common::process::TimeMode;

/// The largest lockstep fleet `auto` puts on one core.
pub const ONE_CORE_UP_TO: usize = 12;

/// What `--cpus` asked for.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Cpus {
    /// The fastest placement for the time mode (see the module docs).
    Auto,
    /// Wherever the system schedules them (no pinning).
    All,
    /// These CPUs (their numbers as the system counts them).
    List(Vec<usize>),
}

impl Cpus {
    /// `auto`, `all`, or a list like `0`, `0,2` or `0-3,6`.
    pub fn parse(spec: &str) -> Result<Cpus, UsageError> {
        let bad = |why: String| UsageError(format!("--cpus {spec}: {why}"));
        match spec.trim() {
            "auto" => return Ok(Cpus::Auto),
            "all" => return Ok(Cpus::All),
            "" => {
                return Err(bad(
                    "expected auto, all or a list of CPUs such as 0,2-3".into()
                ))
            }
            _ => {}
        }
        let num = |s: &str| {
            s.trim()
                .parse::<usize>()
                .map_err(|_| bad(format!("`{s}` is not a CPU number")))
        };
        let mut cpus = Vec::new();
        for part in spec.split(',') {
            match part.split_once('-') {
                Some((a, b)) => {
                    let (a, b) = (num(a)?, num(b)?);
                    if a > b {
                        return Err(bad(format!("the range {a}-{b} is backwards")));
                    }
                    cpus.extend(a..=b);
                }
                None => cpus.push(num(part)?),
            }
        }
        cpus.sort_unstable();
        cpus.dedup();
        let allowed = allowed_cpus();
        if let Some(c) = cpus.iter().find(|c| !allowed.contains(c)) {
            return Err(bad(format!(
                "CPU {c} is not available to this process (available: {})",
                list(&allowed)
            )));
        }
        Ok(Cpus::List(cpus))
    }

    /// The CPUs to pin a fleet of `vehicles` to in `mode` (`None`:
    /// reference), or `None` for no pinning.
    pub fn resolve(&self, mode: Option<TimeMode>, vehicles: usize) -> Option<Vec<usize>> {
        match self {
            Cpus::All => None,
            Cpus::List(v) => Some(v.clone()),
            Cpus::Auto => match mode {
                Some(TimeMode::Lockstep) if vehicles <= ONE_CORE_UP_TO => {
                    allowed_cpus().first().map(|c| vec![*c])
                }
                _ => None,
            },
        }
    }

    pub fn as_str(&self) -> String {
        match self {
            Cpus::Auto => "auto".into(),
            Cpus::All => "all".into(),
            Cpus::List(v) => list(v),
        }
    }
}

/// `0,2-3` for [0, 2, 3].
pub fn list(cpus: &[usize]) -> String {
    let mut out: Vec<String> = Vec::new();
    let mut i = 0;
    while i < cpus.len() {
        let mut j = i;
        while j + 1 < cpus.len() && cpus[j + 1] == cpus[j] + 1 {
            j += 1;
        }
        out.push(if i == j {
            cpus[i].to_string()
        } else {
            format!("{}-{}", cpus[i], cpus[j])
        });
        i = j + 1;
    }
    out.join(",")
}

/// The CPUs this thread may run on.
pub fn allowed_cpus() -> Vec<usize> {
    // SAFETY: sched_getaffinity fills the set we pass, of the size we give.
    let mut set: libc::cpu_set_t = unsafe { std::mem::zeroed() };
    let ok =
        unsafe { libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut set) };
    if ok != 0 {
        let n = std::thread::available_parallelism().map_or(1, |n| n.get());
        return (0..n).collect();
    }
    (0..libc::CPU_SETSIZE as usize)
        // SAFETY: CPU_ISSET reads the set within its size.
        .filter(|&c| unsafe { libc::CPU_ISSET(c, &set) })
        .collect()
}

fn set_affinity(cpus: &[usize]) -> std::io::Result<()> {
    // SAFETY: a zeroed cpu_set_t is the empty set; CPU_SET writes within it.
    let mut set: libc::cpu_set_t = unsafe { std::mem::zeroed() };
    for &c in cpus {
        unsafe { libc::CPU_SET(c, &mut set) };
    }
    // SAFETY: sched_setaffinity reads the set of the size we give.
    let rc = unsafe { libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) };
    if rc == 0 {
        Ok(())
    } else {
        Err(std::io::Error::last_os_error())
    }
}

/// Runs `f` with this thread (and so every process it starts) on `cpus`,
/// then puts the thread back where it was. `None` runs `f` as it is.
pub fn with_cpus<T>(cpus: Option<&[usize]>, f: impl FnOnce() -> T) -> std::io::Result<T> {
    let Some(cpus) = cpus else {
        return Ok(f());
    };
    let before = allowed_cpus();
    set_affinity(cpus)?;
    let out = f();
    if let Err(e) = set_affinity(&before) {
        tracing::warn!("cannot restore the launcher's CPUs: {e}");
    }
    Ok(out)
}

/// How a placement is named in `summary.json` and the bench:
/// `unpinned`, `cpu 0`, `cpus 0-1`.
pub fn describe(cpus: Option<&[usize]>) -> String {
    match cpus {
        None => "unpinned".into(),
        Some([c]) => format!("cpu {c}"),
        Some(v) => format!("cpus {}", list(v)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_lists_ranges_and_words() {
        assert_eq!(Cpus::parse("auto").unwrap(), Cpus::Auto);
        assert_eq!(Cpus::parse("all").unwrap(), Cpus::All);
        let first = allowed_cpus()[0];
        assert_eq!(
            Cpus::parse(&first.to_string()).unwrap(),
            Cpus::List(vec![first])
        );
        assert_eq!(list(&[0, 2, 3, 4, 7]), "0,2-4,7");
    }

    #[test]
    fn bad_lists_say_why() {
        for (spec, why) in [
            ("", "expected auto"),
            ("x", "`x` is not a CPU number"),
            ("3-1", "backwards"),
            ("100000", "not available"),
        ] {
            let e = Cpus::parse(spec).unwrap_err().0;
            assert!(e.contains(why), "{spec}: {e}");
            assert!(e.starts_with("--cpus"), "{e}");
        }
    }

    #[test]
    fn auto_pins_small_lockstep_fleets_to_one_core_only() {
        let lockstep = Some(TimeMode::Lockstep);
        let one = Cpus::Auto.resolve(lockstep, 5).unwrap();
        assert_eq!(one.len(), 1);
        assert_eq!(Cpus::Auto.resolve(lockstep, ONE_CORE_UP_TO + 1), None);
        assert_eq!(Cpus::Auto.resolve(None, 5), None);
        assert_eq!(
            Cpus::Auto.resolve(Some(TimeMode::Realtime { speed: 1.0 }), 5),
            None
        );
        assert_eq!(Cpus::All.resolve(lockstep, 5), None);
    }

    #[test]
    fn with_cpus_restores_the_thread() {
        let before = allowed_cpus();
        let inside = with_cpus(Some(&before[..1]), allowed_cpus).unwrap();
        assert_eq!(inside, before[..1].to_vec());
        assert_eq!(allowed_cpus(), before);
    }
}
