//! Cyclic pursuit (the paper's eqs 9-11): vehicle i pursues vehicle i+1,
//! `v_i = k_v r_i`, `ω_i = k_ω α_i`, with `r_i` the distance to i+1 and
//! `α_i` the bearing of i+1 relative to i's heading, wrapped to (-π, π].
//!
//! At the critical ratio `k_v/k_ω = π/(2N sin(π/N))` the regular N-gon is
//! an equilibrium that neither grows nor shrinks, so its size is set by the
//! start and, from random starts, often shrinks to a point. Our robust
//! start (documented in the README): the coordinator sends a gain factor
//! `s` that multiplies k_v, `s = clamp(1 + g (r_P - ρ̄)/r_P, s_min, s_max)`,
//! ρ̄ the mean distance of the vehicles from their centroid. Above the
//! critical ratio the polygon spirals out, below it spirals in, so this
//! regulates the size to r_P while pursuit fixes the shape.

use fleet_common::geom::wrap_angle;
use fleet_common::Vec2;

/// `(v, ω)` for the pursuer at `pos` with heading `theta` chasing `target`.
pub fn pursuit_command(
    pos: Vec2,
    theta: f64,
    target: Vec2,
    k_v: f64,
    k_omega: f64,
    gain_scale: f64,
) -> (f64, f64) {
    let d = target - pos;
    let r = d.norm();
    if r == 0.0 || !r.is_finite() {
        return (0.0, 0.0);
    }
    let alpha = wrap_angle(d.y.atan2(d.x) - theta);
    (k_v * gain_scale * r, k_omega * alpha)
}

#[cfg(test)]
mod tests {
    use super::*;
    use fleet_common::geom::v2;
    use std::f64::consts::PI;

    /// On the regular N-gon of radius ρ moving on its circle, the rule
    /// gives exactly the circular motion: v = ωρ with ω = k_ω π/N.
    #[test]
    fn regular_polygon_is_an_equilibrium() {
        for n in 3..9usize {
            let rho = 100.0;
            let ratio = PI / (2.0 * n as f64 * (PI / n as f64).sin());
            let k_omega = 1.0;
            let q0 = v2(rho, 0.0);
            let a1 = 2.0 * PI / n as f64;
            let q1 = v2(rho * a1.cos(), rho * a1.sin());
            // CCW motion: heading is tangent, +π/2 from the radius.
            let (v, w) = pursuit_command(q0, PI / 2.0, q1, ratio * k_omega, k_omega, 1.0);
            assert!((w - PI / n as f64).abs() < 1e-12);
            assert!((v - w * rho).abs() < 1e-9, "n={n}: v={v} ω={w}");
        }
    }
}
