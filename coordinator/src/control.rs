//! The coordinator's tick: membership, the phase switch, cyclic pursuit
//! setpoints (phase 1), virtual-leader formation keeping (phase 2, eqs
//! 12-30, in `control/keeping.rs`) and the tracking strategy. Pure: `(state,
//! reports, dt) -> (setpoints, status)`.

use crate::adaptive::RadiusControl;
use crate::ends::EndWatch;
use crate::formation::{ccw_angle, ccw_order, formation_error, FormationError};
use crate::interp::PolygonError;
use crate::kf::Kf;
use crate::mission::{Mission, Progress};
use crate::quadfit::{FieldRate, QuadFit, Quadratic};
use crate::strategy::{orientation, StrategyState};
use crate::water::{WaterFit, WaterParams};
use fleet_common::control::{Phase, Setpoint};
use fleet_common::geom::{centroid, unit, Vec2};
use fleet_common::scenario::{ControlForm, Forming, Pattern, Scenario, Strategy, MAX_VEHICLES};

mod keeping;
mod survey;

/// What one vehicle reported this tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Report {
    pub id: usize,
    pub pos: Vec2,
    pub theta: f64,
    /// None on dropout or where the world has no reading.
    pub measurement: Option<f64>,
}

/// What the coordinator knows after a tick; published as `Status`.
#[derive(Debug, Clone, PartialEq)]
pub struct Status {
    pub tick: u64,
    pub phase: Phase,
    /// Vehicle centroid q̄.
    pub centroid: Vec2,
    /// Virtual centre q̄_d.
    pub desired_centre: Vec2,
    /// Active vehicles in cyclic (counter-clockwise) order.
    pub active: Vec<usize>,
    /// The reconstructed isocline γ (empty when none).
    pub curve: Vec<Vec2>,
    pub isocline_found: bool,
    /// Curve pieces found (> 1: the formation is too large for the field).
    pub pieces: usize,
    pub error: FormationError,
    /// f̃(q̄), the interpolated field at the centroid.
    pub field_at_centre: Option<f64>,
    /// Why the polygon could not be interpolated, if it could not.
    pub polygon_error: Option<PolygonError>,
    /// Vehicles flying to their slot before they join the polygon.
    pub joining: Vec<usize>,
    /// The commanded formation radius (the nominal r_P unless the radius
    /// is adaptive); `error` is measured against it.
    pub radius: f64,
    /// Interpolation bias subtracted at the centroid (bias correction), or
    /// the filter's estimated distance to the level (`gradient-kf`).
    pub correction: Option<f64>,
    /// The level tracked this tick (a survey moves it along its ladder).
    pub level: f64,
    /// Where a survey stands; `None` without one.
    pub survey: Option<Progress>,
}

/// Coordinator state.
#[derive(Debug, Clone)]
pub struct Coordinator {
    sc: Scenario,
    phase: Phase,
    /// Active vehicle ids in cyclic CCW order.
    order: Vec<usize>,
    shape_ok_ticks: u64,
    forming_ticks: u64,
    centre_d: Vec2,
    leaders: Vec<Option<Vec2>>,
    values: Vec<Option<f64>>,
    strategy: StrategyState,
    /// Phase to return to when a Holding fleet has three vehicles again.
    resume: Phase,
    /// Phase-1 virtual points (virtual-pursuit forming), by vehicle id.
    pursuit_points: Vec<Option<Vec2>>,
    /// Vehicles that (re)appeared far from the formation: they fly to the
    /// slot in the largest angular gap and join the polygon on arrival.
    joining: Vec<usize>,
    /// Velocity of the virtual centre last tick.
    last_vc: Vec2,
    /// Commanded formation radius.
    radius: f64,
    /// Adaptive radius controller, if `formation.adaptive_radius` is set.
    radius_ctl: Option<RadiusControl>,
    /// The radius cap that fits narrow water (`formation.fit_water`).
    water: Option<WaterFit>,
    /// Window of readings for the quadratic fit (bias correction, adaptive
    /// radius); `None` when neither is on.
    fit: Option<QuadFit>,
    /// The cooperative Kalman filter of `gradient-kf`.
    kf: Option<Kf>,
    /// Unit-free direction of travel (`strategy::orientation`), fixed once
    /// known; the paper's form always uses +1.
    orientation: Option<f64>,
    /// Mean heading of the vehicles when a restarted coordinator took over:
    /// its orientation is the one that keeps the fleet going that way.
    resume_heading: Option<Vec2>,
    /// Whether the fleet is blocked at an end of an open isocline.
    ends: EndWatch,
    /// Whether the isocline was ever found in phase 2 (the fleet follows
    /// it from then on), and the strategy's last non-zero velocity of the
    /// centre: what the fleet means to do while a squeezed polygon gives
    /// the strategy nothing to work on.
    tracked: bool,
    intent: Vec2,
    /// After a turn round: how far (units) the fleet may still back out
    /// along its reversed intent while its polygon cannot be interpolated.
    backing: f64,
    /// With `tracking.trace_reach`: the closest point of the last tick's
    /// curve to the centre, where this tick's trace starts.
    trace_seed: Option<Vec2>,
    /// The level tracked now: the scenario's, or the survey's current rung.
    level: f64,
    /// The survey, if the scenario has one (a lawnmower's lanes are planned
    /// at its first tick, from where the vehicles are).
    mission: Option<Mission>,
}

/// A newcomer farther than this (× r_P) from the centroid first flies to
/// its slot instead of joining the polygon at once.
const JOIN_DISTANCE: f64 = 1.5;
/// A joining vehicle enters the polygon within this (× r_P) of its slot.
const JOIN_ARRIVAL: f64 = 0.2;

impl Coordinator {
    pub fn new(sc: &Scenario) -> Self {
        Coordinator {
            sc: sc.clone(),
            phase: Phase::Forming,
            order: Vec::new(),
            shape_ok_ticks: 0,
            forming_ticks: 0,
            centre_d: Vec2::zeros(),
            leaders: vec![None; MAX_VEHICLES],
            values: vec![None; MAX_VEHICLES],
            strategy: StrategyState::default(),
            resume: Phase::Forming,
            pursuit_points: vec![None; MAX_VEHICLES],
            joining: Vec::new(),
            last_vc: Vec2::zeros(),
            radius: Self::initial_radius(sc),
            radius_ctl: sc.formation.adaptive_radius.map(|[lo, hi]| {
                let r = sc.formation.radius;
                RadiusControl::new(
                    lo,
                    hi,
                    sc.formation.adaptive_rate * r,
                    sc.formation.adaptive_error * r,
                    r,
                    sc.formation.adaptive_noise,
                )
            }),
            water: sc.fits_water().then(|| {
                let r = sc.formation.radius;
                WaterFit::new(
                    WaterParams {
                        nominal: r,
                        min: (sc.formation.water_min_radius * r)
                            .max(2.0 * sc.tracking.safety_margin)
                            .min(r),
                        v_max: sc.vehicle.v_max,
                        k_v: sc.vehicle.k_v,
                        dt: sc.dt,
                    },
                    MAX_VEHICLES,
                )
            }),
            fit: (sc.tracking.bias_correction
                || sc.formation.adaptive_radius.is_some()
                || sc.tracking.field_rate)
                .then(|| {
                    let t = &sc.tracking;
                    let window = (t.fit_window / sc.dt).round().max(1.0) as usize;
                    let fit = QuadFit::new(window, t.fit_reach * sc.formation.radius, t.fit_levels)
                        .with_memory((t.fit_memory > 0.0).then(|| t.fit_memory / sc.dt));
                    if t.field_rate {
                        fit.with_rate(sc.dt)
                    } else {
                        fit
                    }
                }),
            kf: (sc.tracking.strategy == Strategy::GradientKf)
                .then(|| Kf::new(sc.formation.radius)),
            orientation: None,
            resume_heading: None,
            ends: EndWatch::default(),
            tracked: false,
            intent: Vec2::zeros(),
            backing: 0.0,
            trace_seed: None,
            level: sc.level,
            mission: match sc.survey.as_ref().map(|s| s.pattern) {
                Some(Pattern::Isoclines) => Mission::of(sc, &[]).unwrap_or_else(|e| {
                    tracing::error!("survey: {e}; tracking the scenario's level only");
                    None
                }),
                _ => None,
            },
        }
    }

    /// The nominal radius, clamped to the adaptive bounds if any.
    fn initial_radius(sc: &Scenario) -> f64 {
        match sc.formation.adaptive_radius {
            Some([lo, hi]) => sc.formation.radius.clamp(lo, hi),
            None => sc.formation.radius,
        }
    }

    /// The commanded formation radius.
    pub fn radius(&self) -> f64 {
        self.radius
    }

    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// The vehicles flying to their slot before they join the polygon.
    pub fn joining(&self) -> &[usize] {
        &self.joining
    }

    /// Starts directly in phase 2 around the vehicles as they are (a
    /// restarted coordinator rebuilding its state from the reports).
    ///
    /// A vehicle far from the others (one restarted far behind the fleet
    /// and still flying to its slot when the coordinator died, say) is not
    /// made a vertex: it joins as a newcomer that far away would (see
    /// [`stragglers`]). Taken into the polygon, its distance to the
    /// centroid (thousands of field units) made every leader's radial term
    /// so large that the vehicles refused the setpoints as out of range.
    pub fn resume_keeping(&mut self, reports: &[Report]) {
        let far = stragglers(reports, JOIN_DISTANCE * self.radius);
        let core: Vec<Report> = reports
            .iter()
            .filter(|r| !far.contains(&r.id))
            .copied()
            .collect();
        self.set_order_from(&core);
        self.enter_keeping(&core);
        self.joining = far;
        let h: Vec2 = core
            .iter()
            .map(|r| Vec2::new(r.theta.cos(), r.theta.sin()))
            .sum();
        self.orientation = None;
        self.resume_heading = (h.norm() > 0.5 * core.len() as f64).then_some(h);
        // An adaptive formation is taken over at its current size.
        if let Some(rc) = &mut self.radius_ctl {
            let pts: Vec<Vec2> = core.iter().map(|r| r.pos).collect();
            let mean = formation_error(&pts, self.radius).mean_radius;
            self.radius = rc.reset(if mean > 0.0 { mean } else { self.radius });
        }
    }

    fn set_order_from(&mut self, reports: &[Report]) {
        let members: Vec<(usize, Vec2)> = reports.iter().map(|r| (r.id, r.pos)).collect();
        self.order = ccw_order(&members);
    }

    fn enter_keeping(&mut self, reports: &[Report]) {
        self.phase = Phase::Keeping;
        self.pursuit_points.iter_mut().for_each(|p| *p = None);
        let pts: Vec<Vec2> = reports.iter().map(|r| r.pos).collect();
        self.centre_d = centroid(&pts).unwrap_or_else(Vec2::zeros);
        for r in reports {
            self.leaders[r.id] = Some(r.pos);
        }
        if let Some(w) = &mut self.water {
            w.forget();
        }
    }

    /// Updates the active set from this tick's reports: lost vehicles leave
    /// the cycle (order of the others kept); a newcomer near the formation
    /// is inserted into the largest angular gap at once (re-sorted while
    /// forming), one far from it joins on arrival at its slot.
    /// Follows who reports: the lost leave, newcomers join (at once, or
    /// through `joining` when far). Returns whether the polygon's order or
    /// the number joining changed.
    fn update_membership(&mut self, reports: &[Report]) -> bool {
        let has = |id: usize| reports.iter().any(|r| r.id == id);
        let before = (self.order.len(), self.joining.len());
        // Removals keep the order of the rest, so a change shows in the lengths.
        self.order.retain(|&id| has(id));
        self.joining.retain(|&id| has(id));
        let mut changed = before != (self.order.len(), self.joining.len());
        let new: Vec<Report> = reports
            .iter()
            .filter(|r| !self.order.contains(&r.id) && !self.joining.contains(&r.id))
            .copied()
            .collect();
        // Still forming (or held while forming, too few to go on): a
        // newcomer is one more vehicle of the polygon being formed.
        let forming = self.phase == Phase::Forming
            || (self.phase == Phase::Holding && self.resume == Phase::Forming);
        if forming || self.order.len() < 2 {
            if !new.is_empty() {
                let members: Vec<Report> = reports
                    .iter()
                    .filter(|r| !self.joining.contains(&r.id))
                    .copied()
                    .collect();
                let old = self.order.clone();
                self.set_order_from(&members);
                changed |= self.order != old;
                for r in &new {
                    self.leaders[r.id] = Some(r.pos);
                }
            }
            return changed;
        }
        // Every newcomer enters the order or the joiners.
        changed |= !new.is_empty();
        for r in new {
            let c = self.active_centroid(reports);
            if (r.pos - c).norm() > JOIN_DISTANCE * self.radius {
                self.joining.push(r.id);
            } else {
                let (k, _) = self.largest_gap(reports);
                self.order.insert(k + 1, r.id);
                self.leaders[r.id] = Some(r.pos);
            }
        }
        // Joiners that reached their slot enter the polygon there.
        let r_p = self.radius;
        let arrived: Vec<usize> = self
            .joining
            .iter()
            .copied()
            .filter(|&id| {
                let pos = reports.iter().find(|r| r.id == id).map(|r| r.pos);
                pos.is_some_and(|p| (p - self.slot(reports)).norm() < JOIN_ARRIVAL * r_p)
            })
            .collect();
        changed |= !arrived.is_empty();
        for id in arrived {
            let (k, _) = self.largest_gap(reports);
            self.order.insert(k + 1, id);
            self.joining.retain(|&j| j != id);
            self.leaders[id] = reports.iter().find(|r| r.id == id).map(|r| r.pos);
        }
        changed
    }

    fn active_centroid(&self, reports: &[Report]) -> Vec2 {
        let pts: Vec<Vec2> = self
            .order
            .iter()
            .filter_map(|&id| reports.iter().find(|x| x.id == id).map(|x| x.pos))
            .collect();
        centroid(&pts).unwrap_or_else(Vec2::zeros)
    }

    /// Index k and angle of the largest angular gap, between order[k] and
    /// order[k+1].
    fn largest_gap(&self, reports: &[Report]) -> (usize, f64) {
        let pts: Vec<Vec2> = self
            .order
            .iter()
            .filter_map(|&id| reports.iter().find(|x| x.id == id).map(|x| x.pos))
            .collect();
        let c = centroid(&pts).unwrap_or_else(Vec2::zeros);
        let n = pts.len();
        let mut best = (0usize, -1.0f64);
        for k in 0..n {
            let a = ccw_angle(pts[k] - c, pts[(k + 1) % n] - c);
            if a > best.1 {
                best = (k, a);
            }
        }
        best
    }

    /// The slot a joiner flies to: on the circle of radius r_P around the
    /// virtual centre, in the middle of the largest angular gap.
    fn slot(&self, reports: &[Report]) -> Vec2 {
        let (k, gap) = self.largest_gap(reports);
        let c = self.active_centroid(reports);
        let id = self.order[k];
        let p = reports
            .iter()
            .find(|x| x.id == id)
            .map(|x| x.pos)
            .unwrap_or(c);
        let dir = unit(p - c, 1e-9).unwrap_or(Vec2::new(1.0, 0.0));
        let (s, co) = (gap / 2.0).sin_cos();
        let rot = Vec2::new(dir.x * co - dir.y * s, dir.x * s + dir.y * co);
        self.centre_d + rot * self.radius
    }

    /// Setpoints of the joiners: fly to the slot, moving with the centre.
    fn joiner_setpoints(&self, reports: &[Report], out: &mut Vec<(usize, Setpoint)>) {
        if self.joining.is_empty() || self.order.len() < 2 {
            for &id in &self.joining {
                out.push((id, Setpoint::Hold));
            }
            return;
        }
        let slot = self.slot(reports);
        for &id in &self.joining {
            out.push((
                id,
                Setpoint::Leader {
                    point: slot,
                    velocity: self.last_vc,
                },
            ));
        }
    }

    /// One tick. `reports` holds one entry per live vehicle (any order).
    pub fn step(&mut self, tick: u64, reports: &[Report]) -> (Vec<(usize, Setpoint)>, Status) {
        if self.is_lawnmower() {
            return self.lawnmower(tick, reports);
        }
        let (sp, mut status) = self.track_tick(tick, reports);
        self.follow_ladder(reports, &mut status);
        (sp, status)
    }

    /// One tick of forming, keeping and tracking the level.
    fn track_tick(&mut self, tick: u64, reports: &[Report]) -> (Vec<(usize, Setpoint)>, Status) {
        let rep = self.take_reports(reports);
        let by_id = |id: usize| rep.iter().find(|r| r.id == id).copied();
        let ordered: Vec<Report> = self.order.iter().filter_map(|&id| by_id(id)).collect();
        let pts: Vec<Vec2> = ordered.iter().map(|r| r.pos).collect();
        let c = centroid(&pts).unwrap_or_else(Vec2::zeros);
        let r_p = self.radius;
        let error = formation_error(&pts, r_p);
        self.observe(&ordered, c);
        let mut status = self.status(tick, c, error);
        if ordered.len() < 3 {
            let sp = self.hold(&ordered, &rep);
            status.phase = self.phase;
            return (sp, status);
        }
        if self.phase == Phase::Holding {
            if self.resume == Phase::Forming {
                self.phase = Phase::Forming;
            } else {
                self.enter_keeping(&ordered);
            }
        }
        if self.phase == Phase::Forming {
            let sp = self.forming(&ordered, &error);
            if self.phase == Phase::Forming {
                status.phase = self.phase;
                status.desired_centre = c;
                return (sp, status);
            }
            self.enter_keeping(&ordered);
        }
        let mut sp = self.keeping(&ordered, c, &rep, &mut status);
        self.joiner_setpoints(&rep, &mut sp);
        status.phase = self.phase;
        status.desired_centre = self.centre_d;
        (sp, status)
    }

    /// This tick's reports, one per vehicle in order of id (the first of
    /// each id kept): their readings are remembered, and membership follows
    /// who reports (the watch of the isocline's ends starts again when it
    /// changes, or while vehicles are joining).
    fn take_reports(&mut self, reports: &[Report]) -> Vec<Report> {
        let mut rep: Vec<Report> = reports.to_vec();
        rep.sort_by_key(|r| r.id);
        rep.dedup_by_key(|r| r.id);
        for r in &rep {
            if let Some(m) = r.measurement {
                self.values[r.id] = Some(m);
            }
        }
        if self.update_membership(&rep) || !self.joining.is_empty() {
            self.ends.restart();
        }
        rep
    }

    /// Feeds the polygon's readings of this tick to the estimators: the
    /// window of the quadratic fit, and (with three vehicles or more) the
    /// cooperative Kalman filter about the centroid `c`, with the memory
    /// `λ = exp(-dt / kf_memory)`.
    fn observe(&mut self, ordered: &[Report], c: Vec2) {
        let readings: Vec<(Vec2, f64)> = ordered
            .iter()
            .filter_map(|r| r.measurement.map(|m| (r.pos, m)))
            .collect();
        if let Some(fit) = &mut self.fit {
            fit.push(readings.iter().copied());
        }
        if ordered.len() >= 3 {
            if let Some(kf) = &mut self.kf {
                let lambda = (-self.sc.dt / self.sc.tracking.kf_memory).exp();
                kf.step(c, lambda, &readings);
            }
        }
    }

    /// The status of tick `tick` as the tick starts: centroid `c`, the
    /// formation `error`, the phase, the polygon and the joiners; the
    /// phases fill in the rest.
    fn status(&self, tick: u64, c: Vec2, error: FormationError) -> Status {
        Status {
            tick,
            phase: self.phase,
            centroid: c,
            desired_centre: self.centre_d,
            active: self.order.clone(),
            curve: Vec::new(),
            isocline_found: false,
            pieces: 0,
            error,
            field_at_centre: None,
            polygon_error: None,
            joining: self.joining.clone(),
            radius: self.radius,
            correction: None,
            level: self.level,
            survey: None,
        }
    }

    /// Fewer than three vehicles in the polygon: the fleet holds (the phase
    /// to resume is remembered), every vehicle at its leader point (or
    /// where it is) and at rest; the joiners fly to their slot.
    fn hold(&mut self, ordered: &[Report], rep: &[Report]) -> Vec<(usize, Setpoint)> {
        if self.phase != Phase::Holding {
            self.resume = self.phase;
            self.phase = Phase::Holding;
        }
        let mut sp: Vec<(usize, Setpoint)> = ordered
            .iter()
            .map(|r| {
                let p = self.leaders[r.id].unwrap_or(r.pos);
                (
                    r.id,
                    Setpoint::Leader {
                        point: p,
                        velocity: Vec2::zeros(),
                    },
                )
            })
            .collect();
        self.joiner_setpoints(rep, &mut sp);
        sp
    }

    /// Phase 1: forms the polygon's shape (see [`virtual_pursuit_velocity`]
    /// and `fleet_vehicle::pursuit`); switches to phase 2 once the shape error
    /// has stayed below `shape_threshold` for `shape_hold` seconds, or at
    /// `pursuit_timeout`.
    fn forming(&mut self, ordered: &[Report], e: &FormationError) -> Vec<(usize, Setpoint)> {
        let f = &self.sc.formation;
        let n = ordered.len();
        let dt = self.sc.dt;
        self.forming_ticks += 1;
        let ok = e.angle_rms < f.shape_threshold && e.spread_rel < f.shape_threshold;
        self.shape_ok_ticks = if ok { self.shape_ok_ticks + 1 } else { 0 };
        if self.shape_ok_ticks as f64 * dt >= f.shape_hold
            || self.forming_ticks as f64 * dt >= f.pursuit_timeout
        {
            self.phase = Phase::Keeping;
            return Vec::new();
        }
        match f.forming {
            Forming::Pursuit => {
                let ratio = Scenario::critical_pursuit_ratio(n);
                let r_p = self.radius;
                let scale =
                    (1.0 + f.pursuit_radius_gain * (r_p - e.mean_radius) / r_p).clamp(0.5, 1.5);
                let k_omega = f.pursuit_k_omega;
                (0..n)
                    .map(|k| {
                        let target = ordered[(k + 1) % n].pos;
                        (
                            ordered[k].id,
                            Setpoint::Pursuit {
                                target,
                                k_v: ratio * k_omega * scale,
                                k_omega,
                            },
                        )
                    })
                    .collect()
            }
            Forming::VirtualPursuit => {
                let mut pts: Vec<Vec2> = ordered
                    .iter()
                    .map(|r| *self.pursuit_points[r.id].get_or_insert(r.pos))
                    .collect();
                let vel = virtual_pursuit_velocity(
                    &pts,
                    f.virtual_pursuit_gain,
                    f.pursuit_radius_gain,
                    self.radius,
                    0.5 * self.sc.vehicle.v_max,
                );
                ordered
                    .iter()
                    .zip(pts.iter_mut().zip(vel))
                    .map(|(r, (p, v))| {
                        *p += v * dt;
                        self.pursuit_points[r.id] = Some(*p);
                        (
                            r.id,
                            Setpoint::Leader {
                                point: *p,
                                velocity: v,
                            },
                        )
                    })
                    .collect()
            }
        }
    }
}

/// The ids of the vehicles in `reports` that are not part of the group the
/// others form: the farthest from the centroid of those left goes while it
/// is more than `reach` from it and at least three would stay.
fn stragglers(reports: &[Report], reach: f64) -> Vec<usize> {
    let mut core: Vec<Report> = reports.to_vec();
    let mut far = Vec::new();
    while core.len() > 3 {
        let pts: Vec<Vec2> = core.iter().map(|r| r.pos).collect();
        let Some(c) = centroid(&pts) else { break };
        let Some((k, d)) = pts
            .iter()
            .map(|p| (p - c).norm())
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(&b.1))
        else {
            break;
        };
        if d.is_nan() || d <= reach {
            break;
        }
        far.push(core.remove(k).id);
    }
    far.sort_unstable();
    far
}

/// The isocline's velocity at the centroid from the fit of a moving field,
/// `-∂f/∂t ∇f / ‖∇f‖²` (docs/method.md §14), capped at `cap`; zero without
/// a fit or where its gradient vanishes.
fn isocline_feed_forward(model: Option<&Quadratic>, rate: Option<&FieldRate>, cap: f64) -> Vec2 {
    let (Some(q), Some(r)) = (model, rate) else {
        return Vec2::zeros();
    };
    let Some(v) = r.isocline_velocity(q.gradient) else {
        return Vec2::zeros();
    };
    let s = v.norm();
    if s > cap {
        v * (cap / s)
    } else {
        v
    }
}

/// At an end of an open isocline (see [`crate::ends`]): whether the fleet,
/// following the curve, is blocked and must turn round.
fn blocked_at_an_end(
    ends: &mut EndWatch,
    sc: &Scenario,
    radius: f64,
    c: Vec2,
    v_c: Vec2,
    following: bool,
) -> bool {
    let t = &sc.tracking;
    if !(t.turn_at_ends && t.control == ControlForm::UnitFree && following) {
        ends.restart();
        return false;
    }
    ends.blocked(c, v_c, sc.dt, radius, t.turn_stall)
}

/// The direction of travel this tick (see [`TrackInput::orientation`]): in
/// the unit-free form, latched the first time the centre's field value is
/// known, from the side of the level the fleet is on or, for a restarted
/// coordinator, from the way the vehicles are heading; +1 in the paper's.
fn orientation_now(
    sc: &Scenario,
    level: f64,
    latched: &mut Option<f64>,
    resume_heading: Option<Vec2>,
    value_gradient: Option<(f64, Vec2)>,
) -> f64 {
    if sc.tracking.control == ControlForm::Paper {
        return 1.0;
    }
    if latched.is_none() {
        if let Some((f, g)) = value_gradient {
            // The tangent of orientation +1: ∇f̃ on its left.
            let t_plus = Vec2::new(g.y, -g.x);
            *latched = match resume_heading {
                Some(h) if h.dot(&t_plus).abs() > 1e-3 * h.norm() * t_plus.norm() => {
                    Some(h.dot(&t_plus).signum())
                }
                _ => orientation(f, level),
            };
        }
    }
    latched.unwrap_or(1.0)
}

/// Velocities of the phase-1 virtual points (our robust start; the README
/// explains it). The points, in CCW order, run a *deviated* cyclic
/// pursuit with radius regulation:
///
/// `ṗ_j = k R(-π/N)(p_{j+1} - p_j) - ω₁ R(π/2)(p_j - c) + κ (r_P - ‖p_j - c‖) n(p_j - c)`,
///
/// with c the points' centroid and `ω₁ = 2k sin(π/N)`. Writing the points
/// as complex numbers, the linear part has eigenvalues
/// `λ_m = 2ik sin(πm/N) e^{iπ(m-1)/N} - iω₁`, whose real parts
/// `-2k sin(πm/N) sin(π(m-1)/N)` are negative for every mode but m = 0
/// (the centroid, fixed) and m = 1 (the regular CCW polygon, made
/// stationary by the ω₁ term); the radial term then sets its size to r_P.
/// So the points converge to the regular N-gon of radius r_P in their
/// start order, whatever the vehicles' headings — unicycle pursuit at the
/// critical gain, by contrast, collapses from random starts about half the
/// time. Each vehicle tracks its point with the controller of eqs 25-27.
/// Speeds are capped at `v_cap`.
pub fn virtual_pursuit_velocity(
    pts: &[Vec2],
    k: f64,
    kappa: f64,
    r_p: f64,
    v_cap: f64,
) -> Vec<Vec2> {
    let n = pts.len();
    let c = centroid(pts).unwrap_or_else(Vec2::zeros);
    let a = std::f64::consts::PI / n as f64;
    let (s, co) = (-a).sin_cos();
    let rot = |v: Vec2| Vec2::new(co * v.x - s * v.y, s * v.x + co * v.y);
    let omega1 = 2.0 * k * a.sin();
    (0..n)
        .map(|j| {
            let d = pts[(j + 1) % n] - pts[j];
            let x = pts[j] - c;
            let mut v = rot(d) * k - Vec2::new(-x.y, x.x) * omega1;
            if let Some(u) = unit(x, 1e-9) {
                v += u * (kappa * (r_p - x.norm()));
            }
            let sp = v.norm();
            if sp > v_cap {
                v * (v_cap / sp)
            } else {
                v
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use fleet_common::geom::v2;

    #[test]
    fn a_resumed_coordinator_makes_a_far_vehicle_a_joiner_not_a_vertex() {
        let sc = Scenario::builtin("paper-fig5a").unwrap();
        let r = sc.formation.radius;
        let report = |id: usize, x: f64, y: f64| Report {
            id,
            pos: v2(x, y),
            theta: 0.0,
            measurement: Some(1500.0 + x),
        };
        // Four round the centre, one 100 radii away (restarted far behind).
        let reports = [
            report(0, r, 0.0),
            report(1, 0.0, r),
            report(2, -r, 0.0),
            report(3, 0.0, -r),
            report(4, 100.0 * r, 0.0),
        ];
        let mut c = Coordinator::new(&sc);
        c.resume_keeping(&reports);
        let (setpoints, status) = c.step(1, &reports);
        let mut active = status.active.clone();
        active.sort_unstable();
        assert_eq!(active, vec![0, 1, 2, 3], "{status:?}");
        assert_eq!(status.joining, vec![4]);
        for (id, sp) in &setpoints {
            let Setpoint::Leader { point, velocity } = sp else {
                panic!("vehicle {id}: {sp:?}");
            };
            assert!(velocity.norm() <= sc.vehicle.v_max, "vehicle {id}: {sp:?}");
            if *id == 4 {
                assert!((point - v2(0.0, 0.0)).norm() < 1.5 * r, "a slot: {point:?}");
            }
        }
        // Together, all five are one group: none is left out.
        assert!(stragglers(&reports[..4], 1.5 * r).is_empty());
        assert_eq!(stragglers(&reports, 1.5 * r), vec![4]);
        assert!(stragglers(&reports[2..], 1.5 * r).is_empty(), "three stay");
    }

    fn model(scale: f64, gradient: Vec2) -> Quadratic {
        Quadratic {
            centre: v2(10.0, -3.0),
            value: 4000.0 * scale + 7.0,
            gradient: gradient * scale,
            hessian: [[1e-3 * scale, 0.0], [0.0, 2e-3 * scale]],
            residual_rms: 0.0,
            samples: 100,
        }
    }

    #[test]
    fn the_isocline_feed_forward_is_unit_free_capped_and_zero_without_a_rate() {
        // ∂f/∂t = -92 with ∇f = (2.3, 0): the level line moves at +40 along x.
        let g = v2(2.3, 0.0);
        let rate = |a: f64| FieldRate {
            value: -92.0 * a,
            gradient: Vec2::zeros(),
        };
        for a in [1.0, 1e-3, -1.0, 1e4] {
            let v = isocline_feed_forward(Some(&model(a, g)), Some(&rate(a)), 200.0);
            assert!((v - v2(40.0, 0.0)).norm() < 1e-9, "a = {a}: {v:?}");
        }
        let v = isocline_feed_forward(Some(&model(1.0, g)), Some(&rate(1.0)), 25.0);
        assert!((v - v2(25.0, 0.0)).norm() < 1e-9, "{v:?}");
        assert_eq!(
            isocline_feed_forward(Some(&model(1.0, g)), None, 200.0),
            Vec2::zeros()
        );
        assert_eq!(
            isocline_feed_forward(None, Some(&rate(1.0)), 200.0),
            Vec2::zeros()
        );
        // A vanishing gradient gives no motion (and no NaN).
        let flat = model(1.0, Vec2::zeros());
        assert_eq!(
            isocline_feed_forward(Some(&flat), Some(&rate(1.0)), 200.0),
            Vec2::zeros()
        );
    }
}
