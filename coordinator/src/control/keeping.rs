//! Phase 2 of the coordinator's tick: the strategy's velocity of the
//! virtual centre, the guards on it (the gradient-kf estimate, the adaptive
//! radius, the ends of an open isocline, the wait of eq 30, the moving
//! field's feed-forward), then every leader by eq 15 with the speed of
//! eq 29.

use super::{
    blocked_at_an_end, isocline_feed_forward, orientation_now, Coordinator, Report, Status,
};
use crate::formation::formation_error;
use crate::interp::{PolygonError, Wachspress};
use crate::isocline::{closest_point, reconstruct, trace_field, trace_near, TraceParams};
use crate::kf::{KfGains, KfTracker};
use crate::quadfit::{CorrectedField, FieldRate, Quadratic};
use crate::strategy::{StrategyState, TrackInput};
use crate::water::{WaterFit, BEND_POWER};
use fleet_common::control::Setpoint;
use fleet_common::geom::{unit, Vec2};
use fleet_common::scenario::{ControlForm, Scenario};

impl Coordinator {
    /// Phase 2: strategy velocity of the virtual centre, then every leader
    /// by eq 15 with the speed of eq 29 (plus the feed-forward).
    pub(super) fn keeping(
        &mut self,
        ordered: &[Report],
        c: Vec2,
        all: &[Report],
        status: &mut Status,
    ) -> Vec<(usize, Setpoint)> {
        let pts: Vec<Vec2> = ordered.iter().map(|r| r.pos).collect();
        let (model, rate) = self.local_model(c);
        let (mut v_c, orient) = self.track(ordered, &pts, c, model, status);
        self.untangle(ordered, status);
        if let Some(v) = self.kf_velocity(c, orient, status) {
            v_c = v;
        }
        let (r_dot, squeeze) = self.step_radius(model.as_ref(), ordered, (&pts, c), status);
        let r_p = self.radius;
        // A polygon the water holds in senses a shorter stretch of the
        // curve and turns on a smaller circle: it goes along the curve
        // slower in proportion (the climb to it is already in proportion to
        // the distance).
        if status.isocline_found {
            v_c *= squeeze;
        }
        if self.water.is_some() && status.polygon_error.is_some() && self.backing > 0.0 {
            // Turned round while squeezed against the coast, the polygon
            // cannot be interpolated: the fleet backs out the way it came,
            // for up to one radius, until it has room again.
            v_c = self.intent;
            self.backing -= v_c.norm() * self.sc.dt;
        }
        let v_c = self.guard_at_ends(ordered, c, orient, r_p, v_c, status.isocline_found);
        let v_c = self.centre_velocity(ordered, all, v_c, model.as_ref(), rate.as_ref());
        self.last_vc = v_c;
        self.centre_d += v_c * self.sc.dt;
        self.leader_setpoints(ordered, &pts, c, r_p, r_dot, v_c)
    }

    /// A polygon whose vertices are out of their cyclic order (a vehicle
    /// held back by the coast while the others moved past it) cannot be
    /// interpolated, and the formation's terms, which keep each vehicle's
    /// place in the order, never mend it: the fleet would stand still.
    /// The order is taken again from the vehicles' angles about their
    /// centroid, and the shape keeping goes on from there.
    fn untangle(&mut self, ordered: &[Report], status: &Status) {
        if matches!(
            status.polygon_error,
            Some(PolygonError::Clockwise | PolygonError::NonConvex { .. })
        ) {
            let before = self.order.clone();
            self.set_order_from(ordered);
            if self.order != before {
                tracing::debug!(order = ?self.order, "the polygon's order was tangled: re-sorted");
            }
        }
    }

    /// The local quadratic model of the field about the centroid `c` and,
    /// for a moving field, its rate (bias correction, adaptive radius,
    /// isocline feed-forward); `(None, None)` without a fit or before the
    /// window holds enough readings.
    fn local_model(&mut self, c: Vec2) -> (Option<Quadratic>, Option<FieldRate>) {
        let radius = self.sc.formation.radius;
        self.fit
            .as_mut()
            .and_then(|fit| fit.fit_with_rate(c, radius))
            .map_or((None, None), |(q, r)| (Some(q), r))
    }

    /// Tracking: the strategy's velocity of the virtual centre from the
    /// Wachspress interpolant of the polygon's readings, and this tick's
    /// direction of travel (±1). Zero velocity when the polygon cannot be
    /// interpolated (the reason goes into `status`) or a vertex has no
    /// reading yet.
    fn track(
        &mut self,
        ordered: &[Report],
        pts: &[Vec2],
        c: Vec2,
        model: Option<Quadratic>,
        status: &mut Status,
    ) -> (Vec2, f64) {
        let sc = &self.sc;
        let values: Option<Vec<f64>> = ordered.iter().map(|r| self.values[r.id]).collect();
        let mut v_c = Vec2::zeros();
        let mut orient = match sc.tracking.control {
            ControlForm::Paper => 1.0,
            ControlForm::UnitFree => self.orientation.unwrap_or(1.0),
        };
        match (Wachspress::new(pts, sc.tracking.edge_eps, 1e-3), values) {
            (Ok(w), Some(vals)) => {
                status.field_at_centre = w.value(&vals, c);
                orient = orientation_now(
                    sc,
                    self.level,
                    &mut self.orientation,
                    self.resume_heading,
                    w.value_gradient(&vals, c),
                );
                let corrected = corrected_field(sc, &w, pts, &vals, model);
                v_c = self.follow_isocline(&w, &vals, corrected.as_ref(), c, orient, status);
            }
            (Err(e), _) => status.polygon_error = Some(e),
            (Ok(_), None) => {}
        }
        (v_c, orient)
    }

    /// Reconstructs the isocline γ inside the polygon (of the interpolant
    /// `w` of the readings `vals`, or of the bias-corrected field
    /// `corrected` when there is one), records it in `status` and returns
    /// the strategy's velocity of the virtual centre along it.
    fn follow_isocline(
        &mut self,
        w: &Wachspress,
        vals: &[f64],
        corrected: Option<&CorrectedField>,
        c: Vec2,
        orient: f64,
        status: &mut Status,
    ) -> Vec2 {
        let sc = &self.sc;
        let squeezed = self.water.as_ref().is_some_and(WaterFit::squeezing);
        let params = TraceParams {
            level: self.level,
            step: sc.tracking.trace_step,
            newton_iters: sc.tracking.trace_newton_iters,
            max_steps: sc.tracking.trace_max_steps,
            safety_margin: sc.tracking.safety_margin,
        };
        let reach = sc.tracking.trace_reach;
        // The last tick's closest point, while it is in the polygon, else
        // the centre: near the level, so the projection is one step.
        let seed = self.trace_seed.filter(|q| w.contains(*q)).unwrap_or(c);
        let (iso, track_vals) = match corrected {
            Some(cf) => {
                status.correction = status
                    .field_at_centre
                    .and_then(|f| w.value(&cf.g, c).map(|g| f - g));
                let iso = match reach > 0.0 {
                    true => trace_near(cf, w, seed, &params, reach),
                    false => trace_field(cf, w, &params),
                };
                (iso, cf.g.as_slice())
            }
            None => match reach > 0.0 {
                true => (trace_near(&(w, vals), w, seed, &params, reach), vals),
                false => (reconstruct(w, vals, &params), vals),
            },
        };
        if let Some(iso) = &iso {
            status.isocline_found = true;
            status.pieces = iso.pieces;
        }
        if reach > 0.0 {
            self.trace_seed = iso
                .as_ref()
                .and_then(|i| closest_point(&i.points, c))
                .map(|q| q.0);
        }
        let inp = TrackInput {
            centroid: c,
            desired_centre: self.centre_d,
            interp: w,
            values: track_vals,
            curve: iso.as_ref().map(|i| i.points.as_slice()),
            level: self.level,
            dt: sc.dt,
            orientation: orient,
            bend_power: if squeezed { BEND_POWER } else { 0.0 },
            bend_length: sc.formation.radius,
        };
        let v_c = self.strategy.velocity(&sc.tracking, &inp);
        if let Some(iso) = iso {
            status.curve = iso.points;
        }
        v_c
    }

    /// gradient-kf: the velocity of the centre from the filter's estimate,
    /// which replaces the interpolant (the interpolant is only fallen back
    /// on before the estimate exists); `None` then. Records the estimated
    /// distance to the level, the estimated field value and the estimated
    /// level line in `status`.
    fn kf_velocity(&self, c: Vec2, orient: f64, status: &mut Status) -> Option<Vec2> {
        let est = self.kf.as_ref().and_then(|kf| kf.estimate())?;
        let sc = &self.sc;
        let gains = KfGains {
            speed: sc.tracking.kf_speed,
            normal_gain: sc.tracking.kf_normal_gain,
            normal_speed_max: sc.tracking.kf_normal_speed_max,
            radius: self.radius,
            orientation: orient,
        };
        let (v, e) = KfTracker::velocity(&est, self.level, &gains, sc.dt)?;
        status.correction = Some(e);
        status.field_at_centre = Some(est.value);
        status.isocline_found = e.abs() <= self.radius;
        status.pieces = usize::from(status.isocline_found);
        // The estimated level line through the centre's projection
        // on it (for plots): a straight piece across the polygon.
        let n = est.gradient / est.gradient.norm();
        let t = Vec2::new(n.y, -n.x) * orient;
        let foot = c + n * e;
        status.curve = if status.isocline_found {
            (-10..=10)
                .map(|k| foot + t * (0.08 * self.radius * k as f64))
                .collect()
        } else {
            Vec::new()
        };
        Some(v)
    }

    /// The formation's radius this tick: the adaptive radius stepped
    /// (rate-limited) from the local model, or the nominal r_P; then capped
    /// by the water where the coast or the grid's edge holds a vehicle back
    /// (crate::water; `c` the centroid of `pts`). Returns its rate ṙ
    /// (units/s, 0 for a fixed radius), which is fed forward to every
    /// leader along its radial direction, and the share of the wanted
    /// radius the water leaves (1 when it leaves all of it). The status
    /// reports the new radius and the formation error against it.
    fn step_radius(
        &mut self,
        model: Option<&Quadratic>,
        ordered: &[Report],
        (pts, c): (&[Vec2], Vec2),
        status: &mut Status,
    ) -> (f64, f64) {
        let (wanted, mut r_dot) = match &mut self.radius_ctl {
            Some(rc) => (rc.step(model, self.sc.dt), rc.rate_now()),
            None => (self.sc.formation.radius, 0.0),
        };
        self.radius = wanted;
        if let Some(w) = &mut self.water {
            let (cap, rate) = w.step(ordered, &self.leaders, c, wanted);
            if cap < wanted || rate > 0.0 {
                self.radius = cap;
                r_dot = rate;
            }
        }
        if self.radius_ctl.is_some() || self.water.is_some() {
            status.radius = self.radius;
            // Reported against the radius reported with it.
            status.error = formation_error(pts, self.radius);
        }
        (r_dot, (self.radius / wanted).min(1.0))
    }

    /// The centre's velocity `v_c` made safe: zero if not finite, and zero
    /// when the fleet, following the isocline, is blocked at an end of it
    /// (it then turns round, see [`Self::turn_round`]). Remembers whether
    /// the isocline was ever `found` and the last non-zero velocity (the
    /// fleet's intent).
    fn guard_at_ends(
        &mut self,
        ordered: &[Report],
        c: Vec2,
        orient: f64,
        r_p: f64,
        mut v_c: Vec2,
        found: bool,
    ) -> Vec2 {
        if !v_c.iter().all(|x| x.is_finite()) {
            v_c = Vec2::zeros();
        }
        self.tracked |= found;
        if v_c.norm() > 0.0 {
            self.intent = v_c;
        }
        if blocked_at_an_end(&mut self.ends, &self.sc, r_p, c, self.intent, self.tracked) {
            self.turn_round(ordered, c, orient);
            v_c = Vec2::zeros();
        }
        v_c
    }

    /// Reverses the direction of travel, in place: the virtual centre
    /// stops at the centroid `c` and every leader point at its vehicle
    /// (they ran ahead, onto land, while the guard held the vehicles); the
    /// formation's own terms then restore the polygon about the centre as
    /// it sets off the other way (a polygon too large for the water there
    /// shrinks, crate::water).
    fn turn_round(&mut self, ordered: &[Report], c: Vec2, orient: f64) {
        tracing::info!(
            centre_x = c.x,
            centre_y = c.y,
            turns = self.ends.turns(),
            "the fleet is blocked at an end of the isocline: turning round"
        );
        self.orientation = Some(-orient);
        self.strategy = StrategyState::default();
        self.centre_d = c;
        for r in ordered {
            self.leaders[r.id] = Some(r.pos);
        }
        if let Some(w) = &mut self.water {
            w.forget();
        }
        self.intent = -self.intent;
        self.backing = self.sc.formation.radius;
    }

    /// Eq 30: the centre's velocity `v_c` slowed down while the formation
    /// is out of shape, `v_c · exp(-centre_wait · Σ ‖leader_i - q_i‖)`
    /// (a joiner's distance to its slot counts too: the formation waits
    /// for it); then, for a moving field, plus the isocline's own velocity
    /// (docs/method.md §14), which the wait, being for the formation's
    /// shape, must not hold back.
    fn centre_velocity(
        &self,
        ordered: &[Report],
        all: &[Report],
        mut v_c: Vec2,
        model: Option<&Quadratic>,
        rate: Option<&FieldRate>,
    ) -> Vec2 {
        let sc = &self.sc;
        let mut lag: f64 = ordered
            .iter()
            .map(|r| (self.leaders[r.id].unwrap_or(r.pos) - r.pos).norm())
            .sum();
        if !self.joining.is_empty() {
            let slot = self.slot(all);
            for r in all.iter().filter(|r| self.joining.contains(&r.id)) {
                lag += (slot - r.pos).norm();
            }
        }
        v_c *= (-sc.formation.centre_wait * lag).exp();
        if sc.tracking.isocline_feed_forward {
            v_c += isocline_feed_forward(model, rate, sc.tracking.isocline_speed_max);
        }
        v_c
    }

    /// Eq 15 with the speed of eq 29: every leader point moves by the
    /// radial (towards radius `r_p`, plus its rate `r_dot`), side-balancing
    /// and centring terms (each through the saturation η), at a speed that
    /// waits for its vehicle, `leader_speed · exp(-leader_wait ·
    /// ‖leader - q‖)`, plus the centre's velocity `v_c` as feed-forward.
    /// Returns each vehicle's leader setpoint.
    fn leader_setpoints(
        &mut self,
        ordered: &[Report],
        pts: &[Vec2],
        c: Vec2,
        r_p: f64,
        r_dot: f64,
        v_c: Vec2,
    ) -> Vec<(usize, Setpoint)> {
        let f = &self.sc.formation;
        let dt = self.sc.dt;
        let n = ordered.len();
        let eta = |u: f64| {
            if f.eta_saturation > 0.0 {
                f.eta_saturation * (u / f.eta_saturation).tanh()
            } else {
                u
            }
        };
        let to_centre = self.centre_d - c;
        let centre_term = unit(to_centre, 1e-12)
            .map(|u| u * (f.beta_centre * eta(to_centre.norm())))
            .unwrap_or_else(Vec2::zeros);
        let side = |a: usize, b: usize| (pts[a % n] - pts[b % n]).norm();
        // Fitting the water, a leader stays within the distance at which
        // its vehicle's tracking law saturates (v_max / k_v): farther, it
        // asks for nothing more.
        let leash = self
            .water
            .is_some()
            .then(|| self.sc.vehicle.v_max / self.sc.vehicle.k_v);
        let mut out = Vec::with_capacity(n);
        for k in 0..n {
            let id = ordered[k].id;
            let q = pts[k];
            let x = q - c;
            let radial = unit(x, 1e-9)
                .map(|u| u * (f.beta_radial * eta(r_p - x.norm()) + r_dot))
                .unwrap_or_else(Vec2::zeros);
            let z_i = side(k, k + 1);
            let z_prev = side(k + n - 1, k);
            let tangential = unit(pts[(k + 1) % n] - pts[(k + n - 1) % n], 1e-9)
                .map(|u| u * (f.beta_side * eta(z_i - z_prev)))
                .unwrap_or_else(Vec2::zeros);
            let leader = self.leaders[id].unwrap_or(q);
            let s_dot = f.leader_speed * (-f.leader_wait * (leader - q).norm()).exp();
            let mut vel = (radial + tangential + centre_term) * s_dot;
            if f.feed_forward {
                vel += v_c;
            }
            let mut next = leader + vel * dt;
            if let Some(reach) = leash {
                // Anti-windup: a vehicle the coast holds back would let its
                // leader's radial term run it off without bound.
                let d = next - q;
                if d.norm() > reach {
                    next = q + d * (reach / d.norm());
                }
            }
            self.leaders[id] = Some(next);
            out.push((
                id,
                Setpoint::Leader {
                    point: next,
                    velocity: vel,
                },
            ));
        }
        out
    }
}

/// Bias correction: the field `f̂ = f̃ - bias` to trace instead of the
/// interpolant `w` of `vals` (its vertex values first smoothed towards the
/// model, `(1 - s) f_i + s q(p_i)`); the strategies, which evaluate the
/// interpolant at the centroid, get its modified values g_i (quadfit
/// docs). `None` without bias correction or before the model exists.
fn corrected_field<'a>(
    sc: &Scenario,
    w: &'a Wachspress,
    pts: &[Vec2],
    vals: &[f64],
    model: Option<Quadratic>,
) -> Option<CorrectedField<'a>> {
    match (sc.tracking.bias_correction, model) {
        (true, Some(q)) => {
            let s = sc.tracking.fit_smoothing;
            let smoothed: Vec<f64> = pts
                .iter()
                .zip(vals)
                .map(|(p, f)| (1.0 - s) * f + s * q.eval(*p))
                .collect();
            Some(CorrectedField::new(w, &smoothed, q))
        }
        _ => None,
    }
}
