//! The benchmark's runs: each a `survey` of the fleet binary in reference
//! mode, in its own folder, of which only the summary, the checkpoints and
//! the scenario are kept.

use super::{Terrain, CHART_FRACTION, CHART_MEAN_REL};
use fleet_common::rundir::{LevelChart, RunDir, SurveySummary};
use std::f64::consts::FRAC_PI_2;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

/// A finished run's arguments, beside its summary.
const ARGS_FILE: &str = "bench-args.txt";

/// The start is moved by up to this many metres from the scenario's, by
/// seed.
const START_JITTER_M: f64 = 200.0;

/// The lawnmower's lane spacing ladder: from a quarter of the region's
/// shorter side, each step √2 finer, at most this many steps.
const LADDER_STEPS: usize = 14;

/// A map's error figures (field units).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Maps {
    pub nn_rmse: Option<f64>,
    pub nn_steep: Option<f64>,
    pub c1_rmse: Option<f64>,
    pub c1_steep: Option<f64>,
    pub covered: f64,
}

impl Maps {
    fn of(s: &SurveySummary) -> Maps {
        let g = s.gradient_map.as_ref();
        Maps {
            nn_rmse: s.map_rmse,
            nn_steep: s.steep_rmse,
            c1_rmse: g.and_then(|g| g.map_rmse),
            c1_steep: g.and_then(|g| g.steep_rmse),
            covered: s.covered_fraction,
        }
    }
}

/// Whether a level's chart is good enough: mean distance ≤ r_P / 10 over
/// ≥ 95 % of the isobath's reachable length.
pub(crate) fn passes(l: &LevelChart) -> bool {
    l.mean_error_rel.is_some_and(|m| m <= CHART_MEAN_REL)
        && l.reachable_charted_fraction
            .is_some_and(|f| f >= CHART_FRACTION)
}

/// An isocline survey of one seed.
#[derive(Debug, Clone)]
pub(crate) struct Isocline {
    pub dir: PathBuf,
    /// The levels in visiting order, and whether each chart passes.
    pub levels: Vec<f64>,
    pub pass: Vec<bool>,
    /// The path (km, all vehicles) when each level was done.
    pub checkpoints: Vec<f64>,
    pub path_km: f64,
    pub region: [f64; 4],
    pub maps: Maps,
}

impl Isocline {
    /// The path to chart the first `k` levels, when they all pass.
    pub(crate) fn path_to(&self, k: usize) -> Option<f64> {
        (k >= 1 && self.pass.len() >= k && self.pass[..k].iter().all(|&p| p))
            .then(|| self.checkpoints.get(k - 1).copied())
            .flatten()
    }
}

/// A lawnmower run.
#[derive(Debug, Clone)]
pub(crate) struct Lawnmower {
    pub path_km: f64,
    pub spacing: f64,
    pub angle: f64,
    /// Per level, in the isocline survey's order: whether its chart passes.
    pub pass: Vec<bool>,
    pub maps: Maps,
}

impl Lawnmower {
    fn charts_first(&self, k: usize) -> bool {
        self.pass.len() >= k && self.pass[..k].iter().all(|&p| p)
    }
}

/// Starts the runs.
#[derive(Debug)]
pub(crate) struct Runner {
    exe: PathBuf,
    runs: PathBuf,
    /// The ladder's coarsest spacing (default: a quarter of the region's
    /// shorter side).
    ladder_from: Option<f64>,
}

impl Runner {
    pub(super) fn new(out: &Path, ladder_from: Option<f64>) -> Result<Runner, String> {
        let exe = std::env::current_exe().map_err(|e| format!("the fleet binary: {e}"))?;
        let runs = out.join("runs");
        std::fs::create_dir_all(&runs).map_err(|e| format!("{}: {e}", runs.display()))?;
        Ok(Runner {
            exe,
            runs,
            ladder_from,
        })
    }

    /// One `survey` run into `dir`; its summary's survey. A run already
    /// there with the same arguments (an interrupted benchmark started
    /// again with the same `--out`) is read, not run again.
    fn survey(&self, dir: &Path, args: &[String]) -> Result<SurveySummary, String> {
        let stamp = dir.join(ARGS_FILE);
        let wanted = args.join("\n");
        if std::fs::read_to_string(&stamp).is_ok_and(|a| a == wanted) {
            if let Ok(Some(s)) = RunDir::new(dir).read_summary().map(|s| s.survey) {
                return Ok(s);
            }
        }
        if fleet_bus::ipc::termination_requested() {
            return Err("interrupted".into());
        }
        let _ = std::fs::remove_dir_all(dir);
        let out = Command::new(&self.exe)
            .arg("survey")
            .args(args)
            .args(["--mode", "reference", "--quiet", "--out"])
            .arg(dir)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .output()
            .map_err(|e| format!("cannot start {}: {e}", self.exe.display()))?;
        // A run stopped by a signal or failed measured nothing: an error,
        // not a figure (and not kept for a resumed benchmark).
        let summary = RunDir::new(dir)
            .read_summary()
            .map_err(|e| e.to_string())
            .and_then(|s| match s.status.as_str() {
                "completed" | "degraded" | "no-contact" | "holding" => Ok(s),
                other => Err(format!(
                    "the run ended {other}: {}",
                    s.reason.clone().unwrap_or_default()
                )),
            });
        prune(dir);
        if summary.is_ok() {
            let _ = std::fs::write(&stamp, &wanted);
        }
        let s = summary.map_err(|e| {
            let err = String::from_utf8_lossy(&out.stderr);
            let last = err
                .lines()
                .rev()
                .find(|l| !l.trim().is_empty())
                .unwrap_or("");
            format!("{}: {} ({e}; {last})", dir.display(), out.status)
        })?;
        s.survey
            .ok_or_else(|| format!("{}: the summary has no survey", dir.display()))
    }

    fn common_args(t: &Terrain, seed: u64, start: [f64; 2]) -> Vec<String> {
        vec![
            "--scenario".into(),
            t.scenario.to_string_lossy().into_owned(),
            "--seed".into(),
            seed.to_string(),
            "--start".into(),
            format!("{},{}", start[0], start[1]),
        ]
    }

    /// The scenario's start centre; a scenario without one starts where
    /// the launcher's `--start auto` puts it (read back from a short run).
    pub(super) fn base_start(&self, t: &Terrain) -> Result<[f64; 2], String> {
        let text = std::fs::read_to_string(&t.scenario)
            .map_err(|e| format!("{}: {e}", t.scenario.display()))?;
        if let Some(c) = start_of(&text) {
            return Ok(c);
        }
        let dir = self.runs.join(t.name).join("auto-start");
        let args = vec![
            "--scenario".into(),
            t.scenario.to_string_lossy().into_owned(),
            "--start".into(),
            "auto".into(),
            "--budget-km".into(),
            "0.01".into(),
        ];
        self.survey(&dir, &args)?;
        let text = std::fs::read_to_string(dir.join(fleet_common::rundir::SCENARIO))
            .map_err(|e| format!("{}: {e}", dir.display()))?;
        start_of(&text).ok_or_else(|| format!("{}: no start centre", dir.display()))
    }

    pub(super) fn isocline(
        &self,
        t: &Terrain,
        seed: u64,
        start: [f64; 2],
    ) -> Result<Isocline, String> {
        let dir = self
            .runs
            .join(t.name)
            .join(format!("seed-{seed}"))
            .join("isoclines");
        let mut args = Self::common_args(t, seed, start);
        args.extend(["--pattern".into(), "isoclines".into()]);
        let s = self.survey(&dir, &args)?;
        let checkpoints = read_checkpoints(&dir)?;
        Ok(Isocline {
            levels: s.levels.iter().map(|l| l.level).collect(),
            pass: s.levels.iter().map(passes).collect(),
            checkpoints,
            path_km: s.path_km,
            region: s.region,
            maps: Maps::of(&s),
            dir,
        })
    }

    fn lawnmower(
        &self,
        t: &Terrain,
        seed: u64,
        start: [f64; 2],
        iso: &Isocline,
        name: &str,
        extra: &[String],
    ) -> Result<Lawnmower, String> {
        let dir = self
            .runs
            .join(t.name)
            .join(format!("seed-{seed}"))
            .join(name);
        let mut args = Self::common_args(t, seed, start);
        args.extend(["--pattern".into(), "lawnmower".into()]);
        // Lanes take as long as they take: the run ends when they are flown.
        args.extend(["--set".into(), "duration=1e7".into()]);
        args.extend(extra.iter().cloned());
        let s = self.survey(&dir, &args)?;
        let pass = iso
            .levels
            .iter()
            .map(|&lv| {
                s.levels
                    .iter()
                    .find(|l| (l.level - lv).abs() < 1e-9)
                    .is_some_and(passes)
            })
            .collect();
        Ok(Lawnmower {
            path_km: s.path_km,
            spacing: s.lane_spacing.unwrap_or(f64::NAN),
            angle: s.lane_angle.unwrap_or(0.0),
            pass,
            maps: Maps::of(&s),
        })
    }

    /// The cheapest lawnmower that charts the first 1, 2, 3 … levels, over
    /// a ladder of lane spacings from coarse to fine at lanes east-west
    /// and north-south; and how many runs the search took. East-west
    /// starts at the ladder's first step, north-south two steps coarser
    /// than where east-west first charted its first level; each climbs
    /// while its start still charts the first level, and descends from its
    /// start until a spacing charts them all.
    pub(super) fn cheapest_lawnmowers(
        &self,
        t: &Terrain,
        seed: u64,
        start: [f64; 2],
        iso: &Isocline,
    ) -> Result<(Vec<Option<Lawnmower>>, usize), String> {
        let n = iso.levels.len();
        let [x0, y0, x1, y1] = iso.region;
        let mut ladder = Ladder {
            runner: self,
            first: self.ladder_from.unwrap_or(0.25 * (x1 - x0).min(y1 - y0)),
            t,
            seed,
            start,
            iso,
            best: vec![None; n],
            runs: 0,
        };
        let east_west = ladder.climb_and_descend(0, 0.0)?;
        let from = east_west.map_or(0, |j| j.saturating_sub(2));
        ladder.climb_and_descend(from, FRAC_PI_2)?;
        Ok((ladder.best, ladder.runs))
    }

    /// The lawnmower whose lanes spend the isocline survey's path.
    pub(super) fn matched(
        &self,
        t: &Terrain,
        seed: u64,
        start: [f64; 2],
        iso: &Isocline,
    ) -> Result<Lawnmower, String> {
        let extra = [
            "--match-path".to_string(),
            iso.dir.to_string_lossy().into_owned(),
        ];
        self.lawnmower(t, seed, start, iso, "matched", &extra)
    }
}

/// Keeps a run's summary, checkpoints and scenario; the rest (millions of
/// rows of tracks, maps) goes.
fn prune(dir: &Path) {
    const KEEP: [&str; 4] = [
        fleet_common::rundir::SUMMARY,
        fleet_common::rundir::SCENARIO,
        "survey.csv",
        ARGS_FILE,
    ];
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name();
        if !KEEP.iter().any(|k| name == *k) {
            let p = e.path();
            let _ = if p.is_dir() {
                std::fs::remove_dir_all(&p)
            } else {
                std::fs::remove_file(&p)
            };
        }
    }
}

/// `survey.csv`'s path (km) at each checkpoint where a level was done.
fn read_checkpoints(dir: &Path) -> Result<Vec<f64>, String> {
    let path = dir.join("survey.csv");
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let col = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .ok_or_else(|| format!("{}: no column {name}", path.display()))
    };
    let (dist, done) = (col("distance_km")?, col("levels_done")?);
    let mut out = Vec::new();
    for line in lines {
        let c: Vec<&str> = line.split(',').collect();
        let (Some(d), Some(k)) = (
            c.get(dist).and_then(|v| v.parse::<f64>().ok()),
            c.get(done).and_then(|v| v.parse::<usize>().ok()),
        ) else {
            return Err(format!("{}: a bad row: {line}", path.display()));
        };
        if k > out.len() {
            out.push(d);
        }
    }
    Ok(out)
}

/// `[start] centre` of a scenario's text.
fn start_of(text: &str) -> Option<[f64; 2]> {
    // A document is a table: `toml::Value` parses a single value only.
    let v: toml::Table = text.parse().ok()?;
    let c = v.get("start")?.get("centre")?.as_array()?;
    Some([c.first()?.as_float()?, c.get(1)?.as_float()?])
}

/// The start of seed `seed`: `base` moved by up to [`START_JITTER_M`] in a
/// direction and distance drawn from the seed.
pub(crate) fn jittered(base: [f64; 2], seed: u64) -> [f64; 2] {
    let mut s = seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ 0x2545_f491_4f6c_dd1d;
    let mut next = || {
        s = s.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = s;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    };
    let (r, a) = (
        START_JITTER_M * next().sqrt(),
        std::f64::consts::TAU * next(),
    );
    [base[0] + r * a.cos(), base[1] + r * a.sin()]
}

/// One seed's lawnmower ladder: runs step `j` at an orientation and keeps
/// the cheapest run that charts the first k levels, for every k.
struct Ladder<'a> {
    runner: &'a Runner,
    /// The spacing of step 0.
    first: f64,
    t: &'a Terrain,
    seed: u64,
    start: [f64; 2],
    iso: &'a Isocline,
    best: Vec<Option<Lawnmower>>,
    runs: usize,
}

impl Ladder<'_> {
    /// From step `from` at `angle`: coarser while the first level is still
    /// charted, then finer until every level is; the first step that
    /// charted the first level.
    fn climb_and_descend(&mut self, from: usize, angle: f64) -> Result<Option<usize>, String> {
        let n = self.iso.levels.len();
        let lm = self.run(from as i32, angle)?;
        let mut first = lm.charts_first(1).then_some(from);
        if first.is_some() {
            for j in (-(LADDER_STEPS as i32)..from as i32).rev() {
                if !self.run(j, angle)?.charts_first(1) {
                    break;
                }
            }
        }
        if !lm.charts_first(n) {
            for j in from + 1..LADDER_STEPS {
                let lm = self.run(j as i32, angle)?;
                if first.is_none() && lm.charts_first(1) {
                    first = Some(j);
                }
                if lm.charts_first(n) {
                    break;
                }
            }
        }
        Ok(first)
    }

    /// Step `j` of the ladder: the first spacing `j` steps of √2 finer
    /// (coarser for a negative `j`).
    fn run(&mut self, j: i32, angle: f64) -> Result<Lawnmower, String> {
        let spacing = self.first / 2f64.powf(f64::from(j) / 2.0);
        let extra = [
            "--lane-spacing".to_string(),
            format!("{spacing}"),
            "--set".into(),
            format!("survey.lane_angle={angle}"),
        ];
        let name = format!("lawnmower-{j}-{}", if angle == 0.0 { "ew" } else { "ns" });
        let lm = self
            .runner
            .lawnmower(self.t, self.seed, self.start, self.iso, &name, &extra)?;
        self.runs += 1;
        for (k, slot) in self.best.iter_mut().enumerate() {
            if lm.charts_first(k + 1) && slot.as_ref().is_none_or(|b| lm.path_km < b.path_km) {
                *slot = Some(lm.clone());
            }
        }
        Ok(lm)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_start_centre_is_read_from_a_scenario_document() {
        let text = "name = \"x\"\nseed = 1\n\n[start]\ncentre = [-49.5, 2188.25]\nspread = 200.0\n";
        assert_eq!(start_of(text), Some([-49.5, 2188.25]));
        assert_eq!(start_of("name = \"x\"\n[start]\nspread = 200.0\n"), None);
        assert_eq!(start_of("not toml ["), None);
    }

    #[test]
    fn starts_move_by_at_most_the_jitter_and_differ_by_seed() {
        let base = [100.0, 7600.0];
        let starts: Vec<[f64; 2]> = (1..=20).map(|s| jittered(base, s)).collect();
        for s in &starts {
            let d = (s[0] - base[0]).hypot(s[1] - base[1]);
            assert!(d <= START_JITTER_M, "{d}");
        }
        assert_eq!(jittered(base, 3), starts[2]);
        assert!(starts.windows(2).all(|w| w[0] != w[1]));
    }

    #[test]
    fn checkpoints_are_the_path_where_each_level_was_done() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(
            dir.path().join("survey.csv"),
            "checkpoint,t_s,distance_km,levels_done,readings\n0,10,5.5,1,100\n1,20,7.0,1,200\n2,30,9.25,2,300\n",
        )
        .unwrap();
        assert_eq!(read_checkpoints(dir.path()).unwrap(), vec![5.5, 9.25]);
    }
}
