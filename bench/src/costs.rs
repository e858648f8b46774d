//! What watching and recording cost: the live bridge with a viewer, the
//! bus recording, acoustic links.

use super::*;

/// `run_one` with the live bridge serving the fleet, and with `viewer` a
/// viewer connected to it that subscribes to every channel.
pub(crate) fn run_watched(
    dir: &Path,
    tag: &str,
    sc: &Scenario,
    mode: Mode,
    viewer: bool,
) -> Result<Summary, BenchError> {
    let fleet = format!("bench-{}", std::process::id());
    let addr = std::net::SocketAddr::from(([127, 0, 0, 1], 0));
    let bridge = fleet_launcher::live::Bridge::start(&fleet, addr, &dir.join(tag))
        .map_err(|e| BenchError::Bridge(e.to_string()))?;
    let view = if viewer {
        let exe = fleet_launcher::procs::bin_dir().join(fleet_launcher::live::BRIDGE_BIN);
        let secs = (sc.duration + 30.0).to_string();
        Some(
            std::process::Command::new(exe)
                .args(["view", "--addr", &bridge.addr, "--seconds", &secs])
                .stdin(std::process::Stdio::null())
                .stdout(std::process::Stdio::null())
                .stderr(std::process::Stdio::null())
                .spawn()
                .map_err(|e| BenchError::Bridge(e.to_string()))?,
        )
    } else {
        None
    };
    // The bridge's node is in the fleet's domain until it stops: the run
    // is told it is watched, so it does not count that node as left over.
    let live = bridge.addr.clone();
    let r = run_one(dir, tag, sc, mode, |a| a.live = Some(live));
    // The bridge first: it closes its connections, and the viewer, seeing
    // the server go, ends by itself (killed first, it would leave the
    // bridge to log a connection reset without a closing handshake).
    bridge.stop();
    if let Some(mut v) = view {
        if !fleet_launcher::procs::wait_child(&mut v, Duration::from_secs(3)) {
            fleet_launcher::procs::stop_child(&mut v, Duration::from_secs(1));
        }
    }
    if let Ok(f) = fleet_bus::ipc::Fleet::new(&fleet) {
        f.remove_domain_if_unused();
    }
    r
}

/// `run_one` with the ROS 2 bridge (`fleet-ros2`) publishing the fleet on
/// ROS 2 domain `domain` (no subscriber: what the fleet pays is the
/// bridge's reading and its CPU).
pub(crate) fn run_ros2(
    dir: &Path,
    tag: &str,
    sc: &Scenario,
    mode: Mode,
    domain: &str,
) -> Result<Summary, BenchError> {
    let fleet = format!("bench-{}", std::process::id());
    let bridge = fleet_launcher::live::Bridge::start_ros2(&fleet, Some(domain), &dir.join(tag))
        .map_err(|e| BenchError::Bridge(e.to_string()))?;
    let d = domain.to_string();
    let r = run_one(dir, tag, sc, mode, |a| a.ros2 = Some(d));
    bridge.stop();
    if let Ok(f) = fleet_bus::ipc::Fleet::new(&fleet) {
        f.remove_domain_if_unused();
    }
    r
}

/// The ROS 2 bridge's cost: lockstep N = 5 with and without it (the
/// median of three alternated pairs' ratio of ticks/s), and realtime
/// N = 5 with and without it in `pairs` alternated pairs (the median of
/// the pairs' p99 latency ratios).
pub(crate) fn ros2_cost(
    dir: &Path,
    duration: f64,
    rt_secs: f64,
    pairs: usize,
) -> Result<(), BenchError> {
    // A domain of this process's own, away from the default 0.
    let domain = (100 + std::process::id() % 100).to_string();
    let sc = lockstep_scenario(5, duration);
    let (plain, with) = median_pair(|round| {
        let p = run_one(dir, &format!("noros2-{round}"), &sc, Mode::Lockstep, |_| {})?;
        let w = run_ros2(dir, &format!("ros2-{round}"), &sc, Mode::Lockstep, &domain)?;
        Ok((rate(&p), rate(&w)))
    })?;
    line("lockstep_ros2_ticks_per_s", Some(5), with, "ticks/s");
    line("lockstep_ros2_over_plain", Some(5), with / plain, "ratio");
    let rt = scenario(5, rt_secs);
    let p99 = |s: &Summary| latency(s).map_or(f64::NAN, |l| l.p99_us);
    let mut ratios = Vec::new();
    for round in 0..pairs {
        let plain = |dir: &Path| {
            let tag = format!("rt-noros2-{round}");
            run_one(dir, &tag, &rt, Mode::Realtime, |_| {})
        };
        let with = |dir: &Path| {
            let tag = format!("rt-ros2-{round}");
            run_ros2(dir, &tag, &rt, Mode::Realtime, &domain)
        };
        let (p, w) = if round % 2 == 0 {
            let p = plain(dir)?;
            (p, with(dir)?)
        } else {
            let w = with(dir)?;
            (plain(dir)?, w)
        };
        ratios.push(p99(&w) / p99(&p));
    }
    ratios.sort_by(f64::total_cmp);
    let median = fleet_common::stats::quantile(&ratios, 0.5);
    line(
        "realtime_latency_p99_ros2_over_plain",
        Some(5),
        median,
        "ratio",
    );
    line(
        "realtime_latency_p99_ros2_over_plain_min",
        Some(5),
        ratios[0],
        "ratio",
    );
    let max = ratios[ratios.len() - 1];
    line(
        "realtime_latency_p99_ros2_over_plain_max",
        Some(5),
        max,
        "ratio",
    );
    Ok(())
}

/// Realtime runs the viewer's cost is measured over: alternated pairs, in
/// the order plain-viewed, viewed-plain, … so that a drift of the host's
/// load over the minutes favours neither. Two identical plain runs of this
/// host's realtime fleet differ by up to a sixth in p99; two pairs did not
/// tell a tenth apart from that.
pub(crate) const VIEWER_PAIRS: usize = 6;

/// The live bridge's cost: lockstep N = 5 with and without it, in three
/// alternated pairs (the median pair's ratio of ticks/s), and realtime
/// N = 5 without it and with it serving a connected viewer, in
/// [`VIEWER_PAIRS`] alternated pairs (p99 sensor-to-command latency: the
/// median of the pairs' ratios, and their least and greatest).
pub(crate) fn live_cost(
    dir: &Path,
    duration: f64,
    rt_secs: f64,
    pairs: usize,
) -> Result<(), BenchError> {
    let sc = lockstep_scenario(5, duration);
    let (plain, live) = median_pair(|round| {
        let p = run_one(dir, &format!("nolive-{round}"), &sc, Mode::Lockstep, |_| {})?;
        let l = run_watched(dir, &format!("live-{round}"), &sc, Mode::Lockstep, false)?;
        Ok((rate(&p), rate(&l)))
    })?;
    line("lockstep_live_ticks_per_s", Some(5), live, "ticks/s");
    line("lockstep_live_over_plain", Some(5), live / plain, "ratio");
    let rt = scenario(5, rt_secs);
    let p99 = |s: &Summary| latency(s).map_or(f64::NAN, |l| l.p99_us);
    let mut lat = Vec::new();
    for round in 0..pairs {
        let plain = |dir: &Path| {
            run_one(
                dir,
                &format!("rt-nolive-{round}"),
                &rt,
                Mode::Realtime,
                |_| {},
            )
        };
        let viewed =
            |dir: &Path| run_watched(dir, &format!("rt-live-{round}"), &rt, Mode::Realtime, true);
        let (p, v) = if round % 2 == 0 {
            let p = plain(dir)?;
            (p, viewed(dir)?)
        } else {
            let v = viewed(dir)?;
            (plain(dir)?, v)
        };
        lat.push((p99(&p), p99(&v)));
    }
    let mut ratios: Vec<f64> = lat.iter().map(|(p, v)| v / p).collect();
    ratios.sort_by(f64::total_cmp);
    let mut viewed: Vec<f64> = lat.iter().map(|l| l.1).collect();
    viewed.sort_by(f64::total_cmp);
    line(
        "realtime_latency_p99_us_viewed",
        Some(5),
        fleet_common::stats::quantile(&viewed, 0.5),
        "us",
    );
    line(
        "realtime_latency_p99_viewed_over_plain",
        Some(5),
        fleet_common::stats::quantile(&ratios, 0.5),
        "ratio",
    );
    line(
        "realtime_latency_p99_viewed_over_plain_min",
        Some(5),
        ratios[0],
        "ratio",
    );
    line(
        "realtime_latency_p99_viewed_over_plain_max",
        Some(5),
        ratios[ratios.len() - 1],
        "ratio",
    );
    Ok(())
}

/// Three alternated pairs of runs (the machine is shared: a pair's two
/// runs see the same conditions): the pair whose ratio `b / a` is the
/// median, as (a, b).
pub(crate) fn median_pair(
    mut pair: impl FnMut(usize) -> Result<(f64, f64), BenchError>,
) -> Result<(f64, f64), BenchError> {
    let mut pairs = Vec::new();
    for round in 0..3 {
        pairs.push(pair(round)?);
    }
    pairs.sort_by(|a, b| (a.1 / a.0).total_cmp(&(b.1 / b.0)));
    Ok(pairs[1])
}

/// Lockstep N = 5 with and without `--record` (the median of three
/// alternated pairs), and the recording's size.
pub(crate) fn recording_cost(dir: &Path, duration: f64) -> Result<(), BenchError> {
    let sc = lockstep_scenario(5, duration);
    let mut bytes = 0u64;
    let (plain, rec) = median_pair(|round| {
        let p = run_one(dir, &format!("plain-{round}"), &sc, Mode::Lockstep, |_| {})?;
        let tag = format!("rec-{round}");
        let r = run_one(dir, &tag, &sc, Mode::Lockstep, |a| a.record = true)?;
        let file = dir.join(tag).join(fleet_common::rundir::BUS_RECORDING);
        bytes = std::fs::metadata(&file)
            .map_err(|source| BenchError::File { path: file, source })?
            .len();
        Ok((rate(&p), rate(&r)))
    })?;
    line("lockstep_recording_ticks_per_s", Some(5), rec, "ticks/s");
    line(
        "recording_cost_percent",
        Some(5),
        100.0 * (1.0 - rec / plain),
        "%",
    );
    line(
        "recording_bytes_per_tick",
        Some(5),
        bytes as f64 / sc.ticks() as f64,
        "bytes",
    );
    Ok(())
}

/// The AUV-scale scenario the link model is meant for.
pub(crate) fn auv_hills(ticks: u64) -> Scenario {
    let text = include_str!("../../scenarios/auv-hills.toml");
    let mut sc = Scenario::from_toml(text).expect("scenarios/auv-hills.toml loads");
    sc.duration = ticks as f64 * sc.dt;
    sc
}

/// The acoustic links' cost to the lockstep fleet: `auv-hills` N = 5 with
/// ideal links and with the acoustic model (a 6 s TDMA cycle, 10 % loss,
/// the coordinator on vehicle 0, as in docs/comms.md), the median of three
/// alternated pairs.
pub(crate) fn acoustic_cost(dir: &Path, ticks: u64) -> Result<(), BenchError> {
    let ideal = auv_hills(ticks);
    let mut acoustic = ideal.clone();
    let c = &mut acoustic.comms;
    c.model = fleet_common::scenario::LinkModelKind::Acoustic;
    c.coordinator = "vehicle-0".into();
    c.slot = 1.2;
    c.loss_p0 = 0.1;
    c.loss_max = 0.1;
    let (plain, linked) = median_pair(|round| {
        let p = run_one(
            dir,
            &format!("ideal-{round}"),
            &ideal,
            Mode::Lockstep,
            |_| {},
        )?;
        let a = run_one(
            dir,
            &format!("acoustic-{round}"),
            &acoustic,
            Mode::Lockstep,
            |_| {},
        )?;
        Ok((rate(&p), rate(&a)))
    })?;
    line("lockstep_acoustic_ticks_per_s", Some(5), linked, "ticks/s");
    line(
        "lockstep_acoustic_over_ideal",
        Some(5),
        linked / plain,
        "ratio",
    );
    Ok(())
}
