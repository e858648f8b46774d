//! Local quadratic model of the field from the vehicles' recent readings,
//! and the Wachspress interpolation bias it predicts (beyond the paper).
//!
//! [`QuadFit`] keeps a sliding window of space-time samples `(q, f)` (every
//! live vehicle's reading of the last `window` ticks) and fits
//!
//! `f(p) ≈ a + bᵀ(p - c) + ½ (p - c)ᵀ H (p - c)`
//!
//! by least squares around a reference point `c` (the current centroid),
//! in coordinates scaled by a length `s` (the formation radius) so that the
//! 6 × 6 normal equations are well conditioned. The terrain is static, so
//! samples taken at different times along the vehicles' paths are samples of
//! the same field; moving along the curve, the window covers a strip a few
//! formation radii long, which makes the fit well posed (a formation at rest
//! gives only N points on a circle: the fit is refused, see [`QuadFit::fit`]).
//!
//! Bias of the interpolant: Wachspress coordinates have linear precision,
//! so for a quadratic field with Hessian H,
//!
//! `f̃(p) - f(p) = ½ Σ_i α_i(p) (q_i - p)ᵀ H (q_i - p)`
//!
//! (docs/method.md §9's `(r²/4)·Δf` at the centre of a regular polygon is the
//! special case `α_i = 1/N`). Expanding the square and using `Σ α_i = 1`,
//! `Σ α_i q_i = p`, the *corrected* field `f̂ = f̃ - bias` is itself a
//! Wachspress interpolant of modified vertex values plus a quadratic:
//!
//! `f̂(p) = Σ α_i(p) g_i + ½ (p - c)ᵀ H (p - c)`,  `g_i = f_i - ½ (q_i - c)ᵀ H (q_i - c)`
//!
//! for any reference point c. [`CorrectedField`] is that field (value and
//! gradient), which the isocline tracer follows instead of f̃. At `p = c`
//! (the centroid) the quadratic term and its gradient vanish, so the
//! strategies, which evaluate the interpolant at the centroid, see exactly
//! the corrected value and gradient when handed the values `g_i`.
//! `f̂` reproduces every quadratic exactly, and `f̂(q_i) = f_i`.

// Small dense linear algebra reads best with explicit indices.
#![allow(clippy::needless_range_loop)]

use crate::interp::Wachspress;
use crate::isocline::LevelField;
use fleet_common::geom::Vec2;
use std::collections::VecDeque;

/// A fitted quadratic: value, gradient and Hessian at the reference point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Quadratic {
    /// Reference point c.
    pub centre: Vec2,
    /// f(c), value units.
    pub value: f64,
    /// ∇f(c), value units per length.
    pub gradient: Vec2,
    /// Hessian `[[f_xx, f_xy], [f_xy, f_yy]]`, value units per length².
    pub hessian: [[f64; 2]; 2],
    /// RMS residual of the fit, value units (from the normal equations in
    /// [`QuadFit`], so only accurate to about √ε · the values' spread).
    pub residual_rms: f64,
    /// Number of samples used.
    pub samples: usize,
}

impl Quadratic {
    /// `½ dᵀ H d`.
    pub fn half_quad(&self, d: Vec2) -> f64 {
        let h = &self.hessian;
        0.5 * (h[0][0] * d.x * d.x + 2.0 * h[0][1] * d.x * d.y + h[1][1] * d.y * d.y)
    }

    /// `H d`.
    pub fn h_times(&self, d: Vec2) -> Vec2 {
        let h = &self.hessian;
        Vec2::new(h[0][0] * d.x + h[0][1] * d.y, h[0][1] * d.x + h[1][1] * d.y)
    }

    /// The model's value at p.
    pub fn eval(&self, p: Vec2) -> f64 {
        let d = p - self.centre;
        self.value + self.gradient.dot(&d) + self.half_quad(d)
    }

    /// Eigenvalues of H, ascending.
    pub fn eigenvalues(&self) -> (f64, f64) {
        let h = &self.hessian;
        let m = 0.5 * (h[0][0] + h[1][1]);
        let r = (0.25 * (h[0][0] - h[1][1]).powi(2) + h[0][1] * h[0][1]).sqrt();
        (m - r, m + r)
    }
}

/// Solves the symmetric positive definite system `a x = b` (n ≤ 8) by
/// Cholesky. `None` when a pivot is below `rel_tol` × the largest diagonal
/// entry (singular or ill-conditioned: too few or collinear samples) or
/// anything is not finite.
pub fn solve_spd<const N: usize>(
    a: &[[f64; N]; N],
    b: &[f64; N],
    rel_tol: f64,
) -> Option<[f64; N]> {
    let dmax = (0..N).map(|i| a[i][i]).fold(0.0f64, f64::max);
    if !(dmax.is_finite() && dmax > 0.0) {
        return None;
    }
    let mut l = [[0.0; N]; N];
    for i in 0..N {
        for j in 0..=i {
            let mut s = a[i][j];
            for k in 0..j {
                s -= l[i][k] * l[j][k];
            }
            if i == j {
                if s.is_nan() || s <= rel_tol * dmax {
                    return None;
                }
                l[i][i] = s.sqrt();
            } else {
                l[i][j] = s / l[j][j];
            }
        }
    }
    let mut y = [0.0; N];
    for i in 0..N {
        let mut s = b[i];
        for k in 0..i {
            s -= l[i][k] * y[k];
        }
        y[i] = s / l[i][i];
    }
    let mut x = [0.0; N];
    for i in (0..N).rev() {
        let mut s = y[i];
        for k in i + 1..N {
            s -= l[k][i] * x[k];
        }
        x[i] = s / l[i][i];
    }
    x.iter().all(|v| v.is_finite()).then_some(x)
}

/// Normal equations of the least-squares quadratic in scaled coordinates
/// `x = (p - c)/s` with basis `[1, x, y, ½x², xy, ½y²]` (N = 6), or, for a
/// moving field, that basis and `[τ, xτ, yτ]` (N = 9, τ the sample's time
/// before now in scaled units, see [`QuadFit::with_rate`]); values relative
/// to an offset `f0` (for cancellation). Samples may be weighted (the
/// fit's forgetting, [`QuadFit::with_memory`]); unweighted samples have
/// weight 1, which leaves every sum exactly as without weights.
#[derive(Debug, Clone, Copy)]
struct NormalEq<const N: usize> {
    a: [[f64; N]; N],
    b: [f64; N],
    /// Σ w (f - f0)².
    ff: f64,
    n: usize,
    /// Σ w.
    wsum: f64,
}

impl<const N: usize> NormalEq<N> {
    fn new() -> Self {
        NormalEq {
            a: [[0.0; N]; N],
            b: [0.0; N],
            ff: 0.0,
            n: 0,
            wsum: 0.0,
        }
    }

    fn add(&mut self, phi: &[f64; N], df: f64, w: f64) {
        for i in 0..N {
            let wp = w * phi[i];
            self.b[i] += wp * df;
            for j in 0..=i {
                self.a[i][j] += wp * phi[j];
            }
        }
        self.ff += w * df * df;
        self.n += 1;
        self.wsum += w;
    }

    fn merge(&mut self, o: &NormalEq<N>) {
        for i in 0..N {
            self.b[i] += o.b[i];
            for j in 0..=i {
                self.a[i][j] += o.a[i][j];
            }
        }
        self.ff += o.ff;
        self.n += o.n;
        self.wsum += o.wsum;
    }

    /// The coefficients, the RMS residual and the variance of the
    /// Laplacian `f_xx + f_yy` in scaled units (from the residual variance,
    /// samples taken as independent), or `None`.
    fn solve_raw(&self) -> Option<([f64; N], f64, f64)> {
        if self.n < N {
            return None;
        }
        let mut a = self.a;
        for i in 0..N {
            for j in i + 1..N {
                a[i][j] = a[j][i];
            }
        }
        let c = solve_spd(&a, &self.b, 1e-9)?;
        let mut lap_sel = [0.0; N];
        lap_sel[3] = 1.0;
        lap_sel[5] = 1.0;
        let x = solve_spd(&a, &lap_sel, 1e-9)?;
        let cb: f64 = (0..N).map(|i| c[i] * self.b[i]).sum();
        let ss = (self.ff - cb).max(0.0);
        let dof = (self.wsum - N as f64).max(1.0);
        let sigma2 = ss / dof;
        let lap_var = sigma2 * (x[3] + x[5]);
        Some((c, (ss / self.wsum).sqrt(), lap_var))
    }

    /// The fit and the variance of its Laplacian, or `None`.
    fn solve(&self, centre: Vec2, scale: f64, f0: f64) -> Option<(Quadratic, f64, [f64; N])> {
        let (c, rms, lap_var) = self.solve_raw()?;
        let s2 = scale * scale;
        let lap_var = lap_var / (s2 * s2);
        let q = Quadratic {
            centre,
            value: f0 + c[0],
            gradient: Vec2::new(c[1] / scale, c[2] / scale),
            hessian: [[c[3] / s2, c[4] / s2], [c[4] / s2, c[5] / s2]],
            residual_rms: rms,
            samples: self.n,
        };
        let finite = q.value.is_finite()
            && q.gradient.iter().all(|v| v.is_finite())
            && q.hessian.iter().flatten().all(|v| v.is_finite())
            && c.iter().all(|v| v.is_finite())
            && lap_var.is_finite();
        finite.then_some((q, lap_var.max(0.0), c))
    }
}

/// The quadratic basis `[1, x, y, ½x², xy, ½y²]` at scaled coordinates.
fn basis6(x: f64, y: f64) -> [f64; 6] {
    [1.0, x, y, 0.5 * x * x, x * y, 0.5 * y * y]
}

/// The basis of a moving field: [`basis6`] and `[τ, xτ, yτ]`.
fn basis9(x: f64, y: f64, tau: f64) -> [f64; 9] {
    let [b0, b1, b2, b3, b4, b5] = basis6(x, y);
    [b0, b1, b2, b3, b4, b5, tau, x * tau, y * tau]
}

/// How fast the field changes where the fit is centred (a moving field,
/// [`QuadFit::with_rate`]): `∂f/∂t` and `∂∇f/∂t` at the reference point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FieldRate {
    /// ∂f/∂t, value units per s.
    pub value: f64,
    /// ∂∇f/∂t, value units per length per s.
    pub gradient: Vec2,
}

impl FieldRate {
    /// Velocity of the level line through the reference point along the
    /// gradient `g` (the isocline's normal velocity, `-∂f/∂t ∇f / ‖∇f‖²`),
    /// `None` where `g` vanishes.
    pub fn isocline_velocity(&self, g: Vec2) -> Option<Vec2> {
        let g2 = g.norm_squared();
        let v = g * (-self.value / g2);
        (g2 > 0.0 && v.iter().all(|x| x.is_finite())).then_some(v)
    }
}

/// Least-squares quadratic through `samples` around `centre`, coordinates
/// scaled by `scale`. `None` if the samples do not determine a quadratic
/// (fewer than 6, or all on a degenerate set such as one line or one
/// circle: a relative pivot below 1e-9), or anything is not finite.
pub fn fit_quadratic(samples: &[(Vec2, f64)], centre: Vec2, scale: f64) -> Option<Quadratic> {
    if samples.len() < 6 || !(scale.is_finite() && scale > 0.0) {
        return None;
    }
    let f0 = samples.iter().map(|s| s.1).sum::<f64>() / samples.len() as f64;
    let mut ne = NormalEq::<6>::new();
    for (p, f) in samples {
        let phi = basis6((p.x - centre.x) / scale, (p.y - centre.y) / scale);
        ne.add(&phi, f - f0, 1.0);
    }
    let (q, _, _) = ne.solve(centre, scale, f0)?;
    // The residual exactly (the normal equations' Σf² - cᵀb cancels).
    let ss: f64 = samples.iter().map(|(p, f)| (f - q.eval(*p)).powi(2)).sum();
    Some(Quadratic {
        residual_rms: (ss / samples.len() as f64).sqrt(),
        ..q
    })
}

/// The sliding window of space-time samples and its fit, with the fit's
/// scale chosen per tick by Lepski's method.
///
/// Choice of scale: a short window (few samples near the centre) follows a
/// Hessian that changes along the path but is noisy where the readings are;
/// a long one averages noise but mixes in distant curvature. The fit is
/// computed on a ladder of windows, `window · 2^k` ticks with reach
/// `reach · √(2^k)` (k = 0..levels), and the longest one is kept whose
/// Laplacian agrees with every shorter one's within `LEPSKI_Z` of the
/// shorter one's standard error (Lepski's rule). On smooth terrain (tiny residuals) that is
/// the shortest window; under sensor noise or a rugged field, the longest.
#[derive(Debug, Clone)]
pub struct QuadFit {
    /// One entry per tick, newest last: that tick's samples.
    ticks: VecDeque<Vec<(Vec2, f64)>>,
    window: usize,
    reach: f64,
    levels: usize,
    /// A moving field: fit `∂f/∂t` and `∂∇f/∂t` too (the control step, s).
    rate_dt: Option<f64>,
    /// Forgetting: weight `exp(-age / memory)` (ticks), none when `None`.
    memory_ticks: Option<f64>,
}

/// Agreement threshold of the scale selection, in standard errors. The
/// standard errors take the samples as independent, which they are not
/// (one vehicle's readings along its track are correlated, and so is a
/// rugged field's perturbation), so the usual 2 is too strict: with 2 the
/// rugged run kept short, noisy windows (bias-corrected RMS 2.66 % of r_P
/// on paper-fig5b), with 3 / 5 / 10 it measured 2.39 / 2.17 / 2.15 %, and
/// the smooth paper-fig5a stayed at 0.23-0.24 % throughout.
pub const LEPSKI_Z: f64 = 5.0;

impl QuadFit {
    /// A base window of `window` ticks (≥ 1) and reach `reach` (samples
    /// farther from the reference point are left out), `levels` (≥ 1)
    /// rungs of the ladder.
    pub fn new(window: usize, reach: f64, levels: usize) -> Self {
        let levels = levels.clamp(1, 8);
        let window = window.max(1);
        QuadFit {
            ticks: VecDeque::with_capacity((window << (levels - 1)) + 1),
            window,
            reach,
            levels,
            rate_dt: None,
            memory_ticks: None,
        }
    }

    /// For a field that changes with time (docs/method.md §14): the model
    /// gains the terms `(t - now) (∂f/∂t + (p - c)ᵀ ∂∇f/∂t)`, so that its
    /// value, gradient and Hessian are those of the field *now* (a frozen
    /// model averages a moving field over the window) and
    /// [`QuadFit::fit_with_rate`] also returns the rates. `dt` is the
    /// time between two pushes, s.
    pub fn with_rate(mut self, dt: f64) -> Self {
        self.rate_dt = (dt.is_finite() && dt > 0.0).then_some(dt);
        self
    }

    /// Exponential forgetting: a sample `age` pushes old weighs
    /// `exp(-age / memory_ticks)` (`None` or a non-positive memory: every
    /// sample weighs 1).
    pub fn with_memory(mut self, memory_ticks: Option<f64>) -> Self {
        self.memory_ticks = memory_ticks.filter(|m| m.is_finite() && *m > 0.0);
        self
    }

    fn max_ticks(&self) -> usize {
        self.window << (self.levels - 1)
    }

    /// Adds one tick's samples (positions and finite readings).
    pub fn push(&mut self, samples: impl Iterator<Item = (Vec2, f64)>) {
        let v: Vec<(Vec2, f64)> = samples
            .filter(|(p, f)| f.is_finite() && p.x.is_finite() && p.y.is_finite())
            .collect();
        self.ticks.push_back(v);
        while self.ticks.len() > self.max_ticks() {
            self.ticks.pop_front();
        }
    }

    /// Forgets every sample.
    pub fn clear(&mut self) {
        self.ticks.clear();
    }

    /// Fits the window around `centre` (scale `scale`); `None` when the
    /// samples do not determine a quadratic (no correction is then applied).
    pub fn fit(&mut self, centre: Vec2, scale: f64) -> Option<Quadratic> {
        self.fit_with_rate(centre, scale).map(|(q, _)| q)
    }

    /// [`QuadFit::fit`], and for a fit [`QuadFit::with_rate`] the field's
    /// rate of change at `centre` now.
    pub fn fit_with_rate(
        &mut self,
        centre: Vec2,
        scale: f64,
    ) -> Option<(Quadratic, Option<FieldRate>)> {
        if !(scale.is_finite() && scale > 0.0) {
            return None;
        }
        match self.rate_dt {
            None => self
                .fit_ladder::<6>(centre, scale, |x, y, _| basis6(x, y))
                .map(|(q, _)| (q, None)),
            Some(dt) => {
                // τ in units of the base window, so that the time columns
                // are of the order of the others.
                let t_scale = self.window as f64 * dt;
                let (q, c) = self.fit_ladder::<9>(centre, scale, |x, y, age| {
                    basis9(x, y, -(age as f64) / self.window as f64)
                })?;
                let rate = FieldRate {
                    value: c[6] / t_scale,
                    gradient: Vec2::new(c[7], c[8]) / (scale * t_scale),
                };
                Some((q, Some(rate)))
            }
        }
    }

    /// The ladder of fits and Lepski's choice among them (the type's doc),
    /// with the basis `phi(x, y, age in ticks)`; the chosen fit and its
    /// coefficients.
    fn fit_ladder<const N: usize>(
        &self,
        centre: Vec2,
        scale: f64,
        phi: impl Fn(f64, f64, usize) -> [f64; N],
    ) -> Option<(Quadratic, [f64; N])> {
        let f0 = self.ticks.back()?.first()?.1;
        let mut ne = vec![NormalEq::<N>::new(); self.levels];
        let reach2: Vec<f64> = (0..self.levels)
            .map(|k| self.reach * self.reach * (1u64 << k) as f64)
            .collect();
        // The rungs are nested (window and reach both grow with k), so each
        // sample goes into the first rung that holds it, and rung k is then
        // the sum of rungs 0..=k.
        for (age, t) in self.ticks.iter().rev().enumerate() {
            let k_age = (0..self.levels).find(|&k| age < self.window << k);
            let Some(k_age) = k_age else { continue };
            let w = self.memory_ticks.map_or(1.0, |m| (-(age as f64) / m).exp());
            for (p, f) in t {
                let d = p - centre;
                let d2 = d.norm_squared();
                if let Some(k) = (k_age..self.levels).find(|&k| d2 <= reach2[k]) {
                    ne[k].add(&phi(d.x / scale, d.y / scale, age), f - f0, w);
                }
            }
        }
        for k in 1..self.levels {
            let prev = ne[k - 1];
            ne[k].merge(&prev);
        }
        let mut best: Option<(Quadratic, [f64; N])> = None;
        let mut accepted: Vec<(f64, f64)> = Vec::new();
        for eq in &ne {
            let Some((q, var, c)) = eq.solve(centre, scale, f0) else {
                if best.is_some() {
                    break;
                }
                continue;
            };
            let lap = q.hessian[0][0] + q.hessian[1][1];
            if accepted
                .iter()
                .any(|(l, v)| (lap - l).abs() > LEPSKI_Z * v.sqrt())
            {
                break;
            }
            accepted.push((lap, var));
            best = Some((q, c));
        }
        best
    }
}

/// The bias-corrected field `f̂ = f̃ - ½ Σ α_i (q_i - p)ᵀ H (q_i - p)` on a
/// polygon (see the module doc), as a [`LevelField`] for the tracer.
#[derive(Debug)]
pub struct CorrectedField<'a> {
    pub interp: &'a Wachspress,
    /// Modified vertex values `g_i = f_i - ½ (q_i - c)ᵀ H (q_i - c)`.
    pub g: Vec<f64>,
    pub quad: Quadratic,
}

impl<'a> CorrectedField<'a> {
    /// The corrected field for vertex values `values` and the model `quad`
    /// (whose reference point is c).
    pub fn new(interp: &'a Wachspress, values: &[f64], quad: Quadratic) -> Self {
        let g = interp
            .vertices()
            .iter()
            .zip(values)
            .map(|(q, f)| f - quad.half_quad(q - quad.centre))
            .collect();
        CorrectedField { interp, g, quad }
    }
}

impl LevelField for CorrectedField<'_> {
    fn value_gradient(&self, p: Vec2) -> Option<(f64, Vec2)> {
        let (v, g) = self.interp.value_gradient(&self.g, p)?;
        let d = p - self.quad.centre;
        Some((v + self.quad.half_quad(d), g + self.quad.h_times(d)))
    }
}

/// Predicted distance of the formation centre from the true isocline for a
/// regular polygon of radius r: `κ r²` with `κ = (|λ1| + |λ2|) / (4 ‖∇f‖)`
/// (the `(r²/4)·|Δf|/|∇f|` of docs/method.md §9, with |λ1| + |λ2| instead of
/// |λ1 + λ2| so that a saddle, whose Laplacian may vanish while the field
/// bends, still counts). `None` when the gradient vanishes.
pub fn bias_coefficient(q: &Quadratic) -> Option<f64> {
    let (l1, l2) = q.eigenvalues();
    let g = q.gradient.norm();
    let k = (l1.abs() + l2.abs()) / (4.0 * g);
    (g > 0.0 && k.is_finite()).then_some(k)
}

#[cfg(test)]
mod tests {
    use super::*;
    use fleet_common::geom::v2;

    fn quad_field(p: Vec2) -> f64 {
        3.0 + 0.5 * p.x - 1.5 * p.y + 0.02 * p.x * p.x - 0.03 * p.x * p.y + 0.01 * p.y * p.y
    }

    /// Samples along five parallel tracks, as a formation moving along x leaves.
    fn tracks() -> Vec<(Vec2, f64)> {
        let mut s = Vec::new();
        for k in 0..40 {
            for i in 0..5 {
                let a = 2.0 * std::f64::consts::PI * i as f64 / 5.0;
                let p = v2(
                    1000.0 + 100.0 * a.cos() + 4.0 * k as f64,
                    -500.0 + 100.0 * a.sin(),
                );
                s.push((p, quad_field(p)));
            }
        }
        s
    }

    #[test]
    fn fit_recovers_a_known_quadratic_exactly() {
        let s = tracks();
        let c = v2(1080.0, -510.0);
        let q = fit_quadratic(&s, c, 100.0).expect("well posed");
        let rel = |a: f64, b: f64| (a - b).abs() / b.abs().max(1e-12);
        assert!(rel(q.value, quad_field(c)) < 1e-9, "{}", q.value);
        let gx = 0.5 + 0.04 * c.x - 0.03 * c.y;
        let gy = -1.5 - 0.03 * c.x + 0.02 * c.y;
        assert!(rel(q.gradient.x, gx) < 1e-9 && rel(q.gradient.y, gy) < 1e-9);
        assert!(rel(q.hessian[0][0], 0.04) < 1e-8);
        assert!(rel(q.hessian[0][1], -0.03) < 1e-8);
        assert!(rel(q.hessian[1][1], 0.02) < 1e-8);
        assert!(q.residual_rms < 1e-8, "{}", q.residual_rms);
    }

    #[test]
    fn fit_refuses_degenerate_samples() {
        // Five points on a circle (a formation at rest): six unknowns.
        let s: Vec<(Vec2, f64)> = (0..5)
            .map(|i| {
                let a = i as f64;
                let p = v2(a.cos(), a.sin()) * 100.0;
                (p, quad_field(p))
            })
            .collect();
        assert!(fit_quadratic(&s, v2(0.0, 0.0), 100.0).is_none());
        // Many points on one line.
        let line: Vec<(Vec2, f64)> = (0..50)
            .map(|k| {
                let p = v2(k as f64, 2.0 * k as f64);
                (p, quad_field(p))
            })
            .collect();
        assert!(fit_quadratic(&line, v2(0.0, 0.0), 100.0).is_none());
        // Non-finite values never reach the solver's output.
        let mut bad = tracks();
        bad[3].1 = f64::NAN;
        assert!(fit_quadratic(&bad, v2(1000.0, -500.0), 100.0).is_none());
        assert!(solve_spd(&[[0.0, 0.0], [0.0, 0.0]], &[1.0, 1.0], 1e-9).is_none());
    }

    #[test]
    fn window_keeps_only_recent_ticks_and_nearby_samples() {
        let mut w = QuadFit::new(3, 50.0, 1);
        for k in 0..10 {
            w.push((0..3).map(|i| (v2(k as f64, i as f64), 1.0)));
        }
        assert_eq!(w.ticks.len(), 3);
        w.push([(v2(0.0, 0.0), f64::NAN)].into_iter());
        assert_eq!(w.ticks.back().unwrap().len(), 0);
        assert!(w.fit(v2(0.0, 0.0), 10.0).is_none());
    }

    #[test]
    fn corrected_field_reproduces_a_quadratic_inside_the_polygon() {
        let verts: Vec<Vec2> = (0..5)
            .map(|i| {
                let a = 2.0 * std::f64::consts::PI * i as f64 / 5.0 + 0.3;
                v2(200.0 + 100.0 * a.cos(), 50.0 + 90.0 * a.sin())
            })
            .collect();
        let w = Wachspress::new(&verts, 1e-6, 1e-3).unwrap();
        let vals: Vec<f64> = verts.iter().map(|&p| quad_field(p)).collect();
        let q = fit_quadratic(&tracks(), v2(190.0, 40.0), 100.0).unwrap();
        let q = Quadratic {
            centre: v2(190.0, 40.0),
            ..q
        };
        let cf = CorrectedField::new(&w, &vals, q);
        for p in [v2(200.0, 50.0), v2(230.0, 20.0), v2(160.0, 80.0)] {
            let (f, g) = cf.value_gradient(p).unwrap();
            let raw = w.value(&vals, p).unwrap();
            assert!((f - quad_field(p)).abs() < 1e-8, "{f} vs {}", quad_field(p));
            assert!(
                (raw - quad_field(p)).abs() > 1.0,
                "the raw interpolant is biased"
            );
            let gx = 0.5 + 0.04 * p.x - 0.03 * p.y;
            let gy = -1.5 - 0.03 * p.x + 0.02 * p.y;
            assert!((g.x - gx).abs() < 1e-8 && (g.y - gy).abs() < 1e-8);
        }
        // The regular-polygon special case of docs/method.md §9: bias (r²/4)Δf.
        let reg: Vec<Vec2> = (0..5)
            .map(|i| {
                let a = 2.0 * std::f64::consts::PI * i as f64 / 5.0;
                v2(100.0 * a.cos(), 100.0 * a.sin())
            })
            .collect();
        let w = Wachspress::new(&reg, 1e-6, 1e-3).unwrap();
        let vals: Vec<f64> = reg.iter().map(|&p| quad_field(p)).collect();
        let bias = w.value(&vals, v2(0.0, 0.0)).unwrap() - quad_field(v2(0.0, 0.0));
        assert!(
            (bias - 100.0f64.powi(2) / 4.0 * 0.06).abs() < 1e-9,
            "{bias}"
        );
    }

    /// Samples of `field(p, t)` along five parallel tracks (a formation of
    /// radius 100 moving along x at 400 units/s), one tick of `dt` apart,
    /// pushed into `w`; returns the time of the last tick.
    fn push_moving(
        w: &mut QuadFit,
        ticks: usize,
        dt: f64,
        field: impl Fn(Vec2, f64) -> f64,
    ) -> f64 {
        let mut t = 0.0;
        for k in 0..ticks {
            t = k as f64 * dt;
            let c = v2(1000.0 + 400.0 * t, -500.0);
            w.push((0..5).map(|i| {
                let a = 2.0 * std::f64::consts::PI * i as f64 / 5.0 + 0.1 * k as f64;
                let p = c + v2(a.cos(), a.sin()) * 100.0;
                (p, field(p, t))
            }));
        }
        t
    }

    #[test]
    fn rate_terms_recover_a_field_changing_linearly_in_time() {
        // f(p, t) = q(p) + t (α + βᵀ(p - c₀)): exactly the model.
        let (alpha, beta) = (-40.0, v2(0.02, -0.05));
        let c0 = v2(1100.0, -480.0);
        let field = |p: Vec2, t: f64| quad_field(p) + t * (alpha + beta.dot(&(p - c0)));
        let dt = 0.01;
        let mut w = QuadFit::new(50, 300.0, 1).with_rate(dt);
        let t = push_moving(&mut w, 50, dt, field);
        let c = v2(1000.0 + 400.0 * t, -500.0);
        let (q, r) = w.fit_with_rate(c, 100.0).expect("well posed");
        let r = r.expect("a rate fit");
        assert!(
            (q.value - field(c, t)).abs() < 1e-6,
            "{} vs {}",
            q.value,
            field(c, t)
        );
        assert!(
            (r.value - (alpha + beta.dot(&(c - c0)))).abs() < 1e-6,
            "{r:?}"
        );
        assert!((r.gradient - beta).norm() < 1e-7, "{r:?}");
        assert!((q.hessian[0][0] - 0.04).abs() < 1e-9 && (q.hessian[1][1] - 0.02).abs() < 1e-9);
        // The frozen model on the same samples is off by the field's change
        // over the window, and gives no rate.
        let mut frozen = QuadFit::new(50, 300.0, 1);
        push_moving(&mut frozen, 50, dt, field);
        let (qf, none) = frozen.fit_with_rate(c, 100.0).unwrap();
        assert!(none.is_none());
        assert!(
            (qf.value - field(c, t)).abs() > 1.0,
            "{}",
            qf.value - field(c, t)
        );
    }

    #[test]
    fn a_translating_field_gives_the_isocline_velocity() {
        // A quadratic bowl moving at u: the level line through c moves
        // along ∇f at u·n(∇f) (its normal speed is -∂f/∂t / ‖∇f‖).
        let u = v2(30.0, -20.0);
        let bowl = |p: Vec2| 0.002 * (p.x * p.x + 2.0 * p.y * p.y) + 0.5 * p.x;
        let field = |p: Vec2, t: f64| bowl(p - u * t);
        let dt = 0.01;
        let mut w = QuadFit::new(50, 300.0, 1).with_rate(dt);
        let t = push_moving(&mut w, 50, dt, field);
        let c = v2(1000.0 + 400.0 * t, -500.0);
        let (q, r) = w.fit_with_rate(c, 100.0).unwrap();
        let v = r.unwrap().isocline_velocity(q.gradient).unwrap();
        let g = q.gradient / q.gradient.norm();
        let truth = g * u.dot(&g);
        assert!((v - truth).norm() < 0.01 * u.norm(), "{v:?} vs {truth:?}");
        // A vanishing gradient gives none.
        let flat = FieldRate {
            value: 1.0,
            gradient: Vec2::zeros(),
        };
        assert!(flat.isocline_velocity(Vec2::zeros()).is_none());
    }

    #[test]
    fn forgetting_leaves_an_exact_model_exact_and_favours_recent_samples() {
        let dt = 0.01;
        // An exact quadratic: any weights recover it.
        let mut w = QuadFit::new(50, 300.0, 1).with_memory(Some(10.0));
        let t = push_moving(&mut w, 50, dt, |p, _| quad_field(p));
        let c = v2(1000.0 + 400.0 * t, -500.0);
        let q = w.fit(c, 100.0).unwrap();
        assert!((q.value - quad_field(c)).abs() < 1e-6);
        // A field that stepped by 10 halfway through the window: the
        // forgetting fit is nearer the new value than the plain one.
        let step = |p: Vec2, t: f64| quad_field(p) + if t > 0.25 { 10.0 } else { 0.0 };
        let mut plain = QuadFit::new(50, 300.0, 1);
        let mut forget = QuadFit::new(50, 300.0, 1).with_memory(Some(5.0));
        push_moving(&mut plain, 50, dt, step);
        push_moving(&mut forget, 50, dt, step);
        let now = step(c, t);
        let e_plain = (plain.fit(c, 100.0).unwrap().value - now).abs();
        let e_forget = (forget.fit(c, 100.0).unwrap().value - now).abs();
        assert!(e_forget < 0.5 * e_plain, "{e_forget} vs {e_plain}");
        // No memory is no weighting.
        assert!(QuadFit::new(3, 1.0, 1)
            .with_memory(Some(0.0))
            .memory_ticks
            .is_none());
    }
}
