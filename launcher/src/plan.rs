//! The plan of a run: everything resolved and checked before a single
//! process starts, so that any error is one line for the user.

use crate::fault::{parse_fault, Fault, FaultKind, Target};
use crate::hosts::{self, Layout};
use crate::options::{Link, Mode, RunArgs, UsageError};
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
#[derive(Debug)]
pub struct Plan {
    pub sc: Scenario,
    pub terrain: Terrain,
    pub faults: Vec<Fault>,
    pub out: PathBuf,
    pub mode: Mode,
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
    let (sc, terrain) = place(a)?;
    let time_mode = match a.mode {
        Mode::Reference => None,
        m => Some(TimeMode::parse(m.as_str(), a.speed).map_err(|e| UsageError(e.to_string()))?),
    };
    Fleet::new(&a.fleet).map_err(|e| UsageError(e.to_string()))?;
    let mut faults = faults(a, &sc)?;
    faults.sort_by_key(|f| f.tick);
    // An empty --cpus from a struct literal means the default.
    let cpus_requested = match a.cpus.as_str() {
        "" => Cpus::Auto,
        s => Cpus::parse(s)?,
    };
    let cpus = cpus_requested.resolve();
    let (hang_timeout, restart_policy) = supervision(a)?;
    let layout = hosts_layout(a, &sc, time_mode, &faults)?;
    let tunnel = layout.as_ref().map(|_| match a.link {
        Link::Isofl => hosts::TunnelKind::Fleet,
        Link::Upstream => hosts::TunnelKind::Upstream,
    });
    if time_mode.is_none() {
        check_reference(a, &faults)?;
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
        mode: a.mode,
        time_mode,
        layout,
        tunnel,
        cpus_requested,
        cpus,
        probe_reuse_s: placement::reuse_age_s(),
        probe: None,
        hang_timeout,
        restart_policy,
        provenance: report::provenance(),
    })
}

/// The scenario on its terrain: the terrain and the current grids loaded, a
/// start in degrees put on the terrain's tangent plane (or `auto` found in
/// water), the level and the start checked against the field.
fn place(a: &RunArgs) -> Result<(Scenario, Terrain), UsageError> {
    let mut sc = resolve_scenario(a)?;
    let terrain = load_terrain(&sc.terrain, Path::new("."))
        .map_err(|e| UsageError(format!("terrain: {e}")))?;
    fleet_world::current::load_scenario_grids(&sc, Path::new("."))
        .map_err(|e| UsageError(e.to_string()))?;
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
    crate::survey::plan::plan(&mut sc, &terrain)?;
    check_level(&sc, &terrain)?;
    if a.start.as_deref() == Some("auto") {
        sc.start.centre = fleet_world::sim::auto_start(&sc, &terrain)?;
        tracing::info!(centre = ?sc.start.centre, "--start auto");
    }
    check_start(&sc, &terrain)?;
    Ok((sc, terrain))
}

/// `--kill`, `--restart`, `--cut` and `--reconnect`, in that order.
fn faults(a: &RunArgs, sc: &Scenario) -> Result<Vec<Fault>, UsageError> {
    let kinds = [
        (&a.kill, FaultKind::Kill),
        (&a.restart, FaultKind::Restart),
        (&a.cut, FaultKind::Cut),
        (&a.reconnect, FaultKind::Reconnect),
    ];
    let mut faults = Vec::new();
    for (specs, kind) in kinds {
        for s in specs {
            faults.push(parse_fault(s, kind, sc)?);
        }
    }
    Ok(faults)
}

/// `--hang-timeout` and `--restart-policy`.
fn supervision(a: &RunArgs) -> Result<(Duration, RestartPolicy), UsageError> {
    // Zero (a struct literal's default) means the default.
    let hang_s = match a.hang_timeout {
        0.0 => crate::options::DEFAULT_HANG_TIMEOUT_S,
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
    // Options built in code (campaigns, benchmarks) without a policy get
    // the command line's default.
    let restart_policy = match a.restart_policy.as_str() {
        "" => RestartPolicy::parse("on-hang")?,
        p => RestartPolicy::parse(p)?,
    };
    Ok((Duration::from_secs_f64(hang_s), restart_policy))
}

/// `--hosts`: which process runs on which host, in realtime only, without
/// `--record`; a cut or a reconnect needs it and must not aim at the
/// world's host.
fn hosts_layout(
    a: &RunArgs,
    sc: &Scenario,
    time_mode: Option<TimeMode>,
    faults: &[Fault],
) -> Result<Option<Layout>, UsageError> {
    let cuts = || {
        faults
            .iter()
            .filter(|f| matches!(f.kind, FaultKind::Cut | FaultKind::Reconnect))
    };
    let Some(spec) = &a.hosts else {
        if cuts().next().is_some() {
            return Err(UsageError(
                "--cut and --reconnect cut a host's link: they need --hosts".into(),
            ));
        }
        return Ok(None);
    };
    let l = Layout::parse(spec, sc.vehicles)?;
    if !matches!(time_mode, Some(TimeMode::Realtime { .. })) {
        return Err(UsageError(
            "--hosts runs the fleet in realtime mode only (add --mode realtime): across hosts a lockstep tick would wait out every link hiccup".into(),
        ));
    }
    if a.record {
        return Err(UsageError(
            "--record with --hosts is not supported: the recording and its replay assume one host's arrival order".into(),
        ));
    }
    if let Some(f) = cuts().find(|f| l.host_of(f.target) == 0) {
        return Err(UsageError(format!(
            "--{} {}: it runs on the world's host, the hub of the link; cut another host",
            f.kind.as_str(),
            f.target.label()
        )));
    }
    Ok(Some(l))
}

/// The reference loop simulates vehicle kills only, and has no bus to
/// record.
fn check_reference(a: &RunArgs, faults: &[Fault]) -> Result<(), UsageError> {
    if faults
        .iter()
        .any(|f| f.kind == FaultKind::Restart || !matches!(f.target, Target::Vehicle(_)))
    {
        return Err(UsageError(
            "--mode reference simulates vehicle kills only (no processes to restart or kill)"
                .into(),
        ));
    }
    if a.record {
        return Err(UsageError(
            "--record records the fleet's bus: use --mode lockstep or realtime".into(),
        ));
    }
    Ok(())
}
