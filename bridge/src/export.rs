//! `run.mcap` from a run directory's files: the scenario (terrain and
//! level), `vehicles.csv` and `formation.csv`, with the channels of the
//! live bridge (docs/live.md). The run's own files are only read.

use crate::scene::{self, Status, VehicleState};
use crate::{Channels, Emitter, StaticScene, SCENE_EVERY};
use fleet_common::rundir::{self, RunDir};
use fleet_common::scenario::Scenario;
use foxglove::messages::log;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// The MCAP file's name in the run directory.
pub const MCAP_FILE: &str = "run.mcap";

/// What went wrong, in one line.
#[derive(Debug)]
pub struct ExportError(pub String);

impl std::fmt::Display for ExportError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for ExportError {}

/// What was written.
#[derive(Debug, Clone, PartialEq)]
pub struct Exported {
    pub path: PathBuf,
    pub ticks: u64,
    pub scenes: u64,
}

/// The run's scenario, as the launcher wrote it.
pub fn read_scenario(dir: &Path) -> Result<Scenario, ExportError> {
    let f = dir.join(rundir::SCENARIO);
    let text = std::fs::read_to_string(&f)
        .map_err(|e| ExportError(format!("{}: {e} (not a run directory?)", f.display())))?;
    Scenario::from_toml(&text).map_err(|e| ExportError(format!("{}: {e}", f.display())))
}

/// Writes `<dir>/run.mcap` (replacing an earlier one) from the run's CSVs.
pub fn export_run_dir(dir: &Path) -> Result<Exported, ExportError> {
    export_to(dir, &dir.join(MCAP_FILE))
}

/// [`export_run_dir`] into `out`. The file is written beside its final
/// name and renamed at the end: a reader never sees half a file.
pub fn export_to(dir: &Path, out: &Path) -> Result<Exported, ExportError> {
    let sc = read_scenario(dir)?;
    let terrain = fleet_world::sim::load_terrain(&sc.terrain, dir)
        .map_err(|e| ExportError(format!("terrain: {e}")))?;
    let rd = RunDir::new(dir);
    let formation = rd
        .read_formation()
        .map_err(|e| ExportError(format!("{}: {e}", dir.join(rundir::FORMATION).display())))?;
    // formation.csv: one row a tick, keyed by its time.
    let by_t: HashMap<u64, &rundir::FormationRecord> =
        formation.iter().map(|r| (scene::nanos(r.t), r)).collect();
    let tmp = out.with_extension("mcap.part");
    let ctx = foxglove::Context::new();
    let ch = Channels::new(&ctx, sc.vehicles);
    let writer = ctx
        .mcap_writer()
        .create_new_buffered_file(&tmp)
        .map_err(|e| ExportError(format!("{}: {e}", tmp.display())))?;
    StaticScene::new(&terrain, sc.level).send(&ch, 0, None);
    let mut em = Emitter::new(sc.vehicles, sc.formation.radius);
    let mut rows: Vec<VehicleState> = Vec::new();
    let mut cur_t: Option<f64> = None;
    let dt = sc.dt;
    let flush = |t: f64, rows: &mut Vec<VehicleState>, em: &mut Emitter| {
        let tick = (t / dt).round() as u64;
        let status = by_t.get(&scene::nanos(t)).map(|r| Status {
            tick,
            t,
            phase: r.phase,
            active: rows
                .iter()
                .filter(|v| v.alive)
                .map(|v| v.id as u32)
                .collect(),
            centre: Some([r.centroid.0, r.centroid.1]),
            desired: Some([r.desired_centre.0, r.desired_centre.1]),
            distance: Some(r.distance).filter(|d| d.is_finite()),
            radius: Some(sc.formation.radius + r.radius_error).filter(|x| x.is_finite()),
            field_at_centre: None,
            isocline_found: r.isocline_found,
            curve: Vec::new(),
        });
        em.tick(&ch, tick, t, rows, status.as_ref(), SCENE_EVERY);
        rows.clear();
    };
    rd.for_each_vehicle(|rec| {
        if cur_t.is_some_and(|t| t != rec.t) {
            flush(cur_t.expect("checked"), &mut rows, &mut em);
        }
        cur_t = Some(rec.t);
        rows.push(VehicleState {
            id: rec.row.id,
            x: rec.row.x,
            y: rec.row.y,
            theta: rec.row.theta,
            reading: rec.row.measured,
            alive: rec.row.alive,
        });
    })
    .map_err(|e| ExportError(format!("{}: {e}", dir.join(rundir::VEHICLES).display())))?;
    if let Some(t) = cur_t {
        flush(t, &mut rows, &mut em);
    }
    let end_ns = cur_t.map(scene::nanos).unwrap_or(0);
    if let Ok(s) = rd.read_summary() {
        for f in &s.faults {
            ch.log.log_with_time(
                &scene::log_line(
                    cur_t.unwrap_or(0.0),
                    log::Level::Warning,
                    "launcher",
                    format!("fault: {} {} at t = {} s", f.kind, f.target, f.at_s),
                ),
                end_ns,
            );
        }
        ch.log.log_with_time(
            &scene::log_line(
                cur_t.unwrap_or(0.0),
                log::Level::Info,
                "launcher",
                format!("run {}: {} ({} ticks)", s.scenario, s.status, s.ticks),
            ),
            end_ns,
        );
    }
    writer
        .close()
        .map_err(|e| ExportError(format!("{}: {e}", tmp.display())))?;
    std::fs::rename(&tmp, out).map_err(|e| ExportError(format!("{}: {e}", out.display())))?;
    Ok(Exported {
        path: out.to_path_buf(),
        ticks: em.ticks,
        scenes: em.scenes,
    })
}
