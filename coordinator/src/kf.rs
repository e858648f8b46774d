//! The `gradient-kf` baseline (beyond the paper): cooperative estimation of
//! the field's value, gradient and Hessian at the formation centre from the
//! N readings with a Kalman filter over time, and a level-curve tracking law
//! on the estimate (after Zhang & Leonard, "Cooperative filters and control
//! for cooperative exploration", IEEE TAC 55(3), 2010).
//!
//! State, at the current centroid c, positions scaled by a length s (the
//! nominal formation radius) so that every component is in value units:
//! `x = [f, s f_x, s f_y, s² f_xx, s² f_xy, s² f_yy]`.
//!
//! - Measurement of vehicle i at `d = (q_i - c)/s` (second-order Taylor
//!   model, as in Zhang & Leonard's filter):
//!   `f_i = [1, d_x, d_y, ½d_x², d_x d_y, ½d_y²] · x + noise`.
//! - Prediction when the centroid moves by Δ (scaled): the Taylor shift of a
//!   quadratic, `f' = f + gᵀΔ + ½ΔᵀHΔ`, `g' = g + HΔ`, `H' = H` (exact for
//!   a quadratic field). What a quadratic does not model (third and higher
//!   derivatives, the terrain's change along the path) enters as fading
//!   memory: `P ← A P Aᵀ / λ` with `λ = exp(-dt / τ)` (Sorenson & Sacks'
//!   fading-memory filter), τ = `tracking.kf_memory`. The defaults τ =
//!   0.1 s and k_n = 3/s were chosen on a 3 × 3 grid (τ 0.1, 0.15, 0.2 s;
//!   k_n 3, 4, 6 /s) over the four scenarios of `launch.sh compare`: larger
//!   k_n overshoots the level on arrival (the formation lags the virtual
//!   centre), longer memory mixes in curvature from behind. With an uninformative
//!   prior this makes the estimate the exponentially weighted least-squares
//!   one, independent of the scale of the measurement noise (R = 1), so the
//!   same setting serves fields in any units. Uncertain directions are capped
//!   at the prior's variance, so a formation at rest (N points on a circle
//!   cannot separate f from f_xx + f_yy) never overflows.
//! - Measurements are applied one at a time (scalar innovations: no matrix
//!   is inverted); a non-finite or non-positive innovation variance skips the
//!   measurement, and a non-finite state resets the filter.
//!
//! Tracking law ([`KfTracker::velocity`]), at the centroid (evaluating the
//! model at the virtual centre instead, which leads the centroid by the
//! formation's lag, measured worse: 9.3 % of r_P on paper-fig5a against
//! 1.7 %): with `n = ĝ/‖ĝ‖`, the tangent
//! `T = o (n_y, -n_x)` (o = ±1 the direction of travel: higher values of
//! o f on the left, as for the paper's strategies), the estimated signed distance to the level
//! `e = (c_d - f̂)/‖ĝ‖` and the level curve's curvature
//! `κ = -o Tᵀ Ĥ T / ‖ĝ‖`, the virtual centre moves at
//! `v = w v_T T(κ) + sat(k_n e) n`: `T(κ)` is T turned by half the
//! curvature's turn over one tick (midpoint rule), the normal speed
//! `k_n e` is saturated at `kf_normal_speed_max`, and the tangential weight
//! `w = max(0, 1 - |e|/r_P)` lets the centre climb straight to the level
//! first when the level is not within the formation.

// Small dense linear algebra reads best with explicit indices.
#![allow(clippy::needless_range_loop)]

use fleet_common::geom::Vec2;

/// Prior variance of every state component (value units²): uninformative.
const P0: f64 = 1e14;

/// The cooperative Kalman filter.
#[derive(Debug, Clone)]
pub struct Kf {
    x: [f64; 6],
    p: [[f64; 6]; 6],
    centre: Option<Vec2>,
    scale: f64,
    /// Measurements absorbed since the last reset.
    updates: usize,
}

/// The filter's estimate at its reference point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    pub centre: Vec2,
    pub value: f64,
    pub gradient: Vec2,
    pub hessian: [[f64; 2]; 2],
}

impl Estimate {
    /// The quadratic model's value, gradient and Hessian at `p` (the Taylor
    /// shift of the prediction step).
    pub fn at(&self, p: Vec2) -> Estimate {
        let d = p - self.centre;
        let h = &self.hessian;
        let hd = Vec2::new(h[0][0] * d.x + h[0][1] * d.y, h[0][1] * d.x + h[1][1] * d.y);
        Estimate {
            centre: p,
            value: self.value + self.gradient.dot(&d) + 0.5 * d.dot(&hd),
            gradient: self.gradient + hd,
            hessian: self.hessian,
        }
    }
}

impl Kf {
    /// A filter with positions scaled by `scale` (> 0, e.g. r_P).
    pub fn new(scale: f64) -> Self {
        let mut p = [[0.0; 6]; 6];
        for (i, row) in p.iter_mut().enumerate() {
            row[i] = P0;
        }
        Kf {
            x: [0.0; 6],
            p,
            centre: None,
            scale: if scale.is_finite() && scale > 0.0 {
                scale
            } else {
                1.0
            },
            updates: 0,
        }
    }

    fn reset(&mut self) {
        *self = Kf::new(self.scale);
    }

    /// Moves the reference point to `centre` (Taylor shift of the state) and
    /// fades the memory by `lambda` ∈ (0, 1].
    pub fn predict(&mut self, centre: Vec2, lambda: f64) {
        let Some(old) = self.centre else {
            self.centre = Some(centre);
            return;
        };
        let d = (centre - old) / self.scale;
        let (dx, dy) = (d.x, d.y);
        let a: [[f64; 6]; 6] = [
            [1.0, dx, dy, 0.5 * dx * dx, dx * dy, 0.5 * dy * dy],
            [0.0, 1.0, 0.0, dx, dy, 0.0],
            [0.0, 0.0, 1.0, 0.0, dx, dy],
            [0.0, 0.0, 0.0, 1.0, 0.0, 0.0],
            [0.0, 0.0, 0.0, 0.0, 1.0, 0.0],
            [0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
        ];
        let mut x = [0.0; 6];
        for i in 0..6 {
            x[i] = (0..6).map(|j| a[i][j] * self.x[j]).sum();
        }
        let mut ap = [[0.0; 6]; 6];
        for i in 0..6 {
            for j in 0..6 {
                ap[i][j] = (0..6).map(|k| a[i][k] * self.p[k][j]).sum();
            }
        }
        let inv = 1.0 / lambda.clamp(1e-6, 1.0);
        let mut p = [[0.0; 6]; 6];
        for i in 0..6 {
            for j in 0..6 {
                p[i][j] = inv * (0..6).map(|k| ap[i][k] * a[j][k]).sum::<f64>();
            }
        }
        // Cap each variance at the prior's (a congruence with a diagonal
        // matrix, so P stays positive semi-definite).
        let mut sc = [1.0; 6];
        for i in 0..6 {
            if p[i][i] > P0 {
                sc[i] = (P0 / p[i][i]).sqrt();
            }
        }
        for i in 0..6 {
            for j in 0..6 {
                p[i][j] *= sc[i] * sc[j];
            }
        }
        self.x = x;
        self.p = p;
        self.centre = Some(centre);
        if !self.is_finite() {
            self.reset();
        }
    }

    fn is_finite(&self) -> bool {
        self.x.iter().all(|v| v.is_finite()) && self.p.iter().flatten().all(|v| v.is_finite())
    }

    /// Absorbs one reading `f` taken at `q` (R = 1, see the module doc).
    pub fn update(&mut self, q: Vec2, f: f64) {
        let Some(c) = self.centre else {
            return;
        };
        if !f.is_finite() || !q.x.is_finite() || !q.y.is_finite() {
            return;
        }
        let d = (q - c) / self.scale;
        let phi = [1.0, d.x, d.y, 0.5 * d.x * d.x, d.x * d.y, 0.5 * d.y * d.y];
        let mut pphi = [0.0; 6];
        for i in 0..6 {
            pphi[i] = (0..6).map(|j| self.p[i][j] * phi[j]).sum();
        }
        let s: f64 = 1.0 + (0..6).map(|i| phi[i] * pphi[i]).sum::<f64>();
        if !(s.is_finite() && s > 0.0) {
            return;
        }
        let innov = f - (0..6).map(|i| phi[i] * self.x[i]).sum::<f64>();
        for i in 0..6 {
            self.x[i] += pphi[i] / s * innov;
        }
        for i in 0..6 {
            for j in 0..6 {
                self.p[i][j] -= pphi[i] * pphi[j] / s;
            }
        }
        // Keep P symmetric with a non-negative diagonal against round-off.
        for i in 0..6 {
            self.p[i][i] = self.p[i][i].max(0.0);
            for j in 0..i {
                let m = 0.5 * (self.p[i][j] + self.p[j][i]);
                self.p[i][j] = m;
                self.p[j][i] = m;
            }
        }
        self.updates += 1;
        if !self.is_finite() {
            self.reset();
        }
    }

    /// The estimate, once the value and gradient are determined (their
    /// variances well below the prior's); `None` before.
    pub fn estimate(&self) -> Option<Estimate> {
        let c = self.centre?;
        let determined = (0..3).all(|i| self.p[i][i] < 1e-6 * P0);
        if !determined || self.updates < 6 {
            return None;
        }
        let s = self.scale;
        let s2 = s * s;
        Some(Estimate {
            centre: c,
            value: self.x[0],
            gradient: Vec2::new(self.x[1] / s, self.x[2] / s),
            hessian: [
                [self.x[3] / s2, self.x[4] / s2],
                [self.x[4] / s2, self.x[5] / s2],
            ],
        })
    }

    /// One tick: move to `centre`, fade by `lambda`, absorb `readings`.
    pub fn step(&mut self, centre: Vec2, lambda: f64, readings: &[(Vec2, f64)]) {
        self.predict(centre, lambda);
        for &(q, f) in readings {
            self.update(q, f);
        }
    }
}

/// Gains of the tracking law (see the module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KfGains {
    /// Tangential speed v_T, units/s.
    pub speed: f64,
    /// Normal gain k_n, 1/s.
    pub normal_gain: f64,
    /// Saturation of the normal speed, units/s.
    pub normal_speed_max: f64,
    /// Formation radius r_P (tangential weight), units.
    pub radius: f64,
    /// Direction of travel ±1: the tangent keeps `orientation · ĝ` on its
    /// left (see `crate::strategy::TrackInput::orientation`).
    pub orientation: f64,
}

/// The level-curve tracking law on the filter's estimate.
#[derive(Debug)]
pub struct KfTracker;

impl KfTracker {
    /// Velocity of the virtual centre and the estimated signed distance to
    /// the level; `None` if the estimated gradient vanishes.
    pub fn velocity(est: &Estimate, level: f64, g: &KfGains, dt: f64) -> Option<(Vec2, f64)> {
        let gn = est.gradient.norm();
        // A vanishing gradient, in the field's own units: the estimated
        // distance to the level beyond 10^12 formation radii (invariant
        // under f → a f + b, docs/method.md §12).
        if !(gn.is_finite() && gn > 0.0) {
            return None;
        }
        let e = (level - est.value) / gn;
        if !(e.is_finite() && e.abs() < 1e12 * g.radius.max(1e-9)) {
            return None;
        }
        let o = if g.orientation < 0.0 { -1.0 } else { 1.0 };
        let n = est.gradient / gn;
        let t = Vec2::new(n.y, -n.x) * o;
        let h = &est.hessian;
        let tht = h[0][0] * t.x * t.x + 2.0 * h[0][1] * t.x * t.y + h[1][1] * t.y * t.y;
        // The level curve's curvature, signed for the direction of travel.
        let kappa = -tht / gn * o;
        let w = (1.0 - e.abs() / g.radius).max(0.0);
        let half_turn = 0.5 * kappa * w * g.speed * dt;
        let (s, c) = half_turn.sin_cos();
        let t_mid = Vec2::new(c * t.x - s * t.y, s * t.x + c * t.y);
        let vn = (g.normal_gain * e).clamp(-g.normal_speed_max, g.normal_speed_max);
        let v = t_mid * (w * g.speed) + n * vn;
        v.iter().all(|x| x.is_finite()).then_some((v, e))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fleet_common::geom::v2;

    fn pentagon(c: Vec2, r: f64, phase: f64) -> Vec<Vec2> {
        (0..5)
            .map(|i| {
                let a = phase + 2.0 * std::f64::consts::PI * i as f64 / 5.0;
                c + v2(a.cos(), a.sin()) * r
            })
            .collect()
    }

    #[test]
    fn filter_converges_on_a_linear_field() {
        let f = |p: Vec2| 120.0 + 0.8 * p.x - 0.3 * p.y;
        let mut kf = Kf::new(100.0);
        let lambda = (-0.01f64 / 0.3).exp();
        let mut c = v2(-500.0, 200.0);
        for k in 0..200 {
            // A formation moving along a gentle arc.
            c += v2(3.0, 1.0 + 0.01 * k as f64);
            let readings: Vec<(Vec2, f64)> = pentagon(c, 100.0, 0.01 * k as f64)
                .into_iter()
                .map(|q| (q, f(q)))
                .collect();
            kf.step(c, lambda, &readings);
            if k == 0 {
                assert!(kf.estimate().is_none(), "5 readings cannot fix 6 states");
            }
        }
        let e = kf.estimate().expect("converged");
        assert!((e.value - f(c)).abs() < 1e-6, "{} vs {}", e.value, f(c));
        assert!(
            (e.gradient - v2(0.8, -0.3)).norm() < 1e-8,
            "{:?}",
            e.gradient
        );
        assert!(e.hessian.iter().flatten().all(|h| h.abs() < 1e-10));
    }

    #[test]
    fn filter_tracks_a_quadratic_exactly_and_survives_rest() {
        let f =
            |p: Vec2| 5.0 + 0.1 * p.x + 0.002 * p.x * p.x - 0.001 * p.x * p.y + 0.003 * p.y * p.y;
        let mut kf = Kf::new(100.0);
        let lambda = (-0.01f64 / 0.3).exp();
        let mut c = v2(0.0, 0.0);
        for k in 0..300 {
            if k < 200 {
                c += v2(4.0, -2.0);
            } // then at rest: an unobservable direction must not overflow
            let readings: Vec<(Vec2, f64)> = pentagon(c, 100.0, 0.0)
                .into_iter()
                .map(|q| (q, f(q)))
                .collect();
            kf.step(c, lambda, &readings);
        }
        let e = kf.estimate().expect("estimate");
        assert!(
            (e.value - f(c)).abs() < 1e-6 * f(c).abs(),
            "{} vs {}",
            e.value,
            f(c)
        );
        let g = v2(0.1 + 0.004 * c.x - 0.001 * c.y, -0.001 * c.x + 0.006 * c.y);
        assert!((e.gradient - g).norm() < 1e-6, "{:?} vs {g:?}", e.gradient);
        assert!((e.hessian[0][0] - 0.004).abs() < 1e-7);
        assert!(kf
            .p
            .iter()
            .flatten()
            .all(|v| v.is_finite() && v.abs() <= P0 * 1.0001));
    }

    #[test]
    fn bad_readings_are_ignored() {
        let mut kf = Kf::new(100.0);
        kf.step(
            v2(0.0, 0.0),
            0.9,
            &[(v2(1.0, 1.0), f64::NAN), (v2(f64::INFINITY, 0.0), 1.0)],
        );
        assert_eq!(kf.updates, 0);
        assert!(kf.estimate().is_none());
    }

    #[test]
    fn tracking_law_follows_the_level_and_corrects_towards_it() {
        let g = KfGains {
            speed: 400.0,
            normal_gain: 5.0,
            normal_speed_max: 400.0,
            radius: 100.0,
            orientation: 1.0,
        };
        let est = Estimate {
            centre: v2(0.0, 0.0),
            value: 10.0,
            gradient: v2(0.0, 2.0),
            hessian: [[0.0; 2]; 2],
        };
        // On the level: pure tangent, higher values (+y) on the left → +x.
        let (v, e) = KfTracker::velocity(&est, 10.0, &g, 0.01).unwrap();
        assert!(
            e.abs() < 1e-12 && (v - v2(400.0, 0.0)).norm() < 1e-9,
            "{v:?}"
        );
        // Level 4 units up: normal speed 5·(4/2)... e = 8/2 = 4.
        let (v, e) = KfTracker::velocity(&est, 18.0, &g, 0.01).unwrap();
        assert!(
            (e - 4.0).abs() < 1e-12 && (v.y - 20.0).abs() < 1e-9,
            "{v:?}"
        );
        // Far from the level: climbs only, saturated.
        let (v, _) = KfTracker::velocity(&est, 1000.0, &g, 0.01).unwrap();
        assert!(v.x.abs() < 1e-9 && (v.y - 400.0).abs() < 1e-9, "{v:?}");
        let flat = Estimate {
            gradient: v2(0.0, 0.0),
            ..est
        };
        assert!(KfTracker::velocity(&flat, 10.0, &g, 0.01).is_none());
    }
}
