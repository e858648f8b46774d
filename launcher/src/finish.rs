//! The end of a run: `summary.json` from the world's metrics, the faults and
//! every process's counters, the run's status and its reason, and the plots.

use crate::error::{Outcome, RunError};
use crate::fault::{Fault, FaultKind, Target};
use crate::placement;
use crate::plan::Plan;
use crate::report;
use crate::supervisor::policy::RestartPolicy;
use fleet_common::control::Phase;
use fleet_common::rundir::{
    FormationRecord, HostsSummary, IpcSummary, Metrics, Placement, RunDir, RunStatus, Summary,
};
use fleet_common::scenario::Scenario;
use fleet_world::metrics::TrueIsocline;

/// How the fleet's part of a run ended, for `summary.json`.
pub(crate) enum Ended {
    /// The world ran to the end of the scenario.
    Ran,
    /// SIGINT or SIGTERM.
    Interrupted,
    /// A process the fleet cannot do without failed: why.
    Failed(String),
}

impl Ended {
    pub(crate) fn of(o: &Outcome) -> Ended {
        match o {
            Outcome::Completed(_) => Ended::Ran,
            Outcome::Interrupted => Ended::Interrupted,
            Outcome::Failed(e) => Ended::Failed(e.to_string()),
        }
    }
}

/// Writes `summary.json`, once: the world's metrics, the faults (with
/// detection and re-forming times from `formation.csv`), the IPC counters
/// of every process, the launcher's wall time and (across hosts) the hosts
/// and their tunnels, how the run ended and why; then the plots. A run
/// that was stopped or failed gets the summary of the ticks it ran.
pub(crate) fn finish_summary(
    plan: &Plan,
    m: Metrics,
    faults: &[Fault],
    wall: Option<f64>,
    hosts: Option<HostsSummary>,
    ended: &Ended,
) -> Result<Summary, RunError> {
    let dir = RunDir::new(&plan.out);
    let rows = match ended {
        Ended::Ran => dir.read_formation()?,
        _ => dir.read_formation_prefix()?,
    };
    let faults = &died_when_the_world_saw_it(&dir, faults, plan.sc.dt);
    let ipc = match plan.time_mode {
        Some(_) => match dir.read_ipc_stats() {
            Ok(stats) => Some(IpcSummary::merge(&stats)),
            Err(e) if matches!(ended, Ended::Ran) => return Err(e.into()),
            // A killed process leaves no counters.
            Err(_) => None,
        },
        None => None,
    };
    let mut s = summary_of(plan, m, wall, ipc, hosts);
    s.faults = faults
        .iter()
        .map(|f| report::fault_record(f, &rows, plan.sc.formation.radius))
        .collect();
    judge(&mut s, plan, &rows, ended);
    if let Err(e) = crate::survey::finish(&plan.sc, &plan.terrain, &plan.out, &rows, &mut s) {
        match ended {
            Ended::Ran => return Err(RunError::Survey(e)),
            _ => tracing::warn!(error = %e, "no survey products of the stopped run"),
        }
    }
    judge_survey(&mut s, ended);
    // Throughput of the steady tick loop (ticks 1..; start-up, tick 0's
    // wait for every process to connect and the plots are in wall_time_s).
    let ticks = s.ticks as f64;
    s.ticks_per_s = match s.tick_loop_s {
        Some(l) if l > 0.0 && ticks > 1.0 => Some((ticks - 1.0) / l),
        _ if s.wall_time_s > 0.0 => Some(ticks / s.wall_time_s),
        _ => None,
    };
    dir.write_summary(&s)?;
    match (write_plots(plan, faults, &s), ended) {
        (Err(e), Ended::Ran) => return Err(e),
        (Err(e), _) => tracing::warn!(error = %e, "no plots of the stopped run"),
        (Ok(()), _) => {}
    }
    Ok(s)
}

/// The summary of the world's metrics, the plan and the counters, before
/// the faults and the status are judged.
fn summary_of(
    plan: &Plan,
    m: Metrics,
    wall: Option<f64>,
    ipc: Option<IpcSummary>,
    hosts: Option<HostsSummary>,
) -> Summary {
    let wall_time_s = wall.unwrap_or(m.wall_time_s);
    Summary {
        wall_time_s,
        provenance: Some(plan.provenance.clone()),
        messages: ipc.as_ref().map(IpcSummary::messages).unwrap_or_default(),
        ipc,
        hosts,
        placement: Some(Placement {
            requested: plan.cpus_requested.as_str(),
            cpus: plan.cpus.clone(),
            label: placement::describe(plan.cpus.as_deref()),
            probe: plan.probe,
        }),
        ..Summary::of_metrics(&plan.sc, m)
    }
}

/// The run's status and its reason: how the formation ended (a fleet that
/// fell below three vehicles holds its centre: since when), and how the
/// fleet's part of the run ended.
fn judge(s: &mut Summary, plan: &Plan, rows: &[FormationRecord], ended: &Ended) {
    if let Some(last) = rows.last() {
        let phase = Phase::from_u32(last.phase)
            .map(|p| p.as_str())
            .unwrap_or("unknown");
        s.final_phase = Some(phase.to_string());
        if last.phase == Phase::Holding as u32 {
            s.holding_since_s = rows
                .iter()
                .rev()
                .take_while(|r| r.phase == Phase::Holding as u32)
                .last()
                .map(|r| r.t);
            s.status = RunStatus::Holding.as_str().into();
        }
    }
    match ended {
        Ended::Failed(why) => {
            s.status = RunStatus::Failed.as_str().into();
            s.reason = Some(why.clone());
        }
        Ended::Interrupted => {
            s.status = RunStatus::Interrupted.as_str().into();
            s.reason = Some(format!(
                "stopped by a signal (Ctrl-C or SIGTERM) at t = {:.2} s of {:.2} s",
                s.sim_time_s, plan.sc.duration
            ));
        }
        Ended::Ran
            if plan.sc.survey.is_none()
                && s.tracking.first_contact_s.is_none()
                && s.holding_since_s.is_none() =>
        {
            s.status = RunStatus::NoContact.as_str().into();
            s.reason = Some(no_contact_reason(&plan.sc, s, rows));
        }
        Ended::Ran => {}
    }
    let Some(contact) = s.tracking.first_contact_s else {
        return;
    };
    let lost = without_coordinator_since(rows, contact);
    if let (Ended::Ran, None, Some(since)) = (ended, &plan.sc.survey, lost) {
        let end = rows.last().map_or(s.sim_time_s, |r| r.t);
        let share = (end - since) / (end - contact).max(f64::MIN_POSITIVE);
        let (how, cure) = lost_how(s, since, plan.restart_policy);
        s.status = RunStatus::Degraded.as_str().into();
        s.reason = Some(format!(
            "the fleet was without its coordinator from t = {since:.2} s{} to the end (t = {end:.2} s), \
             {:.0} % of the time after first contact; it tracked for {:.0} % of that time ({})",
            how,
            100.0 * share,
            100.0 * s.tracking_fraction.unwrap_or(f64::NAN),
            cure,
        ));
    }
}

/// How the coordinator was lost at `since`: its first fault from then on
/// (a hang is declared `--hang-timeout` after its last status; a death is
/// found up to a moment after it), and what would have brought it back.
fn lost_how(s: &Summary, since: f64, policy: RestartPolicy) -> (&'static str, String) {
    let kind = s
        .faults
        .iter()
        .filter(|f| f.target == "coordinator" && f.at_s >= since - 1.0)
        .find(|f| ["kill", "died", "hung"].contains(&f.kind.as_str()))
        .map(|f| f.kind.as_str());
    let restarts = matches!(
        (kind, policy),
        (_, RestartPolicy::OnFailure { .. }) | (Some("hung"), RestartPolicy::OnHang { .. })
    );
    let cure = match kind {
        _ if restarts => format!(
            "--restart-policy {}: the restart limit was reached",
            policy.describe()
        ),
        Some("kill") => "--restart-policy on-failure restarts a coordinator --kill killed".into(),
        Some("died") => "--restart-policy on-failure restarts a coordinator that dies".into(),
        Some("hung") => "--restart-policy on-hang, the default, restarts a hung coordinator".into(),
        _ => "its process was running: see coordinator.log".into(),
    };
    let how = match kind {
        Some("kill") => " (--kill)",
        Some("died") => " (it died)",
        Some("hung") => " (hung, killed by the watchdog)",
        _ => "",
    };
    (how, cure)
}

/// Since when the fleet has been without a coordinator's status at the end
/// of the run, after first contact (the world writes phase 0 on a tick
/// without a fresh one); `None` if the last row has one.
fn without_coordinator_since(rows: &[FormationRecord], contact: f64) -> Option<f64> {
    rows.iter()
        .rev()
        .take_while(|r| r.t >= contact && Phase::from_u32(r.phase).is_none())
        .last()
        .map(|r| r.t)
}

/// A survey that ran to its end is `completed` when it charted its last
/// level or spent its budget (`survey.ended` says which), and `degraded`
/// when the run's duration ended it first, the reason saying how far the
/// ladder got.
fn judge_survey(s: &mut Summary, ended: &Ended) {
    let Some(v) = &s.survey else {
        return;
    };
    let how = format!(
        "the survey charted {} of {} levels over {:.1} km",
        v.levels_done, v.levels_total, v.path_km
    );
    if matches!(ended, Ended::Ran) && v.ended == "duration" {
        s.status = RunStatus::Degraded.as_str().into();
        s.reason = Some(format!(
            "{how}: the run's duration ended it first (a longer --duration may finish it)"
        ));
    }
}

/// A vehicle that died unasked is found by the launcher when it next looks
/// (every 100 ms of wall time: in lockstep that can be seconds of simulated
/// time later). The world marked it dead at the tick it stopped answering:
/// `vehicles.csv`'s `alive` column. Each `died` fault of a vehicle moves to
/// the tick nearest the launcher's notice at which the world's view of that
/// vehicle went from alive to dead (usually before it; a tick after when the
/// launcher saw the process gone first).
fn died_when_the_world_saw_it(dir: &RunDir, faults: &[Fault], dt: f64) -> Vec<Fault> {
    let mut out = faults.to_vec();
    let wanted: Vec<usize> = faults
        .iter()
        .filter_map(|f| match (f.target, f.kind) {
            (Target::Vehicle(i), FaultKind::Died) => Some(i),
            _ => None,
        })
        .collect();
    if wanted.is_empty() {
        return out;
    }
    // Per vehicle: the times it went from alive to dead.
    let mut last_alive: std::collections::HashMap<usize, bool> = Default::default();
    let mut deaths: std::collections::HashMap<usize, Vec<f64>> = Default::default();
    let read = dir.for_each_vehicle(|r| {
        let id = r.row.id;
        if !wanted.contains(&id) {
            return;
        }
        let was = last_alive.insert(id, r.row.alive).unwrap_or(true);
        if was && !r.row.alive {
            deaths.entry(id).or_default().push(r.t);
        }
    });
    if let Err(e) = read {
        tracing::warn!(error = %e, "died faults keep the launcher's time");
        return out;
    }
    for f in out.iter_mut() {
        if let (Target::Vehicle(i), FaultKind::Died) = (f.target, f.kind) {
            // The world's record nearest the launcher's: the launcher may
            // see the process gone a tick before the world marks it dead,
            // or many ticks after.
            if let Some(t) = deaths.get(&i).and_then(|d| {
                d.iter()
                    .min_by(|a, b| (*a - f.at_s).abs().total_cmp(&(*b - f.at_s).abs()))
            }) {
                f.tick = (t / dt).round() as u64;
                f.at_s = *t;
            }
        }
    }
    out.sort_by(|a, b| a.at_s.total_cmp(&b.at_s));
    out
}

/// Why a run that ran to its end never came within the contact distance,
/// as far as its figures tell: how close it came, and where it stopped.
pub fn no_contact_reason(sc: &Scenario, s: &Summary, rows: &[FormationRecord]) -> String {
    let r = sc.formation.radius;
    let closest = match (s.tracking.closest_distance, s.tracking.closest_at_s) {
        (Some(d), Some(t)) => format!(
            "the formation's centre came within {d:.4} ({:.1} % of r_P) of the isocline at best, at t = {t:.2} s",
            100.0 * d / r
        ),
        _ => "the formation's centre never had a distance to the isocline (is the level in the field's range?)".into(),
    };
    let contact = format!(
        "contact is {:.4} (5 % of r_P) while keeping the polygon",
        0.05 * r
    );
    // Still closing in over the last tenth of the run?
    let n = rows.len();
    if rows.is_empty() {
        return format!("{closest}; {contact}");
    }
    let why = match (rows.last(), n.checked_sub(n / 10 + 1).and_then(|k| rows.get(k))) {
        (Some(last), _) if last.phase != Phase::Keeping as u32 => format!(
            "the polygon was not formed at the end (phase {})",
            Phase::from_u32(last.phase).map(|p| p.as_str()).unwrap_or("unknown")
        ),
        (Some(last), Some(earlier))
            if last.distance.is_finite()
                && earlier.distance.is_finite()
                && last.distance < earlier.distance - 0.01 * r =>
        {
            format!(
                "it was still closing in at the end ({:.4} → {:.4} over the last {:.1} s): a longer --duration may reach it",
                earlier.distance,
                last.distance,
                last.t - earlier.t
            )
        }
        _ => match sc.tracking.control {
            fleet_common::scenario::ControlForm::Paper => "it stopped closing in: with tracking.control = \"paper\" the level climb's speed depends on the field's units (β3); try tracking.control = \"unit-free\"".into(),
            fleet_common::scenario::ControlForm::UnitFree => "it stopped closing in: check that the level is in the field's range near the start, and the climb gains (tracking.climb_gain, tracking.climb_speed_max)".into(),
        },
    };
    format!("{closest}; {contact}; {why}")
}

/// `plot.svg`, `plot.png` and `tracking.svg` in the run directory.
fn write_plots(plan: &Plan, faults: &[Fault], s: &Summary) -> Result<(), RunError> {
    let vehicles = match faults
        .iter()
        .any(|f| matches!(f.target, Target::Vehicle(_)))
    {
        true => RunDir::new(&plan.out).read_vehicles()?,
        false => Vec::new(),
    };
    let truth = TrueIsocline::extract(&plan.terrain, plan.sc.level);
    let marks: Vec<fleet_plot::FaultMark> = faults
        .iter()
        .map(|f| fleet_plot::FaultMark {
            label: format!(
                "{} {}",
                f.target.label(),
                match f.kind {
                    FaultKind::Kill => "killed",
                    FaultKind::Restart => "restarted",
                    FaultKind::Cut => "cut off",
                    FaultKind::Reconnect => "reconnected",
                    FaultKind::Hung => "hung",
                    FaultKind::Died => "died",
                }
            ),
            t: f.at_s,
            at: match f.target {
                Target::Vehicle(id) => report::vehicle_position(&vehicles, id, f.at_s),
                _ => None,
            },
        })
        .collect();
    let title = format!(
        "{} — strategy {}, {} mode",
        plan.sc.name,
        plan.sc.tracking.strategy.as_str(),
        s.mode
    );
    fleet_plot::write_plots(&plan.out, &plan.terrain, &truth, &title, &marks)
        .map_err(RunError::from)
}
