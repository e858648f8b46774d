//! The water's motion (docs/ocean.md): a current `c(p, t)` the world adds
//! to every vehicle's through-water motion, `ṗ = v (cos θ, sin θ) + c(p, t)`,
//! `θ̇ = ω`. The vehicles are not told.
//!
//! Integration over a tick with `(v, ω)` held: the through-water arc is
//! exact (as in still water, `dynamics::step_exact`). A current that is the
//! same everywhere (the steady and tidal parts) adds its exact time
//! integral, so the step stays exact and independent of the step size. With
//! a spatial part (vortex, shear) the drift `z(s) = p(s) - p(0) - arc(s)`
//! obeys `ż = c(p(0) + arc(s) + z, t + s)` with the arc known in closed form;
//! one classical Runge–Kutta step (RK4) integrates it, a local error of
//! O(dt⁵ · ‖∇c‖⁴ ‖c‖), global O(dt⁴).

use crate::dynamics::{step_exact, Pose};
use crate::terrain::Terrain;
use crate::terrain::{AscGrid, GridError};
use fleet_common::geom::{v2, Vec2};
use fleet_common::scenario::{CurrentConfig, GridCurrent, TerrainConfig, TerrainKind};
use std::f64::consts::TAU;
use std::path::Path;
use std::sync::{Arc, Mutex};

/// α of the Lamb–Oseen profile whose peak is at `r = r_m`: the root of
/// `e^α = 1 + 2α`.
pub const LAMB_OSEEN_ALPHA: f64 = 1.256_431_208_626_17;

/// A current given on a pair of grids (`[current.grid]`), loaded.
#[derive(Debug)]
pub struct CurrentGrids {
    /// The east and north components: a grid each, or a series in time
    /// each (NetCDF model output, docs/ocean.md "Model output").
    u: Terrain,
    v: Terrain,
    scale: f64,
}

impl PartialEq for CurrentGrids {
    fn eq(&self, o: &Self) -> bool {
        let times = |t: &Terrain| t.series().map(|s| s.times().to_vec());
        self.scale == o.scale
            && Self::frames(&self.u) == Self::frames(&o.u)
            && Self::frames(&self.v) == Self::frames(&o.v)
            && times(&self.u) == times(&o.u)
    }
}

impl CurrentGrids {
    /// The current at `p` at time `t`, units/s: bilinear in each
    /// component (and linear in time between a series' frames); zero off
    /// the grids and where a neighbour with weight is NODATA.
    pub fn at(&self, p: Vec2, t: f64) -> Vec2 {
        v2(
            self.u.value_at(p, t).unwrap_or(0.0),
            self.v.value_at(p, t).unwrap_or(0.0),
        ) * self.scale
    }

    /// The frames of a component: one grid, or every frame of a series.
    fn frames(t: &Terrain) -> Vec<&AscGrid> {
        match (t, t.series()) {
            (_, Some(s)) => s.frames().iter().map(|g| &**g).collect(),
            (Terrain::Grid(g), None) => vec![&**g],
            _ => Vec::new(),
        }
    }

    /// The fastest cell over every frame: its speed (units/s) and centre.
    pub fn fastest(&self) -> (f64, Vec2) {
        let mut best = (0.0, Vec2::zeros());
        for (u, v) in Self::frames(&self.u).into_iter().zip(Self::frames(&self.v)) {
            for j in 0..u.nrows {
                for i in 0..u.ncols {
                    let (Some(a), Some(b)) = (u.get(i, j), v.get(i, j)) else {
                        continue;
                    };
                    let speed = (a * a + b * b).sqrt() * self.scale.abs();
                    if speed > best.0 {
                        best = (speed, u.cell_center(i, j));
                    }
                }
            }
        }
        best
    }
}

/// Why a scenario's current grids cannot be used; each names its key.
#[derive(Debug, thiserror::Error)]
pub enum CurrentGridError {
    #[error("current.grid.{component}: {source}")]
    Load {
        component: &'static str,
        source: GridError,
    },
    #[error(
        "current.grid: the u and v grids differ in shape ({u} against {v}); \
         they must have the same cells"
    )]
    Shape { u: String, v: String },
    #[error(
        "current.grid: a current of {speed} units/s at ({x}, {y}) is not slower than the \
         vehicles (vehicle.v_max = {v_max}): they could not make way against it"
    )]
    TooFast {
        speed: f64,
        x: f64,
        y: f64,
        v_max: f64,
    },
}

/// Current grids loaded in this process, by their configuration: every
/// entry point loads (and checks) them with [`load_grids`] before a world
/// is built, so that [`Current::new`] finds them here.
static LOADED: Mutex<Vec<(GridCurrent, Arc<CurrentGrids>)>> = Mutex::new(Vec::new());

fn shape(g: &AscGrid, frames: usize) -> String {
    format!(
        "{} x {} cells of {} from ({}, {}), {frames} time step(s)",
        g.ncols, g.nrows, g.cellsize, g.x0, g.y0
    )
}

/// Loads the current grids of `cfg` (paths relative to `base` unless
/// absolute; grids in longitude and latitude go onto the tangent plane at
/// `origin`, the terrain's), checks that the two have the same cells and
/// that the current is slower than `v_max` everywhere, and keeps them for
/// [`Current::new`]. `Ok(None)` without grids.
pub fn load_grids(
    cfg: &CurrentConfig,
    base: &Path,
    origin: Option<[f64; 2]>,
    v_max: f64,
) -> Result<Option<Arc<CurrentGrids>>, CurrentGridError> {
    let Some(g) = &cfg.grid else {
        return Ok(None);
    };
    let load = |component: &'static str, file: &str, var: &Option<String>| {
        let tc = TerrainConfig {
            kind: TerrainKind::Grid,
            file: Some(file.to_string()),
            origin,
            var: var.clone(),
            depth: g.depth,
            ..TerrainConfig::default()
        };
        match crate::terrain::load_terrain(&tc, base) {
            Ok(t) if t.tangent_plane().is_some() && origin.is_none() => {
                Err(CurrentGridError::Load {
                    component,
                    source: GridError::Geographic {
                        path: file.to_string(),
                        reason: "a grid in longitude and latitude needs terrain.origin, \
                                 the tangent plane it and the terrain are put on"
                            .into(),
                    },
                })
            }
            Ok(t) => Ok(t),
            Err(source) => Err(CurrentGridError::Load { component, source }),
        }
    };
    let (u, v) = (load("u", &g.u, &g.u_var)?, load("v", &g.v, &g.v_var)?);
    let (fu, fv) = (CurrentGrids::frames(&u), CurrentGrids::frames(&v));
    let same = fu.len() == fv.len()
        && u.series().map(|s| s.times()) == v.series().map(|s| s.times())
        && fu.iter().zip(&fv).all(|(u, v)| {
            u.ncols == v.ncols
                && u.nrows == v.nrows
                && u.cellsize == v.cellsize
                && u.x0 == v.x0
                && u.y0 == v.y0
        });
    if !same {
        return Err(CurrentGridError::Shape {
            u: shape(fu[0], fu.len()),
            v: shape(fv[0], fv.len()),
        });
    }
    let grids = Arc::new(CurrentGrids {
        u,
        v,
        scale: g.scale,
    });
    let (fastest, at) = grids.fastest();
    let rest = CurrentConfig {
        grid: None,
        ..cfg.clone()
    }
    .max_speed();
    if fastest + rest >= v_max {
        return Err(CurrentGridError::TooFast {
            speed: fastest + rest,
            x: at.x,
            y: at.y,
            v_max,
        });
    }
    let mut loaded = LOADED.lock().unwrap_or_else(|e| e.into_inner());
    loaded.retain(|(k, _)| k != g);
    loaded.push((g.clone(), grids.clone()));
    Ok(Some(grids))
}

/// [`load_grids`] for a scenario's current, if it has one: what every
/// entry point calls before it builds a world (grids on the terrain's
/// plane, slower than the scenario's vehicles).
pub fn load_scenario_grids(
    sc: &fleet_common::scenario::Scenario,
    base: &Path,
) -> Result<(), CurrentGridError> {
    if let Some(c) = &sc.current {
        load_grids(c, base, sc.terrain.origin, sc.vehicle.v_max)?;
    }
    Ok(())
}

/// The grids [`load_grids`] loaded for `g`.
fn loaded(g: &GridCurrent) -> Option<Arc<CurrentGrids>> {
    let loaded = LOADED.lock().unwrap_or_else(|e| e.into_inner());
    loaded.iter().find(|(k, _)| k == g).map(|(_, v)| v.clone())
}

/// A current ready to evaluate.
#[derive(Debug, Clone, PartialEq)]
pub struct Current {
    cfg: CurrentConfig,
    grids: Option<Arc<CurrentGrids>>,
}

impl Current {
    /// The current of `cfg`. Its grids, if any, must have been loaded by
    /// [`load_grids`] in this process (every entry point does, and reports
    /// a grid that cannot be used as an error there).
    pub fn new(cfg: &CurrentConfig) -> Self {
        let grids = cfg.grid.as_ref().map(|g| {
            loaded(g).unwrap_or_else(|| {
                panic!(
                    "the current grids {} and {} were not loaded: call \
                     fleet_world::current::load_grids before building the world",
                    g.u, g.v
                )
            })
        });
        Current {
            cfg: cfg.clone(),
            grids,
        }
    }

    /// True when the current depends on the position (vortex, shear or
    /// grids).
    pub fn is_spatial(&self) -> bool {
        self.cfg.vortex.is_some() || self.cfg.shear.is_some() || self.grids.is_some()
    }

    /// The spatially uniform part (steady plus tidal) at time `t`.
    pub fn uniform_at(&self, t: f64) -> Vec2 {
        let [u, v] = self.cfg.velocity;
        let mut c = v2(u, v);
        if let Some(td) = &self.cfg.tidal {
            let s = td.amplitude * (TAU * t / td.period + td.phase).cos();
            c += v2(td.direction.cos(), td.direction.sin()) * s;
        }
        c
    }

    /// Exact integral of the uniform part over `[t, t + dt]`.
    pub fn uniform_displacement(&self, t: f64, dt: f64) -> Vec2 {
        let [u, v] = self.cfg.velocity;
        let mut d = v2(u, v) * dt;
        if let Some(td) = &self.cfg.tidal {
            let w = TAU / td.period;
            let a = w * t + td.phase;
            // ∫ cos(w s + φ) ds = (sin(w(t+dt) + φ) - sin(w t + φ)) / w,
            // written with a difference of sines that keeps its precision
            // for small w dt: 2 cos(a + w dt/2) sin(w dt/2) / w.
            let h = 0.5 * w * dt;
            let s = td.amplitude * 2.0 * (a + h).cos() * h.sin() / w;
            d += v2(td.direction.cos(), td.direction.sin()) * s;
        }
        d
    }

    /// The spatial part without the grids (vortex plus shear) at `p`.
    pub fn spatial_at(&self, p: Vec2) -> Vec2 {
        let mut c = Vec2::zeros();
        if let Some(w) = &self.cfg.vortex {
            let d = p - v2(w.centre[0], w.centre[1]);
            let r2 = d.norm_squared();
            if r2 > 0.0 {
                // u_θ / r = speed · r_m (1 - e^{-α r²/r_m²}) / (r² (1 - e^{-α}))
                let rm = w.radius;
                let a = LAMB_OSEEN_ALPHA;
                let k = w.speed * rm * -(-a * r2 / (rm * rm)).exp_m1() / (r2 * -(-a).exp_m1());
                c += v2(-d.y, d.x) * k;
            }
        }
        if let Some(s) = &self.cfg.shear {
            let dir = v2(s.direction.cos(), s.direction.sin());
            let n = v2(-dir.y, dir.x);
            let eta = (p - v2(s.centre[0], s.centre[1])).dot(&n);
            c += dir * (s.speed * (eta / s.width).tanh());
        }
        c
    }

    /// The current at `p`, time `t`.
    pub fn at(&self, p: Vec2, t: f64) -> Vec2 {
        let mut s = self.spatial_at(p);
        if let Some(g) = &self.grids {
            s += g.at(p, t);
        }
        self.uniform_at(t) + s
    }

    /// One tick of `dt` from time `t` with `(v, ω)` held.
    pub fn step(&self, p: Pose, v: f64, omega: f64, t: f64, dt: f64) -> Pose {
        let still = step_exact(p, v, omega, dt);
        let z = if !self.is_spatial() {
            self.uniform_displacement(t, dt)
        } else {
            let p0 = v2(p.x, p.y);
            let half = step_exact(p, v, omega, 0.5 * dt);
            let a_half = v2(half.x, half.y) - p0;
            let a_full = v2(still.x, still.y) - p0;
            let h = 0.5 * dt;
            let k1 = self.at(p0, t);
            let k2 = self.at(p0 + a_half + k1 * h, t + h);
            let k3 = self.at(p0 + a_half + k2 * h, t + h);
            let k4 = self.at(p0 + a_full + k3 * dt, t + dt);
            (k1 + (k2 + k3) * 2.0 + k4) * (dt / 6.0)
        };
        Pose {
            x: still.x + z.x,
            y: still.y + z.y,
            theta: still.theta,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fleet_common::scenario::{ShearCurrent, TidalCurrent, VortexCurrent};

    fn cfg() -> CurrentConfig {
        CurrentConfig::default()
    }

    #[test]
    fn vortex_peaks_at_its_radius() {
        let c = Current::new(&CurrentConfig {
            vortex: Some(VortexCurrent {
                centre: [10.0, -5.0],
                speed: 30.0,
                radius: 200.0,
            }),
            ..cfg()
        });
        let speed = |r: f64| c.spatial_at(v2(10.0 + r, -5.0)).norm();
        assert!((speed(200.0) - 30.0).abs() < 1e-9);
        assert!(speed(190.0) < 30.0 && speed(210.0) < 30.0);
        assert_eq!(speed(0.0), 0.0);
        // Counter-clockwise: at +x of the centre the flow is +y.
        assert!(c.spatial_at(v2(110.0, -5.0)).y > 0.0);
        // Far out it falls off as 1/r.
        assert!((speed(20_000.0) * 20_000.0 / (speed(40_000.0) * 40_000.0) - 1.0).abs() < 1e-6);
    }

    #[test]
    fn shear_flows_both_ways() {
        let c = Current::new(&CurrentConfig {
            shear: Some(ShearCurrent {
                direction: 0.0,
                speed: 20.0,
                centre: [0.0, 0.0],
                width: 50.0,
            }),
            ..cfg()
        });
        assert!((c.spatial_at(v2(3.0, 1e4)).x - 20.0).abs() < 1e-9);
        assert!((c.spatial_at(v2(3.0, -1e4)).x + 20.0).abs() < 1e-9);
        assert_eq!(c.spatial_at(v2(7.0, 0.0)).x, 0.0);
    }

    #[test]
    fn tidal_displacement_is_the_integral_of_the_speed() {
        let c = Current::new(&CurrentConfig {
            tidal: Some(TidalCurrent {
                direction: 0.7,
                amplitude: 120.0,
                period: 20.0,
                phase: 0.3,
            }),
            ..cfg()
        });
        // Over whole periods the tide carries nothing.
        assert!(c.uniform_displacement(3.0, 40.0).norm() < 1e-9);
        // Many small exact steps add up to one big one.
        let one = c.uniform_displacement(1.0, 7.0);
        let many: Vec2 = (0..7000)
            .map(|k| c.uniform_displacement(1.0 + k as f64 * 1e-3, 1e-3))
            .sum();
        assert!((one - many).norm() < 1e-9, "{one:?} {many:?}");
    }
}
