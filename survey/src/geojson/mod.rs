//! Charted isolines as GeoJSON.

use std::fmt::Write as _;

#[cfg(test)]
mod tests;

/// A GeoJSON `FeatureCollection` of charted isolines: one `Feature` per
/// level, in the order given, with the property `level` (field units) and
/// as geometry a `LineString` when the level has one polyline, else a
/// `MultiLineString` (empty when nothing was charted at that level).
///
/// Coordinates are the polylines' `[x, y]` in metres, as written by Rust's
/// shortest round-trip formatting of `f64` (so parsing them back gives the
/// same bits). GeoJSON cannot hold non-finite numbers or lines of fewer
/// than two positions: non-finite points are dropped, polylines left with
/// fewer than two points are dropped, and a non-finite level is written as
/// `null`.
pub fn chart_geojson(levels: &[(f64, Vec<Vec<[f64; 2]>>)]) -> String {
    let mut out = String::from(r#"{"type":"FeatureCollection","features":["#);
    for (k, (level, lines)) in levels.iter().enumerate() {
        if k > 0 {
            out.push(',');
        }
        let lines: Vec<Vec<[f64; 2]>> = lines
            .iter()
            .map(|l| {
                l.iter()
                    .copied()
                    .filter(|p| p[0].is_finite() && p[1].is_finite())
                    .collect()
            })
            .filter(|l: &Vec<[f64; 2]>| l.len() >= 2)
            .collect();
        out.push_str(r#"{"type":"Feature","properties":{"level":"#);
        push_number(&mut out, *level);
        out.push_str(r#"},"geometry":{"type":""#);
        if let [line] = lines.as_slice() {
            out.push_str(r#"LineString","coordinates":"#);
            push_line(&mut out, line);
        } else {
            out.push_str(r#"MultiLineString","coordinates":["#);
            for (i, line) in lines.iter().enumerate() {
                if i > 0 {
                    out.push(',');
                }
                push_line(&mut out, line);
            }
            out.push(']');
        }
        out.push_str("}}");
    }
    out.push_str("]}");
    out
}

/// Writes a number in shortest round-trip form, or `null` if not finite.
fn push_number(out: &mut String, v: f64) {
    if v.is_finite() {
        // `{:?}` is the shortest representation that parses back to the same
        // f64, with an exponent for very large or small magnitudes: always
        // a valid JSON number.
        let _ = write!(out, "{v:?}");
    } else {
        out.push_str("null");
    }
}

/// Writes `[[x,y],[x,y],…]`.
fn push_line(out: &mut String, line: &[[f64; 2]]) {
    out.push('[');
    for (i, p) in line.iter().enumerate() {
        if i > 0 {
            out.push(',');
        }
        out.push('[');
        push_number(out, p[0]);
        out.push(',');
        push_number(out, p[1]);
        out.push(']');
    }
    out.push(']');
}
