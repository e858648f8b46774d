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

mod plots;
pub mod spec;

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
    #[arg(long, default_value = "summary", value_name = "summary|csv|all")]
    pub keep: String,
    /// Run only the K-th of M slices (cases K, K+M, K+2M, ...; 1 ≤ K ≤ M).
    #[arg(long, value_name = "K/M")]
    pub shard: Option<String>,
    /// reference (in-process, the default) | lockstep (every case a real
    /// fleet of processes over IPC, each with its own fleet name).
    #[arg(long, default_value = "reference", value_name = "reference|lockstep")]
    pub mode: String,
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

/// What a case keeps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Keep {
    Summary,
    Csv,
    All,
}

impl Keep {
    pub fn parse(s: &str) -> Result<Keep, SpecError> {
        match s {
            "summary" => Ok(Keep::Summary),
            "csv" => Ok(Keep::Csv),
            "all" => Ok(Keep::All),
            _ => Err(SpecError(format!(
                "--keep {s}: expected summary, csv or all"
            ))),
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
pub const STATUSES: [&str; 4] = ["completed", "no-contact", "holding", "failed"];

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
    let keep = Keep::parse(&a.keep)?;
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
    let lockstep = match a.mode.as_str() {
        "reference" | "" => None,
        "lockstep" => {
            fleet_bus::ipc::Fleet::new(&format!("{}-0", a.fleet))
                .map_err(|e| SpecError(format!("--fleet {}: {e}", a.fleet)))?;
            Some(a.fleet.as_str())
        }
        m => {
            return Err(SpecError(format!(
                "--mode {m}: a sweep runs in reference or lockstep mode"
            )))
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
        a.keep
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

/// A lockstep sweep's fleets: their names' prefix and where they run.
struct Fleets<'a> {
    prefix: &'a str,
    cpus: JobCpus,
}

/// Where a lockstep sweep's jobs run their fleets, decided once for the
/// sweep: a probe per case would cost a third of a second each and
/// measure the floor while the other jobs' fleets load the cores, and
/// every case that found one core faster would pin itself to the same
/// first CPU as the others.
#[derive(Debug, Clone, PartialEq)]
enum JobCpus {
    /// Every fleet where the system puts it.
    Unpinned,
    /// Job j's fleets on the j-th of these CPUs (round robin).
    OneEach(Vec<usize>),
}

impl JobCpus {
    fn choose(cpus: &Cpus, todo: &[&Case]) -> JobCpus {
        match cpus {
            Cpus::All => JobCpus::Unpinned,
            Cpus::List(list) => JobCpus::OneEach(list.clone()),
            Cpus::Auto => {
                // The largest fleet of the sweep decides (a fleet too
                // large for one core is never pinned by `auto`).
                let n = todo.iter().map(|c| c.sc.vehicles).max().unwrap_or(0);
                let lockstep = Some(fleet_bus::process::TimeMode::Lockstep);
                if n == 0 || !cpus.measures(lockstep, n) {
                    JobCpus::Unpinned
                } else {
                    match fleet_launcher::placement::measure_auto(
                        n,
                        fleet_launcher::placement::reuse_age_s(),
                    ) {
                        (Some(_), _) => JobCpus::OneEach(fleet_launcher::placement::allowed_cpus()),
                        (None, _) => JobCpus::Unpinned,
                    }
                }
            }
        }
    }

    /// What the sweep says of its choice.
    fn describe(&self) -> String {
        match self {
            JobCpus::Unpinned => "unpinned".to_string(),
            JobCpus::OneEach(l) => format!(
                "each on one core: job j on cpu {} (round robin)",
                fleet_launcher::placement::list(l)
            ),
        }
    }

    /// The `--cpus` of a fleet run by job `job`.
    fn for_job(&self, job: usize) -> String {
        match self {
            JobCpus::OneEach(l) if !l.is_empty() => l[job % l.len()].to_string(),
            _ => "all".into(),
        }
    }
}

/// What one case did.
enum Ran {
    Done,
    Failed,
    Stopped,
}

/// Runs `todo` on `jobs` threads taking cases from a shared counter; the
/// calling thread shows progress and watches for SIGINT. Returns how many
/// cases finished (done or failed).
fn run_cases(
    s: &Sweep,
    todo: &[&Case],
    dir: &Path,
    keep: Keep,
    jobs: usize,
    show: bool,
    fleets: Option<&Fleets>,
) -> usize {
    let next = AtomicUsize::new(0);
    let (tx, rx) = std::sync::mpsc::channel::<Ran>();
    let mut prog = SweepProgress::new(show, todo.len());
    let mut finished = 0;
    std::thread::scope(|scope| {
        for job in 0..jobs.min(todo.len()) {
            let tx = tx.clone();
            let next = &next;
            scope.spawn(move || loop {
                if STOP.load(Ordering::Relaxed) {
                    break;
                }
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some(c) = todo.get(i) else { break };
                let fleet = fleets.map(|f| (f.prefix, f.cpus.for_job(job)));
                let r = run_case(c, s, dir, keep, fleet);
                if tx.send(r).is_err() {
                    break;
                }
            });
        }
        drop(tx);
        loop {
            if fleet_bus::ipc::termination_requested() {
                STOP.store(true, Ordering::Relaxed);
            }
            match rx.recv_timeout(Duration::from_millis(50)) {
                Ok(Ran::Done) => {
                    finished += 1;
                    prog.update(finished, false);
                }
                Ok(Ran::Failed) => {
                    finished += 1;
                    prog.update(finished, true);
                }
                Ok(Ran::Stopped) => {}
                Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {}
                Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => break,
            }
        }
    });
    prog.finish();
    finished
}

/// Runs one case into `dir/.tmp-<hash>` and moves it to `dir/<hash>`.
/// `fleet`: lockstep, as (the fleets' name prefix, the `--cpus` to use).
fn run_case(c: &Case, s: &Sweep, dir: &Path, keep: Keep, fleet: Option<(&str, String)>) -> Ran {
    let terrain = &s.terrains[c.terrain];
    let truth = &s.truths[c.truth];
    let tmp = dir.join(format!(".tmp-{}", c.hash));
    let _ = std::fs::remove_dir_all(&tmp);
    if let Err(e) = std::fs::create_dir_all(&tmp) {
        eprintln!("sweep: {}: {e}", tmp.display());
        return Ran::Failed;
    }
    let rd = RunDir::new(&tmp);
    let wall = Instant::now();
    let res = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| match &fleet {
        None => run_one(&c.sc, terrain, Some(truth), &tmp, keep, || {
            STOP.load(Ordering::Relaxed)
        }),
        Some((prefix, cpus)) => {
            run_fleet(&c.sc, &tmp, keep, &format!("{prefix}-{}", c.index), cpus)
        }
    }));
    let failure = match res {
        Ok(Ok(Some(summary))) => rd.write_summary(&summary).err().map(|e| e.to_string()),
        Ok(Ok(None)) => {
            let _ = std::fs::remove_dir_all(&tmp);
            return Ran::Stopped;
        }
        Ok(Err(e)) => Some(e),
        Err(p) => Some(format!(
            "panicked: {}",
            p.downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| p.downcast_ref::<String>().cloned())
                .unwrap_or_default()
        )),
    };
    let ran = match &failure {
        None => Ran::Done,
        Some(why) => {
            let f = serde_json::json!({
                "error": why,
                "wall_time_s": wall.elapsed().as_secs_f64(),
            });
            let _ = std::fs::write(tmp.join(FAILED), format!("{f:#}\n"));
            Ran::Failed
        }
    };
    if let Err(e) = rd.write_scenario(&c.sc) {
        eprintln!("sweep: {e}");
    }
    let _ = std::fs::remove_dir_all(dir.join(&c.hash));
    if let Err(e) = std::fs::rename(&tmp, dir.join(&c.hash)) {
        eprintln!("sweep: {}: {e}", tmp.display());
        return Ran::Failed;
    }
    ran
}

/// Runs one scenario in the reference loop as a case keeps it; returns its
/// summary (`None`: stopped by `stop`). `summary.json` is what the launcher
/// writes for the same scenario run alone in reference mode (the tests
/// compare them), built here from the loop's own view of the formation
/// instead of reading `formation.csv` back.
pub fn run_one(
    sc: &Scenario,
    terrain: &Terrain,
    truth: Option<&Arc<TrueIsocline>>,
    dir: &Path,
    keep: Keep,
    stop: impl Fn() -> bool,
) -> Result<Option<Summary>, String> {
    let record = match keep {
        Keep::Summary => Record::MetricsOnly(truth),
        Keep::Csv | Keep::All => Record::Files(dir, fleet_bus::ipc::termination_requested),
    };
    // The phase of the last tick and the first tick of its final stretch.
    let mut last_phase: Option<(Phase, u64)> = None;
    let m = run_reference_to(sc, terrain.clone(), record, &[], |tick, st, _| {
        match last_phase {
            Some((p, _)) if p == st.phase => {}
            _ => last_phase = Some((st.phase, tick)),
        }
        tick % 64 != 0 || !stop()
    })
    .map_err(|e| format!("reference run: {e}"))?;
    let Some(m) = m else { return Ok(None) };
    let s = reference_summary(sc, m, last_phase);
    if keep == Keep::All {
        let truth = fleet_world::metrics::TrueIsocline::extract(terrain, sc.level);
        let title = format!(
            "{} — strategy {}, {} mode",
            sc.name,
            sc.tracking.strategy.as_str(),
            s.mode
        );
        fleet_plot::write_plots(dir, terrain, &truth, &title, &[])
            .map_err(|e| format!("plots: {e}"))?;
    }
    Ok(Some(s))
}

/// Runs one scenario as a real lockstep fleet named `fleet` (the
/// launcher's ordinary run) into `dir`, then removes what `keep` does not
/// keep; `None` if it was interrupted.
fn run_fleet(
    sc: &Scenario,
    dir: &Path,
    keep: Keep,
    fleet: &str,
    cpus: &str,
) -> Result<Option<Summary>, String> {
    use fleet_launcher::{execute, plan, Outcome};
    let file = dir.with_extension("toml");
    std::fs::write(&file, sc.to_toml()).map_err(|e| format!("{}: {e}", file.display()))?;
    let args = fleet_launcher::options::RunArgs {
        scenario: Some(file.to_string_lossy().into_owned()),
        out: Some(dir.to_path_buf()),
        mode: "lockstep".into(),
        speed: 1.0,
        fleet: fleet.to_string(),
        cpus: cpus.to_string(),
        quiet: true,
        ..Default::default()
    };
    let res = match plan(&args) {
        Err(e) => Err(e.to_string()),
        Ok(p) => match execute(&args, p) {
            Outcome::Completed(d) => RunDir::new(&d)
                .read_summary()
                .map(Some)
                .map_err(|e| e.to_string()),
            Outcome::Failed(why) => Err(why.to_string()),
            Outcome::Interrupted => Ok(None),
        },
    };
    let _ = std::fs::remove_file(&file);
    let kept: &[&str] = match keep {
        Keep::Summary => &[
            fleet_common::rundir::SUMMARY,
            fleet_common::rundir::SCENARIO,
        ],
        Keep::Csv => &[
            fleet_common::rundir::SUMMARY,
            fleet_common::rundir::SCENARIO,
            fleet_common::rundir::VEHICLES,
            fleet_common::rundir::FORMATION,
            fleet_common::rundir::METRICS,
        ],
        Keep::All => &[],
    };
    if keep != Keep::All {
        for e in std::fs::read_dir(dir).into_iter().flatten().flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if !kept.contains(&name.as_str()) {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
    res
}

/// The summary of a reference run without faults.
fn reference_summary(sc: &Scenario, m: Metrics, last_phase: Option<(Phase, u64)>) -> Summary {
    let mut s = Summary {
        scenario: sc.name.clone(),
        seed: sc.seed,
        mode: m.mode,
        status: m.status,
        terrain: m.terrain,
        strategy: sc.tracking.strategy.as_str().to_string(),
        level: sc.level,
        formation_radius: sc.formation.radius,
        ticks: m.ticks,
        sim_time_s: m.sim_time_s,
        wall_time_s: m.wall_time_s,
        tick_loop_s: m.tick_loop_s,
        ticks_per_s: None,
        guard_stops: m.guard_stops,
        reason: None,
        provenance: Some(fleet_launcher::report::provenance()),
        tracking: m.tracking,
        formation: m.formation,
        smoothness: m.smoothness,
        vehicles: m.vehicles,
        messages: Default::default(),
        faults: Vec::new(),
        final_phase: None,
        holding_since_s: None,
        ipc: None,
        hosts: None,
        placement: Some(Placement {
            requested: "auto".into(),
            cpus: None,
            label: fleet_launcher::placement::describe(None),
            probe: None,
        }),
    };
    if let Some((phase, since)) = last_phase {
        s.final_phase = Some(phase.as_str().to_string());
        if phase == Phase::Holding {
            s.holding_since_s = Some(since as f64 * sc.dt);
            s.status = fleet_common::rundir::RunStatus::Holding.as_str().into();
        }
    }
    if s.status == "completed" && s.tracking.first_contact_s.is_none() {
        s.status = fleet_common::rundir::RunStatus::NoContact.as_str().into();
        s.reason = Some(fleet_launcher::no_contact_reason(sc, &s, &[]));
    }
    let ticks = s.ticks as f64;
    s.ticks_per_s = match s.tick_loop_s {
        Some(l) if l > 0.0 && ticks > 1.0 => Some((ticks - 1.0) / l),
        _ if s.wall_time_s > 0.0 => Some(ticks / s.wall_time_s),
        _ => None,
    };
    s
}

/// The progress line: runs done, rate, ETA (a line at most every 5 s when
/// stderr is not a terminal).
struct SweepProgress {
    show: bool,
    tty: bool,
    total: usize,
    failed: usize,
    started: Instant,
    last: Option<Instant>,
}

impl SweepProgress {
    fn new(show: bool, total: usize) -> Self {
        SweepProgress {
            show: show && total > 0,
            tty: std::io::IsTerminal::is_terminal(&std::io::stderr()),
            total,
            failed: 0,
            started: Instant::now(),
            last: None,
        }
    }

    fn update(&mut self, done: usize, failed: bool) {
        self.failed += failed as usize;
        let every = if self.tty { 100 } else { 5000 };
        if !self.show
            || (done < self.total && self.last.is_some_and(|t| t.elapsed().as_millis() < every))
        {
            return;
        }
        self.last = Some(Instant::now());
        let el = self.started.elapsed().as_secs_f64();
        let rate = done as f64 / el.max(1e-9);
        let eta = (self.total - done) as f64 / rate.max(1e-9);
        let frac = done as f64 / self.total.max(1) as f64;
        let filled = (frac * 24.0) as usize;
        let line = format!(
            "[{}{}] {done}/{} runs  {rate:.2} runs/s  elapsed {}  ETA {}  failed {}",
            "#".repeat(filled),
            "-".repeat(24 - filled),
            self.total,
            hms(el),
            hms(eta),
            self.failed
        );
        let mut err = std::io::stderr();
        if self.tty {
            let _ = write!(err, "\r{line}\x1b[K");
        } else {
            let _ = writeln!(err, "{line}");
        }
        let _ = err.flush();
    }

    fn finish(&mut self) {
        if self.show && self.tty && self.last.is_some() {
            let _ = writeln!(std::io::stderr());
        }
    }
}

fn hms(s: f64) -> String {
    let s = s.round() as u64;
    format!("{}:{:02}:{:02}", s / 3600, s / 60 % 60, s % 60)
}

/// One case as its directory holds it.
pub enum CaseResult {
    /// The parsed `summary.json`.
    Done(serde_json::Value),
    /// `failed.json`: the error and the wall time.
    Failed {
        error: String,
        wall_time_s: f64,
    },
    Missing,
}

/// Reads the case `hash` from `cases_dir`.
pub fn read_case(cases_dir: &Path, hash: &str) -> CaseResult {
    let d = cases_dir.join(hash);
    let read = |name: &str| -> Option<serde_json::Value> {
        serde_json::from_str(&std::fs::read_to_string(d.join(name)).ok()?).ok()
    };
    if let Some(v) = read(fleet_common::rundir::SUMMARY) {
        return CaseResult::Done(v);
    }
    if let Some(v) = read(FAILED) {
        return CaseResult::Failed {
            error: v["error"].as_str().unwrap_or("failed").to_string(),
            wall_time_s: v["wall_time_s"].as_f64().unwrap_or(0.0),
        };
    }
    CaseResult::Missing
}

/// The columns of `runs.csv` taken from `summary.json`: every number and
/// string of a summary (objects flattened to dotted names), but the
/// scenario's own settings, the timings and the per-process details.
pub fn metric_columns() -> Vec<String> {
    let v = serde_json::to_value(Summary::default()).expect("serialises");
    let mut out = Vec::new();
    flatten(&v, "", &mut out);
    out.into_iter().map(|(k, _)| k).collect()
}

const NOT_METRICS: [&str; 16] = [
    "scenario",
    "seed",
    "mode",
    "status",
    "terrain",
    "strategy",
    "level",
    "formation_radius",
    "wall_time_s",
    "tick_loop_s",
    "ticks_per_s",
    "faults",
    "ipc",
    "hosts",
    "placement",
    // Which program, command line and date: the same for every run of a
    // sweep but for the date, and no figure of the run.
    "provenance",
];

fn flatten(v: &serde_json::Value, prefix: &str, out: &mut Vec<(String, serde_json::Value)>) {
    let Some(obj) = v.as_object() else { return };
    for (k, x) in obj {
        if prefix.is_empty() && NOT_METRICS.contains(&k.as_str()) {
            continue;
        }
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match x {
            serde_json::Value::Object(_) => flatten(x, &key, out),
            serde_json::Value::Array(_) => {}
            _ => out.push((key, x.clone())),
        }
    }
}

fn lookup<'a>(v: &'a serde_json::Value, dotted: &str) -> &'a serde_json::Value {
    dotted.split('.').fold(v, |v, k| &v[k])
}

/// A JSON scalar as a CSV field (null: empty).
fn field(v: &serde_json::Value) -> String {
    match v {
        serde_json::Value::Null => String::new(),
        serde_json::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// RFC 4180 quoting where needed.
pub fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

fn csv_line(fields: impl IntoIterator<Item = String>) -> String {
    let mut line = fields
        .into_iter()
        .map(|f| csv_field(&f))
        .collect::<Vec<_>>()
        .join(",");
    line.push('\n');
    line
}

/// The class of a summary: `completed`, `no-contact` (never reached the
/// isocline) or `holding` (fewer than three vehicles left).
pub fn status_class(summary: &serde_json::Value) -> &'static str {
    let status = summary["status"].as_str().unwrap_or("");
    let contact = !summary["tracking"]["first_contact_s"].is_null();
    match status {
        s if s.starts_with("holding") => "holding",
        "no-contact" => "no-contact",
        "completed" if contact => "completed",
        "completed" => "no-contact",
        _ => "failed",
    }
}

fn num_field(x: Option<f64>) -> String {
    x.map(|v| v.to_string()).unwrap_or_default()
}

/// Writes `runs.csv`, `summary.csv` and `report.md` for `cases` (in sweep
/// order) from their directories; returns how many are missing.
fn write_outputs(out: &Path, s: &Sweep, cases: &[&Case]) -> Result<usize, SpecError> {
    let cases_dir = out.join(CASES);
    let cols = metric_columns();
    let mut runs = csv_line(
        ["case".to_string()]
            .into_iter()
            .chain(s.axes.iter().map(|a| a.key.clone()))
            .chain(["seed", "status", "error"].map(String::from))
            .chain(cols.iter().cloned())
            .chain(["wall_time_s".to_string()]),
    );
    // Per setting: status counts and each statistic's samples.
    struct Setting {
        combo: Vec<usize>,
        runs: usize,
        counts: [usize; 4],
        samples: Vec<Vec<f64>>,
    }
    let mut settings: Vec<Setting> = Vec::new();
    let mut missing = 0;
    let mut wall_total = 0.0;
    for c in cases {
        let r = read_case(&cases_dir, &c.hash);
        let (status, error, summary, wall) = match &r {
            CaseResult::Missing => {
                missing += 1;
                continue;
            }
            CaseResult::Done(v) => (
                status_class(v),
                String::new(),
                Some(v),
                v["wall_time_s"].as_f64().unwrap_or(0.0),
            ),
            CaseResult::Failed { error, wall_time_s } => {
                ("failed", error.clone(), None, *wall_time_s)
            }
        };
        wall_total += wall;
        let mut row = vec![c.hash.clone()];
        row.extend(s.axes.iter().enumerate().map(|(k, a)| a.label(c.combo[k])));
        row.extend([c.seed.to_string(), status.to_string(), error]);
        for col in &cols {
            row.push(summary.map(|v| field(lookup(v, col))).unwrap_or_default());
        }
        row.push(wall.to_string());
        runs += &csv_line(row);
        let set = match settings.last_mut() {
            Some(st) if st.combo == c.combo => st,
            _ => {
                settings.push(Setting {
                    combo: c.combo.clone(),
                    runs: 0,
                    counts: [0; 4],
                    samples: vec![Vec::new(); STAT_METRICS.len()],
                });
                settings.last_mut().expect("pushed")
            }
        };
        set.runs += 1;
        set.counts[STATUSES.iter().position(|x| *x == status).expect("a class")] += 1;
        if let Some(v) = summary {
            for (k, m) in STAT_METRICS.iter().enumerate() {
                if let Some(x) = lookup(v, m).as_f64() {
                    set.samples[k].push(x);
                }
            }
        }
    }
    write(&out.join(RUNS_CSV), &runs)?;
    let short = |m: &str| m.rsplit('.').next().unwrap_or(m).to_string();
    let mut header: Vec<String> = s.axes.iter().map(|a| a.key.clone()).collect();
    header.push("runs".into());
    header.extend(STATUSES.iter().map(|x| x.replace('-', "_")));
    for m in STAT_METRICS {
        for st in ["n", "mean", "sd", "ci95_lo", "ci95_hi", "median", "p95"] {
            header.push(format!("{}_{st}", short(m)));
        }
    }
    let mut sum = csv_line(header);
    let mut table: Vec<SettingRow> = Vec::new();
    for st in &settings {
        let mut row: Vec<String> = s
            .axes
            .iter()
            .enumerate()
            .map(|(k, a)| a.label(st.combo[k]))
            .collect();
        row.push(st.runs.to_string());
        row.extend(st.counts.iter().map(|c| c.to_string()));
        let figs: Vec<fleet_common::stats::Stats> = st
            .samples
            .iter()
            .map(|x| fleet_common::stats::stats(x))
            .collect();
        for f in &figs {
            row.push(f.n.to_string());
            row.push(num_field(f.mean));
            row.push(num_field(f.sd));
            row.push(num_field(f.ci95.map(|c| c.0)));
            row.push(num_field(f.ci95.map(|c| c.1)));
            row.push(num_field(f.median));
            row.push(num_field(f.p95));
        }
        table.push((
            s.axes
                .iter()
                .enumerate()
                .map(|(k, a)| a.label(st.combo[k]))
                .collect(),
            st.runs,
            st.counts,
            figs,
        ));
        sum += &csv_line(row);
    }
    write(&out.join(SUMMARY_CSV), &sum)?;
    write(
        &out.join(REPORT),
        &report(s, cases.len(), missing, wall_total, &table),
    )?;
    let plots = out.join(PLOTS);
    std::fs::create_dir_all(&plots).map_err(|e| io_err(&plots, e))?;
    for (name, svg) in plots::plots(s, &table, &STAT_METRICS) {
        write(&plots.join(name), &svg)?;
    }
    Ok(missing)
}

/// One setting for the report: axis labels, runs, status counts, figures.
pub(crate) type SettingRow = (
    Vec<String>,
    usize,
    [usize; 4],
    Vec<fleet_common::stats::Stats>,
);

/// `report.md`: the sweep, a table of the settings, the best setting.
fn report(s: &Sweep, runs: usize, missing: usize, wall_total: f64, table: &[SettingRow]) -> String {
    let mut o = String::new();
    let _ = writeln!(o, "# Sweep `{}`\n", s.name);
    let _ = writeln!(
        o,
        "Base scenario `{}`; {} settings × {} seeds = {} runs in these results ({} of the sweep's {}); {:.1} s of run wall time in all.\n",
        s.base.name,
        table.len(),
        s.seeds.len(),
        runs - missing,
        runs - missing,
        s.cases.len(),
        wall_total
    );
    if missing > 0 {
        let _ = writeln!(
            o,
            "**{missing} runs are missing** (an unfinished shard?).\n"
        );
    }
    for a in &s.axes {
        let _ = writeln!(
            o,
            "- axis `{}`: {}",
            a.key,
            a.values.iter().map(label).collect::<Vec<_>>().join(", ")
        );
    }
    let _ = writeln!(
        o,
        "\nRMS and p95: distance of the formation's centre to the true isocline from first contact on, % of r_P; mean with its 95 % confidence interval (Student's t) over the runs that reached the isocline. Failed, no-contact and holding runs are counted, not dropped.\n"
    );
    let axes: Vec<&str> = s.axes.iter().map(|a| a.key.as_str()).collect();
    let _ = writeln!(
        o,
        "| {}runs | no contact | holding | failed | RMS % | median RMS % | p95 RMS % | p95 distance % | coverage | loop s |",
        axes.iter().map(|a| format!("{a} | ")).collect::<String>()
    );
    let _ = writeln!(o, "|{}", "---|".repeat(axes.len() + 10));
    let pct = |x: Option<f64>| x.map(|v| format!("{:.2}", 100.0 * v)).unwrap_or("—".into());
    let mean_ci = |f: &fleet_common::stats::Stats, scale: f64, d: usize| match (f.mean, f.ci95) {
        (Some(m), Some((lo, hi))) => format!("{:.d$} ± {:.d$}", scale * m, scale * (hi - lo) / 2.0),
        (Some(m), None) => format!("{:.d$}", scale * m),
        _ => "—".into(),
    };
    for (labels, n, counts, figs) in table {
        let _ = writeln!(
            o,
            "| {}{n} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            labels.iter().map(|l| format!("{l} | ")).collect::<String>(),
            counts[1],
            counts[2],
            counts[3],
            mean_ci(&figs[0], 100.0, 2),
            pct(figs[0].median),
            pct(figs[0].p95),
            mean_ci(&figs[2], 100.0, 2),
            mean_ci(&figs[3], 1.0, 3),
            mean_ci(&figs[4], 1.0, 1),
        );
    }
    // The best setting by mean RMS, and whether its lead exceeds the intervals.
    let mut ranked: Vec<(usize, f64)> = table
        .iter()
        .enumerate()
        .filter_map(|(i, t)| t.3[0].mean.map(|m| (i, m)))
        .collect();
    ranked.sort_by(|a, b| a.1.total_cmp(&b.1));
    if let [(b, _), (r, _), ..] = ranked.as_slice() {
        let name = |i: usize| table[i].0.join(", ");
        let (bf, rf) = (&table[*b].3[0], &table[*r].3[0]);
        let clear = match (bf.ci95, rf.ci95) {
            (Some((_, bhi)), Some((rlo, _))) => bhi < rlo,
            _ => false,
        };
        let _ = writeln!(
            o,
            "\nLowest mean RMS: **{}**; next: {}. {}",
            name(*b),
            name(*r),
            if clear {
                "Their 95 % intervals do not overlap: the lead is larger than the intervals."
            } else {
                "Their 95 % intervals overlap: the lead is within the noise of these seeds."
            }
        );
    }
    o
}

/// `launch.sh sweep merge DIR... --out DIR`.
fn merge(dirs: &[PathBuf], out: &Path) -> Result<i32, SpecError> {
    let mut infos = Vec::new();
    for d in dirs {
        let p = d.join(SWEEP_JSON);
        let text = std::fs::read_to_string(&p)
            .map_err(|e| SpecError(format!("{}: not a sweep's directory ({e})", d.display())))?;
        let info: SweepInfo = serde_json::from_str(&text).map_err(|e| io_err(&p, e))?;
        infos.push(info);
    }
    let first = &infos[0];
    for (d, i) in dirs.iter().zip(&infos).skip(1) {
        if i.id != first.id {
            return Err(SpecError(format!(
                "{} holds a slice of another sweep (`{}`, id {}) than {} (`{}`, id {}): only slices of one sweep merge",
                d.display(),
                i.name,
                i.id,
                dirs[0].display(),
                first.name,
                first.id
            )));
        }
    }
    let s = spec::load(&dirs[0].join(SPEC))?;
    if s.id != first.id {
        return Err(SpecError(format!(
            "{}: its spec.toml expands to sweep {}, not {} (was it edited?)",
            dirs[0].display(),
            s.id,
            first.id
        )));
    }
    prepare_out(out, &s, None)?;
    let cases_dir = out.join(CASES);
    let mut copied = 0;
    for c in &s.cases {
        let dst = cases_dir.join(&c.hash);
        if dst.is_dir() {
            continue;
        }
        if let Some(src) = dirs
            .iter()
            .map(|d| d.join(CASES).join(&c.hash))
            .find(|p| p.is_dir())
        {
            copy_dir(&src, &dst).map_err(|e| io_err(&src, e))?;
            copied += 1;
        }
    }
    let all: Vec<&Case> = s.cases.iter().collect();
    let missing = write_outputs(out, &s, &all)?;
    println!(
        "sweep merge {}: {} slices, {copied} runs copied, {} of {} runs present; results: {}",
        s.name,
        dirs.len(),
        s.cases.len() - missing,
        s.cases.len(),
        out.display()
    );
    if missing > 0 {
        eprintln!("warning: {missing} runs are missing (a shard not run or not finished?)");
    }
    Ok(0)
}

/// Copies a case directory (hard links where the file system allows).
fn copy_dir(src: &Path, dst: &Path) -> std::io::Result<()> {
    let tmp = dst.with_file_name(format!(
        ".tmp-{}",
        dst.file_name().unwrap_or_default().to_string_lossy()
    ));
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(&tmp)?;
    for e in std::fs::read_dir(src)? {
        let e = e?;
        let to = tmp.join(e.file_name());
        if std::fs::hard_link(e.path(), &to).is_err() {
            std::fs::copy(e.path(), &to)?;
        }
    }
    std::fs::rename(&tmp, dst)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_lockstep_sweep_places_its_jobs_round_robin_without_probing_per_case() {
        assert_eq!(JobCpus::choose(&Cpus::All, &[]), JobCpus::Unpinned);
        assert_eq!(JobCpus::Unpinned.for_job(3), "all");
        let each = JobCpus::choose(&Cpus::List(vec![2, 5]), &[]);
        assert_eq!(each, JobCpus::OneEach(vec![2, 5]));
        let jobs: Vec<String> = (0..5).map(|j| each.for_job(j)).collect();
        assert_eq!(jobs, ["2", "5", "2", "5", "2"]);
        // Nothing to run: nothing to measure.
        assert_eq!(JobCpus::choose(&Cpus::Auto, &[]), JobCpus::Unpinned);
    }

    #[test]
    fn a_run_that_never_reached_the_isocline_is_no_contact_not_failed() {
        let of = |status: &str, contact: Option<f64>| {
            status_class(&serde_json::json!({
                "status": status,
                "tracking": { "first_contact_s": contact }
            }))
        };
        assert_eq!(of("no-contact", None), "no-contact");
        assert_eq!(of("completed", None), "no-contact");
        assert_eq!(of("completed", Some(12.8)), "completed");
        assert_eq!(of("holding", Some(3.0)), "holding");
        assert_eq!(of("failed", None), "failed");
        assert_eq!(of("interrupted", Some(1.0)), "failed");
    }
    use fleet_world::terrain::load_terrain;

    /// The summary without what depends on when and how fast it ran (two
    /// runs can straddle a second of the provenance's date).
    fn without_timings(mut s: Summary) -> Summary {
        s.wall_time_s = 0.0;
        s.tick_loop_s = None;
        s.ticks_per_s = None;
        if let Some(p) = &mut s.provenance {
            p.date.clear();
        }
        s
    }

    #[test]
    fn metrics_only_runs_measure_exactly_what_csv_runs_measure() {
        let dir = std::env::temp_dir().join(format!("sweep-keep-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        for name in ["paper-fig5a", "paper-fig5b"] {
            let mut sc = Scenario::builtin(name).unwrap();
            sc.duration = 15.0;
            sc.seed = 3;
            let terrain = load_terrain(&sc.terrain, Path::new(".")).unwrap();
            let csv_dir = dir.join(format!("{name}-csv"));
            let bare_dir = dir.join(format!("{name}-bare"));
            std::fs::create_dir_all(&bare_dir).unwrap();
            let with_rows = run_one(&sc, &terrain, None, &csv_dir, Keep::Csv, || false)
                .unwrap()
                .unwrap();
            let bare = run_one(&sc, &terrain, None, &bare_dir, Keep::Summary, || false)
                .unwrap()
                .unwrap();
            let truth = Arc::new(TrueIsocline::extract(&terrain, sc.level));
            let shared = run_one(
                &sc,
                &terrain,
                Some(&truth),
                &bare_dir,
                Keep::Summary,
                || false,
            )
            .unwrap()
            .unwrap();
            assert_eq!(
                without_timings(shared),
                without_timings(bare.clone()),
                "{name}"
            );
            assert!(with_rows.tracking.first_contact_s.is_some(), "{name}");
            assert_eq!(
                without_timings(bare),
                without_timings(with_rows.clone()),
                "{name}"
            );
            // The files are there with rows, and nothing without.
            let m = RunDir::new(&csv_dir).read_metrics().unwrap();
            assert_eq!(m.tracking, with_rows.tracking);
            assert_eq!(
                RunDir::new(&csv_dir).read_formation().unwrap().len() as u64,
                sc.ticks()
            );
            assert_eq!(std::fs::read_dir(&bare_dir).unwrap().count(), 0);
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_stop_request_ends_the_run_without_a_summary() {
        let mut sc = Scenario::builtin("paper-fig5a").unwrap();
        sc.duration = 5.0;
        let terrain = load_terrain(&sc.terrain, Path::new(".")).unwrap();
        let r = run_one(&sc, &terrain, None, Path::new("."), Keep::Summary, || true).unwrap();
        assert!(r.is_none());
    }

    #[test]
    fn csv_fields_are_quoted_when_needed() {
        assert_eq!(csv_field("a"), "a");
        assert_eq!(csv_field("[40.0, 150.0]"), "\"[40.0, 150.0]\"");
        assert_eq!(csv_field("say \"x\""), "\"say \"\"x\"\"\"");
        let cols = metric_columns();
        for c in [
            "tracking.rms_distance_rel",
            "final_phase",
            "vehicles.final_active",
        ] {
            assert!(cols.iter().any(|x| x == c), "{c} in {cols:?}");
        }
        assert!(!cols.iter().any(|x| x == "wall_time_s" || x == "status"));
    }
}
