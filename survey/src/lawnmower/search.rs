//! The lane spacing that spends a given path length.

use super::{check_vehicles, plan, Frame, Layout, PlanError, Region, MAX_LANES};

/// The lane spacing `s` (m) whose plan's total path length
/// ([`super::Plan::path_length`]) is closest to `path_length` (m) without
/// exceeding it, where any spacing allows that; otherwise the spacing of
/// the shortest plan (a single lane or pass, `s = W`).
///
/// # How it searches
///
/// The path length `L(s)` is dominated by the lane count `N = ⌈W/s⌉`:
/// `L ≈ N·(lane length) + turns`, increasing with `N`. So the search runs on
/// `N`: with `h(N) = L(W/N)` (the evenly spaced plan with `N` lanes, every
/// lane exactly `s` from the next), a bisection over `N ∈ [1, MAX_LANES]`
/// finds the largest `N` with `h(N) ≤ path_length`, and the answer is
/// `s = W/N` (the bracket is found by doubling `N` from 1, so plans are
/// only ever made with up to twice the answer's lanes).
///
/// Why only spacings `W/N`: between two lane counts, `W/N ≤ s < W/(N−1)`,
/// the plan keeps `N` lanes while the first and last stay half a spacing in
/// from the edges, so the lanes draw together and the turns shorten as `s`
/// grows: the longest plan with `N` lanes is the one at `s = W/N`, and
/// `L(s)` jumps up where `N` steps up. The jumps are where `L(s)` is not
/// monotone, and searching on `N` steps over them.
///
/// What is left non-monotone is `h(N)` itself, by less than a pass: lanes
/// of a rotated rectangle change length as they shift, the strips of
/// [`Layout::OneLaneEach`] regroup, and in [`Layout::LineAbreast`] the path
/// grows by whole passes of `vehicles` lanes, within which a larger `N`
/// (narrower formation) can be slightly shorter. So after the bisection
/// every `N` within `vehicles + 2` of its answer is evaluated too, and the
/// best of them (closest below the target; failing that, closest above) is
/// returned.
///
/// Errors: those of [`plan`] for the region and vehicles, and a target that
/// is not a positive finite number.
pub fn spacing_for_path(
    region: &Region,
    vehicles: usize,
    layout: Layout,
    path_length: f64,
) -> Result<f64, PlanError> {
    let frame = Frame::new(region)?;
    check_vehicles(vehicles)?;
    if !(path_length.is_finite() && path_length > 0.0) {
        return Err(PlanError::BadPathLength(path_length));
    }
    let width = frame.width();
    let spacing = |n: usize| width / n as f64;
    let length = |n: usize| plan(region, vehicles, spacing(n), layout).map(|p| p.path_length());
    // Bracket by doubling from one lane, then bisect, keeping
    // h(lo) ≤ target < h(hi) (h(MAX_LANES + 1) counts as ∞; if even
    // h(1) > target, lo = hi = 1 and the scan below picks the shortest).
    let (mut lo, mut hi) = (1_usize, 1_usize);
    while hi <= MAX_LANES && length(hi)? <= path_length {
        lo = hi;
        hi = (2 * hi).min(MAX_LANES + 1);
    }
    while hi - lo > 1 {
        let mid = lo + (hi - lo) / 2;
        if length(mid)? <= path_length {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let window = vehicles.saturating_add(2);
    let first = lo.saturating_sub(window).max(1);
    let last = lo.saturating_add(window).min(MAX_LANES);
    let mut best: Option<(usize, f64)> = None;
    for n in first..=last {
        let l = length(n)?;
        if better(l, best.map(|(_, b)| b), path_length) {
            best = Some((n, l));
        }
    }
    Ok(best.map_or(spacing(1), |(n, _)| spacing(n)))
}

/// Whether length `l` beats the best so far for `target`: anything at or
/// below the target beats anything above it; below, the longer wins; above,
/// the shorter wins.
fn better(l: f64, best: Option<f64>, target: f64) -> bool {
    match best {
        None => true,
        Some(b) => match (l <= target, b <= target) {
            (true, false) => true,
            (false, true) => false,
            (true, true) => l > b,
            (false, false) => l < b,
        },
    }
}
