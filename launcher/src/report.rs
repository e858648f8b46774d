//! After a run: fault timings from `formation.csv`, the processes' IPC
//! counters, the result table.

use crate::fault::{Fault, Target};
use fleet_common::rundir::{FaultRecord, Summary, VehicleRecord};
use std::path::Path;

/// `YYYYmmdd-HHMMSS` (UTC) for default run directory names.
pub fn timestamp() -> String {
    let (y, m, d, h, min, s) = civil_now();
    format!("{y:04}{m:02}{d:02}-{h:02}{min:02}{s:02}")
}

/// Now, UTC, ISO 8601 (`2026-12-16T21:05:09Z`).
pub fn iso_date() -> String {
    let (y, m, d, h, min, s) = civil_now();
    format!("{y:04}-{m:02}-{d:02}T{h:02}:{min:02}:{s:02}Z")
}

/// Who made a run, how it was called and when (`summary.json`).
pub fn provenance() -> fleet_common::rundir::Provenance {
    fleet_common::rundir::Provenance {
        version: env!("CARGO_PKG_VERSION").to_string(),
        commit: option_env!("FLEET_GIT_COMMIT").map(str::to_string),
        command_line: std::env::args().collect(),
        date: iso_date(),
    }
}

/// Now, UTC: (year, month, day, hour, minute, second).
fn civil_now() -> (i64, i64, i64, i64, i64, i64) {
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
    (y, m, d, rem / 3600, rem % 3600 / 60, rem % 60)
}

/// One row of `formation.csv`.
pub use fleet_common::rundir::FormationRecord as Row;

/// The record of fault `f` (docs/architecture.md, "Faults the fleet survives"):
/// detected when the coordinator's set of vehicles (active or joining;
/// for the coordinator itself, the presence of its status) changed;
/// re-formed at the first tick after detection at which the polygon has
/// its new membership with nobody still joining, radius error < 2 % of
/// r_P, angle error < 0.05 rad, and the centre within 5 % of r_P of the
/// true isocline (tracking).
pub fn fault_record(f: &Fault, rows: &[Row], r_p: f64) -> FaultRecord {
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
    FaultRecord {
        target: f.target.label(),
        kind: f.kind.as_str().to_string(),
        at_s: f.at_s,
        detected_s: detected,
        reformed_s: reformed,
    }
}

/// The short result table printed after a run.
pub fn print_table(s: &Summary, dir: &Path) {
    println!();
    println!(
        "  {} ({}, {} mode, strategy {})",
        s.scenario, s.terrain, s.mode, s.strategy
    );
    println!("  ───────────────────────────────────────────────");
    match &s.survey {
        Some(survey) => print_survey(survey, s.formation_radius),
        None => print_tracking(s),
    }
    print_fleet(s);
    print_status(s);
    print_run(s);
    println!();
    println!("Results: {}", dir.display());
}

/// A figure with two decimals, `—` where it does not exist.
fn two(v: Option<f64>) -> String {
    v.map(|x| format!("{x:.2}")).unwrap_or_else(|| "—".into())
}

/// A distance as a percentage of the formation radius `r`.
fn of_radius(v: Option<f64>, r: f64) -> String {
    v.map(|x| format!("{:.2} %", 100.0 * x / r))
        .unwrap_or_else(|| "—".into())
}

/// How close the centre stayed to the isocline, and how much of it the
/// fleet covered.
fn print_tracking(s: &Summary) {
    let (r, t) = (s.formation_radius, &s.tracking);
    for (label, v) in [
        ("  distance to isocline   RMS", t.rms_distance),
        ("                         p95", t.p95_distance),
        ("                         max", t.max_distance),
    ] {
        println!("{label} {:>8}  ({})", two(v), of_radius(v, r));
    }
    let coverage = t
        .coverage
        .map(|c| format!("{:.1} %", 100.0 * c))
        .unwrap_or("—".into());
    match t.reachable_length {
        // An open isocline: coverage is of the stretch the formation can
        // reach, and the fleet turns round at its ends.
        Some(len) => {
            println!("  coverage of the stretch     {coverage:>8} of {len:.0}");
            println!(
                "  turns at its ends           {:>8}",
                t.turns.map(|n| n.to_string()).unwrap_or("—".into())
            );
        }
        None => println!("  coverage of the loop        {coverage:>8}"),
    }
    println!(
        "  first contact / loop        {:>8} s / {} s",
        two(t.first_contact_s),
        two(t.loop_time_s)
    );
}

/// A survey: each level's chart, the map and the path.
fn print_survey(v: &fleet_common::rundir::SurveySummary, r: f64) {
    match v.lane_spacing {
        Some(d) => println!(
            "  survey (lawnmower)          lanes {:.1} apart, ended: {}",
            d, v.ended
        ),
        None => println!(
            "  survey (isoclines)          {} of {} levels, ended: {}",
            v.levels_done, v.levels_total, v.ended
        ),
    }
    println!("  level      chart mean  Hausdorff  charted  (of all)  tracking RMS  coverage");
    for l in &v.levels {
        let pct = |x: Option<f64>| {
            x.map(|c| format!("{:.1} %", 100.0 * c))
                .unwrap_or("—".into())
        };
        println!(
            "  {:<9} {:>11} {:>10} {:>8} {:>9} {:>13} {:>9}",
            fleet_common::decimal::readable(l.level).to_string(),
            of_radius(l.mean_error, r),
            of_radius(l.hausdorff, r),
            pct(l.reachable_charted_fraction),
            pct(l.charted_fraction),
            of_radius(l.tracking_rms, r),
            pct(l.coverage),
        );
    }
    let rel = |x: Option<f64>| {
        x.map(|c| format!("{:.2} % of range", 100.0 * c))
            .unwrap_or("—".into())
    };
    println!(
        "  map RMSE (natural neighbour) {:>8}  ({})",
        two(v.map_rmse),
        rel(v.map_rmse_rel)
    );
    if let Some(g) = &v.gradient_map {
        println!(
            "  map RMSE (Sibson C1)         {:>8}  ({})",
            two(g.map_rmse),
            rel(g.map_rmse_rel)
        );
    }
    println!("  map at the readings RMSE     {:>8}", two(v.readings_rmse));
    println!(
        "  path, summed over vehicles   {:>8.2} km, {} readings",
        v.path_km, v.readings
    );
}

/// The formation, the vehicles, the bus and the faults.
fn print_fleet(s: &Summary) {
    println!(
        "  formation radius error RMS  {:>8}",
        s.formation
            .rms_radius_error_rel
            .map(|x| format!("{:.3} %", 100.0 * x))
            .unwrap_or("—".into())
    );
    println!(
        "  vehicles started / at end   {:>8} / {}",
        s.vehicles.started, s.vehicles.final_active
    );
    println!("  messages rejected           {:>8}", s.messages.rejected);
    if let Some(l) = s
        .ipc
        .as_ref()
        .and_then(|i| i.sensor_to_command_latency.as_ref())
        .filter(|_| s.mode == "realtime")
    {
        println!(
            "  sensor→command latency      p50 {:.0} µs, p99 {:.0} µs, max {:.0} µs",
            l.p50_us, l.p99_us, l.max_us
        );
    }
    for fault in &s.faults {
        println!(
            "  fault {} {} at {} s: detected {} s, re-formed {} s",
            fault.kind,
            fault.target,
            two(Some(fault.at_s)),
            two(fault.detected_s),
            two(fault.reformed_s)
        );
    }
}

/// The status where it is not plain success, with the closest approach.
fn print_status(s: &Summary) {
    use fleet_common::rundir::RunStatus;
    if !matches!(
        RunStatus::parse(&s.status),
        Some(RunStatus::Completed | RunStatus::Holding)
    ) {
        println!("  status                      {}", s.status);
        if let Some(d) = s.tracking.closest_distance {
            println!(
                "  closest approach            {:>8}  ({}) at {} s",
                two(Some(d)),
                of_radius(Some(d), s.formation_radius),
                two(s.tracking.closest_at_s)
            );
        }
    }
    if let Some(since) = s.holding_since_s {
        println!("  status                      holding since {since:.2} s: fewer than three vehicles left");
    }
}

/// Where the processes ran, and how fast.
fn print_run(s: &Summary) {
    if let Some(p) = &s.placement {
        let reused = match p.probe.and_then(|x| x.reused_after_s) {
            Some(age) => format!(", its measurement of {age:.0} s ago"),
            None => String::new(),
        };
        println!(
            "  placement                   {:>8} (--cpus {}{reused})",
            p.label, p.requested
        );
    }
    // A slow-motion realtime run makes less than a tick a second.
    let rate = match s.ticks_per_s {
        None => "—".to_string(),
        Some(r) if r < 10.0 => format!("{r:.2}"),
        Some(r) => format!("{r:.0}"),
    };
    println!(
        "  {} ticks in {:.2} s wall (tick loop {rate} ticks/s)",
        s.ticks, s.wall_time_s,
    );
}

/// Position of vehicle `id` at time `t` from `vehicles.csv` (the last row
/// at or before t).
pub fn vehicle_position(rows: &[VehicleRecord], id: usize, t: f64) -> Option<fleet_common::Vec2> {
    rows.iter()
        .take_while(|r| r.t <= t + 1e-9)
        .filter(|r| r.row.id == id)
        .last()
        .map(|r| fleet_common::Vec2::new(r.row.x, r.row.y))
}
