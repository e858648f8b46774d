//! A NetCDF-3 classic (CDF-1) writer of one 2-D float64 grid and its two
//! coordinate variables, for tests that need a classic copy of a grid too
//! large to ship as a fixture. The format is Unidata's "NetCDF Classic
//! Format Specification": big-endian, a header of dimension, attribute and
//! variable lists, then each variable's data at the offset the header gives.

use std::path::Path;

const NC_DIMENSION: u32 = 0x0A;
const NC_VARIABLE: u32 = 0x0B;
const NC_ATTRIBUTE: u32 = 0x0C;
const NC_CHAR: u32 = 2;
const NC_DOUBLE: u32 = 6;

/// A grid to write: `values` row-major in the order of `y` (then `x`).
#[derive(Debug)]
pub struct Grid<'a> {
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

/// Writes `g` to `path` as CDF-1.
pub fn write(path: &Path, g: &Grid) -> std::io::Result<()> {
    assert_eq!(g.values.len(), g.x.len() * g.y.len());
    // The header's size does not depend on the offsets (4 bytes each), so
    // build it once with zero offsets, then again with the real ones.
    let header = |begins: [u32; 3]| {
        let mut h = b"CDF\x01".to_vec();
        h.extend(0u32.to_be_bytes()); // numrecs
        h.extend(NC_DIMENSION.to_be_bytes());
        h.extend(2u32.to_be_bytes());
        for (n, len) in [(g.y_name, g.y.len()), (g.x_name, g.x.len())] {
            name(&mut h, n);
            h.extend((len as u32).to_be_bytes());
        }
        h.extend([0u8; 8]); // no global attributes
        h.extend(NC_VARIABLE.to_be_bytes());
        h.extend(3u32.to_be_bytes());
        let vars: [(&str, Vec<u32>, usize); 3] = [
            (g.y_name, vec![0], g.y.len()),
            (g.x_name, vec![1], g.x.len()),
            (g.var, vec![0, 1], g.values.len()),
        ];
        for (k, (n, dims, count)) in vars.iter().enumerate() {
            name(&mut h, n);
            h.extend((dims.len() as u32).to_be_bytes());
            for d in dims {
                h.extend(d.to_be_bytes());
            }
            match (k, g.fill) {
                (0 | 1, _) => {
                    h.extend(NC_ATTRIBUTE.to_be_bytes());
                    h.extend(1u32.to_be_bytes());
                    text_attr(&mut h, "units", if k == 0 { g.units.1 } else { g.units.0 });
                }
                (_, Some(f)) => {
                    h.extend(NC_ATTRIBUTE.to_be_bytes());
                    h.extend(1u32.to_be_bytes());
                    name(&mut h, "_FillValue");
                    h.extend(NC_DOUBLE.to_be_bytes());
                    h.extend(1u32.to_be_bytes());
                    h.extend(f.to_be_bytes());
                }
                _ => h.extend([0u8; 8]),
            }
            h.extend(NC_DOUBLE.to_be_bytes());
            h.extend(((count * 8) as u32).to_be_bytes());
            h.extend(begins[k].to_be_bytes());
        }
        h
    };
    let len = header([0; 3]).len() as u32;
    let b1 = len + 8 * g.y.len() as u32;
    let b2 = b1 + 8 * g.x.len() as u32;
    let mut out = header([len, b1, b2]);
    for v in g.y.iter().chain(g.x).chain(g.values) {
        out.extend(v.to_be_bytes());
    }
    std::fs::write(path, out)
}
