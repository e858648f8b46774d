//! `launch.sh bench survey`: the paper's claim measured. On three
//! terrains (`hills` at AUV scale, the shipped Strait of Georgia grid, a
//! generated GeoTIFF bank), over seeds that change the sensor noise and
//! the start:
//! 1. the path an isocline survey needs to chart its first 1, 2 and 3
//!    levels to a mean error of r_P / 10 over ≥ 95 % of their reachable
//!    length, against the cheapest lawnmower that charts them as well
//!    (its lane spacing the coarsest of a √2 ladder that passes, at the
//!    better of two orientations);
//! 2. the number of levels past which the lawnmower is the cheaper way
//!    (the crossover);
//! 3. map RMSE (all cells and the steep half) at equal path, with the
//!    natural-neighbour map and with Sibson's C¹ map that also uses the
//!    formation's gradients;
//! 4. the speed of a day-long survey's map (10⁶ readings onto 10⁶ cells)
//!    and its peak memory.
//!
//! Every run is a `survey` of the fleet binary in reference mode, two at a
//! time; a run keeps only its `summary.json`, `survey.csv` and
//! `scenario.toml` (and its arguments: started again with the same
//! `--out`, the benchmark reads the runs it finished instead of running
//! them again). Figures are printed as they come and written to
//! `OUT/report.md` with SVG figures beside it after each terrain
//! (docs/survey.md).

mod bank;
mod figures;
mod map_speed;
mod runs;

use figures::Results;
use runs::{Isocline, Lawnmower, Runner};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// A chart is good enough at this mean distance to the true isobath, as a
/// fraction of the formation radius, over this fraction of its length.
pub const CHART_MEAN_REL: f64 = 0.1;
pub const CHART_FRACTION: f64 = 0.95;

/// The benchmark's options.
#[derive(Debug, Clone)]
pub struct SurveyBench {
    /// Seeds a terrain.
    pub seeds: usize,
    /// Terrains by name (`hills`, `strait-of-georgia`, `bank`); empty = all.
    pub terrains: Vec<String>,
    /// Where runs and the report go.
    pub out: PathBuf,
    /// The project root (the scenarios).
    pub root: PathBuf,
    /// Runs at once.
    pub jobs: usize,
    /// Skip the map-speed measurement.
    pub skip_map_speed: bool,
    /// The lawnmower ladder's first lane spacing (default: a quarter of
    /// the region's shorter side; the search climbs from it while it
    /// passes, so this only saves runs).
    pub ladder_from: Option<f64>,
}

/// One terrain of the comparison.
#[derive(Debug, Clone)]
pub(crate) struct Terrain {
    pub name: &'static str,
    /// The scenario file the runs start from.
    pub scenario: PathBuf,
}

/// What one seed of one terrain gave.
#[derive(Debug, Clone)]
pub(crate) struct SeedResult {
    pub seed: u64,
    pub isocline: Isocline,
    /// The cheapest passing lawnmower for 1, 2, 3 levels (path km, spacing,
    /// angle), when one in the ladder passed.
    pub cheapest: Vec<Option<Lawnmower>>,
    /// The lawnmower with the isocline survey's path.
    pub matched: Option<Lawnmower>,
    /// Lawnmower runs the search took.
    pub searched: usize,
}

/// Runs the benchmark; the report's path.
pub fn run(b: &SurveyBench) -> Result<PathBuf, String> {
    std::fs::create_dir_all(&b.out).map_err(|e| format!("{}: {e}", b.out.display()))?;
    if !b.skip_map_speed {
        // First, while the process is small: the peak memory is the map's.
        map_speed::measure();
    }
    let terrains = terrains(b)?;
    let runner = Runner::new(&b.out, b.ladder_from)?;
    let mut results = Results::default();
    let mut report = b.out.join("report.md");
    for t in &terrains {
        let per_seed = run_terrain(b, &runner, t)?;
        results.push(t.name, per_seed);
        results.print_terrain(t.name);
        // After each terrain, so that a long campaign stopped later keeps
        // what it measured.
        report = results.write(&b.out, b.seeds)?;
    }
    println!("report: {}", report.display());
    Ok(report)
}

fn terrains(b: &SurveyBench) -> Result<Vec<Terrain>, String> {
    let all = [
        ("hills", b.root.join("scenarios/survey-auv-hills.toml")),
        ("bank", bank::write(&b.out, &b.root)?),
        (
            "strait-of-georgia",
            b.root.join("scenarios/survey-auv-strait-of-georgia.toml"),
        ),
    ];
    for name in &b.terrains {
        if !all.iter().any(|(n, _)| n == name) {
            return Err(format!(
                "unknown terrain {name:?}: choose among hills, bank, strait-of-georgia"
            ));
        }
    }
    Ok(all
        .into_iter()
        .filter(|(n, _)| b.terrains.is_empty() || b.terrains.iter().any(|t| t == n))
        .map(|(name, scenario)| Terrain { name, scenario })
        .collect())
}

/// Every seed of one terrain, `jobs` seeds at a time.
fn run_terrain(b: &SurveyBench, runner: &Runner, t: &Terrain) -> Result<Vec<SeedResult>, String> {
    let base = runner.base_start(t)?;
    let next = AtomicUsize::new(0);
    let out: Mutex<Vec<SeedResult>> = Mutex::new(Vec::new());
    let failed: Mutex<Vec<String>> = Mutex::new(Vec::new());
    std::thread::scope(|s| {
        for _ in 0..b.jobs.max(1) {
            s.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                if i >= b.seeds || fleet_bus::ipc::termination_requested() {
                    break;
                }
                let seed = i as u64 + 1;
                match one_seed(runner, t, base, seed) {
                    Ok(r) => {
                        eprintln!("{}", seed_line(t.name, &r));
                        out.lock().unwrap().push(r);
                    }
                    Err(e) => {
                        eprintln!("{} seed {seed}: {e}", t.name);
                        failed.lock().unwrap().push(format!("seed {seed}: {e}"));
                    }
                }
            });
        }
    });
    if fleet_bus::ipc::termination_requested() {
        return Err("interrupted".into());
    }
    let mut v = out.into_inner().unwrap();
    v.sort_by_key(|r| r.seed);
    let failed = failed.into_inner().unwrap();
    if !failed.is_empty() {
        eprintln!(
            "{}: {} seed(s) failed: {}",
            t.name,
            failed.len(),
            failed.join("; ")
        );
    }
    Ok(v)
}

/// A seed's paths, as it ends: the isocline survey's to each level, the
/// cheapest lawnmower's for as many (with its spacing and orientation).
fn seed_line(terrain: &str, r: &SeedResult) -> String {
    let iso: Vec<String> = (1..=r.isocline.levels.len())
        .map(|k| {
            r.isocline
                .path_to(k)
                .map_or("-".into(), |p| format!("{p:.1}"))
        })
        .collect();
    let lawn: Vec<String> = r
        .cheapest
        .iter()
        .map(|c| {
            c.as_ref().map_or("-".into(), |l| {
                format!(
                    "{:.1} ({:.0} m, {:.0}°)",
                    l.path_km,
                    l.spacing,
                    l.angle.to_degrees()
                )
            })
        })
        .collect();
    format!(
        "{terrain} seed {}: isoclines {} km; lawnmower {} km; {} lawnmower runs",
        r.seed,
        iso.join(" / "),
        lawn.join(" / "),
        r.searched
    )
}

/// The isocline survey of one seed, the lawnmower ladder for it, and the
/// lawnmower on its path.
fn one_seed(runner: &Runner, t: &Terrain, base: [f64; 2], seed: u64) -> Result<SeedResult, String> {
    let start = runs::jittered(base, seed);
    let iso = runner.isocline(t, seed, start)?;
    let (cheapest, searched) = runner.cheapest_lawnmowers(t, seed, start, &iso)?;
    let matched = runner.matched(t, seed, start, &iso).ok();
    Ok(SeedResult {
        seed,
        isocline: iso,
        cheapest,
        matched,
        searched,
    })
}

/// The default output folder: `bench-survey-<unix seconds>` under the
/// project's `runs/`.
pub fn default_out(root: &Path) -> PathBuf {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    root.join("runs").join(format!("bench-survey-{secs}"))
}
