//! A survey's plan, made before any process starts: its ladder resolved
//! against the field and put in visiting order, its region, and a
//! lawnmower's lane spacing, all written into the scenario the processes
//! read (so every mode flies the same survey).

use crate::options::UsageError;
use fleet_common::geom::v2;
use fleet_common::scenario::{LevelsConfig, Pattern, Scenario};
use fleet_survey::ladder::{self, Levels};
use fleet_world::metrics::TrueIsocline;
use fleet_world::Terrain;

/// Fills in the scenario's survey: its levels as a list in visiting order
/// (the first becomes the scenario's `level`, where the fleet starts), its
/// region, and a lawnmower's lane spacing. Errors name the key.
pub(crate) fn plan(sc: &mut Scenario, terrain: &Terrain) -> Result<(), UsageError> {
    let Some(s) = sc.survey.as_mut() else {
        return Ok(());
    };
    let range = fleet_world::sim::value_range(terrain).ok_or_else(|| {
        UsageError("survey: the terrain has no value anywhere (all land?)".into())
    })?;
    let levels = match &s.levels {
        LevelsConfig::List(v) => Levels::List(v.clone()),
        LevelsConfig::Range { from, to, step } => Levels::Range {
            from: *from,
            to: *to,
            step: *step,
        },
        LevelsConfig::Resolution { resolution } => Levels::Resolution {
            vertical: *resolution,
        },
    };
    let resolved =
        ladder::resolve(&levels, range).map_err(|e| UsageError(format!("survey.levels: {e}")))?;
    let start = v2(sc.start.centre[0], sc.start.centre[1]);
    let start_value = terrain.value(start).unwrap_or(0.5 * (range.0 + range.1));
    let ordered = ladder::order(&resolved, start_value);
    s.levels = LevelsConfig::List(ordered.clone());
    sc.level = ordered[0];
    let r_p = sc.formation.radius;
    let s = sc.survey.as_mut().expect("checked above");
    if s.region.is_none() {
        s.region = Some(default_region(terrain, &ordered, r_p)?);
    }
    if s.pattern == Pattern::Lawnmower {
        // A vehicle keeps a fifth of r_P clear of land.
        let margin = r_p / 5.0;
        if s.lane_spacing.is_none() {
            s.lane_spacing = Some(match s.match_path_km {
                Some(km) => {
                    super::lanes::spacing_for_path(s, sc.vehicles, terrain, margin, km * 1000.0)?
                }
                None => r_p,
            });
        }
        let spacing = s.lane_spacing.expect("filled in above");
        s.lanes = super::lanes::plan(s, sc.vehicles, spacing, terrain, margin)?;
    }
    Ok(())
}

/// The region both patterns are judged over: the bounding box of the
/// ladder's true isolines grown by r_P, within the terrain (the box a
/// hydrographer who knew roughly where the contours run would draw).
fn default_region(terrain: &Terrain, levels: &[f64], r_p: f64) -> Result<[f64; 4], UsageError> {
    let mut b: Option<[f64; 4]> = None;
    for &level in levels {
        let truth = TrueIsocline::extract(terrain, level);
        for p in truth.index.lines().iter().flat_map(|l| &l.points) {
            let e = b.get_or_insert([p.x, p.y, p.x, p.y]);
            *e = [e[0].min(p.x), e[1].min(p.y), e[2].max(p.x), e[3].max(p.y)];
        }
    }
    let [x0, y0, x1, y1] = b.ok_or_else(|| {
        UsageError("survey.levels: none of the levels has an isoline on the terrain".into())
    })?;
    let t = terrain.bounds();
    Ok([
        (x0 - r_p).max(t.min.x),
        (y0 - r_p).max(t.min.y),
        (x1 + r_p).min(t.max.x),
        (y1 + r_p).min(t.max.y),
    ])
}
