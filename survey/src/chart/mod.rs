//! How well a charted isoline matches the true one.
//!
//! Both are sets of polylines (points in metres): the *charted* isoline is
//! what a survey drew (e.g. the [`crate::contour`] of its map), the *true*
//! one the same level's isoline of the real field. Distances from points to
//! a polyline set use a [`SegmentIndex`].

mod index;
#[cfg(test)]
mod tests;

pub use index::{distance_to, SegmentIndex};
use thiserror::Error;

/// The most sample points [`accuracy`] takes along both isolines together.
pub const MAX_SAMPLES: usize = 50_000_000;

/// Why the accuracy of a chart could not be measured.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ChartError {
    /// The sampling step is not a positive finite number.
    #[error("sampling step {0} m must be a finite number > 0")]
    BadStep(f64),
    /// The tolerance is negative or not finite.
    #[error("tolerance {0} m must be a finite number ≥ 0")]
    BadTolerance(f64),
    /// The step is so fine that the isolines need too many samples.
    #[error(
        "sampling {length} m of isoline every {step} m takes more than {max} samples: \
         use a coarser step"
    )]
    TooManySamples {
        /// Total length of both isolines (m).
        length: f64,
        /// Step given (m).
        step: f64,
        /// The limit, [`MAX_SAMPLES`].
        max: usize,
    },
}

/// The accuracy of a charted isoline against the true one (see
/// [`accuracy`] for the exact definitions; lengths and distances in metres).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChartAccuracy {
    /// Length-weighted mean distance from the charted isoline to the true
    /// one (m); `None` if either has no length.
    pub mean_error: Option<f64>,
    /// Symmetric Hausdorff distance (m) between the charted isoline and the
    /// part of the true one inside the evaluation region; `None` if either
    /// is empty.
    pub hausdorff: Option<f64>,
    /// Fraction (0–1) of the true isoline's length inside the region that
    /// lies within the tolerance of the charted isoline; `None` if no true
    /// isoline lies inside the region.
    pub charted_fraction: Option<f64>,
    /// Total length of the charted polylines (m).
    pub charted_length: f64,
    /// Length of the true isoline inside the region (m).
    pub true_length: f64,
}

/// A sample point of a polyline set and the length it stands for.
#[derive(Debug, Clone, Copy)]
struct Sample {
    p: [f64; 2],
    weight: f64,
}

/// Sample points along polylines: each segment of length `ℓ` is cut into
/// `k = max(1, ⌈ℓ/step⌉)` equal pieces, sampled at their midpoints with
/// weight `ℓ/k`; every vertex is also a sample, of weight 0 (so the
/// Hausdorff distance sees the ends). A non-finite point is dropped and
/// splits its polyline, as in [`SegmentIndex`].
fn samples(polylines: &[Vec<[f64; 2]>], step: f64) -> Vec<Sample> {
    let mut out = Vec::new();
    let runs = polylines
        .iter()
        .flat_map(|line| line.split(|p| !(p[0].is_finite() && p[1].is_finite())));
    for pts in runs {
        out.extend(pts.iter().map(|&p| Sample { p, weight: 0.0 }));
        for w in pts.windows(2) {
            let (a, b) = (w[0], w[1]);
            let len = (b[0] - a[0]).hypot(b[1] - a[1]);
            if !len.is_finite() {
                continue; // overflowing coordinates: nothing sensible to sample
            }
            let k = (len / step).ceil().max(1.0) as usize;
            for i in 0..k {
                let t = (i as f64 + 0.5) / k as f64;
                out.push(Sample {
                    p: [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])],
                    weight: len / k as f64,
                });
            }
        }
    }
    out
}

/// How many samples [`samples`] would make.
fn sample_count(polylines: &[Vec<[f64; 2]>], step: f64) -> (f64, f64) {
    let (mut count, mut length) = (0.0, 0.0);
    for line in polylines {
        count += line.len() as f64;
        for w in line.windows(2) {
            let len = (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
            if len.is_finite() {
                count += (len / step).ceil().max(1.0);
                length += len;
            }
        }
    }
    (count, length)
}

/// Measures a charted isoline against the true one.
///
/// Arguments: `charted` and `truth` (polylines, m); `step` (m, > 0), the
/// sampling interval along both; `tol` (m, ≥ 0), the distance within which
/// a true point counts as charted; `inside(x, y)`, the evaluation region
/// (true where the true isoline could have been reached).
///
/// With `d(p, S)` the distance from point `p` to polyline set `S`, `C` the
/// charted set, `T` the true set and `T_R` its part inside the region (true
/// samples whose point is inside):
///
/// - `mean_error = Σ ℓᵢ·d(cᵢ, T) / Σ ℓᵢ` over the samples `cᵢ` of `C`
///   (length-weighted: sample `i` stands for `ℓᵢ` metres);
/// - `hausdorff = max( max_{c∈C} d(c, T), max_{t∈T_R} d(t, C) )`: how far
///   the chart strays from the true isoline anywhere, and how far any
///   reachable stretch of the true isoline is from the chart; stretches
///   outside the region do not count;
/// - `charted_fraction = Σ_{t∈T_R, d(t,C) ≤ tol} ℓₜ / Σ_{t∈T_R} ℓₜ`;
/// - `charted_length = Σ` of the charted segment lengths;
///   `true_length = Σ_{t∈T_R} ℓₜ`.
///
/// The maxima are taken over the samples (and vertices), so they are exact
/// to within `step/2`; the sums are exact for straight segments up to the
/// midpoint rule. Errors: a bad step or tolerance, or more than
/// [`MAX_SAMPLES`] samples.
pub fn accuracy(
    charted: &[Vec<[f64; 2]>],
    truth: &[Vec<[f64; 2]>],
    step: f64,
    tol: f64,
    inside: impl Fn(f64, f64) -> bool,
) -> Result<ChartAccuracy, ChartError> {
    if !(step.is_finite() && step > 0.0) {
        return Err(ChartError::BadStep(step));
    }
    if !(tol.is_finite() && tol >= 0.0) {
        return Err(ChartError::BadTolerance(tol));
    }
    let (nc, lc) = sample_count(charted, step);
    let (nt, lt) = sample_count(truth, step);
    if nc + nt > MAX_SAMPLES as f64 {
        return Err(ChartError::TooManySamples {
            length: lc + lt,
            step,
            max: MAX_SAMPLES,
        });
    }
    let (c_index, t_index) = (SegmentIndex::new(charted), SegmentIndex::new(truth));
    let (mut sum_d, mut sum_w, mut h_ct) = (0.0, 0.0, None::<f64>);
    for s in samples(charted, step) {
        if let Some(d) = t_index.distance(s.p) {
            sum_d += s.weight * d;
            sum_w += s.weight;
            h_ct = Some(h_ct.map_or(d, |h| h.max(d)));
        }
    }
    let (mut inside_len, mut covered_len, mut h_tc, mut any_inside) =
        (0.0, 0.0, None::<f64>, false);
    for s in samples(truth, step)
        .into_iter()
        .filter(|s| inside(s.p[0], s.p[1]))
    {
        any_inside = true;
        inside_len += s.weight;
        let d = c_index.distance(s.p);
        if d.is_some_and(|d| d <= tol) {
            covered_len += s.weight;
        }
        h_tc = match (h_tc, d) {
            (Some(h), Some(d)) => Some(h.max(d)),
            (None, d) => d,
            (h, None) => h,
        };
    }
    let hausdorff = match (h_ct, h_tc) {
        (Some(a), Some(b)) if any_inside => Some(a.max(b)),
        _ => None,
    };
    Ok(ChartAccuracy {
        mean_error: (sum_w > 0.0).then(|| sum_d / sum_w),
        hausdorff,
        charted_fraction: (inside_len > 0.0).then(|| covered_len / inside_len),
        charted_length: lc,
        true_length: inside_len,
    })
}
