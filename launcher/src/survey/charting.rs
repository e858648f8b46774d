//! Each level's chart: the charted isoline (the contour of the map; for an
//! isocline survey only where the fleet went, within r_P of the centre's
//! path while it tracked that level, for the chart is the fleet's estimate
//! along its track) and how far it is from the true isoline.
//!
//! An isocline survey reaches only the connected pieces of a level's true
//! isoline that its track touched: their length is the level's
//! *reachable* length, the chart's mean and Hausdorff distances are to
//! them, and `reachable_charted_fraction` is the share of them charted
//! within r_P / 10. `charted_fraction` is the share of the whole true
//! isoline in the region, pieces never visited included. A lawnmower's
//! chart is of the whole region: every piece is reachable.

use super::products::OutputGrid;
use fleet_common::geom::Vec2;
use fleet_common::rundir::{FormationRecord, LevelChart};
use fleet_survey::chart::{self, ChartAccuracy, SegmentIndex};
use fleet_survey::contour::contour;
use fleet_survey::grid::Grid;
use fleet_world::contour::Polyline;
use fleet_world::metrics::{reachable_stretch, TrueIsocline};
use fleet_world::Terrain;

/// What a level is judged against.
pub(crate) struct Judge<'a> {
    pub(crate) out: &'a OutputGrid,
    /// The map the charts are drawn from ([`super::products::chart_map`]).
    pub(crate) chart: &'a Grid,
    pub(crate) terrain: &'a Terrain,
    pub(crate) region: [f64; 4],
    pub(crate) r_p: f64,
    pub(crate) rows: &'a [FormationRecord],
}

/// A level's chart, in the file's units (for `chart.geojson`), and its
/// row of the summary. `tracked`: an isocline survey that reached this
/// level (its chart is cut to the track); `None`: a lawnmower's (the
/// whole contour of its map).
pub(crate) fn chart_level(
    j: &Judge,
    level: f64,
    tracked: Option<bool>,
) -> (Vec<Vec<[f64; 2]>>, LevelChart) {
    let own: Vec<&FormationRecord> = j
        .rows
        .iter()
        .filter(|r| r.survey.is_some_and(|s| s.level == level) && r.phase == 2)
        .collect();
    let path: Vec<Vec2> = match tracked {
        Some(true) => own
            .iter()
            .map(|r| Vec2::new(r.centroid.0, r.centroid.1))
            .collect(),
        _ => Vec::new(),
    };
    let lines = contour(j.chart, level);
    let charted = match tracked {
        None => lines,
        Some(_) => near_track(&lines, &path, j.r_p),
    };
    let truth = TrueIsocline::extract(j.terrain, level);
    let all = lines_of(&truth, |_| true);
    let piece = tracked_piece(&truth, j.terrain, &path, j.r_p);
    let reachable = match tracked {
        None => all.clone(),
        Some(_) => polylines(piece.as_slice()),
    };
    let reach = accuracy(j, &charted, &reachable);
    let whole = accuracy(j, &charted, &all);
    let (coverage, tracking_rms) = tracking(&truth, piece.as_ref(), &path, j.r_p);
    let r_p = j.r_p;
    let chart = LevelChart {
        level,
        mean_error: reach.mean_error,
        mean_error_rel: reach.mean_error.map(|e| e / r_p),
        hausdorff: reach.hausdorff,
        hausdorff_rel: reach.hausdorff.map(|e| e / r_p),
        charted_fraction: whole.charted_fraction,
        true_length: whole.true_length,
        reachable_length: reach.true_length,
        reachable_charted_fraction: reach.charted_fraction,
        coverage,
        tracked_from_s: (!path.is_empty())
            .then(|| own.first().map(|r| r.t))
            .flatten(),
        tracked_to_s: (!path.is_empty())
            .then(|| own.last().map(|r| r.t))
            .flatten(),
        tracking_rms,
        tracking_rms_rel: tracking_rms.map(|e| e / r_p),
    };
    let file = charted.iter().map(|l| j.out.to_file(l)).collect();
    (file, chart)
}

/// The pieces of the contour within r_P of the track.
fn near_track(lines: &[Vec<[f64; 2]>], path: &[Vec2], r_p: f64) -> Vec<Vec<[f64; 2]>> {
    let track = SegmentIndex::new(&[path.iter().map(|p| [p.x, p.y]).collect()]);
    let mut out = Vec::new();
    for line in lines {
        let mut piece = Vec::new();
        for &p in line {
            if track.distance(p).is_some_and(|d| d <= r_p) {
                piece.push(p);
            } else if !piece.is_empty() {
                keep(&mut out, std::mem::take(&mut piece));
            }
        }
        keep(&mut out, piece);
    }
    out
}

/// The piece of the true isoline the fleet tracked: the polyline nearest
/// the centre at first contact (within 5 % of r_P), cut to the stretch a
/// formation reaches from there in water; `None` without contact.
fn tracked_piece(
    truth: &TrueIsocline,
    terrain: &Terrain,
    path: &[Vec2],
    r_p: f64,
) -> Option<Polyline> {
    let &from = path
        .iter()
        .find(|&&p| truth.index.distance(p) <= 0.05 * r_p)?;
    let (_, k, _) = truth.index.nearest(from)?;
    let line = &truth.lines()[k];
    Some(reachable_stretch(line, terrain, r_p, from).unwrap_or_else(|| line.clone()))
}

/// Keeps a piece of at least one segment.
fn keep(out: &mut Vec<Vec<[f64; 2]>>, piece: Vec<[f64; 2]>) {
    if piece.len() >= 2 {
        out.push(piece);
    }
}

/// The true isoline's polylines that `pick` takes, closed ones repeating
/// their first point.
/// The true isoline of `level`, closed polylines repeating their first
/// point.
pub(crate) fn true_lines(terrain: &Terrain, level: f64) -> Vec<Vec<[f64; 2]>> {
    lines_of(&TrueIsocline::extract(terrain, level), |_| true)
}

pub(crate) fn lines_of(
    truth: &TrueIsocline,
    pick: impl Fn(&Polyline) -> bool,
) -> Vec<Vec<[f64; 2]>> {
    let picked: Vec<Polyline> = truth.lines().iter().filter(|l| pick(l)).cloned().collect();
    polylines(&picked)
}

/// Polylines as point lists, closed ones repeating their first point.
fn polylines(lines: &[Polyline]) -> Vec<Vec<[f64; 2]>> {
    lines
        .iter()
        .map(|l| {
            let mut v: Vec<[f64; 2]> = l.points.iter().map(|p| [p.x, p.y]).collect();
            if l.closed {
                if let Some(&first) = v.first() {
                    v.push(first);
                }
            }
            v
        })
        .collect()
}

/// The chart against `truth` over the region, tolerance r_P / 10.
fn accuracy(j: &Judge, charted: &[Vec<[f64; 2]>], truth: &[Vec<[f64; 2]>]) -> ChartAccuracy {
    let [x0, y0, x1, y1] = j.region;
    let inside = |x: f64, y: f64| x >= x0 && x <= x1 && y >= y0 && y <= y1;
    let step = (j.chart.spec().dx / 2.0).max(j.r_p / 50.0);
    chart::accuracy(charted, truth, step, j.r_p / 10.0, inside).unwrap_or(ChartAccuracy {
        mean_error: None,
        hausdorff: None,
        charted_fraction: None,
        charted_length: 0.0,
        true_length: 0.0,
    })
}

/// The share of the tracked piece of the isoline within r_P of the
/// centre's path (the coverage of a single isocline's run, of the piece
/// reached), and the RMS distance of the centre to the true isoline from
/// first contact (within 5 % of r_P, as the world's metrics count it: the
/// climb to the level is a transit, not tracking). Both `None` without
/// contact.
fn tracking(
    truth: &TrueIsocline,
    piece: Option<&Polyline>,
    path: &[Vec2],
    r_p: f64,
) -> (Option<f64>, Option<f64>) {
    let Some(piece) = piece else {
        return (None, None);
    };
    let coverage = Some(fleet_world::contour::coverage(piece, path, r_p));
    let d: Vec<f64> = path
        .iter()
        .map(|&p| truth.index.distance(p))
        .filter(|d| d.is_finite())
        .skip_while(|&d| d > 0.05 * r_p)
        .collect();
    let rms =
        (!d.is_empty()).then(|| (d.iter().map(|x| x * x).sum::<f64>() / d.len() as f64).sqrt());
    (coverage, rms)
}
