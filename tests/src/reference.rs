//! The in-process reference loop: the world, every vehicle and the
//! coordinator run tick by tick in one process, in exactly the order the
//! processes run in lockstep mode:
//!
//! 1. world: truth (pose, field value) of every live vehicle at tick k;
//! 2. each vehicle: sensor reading → report;
//! 3. coordinator: reports → setpoints and status;
//! 4. each vehicle: setpoint → command (v, ω);
//! 5. world: record tick k, integrate to k+1.
//!
//! Same scenario and seed ⇒ the same `vehicles.csv` as the IPC fleet in
//! lockstep mode, byte for byte.

use fleet_common::control::Setpoint;
use fleet_common::geom::v2;
use fleet_common::scenario::Scenario;
use fleet_coordinator::{Coordinator, Report};
use fleet_vehicle::Onboard;
use fleet_world::rundir::{FormationRow, RunInfo, RunRecorder, VehicleRow};
use fleet_world::{Terrain, World};
use serde_json::Value;
use std::path::Path;
use std::time::Instant;

/// A vehicle fault for the reference loop: vehicle `id` stops at `tick`
/// (no reports, no commands: inert in the world).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefKill {
    pub id: usize,
    pub tick: u64,
}

/// Runs the whole scenario in-process and writes the run directory `out`.
/// `progress` is called every 100 simulated ticks with (tick, distance).
pub fn run_reference(
    sc: &Scenario,
    terrain: Terrain,
    out: &Path,
    kills: &[RefKill],
    mut progress: impl FnMut(u64, f64),
) -> std::io::Result<Value> {
    let wall = Instant::now();
    let n = sc.vehicles;
    let mut world = World::new(sc, terrain.clone());
    let mut vehicles: Vec<Onboard> = (0..n).map(|i| Onboard::new(sc, i)).collect();
    let mut coord = Coordinator::new(sc);
    let mut rec = RunRecorder::create(out, sc, &terrain)?;
    let mut reports = Vec::with_capacity(n);
    let mut rows = Vec::with_capacity(n);
    let mut commands: Vec<Option<(f64, f64)>> = vec![None; n];
    let ticks = sc.ticks();
    for tick in 0..ticks {
        for k in kills.iter().filter(|k| k.tick == tick) {
            if k.id < n {
                world.alive[k.id] = false;
            }
        }
        reports.clear();
        let mut measured = vec![None; n];
        let mut truths = vec![None; n];
        for i in 0..n {
            if !world.alive[i] {
                continue;
            }
            let value = world.reading(i);
            truths[i] = value;
            let m = vehicles[i].sense(value);
            measured[i] = m;
            let p = world.poses[i];
            reports.push(Report {
                id: i,
                pos: v2(p.x, p.y),
                theta: p.theta,
                measurement: m,
            });
        }
        let (setpoints, status) = coord.step(tick, &reports);
        for (i, c) in commands.iter_mut().enumerate() {
            *c = None;
            if !world.alive[i] {
                continue;
            }
            let sp: Option<&Setpoint> = setpoints.iter().find(|s| s.0 == i).map(|s| &s.1);
            let p = world.poses[i];
            *c = Some(vehicles[i].command(v2(p.x, p.y), p.theta, sp));
        }
        let limits_applied = world_applied(&world, &commands, sc);
        rows.clear();
        for i in 0..n {
            let (v, omega) = limits_applied[i];
            rows.push(VehicleRow {
                id: i,
                pose: world.poses[i],
                v,
                omega,
                measured: measured[i],
                true_value: truths[i],
                alive: world.alive[i],
            });
        }
        let frow = FormationRow {
            centroid: status.centroid,
            desired_centre: status.desired_centre,
            phase: status.phase as u32,
            active: status.active.len(),
            isocline_found: status.isocline_found,
            radius_error: status.error.radius_rms_rel,
            angle_error: status.error.angle_rms,
        };
        let d = rec.tick(tick, &rows, &frow)?;
        world.step(&commands);
        if tick % 100 == 0 {
            progress(tick, d);
        }
    }
    let info = RunInfo {
        mode: "reference".into(),
        wall_time_s: wall.elapsed().as_secs_f64(),
        started: n,
        final_active: world.alive.iter().filter(|a| **a).count(),
        status: "completed".into(),
        ..Default::default()
    };
    rec.finish(sc, &info)
}

/// The commands as the world will apply them (after its limits), for the
/// CSV.
fn world_applied(
    _world: &World,
    commands: &[Option<(f64, f64)>],
    sc: &Scenario,
) -> Vec<(f64, f64)> {
    let limits = fleet_world::dynamics::Limits {
        v_max: sc.vehicle.v_max,
        omega_max: sc.vehicle.omega_max,
        allow_reverse: sc.vehicle.allow_reverse,
    };
    commands
        .iter()
        .map(|c| c.map(|(v, w)| limits.apply(v, w)).unwrap_or((0.0, 0.0)))
        .collect()
}
