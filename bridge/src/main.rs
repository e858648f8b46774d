//! `fleet-bridge`: watching a fleet (docs/live.md). The launcher runs it
//! for `--live`, `--mcap`, `export-mcap`, `--rosbag`, `export-rosbag` and
//! `top`.

use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::time::Duration;

#[derive(Parser, Debug)]
#[command(
    name = "fleet-bridge",
    version,
    about = "Watch a fleet: Foxglove bridge, MCAP, terminal monitor"
)]
struct Cli {
    #[command(subcommand)]
    command: Cmd,
}

#[derive(Subcommand, Debug)]
enum Cmd {
    /// Serve the fleet over the Foxglove WebSocket protocol.
    Live {
        #[arg(long)]
        fleet: String,
        /// HOST:PORT or PORT.
        #[arg(long, default_value = "127.0.0.1:8765")]
        addr: String,
        /// The run directory (its scenario and process logs).
        #[arg(long)]
        run_dir: PathBuf,
        /// Exit when this process is gone.
        #[arg(long)]
        parent: Option<u32>,
    },
    /// Write RUN_DIR/run.mcap from the run's files.
    ExportMcap {
        run_dir: PathBuf,
        /// Another output file.
        #[arg(long)]
        out: Option<PathBuf>,
        /// The files to read: auto (the CSVs, else bus.rec), csv or bus.
        #[arg(long, default_value = "auto")]
        from: fleet_bridge::export::Source,
    },
    /// Write a rosbag2 directory (default RUN_DIR/rosbag) from the run's
    /// files.
    ExportRosbag {
        run_dir: PathBuf,
        /// The bag's directory (must not exist).
        #[arg(long)]
        out: Option<PathBuf>,
        /// The files to read: auto (the CSVs, else bus.rec), csv or bus.
        #[arg(long, default_value = "auto")]
        from: fleet_bridge::export::Source,
    },
    /// A viewer that subscribes to everything and counts (for the bench).
    #[command(hide = true)]
    View {
        #[arg(long)]
        addr: String,
        #[arg(long)]
        seconds: f64,
    },
    /// A terminal monitor of a running fleet.
    Top {
        #[arg(long, default_value = "fleet")]
        fleet: String,
        /// How long to wait for the fleet to appear, s.
        #[arg(long, default_value_t = 10.0)]
        wait: f64,
    },
}

fn main() {
    fleet_bus::process::init_logging_with("warn");
    fleet_bus::ipc::init_iceoryx_logging();
    let cli = Cli::parse();
    let code = match cli.command {
        Cmd::Live {
            fleet,
            addr,
            run_dir,
            parent,
        } => match fleet_bridge::live::parse_addr(&addr) {
            Err(e) => {
                eprintln!("error: {e}");
                2
            }
            Ok(addr) => {
                let o = fleet_bridge::live::Options {
                    fleet,
                    addr,
                    run_dir,
                    parent,
                };
                let ready = |port: u16| {
                    use std::io::Write;
                    println!("{} {}:{port}", fleet_bridge::live::READY, addr.ip());
                    let _ = std::io::stdout().flush();
                };
                match fleet_bridge::live::run(&o, ready) {
                    Ok(()) => 0,
                    Err(e) => {
                        eprintln!("error: {e}");
                        2
                    }
                }
            }
        },
        Cmd::ExportMcap { run_dir, out, from } => {
            let out = out.unwrap_or_else(|| run_dir.join(fleet_bridge::export::MCAP_FILE));
            let r = fleet_bridge::export::export_from(&run_dir, &out, from);
            match r {
                Ok(e) => {
                    println!(
                        "{} ({} ticks, {} scenes)",
                        e.path.display(),
                        e.ticks,
                        e.scenes
                    );
                    0
                }
                Err(e) => {
                    eprintln!("error: {e}");
                    2
                }
            }
        }
        Cmd::ExportRosbag { run_dir, out, from } => {
            use fleet_bridge::ros2::bag;
            let out = out.unwrap_or_else(|| run_dir.join(bag::BAG_DIR));
            match bag::export_rosbag(&run_dir, &out, from) {
                Ok(w) => {
                    println!(
                        "{} ({} ticks, {} messages)",
                        w.dir.display(),
                        w.ticks,
                        w.messages
                    );
                    0
                }
                Err(e) => {
                    eprintln!("error: {e}");
                    2
                }
            }
        }
        Cmd::View { addr, seconds } => match fleet_bridge::viewer::watch(&addr, seconds) {
            Ok(n) => {
                println!("{n}");
                0
            }
            Err(e) => {
                eprintln!("error: {e}");
                2
            }
        },
        Cmd::Top { fleet, wait } => {
            if !(wait.is_finite() && wait >= 0.0) {
                eprintln!("error: --wait {wait}: expected seconds ≥ 0");
                2
            } else {
                fleet_bridge::top::run(
                    &fleet,
                    Duration::from_secs_f64(wait),
                    Duration::from_secs(2),
                )
            }
        }
    };
    std::process::exit(code);
}
