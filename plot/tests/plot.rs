//! Result plots (`fleet_plot`): from a hand-made run directory
//! (vehicles circling a centre that follows the level-4000 isocline of
//! `hills`) `write_plots` writes plot.svg, plot.png and tracking.svg; bad
//! input gives errors that name the file and line.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use std::sync::Arc;

use fleet_common::geom::{v2, Vec2};
use fleet_plot::{write_plots, FaultMark, PlotError};
use fleet_world::metrics::TrueIsocline;
use fleet_world::terrain::AscGrid;
use fleet_world::terrain::{Rugged, Terrain};

const DT: f64 = 0.01;
const R: f64 = 100.0;

/// A fresh empty directory under the test target's scratch space.
fn scratch(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("plot-{name}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Point at arc length `s` along the (closed) first truth line, and its
/// unit normal.
fn along(truth: &TrueIsocline, s: f64) -> (Vec2, Vec2) {
    let pts = &truth.lines()[0].points;
    let total: f64 = (0..pts.len())
        .map(|i| (pts[(i + 1) % pts.len()] - pts[i]).norm())
        .sum();
    let mut s = s.rem_euclid(total);
    for i in 0..pts.len() {
        let (a, b) = (pts[i], pts[(i + 1) % pts.len()]);
        let l = (b - a).norm();
        if s <= l && l > 0.0 {
            let u = (b - a) / l;
            return (a + u * s, v2(u.y, -u.x));
        }
        s -= l;
    }
    (pts[0], v2(1.0, 0.0))
}

/// Writes a synthetic run: `n` vehicles circling a centre that approaches
/// and then follows the true isocline, for `ticks` ticks; vehicle `kill.0`
/// dies at tick `kill.1`. Returns the fault marks.
fn synthetic_run(
    dir: &Path,
    truth: &TrueIsocline,
    n: usize,
    ticks: usize,
    kill: Option<(usize, usize)>,
) -> Vec<FaultMark> {
    let mut veh = String::from("t,vehicle,x,y,theta,v,omega,measured,true_value,alive\n");
    let mut form = String::from(
        "t,cx,cy,desired_cx,desired_cy,phase,active,isocline_found,distance_to_isocline,level_error,radius_error,angle_error\n",
    );
    let mut dead_at: Option<Vec2> = None;
    let mut last = vec![v2(0.0, 0.0); n];
    for k in 0..ticks {
        let t = k as f64 * DT;
        let (p, nrm) = along(truth, 40.0 * t);
        let off = 320.0 * (-t / 2.5).exp() + 4.0 * (0.7 * t).sin();
        let c = p + nrm * off;
        let r = R * (1.0 + 0.6 * (-t / 2.0).exp());
        let mut alive_n = 0;
        for (i, last) in last.iter_mut().enumerate() {
            let alive = kill.is_none_or(|(j, at)| i != j || k < at);
            if alive {
                let a = std::f64::consts::TAU * i as f64 / n as f64 + 0.35 * t;
                let wobble = 1.0 + 0.04 * (1.3 * t + i as f64).sin();
                *last = c + v2(a.cos(), a.sin()) * r * wobble;
                alive_n += 1;
            } else if dead_at.is_none() {
                dead_at = Some(*last);
            }
            let measured = if k % 7 == 0 {
                String::new()
            } else {
                format!("{}", 4000.0 + off)
            };
            writeln!(
                veh,
                "{},{},{},{},{},{},{},{},{},{}",
                t,
                i,
                last.x,
                last.y,
                0.35 * t,
                40.0,
                0.35,
                measured,
                4000.0 + off,
                alive as u8
            )
            .unwrap();
        }
        let phase = if alive_n < 3 {
            3
        } else if t < 3.0 {
            1
        } else {
            2
        };
        let d = if k < 10 {
            "inf".to_string()
        } else if k == 10 {
            "NaN".to_string()
        } else {
            format!("{}", truth.index.distance(c))
        };
        let re = 0.6 * (-t / 2.0).exp() + 0.004 * (3.0 * t).sin().abs();
        writeln!(
            form,
            "{},{},{},{},{},{},{},1,{},,{},0.01",
            t, c.x, c.y, p.x, p.y, phase, alive_n, d, re
        )
        .unwrap();
    }
    std::fs::write(dir.join("vehicles.csv"), veh).unwrap();
    std::fs::write(dir.join("formation.csv"), form).unwrap();
    kill.map(|(j, at)| FaultMark {
        label: format!("vehicle-{j} killed"),
        t: at as f64 * DT,
        at: dead_at,
    })
    .into_iter()
    .collect()
}

/// (width, height) from a PNG's IHDR, after checking the signature.
fn png_size(bytes: &[u8]) -> (u32, u32) {
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
    assert_eq!(&bytes[12..16], b"IHDR");
    let be = |b: &[u8]| u32::from_be_bytes([b[0], b[1], b[2], b[3]]);
    (be(&bytes[16..20]), be(&bytes[20..24]))
}

/// The `stroke` and number of points of each `<polyline>` of an SVG.
fn polylines(svg: &str) -> Vec<(String, usize)> {
    svg.split("<polyline")
        .skip(1)
        .map(|el| {
            let el = &el[..el.find("/>").unwrap_or(el.len())];
            let attr = |name: &str| {
                let i = el.find(&format!("{name}=\"")).map(|i| i + name.len() + 2)?;
                Some(el[i..i + el[i..].find('"')?].to_string())
            };
            let points = attr("points")
                .unwrap_or_default()
                .split_whitespace()
                .count();
            (attr("stroke").unwrap_or_default(), points)
        })
        .collect()
}

#[test]
fn writes_map_png_and_tracking_figures() {
    let dir = scratch("three-vehicles");
    let terrain = Terrain::Hills;
    let truth = TrueIsocline::extract(&terrain, 4000.0);
    let faults = synthetic_run(&dir, &truth, 3, 2000, None);
    write_plots(&dir, &terrain, &truth, "circling · strategy test", &faults).unwrap();

    let png = std::fs::read(dir.join("plot.png")).unwrap();
    assert_eq!(png_size(&png), (1400, 1100));
    assert!(png.len() > 50_000, "PNG of {} bytes", png.len());

    let svg = std::fs::read_to_string(dir.join("plot.svg")).unwrap();
    assert!(svg.contains("circling · strategy test"));
    assert!(svg.contains("RMS distance"));
    for i in 0..3 {
        assert!(
            svg.contains(&format!("vehicle-{i}")),
            "legend names vehicle-{i}"
        );
    }
    // One long path per vehicle plus the centre's, each in its own colour,
    // decimated to at most about 4000 points.
    let long: Vec<(String, usize)> = polylines(&svg).into_iter().filter(|p| p.1 > 100).collect();
    let mut strokes: Vec<&str> = long.iter().map(|p| p.0.as_str()).collect();
    strokes.sort();
    strokes.dedup();
    assert!(strokes.contains(&"#000000"), "the centre's path");
    let vehicles = strokes
        .iter()
        .filter(|s| !["#000000", "#E66101"].contains(s));
    assert_eq!(vehicles.count(), 3, "one colour per vehicle: {strokes:?}");
    assert!(long.iter().all(|p| p.1 <= 4100), "{long:?}");

    let tr = std::fs::read_to_string(dir.join("tracking.svg")).unwrap();
    assert!(tr.contains("circling · strategy test"));
    for s in ["forming", "keeping", "time (s)", "radius error"] {
        assert!(tr.contains(s), "tracking.svg lacks {s:?}");
    }
}

#[test]
fn faults_and_long_runs_are_marked_and_decimated() {
    let dir = scratch("kill");
    let terrain = Terrain::Hills;
    let truth = TrueIsocline::extract(&terrain, 4000.0);
    let faults = synthetic_run(&dir, &truth, 3, 9000, Some((2, 5000)));
    assert!(faults[0].at.is_some());
    write_plots(&dir, &terrain, &truth, "kill test", &faults).unwrap();
    let svg = std::fs::read_to_string(dir.join("plot.svg")).unwrap();
    assert!(
        svg.contains("vehicle-2 killed 50.0 s"),
        "map labels the fault"
    );
    let long: Vec<(String, usize)> = polylines(&svg).into_iter().filter(|p| p.1 > 100).collect();
    assert!(
        !long.is_empty() && long.iter().all(|p| p.1 <= 4100),
        "{long:?}"
    );
    let tr = std::fs::read_to_string(dir.join("tracking.svg")).unwrap();
    assert!(tr.contains("vehicle-2 killed 50.0 s"));
    assert!(
        tr.contains("holding"),
        "the phase change to holding is labelled"
    );
    // A red line at the fault in both panels.
    assert!(tr.matches("stroke=\"#D62728\"").count() >= 2);
}

#[test]
fn malformed_csv_names_file_and_line() {
    let dir = scratch("bad-csv");
    let terrain = Terrain::Hills;
    let truth = TrueIsocline::extract(&terrain, 4000.0);
    synthetic_run(&dir, &truth, 3, 20, None);
    let path = dir.join("vehicles.csv");
    let text = std::fs::read_to_string(&path).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let mut f: Vec<&str> = lines[4].split(',').collect();
    f[2] = "abc";
    lines[4] = f.join(",");
    std::fs::write(&path, lines.join("\n") + "\n").unwrap();
    match write_plots(&dir, &terrain, &truth, "bad", &[]) {
        Err(PlotError::Csv { file, line, reason }) => {
            assert!(file.ends_with("vehicles.csv"), "{file}");
            assert_eq!(line, 5);
            assert!(reason.contains("abc"), "{reason}");
        }
        other => panic!("expected a CSV error, got {other:?}"),
    }
    // A short row in formation.csv is named too.
    std::fs::write(&path, text).unwrap();
    let fpath = dir.join("formation.csv");
    let ftext = std::fs::read_to_string(&fpath).unwrap();
    std::fs::write(&fpath, ftext.replacen("\n0.02,", "\n0.02\n", 1)).unwrap();
    let err = write_plots(&dir, &terrain, &truth, "bad", &[]).unwrap_err();
    assert!(
        matches!(&err, PlotError::Csv { file, line: 4, .. } if file.ends_with("formation.csv")),
        "{err}"
    );
}

#[test]
fn missing_files_are_io_errors() {
    let dir = scratch("missing");
    let terrain = Terrain::Hills;
    let truth = TrueIsocline::extract(&terrain, 4000.0);
    let err = write_plots(&dir, &terrain, &truth, "none", &[]).unwrap_err();
    assert!(matches!(err, PlotError::Io(_)), "{err}");
    synthetic_run(&dir, &truth, 3, 20, None);
    std::fs::remove_file(dir.join("vehicles.csv")).unwrap();
    let err = write_plots(&dir, &terrain, &truth, "none", &[]).unwrap_err();
    assert!(matches!(err, PlotError::Io(_)), "{err}");
}

#[test]
fn a_run_without_ticks_still_plots() {
    let dir = scratch("empty");
    let terrain = Terrain::Hills;
    let truth = TrueIsocline::extract(&terrain, 4000.0);
    synthetic_run(&dir, &truth, 3, 0, None);
    write_plots(&dir, &terrain, &truth, "empty", &[]).unwrap();
    let svg = std::fs::read_to_string(dir.join("plot.svg")).unwrap();
    assert!(svg.contains("no contact with the isocline"));
    assert!(dir.join("tracking.svg").exists() && dir.join("plot.png").exists());
}

/// A 60 s, 5-vehicle run (6000 ticks) with a kill, left in the test's
/// scratch directory to look at; prints how long `write_plots` took.
#[test]
fn example_sixty_seconds_five_vehicles() {
    let dir = scratch("example");
    let terrain = Terrain::Hills;
    let truth = TrueIsocline::extract(&terrain, 4000.0);
    let faults = synthetic_run(&dir, &truth, 5, 6000, Some((2, 3000)));
    let t = std::time::Instant::now();
    write_plots(
        &dir,
        &terrain,
        &truth,
        "example · strategy 1 (synthetic)",
        &faults,
    )
    .unwrap();
    eprintln!("write_plots: {:?} -> {}", t.elapsed(), dir.display());
    for f in ["plot.svg", "plot.png", "tracking.svg"] {
        assert!(dir.join(f).metadata().unwrap().len() > 10_000, "{f}");
    }
}

/// The rugged terrain and a dozen vehicles: the legend names the first eight
/// and counts the rest.
#[test]
fn rugged_terrain_with_many_vehicles() {
    let dir = scratch("rugged");
    let terrain = Terrain::Rugged(Rugged::default());
    let truth = TrueIsocline::extract(&terrain, 4000.0);
    synthetic_run(&dir, &truth, 12, 3000, None);
    write_plots(&dir, &terrain, &truth, "rugged · 12 vehicles", &[]).unwrap();
    let svg = std::fs::read_to_string(dir.join("plot.svg")).unwrap();
    assert!(svg.contains("vehicle-7") && !svg.contains("vehicle-8<"));
    assert!(svg.contains("4 more vehicles"));
    assert_eq!(
        png_size(&std::fs::read(dir.join("plot.png")).unwrap()),
        (1400, 1100)
    );
}

/// A grid with NODATA (land) next to the path: land is grey and in the
/// legend; a fault without a position is marked at the centre.
#[test]
fn grid_terrain_with_land() {
    let dir = scratch("grid");
    let (n, cell) = (81usize, 25.0);
    let mut asc = format!(
        "ncols {n}\nnrows {n}\nxllcenter -1000\nyllcenter -1000\ncellsize {cell}\nNODATA_value -9999\n"
    );
    for row in (0..n).rev() {
        let line: Vec<String> = (0..n)
            .map(|col| {
                let (x, y) = (-1000.0 + col as f64 * cell, -1000.0 + row as f64 * cell);
                if (x - 650.0).hypot(y - 500.0) < 220.0 {
                    "-9999".to_string()
                } else {
                    format!("{}", 500.0 - 0.4 * x.hypot(y))
                }
            })
            .collect();
        asc.push_str(&line.join(" "));
        asc.push('\n');
    }
    let grid = AscGrid::parse(&asc, "bowl").unwrap();
    let terrain = Terrain::Grid(Arc::new(grid));
    let truth = TrueIsocline::extract(&terrain, 300.0);
    synthetic_run(&dir, &truth, 4, 3000, None);
    let faults = [FaultMark {
        label: "coordinator restarted".into(),
        t: 20.0,
        at: None,
    }];
    write_plots(&dir, &terrain, &truth, "grid · land", &faults).unwrap();
    let svg = std::fs::read_to_string(dir.join("plot.svg")).unwrap();
    assert!(svg.contains("land / no data"));
    assert!(svg.contains("coordinator restarted 20.0 s"));
}
