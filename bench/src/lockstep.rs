//! Lockstep throughput at every placement, against the empty-fleet floor
//! and its ceiling with the coordinator's step, and the split of the
//! reference loop between the method and the rest.

use super::*;

/// The placements the bench compares: the name, `--cpus` and the CPUs it
/// resolves to in lockstep.
pub(crate) fn placements() -> Vec<(&'static str, Cpus)> {
    let first = fleet_launcher::placement::allowed_cpus()
        .first()
        .copied()
        .unwrap_or(0);
    vec![
        ("unpinned", Cpus::All),
        ("one-core", Cpus::List(vec![first])),
        ("auto", Cpus::Auto),
    ]
}

/// The empty-fleet floor of `n` vehicles at the placement the lockstep
/// run `s` used (the bench process plays the world, so it moves too).
pub(crate) fn floor_at(n: usize, s: &Summary, ticks: u64) -> Result<f64, BenchError> {
    floor_with_step_at(n, s, ticks, Duration::ZERO)
}

/// [`floor_at`] with the skeleton's coordinator busy for `step` per tick:
/// the ceiling of a fleet whose only work is its coordinator's step.
pub(crate) fn floor_with_step_at(
    n: usize,
    s: &Summary,
    ticks: u64,
    step: Duration,
) -> Result<f64, BenchError> {
    let pin = s.placement.as_ref().and_then(|p| p.cpus.clone());
    Ok(with_cpus(pin.as_deref(), || {
        fleet_launcher::placement::floor::run(None, n, ticks, step)
    })
    .map_err(BenchError::Spawn)??)
}

/// Runs per placement in [`lockstep_placements`], each with its floor.
pub(crate) const PLACEMENT_PAIRS: usize = 3;

/// Lockstep at each placement for N = 5 and 32: ticks/s, the floor at the
/// same placement, their ratio (the median of [`PLACEMENT_PAIRS`] pairs,
/// with the least and greatest), wake-ups per tick (every process
/// together, and the world's and coordinator's own), and the floor with
/// the coordinator's step in it.
pub(crate) fn lockstep_placements(
    dir: &Path,
    duration: f64,
    quick: bool,
) -> Result<(), BenchError> {
    let mut n5 = std::collections::BTreeMap::new();
    for n in [5usize, 32] {
        let sc = lockstep_scenario(n, duration);
        let step = coordinator_step(&sc)?;
        line(
            "coordinator_step_us",
            Some(n),
            step.as_secs_f64() * 1e6,
            "us",
        );
        for (name, cpus) in placements() {
            let (lt, s) = over_floor(dir, &sc, n, name, &cpus)?;
            let with_step = ceiling(n, name, &s, step, quick)?;
            probe_and_wakeups(n, name, &s);
            if n == 5 {
                n5.insert(name, lt);
            } else if let Some(l5) = n5.get(name) {
                line_at("lockstep_n32_over_n5", 32, name, lt / l5, "ratio");
                // N = 32 at its step's ceiling over N = 5 as it ran.
                line_at(
                    "lockstep_n32_ceiling_over_n5",
                    32,
                    name,
                    with_step / l5,
                    "ratio",
                );
            }
        }
    }
    Ok(())
}

/// Each run followed by its floor, three times: the pair with the median
/// ratio (one pair's ratio swings by a fifth here). The fleet's rate and
/// that run's summary.
fn over_floor(
    dir: &Path,
    sc: &Scenario,
    n: usize,
    name: &str,
    cpus: &Cpus,
) -> Result<(f64, Summary), BenchError> {
    let floor_ticks = floor_ticks(sc);
    let mut pairs = Vec::new();
    for round in 0..PLACEMENT_PAIRS {
        let tag = format!("place-{name}-{n}-{round}");
        let s = run_one(dir, &tag, sc, Mode::Lockstep, |a| a.cpus = cpus.as_str())?;
        let floor = floor_at(n, &s, floor_ticks)?;
        pairs.push((rate(&s) / floor, floor, s));
    }
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (least, most) = (pairs[0].0, pairs[pairs.len() - 1].0);
    let (_, floor, s) = pairs.swap_remove(pairs.len() / 2);
    let lt = rate(&s);
    line_at("lockstep_ticks_per_s", n, name, lt, "ticks/s");
    line_at("lockstep_floor_ticks_per_s", n, name, floor, "ticks/s");
    line_at("lockstep_over_floor", n, name, lt / floor, "ratio");
    line_at("lockstep_over_floor_min", n, name, least, "ratio");
    line_at("lockstep_over_floor_max", n, name, most, "ratio");
    Ok((lt, s))
}

/// The same floor with the coordinator's step in it, each right before a
/// floor alone, three times: how far the step by itself lets the fleet
/// come (no change to the hops or the other processes' work passes this;
/// only a cheaper step does). The pair with the median ratio; the floor
/// with the step, ticks/s.
fn ceiling(
    n: usize,
    name: &str,
    s: &Summary,
    step: Duration,
    quick: bool,
) -> Result<f64, BenchError> {
    let ceiling_ticks = (80_000 / n as u64 / if quick { 4 } else { 1 }).clamp(2_000, 20_000);
    let mut ceilings = Vec::new();
    for _ in 0..PLACEMENT_PAIRS {
        let with_step = floor_with_step_at(n, s, ceiling_ticks, step)?;
        let alone = floor_at(n, s, ceiling_ticks)?;
        ceilings.push((with_step / alone, with_step));
    }
    ceilings.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (ceiling, with_step) = ceilings[ceilings.len() / 2];
    line_at(
        "lockstep_floor_with_step_ticks_per_s",
        n,
        name,
        with_step,
        "ticks/s",
    );
    line_at("floor_with_step_over_floor", n, name, ceiling, "ratio");
    Ok(with_step)
}

/// What `auto` measured before it chose, and the choice; the wake-ups per
/// tick of the fleet and of its main processes.
fn probe_and_wakeups(n: usize, name: &str, s: &Summary) {
    if let Some(p) = s.placement.as_ref().and_then(|p| p.probe) {
        let (one, unpinned) = (p.one_core_floor_ticks_per_s, p.unpinned_floor_ticks_per_s);
        line_at(
            "auto_probe_one_core_floor_ticks_per_s",
            n,
            name,
            one,
            "ticks/s",
        );
        line_at(
            "auto_probe_unpinned_floor_ticks_per_s",
            n,
            name,
            unpinned,
            "ticks/s",
        );
        let pinned = s.placement.as_ref().is_some_and(|p| p.cpus.is_some());
        line_at(
            "auto_chose_one_core",
            n,
            name,
            f64::from(u8::from(pinned)),
            "bool",
        );
    }
    if let Some(ipc) = &s.ipc {
        let w = ipc.wakeups_per_tick.unwrap_or(f64::NAN);
        line_at("wakeups_per_tick", n, name, w, "wake-ups (all processes)");
        for p in ["world", "coordinator", "vehicle-0"] {
            if let Some(w) = ipc.processes.get(p).and_then(|x| x.wakeups_per_tick) {
                line_at(&format!("wakeups_per_tick_{p}"), n, name, w, "wake-ups");
            }
        }
    }
}

/// How much of the gap between the fleet and its floor is the trace: N = 5
/// at `auto`, the fleet as it is and with its trace cut to one step
/// (`tracking.trace_max_steps = 1`: no isocline is found, the rest of the
/// coordinator's step and every other process's work stay), each right
/// before a floor at its placement; the median ratio of three rounds each.
pub(crate) fn trace_share(dir: &Path, duration: f64) -> Result<(), BenchError> {
    let sc = lockstep_scenario(5, duration);
    let mut cut = sc.clone();
    cut.tracking.trace_max_steps = 1;
    let ticks = floor_ticks(&sc);
    let over_floor = |tag: &str, sc: &Scenario| -> Result<f64, BenchError> {
        let s = run_one(dir, tag, sc, Mode::Lockstep, |_| {})?;
        Ok(rate(&s) / floor_at(5, &s, ticks)?)
    };
    let (mut full, mut short) = (Vec::new(), Vec::new());
    for round in 0..3 {
        full.push(over_floor(&format!("trace-full-{round}"), &sc)?);
        short.push(over_floor(&format!("trace-cut-{round}"), &cut)?);
    }
    let median = fleet_common::stats::median;
    line(
        "lockstep_over_floor_with_trace",
        Some(5),
        median(&mut full),
        "ratio",
    );
    line(
        "lockstep_over_floor_trace_cut",
        Some(5),
        median(&mut short),
        "ratio",
    );
    Ok(())
}

/// Realtime ×1, N = 5 at each placement: sensor-to-command latency and
/// the fleet's CPU.
pub(crate) fn realtime_placements(dir: &Path, secs: f64) -> Result<Summary, BenchError> {
    let sc = scenario(5, secs);
    let mut auto = None;
    for (name, cpus) in placements() {
        let s = run_one(dir, &format!("rt-{name}"), &sc, Mode::Realtime, |a| {
            a.cpus = cpus.as_str()
        })?;
        let lat = latency(&s);
        let us = |f: fn(&Latency) -> f64| lat.map_or(f64::NAN, f);
        line_at("realtime_latency_p50_us", 5, name, us(|l| l.p50_us), "us");
        line_at("realtime_latency_p99_us", 5, name, us(|l| l.p99_us), "us");
        line_at("realtime_latency_max_us", 5, name, us(|l| l.max_us), "us");
        let cpu = s.ipc.as_ref().and_then(|i| i.cpu_percent_of_one_core);
        line_at(
            "realtime_cpu_percent",
            5,
            name,
            cpu.unwrap_or(f64::NAN),
            "percent of one core",
        );
        if name == "auto" {
            auto = Some(s);
        }
    }
    auto.ok_or(BenchError::Peer("no realtime run at the auto placement"))
}

/// The measuring-only reference loop of `sc` (the coordinator's step
/// timed): the loop's wall time and the part of it spent in the step.
pub(crate) fn timed_reference_loop(
    sc: &Scenario,
    terrain: &fleet_world::Terrain,
) -> Result<(Duration, Duration), BenchError> {
    timed_reference_figures(sc, terrain).map(|(all, step, _)| (all, step))
}

/// [`timed_reference_loop`], with the run's tracking figures.
pub(crate) fn timed_reference_figures(
    sc: &Scenario,
    terrain: &fleet_world::Terrain,
) -> Result<(Duration, Duration, fleet_world::metrics::Figures), BenchError> {
    use fleet_sim::{formation_row, RefSim};
    use fleet_world::rundir::RunRecorder;
    let truth = std::sync::Arc::new(fleet_world::metrics::TrueIsocline::extract(
        terrain, sc.level,
    ));
    let mut sim = RefSim::new(sc, terrain.clone());
    sim.coordinator_time = Some(Duration::ZERO);
    let mut rec = RunRecorder::metrics_only_with(sc, terrain, truth);
    let t0 = Instant::now();
    for tick in 0..sc.ticks() {
        let status = sim.control();
        rec.tick(tick, &sim.rows, &formation_row(sc, &status, &sim.rows))
            .map_err(|e| UsageError(format!("reference loop: {e}")))?;
        sim.advance();
    }
    let wall = t0.elapsed();
    Ok((
        wall,
        sim.coordinator_time.unwrap_or_default(),
        rec.figures(),
    ))
}

/// The coordinator's step per tick in `sc`, averaged over the run: the
/// reference loop runs the very step the lockstep coordinator runs (the two
/// are byte-identical), with nothing of IPC in it.
pub(crate) fn coordinator_step(sc: &Scenario) -> Result<Duration, BenchError> {
    let terrain = fleet_world::terrain::load_terrain(&sc.terrain, Path::new("."))
        .map_err(|e| UsageError(format!("terrain: {e}")))?;
    let (_, step) = timed_reference_loop(sc, &terrain)?;
    Ok(step / u32::try_from(sc.ticks().max(1)).unwrap_or(u32::MAX))
}

/// Where a tick of the measuring-only reference loop goes: the
/// coordinator's step (the method: reconstruction, trace, strategy) against
/// everything else (world, vehicles, metrics). The loop can never be faster
/// than the coordinator's step alone allows.
pub(crate) fn reference_split(
    sc: &Scenario,
    terrain: &fleet_world::Terrain,
) -> Result<(), BenchError> {
    let (all, coordinator) = timed_reference_loop(sc, terrain)?;
    let (all, coordinator) = (all.as_secs_f64(), coordinator.as_secs_f64());
    let ticks = sc.ticks() as f64;
    line(
        "reference_coordinator_share",
        Some(5),
        coordinator / all,
        "ratio",
    );
    line(
        "reference_coordinator_only_ticks_per_s",
        Some(5),
        ticks / coordinator,
        "ticks/s",
    );
    line(
        "reference_without_coordinator_ticks_per_s",
        Some(5),
        ticks / (all - coordinator),
        "ticks/s",
    );
    Ok(())
}
