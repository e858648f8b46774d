//! A rosbag2 directory: `metadata.yaml` (rosbag2 format version 5, which
//! ROS 2 Humble writes and every later distribution reads) and one MCAP
//! file with the `ros2` profile, a `ros2msg` schema per type and CDR
//! messages, as `ros2 bag record` writes them. From a run directory:
//! [`export_rosbag`].

use super::{defs, static_messages, topics, Out, Qos, Ros2Scene, Topic};
use crate::export::{read_ticks, ExportError, Sink, Source};
use crate::scene::{Status, VehicleState};
use crate::SCENE_EVERY;
use fleet_common::rundir::RunDir;
use fleet_common::scenario::Scenario;
use fleet_world::terrain::Terrain;
use std::collections::BTreeMap;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

/// The bag's directory in a run directory.
pub const BAG_DIR: &str = "rosbag";

/// The rosbag2 metadata format written.
pub const BAG_VERSION: u32 = 5;

/// `offered_qos_profiles` of `q` as rosbag2 writes it (a YAML list of one
/// profile, as a string; the enums as rmw numbers: history 1 keep last,
/// reliability 1 reliable, durability 1 transient local or 2 volatile,
/// liveliness 1 automatic; durations 0 for the default, infinite).
pub fn qos_yaml(q: Qos) -> String {
    let never = "\n    sec: 0\n    nsec: 0";
    format!(
        "- history: 1\n  depth: {}\n  reliability: 1\n  durability: {}\n  deadline:{never}\n  lifespan:{never}\n  liveliness: 1\n  liveliness_lease_duration:{never}\n  avoid_ros_namespace_conventions: false",
        q.depth,
        if q.latched { 1 } else { 2 }
    )
}

/// What was written.
#[derive(Debug, Clone, PartialEq)]
pub struct Written {
    pub dir: PathBuf,
    pub messages: u64,
    pub ticks: u64,
}

/// Writes a bag into `<out>.part/` and renames it to `out` at the end.
pub struct BagWriter {
    out: PathBuf,
    tmp: PathBuf,
    file: String,
    mcap: mcap::Writer<BufWriter<std::fs::File>>,
    topics: Vec<Topic>,
    channels: Vec<u16>,
    counts: Vec<u64>,
    start: Option<u64>,
    end: u64,
    sequence: u32,
}

impl std::fmt::Debug for BagWriter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BagWriter")
            .field("out", &self.out)
            .field("counts", &self.counts)
            .finish_non_exhaustive()
    }
}

fn err(p: &Path, e: impl std::fmt::Display) -> ExportError {
    ExportError(format!("{}: {e}", p.display()))
}

impl BagWriter {
    /// A new bag at `out`, which must not exist.
    pub fn create(out: &Path, topics: Vec<Topic>) -> Result<Self, ExportError> {
        if out.exists() {
            return Err(ExportError(format!(
                "{}: exists already; give another --out or remove it",
                out.display()
            )));
        }
        let name = out
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .ok_or_else(|| err(out, "not a directory name"))?;
        let tmp = out.with_file_name(format!("{name}.part"));
        if tmp.exists() {
            std::fs::remove_dir_all(&tmp).map_err(|e| err(&tmp, e))?;
        }
        std::fs::create_dir_all(&tmp).map_err(|e| err(&tmp, e))?;
        let file = format!("{name}_0.mcap");
        let f = std::fs::File::create(tmp.join(&file)).map_err(|e| err(&tmp, e))?;
        let mut mcap = mcap::WriteOptions::new()
            .profile("ros2")
            .library("isocline-fleet")
            .compression(None)
            .create(BufWriter::new(f))
            .map_err(|e| err(&tmp, e))?;
        let mut schemas: BTreeMap<&str, u16> = BTreeMap::new();
        let mut channels = Vec::with_capacity(topics.len());
        for t in &topics {
            let schema = match schemas.get(t.ty) {
                Some(id) => *id,
                None => {
                    let text = defs::schema(t.ty).ok_or_else(|| err(out, t.ty))?;
                    let id = mcap
                        .add_schema(t.ty, "ros2msg", text.as_bytes())
                        .map_err(|e| err(&tmp, e))?;
                    schemas.insert(t.ty, id);
                    id
                }
            };
            let meta = BTreeMap::from([("offered_qos_profiles".to_string(), qos_yaml(t.qos))]);
            let id = mcap
                .add_channel(schema, &t.name, "cdr", &meta)
                .map_err(|e| err(&tmp, e))?;
            channels.push(id);
        }
        Ok(BagWriter {
            out: out.to_path_buf(),
            tmp,
            file,
            mcap,
            counts: vec![0; topics.len()],
            topics,
            channels,
            start: None,
            end: 0,
            sequence: 0,
        })
    }

    pub fn write(&mut self, m: &Out) -> Result<(), ExportError> {
        let header = mcap::records::MessageHeader {
            channel_id: self.channels[m.topic],
            sequence: self.sequence,
            log_time: m.t_ns,
            publish_time: m.t_ns,
        };
        self.mcap
            .write_to_known_channel(&header, &m.data)
            .map_err(|e| err(&self.tmp, e))?;
        self.sequence = self.sequence.wrapping_add(1);
        self.counts[m.topic] += 1;
        self.start = Some(self.start.map_or(m.t_ns, |s| s.min(m.t_ns)));
        self.end = self.end.max(m.t_ns);
        Ok(())
    }

    /// Closes the MCAP file, writes `metadata.yaml` and gives the bag its
    /// name; the number of messages.
    pub fn finish(mut self) -> Result<u64, ExportError> {
        self.mcap.finish().map_err(|e| err(&self.tmp, e))?;
        drop(self.mcap);
        let total: u64 = self.counts.iter().sum();
        let start = self.start.unwrap_or(0);
        let duration = self.end.saturating_sub(start);
        let yaml = metadata_yaml(&self.topics, &self.counts, &self.file, start, duration);
        let meta = self.tmp.join("metadata.yaml");
        std::fs::write(&meta, yaml).map_err(|e| err(&meta, e))?;
        std::fs::rename(&self.tmp, &self.out).map_err(|e| err(&self.out, e))?;
        Ok(total)
    }
}

/// A YAML string in double quotes.
fn quoted(s: &str) -> String {
    serde_json::to_string(s).expect("a string")
}

/// `metadata.yaml` of a bag of one file.
fn metadata_yaml(topics: &[Topic], counts: &[u64], file: &str, start: u64, dur: u64) -> String {
    let total: u64 = counts.iter().sum();
    let mut y = String::from("rosbag2_bagfile_information:\n");
    y += &format!("  version: {BAG_VERSION}\n  storage_identifier: mcap\n");
    y += &format!("  duration:\n    nanoseconds: {dur}\n");
    y += &format!("  starting_time:\n    nanoseconds_since_epoch: {start}\n");
    y += &format!("  message_count: {total}\n  topics_with_message_count:\n");
    for (t, n) in topics.iter().zip(counts) {
        y += &format!(
            "    - topic_metadata:\n        name: {}\n        type: {}\n        serialization_format: cdr\n        offered_qos_profiles: {}\n      message_count: {n}\n",
            t.name,
            t.ty,
            quoted(&qos_yaml(t.qos))
        );
    }
    y += "  compression_format: \"\"\n  compression_mode: \"\"\n";
    y += &format!("  relative_file_paths:\n    - {file}\n  files:\n    - path: {file}\n");
    y += &format!("      starting_time:\n        nanoseconds_since_epoch: {start}\n");
    y += &format!("      duration:\n        nanoseconds: {dur}\n      message_count: {total}\n");
    y
}

/// The bag as an export's [`Sink`].
struct BagSink {
    out: PathBuf,
    open: Option<(BagWriter, Ros2Scene)>,
    ticks: u64,
    error: Option<ExportError>,
}

impl BagSink {
    fn put(&mut self, msgs: &[Out]) {
        if self.error.is_some() {
            return;
        }
        if let Some((w, _)) = &mut self.open {
            if let Some(e) = msgs.iter().find_map(|m| w.write(m).err()) {
                self.error = Some(e);
            }
        }
    }
}

impl Sink for BagSink {
    fn begin(&mut self, sc: &Scenario, terrain: &Terrain) -> Result<(), ExportError> {
        let w = BagWriter::create(&self.out, topics(sc.vehicles))?;
        self.open = Some((w, Ros2Scene::new(sc.formation.radius)));
        self.put(&static_messages(terrain, sc.level));
        Ok(())
    }

    fn tick(&mut self, tick: u64, t: f64, vehicles: &[VehicleState], status: Option<&Status>) {
        self.ticks += 1;
        let msgs = match &mut self.open {
            Some((_, s)) => s.tick(tick, t, vehicles, status, SCENE_EVERY),
            None => return,
        };
        self.put(&msgs);
    }

    fn end(&mut self, rd: &RunDir, t: Option<f64>) {
        if let Ok(s) = rd.read_summary() {
            let t = t.unwrap_or(0.0);
            let data = super::run_end(t, &s);
            let topic = super::DIAGNOSTICS;
            let t_ns = crate::scene::nanos(t);
            self.put(&[Out { topic, t_ns, data }]);
        }
    }
}

/// Writes the rosbag2 directory `out` (which must not exist) from run
/// directory `dir`'s files (`source`, as for the MCAP export).
pub fn export_rosbag(dir: &Path, out: &Path, source: Source) -> Result<Written, ExportError> {
    if !dir.is_dir() {
        return Err(ExportError(format!(
            "{}: not a directory (expected a run directory)",
            dir.display()
        )));
    }
    if out.exists() {
        return Err(ExportError(format!(
            "{}: exists already; give another --out or remove it",
            out.display()
        )));
    }
    let mut sink = BagSink {
        out: out.to_path_buf(),
        open: None,
        ticks: 0,
        error: None,
    };
    let r = read_ticks(dir, source, &mut sink);
    let (w, _) = sink.open.take().ok_or_else(|| match &r {
        Err(e) => ExportError(e.0.clone()),
        Ok(()) => ExportError("nothing to export".into()),
    })?;
    if let Some(e) = sink.error.take().or(r.err()) {
        let tmp = w.tmp.clone();
        drop(w);
        let _ = std::fs::remove_dir_all(&tmp);
        return Err(e);
    }
    let messages = w.finish()?;
    Ok(Written {
        dir: out.to_path_buf(),
        messages,
        ticks: sink.ticks,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_qos_profile_is_reliable_and_keeps_the_last() {
        let q = qos_yaml(Qos::DEFAULT);
        assert!(q.contains("reliability: 1") && q.contains("durability: 2"));
        assert!(q.contains("depth: 10") && q.contains("history: 1"));
        assert!(qos_yaml(Qos::LATCHED).contains("durability: 1"));
    }

    #[test]
    fn an_existing_output_is_refused_before_anything_is_read() {
        let d = tempfile::tempdir().unwrap();
        let e = export_rosbag(d.path(), d.path(), Source::Auto).unwrap_err();
        assert!(e.0.contains("exists already"), "{e}");
        let e = export_rosbag(&d.path().join("none"), &d.path().join("b"), Source::Auto);
        assert!(e.unwrap_err().0.contains("not a directory"));
    }
}
