//! What is wrong with a scenario, and the checks that find it.

use super::builtin::BUILTIN_NAMES;
use crate::decimal::readable;
use std::fmt;

/// What is wrong with a scenario; the message names the key.
#[derive(Debug, Clone, PartialEq)]
pub enum ScenarioError {
    /// The TOML did not parse or named an unknown key.
    Parse {
        line: Option<usize>,
        message: String,
    },
    /// A key has a value out of range.
    Invalid { key: String, reason: String },
    /// A named built-in scenario does not exist.
    UnknownName { name: String },
    /// The scenario file could not be read.
    Io { path: String, reason: String },
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ScenarioError::Parse {
                line: Some(l),
                message,
            } => write!(f, "line {l}: {message}"),
            ScenarioError::Parse {
                line: None,
                message,
            } => write!(f, "{message}"),
            ScenarioError::Invalid { key, reason } => write!(f, "`{key}`: {reason}"),
            ScenarioError::UnknownName { name } => write!(
                f,
                "no scenario file or built-in scenario named `{name}` (built-ins: {})",
                BUILTIN_NAMES.join(", ")
            ),
            ScenarioError::Io { path, reason } => write!(f, "cannot read {path}: {reason}"),
        }
    }
}

impl std::error::Error for ScenarioError {}

/// The error of `key` having a bad value.
pub(super) fn invalid(key: &str, reason: impl Into<String>) -> ScenarioError {
    ScenarioError::Invalid {
        key: key.to_string(),
        reason: reason.into(),
    }
}

/// The checks every section runs on its numbers, each an error naming the
/// key. `finite` first: a NaN or an infinity is named as such, whatever
/// the range the key also has.
pub(super) fn finite(key: &str, v: f64) -> Result<(), ScenarioError> {
    match v.is_finite() {
        true => Ok(()),
        false => Err(invalid(
            key,
            format!("must be a finite number, got {}", readable(v)),
        )),
    }
}

/// Finite and > 0.
pub(super) fn positive(key: &str, v: f64) -> Result<(), ScenarioError> {
    finite(key, v)?;
    match v > 0.0 {
        true => Ok(()),
        false => Err(invalid(key, format!("must be > 0, got {}", readable(v)))),
    }
}

/// Finite and ≥ 0.
pub(super) fn non_negative(key: &str, v: f64) -> Result<(), ScenarioError> {
    finite(key, v)?;
    match v >= 0.0 {
        true => Ok(()),
        false => Err(invalid(key, format!("must be ≥ 0, got {}", readable(v)))),
    }
}

/// Finite and > 0, said in one breath (the wording of the sections that
/// came after the paper's).
pub(super) fn finite_positive(key: &str, v: f64) -> Result<(), ScenarioError> {
    match v.is_finite() && v > 0.0 {
        true => Ok(()),
        false => Err(invalid(
            key,
            format!("must be a finite number > 0, got {}", readable(v)),
        )),
    }
}

/// Finite and ≥ 0, said in one breath.
pub(super) fn finite_non_negative(key: &str, v: f64) -> Result<(), ScenarioError> {
    match v.is_finite() && v >= 0.0 {
        true => Ok(()),
        false => Err(invalid(
            key,
            format!("must be a finite number ≥ 0, got {}", readable(v)),
        )),
    }
}

/// Runs `check` on every `(key, value)` pair, stopping at the first error.
pub(super) fn each(
    pairs: &[(&str, f64)],
    check: fn(&str, f64) -> Result<(), ScenarioError>,
) -> Result<(), ScenarioError> {
    pairs.iter().try_for_each(|(k, v)| check(k, *v))
}
