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
use fleet_common::rundir::{Metrics, RunDirError, SurveyColumns};
use fleet_common::scenario::Scenario;
use fleet_coordinator::links::{Links, Truth};
use fleet_coordinator::mission::Ended;
use fleet_coordinator::{Coordinator, Report, Status};
use fleet_vehicle::Onboard;
use fleet_world::dynamics::Limits;
use fleet_world::metrics::TrueIsocline;
use fleet_world::rundir::{FormationRow, RunInfo, RunRecorder, VehicleRow};
use fleet_world::{Terrain, World};
use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

/// A vehicle fault for the reference loop: vehicle `id` stops at `tick`
/// (no reports, no commands: inert in the world).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefKill {
    pub id: usize,
    pub tick: u64,
}

/// The whole fleet in one process.
#[derive(Debug)]
pub struct RefSim {
    pub world: World,
    pub vehicles: Vec<Onboard>,
    pub coordinator: Coordinator,
    limits: Limits,
    pub tick: u64,
    reports: Vec<Report>,
    commands: Vec<Option<(f64, f64)>>,
    /// Where each vehicle thinks it is this tick (the truth without
    /// navigation error).
    located: Vec<fleet_common::Vec2>,
    /// This tick's rows (after `step`).
    pub rows: Vec<VehicleRow>,
    /// The acoustic links (docs/comms.md); `None` for ideal links.
    pub links: Option<Links>,
    /// Wall time spent in the coordinator's step so far, when timed (the
    /// bench's split of the loop between the method and the rest; `None`,
    /// the default, keeps the clock out of the loop).
    pub coordinator_time: Option<std::time::Duration>,
}

impl RefSim {
    pub fn new(sc: &Scenario, terrain: Terrain) -> Self {
        let n = sc.vehicles;
        RefSim {
            world: World::new(sc, terrain),
            vehicles: (0..n).map(|i| Onboard::new(sc, i)).collect(),
            coordinator: Coordinator::new(sc),
            limits: Limits {
                v_max: sc.vehicle.v_max,
                omega_max: sc.vehicle.omega_max,
                allow_reverse: sc.vehicle.allow_reverse,
            },
            tick: 0,
            reports: Vec::with_capacity(n),
            commands: vec![None; n],
            located: vec![fleet_common::Vec2::zeros(); n],
            rows: Vec::with_capacity(n),
            links: None,
            coordinator_time: None,
        }
        .with_links(sc)
    }

    fn with_links(mut self, sc: &Scenario) -> Self {
        let start: Vec<Truth> = self
            .world
            .poses
            .iter()
            .map(|p| Truth {
                alive: true,
                pos: v2(p.x, p.y),
                located: v2(p.x, p.y),
                theta: p.theta,
                v: 0.0,
                omega: 0.0,
                measurement: None,
            })
            .collect();
        self.links = Links::new(sc, &start, 0.0);
        self
    }

    /// Runs one tick up to (not including) the world's integration; the
    /// rows and the status describe tick `self.tick`. Call `advance` next.
    pub fn control(&mut self) -> Status {
        let n = self.vehicles.len();
        self.reports.clear();
        self.rows.clear();
        for i in 0..n {
            let p = self.world.poses[i];
            let alive = self.world.alive[i];
            let (value, m) = if alive {
                let value = self.world.reading(i);
                (value, self.vehicles[i].sense(value))
            } else {
                (None, None)
            };
            if alive {
                let pos = self.vehicles[i].locate(self.tick, v2(p.x, p.y));
                self.located[i] = pos;
                self.reports.push(Report {
                    id: i,
                    pos,
                    theta: p.theta,
                    measurement: m,
                });
            }
            self.rows.push(VehicleRow {
                id: i,
                x: p.x,
                y: p.y,
                theta: p.theta,
                v: 0.0,
                omega: 0.0,
                measured: m,
                true_value: value,
                alive,
            });
        }
        let t = self.coordinator_time.map(|_| Instant::now());
        let (setpoints, status) = match &mut self.links {
            Some(links) => {
                let truth: Vec<Truth> = (0..n)
                    .map(|i| {
                        let p = self.world.poses[i];
                        let (v, omega) = self.world.applied[i];
                        Truth {
                            alive: self.world.alive[i],
                            pos: v2(p.x, p.y),
                            located: self.located[i],
                            theta: p.theta,
                            v,
                            omega,
                            measurement: self.rows[i].measured,
                        }
                    })
                    .collect();
                links.step(&mut self.coordinator, self.tick, &truth)
            }
            None => self.coordinator.step(self.tick, &self.reports),
        };
        if let (Some(total), Some(t)) = (&mut self.coordinator_time, t) {
            *total += t.elapsed();
        }
        for i in 0..n {
            self.commands[i] = None;
            if !self.world.alive[i] {
                continue;
            }
            let sp: Option<&Setpoint> = setpoints.iter().find(|s| s.0 == i).map(|s| &s.1);
            let p = self.world.poses[i];
            let cmd = self.vehicles[i].command(self.tick, self.located[i], p.theta, sp);
            self.commands[i] = Some(cmd);
            let (v, w) = self.limits.apply(cmd.0, cmd.1);
            self.rows[i].v = v;
            self.rows[i].omega = w;
        }
        status
    }

    /// Integrates the world to the next tick.
    pub fn advance(&mut self) {
        self.world.step(&self.commands);
        self.tick += 1;
    }
}

/// The formation row of the run directory from a coordinator status and
/// this tick's true `rows`.
pub fn formation_row(sc: &Scenario, status: &Status, rows: &[VehicleRow]) -> FormationRow {
    let survey = sc.survey.is_some().then(|| SurveyColumns {
        level: status.level,
        state: match status.survey.map(|p| p.ended) {
            None => 0,
            Some(None) => 1,
            Some(Some(Ended::AllLevels)) => 2,
            Some(Some(Ended::Budget)) => 3,
        },
        levels_done: status.survey.map_or(0, |p| p.levels_done as u32),
        path: status.survey.map_or(0.0, |p| p.path),
    });
    FormationRow {
        centroid: status.centroid,
        desired_centre: status.desired_centre,
        phase: status.phase as u32,
        active: status.active.len(),
        isocline_found: status.isocline_found,
        radius_error: status.error.radius_rms_rel,
        angle_error: status.error.angle_rms,
        joining: status.joining.len(),
        survey,
    }
    .on_truth(rows, status.active.iter().copied(), status.radius)
}

/// What the reference loop leaves on disk.
#[derive(Debug, Clone, Copy)]
pub enum Record<'a> {
    /// The run directory's per-tick CSVs and `metrics.json`; the function
    /// is asked every 64 ticks whether the run was interrupted (SIGINT or
    /// SIGTERM: the launcher passes the bus's signal flag), which ends it
    /// early with status `interrupted` and its files complete for the ticks
    /// it ran.
    Files(&'a Path, fn() -> bool),
    /// Nothing: the same metrics, no row formatted (campaigns keeping
    /// summaries only); measured against the given true isocline of the
    /// scenario's terrain and level, if given (shared by many runs).
    MetricsOnly(Option<&'a Arc<TrueIsocline>>),
}

/// Runs the whole scenario in-process and writes the run directory `out`
/// (never interrupted: [`run_reference_to`] with [`Record::Files`] takes
/// the check of a process that handles signals).
/// `watch` is called after every tick with (tick, the coordinator's
/// status, the centre's distance to the isocline).
pub fn run_reference(
    sc: &Scenario,
    terrain: Terrain,
    out: &Path,
    kills: &[RefKill],
    mut watch: impl FnMut(u64, &Status, f64),
) -> Result<Metrics, RunDirError> {
    let m = run_reference_to(
        sc,
        terrain,
        Record::Files(out, || false),
        kills,
        |t, s, d| {
            watch(t, s, d);
            true
        },
    )?;
    Ok(m.expect("never stopped"))
}

/// [`run_reference`] recording as `record` says; `watch` returns false to
/// stop the run (then `Ok(None)`, and a run directory is left incomplete).
pub fn run_reference_to(
    sc: &Scenario,
    terrain: Terrain,
    record: Record<'_>,
    kills: &[RefKill],
    mut watch: impl FnMut(u64, &Status, f64) -> bool,
) -> Result<Option<Metrics>, RunDirError> {
    reference_loop(sc, terrain, record, kills, &mut watch)
}

/// The loop of [`run_reference_to`], not generic: it is built (and
/// optimised) here, not in every caller.
fn reference_loop(
    sc: &Scenario,
    terrain: Terrain,
    record: Record<'_>,
    kills: &[RefKill],
    watch: &mut dyn FnMut(u64, &Status, f64) -> bool,
) -> Result<Option<Metrics>, RunDirError> {
    let wall = Instant::now();
    let mut sim = RefSim::new(sc, terrain.clone());
    let mut rec = match record {
        Record::Files(out, _) => RunRecorder::create(out, sc, &terrain)?,
        Record::MetricsOnly(None) => RunRecorder::metrics_only(sc, &terrain),
        Record::MetricsOnly(Some(t)) => RunRecorder::metrics_only_with(sc, &terrain, t.clone()),
    };
    let mut tick_loop = None;
    let mut interrupted = false;
    for tick in 0..sc.ticks() {
        // SIGINT or SIGTERM ends a run with files where it is; its files
        // stay. (A campaign's `watch` decides for runs without files.)
        if let Record::Files(_, was_interrupted) = record {
            if tick.is_multiple_of(64) && was_interrupted() {
                interrupted = true;
                break;
            }
        }
        if tick == 1 {
            tick_loop = Some(Instant::now());
        }
        for k in kills.iter().filter(|k| k.tick == tick) {
            if k.id < sc.vehicles {
                sim.world.alive[k.id] = false;
            }
        }
        let status = sim.control();
        let d = rec.tick(tick, &sim.rows, &formation_row(sc, &status, &sim.rows))?;
        sim.advance();
        if !watch(tick, &status, d) {
            return Ok(None);
        }
        // A survey that ended stops the run at its tick, as the world does.
        if status.survey.is_some_and(|p| p.ended.is_some()) {
            break;
        }
    }
    let info = RunInfo {
        mode: "reference".into(),
        wall_time_s: wall.elapsed().as_secs_f64(),
        started: sc.vehicles,
        final_active: sim.world.alive.iter().filter(|a| **a).count(),
        status: if interrupted {
            "interrupted"
        } else {
            "completed"
        }
        .into(),
        tick_loop_s: tick_loop.map(|t| t.elapsed().as_secs_f64()),
        guard_stops: sim.world.guard_stops,
    };
    rec.finish(sc, &info).map(Some)
}
