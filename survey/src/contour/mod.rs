//! Isolines of a grid by marching squares.
//!
//! The squares are spanned by four neighbouring cell centres
//! `(i, j), (i+1, j), (i+1, j+1), (i, j+1)` (SW, SE, NE, NW). A corner is
//! *above* when its value is `≥ level`. The isoline crosses every square
//! edge whose two corners differ, at the linearly interpolated point
//! `p = a + t·(b − a)`, `t = (level − f(a)) / (f(b) − f(a))`. A square with
//! two diagonally opposite corners above (a saddle) is resolved by the mean
//! of its four corners: if the mean is `≥ level` the above corners are
//! joined through the centre (the isoline cuts off the two below corners),
//! else they are separated. Squares with a NODATA corner are skipped, so
//! isolines end at NODATA.
//!
//! Segments are oriented with the above side on their left and joined into
//! maximal chains through the square edges they share; a closed loop
//! repeats its first point at its end. Output order is deterministic: chains
//! are started from the first unused segment in row-major order of squares
//! (an open chain is walked back to its start first).

use crate::grid::Grid;
use std::collections::HashMap;

#[cfg(test)]
mod tests;

/// A square edge, by its lower-left lattice node and direction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum Edge {
    /// From node `(i, j)` to `(i + 1, j)`.
    Horizontal(usize, usize),
    /// From node `(i, j)` to `(i, j + 1)`.
    Vertical(usize, usize),
}

/// One oriented piece of isoline inside a square.
#[derive(Debug, Clone, Copy)]
struct Segment {
    from: Edge,
    to: Edge,
}

/// The isolines of `grid` at `level` (field units), as polylines of points
/// in metres (see the module docs). A non-finite level gives none.
pub fn contour(grid: &Grid, level: f64) -> Vec<Vec<[f64; 2]>> {
    if !level.is_finite() {
        return Vec::new();
    }
    let segments = segments(grid, level);
    join(grid, level, &segments)
}

/// The corners of square `(i, j)` in anticlockwise order SW, SE, NE, NW
/// and the edges between consecutive corners (bottom, right, top, left).
fn square(grid: &Grid, i: usize, j: usize) -> Option<([f64; 4], [Edge; 4])> {
    let v = [
        grid.get(i, j)?,
        grid.get(i + 1, j)?,
        grid.get(i + 1, j + 1)?,
        grid.get(i, j + 1)?,
    ];
    let e = [
        Edge::Horizontal(i, j),
        Edge::Vertical(i + 1, j),
        Edge::Horizontal(i, j + 1),
        Edge::Vertical(i, j),
    ];
    Some((v, e))
}

/// Every oriented segment, squares in row-major order.
///
/// Walking a square's corners anticlockwise, an edge from an above corner
/// to a below one is where the isoline *enters* (above on its left), an
/// edge from below to above is where it leaves. Each entry is paired with
/// the exit that follows it anticlockwise when the centre is above (the
/// isoline hugs the below corner between them), else with the exit before
/// it; without a saddle both rules pick the single exit.
fn segments(grid: &Grid, level: f64) -> Vec<Segment> {
    let s = grid.spec();
    let mut out = Vec::new();
    for j in 0..s.nrows.saturating_sub(1) {
        for i in 0..s.ncols.saturating_sub(1) {
            let Some((v, e)) = square(grid, i, j) else {
                continue;
            };
            let above = v.map(|x| x >= level);
            let centre_above = 0.25 * (v[0] + v[1] + v[2] + v[3]) >= level;
            let entry = |k: usize| above[k] && !above[(k + 1) % 4];
            let exit = |k: usize| !above[k] && above[(k + 1) % 4];
            for k in (0..4).filter(|&k| entry(k)) {
                let step = if centre_above { 1 } else { 3 };
                let mut m = (k + step) % 4;
                while !exit(m) {
                    m = (m + step) % 4;
                }
                out.push(Segment {
                    from: e[k],
                    to: e[m],
                });
            }
        }
    }
    out
}

/// Where the isoline crosses a square edge (m): linear interpolation
/// between the edge's two cell centres. The same edge always gives the same
/// bits, so chains join exactly.
fn crossing(grid: &Grid, level: f64, edge: Edge) -> [f64; 2] {
    let s = grid.spec();
    let (a, b) = match edge {
        Edge::Horizontal(i, j) => ((i, j), (i + 1, j)),
        Edge::Vertical(i, j) => ((i, j), (i, j + 1)),
    };
    let (fa, fb) = (
        grid.get(a.0, a.1).unwrap_or(level),
        grid.get(b.0, b.1).unwrap_or(level),
    );
    let t = if fb != fa {
        ((level - fa) / (fb - fa)).clamp(0.0, 1.0)
    } else {
        0.5
    };
    let (pa, pb) = (s.centre(a.0, a.1), s.centre(b.0, b.1));
    [pa[0] + t * (pb[0] - pa[0]), pa[1] + t * (pb[1] - pa[1])]
}

/// Joins oriented segments into maximal chains of points.
fn join(grid: &Grid, level: f64, segments: &[Segment]) -> Vec<Vec<[f64; 2]>> {
    let mut starting: HashMap<Edge, usize> = HashMap::with_capacity(segments.len());
    let mut ending: HashMap<Edge, usize> = HashMap::with_capacity(segments.len());
    for (k, seg) in segments.iter().enumerate() {
        starting.insert(seg.from, k);
        ending.insert(seg.to, k);
    }
    let mut used = vec![false; segments.len()];
    let mut chains = Vec::new();
    for first in 0..segments.len() {
        if used[first] {
            continue;
        }
        // Walk back to the start of an open chain; a loop starts at `first`.
        let mut start = first;
        while let Some(&prev) = ending.get(&segments[start].from) {
            if used[prev] {
                break;
            }
            if prev == first {
                start = first;
                break;
            }
            start = prev;
        }
        let mut chain = vec![crossing(grid, level, segments[start].from)];
        let mut k = start;
        loop {
            used[k] = true;
            chain.push(crossing(grid, level, segments[k].to));
            match starting.get(&segments[k].to) {
                Some(&next) if !used[next] => k = next,
                _ => break,
            }
        }
        chains.push(chain);
    }
    chains
}
