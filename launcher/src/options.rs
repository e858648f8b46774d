//! The options of one run, each also a scenario key where it makes sense
//! (docs/architecture.md, "Command line contract"), and the error a user
//! can fix on the command line.

use clap::builder::NonEmptyStringValueParser;
use clap::Args;
use fleet_common::scenario::{ScenarioError, Strategy};
use std::path::PathBuf;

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
    /// An ESRI ASCII grid (.asc), a GeoTIFF (.tif, .tiff) or a NetCDF
    /// file (.nc) to use as the terrain.
    #[arg(long, value_name = "FILE.asc|FILE.tif|FILE.nc")]
    pub terrain: Option<PathBuf>,
    /// The variable of a NetCDF terrain that holds several.
    #[arg(long, value_name = "NAME")]
    pub var: Option<String>,
    /// Read only this rectangle of a NetCDF terrain: `LAT0,LON0,LAT1,LON1`
    /// in degrees on a grid in longitude and latitude, `X0,Y0,X1,Y1` in the
    /// file's units on a projected one.
    #[arg(long, value_name = "A,B,C,D", allow_hyphen_values = true)]
    pub window: Option<String>,
    /// The depth level of a NetCDF variable with several (the value of its
    /// depth coordinate).
    #[arg(long, value_name = "D", allow_hyphen_values = true)]
    pub depth: Option<f64>,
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
    /// The tracking strategy.
    #[arg(long, value_parser = parse_strategy, value_name = "normal-tangent|sigmoid|lookahead|gradient-kf")]
    pub strategy: Option<Strategy>,
    /// Trace the isocline of the interpolant minus its bias predicted by a
    /// local quadratic fit (any strategy).
    #[arg(long, value_enum)]
    pub bias_correction: Option<OnOff>,
    /// Adaptive formation radius between MIN and MAX (field units).
    #[arg(long, value_name = "MIN,MAX")]
    pub adaptive_radius: Option<String>,
    /// The time mode: lockstep (deterministic), realtime (on the wall
    /// clock) or reference (the in-process loop, no IPC).
    #[arg(long, value_enum, default_value_t = Mode::Lockstep)]
    pub mode: Mode,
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
    /// Write the rows of `vehicles.csv` and `formation.csv` (and the
    /// recording's accepted messages) every S simulated seconds, a whole
    /// number of ticks; the metrics still see every tick. Default: every
    /// tick for runs of up to 200,000 ticks, then about 200,000 ticks' rows
    /// (docs/long-missions.md). Sets `output.row_period`.
    #[arg(long, value_name = "S")]
    pub row_period: Option<f64>,
    /// Keep every tick's rows and recording, however long the run
    /// (`output.row_period = 0`, `output.record_period = 0`).
    #[arg(long, conflicts_with = "row_period")]
    pub every_tick: bool,
    /// Serve the fleet live to Foxglove over WebSocket at ADDR (HOST:PORT
    /// or PORT; default 127.0.0.1:8765): a bridge process that only reads
    /// the fleet (docs/live.md).
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = "127.0.0.1:8765")]
    pub live: Option<String>,
    /// Also write RUN_DIR/run.mcap (for Foxglove) at the end of the run.
    #[arg(long)]
    pub mcap: bool,
    /// Publish the fleet on ROS 2 over DDS on domain DOMAIN (0-232;
    /// default ROS_DOMAIN_ID, else 0): a bridge process `fleet-ros2` that
    /// only reads the fleet (docs/ros2.md).
    #[arg(long, value_name = "DOMAIN", num_args = 0..=1, default_missing_value = "")]
    pub ros2: Option<String>,
    /// Also write RUN_DIR/rosbag (a rosbag2 directory of ROS 2 messages,
    /// docs/ros2.md) at the end of the run.
    #[arg(long)]
    pub rosbag: bool,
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
    #[arg(long, value_enum, default_value_t = Network::Auto)]
    pub net: Network,
    /// The link tunnel with --hosts: `isofl` (tools/link-tunnel, upstream's
    /// engine discovering on a timer) or `upstream` (iox2-link-tunnel-zenoh).
    #[arg(long, value_enum, default_value_t = Link::Isofl)]
    pub link: Link,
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
    #[arg(long, value_name = "S", default_value_t = DEFAULT_HANG_TIMEOUT_S)]
    pub hang_timeout: f64,
    /// What happens to a vehicle or the coordinator that hangs, dies
    /// unasked or is killed by `--kill`: `on-hang` (the default: one the
    /// watchdog killed for hanging is restarted, deaths and `--kill` stay
    /// as they are), `never` (nothing is restarted; an exit with an error
    /// fails the run) or `on-failure` (all three are restarted). Restarts
    /// back off and stop at MAX within WINDOW s (`on-hang:MAX/WINDOW`,
    /// `on-failure:MAX/WINDOW`; default 5 in 60 s).
    #[arg(
        long,
        default_value = "on-hang",
        value_name = "on-hang|never|on-failure[:MAX[/WINDOW]]"
    )]
    pub restart_policy: String,
}

/// `--mode`.
#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Mode {
    /// Deterministic: the world advances when every live vehicle answered.
    #[default]
    Lockstep,
    /// On the wall clock, `--speed` × real time.
    Realtime,
    /// The same run in one process, no IPC.
    Reference,
}

impl Mode {
    /// As on the command line.
    pub fn as_str(self) -> &'static str {
        match self {
            Mode::Lockstep => "lockstep",
            Mode::Realtime => "realtime",
            Mode::Reference => "reference",
        }
    }
}

/// `--net`: the hosts' network with `--hosts`.
#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Network {
    /// A network namespace per host where it can be set up, else loopback.
    #[default]
    Auto,
    /// A network namespace per host, veth links to the world's host.
    Netns,
    /// One network, separate iceoryx2 domains.
    Loopback,
}

impl Network {
    /// As on the command line.
    pub fn as_str(self) -> &'static str {
        match self {
            Network::Auto => "auto",
            Network::Netns => "netns",
            Network::Loopback => "loopback",
        }
    }
}

/// `--link`: which build of the iceoryx2 link over Zenoh each host runs.
#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Link {
    /// The fleet's build (tools/link-tunnel): upstream's engine,
    /// discovering on a timer.
    #[default]
    Isofl,
    /// Upstream's `iox2-link-tunnel-zenoh`, discovering on every wake-up.
    Upstream,
}

impl Link {
    /// As on the command line.
    pub fn as_str(self) -> &'static str {
        match self {
            Link::Isofl => "isofl",
            Link::Upstream => "upstream",
        }
    }
}

/// `on` or `off`.
#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
pub enum OnOff {
    On,
    Off,
}

impl OnOff {
    pub fn is_on(self) -> bool {
        self == OnOff::On
    }
}

/// `--strategy`'s value, with the choices in its error.
fn parse_strategy(s: &str) -> Result<Strategy, String> {
    Strategy::parse(s)
        .ok_or_else(|| "expected normal-tangent, sigmoid, lookahead or gradient-kf".to_string())
}

/// The default `--hang-timeout`, s.
pub const DEFAULT_HANG_TIMEOUT_S: f64 = 2.0;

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
