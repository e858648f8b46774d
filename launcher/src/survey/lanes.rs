//! A lawnmower's lanes over the water of its region: the boustrophedon of
//! the survey crate's plan, each lane and turn cut where it meets land (a
//! survey planner knows the coast), so no vehicle is sent up a beach; and
//! the lane spacing that spends a given path over that water.

use crate::options::UsageError;
use fleet_common::geom::Vec2;
use fleet_common::scenario::{LaneLayout, SurveyConfig};
use fleet_survey::lawnmower::{self, Layout, Region};
use fleet_world::Terrain;

/// The strips' waypoints for lanes `spacing` apart, cut to water that a
/// vehicle keeps `margin` clear of land in.
pub(crate) fn plan(
    s: &SurveyConfig,
    vehicles: usize,
    spacing: f64,
    terrain: &Terrain,
    margin: f64,
) -> Result<Vec<Vec<[f64; 2]>>, UsageError> {
    let [x0, y0, x1, y1] = s.region.expect("the region is filled in first");
    let region = Region {
        x0,
        y0,
        x1,
        y1,
        angle: s.lane_angle,
    };
    let layout = match s.layout {
        LaneLayout::OneLaneEach => Layout::OneLaneEach,
        LaneLayout::LineAbreast => Layout::LineAbreast,
    };
    let plan = lawnmower::plan(&region, vehicles, spacing, layout)
        .map_err(|e| UsageError(format!("survey.lane_spacing: {e}")))?;
    Ok(plan
        .paths
        .iter()
        .map(|p| in_water(p, terrain, margin))
        .collect())
}

/// The total length of the strips, metres.
pub(crate) fn length(paths: &[Vec<[f64; 2]>]) -> f64 {
    paths.iter().map(|p| lawnmower::polyline_length(p)).sum()
}

/// The lane spacing whose strips over water are `target` metres long in
/// all (bisection on the spacing's logarithm: the length only falls as
/// the spacing grows, up to a lane's rounding).
pub(crate) fn spacing_for_path(
    s: &SurveyConfig,
    vehicles: usize,
    terrain: &Terrain,
    margin: f64,
    target: f64,
) -> Result<f64, UsageError> {
    let [x0, y0, x1, y1] = s.region.expect("the region is filled in first");
    let span = (x1 - x0).hypot(y1 - y0);
    let (mut lo, mut hi) = ((span / 5000.0).ln(), span.ln());
    let at = |ln_s: f64| plan(s, vehicles, ln_s.exp(), terrain, margin).map(|p| length(&p));
    if at(lo)? < target {
        return Err(UsageError(format!(
            "survey.match_path_km: {:.1} km is more than the finest lanes over the region's \
             water ({:.1} km)",
            target / 1000.0,
            at(lo)? / 1000.0
        )));
    }
    for _ in 0..40 {
        let mid = 0.5 * (lo + hi);
        if at(mid)? > target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ok(hi.exp())
}

/// The parts of `path` (a polyline) in water with `margin` to spare,
/// sampled every `margin`, in order: a vehicle flies each in-water run
/// and crosses straight from one run's end to the next one's start.
fn in_water(path: &[[f64; 2]], terrain: &Terrain, margin: f64) -> Vec<[f64; 2]> {
    let wet = |p: Vec2| {
        terrain.in_water(p)
            && [(1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0)]
                .iter()
                .all(|&(dx, dy)| terrain.in_water(p + Vec2::new(dx, dy) * margin))
    };
    let mut out: Vec<[f64; 2]> = Vec::new();
    for w in path.windows(2) {
        let (a, b) = (Vec2::new(w[0][0], w[0][1]), Vec2::new(w[1][0], w[1][1]));
        let n = ((b - a).norm() / margin).ceil().max(1.0) as usize;
        let mut run: Option<(Vec2, Vec2)> = None;
        for k in 0..=n {
            let p = a + (b - a) * (k as f64 / n as f64);
            match (wet(p), &mut run) {
                (true, Some((_, end))) => *end = p,
                (true, None) => run = Some((p, p)),
                (false, Some(r)) => {
                    push_run(&mut out, *r);
                    run = None;
                }
                (false, None) => {}
            }
        }
        if let Some(r) = run {
            push_run(&mut out, r);
        }
    }
    out
}

/// Appends a run's ends, joining it to the previous run where they meet.
fn push_run(out: &mut Vec<[f64; 2]>, (a, b): (Vec2, Vec2)) {
    let (a, b) = ([a.x, a.y], [b.x, b.y]);
    if out.last() != Some(&a) {
        out.push(a);
    }
    if b != a {
        out.push(b);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fleet_world::terrain::AscGrid;

    /// A lane across an island is cut at the island's coast (with the
    /// margin), and the strips over open water are the plan's own.
    #[test]
    fn lanes_are_cut_where_they_meet_land() {
        // 20 x 10 cells of 10 m, land (NODATA) in columns 8..12.
        let mut text = String::from(
            "ncols 20\nnrows 10\nxllcorner 0\nyllcorner 0\ncellsize 10\nNODATA_value -9999\n",
        );
        for _ in 0..10 {
            let row: Vec<&str> = (0..20)
                .map(|c| if (8..12).contains(&c) { "-9999" } else { "-50" })
                .collect();
            text.push_str(&row.join(" "));
            text.push('\n');
        }
        let terrain = Terrain::Grid(std::sync::Arc::new(
            AscGrid::parse(&text, "island").unwrap(),
        ));
        let s = SurveyConfig {
            region: Some([10.0, 10.0, 190.0, 90.0]),
            ..SurveyConfig::default()
        };
        let paths = plan(&s, 1, 40.0, &terrain, 5.0).unwrap();
        let p = &paths[0];
        // No waypoint on land, nor within the margin of it.
        for q in p {
            for (dx, dy) in [(0.0, 0.0), (5.0, 0.0), (-5.0, 0.0), (0.0, 5.0), (0.0, -5.0)] {
                let at = Vec2::new(q[0] + dx, q[1] + dy);
                assert!(terrain.in_water(at), "{q:?} is by the island");
            }
        }
        // Each lane jumps the island: a step from west of it to east of it
        // (or back) along the same lane.
        let jumps = p
            .windows(2)
            .filter(|w| w[0][1] == w[1][1] && (w[0][0] - 100.0) * (w[1][0] - 100.0) < 0.0)
            .count();
        assert_eq!(jumps, 2, "{p:?}");
        let open = in_water(&[[10.0, 50.0], [60.0, 50.0]], &terrain, 5.0);
        assert_eq!(open, vec![[10.0, 50.0], [60.0, 50.0]]);
        assert!(length(&paths) < 2.0 * 180.0 + 80.0);
    }
}
