//! `world`: the world process of a fleet (started by the launcher).

use clap::Parser;

#[derive(Parser)]
#[command(about = "The world process of an isocline-fleet (started by launch.sh)")]
struct Args {
    /// Lockstep ticks before which the world waits for the launcher to
    /// inject a fault (comma-separated).
    #[arg(long, value_delimiter = ',')]
    hold_ticks: Vec<u64>,
    /// Record every message on the fleet's services to RUN_DIR/bus.rec.
    #[arg(long)]
    record: bool,
    #[command(flatten)]
    common: fleet_bus::process::ProcessArgs,
}

fn main() {
    fleet_bus::process::init_logging();
    let args = Args::parse();
    let opts = fleet_world::process::WorldOptions {
        hold_ticks: args.hold_ticks,
        record: args.record,
    };
    match fleet_world::process::run(&args.common, &opts) {
        Ok(code) => std::process::exit(code),
        Err(e) => {
            eprintln!("world: {e}");
            std::process::exit(2);
        }
    }
}
