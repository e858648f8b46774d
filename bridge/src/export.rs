//! `run.mcap` from a run directory's files, with the channels of the live
//! bridge (docs/live.md): from the scenario (terrain and level),
//! `vehicles.csv` and `formation.csv`, or from the bus recording `bus.rec`
//! (which also holds the coordinator's reconstructed curve). The run's own
//! files are only read.

use crate::scene::{self, Status, VehicleState};
use crate::{Channels, Emitter, StaticScene, SCENE_EVERY};
use fleet_common::rundir::{self, RunDir};
use fleet_common::scenario::Scenario;
use fleet_world::terrain::Terrain;
use foxglove::messages::log;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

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

/// Which of a run directory's files an export reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Source {
    /// The CSVs when the run left them, else `bus.rec`.
    Auto,
    /// `scenario.toml`, `vehicles.csv`, `formation.csv`.
    Csv,
    /// `bus.rec` (a run with `--record`).
    Bus,
}

impl std::str::FromStr for Source {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "auto" => Ok(Source::Auto),
            "csv" => Ok(Source::Csv),
            "bus" => Ok(Source::Bus),
            _ => Err(format!("expected auto, csv or bus, got {s:?}")),
        }
    }
}

/// What an export does with a run: it gets the scenario and terrain, then
/// every exported tick in order, then the run's end.
pub trait Sink {
    fn begin(&mut self, sc: &Scenario, terrain: &Terrain) -> Result<(), ExportError>;
    fn tick(&mut self, tick: u64, t: f64, vehicles: &[VehicleState], status: Option<&Status>);
    /// `t`: the last tick's time, if there was one.
    fn end(&mut self, rd: &RunDir, t: Option<f64>);
}

/// Reads `dir`'s ticks from `source` into `sink`.
pub fn read_ticks(dir: &Path, source: Source, sink: &mut dyn Sink) -> Result<(), ExportError> {
    let bus = dir.join(rundir::BUS_RECORDING);
    match source {
        Source::Csv => ticks_csv(dir, sink),
        Source::Bus => ticks_bus(dir, &bus, sink),
        Source::Auto if !dir.join(rundir::VEHICLES).exists() && bus.exists() => {
            ticks_bus(dir, &bus, sink)
        }
        Source::Auto => ticks_csv(dir, sink),
    }
}

/// Exports `dir` into `out` (usually `<dir>/run.mcap`, replacing an
/// earlier one) from `source`. The file is written beside its final name
/// and renamed at the end: a reader never sees half a file.
pub fn export_from(dir: &Path, out: &Path, source: Source) -> Result<Exported, ExportError> {
    let mut sink = McapSink {
        out: out.to_path_buf(),
        ctx: foxglove::Context::new(),
        open: None,
    };
    read_ticks(dir, source, &mut sink)?;
    let (ch, w, em) = sink.open.take().expect("begun");
    drop(ch);
    finish(w, out, &em)
}

/// The Foxglove MCAP file as a [`Sink`].
struct McapSink {
    out: PathBuf,
    ctx: Arc<foxglove::Context>,
    open: Option<(Channels, McapWriter, Emitter)>,
}

impl Sink for McapSink {
    fn begin(&mut self, sc: &Scenario, terrain: &Terrain) -> Result<(), ExportError> {
        let ch = Channels::new(&self.ctx, sc.vehicles);
        let w = create(&self.ctx, &self.out)?;
        StaticScene::new(terrain, sc.level).send(&ch, 0, None);
        let em = Emitter::new(sc.vehicles, sc.formation.radius);
        self.open = Some((ch, w, em));
        Ok(())
    }

    fn tick(&mut self, tick: u64, t: f64, vehicles: &[VehicleState], status: Option<&Status>) {
        if let Some((ch, _, em)) = &mut self.open {
            em.tick(ch, tick, t, vehicles, status, SCENE_EVERY);
        }
    }

    fn end(&mut self, rd: &RunDir, t: Option<f64>) {
        if let Some((ch, _, _)) = &self.open {
            log_end(ch, rd, t);
        }
    }
}

/// The MCAP writer of `out`, written as `<out>.part` until [`finish`].
fn create(ctx: &Arc<foxglove::Context>, out: &Path) -> Result<McapWriter, ExportError> {
    let tmp = out.with_extension("mcap.part");
    let writer = ctx
        .mcap_writer()
        .create_new_buffered_file(&tmp)
        .map_err(|e| ExportError(format!("{}: {e}", tmp.display())))?;
    Ok(McapWriter { writer, tmp })
}

struct McapWriter {
    writer: foxglove::McapWriterHandle<std::io::BufWriter<std::fs::File>>,
    tmp: PathBuf,
}

/// Closes the file and gives it its name.
fn finish(w: McapWriter, out: &Path, em: &Emitter) -> Result<Exported, ExportError> {
    w.writer
        .close()
        .map_err(|e| ExportError(format!("{}: {e}", w.tmp.display())))?;
    std::fs::rename(&w.tmp, out).map_err(|e| ExportError(format!("{}: {e}", out.display())))?;
    Ok(Exported {
        path: out.to_path_buf(),
        ticks: em.ticks,
        scenes: em.scenes,
    })
}

/// The run's end on `/log`: the launcher's injected faults and the run's
/// status, from `summary.json` if there is one.
fn log_end(ch: &Channels, rd: &RunDir, t: Option<f64>) {
    let end_ns = t.map(scene::nanos).unwrap_or(0);
    let t = t.unwrap_or(0.0);
    let say = |level, line: String| {
        ch.log
            .log_with_time(&scene::log_line(t, level, "launcher", line), end_ns)
    };
    if let Ok(s) = rd.read_summary() {
        for f in &s.faults {
            let line = format!("fault: {} {} at t = {} s", f.kind, f.target, f.at_s);
            say(log::Level::Warning, line);
        }
        let line = format!("run {}: {} ({} ticks)", s.scenario, s.status, s.ticks);
        say(log::Level::Info, line);
    }
}

/// From `bus.rec`: every tick's truth frame (the world's own) with the
/// newest status of the coordinator up to that tick, as the live bridge
/// shows them. The recording's header holds the scenario.
fn ticks_bus(dir: &Path, bus: &Path, sink: &mut dyn Sink) -> Result<(), ExportError> {
    use fleet_bus::msg::{StatusMsg, TruthFrame};
    use fleet_bus::record::{Payload, Reader};
    let (mut reader, header) = Reader::open(bus).map_err(|e| ExportError(e.to_string()))?;
    let sc = Scenario::from_toml(&header.scenario_toml).map_err(|e| {
        ExportError(format!(
            "{}: the scenario in its header: {e}",
            bus.display()
        ))
    })?;
    let terrain = fleet_world::terrain::load_terrain(&sc.terrain, dir)
        .map_err(|e| ExportError(format!("terrain: {e}")))?;
    let truth = fleet_world::metrics::TrueIsocline::extract(&terrain, sc.level);
    sink.begin(&sc, &terrain)?;
    // A tick is sent once its status has come, or when the next tick's
    // truth does (a tick without a status keeps the last one).
    let mut pending: Option<TruthFrame> = None;
    let mut status: Option<StatusMsg> = None;
    let mut last: Option<u64> = None;
    let send = |f: &TruthFrame, s: Option<&StatusMsg>, sink: &mut dyn Sink| {
        let t = f.tick as f64 * sc.dt;
        let st = s.map(|s| crate::status_of(s, sc.dt, &truth));
        sink.tick(f.tick, t, &crate::vehicles_of(f), st.as_ref());
    };
    loop {
        let frame = match reader.next_frame() {
            Ok(Some(f)) => f,
            Ok(None) => break,
            // A recording cut short by a crash: export what it holds.
            Err(e) if last.is_some() => {
                eprintln!("warning: {}: {e}; exported up to there", bus.display());
                break;
            }
            Err(e) => return Err(ExportError(e.to_string())),
        };
        if !frame.accepted {
            continue;
        }
        match frame.payload {
            Payload::Truth(f) if f.flags & TruthFrame::STOP == 0 => {
                if last.is_some_and(|l| f.tick <= l) {
                    continue;
                }
                if let Some(p) = pending.take() {
                    send(&p, status.as_ref(), sink);
                }
                last = Some(f.tick);
                pending = Some(f);
            }
            Payload::Status(s) => {
                let tick = s.tick;
                status = Some(s);
                if let Some(p) = pending.take_if(|p| p.tick == tick) {
                    send(&p, status.as_ref(), sink);
                }
            }
            _ => {}
        }
    }
    if let Some(p) = pending.take() {
        send(&p, status.as_ref(), sink);
    }
    sink.end(&RunDir::new(dir), last.map(|l| l as f64 * sc.dt));
    Ok(())
}

/// From the CSVs.
fn ticks_csv(dir: &Path, sink: &mut dyn Sink) -> Result<(), ExportError> {
    let sc = read_scenario(dir)?;
    let terrain = fleet_world::terrain::load_terrain(&sc.terrain, dir)
        .map_err(|e| ExportError(format!("terrain: {e}")))?;
    let rd = RunDir::new(dir);
    let formation = rd
        .read_formation()
        .map_err(|e| ExportError(format!("{}: {e}", dir.join(rundir::FORMATION).display())))?;
    // formation.csv: one row a tick, keyed by its time.
    let by_t: HashMap<u64, &rundir::FormationRecord> =
        formation.iter().map(|r| (scene::nanos(r.t), r)).collect();
    sink.begin(&sc, &terrain)?;
    let mut rows: Vec<VehicleState> = Vec::new();
    let mut cur_t: Option<f64> = None;
    let dt = sc.dt;
    let flush = |t: f64, rows: &mut Vec<VehicleState>, sink: &mut dyn Sink| {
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
        sink.tick(tick, t, rows, status.as_ref());
        rows.clear();
    };
    rd.for_each_vehicle(|rec| {
        if cur_t.is_some_and(|t| t != rec.t) {
            flush(cur_t.expect("checked"), &mut rows, sink);
        }
        cur_t = Some(rec.t);
        rows.push(VehicleState {
            id: rec.row.id,
            x: rec.row.x,
            y: rec.row.y,
            theta: rec.row.theta,
            v: rec.row.v,
            omega: rec.row.omega,
            reading: rec.row.measured,
            alive: rec.row.alive,
        });
    })
    .map_err(|e| ExportError(format!("{}: {e}", dir.join(rundir::VEHICLES).display())))?;
    if let Some(t) = cur_t {
        flush(t, &mut rows, sink);
    }
    sink.end(&rd, cur_t);
    Ok(())
}
