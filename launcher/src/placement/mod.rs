//! Where the fleet's processes run (`--cpus auto|all|LIST`).
//!
//! A lockstep tick is a chain of hand-offs (truth → vehicles → reports →
//! coordinator → setpoints → vehicles → commands → world): each hop wakes
//! the next process, whose work takes microseconds. Whether that chain
//! runs faster with every process on one core or spread over all of them
//! depends on the host, not on the fleet. On one 2-core VM an event round
//! trip between two processes was 6.5 µs on one core against 84 µs across
//! cores, and one core ran N = 5 at 1.5-1.8× the unpinned rate; on another
//! the same round trips were 2.5 and 8.8 µs, and one core ran N = 5 at
//! 0.79× unpinned. So `auto` measures before it chooses: for a lockstep
//! fleet of up to [`ONE_CORE_UP_TO`] vehicles it runs the empty-fleet
//! floor (the same hops with no work, [`crate::skeleton`]) on one core
//! and unpinned, one empty fleet moved between the two, a few hundred
//! ticks at a time, three times each in turn, and pins the fleet to one
//! core only when the median one-core floor is at least
//! [`ONE_CORE_MARGIN`] times faster (the fleet's own work, which one core
//! serialises, takes back part of the floor's gain: on the first VM the
//! fleet's gain was 0.92 of it). Larger fleets, whose vehicles' work
//! done side by side outweighs the wake-ups (one core ran N = 16 at 0.95×
//! and N = 32 at 0.71× even on the first VM), a realtime fleet (woken by
//! the clock, where pinning did not lower the latency) and the
//! one-process reference loop run where the system puts them. Runs that
//! follow within a few minutes reuse the measurement ([`reuse`]). The
//! summary's `placement` records the choice and what was measured;
//! `./launch.sh bench` measures every placement side by side, and
//! `--cpus` overrides the choice. The
//! launcher applies the choice to itself while the fleet runs; every
//! process it starts inherits it.

pub mod floor;
mod reuse;

pub use reuse::{reuse_age_s, DEFAULT_REUSE_S, REUSE_ENV};

use crate::options::UsageError;
use fleet_bus::process::TimeMode;
use fleet_common::rundir::PlacementProbe;

/// The largest lockstep fleet `auto` puts on one core.
pub const ONE_CORE_UP_TO: usize = 12;

/// How much faster the one-core floor must be for `auto` to pin.
pub const ONE_CORE_MARGIN: f64 = 1.1;

/// Ticks of each floor measurement `auto` makes (after the first, which
/// waits for the peers to connect).
const PROBE_TICKS: u64 = 300;

/// How many times `auto` measures each placement's floor (odd: the
/// median is one of the measurements).
const PROBE_PAIRS: usize = 3;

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

    /// The CPUs to pin every process to, or `None` for no pinning. `auto`
    /// is `None` here: where it measures ([`Cpus::measures`]),
    /// [`measure_auto`] decides when the run starts.
    pub fn resolve(&self) -> Option<Vec<usize>> {
        match self {
            Cpus::All | Cpus::Auto => None,
            Cpus::List(v) => Some(v.clone()),
        }
    }

    /// Whether `auto` measures the floor before it places this fleet: a
    /// lockstep fleet of up to [`ONE_CORE_UP_TO`] vehicles on a host with
    /// more than one CPU.
    pub fn measures(&self, mode: Option<TimeMode>, vehicles: usize) -> bool {
        *self == Cpus::Auto
            && mode == Some(TimeMode::Lockstep)
            && vehicles <= ONE_CORE_UP_TO
            && allowed_cpus().len() > 1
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

/// Whether a floor measured at `probe` says one core is the faster
/// placement for a lockstep fleet.
pub fn prefers_one_core(probe: &PlacementProbe) -> bool {
    probe.one_core_floor_ticks_per_s >= ONE_CORE_MARGIN * probe.unpinned_floor_ticks_per_s
}

/// `auto` for a lockstep fleet of `vehicles`: measures the empty-fleet
/// floor on the first allowed CPU and unpinned, [`PROBE_PAIRS`] times
/// each, alternated, on one empty fleet moved between the two, and keeps
/// the median of each, so that neither one noisy moment nor one lucky
/// one decides (with the best of two fresh floors each, a busy 2-core
/// host once pinned a fleet that then ran at half the unpinned rate).
/// Returns the placement to use with what was measured. A floor that
/// cannot be measured leaves the fleet unpinned. A measurement an earlier
/// run made for the same fleet size on the same CPUs in this boot, at most
/// `max_age_s` seconds ago, is used instead of measuring (see
/// [`reuse_age_s`]).
pub fn measure_auto(
    vehicles: usize,
    max_age_s: f64,
) -> (Option<Vec<usize>>, Option<PlacementProbe>) {
    let allowed = allowed_cpus();
    let Some(&first) = allowed.first() else {
        return (None, None);
    };
    let one = [first];
    let probe = match reuse::load(vehicles, &allowed, max_age_s) {
        Some(kept) => kept,
        None => {
            let Some(fresh) = measure_floors(vehicles, &one) else {
                return (None, None);
            };
            reuse::store(vehicles, &allowed, &fresh);
            fresh
        }
    };
    let cpus = prefers_one_core(&probe).then(|| one.to_vec());
    let when = probe
        .reused_after_s
        .map_or(String::new(), |age| format!(", measured {age:.0} s ago"));
    tracing::info!(
        "--cpus auto: empty-fleet floor {:.0} ticks/s on cpu {first}, {:.0} unpinned{when}: {}",
        probe.one_core_floor_ticks_per_s,
        probe.unpinned_floor_ticks_per_s,
        describe(cpus.as_deref())
    );
    (cpus, Some(probe))
}

/// The empty fleet's floor on `one` core and unpinned (see
/// [`measure_auto`]); `None`, with a warning, if it cannot be measured.
fn measure_floors(vehicles: usize, one: &[usize]) -> Option<PlacementProbe> {
    // One empty fleet, moved between the placements: starting its
    // processes costs several times the ticks measured.
    let placements: Vec<Option<&[usize]>> =
        (0..PROBE_PAIRS).flat_map(|_| [Some(one), None]).collect();
    let floors = match crate::placement::floor::run_phases(vehicles, PROBE_TICKS, &placements) {
        Ok(f) => f,
        Err(e) => {
            tracing::warn!(
                "--cpus auto: cannot measure the floor ({e}); leaving the fleet unpinned"
            );
            return None;
        }
    };
    let (mut pinned_floors, mut unpinned_floors): (Vec<f64>, Vec<f64>) = (
        floors.iter().step_by(2).copied().collect(),
        floors.iter().skip(1).step_by(2).copied().collect(),
    );
    Some(PlacementProbe {
        one_core_floor_ticks_per_s: fleet_common::stats::median(&mut pinned_floors),
        unpinned_floor_ticks_per_s: fleet_common::stats::median(&mut unpinned_floors),
        reused_after_s: None,
    })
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
    set_affinity_of(0, cpus)
}

/// Puts the thread `tid` (0: this one; a child's pid: its main thread) on
/// `cpus`.
pub fn set_affinity_of(tid: u32, cpus: &[usize]) -> std::io::Result<()> {
    // SAFETY: a zeroed cpu_set_t is the empty set; CPU_SET writes within it.
    let mut set: libc::cpu_set_t = unsafe { std::mem::zeroed() };
    for &c in cpus {
        unsafe { libc::CPU_SET(c, &mut set) };
    }
    let tid =
        libc::pid_t::try_from(tid).map_err(|_| std::io::Error::from_raw_os_error(libc::ESRCH))?;
    // SAFETY: sched_setaffinity reads the set of the size we give.
    let rc = unsafe { libc::sched_setaffinity(tid, std::mem::size_of::<libc::cpu_set_t>(), &set) };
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
    fn auto_measures_small_lockstep_fleets_only() {
        let lockstep = Some(TimeMode::Lockstep);
        let many = allowed_cpus().len() > 1;
        assert_eq!(Cpus::Auto.measures(lockstep, 5), many);
        assert_eq!(Cpus::Auto.resolve(), None);
        assert!(!Cpus::Auto.measures(lockstep, ONE_CORE_UP_TO + 1));
        assert!(!Cpus::Auto.measures(None, 5));
        assert!(!Cpus::Auto.measures(Some(TimeMode::Realtime { speed: 1.0 }), 5));
        assert!(!Cpus::All.measures(lockstep, 5));
        assert_eq!(Cpus::All.resolve(), None);
        assert_eq!(Cpus::List(vec![0]).resolve(), Some(vec![0]));
    }

    #[test]
    fn one_core_only_when_its_floor_is_clearly_faster() {
        let p = |one, unpinned| PlacementProbe {
            unpinned_floor_ticks_per_s: unpinned,
            one_core_floor_ticks_per_s: one,
            reused_after_s: None,
        };
        // The two hosts of the module docs.
        assert!(prefers_one_core(&p(9_916.0, 5_907.0)));
        assert!(!prefers_one_core(&p(8_380.0, 9_186.0)));
        // Within the margin the system's own placement is kept.
        assert!(!prefers_one_core(&p(10_500.0, 10_000.0)));
        assert!(prefers_one_core(&p(11_000.0, 10_000.0)));
        // The probe keeps the median of its three measurements: one noisy
        // measurement, high or low, does not move it.
        assert_eq!(
            fleet_common::stats::median(&mut [4_100.0, 9_900.0, 4_000.0]),
            4_100.0
        );
        assert_eq!(
            fleet_common::stats::median(&mut [2_600.0, 5_100.0, 5_000.0]),
            5_000.0
        );
    }

    #[test]
    fn with_cpus_restores_the_thread() {
        let before = allowed_cpus();
        let inside = with_cpus(Some(&before[..1]), allowed_cpus).unwrap();
        assert_eq!(inside, before[..1].to_vec());
        assert_eq!(allowed_cpus(), before);
    }
}
