//! `fleet`: the command behind `launch.sh` (see `fleet --help`). Each
//! subcommand is a file of [`commands`] that reads its arguments and calls
//! a library: one run ([`fleet_launcher`]), campaigns ([`fleet_campaign`]),
//! benchmarks ([`fleet_bench`]); watching a fleet is the bridge's binary.

mod commands;

use clap::{Parser, Subcommand};
use fleet_launcher::options::RunArgs;

#[derive(Parser, Debug)]
#[command(
    name = "launch.sh",
    version,
    about = "Run an isocline-tracking fleet: one world, one coordinator and one process per vehicle over iceoryx2",
    args_conflicts_with_subcommands = true,
    allow_negative_numbers = true
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Sub>,
    #[command(flatten)]
    run: RunArgs,
}

#[derive(Subcommand, Debug)]
enum Sub {
    /// A survey mission: chart a ladder of isobaths (or mow lanes) and map
    /// the seabed; writes chart.geojson, map.tif, map.png, survey.csv
    /// (docs/survey.md).
    Survey(Box<commands::survey::SurveyArgs>),
    /// Measure throughput and latency (one JSON object per line).
    Bench(commands::bench::BenchArgs),
    /// Run every strategy (the paper's three, bias-corrected, adaptive
    /// radius, gradient-kf) on the same scenarios and seeds; writes
    /// comparison.md and comparison.svg.
    Compare(fleet_campaign::compare::CompareArgs),
    /// Run a campaign: a base scenario over axes of scenario keys × seeds,
    /// in parallel; writes runs.csv, summary.csv and report.md
    /// (docs/campaigns.md). `sweep merge DIR... --out DIR` joins shards.
    Sweep(fleet_campaign::sweep::SweepArgs),
    /// Write RUN_DIR/run.mcap (for Foxglove) from a run directory's files
    /// (docs/live.md).
    ExportMcap(commands::watch::ExportMcapArgs),
    /// Write a rosbag2 directory (metadata.yaml + MCAP, CDR; default
    /// RUN_DIR/rosbag) of standard ROS 2 messages from a run directory's
    /// files (docs/ros2.md).
    ExportRosbag(commands::watch::ExportRosbagArgs),
    /// A terminal monitor of a running fleet: its processes, the tick
    /// rate, the vehicles; exits when the fleet ends (docs/live.md).
    Top(commands::watch::TopArgs),
    /// The echo peer of the bench's round-trip measurement.
    #[command(hide = true)]
    BenchEcho {
        #[arg(long)]
        fleet: String,
    },
    /// A peer of the bench's empty-fleet floor measurement, or with
    /// `--role world` the whole floor for `--ticks` ticks (its ticks/s on
    /// stdout; for profiling the floor by itself).
    #[command(hide = true)]
    BenchSkeleton(commands::bench::SkeletonArgs),
}

fn main() {
    fleet_bus::process::init_logging_with("warn");
    let cli = commands::parse::<Cli>();
    let code = match cli.command {
        None => commands::run::run(&cli.run),
        Some(Sub::Survey(a)) => commands::survey::run(&a),
        Some(Sub::Bench(a)) => commands::bench::run(&a),
        Some(Sub::BenchEcho { fleet }) => fleet_bench::echo(&fleet),
        Some(Sub::BenchSkeleton(a)) => commands::bench::skeleton(&a),
        Some(Sub::Compare(c)) => commands::campaign::compare(&c),
        Some(Sub::Sweep(a)) => fleet_campaign::sweep::main(&a),
        Some(Sub::ExportMcap(a)) => commands::watch::export_mcap(&a),
        Some(Sub::ExportRosbag(a)) => commands::watch::export_rosbag(&a),
        Some(Sub::Top(a)) => commands::watch::top(&a),
    };
    std::process::exit(code);
}

#[cfg(test)]
mod tests {
    use super::Cli;
    use clap::Parser;

    /// An empty `--cpus` (of a run or a sweep), `--net` or `--link` is a
    /// usage error naming the option, not a silent default.
    #[test]
    fn empty_placement_and_network_options_are_refused() {
        for argv in [
            &["fleet", "--cpus", ""][..],
            &["fleet", "--net", ""],
            &["fleet", "--link", ""],
            &["fleet", "sweep", "--cpus", ""],
        ] {
            let opt = argv[argv.len() - 2];
            let e = Cli::try_parse_from(argv).unwrap_err();
            assert_eq!(e.kind(), clap::error::ErrorKind::InvalidValue, "{opt}");
            assert!(e.to_string().contains(opt), "{opt}: {e}");
        }
        let ok = Cli::try_parse_from(["fleet", "--cpus", "all"]).unwrap();
        assert_eq!(ok.run.cpus, "all");
    }
}
