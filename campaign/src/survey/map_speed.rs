//! The map of a day-long survey: 10⁶ readings (five vehicles reading at
//! 2 Hz for 28 h, 1.5 m/s, a pentagon of radius 100 m following a ladder of
//! wobbly loops) onto a 1000 × 1000 grid of 5 m cells, with the merge
//! radius a survey's map uses (a quarter of a cell). Natural neighbour and
//! Sibson's C¹, each timed and with the process's peak memory.

use fleet_survey::grid::{Grid, GridSpec};
use fleet_survey::map::{reconstruct_with, MapOptions, Method, Reading};
use serde_json::json;
use std::f64::consts::TAU;
use std::time::Instant;

const CELL: f64 = 5.0;
const SIDE: usize = 1000;

/// Seabed height (m) of the synthetic area: a basin with ridges.
fn seabed(x: f64, y: f64) -> f64 {
    let (u, v) = (x / 5000.0, y / 5000.0);
    -120.0 - 60.0 * (-((u - 0.5).powi(2) + (v - 0.5).powi(2)) / 0.08).exp()
        + 8.0 * (6.0 * u + 1.0).sin() * (5.0 * v).cos()
}

/// The readings: a pentagon of radius 100 m whose centre goes round loops
/// of mean radius 150 m to 2100 m about the area's centre, one reading per
/// vehicle every 0.75 m of the centre's path, `total` in all.
fn tracks(total: usize) -> Vec<Reading> {
    let (c, r_min, r_max, formation, ds) = ([2500.0, 2500.0], 150.0, 2100.0, 100.0, 0.75);
    let loops = 12;
    let mut out = Vec::with_capacity(total);
    while out.len() < total {
        for k in 0..loops {
            let r0 = r_min + (r_max - r_min) * k as f64 / (loops - 1) as f64;
            let phase = 0.7 * k as f64 + out.len() as f64 * 1e-6;
            let centre = |t: f64| {
                let r = r0 * (1.0 + 0.12 * (3.0 * t + phase).sin());
                [c[0] + r * t.cos(), c[1] + r * t.sin()]
            };
            let mut t = 0.0;
            while t < TAU {
                let (p, q) = (centre(t), centre(t + 1e-4));
                let heading = (q[1] - p[1]).atan2(q[0] - p[0]);
                for i in 0..5 {
                    let a = heading + TAU * i as f64 / 5.0;
                    let (x, y) = (p[0] + formation * a.cos(), p[1] + formation * a.sin());
                    out.push(Reading::new(x, y, seabed(x, y)));
                    if out.len() == total {
                        return out;
                    }
                }
                t += ds / ((q[0] - p[0]).hypot(q[1] - p[1]) / 1e-4);
            }
        }
    }
    out
}

/// The process's peak resident memory, MiB (Linux `VmHWM`).
fn peak_mib() -> f64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<f64>().ok())
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

/// Resets the peak (Linux: `5` to clear_refs).
fn reset_peak() {
    let _ = std::fs::write("/proc/self/clear_refs", "5");
}

/// Measures and prints both maps' times and peak memory.
pub(crate) fn measure() {
    let spec = GridSpec {
        ncols: SIDE,
        nrows: SIDE,
        x0: 0.0,
        y0: 0.0,
        dx: CELL,
        dy: CELL,
    };
    let readings = tracks(1_000_000);
    let truth = Grid::from_fn(spec, seabed).expect("a valid grid");
    let options = MapOptions {
        merge_radius: CELL / 4.0,
    };
    for (name, method) in [
        ("natural-neighbour", Method::NaturalNeighbour),
        ("sibson-c1", Method::SibsonC1 { flatness: 0.5 }),
    ] {
        reset_peak();
        let t0 = Instant::now();
        let map = match reconstruct_with(&readings, &spec, method, &options) {
            Ok(m) => m,
            Err(e) => {
                eprintln!("map speed: {name}: {e}");
                continue;
            }
        };
        let secs = t0.elapsed().as_secs_f64();
        let (mut se, mut n) = (0.0, 0usize);
        for (m, t) in map.grid.values().iter().zip(truth.values()) {
            if let (Some(m), Some(t)) = (m, t) {
                se += (m - t).powi(2);
                n += 1;
            }
        }
        println!(
            "{}",
            json!({
                "measure": "survey_map_seconds",
                "method": name,
                "readings": readings.len(),
                "vertices": map.vertices,
                "cells": spec.ncols * spec.nrows,
                "cells_mapped": n,
                "rmse_m": (se / n.max(1) as f64).sqrt(),
                "value": secs,
                "unit": "s",
                "peak_rss_mib": peak_mib(),
                "target_s": 30.0,
            })
        );
    }
}

#[cfg(test)]
mod tests {
    use super::tracks;

    #[test]
    fn a_days_tracks_are_a_million_readings_inside_the_grid() {
        let r = tracks(1_000_000);
        assert_eq!(r.len(), 1_000_000);
        assert!(r
            .iter()
            .all(|p| (0.0..5000.0).contains(&p.x) && (0.0..5000.0).contains(&p.y)));
    }
}
