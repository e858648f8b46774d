//! `--cpus auto`'s measurement, kept for the runs that follow it.
//!
//! The probe costs about half a second before every small lockstep run,
//! which is a third of a default run's tick loop and adds up over a test
//! suite or a script of runs. A measurement is therefore kept, one file
//! per fleet size and set of allowed CPUs, and a later run in the same
//! boot reuses it while it is younger than [`DEFAULT_REUSE_S`] seconds
//! (`FLEET_PROBE_REUSE_S` sets another age; `0` measures every time).
//! The summary says when a probe was reused and how old it was
//! (`placement.probe.reused_after_s`).
//!
//! The files live in `$XDG_RUNTIME_DIR/isocline-fleet`, or failing that
//! in `isocline-fleet-<uid>` under the system's temporary directory,
//! created for this user alone (mode 0700). A directory that is not this
//! user's, a file that does not parse, a boot that is not the one that
//! measured or a clock that went backwards means no reuse: the run
//! measures afresh and replaces the file (written beside it and renamed,
//! so a run never reads half a file).

use fleet_common::rundir::PlacementProbe;
use std::os::unix::fs::{DirBuilderExt, MetadataExt};
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

/// How long (seconds) a measurement is reused unless
/// `FLEET_PROBE_REUSE_S` says otherwise.
pub const DEFAULT_REUSE_S: f64 = 300.0;

/// The environment variable that sets the reuse age, in seconds.
pub const REUSE_ENV: &str = "FLEET_PROBE_REUSE_S";

/// First line of a kept measurement (its format's version).
const MAGIC: &str = "isocline-fleet placement probe 1";

/// The reuse age asked for: `FLEET_PROBE_REUSE_S` if it is a finite,
/// non-negative number of seconds, else [`DEFAULT_REUSE_S`] (with a
/// warning when it is set but not such a number).
pub fn reuse_age_s() -> f64 {
    match std::env::var(REUSE_ENV) {
        Err(_) => DEFAULT_REUSE_S,
        Ok(v) => match v.trim().parse::<f64>() {
            Ok(s) if s.is_finite() && s >= 0.0 => s,
            _ => {
                tracing::warn!(
                    "{REUSE_ENV}={v:?} is not a number of seconds; using {DEFAULT_REUSE_S}"
                );
                DEFAULT_REUSE_S
            }
        },
    }
}

/// Where the measurements are kept, created if need be; `None` if there
/// is no such directory this user owns alone.
fn dir() -> Option<PathBuf> {
    // SAFETY: geteuid has no preconditions and cannot fail.
    let uid = unsafe { libc::geteuid() };
    let dir = match std::env::var_os("XDG_RUNTIME_DIR").map(PathBuf::from) {
        Some(run) if run.is_absolute() && run.is_dir() => run.join("isocline-fleet"),
        _ => std::env::temp_dir().join(format!("isocline-fleet-{uid}")),
    };
    let _ = std::fs::DirBuilder::new().mode(0o700).create(&dir);
    let meta = std::fs::symlink_metadata(&dir).ok()?;
    (meta.is_dir() && meta.uid() == uid && meta.mode() & 0o077 == 0).then_some(dir)
}

/// The file of a fleet of `vehicles` on the allowed CPUs `cpus`.
fn file(dir: &Path, vehicles: usize, cpus: &[usize]) -> PathBuf {
    let list = super::list(cpus).replace(',', "_");
    dir.join(format!("probe-n{vehicles}-cpus{list}.txt"))
}

/// This boot's id (`None` where the system does not say).
fn boot_id() -> Option<String> {
    let id = std::fs::read_to_string("/proc/sys/kernel/random/boot_id").ok()?;
    let id = id.trim();
    (!id.is_empty()).then(|| id.to_string())
}

fn now_s() -> Option<f64> {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .ok()
        .map(|d| d.as_secs_f64())
}

/// A kept measurement's text.
fn render(boot: &str, at_s: f64, p: &PlacementProbe) -> String {
    format!(
        "{MAGIC}\nboot {boot}\nmeasured_at_s {at_s}\nunpinned_floor_ticks_per_s {}\none_core_floor_ticks_per_s {}\n",
        p.unpinned_floor_ticks_per_s, p.one_core_floor_ticks_per_s
    )
}

/// `(boot, measured_at_s, probe)` from a kept measurement's text; `None`
/// unless every line is there, in order, and every figure is finite and
/// positive.
fn parse(text: &str) -> Option<(String, f64, PlacementProbe)> {
    let mut lines = text.lines();
    if lines.next()? != MAGIC {
        return None;
    }
    let mut field = |key: &str| {
        let line = lines.next()?;
        let (k, v) = line.split_once(' ')?;
        (k == key).then(|| v.to_string())
    };
    let boot = field("boot")?;
    let num = |v: String| v.parse::<f64>().ok().filter(|x| x.is_finite() && *x > 0.0);
    let at_s = num(field("measured_at_s")?)?;
    let unpinned = num(field("unpinned_floor_ticks_per_s")?)?;
    let one_core = num(field("one_core_floor_ticks_per_s")?)?;
    if lines.next().is_some() {
        return None;
    }
    let probe = PlacementProbe {
        unpinned_floor_ticks_per_s: unpinned,
        one_core_floor_ticks_per_s: one_core,
        reused_after_s: None,
    };
    Some((boot, at_s, probe))
}

/// A measurement of a fleet of `vehicles` on `cpus` made in this boot
/// at most `max_age_s` ago, with `reused_after_s` set to its age.
pub(super) fn load(vehicles: usize, cpus: &[usize], max_age_s: f64) -> Option<PlacementProbe> {
    if max_age_s <= 0.0 {
        return None;
    }
    let text = std::fs::read_to_string(file(&dir()?, vehicles, cpus)).ok()?;
    let (boot, at_s, mut probe) = parse(&text)?;
    let age = now_s()? - at_s;
    if Some(boot) != boot_id() || !(0.0..=max_age_s).contains(&age) {
        return None;
    }
    probe.reused_after_s = Some(age);
    Some(probe)
}

/// Keeps `probe`, just measured for a fleet of `vehicles` on `cpus`, for
/// the runs that follow. Failing to keep it only costs them a probe.
pub(super) fn store(vehicles: usize, cpus: &[usize], probe: &PlacementProbe) {
    let (Some(dir), Some(boot), Some(at_s)) = (dir(), boot_id(), now_s()) else {
        return;
    };
    let path = file(&dir, vehicles, cpus);
    let tmp = path.with_extension(format!("tmp{}", std::process::id()));
    let written = std::fs::write(&tmp, render(&boot, at_s, probe))
        .and_then(|()| std::fs::rename(&tmp, &path));
    if let Err(e) = written {
        let _ = std::fs::remove_file(&tmp);
        tracing::debug!(
            "--cpus auto: cannot keep the probe in {}: {e}",
            dir.display()
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn probe() -> PlacementProbe {
        PlacementProbe {
            unpinned_floor_ticks_per_s: 5123.25,
            one_core_floor_ticks_per_s: 4000.5,
            reused_after_s: None,
        }
    }

    #[test]
    fn a_kept_measurement_reads_back_exactly() {
        let text = render("b00t", 1.5e9, &probe());
        assert_eq!(parse(&text), Some(("b00t".to_string(), 1.5e9, probe())));
    }

    #[test]
    fn damaged_or_hostile_files_are_not_used() {
        let good = render("b00t", 1.5e9, &probe());
        let bad = [
            String::new(),
            good.replace(MAGIC, "isocline-fleet placement probe 0"),
            good.replace("5123.25", "NaN"),
            good.replace("5123.25", "-1"),
            good.replace("5123.25", "inf"),
            good.replace("4000.5", "x"),
            good.replace("measured_at_s", "at"),
            good.lines().take(4).collect::<Vec<_>>().join("\n"),
            format!("{good}extra 1\n"),
            "\u{0}".repeat(64),
        ];
        for text in bad {
            assert_eq!(parse(&text), None, "{text:?}");
        }
    }

    #[test]
    fn stored_probes_are_reused_for_the_same_fleet_only_and_only_while_young() {
        // A fleet size no other test or run uses, so that parallel tests
        // do not share this file.
        let (n, cpus) = (10_000 + std::process::id() as usize % 1000, [0usize]);
        if dir().is_none() || boot_id().is_none() {
            eprintln!("no directory to keep probes in here; nothing to check");
            return;
        }
        store(n, &cpus, &probe());
        let back = load(n, &cpus, 60.0).expect("just stored");
        let age = back.reused_after_s.expect("an age");
        assert!((0.0..60.0).contains(&age), "{age}");
        assert_eq!(back.unpinned_floor_ticks_per_s, 5123.25);
        assert_eq!(back.one_core_floor_ticks_per_s, 4000.5);
        assert_eq!(load(n, &cpus, 0.0), None, "age 0 never reuses");
        assert_eq!(load(n + 1, &cpus, 60.0), None, "another fleet size");
        assert_eq!(load(n, &[0, 1], 60.0), None, "other CPUs");
        // Made a minute ago in this boot, too old for 30 s.
        let path = file(&dir().unwrap(), n, &cpus);
        let old = render(&boot_id().unwrap(), now_s().unwrap() - 60.0, &probe());
        std::fs::write(&path, old).unwrap();
        assert_eq!(load(n, &cpus, 30.0), None, "older than asked");
        assert!(load(n, &cpus, 120.0).is_some());
        // In another boot.
        std::fs::write(&path, render("another-boot", now_s().unwrap(), &probe())).unwrap();
        assert_eq!(load(n, &cpus, 120.0), None, "another boot");
        let _ = std::fs::remove_file(path);
    }
}
