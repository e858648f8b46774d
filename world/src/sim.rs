//! The world's state for a run: terrain, every vehicle's pose, who is
//! alive. Truth out, commands in, exact integration per tick.

use crate::asc::{AscGrid, GridError};
use crate::current::Current;
use crate::dynamics::{step_exact, Limits, Pose};
use crate::geotiff;
use crate::motion::FieldMotion;
use crate::terrain::{Rugged, Terrain};
use fleet_common::geom::v2;
use fleet_common::rng::Rng;
use fleet_common::scenario::{Scenario, ScenarioError, TerrainConfig, TerrainKind};
use std::path::Path;
use std::sync::Arc;

/// Stream tag of the start placement draws.
const PLACEMENT_STREAM: u64 = 0x504c_4143_4500;

/// Builds the terrain a scenario names. A grid file path is taken relative
/// to `base_dir` unless absolute; a `.tif`/`.tiff` file is read as a
/// GeoTIFF, anything else as an ESRI ASCII grid. `terrain.scale` and
/// `terrain.offset` are applied to its values (identity by default).
pub fn load_terrain(cfg: &TerrainConfig, base_dir: &Path) -> Result<Terrain, GridError> {
    let t = match cfg.kind {
        TerrainKind::Hills => Terrain::Hills,
        TerrainKind::Rugged => Terrain::Rugged(Rugged::new(
            cfg.rugged_seed,
            cfg.rugged_amplitude,
            cfg.rugged_cell,
        )),
        TerrainKind::Grid => {
            let file = cfg.file.as_deref().unwrap_or("");
            let p = Path::new(file);
            let p = if p.is_absolute() {
                p.to_path_buf()
            } else {
                base_dir.join(p)
            };
            let grid = if geotiff::is_geotiff_path(&p) {
                geotiff::load(&p)?.grid
            } else {
                AscGrid::load(&p)?
            };
            Terrain::Grid(Arc::new(grid))
        }
    };
    Ok(t.affine(cfg.scale, cfg.offset))
}

/// Start poses: N positions uniform in the disc of radius `start.spread`
/// around `start.centre`, headings uniform in (-π, π], from the seed.
pub fn initial_poses(sc: &Scenario) -> Vec<Pose> {
    let mut rng = Rng::new(sc.seed, PLACEMENT_STREAM);
    let c = v2(sc.start.centre[0], sc.start.centre[1]);
    (0..sc.vehicles)
        .map(|_| {
            let r = sc.start.spread * rng.uniform().sqrt();
            let a = rng.range(-std::f64::consts::PI, std::f64::consts::PI);
            let th = rng.range(-std::f64::consts::PI, std::f64::consts::PI);
            Pose {
                x: c.x + r * a.cos(),
                y: c.y + r * a.sin(),
                theta: th,
            }
        })
        .collect()
}

/// Checks that every start position has a reading (inside the terrain and
/// not on land); the error names `start.centre`.
pub fn check_start(sc: &Scenario, terrain: &Terrain) -> Result<(), ScenarioError> {
    for (i, p) in initial_poses(sc).iter().enumerate() {
        if terrain.value(v2(p.x, p.y)).is_none() {
            let b = terrain.bounds();
            return Err(ScenarioError::Invalid {
                key: "start.centre".into(),
                reason: format!(
                    "vehicle {i} would start at ({:.1}, {:.1}), outside the terrain or on land \
                     (terrain `{}` spans x {:.1}..{:.1}, y {:.1}..{:.1})",
                    p.x,
                    p.y,
                    terrain.name(),
                    b.min.x,
                    b.max.x,
                    b.min.y,
                    b.max.y
                ),
            });
        }
    }
    Ok(())
}

/// The world of one run.
#[derive(Debug, Clone)]
pub struct World {
    pub terrain: Terrain,
    pub poses: Vec<Pose>,
    pub alive: Vec<bool>,
    /// Last applied command per vehicle.
    pub applied: Vec<(f64, f64)>,
    limits: Limits,
    dt: f64,
    /// The current the vehicles drift in (None: still water).
    current: Option<Current>,
    /// The field's motion (None: frozen).
    motion: Option<FieldMotion>,
    /// Ticks integrated so far: the world's time is `steps · dt`.
    steps: u64,
}

impl World {
    pub fn new(sc: &Scenario, terrain: Terrain) -> Self {
        let poses = initial_poses(sc);
        let n = poses.len();
        World {
            terrain,
            poses,
            alive: vec![true; n],
            applied: vec![(0.0, 0.0); n],
            limits: Limits {
                v_max: sc.vehicle.v_max,
                omega_max: sc.vehicle.omega_max,
                allow_reverse: sc.vehicle.allow_reverse,
            },
            dt: sc.dt,
            current: sc.current.as_ref().map(Current::new),
            motion: sc.field_motion.as_ref().map(FieldMotion::new),
            steps: 0,
        }
    }

    /// The current the vehicles drift in, if any.
    pub fn current(&self) -> Option<&Current> {
        self.current.as_ref()
    }

    /// The world's time, s.
    pub fn time(&self) -> f64 {
        self.steps as f64 * self.dt
    }

    /// The field value at vehicle i (None on land or outside the terrain).
    pub fn reading(&self, i: usize) -> Option<f64> {
        let p = v2(self.poses[i].x, self.poses[i].y);
        match &self.motion {
            None => self.terrain.value(p),
            Some(m) => self.terrain.value(m.to_field(p, self.time())),
        }
    }

    /// Integrates one tick. `commands[i]` is None for a vehicle that sent
    /// none: it is inert (no thrust, no turn).
    pub fn step(&mut self, commands: &[Option<(f64, f64)>]) {
        let t = self.time();
        for (i, pose) in self.poses.iter_mut().enumerate() {
            let (v, w) = match commands.get(i).copied().flatten() {
                Some((v, w)) => self.limits.apply(v, w),
                None => (0.0, 0.0),
            };
            self.applied[i] = (v, w);
            *pose = match &self.current {
                None => step_exact(*pose, v, w, self.dt),
                Some(c) => c.step(*pose, v, w, t, self.dt),
            };
        }
        self.steps += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn placement_is_seeded_and_inside_the_disc() {
        let sc = Scenario::default();
        let a = initial_poses(&sc);
        assert_eq!(a, initial_poses(&sc));
        let mut other = sc.clone();
        other.seed = 2;
        assert_ne!(a, initial_poses(&other));
        for p in &a {
            let d = ((p.x + 2300.0).powi(2) + (p.y + 1100.0).powi(2)).sqrt();
            assert!(d <= 200.0);
        }
    }

    #[test]
    fn start_outside_the_terrain_names_the_key() {
        let mut sc = Scenario::default();
        sc.start.centre = [50_000.0, 0.0];
        let err = check_start(&sc, &Terrain::Hills).unwrap_err();
        assert!(err.to_string().contains("start.centre"), "{err}");
        assert!(check_start(&Scenario::default(), &Terrain::Hills).is_ok());
    }
}
