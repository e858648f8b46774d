//! Running a planned run: its run directory, its placement, and then the
//! fleet's processes under their supervisor or the in-process reference
//! loop.

use crate::error::{Outcome, RunError};
use crate::fault::Target;
use crate::finish::{finish_summary, Ended};
use crate::options::RunArgs;
use crate::placement::{self, with_cpus};
use crate::plan::Plan;
use crate::progress::Progress;
use crate::supervisor::run_fleet;
use fleet_common::rundir::RunDir;
use fleet_sim::{run_reference_to, Record, RefKill};

/// Runs a planned run to the end.
pub fn execute(a: &RunArgs, mut plan: Plan) -> Outcome {
    if std::fs::read_dir(&plan.out).is_ok_and(|mut d| d.next().is_some()) {
        return Outcome::Failed(RunError::OutNotEmpty(plan.out.clone()));
    }
    if let Err(source) = std::fs::create_dir_all(&plan.out) {
        return Outcome::Failed(RunError::CreateOut {
            path: plan.out.clone(),
            source,
        });
    }
    let scenario_file = match RunDir::new(&plan.out).write_scenario(&plan.sc) {
        Ok(p) => p,
        Err(e) => return Outcome::Failed(e.into()),
    };
    if plan
        .cpus_requested
        .measures(plan.time_mode, plan.sc.vehicles)
    {
        (plan.cpus, plan.probe) = placement::measure_auto(plan.sc.vehicles, plan.probe_reuse_s);
    }
    let show = !a.quiet && std::io::IsTerminal::is_terminal(&std::io::stderr());
    let run = || match plan.time_mode {
        None => run_ref(&plan, show),
        Some(tm) => run_fleet(a, &plan, tm, &scenario_file, show),
    };
    match with_cpus(plan.cpus.as_deref(), run) {
        Ok(Outcome::Failed(e @ RunError::FleetRunning { .. })) => {
            // Refused before anything started: take back the run
            // directory made for it (it holds only scenario.toml).
            let _ = std::fs::remove_file(&scenario_file);
            let _ = std::fs::remove_dir(&plan.out);
            Outcome::Failed(e)
        }
        Ok(o) => o,
        Err(source) => Outcome::Failed(RunError::Cpus {
            cpus: plan.cpus_requested.as_str(),
            source,
        }),
    }
}

fn run_ref(plan: &Plan, show: bool) -> Outcome {
    let kills: Vec<RefKill> = plan
        .faults
        .iter()
        .filter_map(|f| match f.target {
            Target::Vehicle(id) => Some(RefKill { id, tick: f.tick }),
            _ => None,
        })
        .collect();
    let mut prog = Progress::new(show, plan.sc.ticks(), plan.sc.dt);
    // SIGINT or SIGTERM (the bus's signal flag) ends the run early, its
    // files complete for the ticks it ran.
    let record = Record::Files(&plan.out, fleet_bus::ipc::termination_requested);
    let res = run_reference_to(
        &plan.sc,
        plan.terrain.clone(),
        record,
        &kills,
        |tick, _, d| {
            if tick % 100 == 0 {
                prog.update(tick, "", 0, Some(d))
            }
            true
        },
    )
    .map(|m| m.expect("the watch never stops the run"));
    prog.finish();
    match res {
        Ok(m) => {
            let ended = match m.status.as_str() {
                "interrupted" => Ended::Interrupted,
                _ => Ended::Ran,
            };
            match (finish_summary(plan, m, &[], None, None, &ended), ended) {
                (Err(e), Ended::Ran) => Outcome::Failed(e),
                (Err(e), _) => {
                    tracing::warn!(error = %e, "the summary of the stopped run is incomplete");
                    Outcome::Interrupted
                }
                (Ok(_), Ended::Ran) => Outcome::Completed(plan.out.clone()),
                (Ok(_), _) => Outcome::Interrupted,
            }
        }
        Err(e) => Outcome::Failed(RunError::Reference(e)),
    }
}
