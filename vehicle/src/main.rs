//! `vehicle --id K`: one vehicle's process (started by the launcher).

use clap::Parser;

#[derive(Parser)]
#[command(about = "One vehicle of an isocline-fleet (started by launch.sh)")]
struct Args {
    /// Vehicle id, 0-based.
    #[arg(long)]
    id: usize,
    #[command(flatten)]
    common: fleet_bus::process::ProcessArgs,
}

fn main() {
    fleet_bus::process::init_logging();
    let args = Args::parse();
    match fleet_vehicle::process::run(&args.common, args.id) {
        Ok(code) => std::process::exit(code),
        Err(e) => {
            eprintln!("vehicle {}: {e}", args.id);
            std::process::exit(2);
        }
    }
}
