//! How well a map matches the true field, cell by cell.

use crate::grid::{Grid, GridSpec};
use thiserror::Error;

#[cfg(test)]
mod tests;

/// IHO S-44 Order 1a: the fixed part `a` of the total vertical uncertainty
/// (m).
pub const IHO_1A_A: f64 = 0.5;
/// IHO S-44 Order 1a: the depth-dependent factor `b` of the total vertical
/// uncertainty (dimensionless).
pub const IHO_1A_B: f64 = 0.013;

/// Why two grids could not be compared.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum MetricsError {
    /// The map and the truth are on different grids.
    #[error(
        "the map's grid {map:?} differs from the truth's {truth:?}: \
         sample both on the same GridSpec"
    )]
    SpecMismatch {
        /// The map's spec.
        map: GridSpec,
        /// The truth's spec.
        truth: GridSpec,
    },
}

/// Errors of a map against the truth over a region (see [`map_errors`]);
/// values in field units unless said otherwise.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MapErrors {
    /// Root-mean-square error `√(Σ eᵢ² / n)` over the compared cells, with
    /// `eᵢ = map − truth`.
    pub rmse: Option<f64>,
    /// `rmse / (max − min)` of the truth over the region's cells
    /// (dimensionless); `None` for a flat truth.
    pub rmse_rel: Option<f64>,
    /// 95th percentile of `|eᵢ|` (nearest rank: the `⌈0.95·n⌉`-th smallest).
    pub p95: Option<f64>,
    /// RMSE over the compared cells among the steepest half of the region's
    /// cells, ranked by the true gradient magnitude `|∇truth|`.
    pub steep_rmse: Option<f64>,
    /// For depth grids: the fraction (0–1) of compared cells whose error is
    /// within IHO S-44 Order 1a's total vertical uncertainty,
    /// `|eᵢ| ≤ √(a² + (b·d)²)` with `a` = [`IHO_1A_A`] m, `b` = [`IHO_1A_B`]
    /// and `d = |truth|` the depth in metres. `None` if not a depth grid or
    /// nothing was compared.
    pub iho_1a_fraction: Option<f64>,
    /// Compared cells: region cells where both the truth and the map have a
    /// value.
    pub cells: usize,
    /// Region cells: cells inside the region where the truth has a value.
    pub region_cells: usize,
    /// `cells / region_cells`: how much of the region the map covers;
    /// `None` for an empty region.
    pub covered_fraction: Option<f64>,
}

fn check_specs(map: &Grid, truth: &Grid) -> Result<(), MetricsError> {
    if map.spec() != truth.spec() {
        return Err(MetricsError::SpecMismatch {
            map: *map.spec(),
            truth: *truth.spec(),
        });
    }
    Ok(())
}

/// `map − truth` in every cell where both have a value, `None` elsewhere.
/// Errors if the grids differ.
pub fn error_grid(map: &Grid, truth: &Grid) -> Result<Grid, MetricsError> {
    check_specs(map, truth)?;
    let values = map
        .values()
        .iter()
        .zip(truth.values())
        .map(|(m, t)| Some(m.as_ref()? - t.as_ref()?))
        .collect();
    Ok(Grid::from_parts(*map.spec(), values))
}

/// Root mean square of `errors`, `None` if empty.
fn rms(errors: impl Iterator<Item = f64>) -> Option<f64> {
    let (sum, n) = errors.fold((0.0, 0_usize), |(s, n), e| (s + e * e, n + 1));
    (n > 0).then(|| (sum / n as f64).sqrt())
}

/// The errors of `map` against `truth` over the cells where
/// `inside(col, row)` is true (see [`MapErrors`] for each figure).
/// `depth_grid` says the values are heights or depths in metres, which
/// enables [`MapErrors::iho_1a_fraction`]. Errors if the grids differ.
pub fn map_errors(
    map: &Grid,
    truth: &Grid,
    inside: impl Fn(usize, usize) -> bool,
    depth_grid: bool,
) -> Result<MapErrors, MetricsError> {
    check_specs(map, truth)?;
    let spec = *truth.spec();
    let slope = truth.gradient_magnitude();
    // Region cells: (truth value, error if mapped, true slope if defined).
    let mut region: Vec<(f64, Option<f64>, Option<f64>)> = Vec::new();
    for row in 0..spec.nrows {
        for col in 0..spec.ncols {
            let Some(t) = truth.get(col, row) else {
                continue;
            };
            if inside(col, row) {
                let e = map.get(col, row).map(|m| m - t);
                region.push((t, e, slope.get(col, row)));
            }
        }
    }
    let errors: Vec<(f64, f64)> = region
        .iter()
        .filter_map(|&(t, e, _)| Some((t, e?)))
        .collect();
    let rmse = rms(errors.iter().map(|&(_, e)| e));
    let range = region
        .iter()
        .fold(None, |acc: Option<(f64, f64)>, &(t, _, _)| {
            Some(acc.map_or((t, t), |(lo, hi)| (lo.min(t), hi.max(t))))
        });
    let rmse_rel = match (rmse, range) {
        (Some(r), Some((lo, hi))) if hi > lo => Some(r / (hi - lo)),
        _ => None,
    };
    let iho_1a_fraction = (depth_grid && !errors.is_empty()).then(|| {
        let ok = errors
            .iter()
            .filter(|&&(t, e)| e.abs() <= iho_1a_tvu(t.abs()))
            .count();
        ok as f64 / errors.len() as f64
    });
    let cells = errors.len();
    Ok(MapErrors {
        rmse,
        rmse_rel,
        p95: percentile_95(errors.iter().map(|&(_, e)| e.abs()).collect()),
        steep_rmse: steep_rmse(&region),
        iho_1a_fraction,
        cells,
        region_cells: region.len(),
        covered_fraction: (!region.is_empty()).then(|| cells as f64 / region.len() as f64),
    })
}

/// IHO S-44 Order 1a total vertical uncertainty at depth `d` (m):
/// `√(a² + (b·d)²)`.
pub fn iho_1a_tvu(depth: f64) -> f64 {
    IHO_1A_A.hypot(IHO_1A_B * depth)
}

/// Nearest-rank 95th percentile: the `⌈0.95·n⌉`-th smallest value.
fn percentile_95(mut values: Vec<f64>) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    values.sort_by(f64::total_cmp);
    let rank = ((0.95 * values.len() as f64).ceil() as usize).clamp(1, values.len());
    Some(values[rank - 1])
}

/// RMSE over the mapped cells among the steepest half (`⌈n/2⌉`, by true
/// gradient magnitude) of the `n` region cells whose slope is defined.
fn steep_rmse(region: &[(f64, Option<f64>, Option<f64>)]) -> Option<f64> {
    let mut sloped: Vec<(f64, Option<f64>)> = region
        .iter()
        .filter_map(|&(_, e, g)| Some((g?, e)))
        .collect();
    sloped.sort_by(|a, b| b.0.total_cmp(&a.0));
    let half = sloped.len().div_ceil(2);
    rms(sloped[..half].iter().filter_map(|&(_, e)| e))
}
