//! Figures of merit of a run (docs/method.md §10), measured against the true
//! field, never the interpolant.

use crate::contour::{coverage, marching_squares, DistanceIndex, Polyline};
use crate::terrain::Terrain;
use fleet_common::geom::Vec2;
use fleet_common::scenario::Scenario;

/// The true isocline of a terrain at a level.
#[derive(Debug)]
pub struct TrueIsocline {
    pub index: DistanceIndex,
    pub level: f64,
}

impl TrueIsocline {
    /// Marching squares on the truth field (`Terrain::truth_value`) at the
    /// terrain's truth spacing.
    pub fn extract(terrain: &Terrain, level: f64) -> Self {
        let f = |p: Vec2| terrain.truth_value(p);
        let lines = marching_squares(&f, terrain.bounds(), terrain.truth_spacing(), level);
        TrueIsocline {
            index: DistanceIndex::new(&lines),
            level,
        }
    }

    pub fn lines(&self) -> &[Polyline] {
        self.index.lines()
    }
}

/// A tick's distance from the formation centre to the true isocline and
/// the true field's difference from the level there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measured {
    pub distance: f64,
    pub level_error: f64,
}

/// Accumulates per-tick measurements; `finish` turns them into numbers.
///
/// A month at sea is tens of millions of ticks, so only what needs the
/// sequence is kept per tick, and only from first contact on: the
/// centroid and its distance (24 bytes a tick, and every fifth tick's
/// time). The sums behind the means and RMS figures are added up as the
/// ticks come, in the order the figures were always summed, so they are
/// the same numbers to the bit.
#[derive(Debug, Clone, Default)]
pub struct MetricsAccumulator {
    r_p: f64,
    /// The radius that measures the reachable stretch.
    reach_r: f64,
    contact_distance: f64,
    /// Ticks seen.
    ticks: usize,
    /// The smallest finite distance over the whole run, and when.
    closest: Option<(f64, f64)>,
    first_contact: Option<usize>,
    /// From first contact on: every tick's centroid and distance, and the
    /// time of every fifth tick (the loop time's stride).
    path: Vec<Vec2>,
    distances: Vec<f64>,
    times5: Vec<f64>,
    /// Running sums from first contact on.
    sums: Sums,
    /// The stretch of the isocline the formation can reach, found at first
    /// contact, when it is not the whole closed curve.
    reachable: Option<Polyline>,
}

/// The running sums of [`MetricsAccumulator`].
#[derive(Debug, Clone, Copy, Default)]
struct Sums {
    distance: f64,
    distance_sq: f64,
    level_error: f64,
    level_errors: usize,
    keeping: usize,
    radius_sq: f64,
    angle_sq: f64,
    omega_sq: f64,
    omegas: f64,
}

/// The numbers of `summary.json`'s `tracking`, `formation` and
/// `smoothness` objects.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Figures {
    pub first_contact_s: Option<f64>,
    /// The centre's smallest distance to the isocline over the whole run,
    /// and when (with or without contact).
    pub closest_distance: f64,
    pub closest_at_s: Option<f64>,
    pub mean_distance: f64,
    pub rms_distance: f64,
    pub p95_distance: f64,
    pub max_distance: f64,
    pub mean_level_error: f64,
    pub coverage: f64,
    /// Time from first contact until the centre's progress along the true
    /// isocline first reached one full loop.
    pub loop_time_s: Option<f64>,
    pub isocline_length: f64,
    /// Length of the stretch of the isocline the formation can reach
    /// ([`reachable_stretch`]) when it is not the whole closed curve;
    /// coverage is then of this stretch.
    pub reachable_length: Option<f64>,
    /// Turns of the centre's direction along that stretch (at its ends).
    pub turns: Option<u32>,
    /// The share of the ticks from first contact on in which the fleet
    /// kept its polygon (phase `keeping`); NaN without contact.
    pub tracking_fraction: f64,
    pub rms_radius_error_rel: f64,
    pub rms_angle_error_rad: f64,
    pub rms_path_curvature: f64,
    pub rms_omega: f64,
}

impl MetricsAccumulator {
    /// `r_p` the formation radius; first contact is distance ≤ 5 % of it.
    pub fn new(r_p: f64) -> Self {
        MetricsAccumulator {
            r_p,
            reach_r: r_p,
            contact_distance: 0.05 * r_p,
            ..Default::default()
        }
    }

    /// The accumulator for a run of `sc`: r_P its nominal radius, and the
    /// reachable stretch of an open isocline that of its smallest
    /// formation ([`Scenario::reach_radius`]: a fleet that fits the water
    /// reaches farther along a narrow shelf).
    pub fn for_scenario(sc: &Scenario) -> Self {
        MetricsAccumulator {
            reach_r: sc.reach_radius(),
            ..Self::new(sc.formation.radius)
        }
    }

    /// One tick's formation sample; returns (distance to the isocline,
    /// level error) for the CSV.
    #[allow(clippy::too_many_arguments)]
    pub fn tick(
        &mut self,
        truth: &TrueIsocline,
        terrain: &Terrain,
        t: f64,
        c: Vec2,
        radius_error: f64,
        angle_error: f64,
        keeping: bool,
    ) -> (f64, f64) {
        let distance = truth.index.distance(c);
        let level_error = terrain
            .truth_value(c)
            .map(|f| (f - truth.level).abs())
            .unwrap_or(f64::NAN);
        let measured = Measured {
            distance,
            level_error,
        };
        self.tick_measured(
            truth,
            terrain,
            t,
            c,
            measured,
            radius_error,
            angle_error,
            keeping,
        );
        (distance, level_error)
    }

    /// [`MetricsAccumulator::tick`] with the distance and level error
    /// measured by the caller (against a field that changes in time,
    /// [`crate::moving_truth::SeriesTruth`]); `truth` and `terrain` are the
    /// field near this tick's time, for the reachable stretch.
    #[allow(clippy::too_many_arguments)]
    pub fn tick_measured(
        &mut self,
        truth: &TrueIsocline,
        terrain: &Terrain,
        t: f64,
        c: Vec2,
        m: Measured,
        radius_error: f64,
        angle_error: f64,
        keeping: bool,
    ) {
        let Measured {
            distance,
            level_error,
        } = m;
        if distance.is_finite() && self.closest.is_none_or(|(d, _)| distance < d) {
            self.closest = Some((distance, t));
        }
        if self.first_contact.is_none() && keeping && distance <= self.contact_distance {
            self.first_contact = Some(self.ticks);
            self.reachable = truth.index.nearest(c).and_then(|(_, li, _)| {
                reachable_stretch(&truth.lines()[li], terrain, self.reach_r, c)
            });
        }
        if let Some(k0) = self.first_contact {
            if (self.ticks - k0).is_multiple_of(5) {
                self.times5.push(t);
            }
            self.path.push(c);
            self.distances.push(distance);
            let s = &mut self.sums;
            s.distance += distance;
            s.distance_sq += distance * distance;
            if level_error.is_finite() {
                s.level_error += level_error;
                s.level_errors += 1;
            }
            if keeping {
                s.keeping += 1;
                s.radius_sq += radius_error.powi(2);
                s.angle_sq += angle_error.powi(2);
            }
        }
        self.ticks += 1;
    }

    /// Turn rates of the live vehicles this tick (after `tick`).
    pub fn omegas(&mut self, omegas: impl Iterator<Item = f64>) {
        if self.first_contact.is_some() {
            let (mut s, mut n) = (0.0, 0.0);
            for w in omegas {
                s += w * w;
                n += 1.0;
            }
            self.sums.omega_sq += s;
            self.sums.omegas += n;
        }
    }

    pub fn finish(&self, truth: &TrueIsocline) -> Figures {
        let mut fig = Figures::default();
        match self.closest {
            Some((d, t)) => {
                fig.closest_distance = d;
                fig.closest_at_s = Some(t);
            }
            None => fig.closest_distance = f64::NAN,
        }
        // The first contact's tick is the first of every fifth.
        let Some(&t0) = self.times5.first() else {
            // No contact: the figures measured from first contact do not
            // exist (null in the summary, never 0); nothing was covered.
            let nan = f64::NAN;
            fig.mean_distance = nan;
            fig.rms_distance = nan;
            fig.p95_distance = nan;
            fig.max_distance = nan;
            fig.mean_level_error = nan;
            fig.isocline_length = nan;
            fig.rms_radius_error_rel = nan;
            fig.rms_angle_error_rad = nan;
            fig.rms_path_curvature = nan;
            fig.rms_omega = nan;
            fig.tracking_fraction = nan;
            return fig;
        };
        fig.first_contact_s = Some(t0);
        let s = &self.sums;
        let n = self.distances.len() as f64;
        fig.mean_distance = s.distance / n;
        fig.rms_distance = (s.distance_sq / n).sqrt();
        let mut d = self.distances.clone();
        d.sort_by(|a, b| a.total_cmp(b));
        fig.max_distance = *d.last().unwrap_or(&0.0);
        fig.p95_distance = d[((0.95 * (n - 1.0)).round() as usize).min(d.len() - 1)];
        drop(d);
        fig.mean_level_error = s.level_error / s.level_errors.max(1) as f64;
        fig.tracking_fraction = s.keeping as f64 / n;
        let kn = s.keeping.max(1) as f64;
        fig.rms_radius_error_rel = (s.radius_sq / kn).sqrt();
        fig.rms_angle_error_rad = (s.angle_sq / kn).sqrt();
        let path = &self.path;
        if let Some((_, line_idx, s0)) = truth.index.nearest(path[0]) {
            let line = &truth.lines()[line_idx];
            fig.isocline_length = line.length();
            match &self.reachable {
                None => {
                    fig.coverage = coverage(line, path, self.r_p);
                    fig.loop_time_s = loop_time(truth, line_idx, s0, path, &self.times5);
                }
                Some(stretch) => {
                    fig.reachable_length = Some(stretch.length());
                    fig.coverage = coverage(stretch, path, self.r_p);
                    fig.turns = Some(turns_along(stretch, path, self.r_p));
                }
            }
        }
        fig.rms_path_curvature = rms_curvature(path, 10);
        fig.rms_omega = if s.omegas > 0.0 {
            (s.omega_sq / s.omegas).sqrt()
        } else {
            0.0
        };
        fig
    }
}

/// Whether a formation of radius `r_p` centred at `p` is in water: the
/// centre, 8 points at half the radius and 24 on the circle.
pub fn formation_fits(terrain: &Terrain, p: Vec2, r_p: f64) -> bool {
    terrain.in_water(p)
        && ring_in_water(terrain, p, 0.5 * r_p, 8)
        && ring_in_water(terrain, p, r_p, 24)
}

fn ring_in_water(terrain: &Terrain, p: Vec2, r: f64, n: usize) -> bool {
    (0..n).all(|k| {
        let a = std::f64::consts::TAU * (k as f64 + 0.5) / n as f64;
        terrain.in_water(p + Vec2::new(a.cos(), a.sin()) * r)
    })
}

/// How far from `p` the water reaches in every direction, in steps of
/// `step` up to `max`: the radius of the first ring (24 points) that leaves
/// the water, or `max`. 0 when `p` itself is not in water.
pub fn clearance(terrain: &Terrain, p: Vec2, step: f64, max: f64) -> f64 {
    if !terrain.in_water(p) {
        return 0.0;
    }
    let mut r = step;
    while r <= max {
        if !ring_in_water(terrain, p, r, 24) {
            return r - step;
        }
        r += step;
    }
    max
}

/// The stretch of `line` that a formation of radius `r_p` reaches from
/// `from`: the connected part, nearest `from`, of the points where the
/// formation fits in water ([`formation_fits`], sampled every r_P/10).
/// None when that is the whole of a closed line (coverage is then of the
/// loop, as before); an open line always gives its stretch.
pub fn reachable_stretch(
    line: &Polyline,
    terrain: &Terrain,
    r_p: f64,
    from: Vec2,
) -> Option<Polyline> {
    let piece = r_p / 10.0;
    // Samples along the line, in order: (point, fits).
    let mut samples: Vec<(Vec2, bool)> = Vec::new();
    for k in 0..line.segment_count() {
        let (a, b) = line.segment(k);
        let n = ((b - a).norm() / piece).ceil().max(1.0) as usize;
        for m in 0..n {
            let p = a + (b - a) * (m as f64 / n as f64);
            samples.push((p, formation_fits(terrain, p, r_p)));
        }
    }
    if let Some(&last) = line.points.last() {
        if !line.closed {
            samples.push((last, formation_fits(terrain, last, r_p)));
        }
    }
    if samples.is_empty() {
        return None;
    }
    if line.closed && samples.iter().all(|s| s.1) {
        return None;
    }
    // Runs of fitting samples; on a closed line the run through the start
    // continues at the end.
    let n = samples.len();
    let start = if line.closed {
        samples.iter().position(|s| !s.1).unwrap_or(0)
    } else {
        0
    };
    let mut runs: Vec<Vec<Vec2>> = Vec::new();
    let mut cur: Vec<Vec2> = Vec::new();
    for k in 0..n {
        let (p, fits) = samples[(start + k) % n];
        if fits {
            cur.push(p);
        } else if !cur.is_empty() {
            runs.push(std::mem::take(&mut cur));
        }
    }
    if !cur.is_empty() {
        runs.push(cur);
    }
    let dist = |run: &Vec<Vec2>| {
        run.iter()
            .map(|p| (p - from).norm())
            .fold(f64::INFINITY, f64::min)
    };
    let best = runs
        .into_iter()
        .min_by(|a, b| dist(a).total_cmp(&dist(b)))
        .unwrap_or_default();
    Some(Polyline {
        points: best,
        closed: false,
    })
}

/// How often the centre's progress along an open `stretch` changed
/// direction: a turn is counted when the centre's nearest point on it has
/// come back by more than `r_p` from its farthest point in the direction it
/// was going.
fn turns_along(stretch: &Polyline, path: &[Vec2], r_p: f64) -> u32 {
    let index = DistanceIndex::new(std::slice::from_ref(stretch));
    let (mut turns, mut dir, mut extreme) = (0u32, 0.0f64, None::<f64>);
    for c in path.iter().step_by(5) {
        let Some((_, _, s)) = index.nearest(*c) else {
            continue;
        };
        let Some(e) = extreme else {
            extreme = Some(s);
            continue;
        };
        if dir == 0.0 {
            if (s - e).abs() > r_p {
                dir = (s - e).signum();
                extreme = Some(s);
            }
            continue;
        }
        if (s - e) * dir > 0.0 {
            extreme = Some(s);
        } else if (e - s) * dir > r_p {
            turns += 1;
            dir = -dir;
            extreme = Some(s);
        }
    }
    turns
}

/// First time the unwrapped progress of the centre's nearest point along a
/// closed true isocline reaches its length, measured every fifth tick of
/// `path` (whose times are `times5`).
fn loop_time(
    truth: &TrueIsocline,
    line_idx: usize,
    s0: f64,
    path: &[Vec2],
    times5: &[f64],
) -> Option<f64> {
    let line = &truth.lines()[line_idx];
    if !line.closed {
        return None;
    }
    let len = line.length();
    let (mut prev, mut progress) = (s0, 0.0f64);
    for (c, t) in path.iter().step_by(5).zip(times5) {
        let Some((_, li, pos)) = truth.index.nearest(*c) else {
            continue;
        };
        if li != line_idx {
            continue;
        }
        let mut ds = pos - prev;
        if ds > len / 2.0 {
            ds -= len;
        } else if ds < -len / 2.0 {
            ds += len;
        }
        progress += ds;
        prev = pos;
        if progress.abs() >= len {
            return Some(t - times5[0]);
        }
    }
    None
}

/// RMS curvature of a path sampled every `stride` points (three-point
/// circle through consecutive samples; straight pieces give 0).
pub fn rms_curvature(path: &[Vec2], stride: usize) -> f64 {
    let pts: Vec<Vec2> = path.iter().step_by(stride.max(1)).copied().collect();
    if pts.len() < 3 {
        return 0.0;
    }
    let mut s = 0.0;
    let mut n = 0.0;
    for w in pts.windows(3) {
        let (a, b, c) = (w[0], w[1], w[2]);
        let ab = (b - a).norm();
        let bc = (c - b).norm();
        let ca = (a - c).norm();
        let denom = ab * bc * ca;
        if denom > 1e-12 {
            let k = 2.0 * fleet_common::geom::cross(b - a, c - a).abs() / denom;
            s += k * k;
            n += 1.0;
        }
    }
    if n > 0.0 {
        (s / n).sqrt()
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fleet_common::geom::v2;

    #[test]
    fn curvature_of_a_circle() {
        let path: Vec<Vec2> = (0..1000)
            .map(|i| {
                let a = i as f64 * 0.01;
                v2(50.0 * a.cos(), 50.0 * a.sin())
            })
            .collect();
        assert!((rms_curvature(&path, 10) - 0.02).abs() < 1e-4);
    }

    #[test]
    fn a_centre_riding_the_true_isocline_scores_zero_and_full_coverage() {
        let terrain = Terrain::Hills;
        let truth = TrueIsocline::extract(&terrain, 4000.0);
        let line = truth.lines()[0].clone();
        let mut acc = MetricsAccumulator::new(100.0);
        let pts = &line.points;
        let reps = 3;
        for (k, p) in pts.iter().cycle().take(pts.len() * reps / 2).enumerate() {
            acc.tick(&truth, &terrain, k as f64 * 0.01, *p, 0.0, 0.0, true);
        }
        let f = acc.finish(&truth);
        assert_eq!(f.first_contact_s, Some(0.0));
        assert!(f.rms_distance < 1e-9 && f.max_distance < 1e-9, "{f:?}");
        assert!(f.coverage > 0.999, "{f:?}");
        assert!(f.loop_time_s.is_some());
        assert!(f.mean_level_error < 0.1, "{f:?}");
    }
}
