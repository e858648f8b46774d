//! ESRI ASCII grid fixtures (docs/architecture.md "Terrain input"): valid files
//! load and sample as documented; each invalid file fails with an error that
//! names the key or the line to fix.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use fleet_common::geom::{v2, Vec2};
use fleet_world::contour::marching_squares;
use fleet_world::terrain::Terrain;
use fleet_world::terrain::{AscGrid, GridError};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name)
}

fn load(name: &str) -> AscGrid {
    AscGrid::load(&fixture(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// The bilinear function stored in the ramp fixtures, in cell coordinates.
fn ramp(col: f64, row: f64) -> f64 {
    2.0 * col + 3.0 * row + 0.5 * col * row
}

#[test]
fn corner_and_centre_variants_describe_the_same_grid() {
    let a = load("ramp_corner.asc");
    let b = load("ramp_center.asc");
    assert_eq!(
        (a.name.as_str(), b.name.as_str()),
        ("ramp_corner", "ramp_center")
    );
    assert_eq!((a.ncols, a.nrows, a.cellsize), (5, 4, 10.0));
    assert_eq!((a.x0, a.y0), (105.0, 205.0));
    assert_eq!((a.x0, a.y0, a.cellsize), (b.x0, b.y0, b.cellsize));
    assert_eq!(a.bounds(), b.bounds());
    for row in 0..a.nrows {
        for col in 0..a.ncols {
            let c = a.cell_center(col, row);
            let want = ramp(col as f64, row as f64);
            assert_eq!(a.get(col, row), Some(want));
            assert_eq!(
                a.sample(c),
                Some(want),
                "corner variant at cell ({col}, {row})"
            );
            assert_eq!(
                b.sample(c),
                Some(want),
                "centre variant at cell ({col}, {row})"
            );
        }
    }
}

#[test]
fn sampling_is_exact_at_centres_and_bilinear_between() {
    let g = load("ramp_corner.asc");
    let b = g.bounds();
    assert_eq!((b.min, b.max), (v2(105.0, 205.0), v2(145.0, 235.0)));
    for k in 0..=40 {
        for m in 0..=30 {
            let p = v2(105.0 + k as f64, 205.0 + m as f64);
            let want = ramp(k as f64 / 10.0, m as f64 / 10.0);
            let got = g.sample(p).expect("inside the centres");
            assert!((got - want).abs() < 1e-9, "at {p:?}: {got} vs {want}");
        }
    }
    // Linear along a row between two centres.
    let (a, c) = (
        g.sample(v2(115.0, 215.0)).unwrap(),
        g.sample(v2(125.0, 215.0)).unwrap(),
    );
    assert!((g.sample(v2(118.0, 215.0)).unwrap() - (0.7 * a + 0.3 * c)).abs() < 1e-9);
    // Outside the rectangle of centres there is no value.
    for p in [
        v2(104.9, 210.0),
        v2(145.1, 210.0),
        v2(110.0, 204.9),
        v2(110.0, 235.1),
    ] {
        assert_eq!(g.sample(p), None, "{p:?}");
    }
    assert_eq!(g.min_max(), Some((0.0, ramp(4.0, 3.0))));
}

#[test]
fn nodata_cells_are_land() {
    let g = Arc::new(load("island.asc")); // CRLF line ends
    assert_eq!(g.nodata, Some(-9999.0));
    assert_eq!(g.get(2, 2), None);
    assert_eq!(g.get(3, 3), None);
    assert_eq!(g.get(2, 1), Some(3.0));
    assert_eq!(g.min_max(), Some((1.0, 3.0)));
    let t = Terrain::Grid(g.clone());
    assert_eq!(t.name(), "island");
    assert_eq!(t.truth_spacing(), 2.0);
    assert_eq!(t.value(g.cell_center(2, 2)), None); // a land cell
    assert_eq!(t.value(v2(4.0, 4.0)), None); // touches land
    assert_eq!(t.value(g.cell_center(1, 1)), Some(2.0)); // a sea cell next to land
    assert_eq!(t.value(v2(4.0, 3.0)), Some(2.5)); // between two sea cells
    assert_eq!(t.value(v2(0.5, 3.0)), None); // outside the centres
                                             // The truth stops at the coast: every line is open and on the level.
    let lines = marching_squares(&|p| t.truth_value(p), t.bounds(), t.truth_spacing(), 1.5);
    assert!(!lines.is_empty());
    for l in &lines {
        assert!(!l.closed, "{l:?}");
        for &p in &l.points {
            let v = t.truth_value(p).expect("contour point on land");
            assert!((v - 1.5).abs() < 1e-9, "{v} at {p:?}");
        }
    }
}

#[test]
fn grid_truth_of_a_cone_is_a_circle() {
    let t = Terrain::Grid(Arc::new(load("cone.asc")));
    assert_eq!(t.truth_spacing(), 25.0);
    let b = t.bounds();
    assert_eq!((b.min, b.max), (v2(-500.0, -500.0), v2(500.0, 500.0)));
    let lines = marching_squares(&|p| t.truth_value(p), b, t.truth_spacing(), 600.0);
    assert_eq!(lines.len(), 1);
    let l = &lines[0];
    assert!(l.closed);
    let r = 400.0;
    let worst = l
        .points
        .iter()
        .map(|p: &Vec2| (p.norm() - r).abs())
        .fold(0.0, f64::max);
    assert!(worst < 0.5, "radius error {worst}");
    let rel = (l.length() - std::f64::consts::TAU * r).abs() / (std::f64::consts::TAU * r);
    assert!(
        rel < 5e-3,
        "length {} vs {}",
        l.length(),
        std::f64::consts::TAU * r
    );
}

/// Each invalid fixture, with a check on the error and a text its message must contain.
#[test]
fn invalid_files_are_reported_by_key_or_line() {
    type Check = fn(&GridError) -> bool;
    let cases: &[(&str, Check, &str)] = &[
        (
            "too_few_values.asc",
            |e| {
                matches!(
                    e,
                    GridError::WrongCount {
                        expected: 6,
                        found: 5,
                        nrows: 2,
                        ncols: 3
                    }
                )
            },
            "expected 6 values",
        ),
        (
            "non_numeric.asc",
            |e| matches!(e, GridError::Parse { line: 7, .. }),
            "`abc`",
        ),
        (
            "nan_value.asc",
            |e| matches!(e, GridError::Parse { line: 7, .. }),
            "`NaN`",
        ),
        (
            "missing_cellsize.asc",
            |e| matches!(e, GridError::MissingKey { key: "cellsize" }),
            "`cellsize`",
        ),
        (
            "negative_cellsize.asc",
            |e| matches!(e, GridError::BadHeader { key, line: 5, .. } if key == "cellsize"),
            "`cellsize`",
        ),
        (
            "huge_ncols.asc",
            |e| matches!(e, GridError::BadHeader { key, line: 1, .. } if key == "ncols"),
            "limit of 100000000 cells",
        ),
        (
            "empty.asc",
            |e| matches!(e, GridError::Parse { line: 1, .. }),
            "empty",
        ),
        (
            "unknown_key.asc",
            |e| matches!(e, GridError::Parse { line: 5, .. }),
            "`dx`",
        ),
        (
            "duplicate_key.asc",
            |e| matches!(e, GridError::BadHeader { key, line: 6, .. } if key == "nrows"),
            "first on line 2",
        ),
        (
            "binary.asc",
            |e| matches!(e, GridError::Parse { line: 3, .. }),
            "not UTF-8",
        ),
    ];
    for (name, check, text) in cases {
        let e = AscGrid::load(&fixture(&format!("bad/{name}"))).expect_err(name);
        assert!(check(&e), "{name}: unexpected error {e:?}");
        assert!(
            e.to_string().contains(text),
            "{name}: `{e}` does not mention {text}"
        );
    }
}

#[test]
fn missing_file_is_an_io_error_naming_the_path() {
    let e = AscGrid::load(&fixture("no_such_grid.asc")).unwrap_err();
    assert!(
        matches!(&e, GridError::Io { path, .. } if path.ends_with("no_such_grid.asc")),
        "{e}"
    );
}

/// One test per kind of bad `.asc` input: the error names the
/// key or the line.
fn load_bad(name: &str) -> GridError {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/bad")
        .join(name);
    fleet_world::terrain::AscGrid::load(&p).expect_err(name)
}

#[test]
fn asc_with_too_few_values_says_how_many() {
    let e = load_bad("too_few_values.asc");
    assert!(
        matches!(
            e,
            GridError::WrongCount {
                expected: 6,
                found: 5,
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("expected 6 values"), "{e}");
}

#[test]
fn asc_with_a_non_numeric_token_names_the_line() {
    let e = load_bad("non_numeric.asc");
    assert!(matches!(e, GridError::Parse { line: 7, .. }), "{e}");
    assert!(e.to_string().starts_with("line 7:"), "{e}");
}

#[test]
fn asc_without_a_header_key_names_it() {
    let e = load_bad("missing_cellsize.asc");
    assert!(
        matches!(e, GridError::MissingKey { key: "cellsize" }),
        "{e}"
    );
    assert!(e.to_string().contains("`cellsize`"), "{e}");
}

#[test]
fn asc_with_a_negative_cell_size_names_the_key() {
    let e = load_bad("negative_cellsize.asc");
    assert!(
        matches!(&e, GridError::BadHeader { key, .. } if key == "cellsize"),
        "{e}"
    );
    assert!(e.to_string().contains("cellsize"), "{e}");
}
