//! The launcher's command line (docs/architecture.md, "Command line contract")
//! and how it resolves into one validated scenario.

use clap::builder::NonEmptyStringValueParser;
use clap::{Args, Parser, Subcommand};
use fleet_common::scenario::{Scenario, ScenarioError, Strategy, TerrainKind, BUILTIN_NAMES};
use std::path::{Path, PathBuf};

#[derive(Parser, Debug)]
#[command(
    name = "launch.sh",
    version,
    about = "Run an isocline-tracking fleet: one world, one coordinator and one process per vehicle over iceoryx2",
    args_conflicts_with_subcommands = true,
    allow_negative_numbers = true
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Sub>,
    #[command(flatten)]
    pub run: RunArgs,
}

#[derive(Subcommand, Debug)]
pub enum Sub {
    /// Measure throughput and latency (one JSON object per line).
    Bench {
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
        /// The hosts' network (auto | netns | loopback).
        #[arg(long, default_value = "auto")]
        net: String,
        /// The link tunnels to measure: isofl, upstream or both.
        #[arg(long, default_value = "isofl", value_name = "isofl|upstream|both")]
        link: String,
    },
    /// Run every strategy (the paper's three, bias-corrected, adaptive
    /// radius, gradient-kf) on the same scenarios and seeds; writes
    /// comparison.md and comparison.svg.
    Compare(super::compare::CompareArgs),
    /// Run a campaign: a base scenario over axes of scenario keys × seeds,
    /// in parallel; writes runs.csv, summary.csv and report.md
    /// (docs/campaigns.md). `sweep merge DIR... --out DIR` joins shards.
    Sweep(super::sweep::SweepArgs),
    /// Write RUN_DIR/run.mcap (for Foxglove) from a run directory's files
    /// (docs/live.md).
    ExportMcap {
        #[arg(value_name = "RUN_DIR")]
        run_dir: PathBuf,
        /// The files to read: auto (the CSVs, else bus.rec), csv, or bus
        /// (the recording of `--record`, which also has the reconstructed
        /// curve).
        #[arg(long, default_value = "auto", value_parser = ["auto", "csv", "bus"])]
        from: String,
    },
    /// A terminal monitor of a running fleet: its processes, the tick
    /// rate, the vehicles; exits when the fleet ends (docs/live.md).
    Top {
        /// The fleet's name (its --fleet).
        #[arg(long, default_value = "fleet")]
        fleet: String,
        /// How long to wait for the fleet to appear, s.
        #[arg(long, default_value_t = 10.0)]
        wait: f64,
    },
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
    BenchSkeleton {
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
    },
}

/// Options of a run; each also settable in a scenario file.
#[derive(Args, Debug, Clone, Default)]
pub struct RunArgs {
    /// A scenario TOML file, or a built-in name (paper-fig5a ... paper-fig6b).
    #[arg(long, value_name = "FILE|NAME")]
    pub scenario: Option<String>,
    /// Run directory (default runs/<scenario>-<time>).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Number of vehicles N.
    #[arg(long, value_name = "N")]
    pub vehicles: Option<usize>,
    /// Level c_d of the isocline to track.
    #[arg(long, value_name = "C")]
    pub level: Option<f64>,
    /// An ESRI ASCII grid (.asc) or a GeoTIFF (.tif, .tiff) to use as the terrain.
    #[arg(long, value_name = "FILE.asc")]
    pub terrain: Option<PathBuf>,
    /// Start centre of the fleet: `X,Y` in the terrain's units; on a grid
    /// in longitude and latitude `LAT,LON` in degrees marked with
    /// hemispheres or degree signs (`49.25N,123.6W`, `49.25°,-123.6°`); or
    /// `auto`: in water, a few formation radii off the isocline.
    #[arg(long, value_name = "X,Y|LAT,LON|auto", allow_hyphen_values = true)]
    pub start: Option<String>,
    /// Origin of the tangent plane a grid in longitude and latitude is
    /// projected onto, `LAT,LON` in degrees (default: the grid's centre).
    #[arg(long, value_name = "LAT,LON", allow_hyphen_values = true)]
    pub origin: Option<String>,
    /// Sets any scenario key (a dotted path: `tracking.beta1=0.5`,
    /// `formation.radius=80`), checked as in a scenario file; repeatable,
    /// applied in order after the scenario file and before the other options.
    #[arg(long = "set", value_name = "KEY=VALUE", allow_hyphen_values = true)]
    pub set: Vec<String>,
    /// Simulated duration, s.
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
    /// normal-tangent | sigmoid | lookahead | gradient-kf.
    #[arg(long)]
    pub strategy: Option<String>,
    /// on | off: trace the isocline of the interpolant minus its bias
    /// predicted by a local quadratic fit (any strategy).
    #[arg(long, value_name = "on|off")]
    pub bias_correction: Option<String>,
    /// Adaptive formation radius between MIN and MAX (field units).
    #[arg(long, value_name = "MIN,MAX")]
    pub adaptive_radius: Option<String>,
    /// lockstep | realtime | reference.
    #[arg(long, default_value = "lockstep")]
    pub mode: String,
    /// Realtime speed-up factor.
    #[arg(long, default_value_t = 1.0)]
    pub speed: f64,
    /// Seed of every random draw.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Fleet name: the iceoryx2 namespace (two fleets never mix).
    #[arg(long, default_value = "fleet")]
    pub fleet: String,
    /// SIGKILL process P (vehicle id, `coordinator` or `world`) at simulated time T.
    #[arg(long, value_name = "P@T")]
    pub kill: Vec<String>,
    /// Start a fresh process for P (vehicle id or `coordinator`) at simulated time T.
    #[arg(long, value_name = "P@T")]
    pub restart: Vec<String>,
    /// No progress line.
    #[arg(long)]
    pub quiet: bool,
    /// Record every message on the fleet's services to RUN_DIR/bus.rec
    /// (replay it with `coordinator --replay RUN_DIR/bus.rec`).
    #[arg(long)]
    pub record: bool,
    /// Serve the fleet live to Foxglove over WebSocket at ADDR (HOST:PORT
    /// or PORT; default 127.0.0.1:8765): a bridge process that only reads
    /// the fleet (docs/live.md).
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = "127.0.0.1:8765")]
    pub live: Option<String>,
    /// Also write RUN_DIR/run.mcap (for Foxglove) at the end of the run.
    #[arg(long)]
    pub mcap: bool,
    /// Split the fleet across hosts bridged by the iceoryx2 link over Zenoh:
    /// `split` (world and coordinator on one host, each vehicle on its own)
    /// or groups like `world+coordinator/0+1/2/each` (`/` between hosts,
    /// `+` within one; `each`: every vehicle not named, one host each).
    /// Realtime mode only.
    #[arg(long, value_name = "SPEC")]
    pub hosts: Option<String>,
    /// The hosts' network with --hosts: `netns` (a network namespace per
    /// host, veth links to the world's host), `loopback` (one network,
    /// separate iceoryx2 domains) or `auto` (netns where it can be set up).
    #[arg(long, default_value = "auto", value_name = "auto|netns|loopback", value_parser = NonEmptyStringValueParser::new())]
    pub net: String,
    /// The link tunnel with --hosts: `isofl` (tools/link-tunnel, upstream's
    /// engine discovering on a timer) or `upstream` (iox2-link-tunnel-zenoh).
    #[arg(long, default_value = "isofl", value_name = "isofl|upstream", value_parser = NonEmptyStringValueParser::new())]
    pub link: String,
    /// Where the fleet's processes run: `auto` (a lockstep fleet of up to
    /// 12 vehicles first times an empty fleet on one core and unpinned, and
    /// takes one core if it is at least 1.1x faster; otherwise unpinned),
    /// `all` (unpinned) or a list of CPUs such as `0` or `0,2-3`.
    #[arg(long, default_value = "auto", value_name = "auto|all|LIST", value_parser = NonEmptyStringValueParser::new())]
    pub cpus: String,
    /// Cut the host of P (vehicle id or `coordinator`) off the others at
    /// simulated time T (its link goes down; needs --hosts).
    #[arg(long, value_name = "P@T")]
    pub cut: Vec<String>,
    /// Reconnect the host of P at simulated time T (after a --cut).
    #[arg(long, value_name = "P@T")]
    pub reconnect: Vec<String>,
    /// Declare a process hung when it has neither sent a heartbeat nor
    /// died for this long (wall-clock seconds, at least 0.5); it is then
    /// killed and the fleet goes on as for a kill.
    #[arg(long, value_name = "S", default_value_t = crate::supervise::DEFAULT_HANG_TIMEOUT_S)]
    pub hang_timeout: f64,
    /// What happens to a vehicle or the coordinator that dies or hangs
    /// unasked: `never` (the fleet goes on without it; an exit with an
    /// error fails the run) or `on-failure[:MAX[/WINDOW]]` (restarted with
    /// backoff, at most MAX times within WINDOW s; default 5 in 60 s).
    #[arg(
        long,
        default_value = "never",
        value_name = "never|on-failure[:MAX[/WINDOW]]"
    )]
    pub restart_policy: String,
}

/// What a user got wrong, in one line.
#[derive(Debug, Clone, PartialEq)]
pub struct UsageError(pub String);

impl std::fmt::Display for UsageError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for UsageError {}

impl From<ScenarioError> for UsageError {
    fn from(e: ScenarioError) -> Self {
        UsageError(format!("scenario: {e}"))
    }
}

/// Who a fault is aimed at.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Target {
    Vehicle(usize),
    Coordinator,
    World,
}

impl Target {
    pub fn label(&self) -> String {
        match self {
            Target::Vehicle(i) => format!("vehicle-{i}"),
            Target::Coordinator => "coordinator".into(),
            Target::World => "world".into(),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FaultKind {
    Kill,
    Restart,
    /// The process's host loses its link to the others.
    Cut,
    /// The host's link comes back.
    Reconnect,
    /// The watchdog found the process hung and killed it.
    Hung,
    /// The process died unasked (killed from outside, or crashed).
    Died,
}

impl FaultKind {
    pub fn as_str(&self) -> &'static str {
        match self {
            FaultKind::Kill => "kill",
            FaultKind::Restart => "restart",
            FaultKind::Cut => "cut",
            FaultKind::Reconnect => "reconnect",
            FaultKind::Hung => "hung",
            FaultKind::Died => "died",
        }
    }

    /// True if the fault takes the target away (the others must notice).
    pub fn loses(&self) -> bool {
        matches!(
            self,
            FaultKind::Kill | FaultKind::Cut | FaultKind::Hung | FaultKind::Died
        )
    }
}

/// One scheduled fault.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fault {
    pub target: Target,
    pub kind: FaultKind,
    pub at_s: f64,
    pub tick: u64,
}

impl Fault {
    /// A fault on `target` at tick `tick` (simulated time `tick × dt`).
    pub fn at_tick(target: Target, kind: FaultKind, tick: u64, dt: f64) -> Fault {
        Fault {
            target,
            kind,
            at_s: tick as f64 * dt,
            tick,
        }
    }
}

/// Parses `P@T`.
pub fn parse_fault(spec: &str, kind: FaultKind, sc: &Scenario) -> Result<Fault, UsageError> {
    let flag = format!("--{}", kind.as_str());
    let (p, t) = spec.split_once('@').ok_or_else(|| {
        UsageError(format!(
            "{flag} {spec}: expected P@T, e.g. 2@30 or coordinator@40"
        ))
    })?;
    let target = match p {
        "coordinator" => Target::Coordinator,
        "world" => Target::World,
        id => {
            let i: usize = id.parse().map_err(|_| {
                UsageError(format!(
                    "{flag} {spec}: `{id}` is not a vehicle id, `coordinator` or `world`"
                ))
            })?;
            if i >= sc.vehicles {
                return Err(UsageError(format!(
                    "{flag} {spec}: vehicle {i} does not exist (the fleet has vehicles 0..{})",
                    sc.vehicles - 1
                )));
            }
            Target::Vehicle(i)
        }
    };
    if matches!(kind, FaultKind::Cut | FaultKind::Reconnect) && target == Target::World {
        return Err(UsageError(format!(
            "{flag} {spec}: the world's host is the hub of the link; cut a vehicle's or the coordinator's host"
        )));
    }
    if kind == FaultKind::Restart && target == Target::World {
        return Err(UsageError(format!(
            "{flag} {spec}: the world cannot be restarted (it owns the truth)"
        )));
    }
    let at_s: f64 = t
        .parse()
        .map_err(|_| UsageError(format!("{flag} {spec}: `{t}` is not a time in seconds")))?;
    if !(at_s.is_finite() && at_s >= 0.0 && at_s < sc.duration) {
        return Err(UsageError(format!(
            "{flag} {spec}: the time must be within the run, 0 ≤ T < {} s",
            sc.duration
        )));
    }
    let tick = (at_s / sc.dt).round().max(1.0) as u64;
    Ok(Fault::at_tick(target, kind, tick, sc.dt))
}

/// Parses `--adaptive-radius MIN,MAX` (0 < MIN ≤ MAX, finite); the
/// scenario's validation then checks MIN against the safety margin.
pub fn parse_adaptive_radius(r: &str) -> Result<[f64; 2], UsageError> {
    let v: Vec<Option<f64>> = r.split(',').map(|x| x.trim().parse::<f64>().ok()).collect();
    match v.as_slice() {
        [Some(lo), Some(hi)] if lo.is_finite() && hi.is_finite() && *lo > 0.0 && lo <= hi => {
            Ok([*lo, *hi])
        }
        _ => Err(UsageError(format!(
            "--adaptive-radius {r}: expected MIN,MAX with 0 < MIN ≤ MAX, e.g. --adaptive-radius 40,150"
        ))),
    }
}

/// Loads `--scenario` (a file if it exists or ends in `.toml`, else a
/// built-in name) and applies the command-line overrides; validates.
/// `LAT,LON` in degrees: each part a number with a hemisphere letter
/// (`49.25N`, `123.6W`) or a degree sign (`-123.6°`); with `plain`, bare
/// numbers too. `None` if `s` is not that.
pub fn parse_lat_lon(s: &str, plain: bool) -> Option<[f64; 2]> {
    let part = |p: &str, pos: char, neg: char| -> Option<f64> {
        let p = p.trim();
        let (body, sign, marked) = if let Some(b) = p.strip_suffix(pos) {
            (b, 1.0, true)
        } else if let Some(b) = p.strip_suffix(neg) {
            (b, -1.0, true)
        } else {
            (p, 1.0, false)
        };
        let (body, marked) = match body.trim().strip_suffix('°') {
            Some(b) => (b, true),
            None => (body.trim(), marked),
        };
        if !(marked || plain) {
            return None;
        }
        let v: f64 = body.trim().parse().ok()?;
        v.is_finite().then_some(sign * v)
    };
    let (lat, lon) = s.split_once(',')?;
    let lat = part(lat, 'N', 'S')?;
    let lon = part(lon, 'E', 'W')?;
    ((-90.0..=90.0).contains(&lat) && (-180.0..=360.0).contains(&lon)).then_some([lat, lon])
}

pub fn resolve_scenario(a: &RunArgs) -> Result<(Scenario, PathBuf), UsageError> {
    let (mut sc, base) = match a.scenario.as_deref() {
        // Your own terrain: the method's defaults (unit-free control, bias
        // correction), not the paper's reproduction of its figure 5(a).
        None if a.terrain.is_some() => {
            let name = a
                .terrain
                .as_deref()
                .and_then(Path::file_stem)
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_else(|| "terrain".into());
            (
                Scenario {
                    name,
                    ..Scenario::default()
                },
                PathBuf::from("."),
            )
        }
        None => (
            Scenario::builtin("paper-fig5a").expect("built-in"),
            PathBuf::from("."),
        ),
        Some(s) if s.ends_with(".toml") || Path::new(s).is_file() => {
            let text = std::fs::read_to_string(s)
                .map_err(|e| UsageError(format!("scenario file {s}: {e}")))?;
            let sc = Scenario::from_toml(&text)
                .map_err(|e| UsageError(format!("scenario file {s}: {e}")))?;
            let base = Path::new(s)
                .parent()
                .map(Path::to_path_buf)
                .unwrap_or_default();
            (sc, base)
        }
        Some(name) => (
            Scenario::builtin(name).ok_or_else(|| {
                UsageError(format!(
                    "--scenario {name}: no such file, and not a built-in scenario ({})",
                    BUILTIN_NAMES.join(", ")
                ))
            })?,
            PathBuf::from("."),
        ),
    };
    for kv in &a.set {
        let Some((key, value)) = kv.split_once('=') else {
            return Err(UsageError(format!(
                "--set {kv}: expected KEY=VALUE, e.g. --set tracking.beta1=0.5"
            )));
        };
        sc = sc
            .with_value(key.trim(), value.trim())
            .map_err(|e| UsageError(format!("--set {kv}: {e}")))?;
    }
    if let Some(n) = a.vehicles {
        sc.vehicles = n;
    }
    if let Some(c) = a.level {
        sc.level = c;
    }
    if let Some(d) = a.duration {
        sc.duration = d;
    }
    if let Some(s) = a.seed {
        sc.seed = s;
    }
    if let Some(s) = &a.strategy {
        sc.tracking.strategy = Strategy::parse(s).ok_or_else(|| {
            UsageError(format!(
                "--strategy {s}: expected normal-tangent, sigmoid, lookahead or gradient-kf"
            ))
        })?;
    }
    if let Some(b) = &a.bias_correction {
        sc.tracking.bias_correction = match b.as_str() {
            "on" => true,
            "off" => false,
            _ => {
                return Err(UsageError(format!(
                    "--bias-correction {b}: expected on or off"
                )))
            }
        };
    }
    if let Some(r) = &a.adaptive_radius {
        sc.formation.adaptive_radius = Some(parse_adaptive_radius(r)?);
    }
    if let Some(o) = &a.origin {
        let ll = parse_lat_lon(o, true).ok_or_else(|| {
            UsageError(format!(
                "--origin {o}: expected LAT,LON in degrees, e.g. --origin 49.25,-123.6"
            ))
        })?;
        sc.terrain.origin = Some(ll);
    }
    if let Some(s) = a
        .start
        .as_ref()
        .filter(|s| *s != "auto" && parse_lat_lon(s, false).is_none())
    {
        let xy: Vec<&str> = s.split(',').collect();
        let parsed: Vec<Option<f64>> = xy.iter().map(|v| v.trim().parse::<f64>().ok()).collect();
        match parsed.as_slice() {
            [Some(x), Some(y)] if x.is_finite() && y.is_finite() => sc.start.centre = [*x, *y],
            _ => {
                return Err(UsageError(format!(
                    "--start {s}: expected X,Y, e.g. --start -2300,-1100"
                )))
            }
        }
    }
    if let Some(t) = &a.terrain {
        sc.terrain.kind = TerrainKind::Grid;
        sc.terrain.file = Some(t.to_string_lossy().to_string());
    }
    // Terrain paths become absolute so every process finds the file.
    sc.resolve_current_files(&base);
    let base_for_file = if a.terrain.is_some() {
        PathBuf::from(".")
    } else {
        base
    };
    if let Some(f) = &sc.terrain.file {
        sc.terrain.file = Some(fleet_common::scenario::resolve_file(f, &base_for_file));
    }
    sc.validate()?;
    Ok((sc, PathBuf::from(".")))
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
