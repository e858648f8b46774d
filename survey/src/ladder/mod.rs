//! The levels of a survey: which isoclines to follow, and in what order.
//!
//! A survey follows a *ladder* of levels (field values, e.g. depths in
//! metres). [`resolve`] turns a [`Levels`] description into the list of
//! levels, checked against the range of values the field takes; [`order`]
//! picks the visiting order that keeps the transits between levels short.

use thiserror::Error;

#[cfg(test)]
mod tests;

/// The most levels a ladder may have.
pub const MAX_LEVELS: usize = 1000;

/// How the levels of a survey are given (all values in field units).
#[derive(Debug, Clone, PartialEq)]
pub enum Levels {
    /// These levels, in this order.
    List(Vec<f64>),
    /// `from, from + step, from + 2·step, …` up to `to`, which is included
    /// when it lands within `10⁻⁹·|step|` of a rung. `step` may be negative
    /// but must point from `from` to `to` (any non-zero step when
    /// `from == to`).
    Range {
        /// First level.
        from: f64,
        /// Last level (included when a rung lands on it).
        to: f64,
        /// Spacing of the rungs (non-zero, sign towards `to`).
        step: f64,
    },
    /// Every multiple of `vertical` strictly inside the field's range
    /// `(lo, hi)`, ascending; a multiple within `10⁻⁹·vertical` of `lo` or
    /// `hi` counts as the range's end and is left out.
    Resolution {
        /// Vertical spacing of the levels (> 0).
        vertical: f64,
    },
}

/// Why a ladder was rejected.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum LadderError {
    /// The field range is not `lo < hi` with both finite.
    #[error("field range ({lo}, {hi}) must be finite with lo < hi")]
    BadFieldRange {
        /// Lower end given.
        lo: f64,
        /// Upper end given.
        hi: f64,
    },
    /// An empty list of levels.
    #[error("the list of levels is empty: give at least one level")]
    Empty,
    /// A non-finite level, bound or step.
    #[error("{what} is {value}: levels, bounds and steps must be finite numbers")]
    NonFinite {
        /// Which input.
        what: &'static str,
        /// Its value.
        value: f64,
    },
    /// A step of zero.
    #[error("the step of a range of levels is 0: give a non-zero step")]
    ZeroStep,
    /// A step pointing away from `to`.
    #[error("step {step} points away from {to} (starting at {from}): use step {}", -step)]
    WrongDirection {
        /// Start of the range.
        from: f64,
        /// End of the range.
        to: f64,
        /// Step given.
        step: f64,
    },
    /// A vertical resolution that is not positive.
    #[error("vertical resolution {0} must be > 0")]
    BadResolution(f64),
    /// More than [`MAX_LEVELS`] levels.
    #[error("the ladder has {count} levels, more than the {max} allowed: use a coarser step")]
    TooMany {
        /// Levels the description gives (saturating).
        count: usize,
        /// The limit, [`MAX_LEVELS`].
        max: usize,
    },
    /// A level outside the open field range.
    #[error(
        "level {level} is outside the field's range ({lo}, {hi}): \
         no isocline exists there; choose levels strictly between lo and hi"
    )]
    OutOfRange {
        /// The offending level.
        level: f64,
        /// Field minimum.
        lo: f64,
        /// Field maximum.
        hi: f64,
    },
    /// The same level twice.
    #[error("level {0} is given more than once: list each level once")]
    Duplicate(f64),
    /// No level fits.
    #[error(
        "no multiple of {vertical} lies strictly inside the field's range ({lo}, {hi}): \
         use a finer vertical resolution"
    )]
    NoneInRange {
        /// Resolution given.
        vertical: f64,
        /// Field minimum.
        lo: f64,
        /// Field maximum.
        hi: f64,
    },
}

/// Resolves a ladder description into its levels, checked against the
/// field's range `field_range = (lo, hi)` (the smallest and largest value
/// the field takes, field units).
///
/// Order of the result: a [`Levels::List`] keeps its order, a
/// [`Levels::Range`] runs from `from` to `to`, a [`Levels::Resolution`]
/// ascends. Errors: a bad field range, an empty list, non-finite values, a
/// zero step or one pointing away from `to`, more than [`MAX_LEVELS`]
/// levels, a level outside the open range `(lo, hi)` (the error names the
/// level and the range), duplicate levels, or a resolution that leaves no
/// level inside the range.
pub fn resolve(levels: &Levels, field_range: (f64, f64)) -> Result<Vec<f64>, LadderError> {
    let (lo, hi) = field_range;
    if !(lo.is_finite() && hi.is_finite() && lo < hi) {
        return Err(LadderError::BadFieldRange { lo, hi });
    }
    let out = match levels {
        Levels::List(list) => list.clone(),
        Levels::Range { from, to, step } => range(*from, *to, *step)?,
        Levels::Resolution { vertical } => resolution(*vertical, lo, hi)?,
    };
    check(&out, lo, hi)?;
    Ok(out)
}

/// The rungs `from + k·step`, `k = 0 ..= ⌊(to − from)/step + 10⁻⁹⌋`; a
/// rung within `10⁻⁹·|step|` of `to` is `to` exactly.
fn range(from: f64, to: f64, step: f64) -> Result<Vec<f64>, LadderError> {
    for (what, value) in [("from", from), ("to", to), ("step", step)] {
        if !value.is_finite() {
            return Err(LadderError::NonFinite { what, value });
        }
    }
    if step == 0.0 {
        return Err(LadderError::ZeroStep);
    }
    let span = (to - from) / step;
    if span < 0.0 {
        return Err(LadderError::WrongDirection { from, to, step });
    }
    let last = (span + 1e-9).floor();
    if last.is_nan() || last >= MAX_LEVELS as f64 {
        return Err(LadderError::TooMany {
            count: count_of(last),
            max: MAX_LEVELS,
        });
    }
    let snap = |rung: f64| {
        if (rung - to).abs() <= 1e-9 * step.abs() {
            to
        } else {
            rung
        }
    };
    Ok((0..=last as usize)
        .map(|k| snap(from + k as f64 * step))
        .collect())
}

/// `k·vertical` for every integer `k` with `lo < k·vertical < hi`, leaving
/// out multiples within `10⁻⁹·vertical` of either end.
fn resolution(vertical: f64, lo: f64, hi: f64) -> Result<Vec<f64>, LadderError> {
    if !vertical.is_finite() {
        return Err(LadderError::NonFinite {
            what: "vertical resolution",
            value: vertical,
        });
    }
    if vertical <= 0.0 {
        return Err(LadderError::BadResolution(vertical));
    }
    let first = (lo / vertical + 1e-9).floor() + 1.0;
    let last = (hi / vertical - 1e-9).ceil() - 1.0;
    if last < first {
        return Err(LadderError::NoneInRange { vertical, lo, hi });
    }
    if (last - first).is_nan() || last - first >= MAX_LEVELS as f64 {
        return Err(LadderError::TooMany {
            count: count_of(last - first),
            max: MAX_LEVELS,
        });
    }
    let n = (last - first) as usize + 1;
    Ok((0..n).map(|k| (first + k as f64) * vertical).collect())
}

/// `index + 1` as a saturating level count (`usize::MAX` for NaN).
fn count_of(index: f64) -> usize {
    if index.is_nan() || index >= usize::MAX as f64 {
        usize::MAX
    } else {
        index as usize + 1
    }
}

/// Checks a resolved ladder: non-empty, at most [`MAX_LEVELS`], finite,
/// strictly inside `(lo, hi)`, no duplicates.
fn check(levels: &[f64], lo: f64, hi: f64) -> Result<(), LadderError> {
    if levels.is_empty() {
        return Err(LadderError::Empty);
    }
    if levels.len() > MAX_LEVELS {
        return Err(LadderError::TooMany {
            count: levels.len(),
            max: MAX_LEVELS,
        });
    }
    for &level in levels {
        if !level.is_finite() {
            return Err(LadderError::NonFinite {
                what: "a level",
                value: level,
            });
        }
        if !(level > lo && level < hi) {
            return Err(LadderError::OutOfRange { level, lo, hi });
        }
    }
    let mut sorted = levels.to_vec();
    sorted.sort_by(f64::total_cmp);
    if let Some(w) = sorted.windows(2).find(|w| w[0] == w[1]) {
        return Err(LadderError::Duplicate(w[0]));
    }
    Ok(())
}

/// The order in which to visit `levels` starting from a point where the
/// field reads `start_value`: the end of the sorted ladder nearer to
/// `start_value` first (the lower end on a tie), then monotonically to the
/// other end.
///
/// # Why this is optimal
///
/// Measure a visiting order `p₁, …, pₙ` by its total change of field value,
/// `C = |s − p₁| + Σᵢ |pᵢ₊₁ − pᵢ|` with `s = start_value` (the transits a
/// vehicle must climb or descend). Let `m` and `M` be the lowest and highest
/// level. Every order visits both; say it reaches `m` before `M` (the other
/// case is symmetric). The route `s → … → m → … → M` is a path on the real
/// line, and a path's total variation is at least the distance between any
/// two points it passes in order, so `C ≥ |s − m| + (M − m)`; likewise
/// `C ≥ |s − M| + (M − m)` if it reaches `M` first. Hence every order costs
/// at least `min(|s − m|, |s − M|) + (M − m)`. The sweep from the nearer end
/// costs exactly that: `|s − nearer end|` to get there, then `M − m` in
/// monotone steps. So it is optimal (ties between the two ends are equally
/// good). The tests check this against every permutation of ladders of up
/// to six levels.
///
/// Non-finite levels (which [`resolve`] never returns) sort by
/// [`f64::total_cmp`] and may make the result meaningless.
pub fn order(levels: &[f64], start_value: f64) -> Vec<f64> {
    let mut sorted = levels.to_vec();
    sorted.sort_by(f64::total_cmp);
    if let (Some(&lo), Some(&hi)) = (sorted.first(), sorted.last()) {
        if (start_value - hi).abs() < (start_value - lo).abs() {
            sorted.reverse();
        }
    }
    sorted
}

/// Total change of field value along a visiting order,
/// `|s − p₁| + Σ |pᵢ₊₁ − pᵢ|` (field units): the quantity [`order`]
/// minimises.
pub fn transit_cost(order: &[f64], start_value: f64) -> f64 {
    let mut cost = 0.0;
    let mut at = start_value;
    for &p in order {
        cost += (p - at).abs();
        at = p;
    }
    cost
}
