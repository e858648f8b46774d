//! `coordinator`: the coordinator process of a fleet (started by the launcher).

use clap::Parser;

#[derive(Parser)]
#[command(about = "The coordinator process of an isocline-fleet (started by launch.sh)")]
struct Args {
    /// A restarted coordinator: rebuild the state from the vehicles' reports.
    #[arg(long)]
    resume: bool,
    #[command(flatten)]
    common: fleet_common::process::ProcessArgs,
}

fn main() {
    fleet_common::process::init_logging();
    let args = Args::parse();
    match fleet_coordinator::process::run(&args.common, args.resume) {
        Ok(code) => std::process::exit(code),
        Err(e) => {
            eprintln!("coordinator: {e}");
            std::process::exit(2);
        }
    }
}
