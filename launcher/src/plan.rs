//! The plan of a run: everything resolved and checked before a single
//! process starts, so that any error is one line for the user.

use crate::fault::{parse_fault, Fault, FaultKind, Target};
use crate::hosts::{self, Layout};
use crate::options::{RunArgs, UsageError};
use crate::placement::{self, Cpus};
use crate::report;
use crate::resolve::{parse_lat_lon, resolve_scenario};
use crate::supervisor::policy::RestartPolicy;
use fleet_bus::ipc::Fleet;
use fleet_bus::process::TimeMode;
use fleet_common::scenario::Scenario;
use fleet_world::sim::{check_level, check_start};
use fleet_world::terrain::load_terrain;
use fleet_world::Terrain;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Everything checked before a single process starts.
pub struct Plan {
    pub sc: Scenario,
    pub terrain: Terrain,
    pub faults: Vec<Fault>,
    pub out: PathBuf,
    pub mode: String,
    pub time_mode: Option<TimeMode>,
    /// `--hosts`: which process runs on which host, and the link tunnel.
    pub layout: Option<Layout>,
    pub tunnel: Option<hosts::TunnelKind>,
    /// `--cpus` as asked, and the CPUs it resolved to (`None`: unpinned).
    pub cpus_requested: Cpus,
    pub cpus: Option<Vec<usize>>,
    /// The oldest measurement (seconds) `auto` reuses instead of measuring
    /// (`FLEET_PROBE_REUSE_S`, 300 by default; 0 always measures).
    pub probe_reuse_s: f64,
    /// What `auto` measured to choose `cpus`, once [`execute`] has.
    pub probe: Option<fleet_common::rundir::PlacementProbe>,
    /// `--hang-timeout` and `--restart-policy`.
    pub hang_timeout: Duration,
    pub restart_policy: RestartPolicy,
    /// The program, its command line and the start date, for the summary.
    pub provenance: fleet_common::rundir::Provenance,
}

/// Resolves and validates everything; any error is one line for the user.
pub fn plan(a: &RunArgs) -> Result<Plan, UsageError> {
    let (mut sc, _) = resolve_scenario(a)?;
    let terrain = load_terrain(&sc.terrain, Path::new("."))
        .map_err(|e| UsageError(format!("terrain: {e}")))?;
    fleet_world::current::load_scenario_grids(&sc, Path::new("."))
        .map_err(|e| UsageError(e.to_string()))?;
    // A start in degrees is put on the terrain's tangent plane.
    if let Some((s, [lat, lon])) = a
        .start
        .as_deref()
        .and_then(|s| parse_lat_lon(s, false).map(|ll| (s, ll)))
    {
        let plane = terrain.tangent_plane().ok_or_else(|| {
            UsageError(format!(
                "--start {s}: a start in degrees needs a terrain in longitude and latitude; \
                 `{}` is in its own units: give X,Y",
                terrain.name()
            ))
        })?;
        let (x, y) = plane.to_xy(lat, lon);
        sc.start.centre = [x, y];
    }
    check_level(&sc, &terrain)?;
    if a.start.as_deref() == Some("auto") {
        sc.start.centre = fleet_world::sim::auto_start(&sc, &terrain)?;
        tracing::info!(centre = ?sc.start.centre, "--start auto");
    }
    check_start(&sc, &terrain)?;
    let time_mode = match a.mode.as_str() {
        "reference" => None,
        m => Some(TimeMode::parse(m, a.speed).map_err(|e| UsageError(e.to_string()))?),
    };
    Fleet::new(&a.fleet).map_err(|e| UsageError(e.to_string()))?;
    let mut faults = Vec::new();
    for k in &a.kill {
        faults.push(parse_fault(k, FaultKind::Kill, &sc)?);
    }
    for r in &a.restart {
        faults.push(parse_fault(r, FaultKind::Restart, &sc)?);
    }
    for c in &a.cut {
        faults.push(parse_fault(c, FaultKind::Cut, &sc)?);
    }
    for c in &a.reconnect {
        faults.push(parse_fault(c, FaultKind::Reconnect, &sc)?);
    }
    // An empty --cpus from a struct literal means the default.
    let cpus_requested = match a.cpus.as_str() {
        "" => Cpus::Auto,
        s => Cpus::parse(s)?,
    };
    let cpus = cpus_requested.resolve();
    // Zero (a struct literal's default) means the default.
    let hang_s = match a.hang_timeout {
        0.0 => crate::supervisor::policy::DEFAULT_HANG_TIMEOUT_S,
        t => t,
    };
    let min_hang = fleet_bus::watchdog::MIN_HANG_TIMEOUT.as_secs_f64();
    if !(hang_s.is_finite() && (min_hang..=86_400.0).contains(&hang_s)) {
        return Err(UsageError(format!(
            "--hang-timeout {}: expected seconds between {min_hang} and 86400 (heartbeats come every {} ms)",
            a.hang_timeout,
            fleet_bus::watchdog::HEARTBEAT_PERIOD.as_millis()
        )));
    }
    let restart_policy = match a.restart_policy.as_str() {
        "" => RestartPolicy::Never,
        p => RestartPolicy::parse(p)?,
    };
    let layout = match &a.hosts {
        None => None,
        Some(spec) => Some(Layout::parse(spec, sc.vehicles)?),
    };
    let tunnel = match &layout {
        Some(_) => Some(hosts::TunnelKind::parse(&a.link)?),
        None => None,
    };
    if let Some(l) = &layout {
        if !matches!(a.net.as_str(), "auto" | "netns" | "loopback") {
            return Err(UsageError(format!(
                "--net {}: expected auto, netns or loopback",
                a.net
            )));
        }
        if time_mode.is_some_and(|t| matches!(t, TimeMode::Lockstep)) || time_mode.is_none() {
            return Err(UsageError(
                "--hosts runs the fleet in realtime mode only (add --mode realtime): across hosts a lockstep tick would wait out every link hiccup".into(),
            ));
        }
        if a.record {
            return Err(UsageError(
                "--record with --hosts is not supported: the recording and its replay assume one host's arrival order".into(),
            ));
        }
        for f in faults
            .iter()
            .filter(|f| matches!(f.kind, FaultKind::Cut | FaultKind::Reconnect))
        {
            if l.host_of(f.target) == 0 {
                return Err(UsageError(format!(
                    "--{} {}: it runs on the world's host, the hub of the link; cut another host",
                    f.kind.as_str(),
                    f.target.label()
                )));
            }
        }
    } else if faults
        .iter()
        .any(|f| matches!(f.kind, FaultKind::Cut | FaultKind::Reconnect))
    {
        return Err(UsageError(
            "--cut and --reconnect cut a host's link: they need --hosts".into(),
        ));
    }
    faults.sort_by_key(|f| f.tick);
    if time_mode.is_none()
        && faults
            .iter()
            .any(|f| f.kind == FaultKind::Restart || !matches!(f.target, Target::Vehicle(_)))
    {
        return Err(UsageError(
            "--mode reference simulates vehicle kills only (no processes to restart or kill)"
                .into(),
        ));
    }
    if time_mode.is_none() && a.record {
        return Err(UsageError(
            "--record records the fleet's bus: use --mode lockstep or realtime".into(),
        ));
    }
    let out = match &a.out {
        Some(o) => o.clone(),
        None => PathBuf::from("runs").join(format!("{}-{}", sc.name, report::timestamp())),
    };
    Ok(Plan {
        sc,
        terrain,
        faults,
        out,
        mode: a.mode.clone(),
        time_mode,
        layout,
        tunnel,
        cpus_requested,
        cpus,
        probe_reuse_s: placement::reuse_age_s(),
        probe: None,
        hang_timeout: Duration::from_secs_f64(hang_s),
        restart_policy,
        provenance: report::provenance(),
    })
}
