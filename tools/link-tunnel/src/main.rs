//! `isofl-link-tunnel`: the iceoryx2 link over Zenoh of
//! `iox2-link-tunnel-zenoh` 0.10.0, built from the same library crates
//! (`iceoryx2-link`, `iceoryx2-link-tunnel`,
//! `iceoryx2-integrations-zenoh-link-carrier`), with one change.
//!
//! The upstream command runs a full discovery pass (list every service of
//! the domain, parse its configuration, check its nodes) on every wake-up,
//! before it moves any sample. A fleet ticking at 100 Hz wakes a tunnel a
//! few hundred times a second, so on two cores six tunnels spent most of
//! the machine on discovery and a sample took a whole tick to cross (p50
//! 11 ms). Here discovery runs on a timer (every 100 ms for the first 5 s
//! while the fleet starts, then every 5 s), every wake-up only propagates,
//! and a propagation pass also runs at least once a millisecond
//! (`--propagate-us`): woken by notifications alone, 8 to 24 % of the
//! samples waited for the next wake-up, a whole tick, in our measurements
//! (the cause is inside the wait set or the relays; the 1 ms pass bounds
//! the wait for about 3 % of a core per tunnel). Everything else (the
//! carrier, the relays, the allow list, the reactive wake) is upstream's.
//!
//! Usage: `isofl-link-tunnel -z ZENOH.json5 [--allow NAME]... [--listener
//! EVENT_SERVICE]... [--discover-ms MS] [--propagate-us US]`; the iceoryx2 domain comes from
//! `config/iceoryx2.toml` under the working directory, as upstream.

use clap::Parser;
use core::time::Duration;
use iceoryx2::port::listener::Listener;
use iceoryx2::prelude::*;
use iceoryx2::service::service_name::ServiceName;
use iceoryx2_integrations_zenoh_link_carrier::ZenohCarrier;
use iceoryx2_link::Link;
use iceoryx2_link_backend::AllowList;
use iceoryx2_link_tunnel::Tunnel;
use iceoryx2_log::{info, set_log_level_from_env_or, warn, LogLevel};
use std::time::Instant;

const ORIGIN: &str = "isofl-link-tunnel";

#[derive(Parser)]
#[command(
    name = "isofl-link-tunnel",
    about = "The iceoryx2 link over Zenoh (upstream 0.10.0 engine), discovering on a timer"
)]
struct Cli {
    /// Path to a zenoh configuration file.
    #[arg(short, long, value_name = "PATH")]
    zenoh_config: String,
    /// Bridge services whose names match this wildcard pattern (repeatable;
    /// all services when omitted).
    #[arg(short, long = "allow", value_name = "SERVICE")]
    allow: Vec<String>,
    /// Also wake when this iceoryx2 event service fires (repeatable).
    #[arg(long, value_name = "EVENT_SERVICE")]
    listener: Vec<String>,
    /// Discovery period while services or peers change, ms.
    #[arg(long, default_value_t = 100)]
    discover_ms: u64,
    /// Also propagate at least this often, µs (0: only on wake-ups).
    #[arg(long, default_value_t = 1000)]
    propagate_us: u64,
    /// Discovery period after the first 5 s, ms.
    #[arg(long, default_value_t = 5000)]
    settled_discover_ms: u64,
}

type ZenohLink = Link<ipc::Service, Tunnel<ZenohCarrier>>;

fn main() -> anyhow::Result<()> {
    set_log_level_from_env_or(LogLevel::Info);
    let cli = Cli::parse();
    info!(from ORIGIN, "Starting isofl-link-tunnel (iceoryx2 link 0.10.0 over zenoh)");
    let mut link = open_link(&cli)?;
    let wake = link
        .listener()
        .map_err(|e| anyhow::anyhow!("cannot create the tunnel's wake listener: {e:?}"))?;
    let user = user_listeners(&link, &cli.listener)?;
    let period = Duration::from_millis(cli.discover_ms.max(1));
    let settled = Duration::from_millis(cli.settled_discover_ms.max(cli.discover_ms).max(1));
    let waitset = WaitSetBuilder::new()
        .create::<ipc::Service>()
        .map_err(|e| anyhow::anyhow!("cannot create the wait set: {e:?}"))?;
    let _interval = waitset
        .attach_interval(period)
        .map_err(|e| anyhow::anyhow!("cannot attach the discovery interval: {e:?}"))?;
    let _tick = match cli.propagate_us {
        0 => None,
        us => Some(
            waitset
                .attach_interval(Duration::from_micros(us))
                .map_err(|e| anyhow::anyhow!("cannot attach the propagation interval: {e:?}"))?,
        ),
    };
    let _wake = waitset
        .attach_notification(&wake)
        .map_err(|e| anyhow::anyhow!("cannot attach the wake listener: {e:?}"))?;
    let mut guards = Vec::new();
    for l in &user {
        guards.push(
            waitset
                .attach_notification(l)
                .map_err(|e| anyhow::anyhow!("cannot attach a listener: {e:?}"))?,
        );
    }
    info!(from ORIGIN, "Tunnel started; discovery every {} ms", period.as_millis());
    let mut discovery = Discovery::new(period, settled);
    waitset
        .wait_and_process(|_| {
            if let Err(e) = wake.try_wait(|_| {}) {
                warn!(from ORIGIN, "Draining the wake listener failed: {:?}", e);
            }
            drain(&user);
            discovery.run_if_due(&mut link);
            if let Err(e) = link.propagate() {
                warn!(from ORIGIN, "Propagation failed: {}", e);
            }
            CallbackProgression::Continue
        })
        .map_err(|e| anyhow::anyhow!("the wait set failed: {e:?}"))?;
    info!(from ORIGIN, "Tunnel stopped");
    Ok(())
}

/// The link of this host's iceoryx2 domain (from the global config) over
/// the Zenoh carrier of `cli.zenoh_config`, bridging only the services
/// `cli.allow` admits when it names any.
fn open_link(cli: &Cli) -> anyhow::Result<ZenohLink> {
    let config = iceoryx2::config::Config::global_config();
    let zenoh_config = zenoh::Config::from_file(&cli.zenoh_config)
        .map_err(|e| anyhow::anyhow!("cannot read the zenoh config {}: {e}", cli.zenoh_config))?;
    let node = NodeBuilder::new()
        .config(config)
        .create::<ipc::Service>()
        .map_err(|e| anyhow::anyhow!("cannot create the tunnel's node: {e:?}"))?;
    let carrier = ZenohCarrier::create(zenoh_config)
        .map_err(|e| anyhow::anyhow!("cannot create the zenoh carrier: {e:?}"))?;
    let mut link: ZenohLink = Link::new(node, Tunnel::new(carrier, config));
    if !cli.allow.is_empty() {
        info!(from ORIGIN, "Allowing {:?}", cli.allow);
        let allow = AllowList::new(&cli.allow);
        link = link.with_filter(move |name: &ServiceName| allow.admits(name.as_str()));
    }
    Ok(link)
}

/// A listener on each event service of `names` (`--listener`), opened or
/// created on the link's node: their notifications wake the tunnel too.
fn user_listeners(
    link: &ZenohLink,
    names: &[String],
) -> anyhow::Result<Vec<Listener<ipc::Service>>> {
    let mut user: Vec<Listener<ipc::Service>> = Vec::new();
    for name in names {
        let sn = ServiceName::new(name)
            .map_err(|e| anyhow::anyhow!("invalid --listener {name}: {e:?}"))?;
        let service = link
            .node()
            .service_builder(&sn)
            .event()
            .open_or_create()
            .map_err(|e| anyhow::anyhow!("cannot open the event service {name}: {e:?}"))?;
        user.push(
            service
                .listener_builder()
                .create()
                .map_err(|e| anyhow::anyhow!("cannot listen on {name}: {e:?}"))?,
        );
        info!(from ORIGIN, "Listener: {:?}", name);
    }
    Ok(user)
}

/// Takes the pending notifications of the `--listener` listeners (they
/// only wake the tunnel).
fn drain(user: &[Listener<ipc::Service>]) {
    for l in user {
        if let Err(e) = l.try_wait(|_| {}) {
            warn!(from ORIGIN, "Draining a listener failed: {:?}", e);
        }
    }
}

/// When discovery runs. A discovery pass lists and parses every service of
/// the domain (a few milliseconds on a loaded machine) and delays the
/// samples waiting behind it: fast while the fleet starts (every `period`
/// for the first 5 s), then every `settled` (services of a running fleet
/// do not change; a host that comes back is found within that time).
struct Discovery {
    period: Duration,
    settled: Duration,
    started: Instant,
    last: Option<Instant>,
}

impl Discovery {
    /// Discovery from now on: the first wake-up runs it.
    fn new(period: Duration, settled: Duration) -> Discovery {
        Discovery {
            period,
            settled,
            started: Instant::now(),
            last: None,
        }
    }

    /// Runs a discovery pass of `link` if one is due.
    fn run_if_due(&mut self, link: &mut ZenohLink) {
        let due = if self.started.elapsed() < Duration::from_secs(5) {
            self.period
        } else {
            self.settled
        };
        if self.last.is_none_or(|t| t.elapsed() >= due) {
            if let Err(e) = link.discover() {
                warn!(from ORIGIN, "Discovery failed: {}", e);
            }
            self.last = Some(Instant::now());
        }
    }
}
