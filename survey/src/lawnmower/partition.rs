//! Cutting the lanes into one balanced strip per vehicle.

use super::{Frame, Lane};

/// Path lengths of contiguous runs of lanes mown boustrophedon from the
/// run's first lane, in O(1) per run from prefix sums.
///
/// A run `a..=b` costs `Σ_{k=a}^{b} (ub_k − ua_k)` plus the turns: after lane
/// `k` the vehicle is at the `ub` end if `k − a` is even (it ran lane `k`
/// towards `+û`) and turns to the `ub` end of lane `k + 1`, else it turns at
/// the `ua` ends. Which end depends only on the parities of `k` and `a`, so
/// two prefix sums of turns (one for runs starting on even lanes, one for
/// odd) cover every run.
#[derive(Debug)]
struct RunCosts {
    lanes: Vec<f64>,
    turns_even: Vec<f64>,
    turns_odd: Vec<f64>,
}

impl RunCosts {
    fn new(lanes: &[Lane]) -> RunCosts {
        let prefix = |f: &dyn Fn(usize) -> f64, n: usize| {
            let mut out = Vec::with_capacity(n + 1);
            out.push(0.0);
            for k in 0..n {
                out.push(out[k] + f(k));
            }
            out
        };
        let turn = |k: usize, at_b: bool| {
            let (p, q) = (&lanes[k], &lanes[k + 1]);
            let (u0, u1) = if at_b { (p.ub, q.ub) } else { (p.ua, q.ua) };
            (u1 - u0).hypot(q.v - p.v)
        };
        let n = lanes.len();
        let turns = n.saturating_sub(1);
        RunCosts {
            lanes: prefix(&|k| lanes[k].ub - lanes[k].ua, n),
            turns_even: prefix(&|k| turn(k, k.is_multiple_of(2)), turns),
            turns_odd: prefix(&|k| turn(k, !k.is_multiple_of(2)), turns),
        }
    }

    /// Path length of the run of lanes `a..=b` (m).
    fn cost(&self, a: usize, b: usize) -> f64 {
        let turns = if a.is_multiple_of(2) {
            &self.turns_even
        } else {
            &self.turns_odd
        };
        (self.lanes[b + 1] - self.lanes[a]) + (turns[b] - turns[a])
    }

    /// Packs lanes greedily from the first into runs no longer than
    /// `limit`; returns the first lane of each run.
    fn pack(&self, n: usize, limit: f64) -> Vec<usize> {
        let mut starts = vec![0];
        for k in 1..n {
            let a = *starts.last().unwrap_or(&0);
            if self.cost(a, k) > limit {
                starts.push(k);
            }
        }
        starts
    }
}

/// The strips of [`super::Layout::OneLaneEach`]: the first lane of each
/// vehicle's strip chosen to minimise the longest strip, as documented on
/// [`super::plan`], then the waypoints of each strip.
pub(super) fn strips(frame: &Frame, lanes: &[Lane], vehicles: usize) -> Vec<Vec<[f64; 2]>> {
    let n = lanes.len();
    let mut paths = vec![Vec::new(); vehicles];
    if n == 0 {
        return paths;
    }
    let costs = RunCosts::new(lanes);
    let mut starts = balanced_starts(&costs, n, vehicles);
    split_for_idle(&costs, n, vehicles, &mut starts);
    for (g, path) in paths.iter_mut().enumerate().take(starts.len()) {
        let a = starts[g];
        let b = starts.get(g + 1).map_or(n, |&s| s);
        for (j, lane) in lanes[a..b].iter().enumerate() {
            let (from, to) = if j.is_multiple_of(2) {
                (lane.ua, lane.ub)
            } else {
                (lane.ub, lane.ua)
            };
            path.push(frame.point(from, lane.v));
            path.push(frame.point(to, lane.v));
        }
    }
    paths
}

/// First lanes of at most `vehicles` runs whose longest run is (nearly)
/// as short as possible: bisection on the limit between the longest single
/// lane (every run holds at least one) and the whole set as one run.
fn balanced_starts(costs: &RunCosts, n: usize, vehicles: usize) -> Vec<usize> {
    let mut lo = (0..n).map(|k| costs.cost(k, k)).fold(0.0, f64::max);
    let mut hi = costs.cost(0, n - 1);
    if vehicles == 1 || costs.pack(n, lo).len() <= vehicles {
        return costs.pack(n, if vehicles == 1 { hi } else { lo });
    }
    for _ in 0..200 {
        if hi - lo <= 1e-12 * hi {
            break;
        }
        let mid = 0.5 * (lo + hi);
        if costs.pack(n, mid).len() <= vehicles {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    costs.pack(n, hi)
}

/// While vehicles are idle and some run has several lanes, splits the
/// longest such run where the longer half is shortest.
fn split_for_idle(costs: &RunCosts, n: usize, vehicles: usize, starts: &mut Vec<usize>) {
    while starts.len() < vehicles {
        let end = |g: usize, starts: &[usize]| starts.get(g + 1).map_or(n, |&s| s) - 1;
        let longest = (0..starts.len())
            .filter(|&g| end(g, starts) > starts[g])
            .max_by(|&g, &h| {
                let cg = costs.cost(starts[g], end(g, starts));
                let ch = costs.cost(starts[h], end(h, starts));
                cg.total_cmp(&ch)
            });
        let Some(g) = longest else { return };
        let (a, b) = (starts[g], end(g, starts));
        let best = (a + 1..=b)
            .min_by(|&m, &k| {
                let worst = |m: usize| costs.cost(a, m - 1).max(costs.cost(m, b));
                worst(m).total_cmp(&worst(k))
            })
            .unwrap_or(b);
        starts.insert(g + 1, best);
    }
}
