//! Watching a fleet, done by the bridge's binary (`fleet-bridge`): an MCAP
//! file or a rosbag2 directory of a run, and the terminal monitor.

use std::path::PathBuf;

/// `export-mcap`'s options.
#[derive(clap::Args, Debug)]
pub(crate) struct ExportMcapArgs {
    #[arg(value_name = "RUN_DIR")]
    run_dir: PathBuf,
    /// The files to read: auto (the CSVs, else bus.rec), csv, or bus
    /// (the recording of `--record`, which also has the reconstructed
    /// curve).
    #[arg(long, value_enum, default_value_t = From::Auto)]
    from: From,
}

/// `export-rosbag`'s options.
#[derive(clap::Args, Debug)]
pub(crate) struct ExportRosbagArgs {
    #[arg(value_name = "RUN_DIR")]
    run_dir: PathBuf,
    /// The bag's directory, which must not exist (default RUN_DIR/rosbag).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// The files to read, as for export-mcap.
    #[arg(long, value_enum, default_value_t = From::Auto)]
    from: From,
}

/// The files `export-mcap` and `export-rosbag` read.
#[derive(clap::ValueEnum, Debug, Clone, Copy)]
enum From {
    Auto,
    Csv,
    Bus,
}

impl From {
    fn as_str(self) -> &'static str {
        match self {
            From::Auto => "auto",
            From::Csv => "csv",
            From::Bus => "bus",
        }
    }
}

/// `top`'s options.
#[derive(clap::Args, Debug)]
pub(crate) struct TopArgs {
    /// The fleet's name (its --fleet).
    #[arg(long, default_value = "fleet")]
    fleet: String,
    /// How long to wait for the fleet to appear, s.
    #[arg(long, default_value_t = 10.0)]
    wait: f64,
}

pub(crate) fn export_mcap(a: &ExportMcapArgs) -> i32 {
    fleet_launcher::live::run_bridge(&[
        "export-mcap".as_ref(),
        a.run_dir.as_os_str(),
        "--from".as_ref(),
        a.from.as_str().as_ref(),
    ])
}

pub(crate) fn export_rosbag(a: &ExportRosbagArgs) -> i32 {
    let mut args: Vec<&std::ffi::OsStr> = vec![
        "export-rosbag".as_ref(),
        a.run_dir.as_os_str(),
        "--from".as_ref(),
        a.from.as_str().as_ref(),
    ];
    if let Some(out) = &a.out {
        args.extend(["--out".as_ref(), out.as_os_str()]);
    }
    fleet_launcher::live::run_bridge(&args)
}

pub(crate) fn top(a: &TopArgs) -> i32 {
    let wait = a.wait.to_string();
    fleet_launcher::live::run_bridge(&[
        "top".as_ref(),
        "--fleet".as_ref(),
        a.fleet.as_ref(),
        "--wait".as_ref(),
        wait.as_ref(),
    ])
}
