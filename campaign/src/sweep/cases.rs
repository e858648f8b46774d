//! Running the cases: a shared queue on `--jobs` threads, each case in the
//! reference loop (or as a lockstep fleet), moved into place whole.

use super::*;

/// A lockstep sweep's fleets: their names' prefix and where they run.
pub(super) struct Fleets<'a> {
    pub(super) prefix: &'a str,
    pub(super) cpus: JobCpus,
}

/// Where a lockstep sweep's jobs run their fleets, decided once for the
/// sweep: a probe per case would cost a third of a second each and
/// measure the floor while the other jobs' fleets load the cores, and
/// every case that found one core faster would pin itself to the same
/// first CPU as the others.
#[derive(Debug, Clone, PartialEq)]
pub(super) enum JobCpus {
    /// Every fleet where the system puts it.
    Unpinned,
    /// Job j's fleets on the j-th of these CPUs (round robin).
    OneEach(Vec<usize>),
}

impl JobCpus {
    pub(super) fn choose(cpus: &Cpus, todo: &[&Case]) -> JobCpus {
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
    pub(super) fn describe(&self) -> String {
        match self {
            JobCpus::Unpinned => "unpinned".to_string(),
            JobCpus::OneEach(l) => format!(
                "each on one core: job j on cpu {} (round robin)",
                fleet_launcher::placement::list(l)
            ),
        }
    }

    /// The `--cpus` of a fleet run by job `job`.
    pub(super) fn for_job(&self, job: usize) -> String {
        match self {
            JobCpus::OneEach(l) if !l.is_empty() => l[job % l.len()].to_string(),
            _ => "all".into(),
        }
    }
}

/// What one case did.
pub(super) enum Ran {
    Done,
    Failed,
    Stopped,
}

/// Runs `todo` on `jobs` threads taking cases from a shared counter; the
/// calling thread shows progress and watches for SIGINT. Returns how many
/// cases finished (done or failed).
pub(super) fn run_cases(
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
        mode: fleet_launcher::options::Mode::Lockstep,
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
        provenance: Some(fleet_launcher::report::provenance()),
        placement: Some(Placement {
            requested: "auto".into(),
            cpus: None,
            label: fleet_launcher::placement::describe(None),
            probe: None,
        }),
        ..Summary::of_metrics(sc, m)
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
#[derive(Debug)]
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
