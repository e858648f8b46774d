//! Reconstruction of the isocline `f̃ = c_d` inside the formation polygon
//! (docs/method.md §7, paper eqs 50-57).
//!
//! The tracer is generic over a [`LevelField`] so that it can be checked on
//! analytic fields (a paraboloid's level sets are circles) as well as on the
//! Wachspress interpolant it runs on in the coordinator.
//!
//! Departures from the paper, all allowed or required by docs/method.md §7:
//! - eq 56's corrector `α2 sign(c_d - f̃) ∇f̃` chatters; a Newton step
//!   `(c_d - f̃) ∇f̃ / ‖∇f̃‖²` (its length capped at the step h) is used.
//! - the predictor is a fixed step h along the unit tangent (not `α1 ∇f̃^⊥`);
//!   from a boundary entry its first tangent is taken just inside the ε band
//!   of eq 41 (the band's blend gradient, eq 49, has no normal component).
//! - several bracketing edges may mean several pieces: all are traced, the
//!   one nearest the centroid is kept and their number reported.
//!
//! Units: positions and lengths (h, m_s, r_s) in field units; `level` in
//! field value units.

use crate::interp::Wachspress;
use fleet_common::geom::{centroid, perp, Vec2};

/// A scalar field with a gradient, defined (`Some`) at least on the polygon.
pub trait LevelField {
    /// `(f(p), ∇f(p))`, or `None` where the field is undefined.
    fn value_gradient(&self, p: Vec2) -> Option<(f64, Vec2)>;

    /// The field at each vertex of `boundary`: by default one evaluation
    /// per vertex (each O(N), so O(N²) in all).
    fn at_vertices(&self, boundary: &Wachspress) -> Vec<Option<f64>> {
        boundary
            .vertices()
            .iter()
            .map(|q| self.value_gradient(*q).map(|x| x.0))
            .collect()
    }
}

/// The Wachspress interpolant of the vertex values.
impl LevelField for (&Wachspress, &[f64]) {
    #[inline]
    fn value_gradient(&self, p: Vec2) -> Option<(f64, Vec2)> {
        self.0.value_gradient(self.1, p)
    }

    /// The values themselves when `boundary` is the interpolant's own
    /// polygon: it interpolates them.
    fn at_vertices(&self, boundary: &Wachspress) -> Vec<Option<f64>> {
        if std::ptr::eq(self.0, boundary) && self.1.len() == boundary.vertices().len() {
            self.1.iter().map(|v| Some(*v)).collect()
        } else {
            boundary
                .vertices()
                .iter()
                .map(|q| self.value_gradient(*q).map(|x| x.0))
                .collect()
        }
    }
}

impl<T: LevelField + ?Sized> LevelField for &T {
    #[inline]
    fn value_gradient(&self, p: Vec2) -> Option<(f64, Vec2)> {
        (**self).value_gradient(p)
    }

    fn at_vertices(&self, boundary: &Wachspress) -> Vec<Option<f64>> {
        (**self).at_vertices(boundary)
    }
}

/// Parameters of the trace (eqs 56-57).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TraceParams {
    /// Level `c_d` to reconstruct, field value units.
    pub level: f64,
    /// Predictor step h, field units (default 5.0). Must be positive.
    pub step: f64,
    /// Newton corrector iterations per point (default 2).
    pub newton_iters: usize,
    /// Cap on the number of steps per piece (default 4000).
    pub max_steps: usize,
    /// Safety margin `m_s` of eq 57, field units (default 10.0); a negative
    /// value disables the safety-circle clip.
    pub safety_margin: f64,
}

impl Default for TraceParams {
    fn default() -> Self {
        Self {
            level: 0.0,
            step: 5.0,
            newton_iters: 2,
            max_steps: 4000,
            safety_margin: 10.0,
        }
    }
}

/// The reconstructed isocline: the kept piece, sampled.
#[derive(Debug, Clone, PartialEq)]
pub struct Isocline {
    /// `γ[0..M-1]` after the safety-circle clip (M ≥ 2), in trace order.
    /// A closed curve repeats its first point at the end.
    pub points: Vec<Vec2>,
    /// Boundary entry point (eqs 50-54), before clipping. For
    /// [`trace_field_from`] without a boundary end: the first sample.
    pub entry: Vec2,
    /// Boundary exit point; `None` if the trace closed on itself or stopped
    /// (step cap, vanishing gradient).
    pub exit: Option<Vec2>,
    /// Closed on itself inside the polygon.
    pub closed: bool,
    /// Number of separate curve pieces found (> 1 means the formation is too
    /// large for the field, §7.5).
    pub pieces: usize,
}

/// How the trace of a piece ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TraceOutcome {
    /// Left the polygon; the exit point is on the boundary.
    Exited,
    /// Came back within h of its start, heading the same way.
    Closed,
    /// Stopped without exit or closure: the step cap was hit, or the
    /// gradient vanished or the field was undefined (no NaN is produced).
    StepCap,
}

impl Isocline {
    /// How the kept piece's trace ended.
    pub fn outcome(&self) -> TraceOutcome {
        match (self.closed, self.exit) {
            (true, _) => TraceOutcome::Closed,
            (false, Some(_)) => TraceOutcome::Exited,
            (false, None) => TraceOutcome::StepCap,
        }
    }
}

/// Reconstructs the isocline `f̃ = level` of the Wachspress interpolant of
/// `values` inside the polygon of `interp` (docs/method.md §7).
///
/// `None` if no edge brackets the level (`a_γ = 0`), or no piece has two
/// samples. See [`trace_field`] for the algorithm.
pub fn reconstruct(interp: &Wachspress, values: &[f64], params: &TraceParams) -> Option<Isocline> {
    trace_field(&(interp, values), interp, params)
}

/// Reconstructs the level set `field = level` inside `boundary` (its polygon
/// is used only for inside tests, edge crossings and exits).
///
/// 1. Entries (eqs 50-54): edges in order; edge i brackets if
///    `min(f_i, f_{i+1}) ≤ c ≤ max` and `f_i ≠ f_{i+1}` (field values at the
///    vertices); its crossing is the linear one `q_i + w e_i`,
///    `w = (c - f_i)/(f_{i+1} - f_i)`, refined along the edge by regula
///    falsi (a no-op for the Wachspress field, linear on edges). Crossings
///    closer than ε (or 1e-9 × perimeter) are merged (level at a vertex).
///    An edge whose ends do not bracket is not searched, so an edge cut twice
///    by a nonlinear field is missed.
/// 2. Direction (eq 55): the sign of `∇f̃^⊥` pointing into the polygon.
///    The gradient for this and for the first predictor is sampled a little
///    inside (max(100 ε, 1e-6 h) towards `q̄`), out of the ε band whose
///    blend gradient (eq 49) is along the edge only.
/// 3. Trace (eq 56): see the module doc; stop when the predicted (or
///    corrected) point leaves the polygon, when the curve comes back within h
///    of its start heading the same way (closed; the start is appended), at
///    `max_steps`, or where the gradient vanishes. The exit is the unused
///    crossing nearest to the last segment's boundary intersection (within
///    2h), i.e. the linear crossing on that edge, which it consumes;
///    failing that, that intersection corrected along its edge.
/// 4. Every unused crossing starts a new piece; the piece with a point
///    nearest the vertex centroid `q̄` is kept and `pieces` counts them.
/// 5. Safety circle (eq 57), see [`TraceParams::safety_margin`].
///
/// Choice for step 5: `r_s = min_i ‖q_i - q̄‖ - m_s`; the samples from the
/// first to the last within `r_s` of `q̄` are kept. If fewer than two
/// samples are inside, the curve is not dropped: the two consecutive samples
/// (segment) nearest `q̄` are kept, so that a caller always has M ≥ 2.
pub fn trace_field<F: LevelField + ?Sized>(
    field: &F,
    boundary: &Wachspress,
    params: &TraceParams,
) -> Option<Isocline> {
    if !valid(params) {
        return None;
    }
    let ctx = Ctx::new(field, boundary, params);
    let mut crossings = ctx.crossings();
    let qbar = centroid(boundary.vertices())?;
    let mut best: Option<(f64, Piece)> = None;
    let mut pieces = 0;
    for j in 0..crossings.len() {
        if crossings[j].used {
            continue;
        }
        crossings[j].used = true;
        let (start, k) = (crossings[j].p, crossings[j].edge);
        let probe = ctx.probe(start, qbar);
        let Some(sign) = ctx.inward_sign(start, probe, k, qbar) else {
            continue;
        };
        let piece = ctx.trace_piece(start, probe, sign, &mut crossings);
        if piece.points.len() < 2 {
            continue;
        }
        pieces += 1;
        let d = closest_point(&piece.points, qbar).map_or(f64::INFINITY, |c| c.3);
        if best.as_ref().is_none_or(|(db, _)| d < *db) {
            best = Some((d, piece));
        }
    }
    let (_, piece) = best?;
    Some(finish(piece, boundary, qbar, params, pieces))
}

/// Traces the level set through a seed point inside `boundary` (for curves
/// with no boundary end, e.g. a closed contour around a peak).
///
/// The seed is first moved onto the level by Newton steps (at most 50, each
/// capped at h). The trace goes forward (`∇f^⊥` direction: higher values on
/// the right); unless it closes, it is also traced backward and the two
/// joined, so the result runs boundary to boundary with `entry` the first
/// sample. `pieces` is 1. `None` if the seed is outside, the projection
/// fails or leaves the polygon, or the gradient vanishes at the seed.
pub fn trace_field_from<F: LevelField + ?Sized>(
    field: &F,
    boundary: &Wachspress,
    seed: Vec2,
    params: &TraceParams,
) -> Option<Isocline> {
    if !valid(params) || !boundary.contains(seed) {
        return None;
    }
    let ctx = Ctx::new(field, boundary, params);
    let start = ctx.project(seed)?;
    let qbar = centroid(boundary.vertices())?;
    let mut crossings = ctx.crossings();
    let fwd = ctx.trace_piece(start, start, 1.0, &mut crossings);
    let piece = if fwd.outcome == TraceOutcome::Closed {
        fwd
    } else {
        let bwd = ctx.trace_piece(start, start, -1.0, &mut crossings);
        let mut points: Vec<Vec2> = bwd.points.iter().rev().copied().collect();
        points.extend_from_slice(&fwd.points[1..]);
        Piece {
            entry: points[0],
            points,
            exit: fwd.exit,
            outcome: fwd.outcome,
        }
    };
    if piece.points.len() < 2 {
        return None;
    }
    Some(finish(piece, boundary, qbar, params, 1))
}

/// `tracking.trace_reach` (beyond the paper, for large polygons): only the
/// stretch of the level set within `reach` of arclength either side of
/// `c`'s projection onto it, traced by [`trace_field_from`] from `c` with
/// as many steps as `reach` takes; the whole trace ([`trace_field`]) when
/// that fails (no projection from `c`, or it leaves the polygon). The
/// strategies read the curve near its closest point to the centre, so the
/// work per tick no longer grows with the polygon's size.
pub fn trace_near<F: LevelField + ?Sized>(
    field: &F,
    boundary: &Wachspress,
    c: Vec2,
    params: &TraceParams,
    reach: f64,
) -> Option<Isocline> {
    let steps = (reach / params.step).ceil();
    let local = TraceParams {
        max_steps: if steps.is_finite() {
            (steps as usize).clamp(1, params.max_steps)
        } else {
            params.max_steps
        },
        ..*params
    };
    trace_field_from(field, boundary, c, &local).or_else(|| trace_field(field, boundary, params))
}

/// Closest point of the polyline `pts` to `p`: `(Q, k, t, ‖Q - p‖)` with
/// `Q = pts[k] + t (pts[k+1] - pts[k])`, `t ∈ [0, 1]` (the first such segment
/// on ties). A single point gives `(pts[0], 0, 0, dist)`; empty gives `None`.
pub fn closest_point(pts: &[Vec2], p: Vec2) -> Option<(Vec2, usize, f64, f64)> {
    let first = *pts.first()?;
    let mut best = (first, 0, 0.0, (first - p).norm());
    for (k, s) in pts.windows(2).enumerate() {
        let d = s[1] - s[0];
        let l2 = d.norm_squared();
        let t = if l2 > 0.0 {
            ((p - s[0]).dot(&d) / l2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let q = s[0] + d * t;
        let dist = (q - p).norm();
        if dist < best.3 {
            best = (q, k, t, dist);
        }
    }
    Some(best)
}

fn valid(params: &TraceParams) -> bool {
    params.level.is_finite() && params.step.is_finite() && params.step > 0.0
}

/// A bracketing edge crossing (eqs 52-54).
#[derive(Debug, Clone, Copy)]
struct Crossing {
    p: Vec2,
    edge: usize,
    used: bool,
}

/// One traced piece, before clipping.
struct Piece {
    points: Vec<Vec2>,
    entry: Vec2,
    exit: Option<Vec2>,
    outcome: TraceOutcome,
}

struct Ctx<'a, F: ?Sized> {
    field: &'a F,
    boundary: &'a Wachspress,
    p: &'a TraceParams,
    /// Gradient norms at or below this count as zero (flat field).
    g_tiny: f64,
    /// Distance under which two crossings are the same point.
    merge: f64,
    /// How far inside a boundary start the first gradient is sampled.
    probe_dist: f64,
    /// The field at the boundary's vertices (evaluated once: each
    /// evaluation costs O(N), so N of them are O(N²)).
    at_vertices: Vec<Option<f64>>,
}

impl<'a, F: LevelField + ?Sized> Ctx<'a, F> {
    fn new(field: &'a F, boundary: &'a Wachspress, p: &'a TraceParams) -> Self {
        let v = boundary.vertices();
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        let mut perimeter = 0.0;
        let at_vertices = field.at_vertices(boundary);
        for (i, (q, f)) in v.iter().zip(&at_vertices).enumerate() {
            perimeter += (v[(i + 1) % v.len()] - q).norm();
            if let Some(f) = f {
                lo = lo.min(*f);
                hi = hi.max(*f);
            }
        }
        let range = if hi > lo { hi - lo } else { 0.0 };
        Self {
            field,
            boundary,
            p,
            g_tiny: 1e-13 * range / perimeter,
            merge: boundary.edge_eps().max(1e-9 * perimeter),
            probe_dist: (100.0 * boundary.edge_eps()).max(1e-6 * p.step),
            at_vertices,
        }
    }

    /// Unit tangent `sign · n(∇f^⊥)`, `None` if the gradient vanishes.
    fn tangent(&self, g: Vec2, sign: f64) -> Option<Vec2> {
        let n = g.norm();
        (n > self.g_tiny && n.is_finite()).then(|| perp(g) * (sign / n))
    }

    /// Bracketing edge crossings, edges in order (eqs 50-54).
    fn crossings(&self) -> Vec<Crossing> {
        let v = self.boundary.vertices();
        let n = v.len();
        let c = self.p.level;
        let vals = &self.at_vertices;
        let mut out: Vec<Crossing> = Vec::new();
        for i in 0..n {
            let j = (i + 1) % n;
            let (Some(fa), Some(fb)) = (vals[i], vals[j]) else {
                continue;
            };
            if fa == fb || c < fa.min(fb) || c > fa.max(fb) {
                continue;
            }
            let p = self.edge_root(v[i], v[j], fa, fb);
            if out.iter().all(|x| (x.p - p).norm() > self.merge) {
                out.push(Crossing {
                    p,
                    edge: i,
                    used: false,
                });
            }
        }
        out
    }

    /// Root of `f(a + w (b - a)) = c` for `w ∈ [0, 1]`, Illinois regula
    /// falsi from the linear crossing (exact after one evaluation if `f` is
    /// linear along the edge).
    fn edge_root(&self, a: Vec2, b: Vec2, fa: f64, fb: f64) -> Vec2 {
        let c = self.p.level;
        let (mut lo, mut hi, mut glo, mut ghi) = (0.0, 1.0, fa - c, fb - c);
        if glo == 0.0 {
            return a;
        }
        if ghi == 0.0 {
            return b;
        }
        let tol = 1e-14 * fa.abs().max(fb.abs()).max(c.abs());
        let mut side = 0;
        let mut w = 0.0;
        for _ in 0..100 {
            w = (lo * ghi - hi * glo) / (ghi - glo);
            let Some((f, _)) = self.field.value_gradient(a + (b - a) * w) else {
                break;
            };
            let g = f - c;
            if g.abs() <= tol || hi - lo <= 1e-15 {
                break;
            }
            if (g < 0.0) == (glo < 0.0) {
                (lo, glo) = (w, g);
                if side == -1 {
                    ghi *= 0.5;
                }
                side = -1;
            } else {
                (hi, ghi) = (w, g);
                if side == 1 {
                    glo *= 0.5;
                }
                side = 1;
            }
        }
        a + (b - a) * w
    }

    /// Where to sample the gradient for the first step from the boundary
    /// point `p`: a little inside, towards the centroid (out of the ε band,
    /// whose blend gradient of eq 49 has no normal component and would aim
    /// the first step along the edge normal instead of along the curve).
    fn probe(&self, p: Vec2, qbar: Vec2) -> Vec2 {
        let d = qbar - p;
        let l = d.norm();
        if l > 0.0 {
            p + d * (self.probe_dist.min(0.5 * l) / l)
        } else {
            p
        }
    }

    /// Eq 55: the sign making the tangent (gradient sampled at `probe`) point
    /// inward across edge `k` at `p`. If the tangent is (nearly) along the
    /// edge, towards the centroid instead.
    fn inward_sign(&self, p: Vec2, probe: Vec2, k: usize, qbar: Vec2) -> Option<f64> {
        let (_, g) = self.field.value_gradient(probe)?;
        let t = self.tangent(g, 1.0)?;
        let v = self.boundary.vertices();
        let e = v[(k + 1) % v.len()] - v[k];
        let inward = perp(e) / e.norm();
        let s = t.dot(&inward);
        let s = if s.abs() > 1e-6 {
            s
        } else {
            t.dot(&(qbar - p))
        };
        Some(if s < 0.0 { -1.0 } else { 1.0 })
    }

    /// Newton projection of `seed` onto the level (at most 50 capped steps).
    fn project(&self, seed: Vec2) -> Option<Vec2> {
        let mut q = seed;
        for _ in 0..50 {
            let (f, g) = self.field.value_gradient(q)?;
            self.tangent(g, 1.0)?;
            let dq = self.newton_step(f, g);
            q += dq;
            if !self.boundary.contains(q) {
                return None;
            }
            if dq.norm() <= 1e-13 * self.p.step {
                return Some(q);
            }
        }
        let (f, g) = self.field.value_gradient(q)?;
        (self.newton_step(f, g).norm() <= 1e-6 * self.p.step).then_some(q)
    }

    /// `(c - f) ∇f / ‖∇f‖²`, its length capped at h.
    fn newton_step(&self, f: f64, g: Vec2) -> Vec2 {
        let g2 = g.norm_squared();
        if !(g2.sqrt() > self.g_tiny && g2.is_finite()) {
            return Vec2::zeros();
        }
        let dq = g * ((self.p.level - f) / g2);
        let l = dq.norm();
        if l > self.p.step {
            dq * (self.p.step / l)
        } else {
            dq
        }
    }

    /// Eq 56 from `start` in direction `sign` (first tangent sampled at
    /// `probe`), until exit, closure, cap or a vanishing gradient.
    fn trace_piece(
        &self,
        start: Vec2,
        probe: Vec2,
        sign: f64,
        crossings: &mut [Crossing],
    ) -> Piece {
        let h = self.p.step;
        let mut points = vec![start];
        let piece = |points: Vec<Vec2>, exit: Option<Vec2>, outcome: TraceOutcome| Piece {
            points,
            entry: start,
            exit,
            outcome,
        };
        let tangent_at = |x: Vec2| {
            self.field
                .value_gradient(x)
                .and_then(|(_, g)| self.tangent(g, sign))
        };
        let Some(t0) = tangent_at(probe) else {
            return piece(points, None, TraceOutcome::StepCap);
        };
        let (mut p, mut t) = (start, t0);
        let mut far = false;
        for _ in 0..self.p.max_steps {
            let pred = p + t * h;
            let mut q = pred;
            if self.boundary.contains(pred) {
                for _ in 0..self.p.newton_iters {
                    let Some((f, g)) = self.field.value_gradient(q) else {
                        break;
                    };
                    q += self.newton_step(f, g);
                }
            }
            if !self.boundary.contains(q) {
                let exit = self.exit(p, q, crossings);
                let last = points.len() - 1;
                if (exit - points[last]).norm() <= 1e-9 * h {
                    points[last] = exit;
                } else {
                    points.push(exit);
                }
                return piece(points, Some(exit), TraceOutcome::Exited);
            }
            let d0 = (q - start).norm();
            if far && d0 <= h && t.dot(&t0) > 0.5 {
                points.push(q);
                points.push(start);
                return piece(points, None, TraceOutcome::Closed);
            }
            far |= d0 > 2.0 * h;
            points.push(q);
            p = q;
            t = match tangent_at(p) {
                Some(t) => t,
                None => break,
            };
        }
        piece(points, None, TraceOutcome::StepCap)
    }

    /// Exit point of the segment `a` (inside) → `b` (outside): the nearest
    /// unused crossing within 2h of the boundary intersection (consumed), or
    /// that intersection moved along its edge onto the level by three Newton
    /// steps in the edge parameter.
    fn exit(&self, a: Vec2, b: Vec2, crossings: &mut [Crossing]) -> Vec2 {
        let Some((k, x)) = self.boundary.segment_exit(a, b) else {
            return b;
        };
        let near = crossings
            .iter_mut()
            .filter(|c| !c.used)
            .map(|c| ((c.p - x).norm(), c))
            .filter(|(d, _)| *d <= 2.0 * self.p.step)
            .min_by(|l, r| l.0.total_cmp(&r.0));
        if let Some((_, c)) = near {
            c.used = true;
            return c.p;
        }
        let v = self.boundary.vertices();
        let (q0, e) = (v[k], v[(k + 1) % v.len()] - v[k]);
        let mut tau = ((x - q0).dot(&e) / e.norm_squared()).clamp(0.0, 1.0);
        for _ in 0..3 {
            let Some((f, g)) = self.field.value_gradient(q0 + e * tau) else {
                break;
            };
            let df = g.dot(&e);
            if df.abs() <= self.g_tiny * e.norm() {
                break;
            }
            tau = (tau + (self.p.level - f) / df).clamp(0.0, 1.0);
        }
        q0 + e * tau
    }
}

/// Builds the result from the kept piece, applying the safety circle (eq 57).
fn finish(
    piece: Piece,
    boundary: &Wachspress,
    qbar: Vec2,
    params: &TraceParams,
    pieces: usize,
) -> Isocline {
    let mut points = piece.points;
    if params.safety_margin >= 0.0 {
        let r_s = boundary
            .vertices()
            .iter()
            .map(|q| (q - qbar).norm())
            .fold(f64::INFINITY, f64::min)
            - params.safety_margin;
        let inside = |p: &Vec2| (p - qbar).norm() <= r_s;
        match (
            points.iter().position(inside),
            points.iter().rposition(inside),
        ) {
            (Some(a), Some(b)) if b > a => {
                points.truncate(b + 1);
                points.drain(..a);
            }
            _ => {
                let k = closest_point(&points, qbar).map_or(0, |c| c.1);
                let k = k.min(points.len() - 2);
                points = points[k..k + 2].to_vec();
            }
        }
    }
    Isocline {
        points,
        entry: piece.entry,
        exit: piece.exit,
        closed: piece.outcome == TraceOutcome::Closed,
        pieces,
    }
}
