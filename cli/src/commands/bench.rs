//! `bench`: throughput and latency, and the hidden peers it starts.

use fleet_launcher::options::{Link, Network};
use std::time::Duration;

/// `bench`'s options.
#[derive(clap::Args, Debug)]
pub(crate) struct BenchArgs {
    /// What to measure: the fleet's speed (the default); `survey`: the
    /// isocline survey against the lawnmower over seeds and terrains
    /// (docs/survey.md); `month`: 24 simulated days of 6 vehicles in
    /// lockstep over acoustic links, recorded, a vehicle killed and
    /// restarted: wall time and run-directory size (docs/long-missions.md);
    /// `step`: the coordinator's step at N = 5, 32 and 64, with the whole
    /// trace and with `tracking.trace_reach` (docs/long-missions.md);
    /// `ros2`: lockstep and realtime with the `--ros2` bridge over without
    /// (docs/ros2.md);
    /// `netcdf`: a 1° window of a file of GEBCO's shape loaded as terrain,
    /// its time and peak memory (docs/terrain.md).
    #[arg(value_enum)]
    what: Option<What>,
    /// A shorter run (speed: under a minute; survey: 3 seeds, no map-speed
    /// measurement; month: its first day).
    #[arg(long)]
    quick: bool,
    /// Survey: seeds a terrain.
    #[arg(long, default_value_t = 20)]
    seeds: usize,
    /// Survey: the terrains, among hills, strait-of-georgia, bank
    /// (default: all three).
    #[arg(long, value_delimiter = ',')]
    terrains: Vec<String>,
    /// Survey and month: where the runs and the report go (default:
    /// runs/bench-survey-<time>, runs/bench-month-<time>).
    #[arg(long, value_name = "DIR")]
    out: Option<std::path::PathBuf>,
    /// Survey: the lawnmower ladder's first lane spacing (default: a
    /// quarter of the region's shorter side; the search climbs from it
    /// while it passes, so a finer start only saves runs).
    #[arg(long, value_name = "D")]
    ladder_from: Option<f64>,
    /// Survey: runs at once.
    #[arg(long, default_value_t = 2)]
    jobs: usize,
    /// Compare the figures with their targets (docs/benchmarks.md);
    /// exit 1 if one is missed.
    #[arg(long)]
    check: bool,
    /// Measure only the cross-host latency: realtime runs on one host
    /// and split as SPEC (see the run's --hosts).
    #[arg(long, value_name = "SPEC")]
    hosts: Option<String>,
    /// The hosts' network.
    #[arg(long, value_enum, default_value_t = Network::Auto)]
    net: Network,
    /// The link tunnels to measure.
    #[arg(long, value_enum, default_value_t = Links::Isofl)]
    link: Links,
}

/// `bench WHAT`.
#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
enum What {
    Speed,
    Survey,
    Month,
    Step,
    Ros2,
    Netcdf,
}

/// `bench --link`: one tunnel or both.
#[derive(clap::ValueEnum, Debug, Clone, Copy)]
enum Links {
    Isofl,
    Upstream,
    Both,
}

/// A peer of the empty-fleet floor (`--role world`: the whole floor).
#[derive(clap::Args, Debug)]
pub(crate) struct SkeletonArgs {
    #[arg(long, default_value = "")]
    fleet: String,
    #[arg(long)]
    role: String,
    #[arg(long, default_value_t = 0)]
    id: usize,
    #[arg(long)]
    n: usize,
    #[arg(long, default_value_t = 4000)]
    ticks: u64,
    /// The coordinator's busy time per tick, ns (a stand-in for its
    /// step; at most 1 s)
    #[arg(long, default_value_t = 0)]
    step_ns: u64,
}

/// Runs the benchmarks; 1 if `--check` found a target missed.
pub(crate) fn run(a: &BenchArgs) -> i32 {
    match a.what {
        Some(What::Survey) => return survey(a),
        Some(What::Month) => return month(a),
        Some(What::Step) => return fleet_bench::run_step(a.quick),
        Some(What::Ros2) => return fleet_bench::run_ros2(a.quick),
        Some(What::Netcdf) => {
            return match fleet_bench::run_netcdf() {
                Ok(()) => 0,
                Err(e) => {
                    eprintln!("error: {e}");
                    1
                }
            }
        }
        _ => {}
    }
    match &a.hosts {
        None => fleet_bench::run(a.quick, a.check),
        Some(spec) => {
            let links: &[Link] = match a.link {
                Links::Isofl => &[Link::Isofl],
                Links::Upstream => &[Link::Upstream],
                Links::Both => &[Link::Isofl, Link::Upstream],
            };
            fleet_bench::run_hosts(a.quick, a.check, spec, a.net, links)
        }
    }
}

/// `bench survey`: 0 once the report is written.
fn survey(a: &BenchArgs) -> i32 {
    use fleet_campaign::survey::{default_out, run, SurveyBench};
    if let Some(d) = a.ladder_from.filter(|d| !(d.is_finite() && *d > 0.0)) {
        eprintln!("error: --ladder-from {d}: expected a lane spacing > 0 (field units)");
        return 2;
    }
    let root = fleet_launcher::hosts::project_root();
    let b = SurveyBench {
        seeds: if a.quick { 3 } else { a.seeds.max(1) },
        terrains: a.terrains.clone(),
        out: a.out.clone().unwrap_or_else(|| default_out(&root)),
        root,
        jobs: a.jobs.max(1),
        skip_map_speed: a.quick,
        ladder_from: a.ladder_from,
    };
    match run(&b) {
        Ok(_) => 0,
        Err(e) => {
            eprintln!("error: {e}");
            1
        }
    }
}

/// `bench month`: 0 once the run is measured.
fn month(a: &BenchArgs) -> i32 {
    let root = fleet_launcher::hosts::project_root();
    let out = a.out.clone().unwrap_or_else(|| {
        let t = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_secs());
        root.join("runs").join(format!("bench-month-{t}"))
    });
    match fleet_bench::run_month(&root, &out, a.quick) {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("error: {e}");
            1
        }
    }
}

/// One peer of the floor, or with `--role world` the floor itself.
pub(crate) fn skeleton(a: &SkeletonArgs) -> i32 {
    use fleet_launcher::placement::floor;
    let step = Duration::from_nanos(a.step_ns);
    if a.role != "world" {
        return floor::peer(&a.fleet, &a.role, a.id, a.n, step);
    }
    let name = Some(a.fleet.as_str()).filter(|f| !f.is_empty());
    match floor::run(name, a.n, a.ticks, step) {
        Ok(t) => {
            println!("{t:.0} ticks/s");
            0
        }
        Err(e) => {
            eprintln!("bench-skeleton: {e}");
            1
        }
    }
}
