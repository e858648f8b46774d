//! The truth for the metrics (docs/method.md §10): the true isocline by
//! marching squares on the true field, point-to-isocline distances, and the
//! coverage of the isocline by the centroid's path.
//!
//! Units: positions, distances and arclengths in field units.

use std::collections::HashMap;

use fleet_common::geom::{v2, Vec2};

use crate::terrain::Bounds;

/// A polyline in the plane. When `closed`, the last point joins the first
/// (the first point is not repeated at the end).
#[derive(Debug, Clone, PartialEq)]
pub struct Polyline {
    /// Vertices in order.
    pub points: Vec<Vec2>,
    /// Whether a segment joins the last point back to the first.
    pub closed: bool,
}

impl Polyline {
    /// Number of segments: `n` when closed (n ≥ 2), `n - 1` when open.
    pub fn segment_count(&self) -> usize {
        let n = self.points.len();
        if self.closed && n >= 2 {
            n
        } else {
            n.saturating_sub(1)
        }
    }

    /// Segment `k` as `(start, end)`; `k < segment_count()`.
    pub fn segment(&self, k: usize) -> (Vec2, Vec2) {
        let n = self.points.len();
        (self.points[k], self.points[(k + 1) % n])
    }

    /// Total length, including the closing segment when closed.
    pub fn length(&self) -> f64 {
        (0..self.segment_count())
            .map(|k| {
                let (a, b) = self.segment(k);
                (b - a).norm()
            })
            .sum()
    }
}

/// Marching squares of `field` at `level` (docs/method.md §10).
///
/// Nodes are `bounds.min + (i·spacing, j·spacing)` for `i, j ≥ 0` up to the
/// first node at or past `bounds.max`, which is moved onto `bounds.max` so
/// the grid covers `bounds` exactly. A node is "above" when its value is
/// `≥ level`; crossings are placed by linear interpolation on the cell
/// edges; a saddle cell (diagonal corners above) is resolved by the mean of
/// its four corners (above: the above corners connect through the centre).
/// A cell touching a node where `field` is `None` produces no segment, so
/// lines end at no-data. Segments are stitched into polylines, closed where
/// they close, each oriented with the higher field on its left
/// (counter-clockwise around a maximum). Output order is deterministic
/// (scan order of each line's first cell). Empty for a non-positive or
/// non-finite `spacing`.
pub fn marching_squares(
    field: &dyn Fn(Vec2) -> Option<f64>,
    bounds: Bounds,
    spacing: f64,
    level: f64,
) -> Vec<Polyline> {
    if !(spacing.is_finite() && spacing > 0.0) {
        return Vec::new();
    }
    let xs = axis_nodes(bounds.min.x, bounds.max.x, spacing);
    let ys = axis_nodes(bounds.min.y, bounds.max.y, spacing);
    if xs.len() < 2 || ys.len() < 2 {
        return Vec::new();
    }
    let nodes = NodeGrid::sample(field, xs, ys);
    // Oriented segments (start edge, end edge), in scan order.
    let mut segs: Vec<(usize, usize)> = Vec::new();
    for j in 0..nodes.ny - 1 {
        for i in 0..nodes.nx - 1 {
            nodes.cell_segments(i, j, level, &mut segs);
        }
    }
    stitch(&segs, |id| nodes.crossing(id, level))
}

/// The field sampled on the nodes of marching squares, and the ids of the
/// cell edges between them: horizontal (i,j)-(i+1,j) first, then vertical
/// (i,j)-(i,j+1).
struct NodeGrid {
    xs: Vec<f64>,
    ys: Vec<f64>,
    nx: usize,
    ny: usize,
    /// Row-major (row j = `ys[j]`); NaN marks a node without data.
    vals: Vec<f64>,
    /// Number of horizontal edges, `(nx - 1)·ny`: the first vertical id.
    n_h: usize,
}

impl NodeGrid {
    /// `field` at every node (`xs` × `ys`, at least two of each); a
    /// missing or non-finite value becomes NaN.
    fn sample(field: &dyn Fn(Vec2) -> Option<f64>, xs: Vec<f64>, ys: Vec<f64>) -> NodeGrid {
        let (nx, ny) = (xs.len(), ys.len());
        let mut vals = Vec::with_capacity(nx * ny);
        for &y in &ys {
            for &x in &xs {
                vals.push(
                    field(v2(x, y))
                        .filter(|v| v.is_finite())
                        .unwrap_or(f64::NAN),
                );
            }
        }
        NodeGrid {
            xs,
            ys,
            nx,
            ny,
            vals,
            n_h: (nx - 1) * ny,
        }
    }

    /// The value at node (i, j).
    fn at(&self, i: usize, j: usize) -> f64 {
        self.vals[j * self.nx + i]
    }

    /// The id of the horizontal edge (i,j)-(i+1,j).
    fn h_edge(&self, i: usize, j: usize) -> usize {
        j * (self.nx - 1) + i
    }

    /// The id of the vertical edge (i,j)-(i,j+1).
    fn v_edge(&self, i: usize, j: usize) -> usize {
        self.n_h + j * self.nx + i
    }

    /// Where edge `id` crosses `level`: linear interpolation between its
    /// nodes a and b, `p_a + (p_b - p_a)·t` with `t = (level - f_a) /
    /// (f_b - f_a)` clamped to [0, 1] (its middle when `f_a = f_b`).
    fn crossing(&self, id: usize, level: f64) -> Vec2 {
        let (nx, n_h) = (self.nx, self.n_h);
        let ((ia, ja), (ib, jb)) = if id < n_h {
            let (i, j) = (id % (nx - 1), id / (nx - 1));
            ((i, j), (i + 1, j))
        } else {
            let (i, j) = ((id - n_h) % nx, (id - n_h) / nx);
            ((i, j), (i, j + 1))
        };
        let (va, vb) = (self.at(ia, ja), self.at(ib, jb));
        let t = if vb != va {
            ((level - va) / (vb - va)).clamp(0.0, 1.0)
        } else {
            0.5
        };
        let (pa, pb) = (v2(self.xs[ia], self.ys[ja]), v2(self.xs[ib], self.ys[jb]));
        pa + (pb - pa) * t
    }

    /// Appends the oriented segments (start edge, end edge) of cell (i, j)
    /// at `level` to `segs`: none for a cell touching a node without data
    /// or wholly on one side; one, or two for a saddle, resolved by the
    /// mean of its four corners.
    fn cell_segments(&self, i: usize, j: usize, level: f64, segs: &mut Vec<(usize, usize)>) {
        // Corners counter-clockwise from south-west; edge k joins corner k to k+1.
        let v = [
            self.at(i, j),
            self.at(i + 1, j),
            self.at(i + 1, j + 1),
            self.at(i, j + 1),
        ];
        if v.iter().any(|x| x.is_nan()) {
            return;
        }
        let above = v.map(|x| x >= level);
        if above.iter().all(|&a| a == above[0]) {
            return;
        }
        let edges = [
            self.h_edge(i, j),
            self.v_edge(i + 1, j),
            self.h_edge(i, j + 1),
            self.v_edge(i, j),
        ];
        // Walking the cell boundary counter-clockwise, a segment starts on an
        // edge leaving the above region and ends on one entering it, which
        // keeps the above side on its left.
        let (mut leaving, mut nl) = ([0usize; 2], 0);
        let mut entering = 0;
        for k in 0..4 {
            match (above[k], above[(k + 1) % 4]) {
                (true, false) => {
                    leaving[nl] = k;
                    nl += 1;
                }
                (false, true) => entering = k,
                _ => {}
            }
        }
        if nl == 1 {
            segs.push((edges[leaving[0]], edges[entering]));
        } else {
            // Saddle: diagonal corners above. Centre above: the above corners
            // join through the centre, so each segment cuts off a below corner.
            let centre_above = v.iter().sum::<f64>() * 0.25 >= level;
            for &s in &leaving {
                let e = if centre_above {
                    (s + 1) % 4
                } else {
                    (s + 3) % 4
                };
                segs.push((edges[s], edges[e]));
            }
        }
    }
}

/// Node coordinates `lo, lo + h, …`, the last moved onto `hi`.
fn axis_nodes(lo: f64, hi: f64, h: f64) -> Vec<f64> {
    if !(lo.is_finite() && hi.is_finite()) || hi < lo {
        return Vec::new();
    }
    let n = ((hi - lo) / h - 1e-9).ceil().max(0.0) as usize; // number of steps
    let mut xs: Vec<f64> = (0..n).map(|i| lo + i as f64 * h).collect();
    xs.push(hi);
    xs
}

/// Joins oriented edge-to-edge segments into polylines.
fn stitch(segs: &[(usize, usize)], crossing: impl Fn(usize) -> Vec2) -> Vec<Polyline> {
    let by_start: HashMap<usize, usize> = segs.iter().enumerate().map(|(k, s)| (s.0, k)).collect();
    let by_end: HashMap<usize, usize> = segs.iter().enumerate().map(|(k, s)| (s.1, k)).collect();
    let mut used = vec![false; segs.len()];
    let mut lines = Vec::new();
    for first in 0..segs.len() {
        if used[first] {
            continue;
        }
        // Walk back to the head of an open chain (or all the way round a loop).
        let mut head = first;
        for _ in 0..segs.len() {
            match by_end.get(&segs[head].0) {
                Some(&p) if p == first => {
                    head = first; // a loop: start it at its first segment in scan order
                    break;
                }
                Some(&p) if !used[p] => head = p,
                _ => break,
            }
        }
        let mut points = vec![crossing(segs[head].0)];
        let mut k = head;
        let mut closed = false;
        loop {
            used[k] = true;
            points.push(crossing(segs[k].1));
            match by_start.get(&segs[k].1) {
                Some(&n) if n == head => {
                    closed = true;
                    break;
                }
                Some(&n) if !used[n] => k = n,
                _ => break,
            }
        }
        if closed {
            points.pop(); // equals the first point
        }
        points.dedup();
        if closed && points.len() > 1 && points.first() == points.last() {
            points.pop();
        }
        if points.len() >= 2 {
            lines.push(Polyline { points, closed });
        }
    }
    lines
}

/// A uniform bucket grid over segments (CSR layout), for proximity queries.
#[derive(Debug, Clone)]
struct SegmentGrid {
    origin: Vec2,
    cell: f64,
    nx: usize,
    ny: usize,
    /// `start[c]..start[c+1]` indexes `items` for cell `c`.
    start: Vec<usize>,
    items: Vec<u32>,
}

impl SegmentGrid {
    /// Buckets `segs` in square cells of side at least `min_cell`, with at most
    /// about `4·segs.len() + 1024` cells.
    fn new(segs: &[(Vec2, Vec2)], min_cell: f64) -> Self {
        let finite = |&(a, b): &(Vec2, Vec2)| a.iter().chain(b.iter()).all(|c| c.is_finite());
        let (mut lo, mut hi) = (v2(f64::MAX, f64::MAX), v2(f64::MIN, f64::MIN));
        for &(a, b) in segs.iter().filter(|s| finite(s)) {
            lo = lo.inf(&a).inf(&b);
            hi = hi.sup(&a).sup(&b);
        }
        if lo.x > hi.x {
            (lo, hi) = (Vec2::zeros(), Vec2::zeros());
        }
        let ext = hi - lo;
        // About `max_cells` cells at most, and at most 4096 along either side.
        let max_cells = (4 * segs.len() + 1024) as f64;
        let cell = min_cell
            .max((ext.x * ext.y / max_cells).sqrt())
            .max(ext.x.max(ext.y) / 4096.0)
            .max(1e-9);
        let nx = (ext.x / cell) as usize + 1;
        let ny = (ext.y / cell) as usize + 1;
        let mut grid = SegmentGrid {
            origin: lo,
            cell,
            nx,
            ny,
            start: Vec::new(),
            items: Vec::new(),
        };
        // A segment goes into every cell it passes through (tested
        // conservatively: cell centre within half a diagonal of the segment).
        let half_diag = cell * std::f64::consts::FRAC_1_SQRT_2 * (1.0 + 1e-6);
        let cells_of = |k: usize, f: &mut dyn FnMut(usize)| {
            let (a, b) = segs[k];
            if !finite(&segs[k]) {
                return;
            }
            let (i0, j0) = grid.cell_of(a.inf(&b));
            let (i1, j1) = grid.cell_of(a.sup(&b));
            for j in j0..=j1 {
                for i in i0..=i1 {
                    let c = grid.origin + v2((i as f64 + 0.5) * cell, (j as f64 + 0.5) * cell);
                    if seg_dist(c, a, b).0 <= half_diag || (i, j) == (i0, j0) || (i, j) == (i1, j1)
                    {
                        f(j * nx + i);
                    }
                }
            }
        };
        let mut start = vec![0usize; nx * ny + 1];
        for k in 0..segs.len() {
            cells_of(k, &mut |c| start[c + 1] += 1);
        }
        for c in 0..nx * ny {
            start[c + 1] += start[c];
        }
        let mut fill = start.clone();
        let mut items = vec![0u32; start[nx * ny]];
        for k in 0..segs.len() {
            cells_of(k, &mut |c| {
                items[fill[c]] = k as u32;
                fill[c] += 1;
            });
        }
        grid.start = start;
        grid.items = items;
        grid
    }

    /// Cell indices of `p`, clamped to the grid.
    fn cell_of(&self, p: Vec2) -> (usize, usize) {
        let q = (p - self.origin) / self.cell;
        let clamp = |u: f64, n: usize| (u.floor().max(0.0) as usize).min(n - 1);
        (clamp(q.x, self.nx), clamp(q.y, self.ny))
    }

    /// Segments bucketed in cell (i, j).
    fn bucket(&self, i: usize, j: usize) -> &[u32] {
        let c = j * self.nx + i;
        &self.items[self.start[c]..self.start[c + 1]]
    }

    /// Unclamped cell coordinates of `p` (may be outside the grid).
    fn raw_cell(&self, p: Vec2) -> (i64, i64) {
        let q = (p - self.origin) / self.cell;
        let f = |u: f64| u.floor().clamp(-1e15, 1e15) as i64;
        (f(q.x), f(q.y))
    }
}

/// Distance from `p` to segment `ab`, and the parameter t ∈ [0, 1] of the nearest point.
fn seg_dist(p: Vec2, a: Vec2, b: Vec2) -> (f64, f64) {
    let d = b - a;
    let l2 = d.norm_squared();
    let t = if l2 > 0.0 {
        ((p - a).dot(&d) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    ((a + d * t - p).norm(), t)
}

/// Fast point-to-isocline distance queries (docs/method.md §10, tracking
/// error): a uniform bucket grid over the segments of the lines.
#[derive(Debug, Clone)]
pub struct DistanceIndex {
    lines: Vec<Polyline>,
    /// (a, b) per segment.
    segs: Vec<(Vec2, Vec2)>,
    /// (line index, arclength at a) per segment.
    meta: Vec<(usize, f64)>,
    grid: SegmentGrid,
}

impl DistanceIndex {
    /// Indexes every segment of `lines` (closing segments included).
    pub fn new(lines: &[Polyline]) -> Self {
        let mut segs = Vec::new();
        let mut meta = Vec::new();
        for (li, line) in lines.iter().enumerate() {
            let mut s = 0.0;
            for k in 0..line.segment_count() {
                let (a, b) = line.segment(k);
                segs.push((a, b));
                meta.push((li, s));
                s += (b - a).norm();
            }
            if line.segment_count() == 0 {
                if let Some(&p) = line.points.first() {
                    segs.push((p, p));
                    meta.push((li, 0.0));
                }
            }
        }
        let grid = SegmentGrid::new(&segs, 0.0);
        DistanceIndex {
            lines: lines.to_vec(),
            segs,
            meta,
            grid,
        }
    }

    /// Nearest point of the lines to `p`: `(distance, line index, arclength
    /// from the line's first point)`; `None` when there are no lines (or `p`
    /// is not finite).
    pub fn nearest(&self, p: Vec2) -> Option<(f64, usize, f64)> {
        if self.segs.is_empty() || !(p.x.is_finite() && p.y.is_finite()) {
            return None;
        }
        let g = &self.grid;
        let (ci, cj) = g.raw_cell(p);
        let (nx, ny) = (g.nx as i64, g.ny as i64);
        // Chebyshev ring distance from p's cell to the grid rectangle.
        let gap = |c: i64, n: i64| {
            if c < 0 {
                -c
            } else if c >= n {
                c - n + 1
            } else {
                0
            }
        };
        let r0 = gap(ci, nx).max(gap(cj, ny));
        let r_max = (ci.max(nx - 1 - ci)).max(cj.max(ny - 1 - cj)).max(r0);
        let mut best: Option<(f64, usize)> = None;
        let consider = |i: i64, j: i64, best: &mut Option<(f64, usize)>| {
            if i < 0 || j < 0 || i >= nx || j >= ny {
                return;
            }
            for &k in g.bucket(i as usize, j as usize) {
                let (a, b) = self.segs[k as usize];
                let d = seg_dist(p, a, b).0;
                if best.is_none_or(|(bd, bk)| d < bd || (d == bd && (k as usize) < bk)) {
                    *best = Some((d, k as usize));
                }
            }
        };
        for r in r0..=r_max {
            let (jlo, jhi) = ((cj - r).max(0), (cj + r).min(ny - 1));
            let (ilo, ihi) = ((ci - r).max(0), (ci + r).min(nx - 1));
            for j in jlo..=jhi {
                if j == cj - r || j == cj + r {
                    for i in ilo..=ihi {
                        consider(i, j, &mut best);
                    }
                } else {
                    consider(ci - r, j, &mut best);
                    consider(ci + r, j, &mut best);
                }
            }
            if let Some((d, _)) = best {
                if d <= r as f64 * g.cell {
                    break;
                }
            }
        }
        let (d, k) = best?;
        let (a, b) = self.segs[k];
        let t = seg_dist(p, a, b).1;
        let (line, s0) = self.meta[k];
        Some((d, line, s0 + t * (b - a).norm()))
    }

    /// Distance from `p` to the nearest line; `f64::INFINITY` when there are none.
    pub fn distance(&self, p: Vec2) -> f64 {
        self.nearest(p).map_or(f64::INFINITY, |n| n.0)
    }

    /// The indexed lines.
    pub fn lines(&self) -> &[Polyline] {
        &self.lines
    }
}

/// Coverage (docs/method.md §10): the fraction of `line`'s length lying
/// within `radius` of `path`, the centroid's sampled positions taken as a
/// polyline (distance to its segments).
///
/// Each segment of `line` is cut into equal pieces no longer than
/// `radius / 10`; a piece counts, by its length, when its midpoint is within
/// `radius` of the path. Returns a value in [0, 1]; 0 for an empty path or a
/// non-positive radius; for a zero-length line, 1 or 0 as its point is
/// covered or not. Uses a bucket grid of cell side ≥ `radius` over the path,
/// so each piece looks at 3 × 3 cells.
pub fn coverage(line: &Polyline, path: &[Vec2], radius: f64) -> f64 {
    if path.is_empty() || line.points.is_empty() || !(radius > 0.0 && radius.is_finite()) {
        return 0.0;
    }
    let segs: Vec<(Vec2, Vec2)> = if path.len() == 1 {
        vec![(path[0], path[0])]
    } else {
        path.windows(2).map(|w| (w[0], w[1])).collect()
    };
    let grid = SegmentGrid::new(&segs, radius);
    let covered = |p: Vec2| -> bool {
        let (ci, cj) = grid.raw_cell(p);
        for j in cj - 1..=cj + 1 {
            for i in ci - 1..=ci + 1 {
                if i < 0 || j < 0 || i >= grid.nx as i64 || j >= grid.ny as i64 {
                    continue;
                }
                for &k in grid.bucket(i as usize, j as usize) {
                    let (a, b) = segs[k as usize];
                    if seg_dist(p, a, b).0 <= radius {
                        return true;
                    }
                }
            }
        }
        false
    };
    let piece = radius / 10.0;
    let (mut total, mut hit) = (0.0, 0.0);
    for k in 0..line.segment_count() {
        let (a, b) = line.segment(k);
        let len = (b - a).norm();
        let n = (len / piece).ceil().max(1.0) as usize;
        let dl = len / n as f64;
        for m in 0..n {
            let mid = a + (b - a) * ((m as f64 + 0.5) / n as f64);
            total += dl;
            if covered(mid) {
                hit += dl;
            }
        }
    }
    if total > 0.0 {
        (hit / total).clamp(0.0, 1.0)
    } else if covered(line.points[0]) {
        1.0
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::terrain::{hills, hills_gradient, Terrain, HILLS_BOUNDS};
    use fleet_common::geom::signed_area;
    use fleet_common::rng::Rng;
    use proptest::prelude::*;

    fn hills_contour(spacing: f64) -> Vec<Polyline> {
        marching_squares(
            &|p| Terrain::Hills.truth_value(p),
            HILLS_BOUNDS,
            spacing,
            4000.0,
        )
    }

    fn square(h: f64) -> Bounds {
        Bounds::new(v2(-h, -h), v2(h, h))
    }

    fn area(line: &Polyline) -> f64 {
        let o = line.points[0];
        (1..line.points.len() - 1)
            .map(|k| signed_area(o, line.points[k], line.points[k + 1]))
            .sum()
    }

    /// Circle of radius `r` about the origin with `n` points.
    fn circle(r: f64, n: usize, closed: bool, arc: f64) -> Polyline {
        let d = if closed { n as f64 } else { (n - 1) as f64 };
        let points = (0..n)
            .map(|k| r * v2((arc * k as f64 / d).cos(), (arc * k as f64 / d).sin()))
            .collect();
        Polyline { points, closed }
    }

    fn brute(lines: &[Polyline], p: Vec2) -> f64 {
        let mut best = f64::INFINITY;
        for l in lines {
            for k in 0..l.segment_count() {
                let (a, b) = l.segment(k);
                best = best.min(seg_dist(p, a, b).0);
            }
        }
        best
    }

    #[test]
    fn hills_level_4000_is_one_closed_loop_of_the_documented_shape() {
        let lines = hills_contour(10.0);
        assert_eq!(lines.len(), 1, "{} lines", lines.len());
        let l = &lines[0];
        assert!(l.closed);
        let len = l.length();
        assert!((len - 10_360.0).abs() < 103.6, "length {len}");
        assert!(area(l) > 0.0, "not counter-clockwise around the hill");
        for &p in &l.points {
            // Interpolation error at spacing 10 is far below one height unit.
            assert!(
                (hills(p) - 4000.0).abs() < 0.05,
                "f = {} at {p:?}",
                hills(p)
            );
        }
        // Radius of curvature from point triples about 100 apart.
        let n = l.points.len();
        let m = (100.0 / (len / n as f64)).round() as usize;
        let (mut rmin, mut rmax) = (f64::INFINITY, 0.0f64);
        for k in 0..n {
            let (a, b, c) = (
                l.points[(k + n - m) % n],
                l.points[k],
                l.points[(k + m) % n],
            );
            let r = (b - a).norm() * (c - b).norm() * (c - a).norm() / (4.0 * signed_area(a, b, c));
            assert!(r > 0.0, "contour not convex at {b:?}");
            rmin = rmin.min(r);
            rmax = rmax.max(r);
        }
        eprintln!(
            "level 4000: {n} points, length {len:.2}, radius of curvature {rmin:.1}..{rmax:.1}"
        );
        assert!((rmin - 810.0).abs() < 81.0, "min radius {rmin}");
        assert!((rmax - 3010.0).abs() < 301.0, "max radius {rmax}");
    }

    #[test]
    fn halving_the_hills_spacing_moves_distances_by_under_a_tenth() {
        let coarse = DistanceIndex::new(&hills_contour(10.0));
        let fine = DistanceIndex::new(&hills_contour(5.0));
        let line = &coarse.lines()[0];
        let mut rng = Rng::new(11, 0);
        let mut worst: f64 = 0.0;
        for _ in 0..200 {
            // A point on the contour (by arclength), then up to 200 off it.
            let k = (rng.uniform() * line.points.len() as f64) as usize % line.points.len();
            let q = line.points[k];
            let g = hills_gradient(q);
            let p = q + g / g.norm() * rng.range(-200.0, 200.0);
            let change = (coarse.distance(p) - fine.distance(p)).abs();
            worst = worst.max(change);
        }
        eprintln!("spacing 10 -> 5: largest distance change {worst:.2e}");
        assert!(worst < 0.1, "halving changed a distance by {worst}");
    }

    #[test]
    fn linear_field_gives_an_exact_straight_line() {
        let (a, b, c) = (0.3, -0.7, 2.0);
        let f = move |p: Vec2| a * p.x + b * p.y + c;
        let level = 1.3;
        let lines = marching_squares(&|p| Some(f(p)), square(50.0), 3.7, level);
        assert_eq!(lines.len(), 1);
        let l = &lines[0];
        assert!(!l.closed);
        let norm = (a * a + b * b).sqrt();
        for &p in &l.points {
            assert!((f(p) - level).abs() / norm < 1e-9, "{p:?} off the line");
        }
        // Ends on the boundary; the higher field on the left.
        for p in [l.points[0], *l.points.last().unwrap()] {
            assert!((p.x.abs() - 50.0).abs() < 1e-9 || (p.y.abs() - 50.0).abs() < 1e-9);
        }
        let d = *l.points.last().unwrap() - l.points[0];
        assert!(a * -d.y + b * d.x > 0.0, "higher field not on the left");
    }

    #[test]
    fn paraboloid_gives_a_circle_to_second_order() {
        let r = 37.3;
        for h in [1.0, 2.0] {
            let lines = marching_squares(&|p| Some(p.norm_squared()), square(50.0), h, r * r);
            assert_eq!(lines.len(), 1);
            let l = &lines[0];
            assert!(l.closed);
            assert!(
                area(l) < 0.0,
                "higher field (outside) must be on the left: clockwise"
            );
            // Linear interpolation of |p|² misplaces a crossing by at most h²/(8r).
            let worst = l
                .points
                .iter()
                .map(|p| (p.norm() - r).abs())
                .fold(0.0, f64::max);
            assert!(
                worst <= h * h / (8.0 * r) + 1e-9,
                "h = {h}: radius error {worst}"
            );
            let rel = (l.length() - 2.0 * std::f64::consts::PI * r).abs()
                / (2.0 * std::f64::consts::PI * r);
            assert!(rel < 0.01 * h * h, "h = {h}: length off by {rel}");
        }
    }

    #[test]
    fn saddle_is_resolved_by_the_centre_average() {
        // One cell, corners (-1,-1)=1, (1,-1)=-1, (1,1)=1, (-1,1)=-1; centre mean 0.
        let f = |p: Vec2| Some(p.x * p.y);
        // Level 0.1: the centre is below, so the two above corners are cut off.
        let lines = marching_squares(&f, square(1.0), 2.0, 0.1);
        assert_eq!(lines.len(), 2);
        for l in &lines {
            let mid = (l.points[0] + l.points[1]) * 0.5;
            assert!(
                mid.x * mid.y > 0.0,
                "segment should cut off an above corner: {l:?}"
            );
        }
        // Level -0.1: the centre is above, so the below corners are cut off.
        let lines = marching_squares(&f, square(1.0), 2.0, -0.1);
        assert_eq!(lines.len(), 2);
        for l in &lines {
            let mid = (l.points[0] + l.points[1]) * 0.5;
            assert!(
                mid.x * mid.y < 0.0,
                "segment should cut off a below corner: {l:?}"
            );
        }
    }

    #[test]
    fn no_data_ends_lines() {
        let f = |p: Vec2| (p.norm() > 10.0).then_some(p.x);
        let lines = marching_squares(&f, square(50.0), 1.0, 0.25);
        assert_eq!(lines.len(), 2);
        for l in &lines {
            assert!(!l.closed);
            assert!(l.points.iter().all(|p| p.norm() > 10.0 - 1.5));
        }
        assert!(marching_squares(&|_| None, square(5.0), 1.0, 0.0).is_empty());
        assert!(marching_squares(&|p| Some(p.x), square(5.0), 0.0, 0.0).is_empty());
    }

    #[test]
    fn polyline_length_counts_the_closing_segment() {
        let sq = vec![v2(0.0, 0.0), v2(1.0, 0.0), v2(1.0, 1.0), v2(0.0, 1.0)];
        assert_eq!(
            Polyline {
                points: sq.clone(),
                closed: true
            }
            .length(),
            4.0
        );
        assert_eq!(
            Polyline {
                points: sq,
                closed: false
            }
            .length(),
            3.0
        );
        assert_eq!(
            Polyline {
                points: vec![v2(1.0, 1.0)],
                closed: true
            }
            .length(),
            0.0
        );
    }

    #[test]
    fn distance_index_agrees_with_brute_force() {
        let mut lines = hills_contour(10.0);
        lines.push(circle(300.0, 50, true, std::f64::consts::TAU));
        lines.push(Polyline {
            points: vec![v2(-5000.0, 5000.0), v2(7000.0, -5500.0)],
            closed: false,
        });
        lines.push(Polyline {
            points: vec![v2(9000.0, 9000.0)],
            closed: false,
        });
        let index = DistanceIndex::new(&lines);
        let mut rng = Rng::new(5, 0);
        for _ in 0..2000 {
            let p = v2(
                rng.range(-20_000.0, 20_000.0),
                rng.range(-20_000.0, 20_000.0),
            ) * rng.uniform();
            let (d, li, s) = index.nearest(p).unwrap();
            let want = brute(&lines, p).min((p - v2(9000.0, 9000.0)).norm());
            assert!((d - want).abs() < 1e-9, "at {p:?}: {d} vs {want}");
            // The arclength position names the nearest point.
            let line = &lines[li];
            let mut acc = 0.0;
            let mut q = line.points[0];
            for k in 0..line.segment_count() {
                let (a, b) = line.segment(k);
                let l = (b - a).norm();
                if s <= acc + l + 1e-9 {
                    q = a + (b - a) * ((s - acc) / l).clamp(0.0, 1.0);
                    break;
                }
                acc += l;
            }
            assert!(
                ((q - p).norm() - d).abs() < 1e-6,
                "arclength {s} on line {li}"
            );
        }
        let empty = DistanceIndex::new(&[]);
        assert_eq!(empty.nearest(v2(0.0, 0.0)), None);
        assert_eq!(empty.distance(v2(0.0, 0.0)), f64::INFINITY);
    }

    #[test]
    fn coverage_of_a_circle() {
        let line = circle(5000.0, 4000, true, std::f64::consts::TAU);
        let full = circle(5050.0, 20_000, false, std::f64::consts::TAU);
        assert_eq!(coverage(&line, &full.points, 100.0), 1.0);
        let half = circle(5050.0, 10_000, false, std::f64::consts::PI);
        let c = coverage(&line, &half.points, 100.0);
        // Half the loop, plus √(100² - 50²) of arc beyond each end of the path.
        let want = 0.5 + 2.0 * (100.0f64 * 100.0 - 50.0 * 50.0).sqrt() / line.length();
        assert!(
            (c - want).abs() < 2e-3,
            "half coverage {c}, expected {want}"
        );
        assert!((c - 0.5).abs() < 0.01);
        // Far away: nothing covered; degenerate inputs.
        let away: Vec<Vec2> = full.points.iter().map(|p| p * 2.0).collect();
        assert_eq!(coverage(&line, &away, 100.0), 0.0);
        assert_eq!(coverage(&line, &[], 100.0), 0.0);
        assert_eq!(coverage(&line, &full.points, 0.0), 0.0);
        let dot = Polyline {
            points: vec![v2(5000.0, 0.0)],
            closed: false,
        };
        assert_eq!(coverage(&dot, &[v2(5040.0, 0.0)], 100.0), 1.0);
    }

    #[test]
    fn coverage_handles_large_inputs() {
        // 10k-point line against a 20k-point wandering path: must be quick.
        let line = circle(3000.0, 10_000, true, std::f64::consts::TAU);
        let mut rng = Rng::new(2, 2);
        let path: Vec<Vec2> = (0..20_000)
            .map(|k| {
                let a = std::f64::consts::TAU * k as f64 / 20_000.0;
                (3000.0 + rng.range(-150.0, 150.0)) * v2(a.cos(), a.sin())
            })
            .collect();
        let c = coverage(&line, &path, 100.0);
        assert!(c > 0.99, "coverage {c}");
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        #[test]
        fn distance_index_matches_brute_force_on_random_polylines(
            pts in proptest::collection::vec((-100.0f64..100.0, -100.0f64..100.0), 1..40),
            closed in any::<bool>(),
            queries in proptest::collection::vec((-300.0f64..300.0, -300.0f64..300.0), 1..20),
        ) {
            let line = Polyline { points: pts.iter().map(|&(x, y)| v2(x, y)).collect(), closed };
            let index = DistanceIndex::new(std::slice::from_ref(&line));
            for (x, y) in queries {
                let p = v2(x, y);
                let want = if line.segment_count() == 0 { (p - line.points[0]).norm() } else { brute(std::slice::from_ref(&line), p) };
                prop_assert!((index.distance(p) - want).abs() < 1e-9);
            }
        }
    }
}
