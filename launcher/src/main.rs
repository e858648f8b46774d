//! `fleet`: the launcher behind `launch.sh` (see `fleet --help`).

use clap::Parser;
use fleet_common::rundir::RunStatus;
use fleet_launcher::cli::{Cli, Sub};
use fleet_launcher::run::{execute, plan, Outcome};
use std::time::Duration;

/// Starts the `--live` bridge for a planned run.
fn live_bridge(
    a: &fleet_launcher::cli::RunArgs,
    plan: &fleet_launcher::run::Plan,
) -> Result<Option<fleet_launcher::live::Bridge>, String> {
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
    let b = fleet_launcher::live::Bridge::start(&a.fleet, addr, &plan.out)?;
    if !a.quiet {
        eprintln!(
            "live: ws://{} (Foxglove: open connection, Foxglove WebSocket)",
            b.addr
        );
    }
    Ok(Some(b))
}

fn main() {
    fleet_common::process::init_logging_with("warn");
    let cli = Cli::parse();
    match cli.command {
        Some(Sub::Bench {
            quick,
            check,
            hosts: None,
            ..
        }) => std::process::exit(fleet_launcher::bench::run(quick, check)),
        Some(Sub::Bench {
            quick,
            check,
            hosts: Some(spec),
            net,
            link,
        }) => std::process::exit(fleet_launcher::bench::run_hosts(
            quick, check, &spec, &net, &link,
        )),
        Some(Sub::BenchEcho { fleet }) => std::process::exit(fleet_launcher::bench::echo(&fleet)),
        Some(Sub::BenchSkeleton {
            fleet,
            role,
            n,
            ticks,
            step_ns,
            ..
        }) if role == "world" => {
            let name = Some(fleet.as_str()).filter(|f| !f.is_empty());
            let step = Duration::from_nanos(step_ns);
            match fleet_launcher::skeleton::run(name, n, ticks, step) {
                Ok(t) => {
                    println!("{t:.0} ticks/s");
                    std::process::exit(0);
                }
                Err(e) => {
                    eprintln!("bench-skeleton: {e}");
                    std::process::exit(1);
                }
            }
        }
        Some(Sub::BenchSkeleton {
            fleet,
            role,
            id,
            n,
            step_ns,
            ..
        }) => std::process::exit(fleet_launcher::skeleton::peer(
            &fleet,
            &role,
            id,
            n,
            Duration::from_nanos(step_ns),
        )),
        Some(Sub::Compare(c)) => match fleet_launcher::compare::run(&c) {
            Ok(_) => std::process::exit(0),
            Err(e) => {
                eprintln!("error: {e}");
                std::process::exit(2);
            }
        },
        Some(Sub::Sweep(a)) => std::process::exit(fleet_launcher::sweep::main(&a)),
        Some(Sub::ExportMcap { run_dir, from }) => {
            std::process::exit(fleet_launcher::live::run_bridge(&[
                "export-mcap".as_ref(),
                run_dir.as_os_str(),
                "--from".as_ref(),
                from.as_ref(),
            ]))
        }
        Some(Sub::Top { fleet, wait }) => {
            let wait = wait.to_string();
            std::process::exit(fleet_launcher::live::run_bridge(&[
                "top".as_ref(),
                "--fleet".as_ref(),
                fleet.as_ref(),
                "--wait".as_ref(),
                wait.as_ref(),
            ]))
        }
        None => {}
    }
    let plan = match plan(&cli.run) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(2);
        }
    };
    let out = plan.out.clone();
    // `--live`: the bridge listens before the fleet starts (a bad address
    // or a port in use stops here, before anything is created).
    let bridge = match live_bridge(&cli.run, &plan) {
        Ok(b) => b,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(2);
        }
    };
    let outcome = execute(&cli.run, plan);
    if let Some(b) = bridge {
        b.stop();
        // The fleet's domain outlived the launcher's own clean-up while the
        // bridge's node was in it.
        if let Ok(f) = fleet_common::ipc::Fleet::new(&cli.run.fleet) {
            f.remove_domain_if_unused();
        }
    }
    if cli.run.mcap && out.join(fleet_common::rundir::VEHICLES).is_file() {
        match fleet_launcher::live::write_mcap(&out) {
            Ok(()) => {}
            Err(e) => eprintln!("error: --mcap: {e}"),
        }
    }
    let summary = || fleet_common::rundir::RunDir::new(&out).read_summary().ok();
    match outcome {
        Outcome::Completed(dir) => match fleet_common::rundir::RunDir::new(&dir).read_summary() {
            Ok(s) => {
                fleet_launcher::report::print_table(&s, &dir);
                let status = RunStatus::parse(&s.status).unwrap_or(RunStatus::Completed);
                if let (RunStatus::NoContact, Some(why)) = (status, &s.reason) {
                    eprintln!("no contact: {why}");
                }
                std::process::exit(status.exit_code());
            }
            Err(e) => {
                eprintln!("error: {e}");
                println!("Results: {}", dir.display());
            }
        },
        Outcome::Failed(why) if why.is_refusal() => {
            // Nothing ran: no summary of this run to point at (a directory
            // that was not empty holds another run's).
            eprintln!("error: {why}");
            std::process::exit(2);
        }
        Outcome::Failed(why) => {
            eprintln!("error: {why}");
            if summary().is_some() {
                eprintln!(
                    "the summary of what ran: {}",
                    out.join("summary.json").display()
                );
            }
            std::process::exit(RunStatus::Failed.exit_code());
        }
        Outcome::Interrupted => {
            match summary() {
                Some(s) => {
                    fleet_launcher::report::print_table(&s, &out);
                    eprintln!(
                        "interrupted: the fleet was stopped; the files of what ran are in {}",
                        out.display()
                    );
                }
                None => eprintln!("interrupted: the fleet was stopped"),
            }
            std::process::exit(RunStatus::Interrupted.exit_code());
        }
    }
}
