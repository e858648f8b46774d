//! `[output]`: how many of a run's ticks the run directory keeps.
//!
//! The metrics are always measured on every tick; these keys only thin
//! what is written: the rows of `vehicles.csv` and `formation.csv`, and the
//! accepted messages of `bus.rec` (a refused message is always recorded).

use super::error::{finite_non_negative, invalid, ScenarioError};
use serde::{Deserialize, Serialize};

/// By default (`row_period` left out) a run of up to this many ticks keeps
/// every tick's rows; a longer one keeps about this many ticks' rows.
pub const AUTO_ROW_TICKS: u64 = 200_000;

/// How much the run directory keeps (docs/long-missions.md).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputConfig {
    /// Simulated seconds between two ticks whose rows are written (a whole
    /// number of ticks; 0: every tick). Left out: every tick for a run of
    /// up to [`AUTO_ROW_TICKS`] ticks and for a survey (its map is made of
    /// the rows' readings), else the 1-2-5 number of ticks that keeps at
    /// most about [`AUTO_ROW_TICKS`] of them.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub row_period: Option<f64>,
    /// The same for the accepted messages of `bus.rec` (`--record`). Left
    /// out: as the rows.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub record_period: Option<f64>,
}

impl OutputConfig {
    pub fn is_default(&self) -> bool {
        *self == OutputConfig::default()
    }

    /// Checks each period: finite, not negative, a whole number of ticks.
    pub(super) fn validate(&self, dt: f64) -> Result<(), ScenarioError> {
        for (key, p) in [
            ("output.row_period", self.row_period),
            ("output.record_period", self.record_period),
        ] {
            if let Some(p) = p {
                finite_non_negative(key, p)?;
                whole_ticks(key, p, dt)?;
            }
        }
        Ok(())
    }

    /// Ticks between two written rows (1: every tick) of a run of `ticks`
    /// ticks of `dt`; `survey`: the run is a survey.
    pub fn row_every(&self, ticks: u64, dt: f64, survey: bool) -> u64 {
        match self.row_period {
            Some(p) => period_ticks(p, dt),
            None if survey || ticks <= AUTO_ROW_TICKS => 1,
            None => one_two_five_at_least(ticks.div_ceil(AUTO_ROW_TICKS)),
        }
    }

    /// Ticks between two ticks whose accepted messages `bus.rec` keeps.
    pub fn record_every(&self, ticks: u64, dt: f64, survey: bool) -> u64 {
        match self.record_period {
            Some(p) => period_ticks(p, dt),
            None => self.row_every(ticks, dt, survey),
        }
    }
}

/// A period of `p` s in ticks of `dt` (at least 1).
fn period_ticks(p: f64, dt: f64) -> u64 {
    ((p / dt).round() as u64).max(1)
}

/// A period that is not a whole number of ticks is refused rather than
/// rounded: a row every 0.25 s on ticks of 0.1 s has no meaning.
fn whole_ticks(key: &str, p: f64, dt: f64) -> Result<(), ScenarioError> {
    if p == 0.0 {
        return Ok(());
    }
    let k = (p / dt).round();
    if k < 1.0 || (k * dt - p).abs() > 1e-9 * p.max(dt) {
        return Err(invalid(
            key,
            format!("{p} s is not a whole number of ticks of dt = {dt} s (0 keeps every tick)"),
        ));
    }
    Ok(())
}

/// The smallest of 1, 2, 5, 10, 20, 50, ... that is at least `k`.
fn one_two_five_at_least(k: u64) -> u64 {
    let mut decade = 1u64;
    loop {
        for m in [1, 2, 5] {
            if m * decade >= k {
                return m * decade;
            }
        }
        decade = decade.saturating_mul(10);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn auto_keeps_every_tick_of_short_runs_and_of_surveys() {
        let o = OutputConfig::default();
        assert_eq!(o.row_every(6_000, 0.01, false), 1);
        assert_eq!(o.row_every(AUTO_ROW_TICKS, 0.1, false), 1);
        assert_eq!(o.row_every(20_000_000, 0.5, true), 1);
    }

    #[test]
    fn auto_thins_long_runs_to_about_the_auto_count_on_a_1_2_5_step() {
        let o = OutputConfig::default();
        // a day at dt = 0.1 s: 864,000 ticks, 4.3 per kept row, so 5
        assert_eq!(o.row_every(864_000, 0.1, false), 5);
        // 24 days: 20.7 M ticks, 103.7 per row, so 200 (a row every 20 s)
        assert_eq!(o.row_every(20_736_000, 0.1, false), 200);
        assert_eq!(o.row_every(AUTO_ROW_TICKS + 1, 0.1, false), 2);
        for k in [1, 2, 3, 6, 11, 99, 101, 499, 1_000_001] {
            let m = one_two_five_at_least(k);
            assert!(m >= k, "{k} -> {m}");
            let lead = m / 10u64.pow(m.ilog10());
            assert!([1, 2, 5].contains(&lead), "{k} -> {m}");
        }
    }

    #[test]
    fn given_periods_are_whole_ticks_and_the_recording_follows_the_rows() {
        let o = OutputConfig {
            row_period: Some(10.0),
            record_period: None,
        };
        assert!(o.validate(0.1).is_ok());
        assert_eq!(o.row_every(100, 0.1, true), 100);
        assert_eq!(o.record_every(100, 0.1, true), 100);
        let every = OutputConfig {
            row_period: Some(0.0),
            record_period: Some(1.0),
        };
        assert_eq!(every.row_every(50_000_000, 0.1, false), 1);
        assert_eq!(every.record_every(50_000_000, 0.1, false), 10);
        for bad in [0.25, 0.05, -1.0, f64::NAN, f64::INFINITY] {
            let o = OutputConfig {
                row_period: Some(bad),
                record_period: None,
            };
            let e = o.validate(0.1).unwrap_err().to_string();
            assert!(e.contains("output.row_period"), "{bad}: {e}");
        }
    }
}
