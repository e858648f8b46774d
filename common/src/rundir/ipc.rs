//! What each process counted on the bus (`ipc-<node>.json`), and their sum
//! in `summary.json`.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// Message counters of one port, for `summary.json`'s `ipc` object.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PortStats {
    pub service: String,
    pub sent: u64,
    pub received: u64,
    pub rejected: u64,
}

impl PortStats {
    pub fn new(service: &str, sent: u64, received: u64, rejected: u64) -> Self {
        PortStats {
            service: service.to_string(),
            sent,
            received,
            rejected,
        }
    }
}

/// What a process counted over its run.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct IpcStats {
    pub node: String,
    pub ports: Vec<PortStats>,
    /// Why messages were rejected (first few reasons, for the log).
    pub reject_reasons: Vec<String>,
    /// Sensor-to-command latencies, µs (the world, realtime mode only).
    pub latency_us: Option<LatencyStats>,
    /// Ticks whose deadline passed without every live vehicle answering.
    pub missed_deadlines: u64,
    /// CPU seconds (user + system) over the whole process life.
    pub cpu_total_s: f64,
    /// CPU seconds from the first warm tick to exit, and the wall time over
    /// which they were spent.
    pub cpu_steady_s: Option<f64>,
    pub steady_wall_s: Option<f64>,
    /// Peak resident memory, kB.
    pub max_rss_kb: u64,
    /// Voluntary context switches (blocking waits) per tick over the
    /// steady window.
    #[serde(default)]
    pub wakeups_per_tick: Option<f64>,
}

/// Latency percentiles, µs.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LatencyStats {
    pub samples: u64,
    pub p50: f64,
    pub p99: f64,
    pub max: f64,
}

impl LatencyStats {
    pub fn from_samples(mut v: Vec<f64>) -> Option<LatencyStats> {
        if v.is_empty() {
            return None;
        }
        v.sort_by(|a, b| a.total_cmp(b));
        let q = |f: f64| v[((f * (v.len() - 1) as f64).round() as usize).min(v.len() - 1)];
        Some(LatencyStats {
            samples: v.len() as u64,
            p50: q(0.5),
            p99: q(0.99),
            max: *v.last().unwrap(),
        })
    }
}

impl IpcStats {
    /// Writes `ipc-<node>.json` in the run directory `out`; a failure is
    /// logged (the run's figures are then missing, not wrong).
    pub fn write(&self, out: &Path) {
        if let Err(e) = super::RunDir::new(out).write_ipc_stats(self) {
            tracing::warn!("{e}");
        }
    }

    /// Notes `n` samples refused for their layout fingerprint.
    pub fn note_foreign(&mut self, service: &str, n: u64) {
        if n > 0 {
            self.note_reject(
                service,
                format!("{n} samples with another message layout fingerprint (a peer of another build, architecture or byte order)"),
            );
        }
    }

    pub fn note_reject(&mut self, service: &str, why: impl std::fmt::Display) {
        if self.reject_reasons.len() < 20 {
            self.reject_reasons.push(format!("{service}: {why}"));
        }
    }
}

/// Rejected messages.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Messages {
    pub rejected: u64,
    pub rejected_by_service: BTreeMap<String, u64>,
}

/// Totals of one service over every process.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ServiceTotals {
    pub sent: u64,
    pub received: u64,
    pub rejected: u64,
}

/// Sensor-to-command latency percentiles, µs.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Latency {
    pub samples: u64,
    pub p50_us: f64,
    pub p99_us: f64,
    pub max_us: f64,
}

/// One process's counters.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ProcessIpc {
    pub ports: Vec<PortStats>,
    pub reject_reasons: Vec<String>,
    /// Wake-ups (blocking waits) per tick over the steady window.
    #[serde(default)]
    pub wakeups_per_tick: Option<f64>,
}

/// The IPC figures of a run over processes.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct IpcSummary {
    pub services: BTreeMap<String, ServiceTotals>,
    pub sensor_to_command_latency: Option<Latency>,
    pub missed_deadlines: u64,
    pub cpu_total_s: f64,
    pub cpu_steady_s: f64,
    pub steady_wall_s: f64,
    pub cpu_percent_of_one_core: Option<f64>,
    pub peak_rss_mb: f64,
    /// Wake-ups (blocking waits) per tick of every process together over
    /// the steady window.
    pub wakeups_per_tick: Option<f64>,
    pub processes: BTreeMap<String, ProcessIpc>,
}

impl IpcSummary {
    /// Merges every process's `ipc-<node>.json`.
    pub fn merge(stats: &[IpcStats]) -> IpcSummary {
        let mut s = IpcSummary::default();
        let mut peak_rss_kb = 0u64;
        for st in stats {
            for port in &st.ports {
                let e = s.services.entry(port.service.clone()).or_default();
                e.sent += port.sent;
                e.received += port.received;
                e.rejected += port.rejected;
            }
            if let Some(l) = &st.latency_us {
                s.sensor_to_command_latency = Some(Latency {
                    samples: l.samples,
                    p50_us: l.p50,
                    p99_us: l.p99,
                    max_us: l.max,
                });
            }
            s.missed_deadlines += st.missed_deadlines;
            s.cpu_total_s += st.cpu_total_s;
            s.cpu_steady_s += st.cpu_steady_s.unwrap_or(0.0);
            if st.node == crate::node::WORLD_NODE {
                s.steady_wall_s = st.steady_wall_s.unwrap_or(0.0);
            }
            peak_rss_kb = peak_rss_kb.max(st.max_rss_kb);
            s.processes.insert(
                st.node.clone(),
                ProcessIpc {
                    ports: st.ports.clone(),
                    reject_reasons: st.reject_reasons.clone(),
                    wakeups_per_tick: st.wakeups_per_tick,
                },
            );
        }
        s.cpu_percent_of_one_core =
            (s.steady_wall_s > 0.0).then(|| 100.0 * s.cpu_steady_s / s.steady_wall_s);
        s.peak_rss_mb = peak_rss_kb as f64 / 1024.0;
        let w: Vec<f64> = stats.iter().filter_map(|st| st.wakeups_per_tick).collect();
        s.wakeups_per_tick = (!w.is_empty()).then(|| w.iter().sum());
        s
    }

    /// Rejections: the total and per service.
    pub fn messages(&self) -> Messages {
        Messages {
            rejected: self.services.values().map(|v| v.rejected).sum(),
            rejected_by_service: self
                .services
                .iter()
                .map(|(k, v)| (k.clone(), v.rejected))
                .collect(),
        }
    }
}
