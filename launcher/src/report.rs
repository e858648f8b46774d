//! After a run: fault timings from `formation.csv`, the processes' IPC
//! counters, the result table.

use super::cli::{Fault, Target};
use serde_json::{json, Value};
use std::path::Path;

/// `YYYYmmdd-HHMMSS` (UTC) for default run directory names.
pub fn timestamp() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0) as i64;
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    // Civil date from days since 1970-01-01 (H. Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}{m:02}{d:02}-{:02}{:02}{:02}",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

/// One row of `formation.csv` (the fields the fault timings need).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Row {
    pub t: f64,
    pub phase: u32,
    pub active: usize,
    pub distance: f64,
    pub radius_error: f64,
    pub angle_error: f64,
    pub joining: usize,
}

pub fn read_formation(dir: &Path) -> Option<Vec<Row>> {
    let text = std::fs::read_to_string(dir.join("formation.csv")).ok()?;
    let mut rows = Vec::new();
    for line in text.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        if f.len() < 12 {
            continue;
        }
        let num = |i: usize| f[i].parse::<f64>().unwrap_or(f64::NAN);
        rows.push(Row {
            t: num(0),
            phase: f[5].parse().unwrap_or(0),
            active: f[6].parse().unwrap_or(0),
            distance: num(8),
            radius_error: num(10),
            angle_error: num(11),
            joining: f.get(12).and_then(|v| v.parse().ok()).unwrap_or(0),
        });
    }
    Some(rows)
}

/// `{target, kind, at_s, detected_s, reformed_s}` (ARCHITECTURE.md):
/// detected when the coordinator's set of vehicles (active or joining;
/// for the coordinator itself, the presence of its status) changed;
/// re-formed at the first tick after detection at which the polygon has
/// its new membership with nobody still joining, radius error < 2 % of
/// r_P, angle error < 0.05 rad, and the centre within 5 % of r_P of the
/// true isocline (tracking).
pub fn fault_json(f: &Fault, rows: &[Row], r_p: f64) -> Value {
    let before = rows.iter().rev().find(|r| r.t < f.at_s - 1e-9);
    let after: Vec<&Row> = rows.iter().filter(|r| r.t >= f.at_s - 1e-9).collect();
    let detected = match (f.target, f.kind) {
        (Target::Coordinator, k) if k.loses() => after.iter().find(|r| r.phase == 0).map(|r| r.t),
        (Target::Coordinator, _) => after.iter().find(|r| r.phase != 0).map(|r| r.t),
        (Target::World, _) => None,
        (Target::Vehicle(_), kind) => before.and_then(|b| {
            after
                .iter()
                .find(|r| {
                    r.phase != 0
                        && if kind.loses() {
                            r.active + r.joining < b.active + b.joining
                        } else {
                            r.active + r.joining > b.active + b.joining
                        }
                })
                .map(|r| r.t)
        }),
    };
    let reformed = detected.and_then(|td| {
        after
            .iter()
            .find(|r| {
                r.t >= td
                    && r.phase == 2
                    && r.joining == 0
                    && before.is_none_or(|b| {
                        f.target == Target::Coordinator
                            || if f.kind.loses() {
                                r.active < b.active
                            } else {
                                r.active > b.active
                            }
                    })
                    && r.radius_error < 0.02
                    && r.angle_error < 0.05
                    && r.distance <= 0.05 * r_p
            })
            .map(|r| r.t)
    });
    json!({
        "target": f.target.label(),
        "kind": f.kind.as_str(),
        "at_s": f.at_s,
        "detected_s": detected,
        "reformed_s": reformed,
    })
}

/// Merges the `ipc-*.json` files of every process: per-service totals,
/// the rejected count, realtime latency.
pub fn merge_ipc(dir: &Path) -> (Value, u64, Value) {
    let mut per_service: std::collections::BTreeMap<String, (u64, u64, u64)> = Default::default();
    let mut processes = serde_json::Map::new();
    let mut latency = Value::Null;
    let mut missed = 0u64;
    let (mut cpu_steady, mut steady_wall, mut cpu_total, mut peak_rss) =
        (0.0f64, 0.0f64, 0.0f64, 0u64);
    if let Ok(rd) = std::fs::read_dir(dir) {
        let mut files: Vec<_> = rd.flatten().map(|e| e.path()).collect();
        files.sort();
        for p in files {
            let name = p
                .file_name()
                .map(|n| n.to_string_lossy().to_string())
                .unwrap_or_default();
            if !(name.starts_with("ipc-") && name.ends_with(".json")) {
                continue;
            }
            let Ok(text) = std::fs::read_to_string(&p) else {
                continue;
            };
            let Ok(st) = serde_json::from_str::<fleet_common::process::IpcStats>(&text) else {
                continue;
            };
            for port in &st.ports {
                let e = per_service.entry(port.service.clone()).or_default();
                e.0 += port.sent;
                e.1 += port.received;
                e.2 += port.rejected;
            }
            if let Some(l) = &st.latency_us {
                latency = json!({"samples": l.samples, "p50_us": l.p50, "p99_us": l.p99, "max_us": l.max});
            }
            missed += st.missed_deadlines;
            cpu_total += st.cpu_total_s;
            cpu_steady += st.cpu_steady_s.unwrap_or(0.0);
            if st.node == fleet_common::process::WORLD_NODE {
                steady_wall = st.steady_wall_s.unwrap_or(0.0);
            }
            peak_rss = peak_rss.max(st.max_rss_kb);
            processes.insert(
                st.node.clone(),
                json!({"ports": st.ports, "reject_reasons": st.reject_reasons}),
            );
        }
    }
    let rejected: u64 = per_service.values().map(|v| v.2).sum();
    let services: serde_json::Map<String, Value> = per_service
        .iter()
        .map(|(k, v)| {
            (
                k.clone(),
                json!({"sent": v.0, "received": v.1, "rejected": v.2}),
            )
        })
        .collect();
    let by_service: serde_json::Map<String, Value> = per_service
        .iter()
        .map(|(k, v)| (k.clone(), json!(v.2)))
        .collect();
    (
        json!({
            "services": services,
            "sensor_to_command_latency": latency,
            "missed_deadlines": missed,
            "cpu_total_s": cpu_total,
            "cpu_steady_s": cpu_steady,
            "steady_wall_s": steady_wall,
            "cpu_percent_of_one_core": if steady_wall > 0.0 { json!(100.0 * cpu_steady / steady_wall) } else { Value::Null },
            "peak_rss_mb": peak_rss as f64 / 1024.0,
            "processes": processes,
        }),
        rejected,
        Value::Object(by_service),
    )
}

/// The short result table printed after a run.
pub fn print_table(s: &Value, dir: &Path) {
    let r = s["formation_radius"].as_f64().unwrap_or(1.0);
    let t = &s["tracking"];
    let f = |v: &Value| {
        v.as_f64()
            .map(|x| format!("{x:.2}"))
            .unwrap_or_else(|| "—".into())
    };
    let pct = |v: &Value| {
        v.as_f64()
            .map(|x| format!("{:.2} %", 100.0 * x / r))
            .unwrap_or_else(|| "—".into())
    };
    println!();
    println!(
        "  {} ({}, {} mode, strategy {})",
        s["scenario"].as_str().unwrap_or("?"),
        s["terrain"].as_str().unwrap_or("?"),
        s["mode"].as_str().unwrap_or("?"),
        s["strategy"].as_str().unwrap_or("?")
    );
    println!("  ───────────────────────────────────────────────");
    println!(
        "  distance to isocline   RMS {:>8}  ({})",
        f(&t["rms_distance"]),
        pct(&t["rms_distance"])
    );
    println!(
        "                         p95 {:>8}  ({})",
        f(&t["p95_distance"]),
        pct(&t["p95_distance"])
    );
    println!(
        "                         max {:>8}  ({})",
        f(&t["max_distance"]),
        pct(&t["max_distance"])
    );
    println!(
        "  coverage of the loop        {:>8}",
        t["coverage"]
            .as_f64()
            .map(|c| format!("{:.1} %", 100.0 * c))
            .unwrap_or("—".into())
    );
    println!(
        "  first contact / loop        {:>8} s / {} s",
        f(&t["first_contact_s"]),
        f(&t["loop_time_s"])
    );
    println!(
        "  formation radius error RMS  {:>8}",
        s["formation"]["rms_radius_error_rel"]
            .as_f64()
            .map(|x| format!("{:.3} %", 100.0 * x))
            .unwrap_or("—".into())
    );
    println!(
        "  vehicles started / at end   {:>8} / {}",
        s["vehicles"]["started"], s["vehicles"]["final_active"]
    );
    println!(
        "  messages rejected           {:>8}",
        s["messages"]["rejected"]
    );
    if let Some(l) = s["ipc"]["sensor_to_command_latency"]
        .as_object()
        .filter(|_| s["mode"] == "realtime")
    {
        println!(
            "  sensor→command latency      p50 {:.0} µs, p99 {:.0} µs, max {:.0} µs",
            l["p50_us"].as_f64().unwrap_or(0.0),
            l["p99_us"].as_f64().unwrap_or(0.0),
            l["max_us"].as_f64().unwrap_or(0.0)
        );
    }
    for fault in s["faults"].as_array().into_iter().flatten() {
        println!(
            "  fault {} {} at {} s: detected {} s, re-formed {} s",
            fault["kind"].as_str().unwrap_or(""),
            fault["target"].as_str().unwrap_or(""),
            f(&fault["at_s"]),
            f(&fault["detected_s"]),
            f(&fault["reformed_s"])
        );
    }
    if let Some(since) = s["holding_since_s"].as_f64() {
        println!("  status                      holding since {since:.2} s: fewer than three vehicles left");
    }
    println!(
        "  {} ticks in {:.2} s wall (tick loop {:.0} ticks/s)",
        s["ticks"],
        s["wall_time_s"].as_f64().unwrap_or(0.0),
        s["ticks_per_s"].as_f64().unwrap_or(0.0)
    );
    println!();
    println!("Results: {}", dir.display());
}

/// Position of vehicle `id` at time `t` from `vehicles.csv` (the last row
/// at or before t).
pub fn vehicle_position(dir: &Path, id: usize, t: f64) -> Option<fleet_common::Vec2> {
    let text = std::fs::read_to_string(dir.join("vehicles.csv")).ok()?;
    let mut found = None;
    for line in text.lines().skip(1) {
        let mut f = line.split(',');
        let (Some(tt), Some(v), Some(x), Some(y)) = (f.next(), f.next(), f.next(), f.next()) else {
            continue;
        };
        let tt: f64 = tt.parse().unwrap_or(f64::NAN);
        if tt > t + 1e-9 {
            break;
        }
        if v.parse::<usize>().ok() == Some(id) {
            found = Some((x.parse().ok()?, y.parse().ok()?));
        }
    }
    found.map(|(x, y): (f64, f64)| fleet_common::Vec2::new(x, y))
}
