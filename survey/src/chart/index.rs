//! Point-to-polyline-set distances with a uniform bucket grid.

/// The segments of a set of polylines, bucketed for fast nearest-distance
/// queries.
///
/// Every segment is listed in each bucket (square cell of side `h`) it
/// passes through; a query scans rings of buckets outwards from its own
/// until no unscanned bucket can hold anything closer. The bucket side is
/// the larger of the mean segment length and `2·√(area/segments)` (area of
/// the segments' bounding box), so a segment spans a bucket or two and the
/// grid has at most about a quarter as many buckets as segments: fewer,
/// fuller buckets keep queries far from every line cheap (10⁶ queries
/// against 10⁵ segments take about 1.4 s spread over a 10 km square, 0.3 s
/// near the lines, in release mode).
#[derive(Debug, Clone)]
pub struct SegmentIndex {
    /// Segments as `[ax, ay, bx, by]` (m).
    segments: Vec<[f64; 4]>,
    x0: f64,
    y0: f64,
    h: f64,
    ncx: usize,
    ncy: usize,
    /// Bucket `c` holds `items[starts[c]..starts[c + 1]]`.
    starts: Vec<usize>,
    items: Vec<u32>,
}

/// Builds a [`SegmentIndex`] over `polylines` (points in metres).
pub fn distance_to(polylines: &[Vec<[f64; 2]>]) -> SegmentIndex {
    SegmentIndex::new(polylines)
}

/// Distance (m) from `p` to the segment `s = [ax, ay, bx, by]`:
/// `|p − (a + t·(b − a))|` with `t = clamp((p − a)·(b − a) / |b − a|², 0, 1)`.
#[cfg(test)]
pub(crate) fn point_segment_distance(p: [f64; 2], s: &[f64; 4]) -> f64 {
    point_segment_distance2(p, s).sqrt()
}

/// The square of [`point_segment_distance`] (m²).
fn point_segment_distance2(p: [f64; 2], s: &[f64; 4]) -> f64 {
    let (dx, dy) = (s[2] - s[0], s[3] - s[1]);
    let (px, py) = (p[0] - s[0], p[1] - s[1]);
    let l2 = dx * dx + dy * dy;
    let t = if l2 > 0.0 {
        ((px * dx + py * dy) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (ex, ey) = (px - t * dx, py - t * dy);
    ex * ex + ey * ey
}

/// The segments of the polylines: consecutive finite points; a polyline of
/// one finite point (or a run of one between non-finite points) gives a
/// zero-length segment, so isolated points count too.
fn segments_of(polylines: &[Vec<[f64; 2]>]) -> Vec<[f64; 4]> {
    let finite = |p: &[f64; 2]| p[0].is_finite() && p[1].is_finite();
    let mut out = Vec::new();
    for line in polylines {
        for run in line.split(|p| !finite(p)) {
            match run {
                [] => {}
                [p] => out.push([p[0], p[1], p[0], p[1]]),
                _ => out.extend(run.windows(2).map(|w| [w[0][0], w[0][1], w[1][0], w[1][1]])),
            }
        }
    }
    out
}

impl SegmentIndex {
    /// Builds the index over the segments of `polylines` (see
    /// [`distance_to`]); non-finite points are dropped, splitting their
    /// polyline.
    pub fn new(polylines: &[Vec<[f64; 2]>]) -> SegmentIndex {
        let segments = segments_of(polylines);
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        let mut total = 0.0;
        for s in &segments {
            lo = [lo[0].min(s[0]).min(s[2]), lo[1].min(s[1]).min(s[3])];
            hi = [hi[0].max(s[0]).max(s[2]), hi[1].max(s[1]).max(s[3])];
            total += (s[2] - s[0]).hypot(s[3] - s[1]);
        }
        let n = segments.len().max(1) as f64;
        let (wx, wy) = ((hi[0] - lo[0]).max(0.0), (hi[1] - lo[1]).max(0.0));
        let mut h = (total / n).max(2.0 * (wx * wy / n).sqrt());
        if !(h > 0.0 && h.is_finite()) {
            h = (wx.max(wy) / n).max(1.0);
        }
        let cells = |h: f64| ((wx / h) as usize + 1, (wy / h) as usize + 1);
        while cells(h).0.saturating_mul(cells(h).1) > 4 * segments.len() + 16 {
            h *= 1.5;
        }
        let (ncx, ncy) = cells(h);
        let mut index = SegmentIndex {
            segments,
            x0: if lo[0].is_finite() { lo[0] } else { 0.0 },
            y0: if lo[1].is_finite() { lo[1] } else { 0.0 },
            h,
            ncx,
            ncy,
            starts: Vec::new(),
            items: Vec::new(),
        };
        index.fill();
        index
    }

    /// Number of segments indexed.
    pub fn len(&self) -> usize {
        self.segments.len()
    }

    /// True when there is no segment (every distance is `None`).
    pub fn is_empty(&self) -> bool {
        self.segments.is_empty()
    }

    /// Bucket column or row of coordinate `c` from origin `o`, clamped.
    fn cell(&self, c: f64, o: f64, n: usize) -> usize {
        (((c - o) / self.h).floor().max(0.0) as usize).min(n - 1)
    }

    /// Calls `f(bucket)` for every bucket segment `s` passes through: per
    /// row of buckets, the columns spanned by the part of the segment
    /// inside that row's band.
    fn for_each_bucket(&self, s: &[f64; 4], mut f: impl FnMut(usize)) {
        let (r0, r1) = {
            let (a, b) = (
                self.cell(s[1], self.y0, self.ncy),
                self.cell(s[3], self.y0, self.ncy),
            );
            (a.min(b), a.max(b))
        };
        for r in r0..=r1 {
            let (band_lo, band_hi) = (
                self.y0 + r as f64 * self.h,
                self.y0 + (r + 1) as f64 * self.h,
            );
            let x_at = |y: f64| {
                let dy = s[3] - s[1];
                if dy == 0.0 {
                    None
                } else {
                    let t = ((y - s[1]) / dy).clamp(0.0, 1.0);
                    Some(s[0] + t * (s[2] - s[0]))
                }
            };
            let (xa, xb) = match (x_at(band_lo), x_at(band_hi)) {
                (Some(a), Some(b)) => (a, b),
                _ => (s[0], s[2]),
            };
            let (c0, c1) = (
                self.cell(xa, self.x0, self.ncx),
                self.cell(xb, self.x0, self.ncx),
            );
            for c in c0.min(c1)..=c0.max(c1) {
                f(r * self.ncx + c);
            }
        }
    }

    /// Fills the buckets (two passes: count, then place).
    fn fill(&mut self) {
        let mut counts = vec![0_usize; self.ncx * self.ncy + 1];
        for s in &self.segments {
            self.for_each_bucket(s, |c| counts[c + 1] += 1);
        }
        for c in 1..counts.len() {
            counts[c] += counts[c - 1];
        }
        let mut next = counts.clone();
        let mut items = vec![0_u32; *counts.last().unwrap_or(&0)];
        for (k, s) in self.segments.iter().enumerate() {
            self.for_each_bucket(s, |c| {
                items[next[c]] = k as u32;
                next[c] += 1;
            });
        }
        self.starts = counts;
        self.items = items;
    }

    /// Distance (m) from `p` to the nearest indexed segment, or `None` if
    /// the index is empty or `p` is not finite.
    ///
    /// Scans rings of buckets outwards from `p`'s (clamped) bucket, skipping
    /// buckets farther than the best distance so far, and stops once no
    /// bucket of the next ring can be closer or the rings cover the grid.
    /// A bucket at ring `r ≥ 1` is at least `(r − 1)·h` from `p` (`h` the
    /// bucket side), and at least as far as the boundary of the block of
    /// inner rings when `p` lies inside that block.
    pub fn distance(&self, p: [f64; 2]) -> Option<f64> {
        if self.segments.is_empty() || !(p[0].is_finite() && p[1].is_finite()) {
            return None;
        }
        let (ci, cj) = (
            self.cell(p[0], self.x0, self.ncx),
            self.cell(p[1], self.y0, self.ncy),
        );
        let mut best2 = f64::INFINITY;
        let rings = self.ncx.max(self.ncy);
        for r in 0..=rings {
            self.ring(ci, cj, r, |i, j| {
                if self.bucket_distance2(p, i, j) >= best2 {
                    return;
                }
                let c = j * self.ncx + i;
                for &k in &self.items[self.starts[c]..self.starts[c + 1]] {
                    best2 = best2.min(point_segment_distance2(p, &self.segments[k as usize]));
                }
            });
            let lb = self.ring_lower_bound(p, ci, cj, r + 1);
            if best2 <= lb * lb {
                break;
            }
        }
        Some(best2.sqrt())
    }

    /// Squared distance (m²) from `p` to bucket `(i, j)`'s square.
    fn bucket_distance2(&self, p: [f64; 2], i: usize, j: usize) -> f64 {
        let (xl, yl) = (self.x0 + i as f64 * self.h, self.y0 + j as f64 * self.h);
        let dx = (xl - p[0]).max(p[0] - xl - self.h).max(0.0);
        let dy = (yl - p[1]).max(p[1] - yl - self.h).max(0.0);
        dx * dx + dy * dy
    }

    /// A lower bound (m) on the distance from `p` to any bucket at ring
    /// `r ≥ 1` around `(ci, cj)`.
    ///
    /// Such a bucket lies outside the block of rings `< r`, a square of
    /// `2r − 1` buckets a side centred on `(ci, cj)`; if `p` is inside that
    /// block, its distance to the block's boundary is a bound. In any case
    /// `(r − 1)·h` is one: a bucket `r` columns (or rows) away from `p`'s
    /// clamped bucket is at least `r − 1` whole buckets away, whether or not
    /// `p` lies inside its bucket.
    fn ring_lower_bound(&self, p: [f64; 2], ci: usize, cj: usize, r: usize) -> f64 {
        let h = self.h;
        let (r, ci, cj) = (r as f64, ci as f64, cj as f64);
        let margin = [
            p[0] - (self.x0 + (ci - r + 1.0) * h),
            self.x0 + (ci + r) * h - p[0],
            p[1] - (self.y0 + (cj - r + 1.0) * h),
            self.y0 + (cj + r) * h - p[1],
        ]
        .into_iter()
        .fold(f64::INFINITY, f64::min);
        margin.max((r - 1.0) * h)
    }

    /// Calls `f(i, j)` for the buckets at Chebyshev distance exactly `r`
    /// from `(ci, cj)` that exist.
    fn ring(&self, ci: usize, cj: usize, r: usize, mut f: impl FnMut(usize, usize)) {
        let (ci, cj, r) = (ci as isize, cj as isize, r as isize);
        let (nx, ny) = (self.ncx as isize, self.ncy as isize);
        let mut visit = |i: isize, j: isize| {
            if i >= 0 && j >= 0 && i < nx && j < ny {
                f(i as usize, j as usize);
            }
        };
        if r == 0 {
            visit(ci, cj);
            return;
        }
        for i in ci - r..=ci + r {
            visit(i, cj - r);
            visit(i, cj + r);
        }
        for j in cj - r + 1..cj + r {
            visit(ci - r, j);
            visit(ci + r, j);
        }
    }
}
