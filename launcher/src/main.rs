//! `fleet`: the launcher behind `launch.sh` (see `fleet --help`).

use clap::Parser;
use fleet_common::rundir::RunStatus;
use fleet_launcher::cli::{Cli, Sub};
use fleet_launcher::run::{execute, plan, Outcome};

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
        Some(Sub::BenchSkeleton { fleet, role, id, n }) => {
            std::process::exit(fleet_launcher::skeleton::peer(&fleet, &role, id, n))
        }
        Some(Sub::Compare(c)) => match fleet_launcher::compare::run(&c) {
            Ok(_) => std::process::exit(0),
            Err(e) => {
                eprintln!("error: {e}");
                std::process::exit(2);
            }
        },
        Some(Sub::Sweep(a)) => std::process::exit(fleet_launcher::sweep::main(&a)),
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
    let summary = || fleet_common::rundir::RunDir::new(&out).read_summary().ok();
    match execute(&cli.run, plan) {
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
