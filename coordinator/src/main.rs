//! `coordinator`: the coordinator process of a fleet (started by the
//! launcher), or, with `--replay`, a check of a recorded run.

use clap::Parser;
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    about = "The coordinator process of an isocline-fleet (started by launch.sh)",
    after_help = "Replay: `coordinator --replay RUN_DIR/bus.rec` re-runs the coordinator on a \
                  lockstep recording (`launch.sh --record`) and checks every status and setpoint \
                  against the recorded ones. Exit 0: matched; 1: a difference (tick and field \
                  printed); 2: the recording cannot be read or used."
)]
struct Args {
    /// A restarted coordinator: rebuild the state from the vehicles' reports.
    #[arg(long)]
    resume: bool,
    #[command(flatten)]
    common: fleet_bus::process::ProcessArgs,
}

/// `coordinator --replay FILE`.
#[derive(Parser)]
#[command(about = "Replay a lockstep bus recording and check every decision against it")]
struct ReplayArgs {
    /// The recording (`launch.sh --record` writes RUN_DIR/bus.rec).
    #[arg(long, value_name = "RUN_DIR/bus.rec")]
    replay: PathBuf,
}

fn main() {
    let replaying = std::env::args_os()
        .skip(1)
        .any(|a| a == "--replay" || a.to_string_lossy().starts_with("--replay="));
    if replaying {
        let r = ReplayArgs::parse();
        std::process::exit(replay(&r.replay));
    }
    let args = Args::parse();
    fleet_bus::process::init_logging();
    match fleet_coordinator::process::run(&args.common, args.resume) {
        Ok(code) => std::process::exit(code),
        Err(e) => {
            eprintln!("coordinator: {e}");
            std::process::exit(2);
        }
    }
}

fn replay(path: &std::path::Path) -> i32 {
    use fleet_coordinator::process::replay::{self, ReplayError};
    let started = std::time::Instant::now();
    match replay::replay(path) {
        Ok(s) => {
            println!(
                "replay matched on every tick: {} ticks ({}..={}) of {} recorded frames, \
                 {} coordinator restart(s), {} tick(s) cut short by a coordinator's death, \
                 {} decision(s) the world refused as late, {:.2} s",
                s.ticks,
                s.first_tick.unwrap_or(0),
                s.last_tick.unwrap_or(0),
                s.frames,
                s.restarts,
                s.cut_short,
                s.refused,
                started.elapsed().as_secs_f64()
            );
            0
        }
        Err(e @ ReplayError::Differs { .. }) => {
            eprintln!("coordinator: {e}");
            1
        }
        Err(e) => {
            eprintln!("coordinator: {e}");
            2
        }
    }
}
