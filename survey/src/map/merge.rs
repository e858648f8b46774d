//! Skipping unusable readings and merging readings at the same position.

use super::{Reading, Vertex};
use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

/// The vertices to triangulate, with the counts of skipped and merged
/// readings.
#[derive(Debug)]
pub(super) struct Merged {
    pub(super) vertices: Vec<Vertex>,
    pub(super) skipped: usize,
    pub(super) merged: usize,
}

/// Running sums for one vertex.
#[derive(Debug, Clone, Copy)]
struct Accumulator {
    /// Anchor: the first reading's position.
    x: f64,
    y: f64,
    sum_x: f64,
    sum_y: f64,
    value_sum: f64,
    count: u64,
    gradient_sum: [f64; 2],
    gradient_count: u64,
    /// Next vertex in the same hash bucket, `u32::MAX` for none.
    next: u32,
}

/// A multiply-rotate hasher (FxHash) for the integer bucket keys: the
/// standard SipHash costs more than the rest of the merge.
#[derive(Debug, Default, Clone, Copy)]
struct FxHasher(u64);

impl Hasher for FxHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(u64::from(b));
        }
    }
    fn write_u64(&mut self, word: u64) {
        self.0 = (self.0.rotate_left(5) ^ word).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
    fn write_i64(&mut self, word: i64) {
        self.write_u64(word as u64);
    }
}

type Buckets = HashMap<(i64, i64), u32, BuildHasherDefault<FxHasher>>;

/// Whether the triangulation can hold this reading: a finite value and
/// finite coordinates no larger than spade's limit (2²⁰¹ ≈ 3·10⁶⁰ m).
fn usable(r: &Reading) -> bool {
    let fits = |c: f64| c.is_finite() && c.abs() <= spade::MAX_ALLOWED_VALUE;
    r.value.is_finite() && fits(r.x) && fits(r.y)
}

/// Skips unusable readings and merges every reading that lies within
/// `radius` (m) of an earlier vertex's *anchor* (the position of its first
/// reading) into that vertex: the first such vertex found in the 3 × 3
/// bucket neighbourhood (buckets are `radius` wide, so every anchor within
/// the radius is in one of them). A vertex sits at the mean position of its
/// readings and carries their mean value and the mean of their finite
/// gradients (`None` if none had one). The result depends only on the order
/// of the readings.
pub(super) fn merge_readings(readings: &[Reading], radius: f64) -> Merged {
    let mut acc: Vec<Accumulator> = Vec::with_capacity(readings.len());
    let mut buckets = Buckets::with_capacity_and_hasher(readings.len(), Default::default());
    let (mut skipped, mut merged) = (0, 0);
    for r in readings {
        // (Vertex indices are u32: past 4·10⁹ distinct positions the rest
        // are skipped too.)
        if !usable(r) || acc.len() >= u32::MAX as usize - 1 {
            skipped += 1;
            continue;
        }
        let key = bucket_key(r.x, r.y, radius);
        let gradient = r.gradient.filter(|g| g.iter().all(|c| c.is_finite()));
        if let Some(i) = find_near(&acc, &buckets, key, [r.x, r.y], radius) {
            let a = &mut acc[i];
            a.sum_x += r.x;
            a.sum_y += r.y;
            a.value_sum += r.value;
            a.count += 1;
            if let Some(g) = gradient {
                a.gradient_sum = [a.gradient_sum[0] + g[0], a.gradient_sum[1] + g[1]];
                a.gradient_count += 1;
            }
            merged += 1;
            continue;
        }
        let index = acc.len() as u32;
        let next = buckets.insert(key, index).unwrap_or(u32::MAX);
        acc.push(Accumulator {
            x: r.x,
            y: r.y,
            sum_x: r.x,
            sum_y: r.y,
            value_sum: r.value,
            count: 1,
            gradient_sum: gradient.unwrap_or([0.0; 2]),
            gradient_count: u64::from(gradient.is_some()),
            next,
        });
    }
    let vertices = acc.iter().map(to_vertex).collect();
    Merged {
        vertices,
        skipped,
        merged,
    }
}

/// The bucket of a position: `(⌊x/r⌋, ⌊y/r⌋)` with `r` the merge radius
/// (saturating for coordinates beyond about ±9·10¹⁸·r, which only makes
/// those buckets crowded, never wrong).
fn bucket_key(x: f64, y: f64, r: f64) -> (i64, i64) {
    ((x / r).floor() as i64, (y / r).floor() as i64)
}

/// The first vertex whose anchor is within `r` of `p`, searching the 3 × 3
/// buckets around `key`.
fn find_near(
    acc: &[Accumulator],
    buckets: &Buckets,
    key: (i64, i64),
    [x, y]: [f64; 2],
    r: f64,
) -> Option<usize> {
    let r2 = r * r;
    for dx in -1..=1_i64 {
        for dy in -1..=1_i64 {
            let k = (key.0.saturating_add(dx), key.1.saturating_add(dy));
            let mut cursor = buckets.get(&k).copied().unwrap_or(u32::MAX);
            while cursor != u32::MAX {
                let a = &acc[cursor as usize];
                let (ex, ey) = (a.x - x, a.y - y);
                if ex * ex + ey * ey <= r2 {
                    return Some(cursor as usize);
                }
                cursor = a.next;
            }
        }
    }
    None
}

fn to_vertex(a: &Accumulator) -> Vertex {
    let n = a.count as f64;
    let gradient = (a.gradient_count > 0).then(|| {
        let m = a.gradient_count as f64;
        [a.gradient_sum[0] / m, a.gradient_sum[1] / m]
    });
    // A lone reading keeps its exact position (the mean of one is itself
    // only up to rounding when the sums are formed differently).
    let position = if a.count == 1 {
        spade::Point2::new(a.x, a.y)
    } else {
        spade::Point2::new(a.sum_x / n, a.sum_y / n)
    };
    Vertex {
        // Coordinates below 2⁻¹⁴² m in magnitude become 0, as spade needs.
        position: spade::mitigate_underflow(position),
        value: a.value_sum / n,
        gradient,
    }
}
