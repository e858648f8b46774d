//! `launch.sh sweep SPEC.toml`: a campaign of seeded runs over axes of
//! scenario keys (docs/campaigns.md). Every combination of axis values ×
//! every seed is one case, an exact scenario named by the FNV-1a hash of
//! its TOML. Cases run in the in-process reference loop on `--jobs` threads
//! (a shared work queue); each finished case is one directory
//! `cases/<hash>/` (moved into place whole, so a case is there or not), so
//! a sweep started again runs only the missing cases. `runs.csv`,
//! `summary.csv` and `report.md` are computed from the case directories.
//! `--shard K/M` runs every M-th case from the K-th; `sweep merge` joins
//! the slices' case directories and computes the same outputs.

mod cases;
mod merge;
mod outputs;
mod plots;
pub mod spec;
#[cfg(test)]
mod tests;

pub use cases::{read_case, run_one, CaseResult};
use cases::{run_cases, Fleets, JobCpus};
use merge::merge;
use outputs::write_outputs;
pub(crate) use outputs::SettingRow;
pub use outputs::{csv_field, metric_columns, status_class};

use clap::{Args, Subcommand};
use fleet_common::control::Phase;
use fleet_common::rundir::{Metrics, Placement, RunDir, Summary};
use fleet_common::scenario::Scenario;
use fleet_launcher::placement::Cpus;
use fleet_sim::{run_reference_to, Record};
use fleet_world::metrics::TrueIsocline;
use fleet_world::Terrain;
use spec::{label, Case, SpecError, Sweep};
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Options of `launch.sh sweep`.
#[derive(Args, Debug, Clone, Default)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct SweepArgs {
    #[command(subcommand)]
    pub command: Option<SweepSub>,
    /// The sweep's specification (docs/campaigns.md).
    #[arg(value_name = "SPEC.toml", required = true)]
    pub spec: Option<PathBuf>,
    /// Output directory (default runs/sweep-<name>); a directory holding
    /// the same sweep is resumed: only its missing cases run.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Cases run at once (default: the number of cores).
    #[arg(long, value_name = "N")]
    pub jobs: Option<usize>,
    /// What each run leaves on disk: `summary` (summary.json and
    /// scenario.toml; no per-tick rows are even formatted), `csv` (also
    /// vehicles.csv, formation.csv, metrics.json) or `all` (also the plots).
    #[arg(long, value_enum, default_value_t = Keep::Summary)]
    pub keep: Keep,
    /// Run only the K-th of M slices (cases K, K+M, K+2M, ...; 1 ≤ K ≤ M).
    #[arg(long, value_name = "K/M")]
    pub shard: Option<String>,
    /// reference (in-process, the default) | lockstep (every case a real
    /// fleet of processes over IPC, each with its own fleet name).
    #[arg(long, value_enum, default_value_t = crate::RunMode::Reference)]
    pub mode: crate::RunMode,
    /// Fleet name prefix in lockstep mode: case i runs as fleet PREFIX-i.
    #[arg(long, default_value = "sweep", value_name = "PREFIX")]
    pub fleet: String,
    /// Lockstep mode: where the fleets run. `auto` measures once for the
    /// whole sweep (as a run's `--cpus auto` does) and, if one core is the
    /// faster, gives each job a core of its own; `all` leaves every fleet
    /// unpinned; a list gives job j the j-th CPU of it (round robin).
    #[arg(
        long,
        default_value = "auto",
        value_name = "auto|all|LIST",
        value_parser = clap::builder::NonEmptyStringValueParser::new()
    )]
    pub cpus: String,
    /// No progress line.
    #[arg(long)]
    pub quiet: bool,
}

#[derive(Subcommand, Debug, Clone)]
pub enum SweepSub {
    /// Merge the directories of a sweep's shards into one.
    Merge {
        /// The shards' output directories.
        #[arg(required = true, value_name = "DIR")]
        dirs: Vec<PathBuf>,
        /// The merged directory.
        #[arg(long, value_name = "DIR", required = true)]
        out: PathBuf,
    },
}

/// What a case keeps (`--keep`).
#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Keep {
    /// summary.json and scenario.toml; no per-tick row is even formatted.
    #[default]
    Summary,
    /// Also vehicles.csv, formation.csv and metrics.json.
    Csv,
    /// Also the plots.
    All,
}

impl Keep {
    /// As on the command line.
    pub fn as_str(self) -> &'static str {
        match self {
            Keep::Summary => "summary",
            Keep::Csv => "csv",
            Keep::All => "all",
        }
    }
}

/// `sweep.json`: which sweep a directory holds.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SweepInfo {
    pub id: String,
    pub name: String,
    pub cases: usize,
    /// `K/M`, or none for the whole sweep.
    pub shard: Option<String>,
    pub axes: Vec<String>,
    pub seeds: usize,
}

/// The directory's files.
pub const SWEEP_JSON: &str = "sweep.json";
pub const SPEC: &str = "spec.toml";
pub const BASE: &str = "base.toml";
pub const CASES: &str = "cases";
pub const RUNS_CSV: &str = "runs.csv";
pub const SUMMARY_CSV: &str = "summary.csv";
pub const REPORT: &str = "report.md";
/// Each metric against each axis, and a heat map for two axes.
pub const PLOTS: &str = "plots";
/// In a case directory: why the case failed.
pub const FAILED: &str = "failed.json";

/// The metrics `summary.csv` gives statistics of.
pub const STAT_METRICS: [&str; 5] = [
    "tracking.rms_distance_rel",
    "tracking.rms_distance",
    "tracking.p95_distance_rel",
    "tracking.coverage",
    "tracking.loop_time_s",
];

/// The classes of a run's end, the columns of failures in `summary.csv`.
pub const STATUSES: [&str; 5] = ["completed", "no-contact", "holding", "degraded", "failed"];

/// Exit status of a bad spec or option.
pub const EXIT_USAGE: i32 = 2;
/// Exit status of an interrupted sweep.
pub const EXIT_INTERRUPTED: i32 = 130;

/// Runs `launch.sh sweep ...`; returns the exit status.
pub fn main(a: &SweepArgs) -> i32 {
    let r = match &a.command {
        Some(SweepSub::Merge { dirs, out }) => merge(dirs, out),
        None => run(a),
    };
    match r {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e}");
            EXIT_USAGE
        }
    }
}

fn io_err(path: &Path, e: impl std::fmt::Display) -> SpecError {
    SpecError(format!("{}: {e}", path.display()))
}

fn write(path: &Path, text: &str) -> Result<(), SpecError> {
    std::fs::write(path, text).map_err(|e| io_err(path, e))
}

/// Checks that `out` is empty or holds sweep `info.id`, and writes the
/// sweep's description into it.
fn prepare_out(out: &Path, s: &Sweep, shard: Option<String>) -> Result<(), SpecError> {
    let info_path = out.join(SWEEP_JSON);
    if let Ok(text) = std::fs::read_to_string(&info_path) {
        let old: SweepInfo = serde_json::from_str(&text).map_err(|e| io_err(&info_path, e))?;
        if old.id != s.id {
            return Err(SpecError(format!(
                "--out {}: it holds another sweep (`{}`, id {}; this one is {}); choose another --out",
                out.display(),
                old.name,
                old.id,
                s.id
            )));
        }
    } else if std::fs::read_dir(out).is_ok_and(|mut d| d.next().is_some()) {
        return Err(SpecError(format!(
            "--out {}: the directory exists, is not empty and holds no sweep",
            out.display()
        )));
    }
    std::fs::create_dir_all(out.join(CASES)).map_err(|e| io_err(out, e))?;
    let info = SweepInfo {
        id: s.id.clone(),
        name: s.name.clone(),
        cases: s.cases.len(),
        shard,
        axes: s.axes.iter().map(|a| a.key.clone()).collect(),
        seeds: s.seeds.len(),
    };
    let (spec, base) = spec::normal_form(s);
    write(&out.join(SPEC), &spec)?;
    write(&out.join(BASE), &base)?;
    write(
        &info_path,
        &(serde_json::to_string_pretty(&info).expect("serialises") + "\n"),
    )
}

/// Set from the main thread when SIGINT or SIGTERM arrived.
static STOP: AtomicBool = AtomicBool::new(false);

fn run(a: &SweepArgs) -> Result<i32, SpecError> {
    let spec_path = a.spec.clone().expect("clap requires it");
    let keep = a.keep;
    let shard = a.shard.as_deref().map(spec::parse_shard).transpose()?;
    let jobs = match a.jobs {
        Some(0) => return Err(SpecError("--jobs 0: at least one job".into())),
        Some(n) => n,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    let cpus = match a.cpus.as_str() {
        "" => Cpus::Auto,
        c => Cpus::parse(c).map_err(|e| SpecError(e.to_string()))?,
    };
    let lockstep = match a.mode {
        crate::RunMode::Reference => None,
        crate::RunMode::Lockstep => {
            fleet_bus::ipc::Fleet::new(&format!("{}-0", a.fleet))
                .map_err(|e| SpecError(format!("--fleet {}: {e}", a.fleet)))?;
            Some(a.fleet.as_str())
        }
    };
    let s = spec::load(&spec_path)?;
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("runs").join(format!("sweep-{}", s.name)));
    prepare_out(&out, &s, a.shard.clone())?;
    let mine: Vec<&Case> = s
        .cases
        .iter()
        .filter(|c| shard.is_none_or(|(k, m)| c.index % m == k - 1))
        .collect();
    let cases_dir = out.join(CASES);
    clean_partial(&cases_dir);
    let todo: Vec<&Case> = mine
        .iter()
        .copied()
        .filter(|c| !cases_dir.join(&c.hash).is_dir())
        .collect();
    let done_before = mine.len() - todo.len();
    let slice = match shard {
        Some((k, m)) => format!(" (shard {k}/{m}: {} of {} runs)", mine.len(), s.cases.len()),
        None => String::new(),
    };
    eprintln!(
        "sweep {}: {} settings × {} seeds = {} runs{slice}; {} already done, {} to run on {} jobs; keep {}",
        s.name,
        s.settings(),
        s.seeds.len(),
        s.cases.len(),
        done_before,
        todo.len(),
        jobs.min(todo.len().max(1)),
        a.keep.as_str()
    );
    // Installs iceoryx2's SIGINT/SIGTERM handler (it latches the signal).
    let _ = fleet_bus::ipc::termination_requested();
    let show = !a.quiet;
    let fleets = lockstep.map(|prefix| {
        let placed = JobCpus::choose(&cpus, &todo);
        eprintln!(
            "sweep: fleets {} (--cpus {})",
            placed.describe(),
            cpus.as_str()
        );
        Fleets {
            prefix,
            cpus: placed,
        }
    });
    let ran = run_cases(&s, &todo, &cases_dir, keep, jobs, show, fleets.as_ref());
    if STOP.load(Ordering::Relaxed) {
        eprintln!(
            "interrupted: {} of {} runs done; the same command resumes the sweep",
            done_before + ran,
            mine.len()
        );
        return Ok(EXIT_INTERRUPTED);
    }
    let missing = write_outputs(&out, &s, &mine)?;
    println!(
        "sweep {}: ran {ran} runs ({done_before} were already done); peak RSS {:.1} MB; results: {}",
        s.name,
        fleet_bus::process::self_usage().1 as f64 / 1024.0,
        out.display()
    );
    if missing > 0 {
        eprintln!("warning: {missing} runs are missing from the outputs");
    }
    Ok(0)
}

/// Removes the directories of cases that were running when a sweep was
/// stopped (`.tmp-*`).
fn clean_partial(cases_dir: &Path) {
    if let Ok(rd) = std::fs::read_dir(cases_dir) {
        for e in rd.flatten() {
            if e.file_name().to_string_lossy().starts_with(".tmp-") {
                let _ = std::fs::remove_dir_all(e.path());
            }
        }
    }
}
