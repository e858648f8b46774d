//! The default command: one run of the fleet (or of the reference loop),
//! its progress, its result table and its exit status.

use fleet_common::rundir::{RunDir, RunStatus};
use fleet_launcher::live::Bridge;
use fleet_launcher::options::RunArgs;
use fleet_launcher::{execute, plan, Outcome, Plan};

/// Runs the fleet as `a` says; the exit status of the run.
pub(crate) fn run(a: &RunArgs) -> i32 {
    match plan(a) {
        Ok(p) => run_planned(a, p),
        Err(e) => {
            eprintln!("error: {e}");
            2
        }
    }
}

/// Runs a survey: as [`run`], but a scenario without a `[survey]` section
/// is a usage error.
pub(crate) fn run_survey(a: &RunArgs) -> i32 {
    match plan(a) {
        Ok(p) if p.sc.survey.is_some() => run_planned(a, p),
        Ok(p) => {
            eprintln!(
                "error: scenario {} has no [survey] section: add one (docs/survey.md) or give --levels A,B,C",
                p.sc.name
            );
            2
        }
        Err(e) => {
            eprintln!("error: {e}");
            2
        }
    }
}

/// Runs a planned run; the exit status.
fn run_planned(a: &RunArgs, plan: Plan) -> i32 {
    let out = plan.out.clone();
    // `--live`: the bridge listens before the fleet starts (a bad address
    // or a port in use stops here, before anything is created).
    let bridge = match live_bridge(a, &plan) {
        Ok(b) => b,
        Err(e) => {
            eprintln!("error: {e}");
            return 2;
        }
    };
    let ros2 = match ros2_bridge(a, &plan) {
        Ok(b) => b,
        Err(e) => {
            if let Some(b) = bridge {
                b.stop();
            }
            eprintln!("error: {e}");
            return 2;
        }
    };
    let outcome = execute(a, plan);
    let watched = bridge.is_some() || ros2.is_some();
    for b in [bridge, ros2].into_iter().flatten() {
        b.stop();
    }
    if watched {
        // The fleet's domain outlived the launcher's own clean-up while the
        // bridge's node was in it.
        if let Ok(f) = fleet_bus::ipc::Fleet::new(&a.fleet) {
            f.remove_domain_if_unused();
        }
    }
    if a.mcap && out.join(fleet_common::rundir::VEHICLES).is_file() {
        if let Err(e) = fleet_launcher::live::write_mcap(&out) {
            eprintln!("error: --mcap: {e}");
        }
    }
    if a.rosbag && out.join(fleet_common::rundir::VEHICLES).is_file() {
        if let Err(e) = fleet_launcher::live::write_rosbag(&out) {
            eprintln!("error: --rosbag: {e}");
        }
    }
    report(outcome, &out)
}

/// Starts the `--live` bridge for a planned run.
fn live_bridge(a: &RunArgs, plan: &Plan) -> Result<Option<Bridge>, String> {
    let Some(addr) = &a.live else {
        return Ok(None);
    };
    let addr = fleet_launcher::live::parse_addr(addr)?;
    if plan.time_mode.is_none() {
        return Err("--live serves the fleet's bus: use --mode lockstep or realtime".into());
    }
    if plan.layout.is_some() {
        return Err("--live with --hosts is not supported: the bridge reads one host's bus".into());
    }
    let b = Bridge::start(&a.fleet, addr, &plan.out)?;
    if !a.quiet {
        eprintln!(
            "live: ws://{} (Foxglove: open connection, Foxglove WebSocket)",
            b.addr
        );
    }
    Ok(Some(b))
}

/// Starts the `--ros2` bridge for a planned run.
fn ros2_bridge(a: &RunArgs, plan: &Plan) -> Result<Option<Bridge>, String> {
    let Some(domain) = &a.ros2 else {
        return Ok(None);
    };
    if plan.time_mode.is_none() {
        return Err("--ros2 publishes the fleet's bus: use --mode lockstep or realtime".into());
    }
    if plan.layout.is_some() {
        return Err("--ros2 with --hosts is not supported: the bridge reads one host's bus".into());
    }
    let domain = Some(domain.as_str()).filter(|d| !d.is_empty());
    let b = Bridge::start_ros2(&a.fleet, domain, &plan.out)?;
    if !a.quiet {
        eprintln!("ros2: publishing on ROS 2 domain {} (docs/ros2.md)", b.addr);
    }
    Ok(Some(b))
}

/// The result table and the exit status of how the run ended.
fn report(outcome: Outcome, out: &std::path::Path) -> i32 {
    let summary = || RunDir::new(out).read_summary().ok();
    match outcome {
        Outcome::Completed(dir) => match RunDir::new(&dir).read_summary() {
            Ok(s) => {
                fleet_launcher::report::print_table(&s, &dir);
                let status = RunStatus::parse(&s.status).unwrap_or(RunStatus::Completed);
                match (status, &s.reason) {
                    (RunStatus::NoContact, Some(why)) => eprintln!("no contact: {why}"),
                    (RunStatus::Degraded, Some(why)) => eprintln!("degraded: {why}"),
                    _ => {}
                }
                status.exit_code()
            }
            Err(e) => {
                eprintln!("error: {e}");
                println!("Results: {}", dir.display());
                0
            }
        },
        Outcome::Failed(why) if why.is_refusal() => {
            // Nothing ran: no summary of this run to point at (a directory
            // that was not empty holds another run's).
            eprintln!("error: {why}");
            2
        }
        Outcome::Failed(why) => {
            eprintln!("error: {why}");
            if summary().is_some() {
                eprintln!(
                    "the summary of what ran: {}",
                    out.join("summary.json").display()
                );
            }
            RunStatus::Failed.exit_code()
        }
        Outcome::Interrupted => {
            match summary() {
                Some(s) => {
                    fleet_launcher::report::print_table(&s, out);
                    eprintln!(
                        "interrupted: the fleet was stopped; the files of what ran are in {}",
                        out.display()
                    );
                }
                None => eprintln!("interrupted: the fleet was stopped"),
            }
            RunStatus::Interrupted.exit_code()
        }
    }
}
