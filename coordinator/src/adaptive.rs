//! Adaptive formation size (beyond the paper; the paper names it future
//! work). The coordinator sizes the polygon from the local quadratic model
//! of the field ([`crate::quadfit`]):
//!
//! - The interpolant puts the centre of a regular polygon of radius r about
//!   `κ r²` off the true isocline, `κ = (|λ1| + |λ2|) / (4 ‖∇f‖)`
//!   ([`crate::quadfit::bias_coefficient`], docs/method.md §9). The target
//!   radius keeps that predicted error at `e* = formation.adaptive_error`
//!   × the nominal r_P: `r* = sqrt(e* / κ)`, clamped to `[r_min, r_max]`.
//!   So the formation shrinks where the field bends at its own scale and
//!   grows where the field is flat.
//! - Noise: readings that scatter by σ (the fit's residual RMS: sensor
//!   noise, or a rugged field's small-scale perturbation) move the
//!   reconstructed curve by about σ/‖∇f‖, and its direction by that over
//!   the polygon's size, so their share of the centre's error falls like
//!   1/r. Modelled as `e_n(r) = k σ/‖∇f‖ · r_P/r` (k =
//!   `formation.adaptive_noise`; 0.16 fits paper-fig5b's rugged field,
//!   where bias-corrected runs measured 3.15, 1.89 and 1.95 units at
//!   r = 60, 100, 150), the total `κ r² + e_n(r)` is least at
//!   `r_n = (k σ r_P / (2 κ ‖∇f‖))^(1/3)`, and the target is
//!   `max(r*, r_n)`: never smaller than noise makes worthwhile. (Without
//!   this term, the rugged field made the formation shrink for its
//!   curvature and the RMS distance grew from 3.5 % to 5.0 % of r_P.)
//! - Without a model (too few samples, a vanishing gradient), the radius
//!   moves toward the nominal r_P, clamped to the bounds.
//! - The commanded radius moves toward r* at most `formation.adaptive_rate`
//!   × r_P per second, and the target itself is low-passed with time
//!   constant `TARGET_TAU` so a noisy Hessian does not make the formation
//!   breathe. The virtual leaders get the rate `ṙ` as a radial
//!   feed-forward (control.rs), so the vehicles follow a changing radius
//!   without lag; the polygon is only scaled about its centre, so it stays
//!   regular and convex.

use crate::quadfit::{bias_coefficient, Quadratic};

/// Time constant of the low-pass on the target radius, s.
pub const TARGET_TAU: f64 = 0.5;

/// The radius controller.
#[derive(Debug, Clone, PartialEq)]
pub struct RadiusControl {
    pub min: f64,
    pub max: f64,
    /// Largest |ṙ|, units/s.
    pub rate: f64,
    /// Target predicted error e*, units.
    pub target_error: f64,
    /// Nominal radius, units.
    pub nominal: f64,
    /// Weight k of the noise term (see the module doc).
    pub noise: f64,
    radius: f64,
    target: f64,
    rate_now: f64,
}

impl RadiusControl {
    /// Bounds `min ≤ max` (> 0), rate and target error in units (the
    /// scenario gives them relative to the nominal radius); starts at the
    /// nominal radius clamped to the bounds.
    pub fn new(min: f64, max: f64, rate: f64, target_error: f64, nominal: f64, noise: f64) -> Self {
        let r0 = nominal.clamp(min, max);
        RadiusControl {
            min,
            max,
            rate,
            target_error,
            nominal,
            noise,
            radius: r0,
            target: r0,
            rate_now: 0.0,
        }
    }

    /// The radius the model asks for (before the low-pass and rate limit).
    pub fn wanted(&self, model: Option<&Quadratic>) -> f64 {
        let r = match model.and_then(|m| bias_coefficient(m).map(|k| (m, k))) {
            Some((m, k)) => {
                if k > 0.0 {
                    let r_bias = (self.target_error / k).sqrt();
                    let e_n = self.noise * m.residual_rms / m.gradient.norm() * self.nominal;
                    let r_noise = (e_n / (2.0 * k)).cbrt();
                    r_bias.max(r_noise)
                } else {
                    self.max
                }
            }
            None => self.nominal,
        };
        if r.is_finite() {
            r.clamp(self.min, self.max)
        } else {
            self.nominal.clamp(self.min, self.max)
        }
    }

    /// One tick of `dt` s; returns the new commanded radius.
    pub fn step(&mut self, model: Option<&Quadratic>, dt: f64) -> f64 {
        let want = self.wanted(model);
        let a = (dt / TARGET_TAU).min(1.0);
        self.target += a * (want - self.target);
        let max_step = self.rate * dt;
        let delta = (self.target - self.radius).clamp(-max_step, max_step);
        let r = (self.radius + delta).clamp(self.min, self.max);
        self.rate_now = (r - self.radius) / dt;
        self.radius = r;
        r
    }

    /// Restarts at radius `r` (clamped to the bounds), e.g. the polygon's
    /// current size when a restarted coordinator takes over a formation.
    pub fn reset(&mut self, r: f64) -> f64 {
        let r = if r.is_finite() { r } else { self.nominal };
        self.radius = r.clamp(self.min, self.max);
        self.target = self.radius;
        self.rate_now = 0.0;
        self.radius
    }

    /// The commanded radius.
    pub fn radius(&self) -> f64 {
        self.radius
    }

    /// ṙ of the last step, units/s.
    pub fn rate_now(&self) -> f64 {
        self.rate_now
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fleet_common::geom::v2;

    fn model(lap: f64, grad: f64) -> Quadratic {
        Quadratic {
            centre: v2(0.0, 0.0),
            value: 0.0,
            gradient: v2(grad, 0.0),
            hessian: [[lap / 2.0, 0.0], [0.0, lap / 2.0]],
            residual_rms: 0.0,
            samples: 100,
        }
    }

    #[test]
    fn radius_stays_within_bounds_and_rate_limits() {
        let (min, max, rate) = (40.0, 150.0, 20.0);
        let mut rc = RadiusControl::new(min, max, rate, 0.5, 100.0, 0.16);
        let dt = 0.01;
        let mut prev = rc.radius();
        // Alternating sharp bends, flat stretches, no model, a saddle and
        // garbage: the radius must stay in bounds and never jump.
        let lap: f64 = 2.0 * 4.0 * 0.5 / (100.0f64 * 100.0); // ~bias 0.5 at r = 100
        let models = [
            Some(model(1000.0 * lap, 2.0)),
            Some(model(0.0, 2.0)),
            None,
            Some(model(lap, 0.0)),
            Some(model(f64::NAN, 1.0)),
            Some(model(lap * 1e-6, 1e9)),
        ];
        for k in 0..6000 {
            let m = models[(k / 500) % models.len()];
            let r = rc.step(m.as_ref(), dt);
            assert!((min..=max).contains(&r), "tick {k}: r = {r}");
            assert!(
                (r - prev).abs() <= rate * dt + 1e-12,
                "tick {k}: jump {}",
                r - prev
            );
            assert!(rc.rate_now().abs() <= rate + 1e-9);
            prev = r;
        }
        // A sharp bend drives it to the minimum, a flat field to the maximum.
        let mut rc = RadiusControl::new(min, max, rate, 0.5, 100.0, 0.16);
        for _ in 0..2000 {
            rc.step(Some(&model(1000.0 * lap, 2.0)), dt);
        }
        assert!((rc.radius() - min).abs() < 1e-9, "{}", rc.radius());
        for _ in 0..2000 {
            rc.step(Some(&model(0.0, 2.0)), dt);
        }
        assert!((rc.radius() - max).abs() < 1e-9, "{}", rc.radius());
        // A restart takes the given size, clamped; garbage gives the nominal.
        assert_eq!(rc.reset(60.0), 60.0);
        assert_eq!(rc.reset(1e6), max);
        assert_eq!(rc.reset(f64::NAN), 100.0);
    }

    #[test]
    fn wanted_radius_keeps_the_predicted_error_at_the_target() {
        let rc = RadiusControl::new(10.0, 1000.0, 20.0, 0.5, 100.0, 0.16);
        // Δf = 0.002, |∇f| = 2: κ = 0.002/(4·2) = 2.5e-4; r* = sqrt(0.5/κ) ≈ 44.7.
        let m = model(0.002, 2.0);
        let r = rc.wanted(Some(&m));
        assert!((r - (0.5f64 / 2.5e-4).sqrt()).abs() < 1e-9, "{r}");
        assert!((bias_coefficient(&m).unwrap() * r * r - 0.5).abs() < 1e-12);
        assert_eq!(rc.wanted(None), 100.0);
        // Scattered readings: k σ r_P/‖∇f‖ = 0.16·30·100/2 = 240,
        // r_n = (240/(2κ))^(1/3) = (4.8e5)^(1/3) ≈ 78.3 > 44.7.
        let noisy = Quadratic {
            residual_rms: 30.0,
            ..m
        };
        let rn = (240.0f64 / (2.0 * 2.5e-4)).cbrt();
        assert!(
            (rc.wanted(Some(&noisy)) - rn).abs() < 1e-9,
            "{}",
            rc.wanted(Some(&noisy))
        );
    }
}
