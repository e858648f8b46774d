//! A NetCDF-3 classic (CDF-1) writer of one float64 grid, 2-D or with a
//! leading `time` dimension, and its coordinate variables, for tests that need a classic copy of a grid too
//! large to ship as a fixture. The format is Unidata's "NetCDF Classic
//! Format Specification": big-endian, a header of dimension, attribute and
//! variable lists, then each variable's data at the offset the header gives.

use std::path::Path;

const NC_DIMENSION: u32 = 0x0A;
const NC_VARIABLE: u32 = 0x0B;
const NC_ATTRIBUTE: u32 = 0x0C;
const NC_CHAR: u32 = 2;
const NC_DOUBLE: u32 = 6;

/// A grid to write: `values` row-major in the order of `y` (then `x`),
/// one such frame after the other for each of `times`.
#[derive(Debug, Default)]
pub struct Grid<'a> {
    /// The times (and their CF `units`, e.g. "seconds since 2026-01-01")
    /// of a grid that changes in time.
    pub times: Option<(&'a [f64], &'a str)>,
    pub y_name: &'a str,
    pub x_name: &'a str,
    pub y: &'a [f64],
    pub x: &'a [f64],
    /// (units of x and y, e.g. "m" or "degrees_east"/"degrees_north")
    pub units: (&'a str, &'a str),
    pub var: &'a str,
    pub values: &'a [f64],
    pub fill: Option<f64>,
}

fn name(out: &mut Vec<u8>, s: &str) {
    out.extend((s.len() as u32).to_be_bytes());
    out.extend(s.as_bytes());
    out.resize(out.len().next_multiple_of(4), 0);
}

fn text_attr(out: &mut Vec<u8>, key: &str, value: &str) {
    name(out, key);
    out.extend(NC_CHAR.to_be_bytes());
    name(out, value);
}

/// A variable: its name, dimension ids, `units` and values.
type Var<'a> = (&'a str, Vec<u32>, Option<&'a str>, &'a [f64]);

/// Writes `g` to `path` as CDF-1.
pub fn write(path: &Path, g: &Grid) -> std::io::Result<()> {
    let nt = g.times.map_or(1, |(t, _)| t.len());
    assert_eq!(g.values.len(), g.x.len() * g.y.len() * nt);
    // (name, length) of each dimension; the variables: name, dimension
    // ids, value count, units, data.
    let mut dims = vec![(g.y_name, g.y.len()), (g.x_name, g.x.len())];
    let (yd, xd) = match g.times {
        Some(_) => (1u32, 2u32),
        None => (0, 1),
    };
    let mut vars: Vec<Var> = vec![
        (g.y_name, vec![yd], Some(g.units.1), g.y),
        (g.x_name, vec![xd], Some(g.units.0), g.x),
    ];
    let mut grid_dims = vec![yd, xd];
    if let Some((t, units)) = g.times {
        dims.insert(0, ("time", t.len()));
        vars.insert(0, ("time", vec![0], Some(units), t));
        grid_dims.insert(0, 0);
    }
    vars.push((g.var, grid_dims, None, g.values));
    // The header's size does not depend on the offsets (4 bytes each), so
    // build it once with zero offsets, then again with the real ones.
    let header = |begins: &[u32]| {
        let mut h = b"CDF\x01".to_vec();
        h.extend(0u32.to_be_bytes()); // numrecs
        h.extend(NC_DIMENSION.to_be_bytes());
        h.extend((dims.len() as u32).to_be_bytes());
        for (n, len) in &dims {
            name(&mut h, n);
            h.extend((*len as u32).to_be_bytes());
        }
        h.extend([0u8; 8]); // no global attributes
        h.extend(NC_VARIABLE.to_be_bytes());
        h.extend((vars.len() as u32).to_be_bytes());
        for (k, (n, ids, units, data)) in vars.iter().enumerate() {
            name(&mut h, n);
            h.extend((ids.len() as u32).to_be_bytes());
            for d in ids {
                h.extend(d.to_be_bytes());
            }
            match (units, g.fill) {
                (Some(u), _) => {
                    h.extend(NC_ATTRIBUTE.to_be_bytes());
                    h.extend(1u32.to_be_bytes());
                    text_attr(&mut h, "units", u);
                }
                (None, Some(f)) => {
                    h.extend(NC_ATTRIBUTE.to_be_bytes());
                    h.extend(1u32.to_be_bytes());
                    name(&mut h, "_FillValue");
                    h.extend(NC_DOUBLE.to_be_bytes());
                    h.extend(1u32.to_be_bytes());
                    h.extend(f.to_be_bytes());
                }
                (None, None) => h.extend([0u8; 8]),
            }
            h.extend(NC_DOUBLE.to_be_bytes());
            h.extend(((data.len() * 8) as u32).to_be_bytes());
            h.extend(begins[k].to_be_bytes());
        }
        h
    };
    let mut begins = vec![0u32; vars.len()];
    let mut at = header(&begins).len() as u32;
    for (k, (_, _, _, data)) in vars.iter().enumerate() {
        begins[k] = at;
        at += 8 * data.len() as u32;
    }
    let mut out = header(&begins);
    for (_, _, _, data) in &vars {
        for v in data.iter() {
            out.extend(v.to_be_bytes());
        }
    }
    std::fs::write(path, out)
}

/// Writes `field(x, y)` translated by `speed` (units/s, toward +x) at
/// `times` as a CDF-1 series of `height` on nodes `cell` apart (metres)
/// covering the paper's `hills` domain, x and y from −6000, and the
/// distance the field moves: x up to 8000 plus that distance, y up to 6000.
pub fn write_translating(
    path: &Path,
    field: impl Fn(f64, f64) -> f64,
    times: &[f64],
    speed: f64,
    cell: f64,
) -> std::io::Result<()> {
    let shift = speed * times.last().copied().unwrap_or(0.0);
    let x: Vec<f64> = (0..)
        .map(|i| -6000.0 + i as f64 * cell)
        .take_while(|&x| x <= 8000.0 + shift)
        .collect();
    let y: Vec<f64> = (0..)
        .map(|j| -6000.0 + j as f64 * cell)
        .take_while(|&y| y <= 6000.0)
        .collect();
    let mut values = Vec::with_capacity(times.len() * x.len() * y.len());
    for &t in times {
        for &yy in &y {
            for &xx in &x {
                values.push(field(xx - speed * t, yy));
            }
        }
    }
    write(
        path,
        &Grid {
            times: Some((times, "seconds since 2026-01-01 00:00:00")),
            y_name: "y",
            x_name: "x",
            y: &y,
            x: &x,
            units: ("m", "m"),
            var: "height",
            values: &values,
            fill: None,
        },
    )
}
