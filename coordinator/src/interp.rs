//! Wachspress interpolation of the measured field on the formation polygon
//! (docs/method.md §5-6, paper eqs 31-49).
//!
//! The vehicles `q_0..q_{N-1}` (counter-clockwise, field units) measure
//! `f_0..f_{N-1}` (field value units); [`Wachspress`] turns them into a smooth
//! interpolant `f̃(p) = Σ α_i(p) f_i` on the polygon and its gradient.
//!
//! Errata applied (see docs/method.md):
//! - eqs 42-43: the near-edge blend is `(1 - τ) f_i + τ f_{i+1}` with
//!   `τ = (p - q_i)·(q_{i+1} - q_i) / ‖q_{i+1} - q_i‖²` (printed: ends swapped,
//!   τ not normalised by the *squared* length).
//! - eqs 47-48 are garbled; the gradient uses the product form of eq 38
//!   (docs/method.md §6) instead.
//! - eq 41 is applied as "distance from p to the edge's line ≤ ε" with ε in
//!   field (length) units, and only where p projects onto the edge itself.

use fleet_common::geom::{cross, perp, Vec2};
use std::f64::consts::TAU;

/// Why a set of vertices cannot be used as an interpolation polygon.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PolygonError {
    #[error("polygon has {n} vertices; at least 3 are needed")]
    TooFewVertices { n: usize },
    #[error("polygon vertex {vertex} is not finite")]
    NonFinite { vertex: usize },
    #[error("polygon is degenerate at vertex {vertex} (collapsed edge or zero-area corner)")]
    Degenerate { vertex: usize },
    #[error("polygon is not convex at vertex {vertex}")]
    NonConvex { vertex: usize },
    #[error("polygon vertices are not in counter-clockwise order")]
    Clockwise,
}

/// Relative length below which an edge counts as collapsed (× perimeter).
const MIN_EDGE_REL: f64 = 1e-9;

/// Checks that `verts` is a strictly convex, counter-clockwise, simple polygon.
///
/// In order of the checks:
/// - fewer than 3 vertices: [`PolygonError::TooFewVertices`];
/// - a non-finite coordinate: [`PolygonError::NonFinite`] naming it;
/// - an edge `q_i → q_{i+1}` no longer than 1e-9 × perimeter (duplicate
///   vertices): [`PolygonError::Degenerate`] naming `i + 1` (mod N), the later
///   of the two coincident vertices;
/// - a corner whose relative turn `|sin| = |e_prev × e_next| / (‖e_prev‖ ‖e_next‖)`
///   is below `min_corner` (dimensionless; collinear vertices or a spike):
///   `Degenerate` naming the corner;
/// - a corner turning clockwise: [`PolygonError::Clockwise`] if the total
///   signed area is negative, else [`PolygonError::NonConvex`] naming it;
/// - all corners turn left but the total turning exceeds 2π (a
///   self-intersecting "star", winding number > 1): `NonConvex` naming the
///   corner at which the running turn first exceeds 2π.
///
/// A non-convex polygon (a vehicle lost or out of place) makes Wachspress
/// weights negative, so it must be reported, never interpolated (§5).
pub fn check_convex(verts: &[Vec2], min_corner: f64) -> Result<(), PolygonError> {
    let n = verts.len();
    if n < 3 {
        return Err(PolygonError::TooFewVertices { n });
    }
    if let Some(vertex) = verts
        .iter()
        .position(|q| !(q.x.is_finite() && q.y.is_finite()))
    {
        return Err(PolygonError::NonFinite { vertex });
    }
    let edge = |i: usize| verts[(i + 1) % n] - verts[i];
    let perimeter: f64 = (0..n).map(|i| edge(i).norm()).sum();
    if let Some(i) = (0..n).find(|&i| edge(i).norm() <= MIN_EDGE_REL * perimeter) {
        return Err(PolygonError::Degenerate {
            vertex: (i + 1) % n,
        });
    }
    let area2: f64 = (0..n).map(|i| cross(verts[i], verts[(i + 1) % n])).sum();
    let mut turning = 0.0;
    for i in 0..n {
        let ep = edge((i + n - 1) % n);
        let en = edge(i);
        let c = cross(ep, en);
        let s = c / (ep.norm() * en.norm());
        if c == 0.0 || s.abs() < min_corner {
            return Err(PolygonError::Degenerate { vertex: i });
        }
        if s < 0.0 {
            return Err(if area2 < 0.0 {
                PolygonError::Clockwise
            } else {
                PolygonError::NonConvex { vertex: i }
            });
        }
        turning += c.atan2(ep.dot(&en));
        if turning > TAU + 1e-9 {
            return Err(PolygonError::NonConvex { vertex: i });
        }
    }
    Ok(())
}

/// Per-vertex data that depends only on the polygon.
#[derive(Debug, Clone, PartialEq)]
struct Node {
    /// Edge vector `e_i = q_{i+1} - q_i`.
    e: Vec2,
    /// `1 / ‖e_i‖²`.
    inv_len2: f64,
    /// `1 / ‖e_i‖`.
    inv_len: f64,
    /// `ε ‖e_i‖`: the bound on `e_i × (p - q_i)` (= 2 A(q_i, q_{i+1}, p)) of eq 41.
    eps_len: f64,
    /// `e_{i-1} × e_i = 2 A(q_{i-1}, q_i, q_{i+1})`, the numerator of eq 38 (× 2).
    corner2: f64,
}

/// Wachspress interpolation on a strictly convex CCW polygon (docs/method.md §5,
/// eqs 31-43), with the product form of eq 38 for the weights:
///
/// `w_i = A(q_{i-1}, q_i, q_{i+1}) / (A(q_{i-1}, q_i, p) A(q_i, q_{i+1}, p))`,
/// `α_i = w_i / Σ_k w_k`.
///
/// Within `edge_eps` of an edge (eq 41) the edge's linear blend is used
/// (erratum eqs 42-43). Evaluation allocates nothing and costs O(N).
#[derive(Debug, Clone, PartialEq)]
pub struct Wachspress {
    verts: Vec<Vec2>,
    nodes: Vec<Node>,
    eps: f64,
}

/// An edge band a point is in: (edge, distance, τ, projects onto the edge).
type Near = (usize, f64, f64, bool);

/// Where a point falls with respect to the polygon.
enum Locus {
    Outside,
    /// Within ε of edge `k`, at edge parameter `tau` (clamped to [0, 1]).
    Edge {
        k: usize,
        tau: f64,
    },
    Interior,
}

impl Wachspress {
    /// Validates with [`check_convex`]`(verts, min_corner)` and precomputes the
    /// edge vectors, lengths and corner areas.
    ///
    /// `edge_eps` is ε of eq 41 in field (length) units: a point whose
    /// distance to an edge's line is ≤ ε and whose projection lies on the edge
    /// uses that edge's linear blend; points up to ε outside count as on the
    /// boundary. A negative or non-finite value is treated as 0 (then only
    /// points exactly on an edge use the blend); about 1e-9 × the polygon's
    /// size is a good choice.
    pub fn new(verts: &[Vec2], edge_eps: f64, min_corner: f64) -> Result<Self, PolygonError> {
        check_convex(verts, min_corner)?;
        let eps = if edge_eps.is_finite() && edge_eps > 0.0 {
            edge_eps
        } else {
            0.0
        };
        let n = verts.len();
        let nodes = (0..n)
            .map(|i| {
                let e = verts[(i + 1) % n] - verts[i];
                let ep = verts[i] - verts[(i + n - 1) % n];
                let len = e.norm();
                Node {
                    e,
                    inv_len2: 1.0 / (len * len),
                    inv_len: 1.0 / len,
                    eps_len: eps * len,
                    corner2: cross(ep, e),
                }
            })
            .collect();
        Ok(Self {
            verts: verts.to_vec(),
            nodes,
            eps,
        })
    }

    /// Number of vertices N.
    pub fn len(&self) -> usize {
        self.verts.len()
    }

    /// Always false for a constructed polygon (N ≥ 3); provided for symmetry with `len`.
    pub fn is_empty(&self) -> bool {
        self.verts.is_empty()
    }

    /// The vertices `q_i`, counter-clockwise.
    pub fn vertices(&self) -> &[Vec2] {
        &self.verts
    }

    /// ε of eq 41, field (length) units.
    pub fn edge_eps(&self) -> f64 {
        self.eps
    }

    /// Signed distance from `p` to the line of edge `k` (`q_k → q_{k+1}`),
    /// positive inside, field units.
    pub fn edge_distance(&self, k: usize, p: Vec2) -> f64 {
        let nd = &self.nodes[k];
        cross(nd.e, p - self.verts[k]) * nd.inv_len
    }

    /// True if `p` is inside or on the boundary (up to `edge_eps` outside
    /// counts as on it).
    pub fn contains(&self, p: Vec2) -> bool {
        self.verts
            .iter()
            .zip(&self.nodes)
            .all(|(q, nd)| cross(nd.e, p - q) >= -nd.eps_len)
    }

    /// Where the segment from `a` (inside) to `b` first crosses the boundary:
    /// `(edge k, point)`. `None` if `b` is inside (within ε) as well.
    pub fn segment_exit(&self, a: Vec2, b: Vec2) -> Option<(usize, Vec2)> {
        let mut best: Option<(usize, f64)> = None;
        for (k, (q, nd)) in self.verts.iter().zip(&self.nodes).enumerate() {
            let db = cross(nd.e, b - q);
            if db >= -nd.eps_len {
                continue;
            }
            let da = cross(nd.e, a - q).max(0.0);
            let s = (da / (da - db)).clamp(0.0, 1.0);
            if best.is_none_or(|(_, sb)| s < sb) {
                best = Some((k, s));
            }
        }
        best.map(|(k, s)| (k, a + (b - a) * s))
    }

    /// Classifies `p`: outside, in the ε band of an edge (eq 41), or interior.
    ///
    /// Among edges whose line is within ε, one onto which `p` projects
    /// (τ ∈ [0, 1]) is preferred, the nearest first (ties: τ nearest an end,
    /// so that `p = q_k` gives exactly `f_k`); failing that (just
    /// outside a vertex) the nearest edge with τ clamped, so the value there
    /// is the vertex's.
    #[inline]
    fn locate(&self, p: Vec2) -> Locus {
        // (k, distance, tau, projects onto the edge)
        let mut near = None;
        for (k, (q, nd)) in self.verts.iter().zip(&self.nodes).enumerate() {
            let r = p - q;
            let a2 = cross(nd.e, r);
            if a2 < -nd.eps_len {
                return Locus::Outside;
            }
            if a2 <= nd.eps_len {
                Self::nearer(&mut near, k, nd, r, a2);
            }
        }
        Self::locus(near)
    }

    /// Keeps in `near` the better of it and edge `k`, whose line is within
    /// ε of the point (`r` = p − q_k, `a2` = e_k × r): one onto which the
    /// point projects first, then the nearest, then (ties) τ nearest an end.
    #[inline]
    fn nearer(near: &mut Option<Near>, k: usize, nd: &Node, r: Vec2, a2: f64) {
        let tau = r.dot(&nd.e) * nd.inv_len2;
        let on = (0.0..=1.0).contains(&tau);
        let d = a2.abs() * nd.inv_len;
        // At a vertex both incident edges are at distance 0: prefer the
        // one whose τ is exactly at an end, so the value is exactly f_k.
        let end = |t: f64| t.min(1.0 - t).abs();
        let better = match *near {
            None => true,
            Some((_, db, tb, onb)) => {
                (on && !onb) || (on == onb && (d < db || (d == db && end(tau) < end(tb))))
            }
        };
        if better {
            *near = Some((k, d, tau, on));
        }
    }

    /// The locus of an inside point from the edge band it is nearest, if any.
    #[inline]
    fn locus(near: Option<Near>) -> Locus {
        match near {
            Some((k, _, tau, _)) => Locus::Edge {
                k,
                tau: tau.clamp(0.0, 1.0),
            },
            None => Locus::Interior,
        }
    }

    /// Wachspress coordinates `α_i(p)` (eqs 36, 38) into `out` (length N).
    /// In the ε band of edge i they are the blend weights `1 - τ`, `τ`
    /// (erratum eqs 42-43). Returns false, leaving `out` untouched, if `p` is
    /// outside. Panics if `out.len() != N`.
    pub fn coordinates(&self, p: Vec2, out: &mut [f64]) -> bool {
        let n = self.len();
        assert_eq!(out.len(), n, "coordinates: out has the wrong length");
        match self.locate(p) {
            Locus::Outside => false,
            Locus::Edge { k, tau } => {
                out.fill(0.0);
                out[k] = 1.0 - tau;
                out[(k + 1) % n] += tau;
                true
            }
            Locus::Interior => {
                let mut a_prev = cross(self.nodes[n - 1].e, p - self.verts[n - 1]);
                let mut sum = 0.0;
                for (i, (q, nd)) in self.verts.iter().zip(&self.nodes).enumerate() {
                    let a = cross(nd.e, p - q);
                    let w = nd.corner2 / (a_prev * a);
                    out[i] = w;
                    sum += w;
                    a_prev = a;
                }
                let inv = 1.0 / sum;
                out.iter_mut().for_each(|w| *w *= inv);
                true
            }
        }
    }

    /// `f̃(p) = Σ α_i f_i` (eq 32); `None` if `p` is outside. Panics if
    /// `values.len() != N`.
    pub fn value(&self, values: &[f64], p: Vec2) -> Option<f64> {
        let n = self.len();
        assert_eq!(values.len(), n, "value: values has the wrong length");
        match self.locate(p) {
            Locus::Outside => None,
            Locus::Edge { k, tau } => Some((1.0 - tau) * values[k] + tau * values[(k + 1) % n]),
            Locus::Interior => {
                let f0 = values[0];
                let mut a_prev = cross(self.nodes[n - 1].e, p - self.verts[n - 1]);
                let (mut sw, mut swf) = (0.0, 0.0);
                for ((q, nd), f) in self.verts.iter().zip(&self.nodes).zip(values) {
                    let a = cross(nd.e, p - q);
                    let w = nd.corner2 / (a_prev * a);
                    sw += w;
                    swf += w * (f - f0);
                    a_prev = a;
                }
                Some(f0 + swf / sw)
            }
        }
    }

    /// `(f̃(p), ∇f̃(p))`, `None` if `p` is outside. Panics if `values.len() != N`.
    ///
    /// Interior: product-form gradient of docs/method.md §6 (erratum: not eqs
    /// 47-48), `∇w_i = -w_i (R e_{i-1} / (2A_{i-1}) + R e_i / (2A_i))` with
    /// `A_k = A(q_k, q_{k+1}, p)`, `R(x, y) = (-y, x)`, accumulated in one pass
    /// as `∇f̃ = Σ (f_i - f̃) ∇w_i / Σ w` (values offset by `f_0` to limit
    /// cancellation). In the ε band of edge i: the blend and its gradient
    /// `(f_{i+1} - f_i) e_i / ‖e_i‖²` (eq 49 read as "along the edge direction,
    /// divided by the edge length"). At a vertex: that vertex's value and the
    /// blend gradient of an incident edge. Units: value units, value units per
    /// field unit.
    pub fn value_gradient(&self, values: &[f64], p: Vec2) -> Option<(f64, Vec2)> {
        let n = self.len();
        assert_eq!(
            values.len(),
            n,
            "value_gradient: values has the wrong length"
        );
        // One pass both locates `p` (as `locate`) and sums the interior
        // weights, which need the same areas; the sums are dropped if `p`
        // turns out to be in an edge's band.
        let f0 = values[0];
        let last = &self.nodes[n - 1];
        let mut a_prev = cross(last.e, p - self.verts[n - 1]);
        let mut g_prev = perp(last.e) / a_prev;
        let (mut sw, mut swf) = (0.0, 0.0);
        let (mut sg, mut sgf) = (Vec2::zeros(), Vec2::zeros());
        let mut near = None;
        for (k, ((q, nd), f)) in self.verts.iter().zip(&self.nodes).zip(values).enumerate() {
            let r = p - q;
            let a = cross(nd.e, r);
            if a < -nd.eps_len {
                return None;
            }
            if a <= nd.eps_len {
                Self::nearer(&mut near, k, nd, r, a);
            }
            let g = perp(nd.e) / a;
            let w = nd.corner2 / (a_prev * a);
            let gw = (g_prev + g) * (-w);
            let df = f - f0;
            sw += w;
            swf += w * df;
            sg += gw;
            sgf += gw * df;
            a_prev = a;
            g_prev = g;
        }
        match Self::locus(near) {
            Locus::Outside => None,
            Locus::Edge { k, tau } => {
                let (fa, fb) = (values[k], values[(k + 1) % n]);
                let nd = &self.nodes[k];
                Some((
                    (1.0 - tau) * fa + tau * fb,
                    nd.e * ((fb - fa) * nd.inv_len2),
                ))
            }
            Locus::Interior => {
                let inv = 1.0 / sw;
                let dv = swf * inv;
                Some((f0 + dv, (sgf - sg * dv) * inv))
            }
        }
    }
}
