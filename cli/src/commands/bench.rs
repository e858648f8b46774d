//! `bench`: throughput and latency, and the hidden peers it starts.

use fleet_launcher::options::{Link, Network};
use std::time::Duration;

/// `bench`'s options.
#[derive(clap::Args, Debug)]
pub(crate) struct BenchArgs {
    /// A shorter run (under a minute).
    #[arg(long)]
    quick: bool,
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
