//! Dotted keys (`tracking.beta1`): setting one key of a scenario from the
//! command line (`--set`) or a campaign's axes, on the scenario's TOML
//! table, which is then read back as strictly as a file.

use super::error::{invalid, ScenarioError};
use super::Scenario;

/// The top-level sections a scenario holds only when its file gives them:
/// setting one of their keys creates them.
const OPTIONAL_SECTIONS: [&str; 4] = ["current", "navigation", "field_motion", "survey"];

/// A command-line value as TOML: `0.5`, `true`, `"sigmoid"`, `[1, 2]`; a
/// bare word is a string. An empty value is an error naming `key`.
pub fn parse_value(key: &str, value: &str) -> Result<toml::Value, ScenarioError> {
    let parsed = toml::from_str::<toml::Table>(&format!("v = {value}"))
        .ok()
        .and_then(|mut t| t.remove("v"));
    match parsed {
        Some(v) => Ok(v),
        None if !value.trim().is_empty() => Ok(toml::Value::String(value.to_string())),
        None => Err(invalid(key, "no value: expected KEY=VALUE")),
    }
}

/// The scenario as a TOML table with every section in it, also those its
/// TOML leaves out while they hold their defaults (`comms`, `onboard`, `output`).
pub(super) fn to_table(sc: &Scenario) -> toml::Table {
    let mut t = toml::Table::try_from(sc).expect("a scenario always serialises");
    t.entry("comms")
        .or_insert_with(|| toml::Value::try_from(&sc.comms).expect("a section serialises"));
    t.entry("onboard")
        .or_insert_with(|| toml::Value::try_from(&sc.onboard).expect("a section serialises"));
    t.entry("output")
        .or_insert_with(|| toml::Value::try_from(&sc.output).expect("a section serialises"));
    t
}

/// Reads a table back as a scenario, strictly (unknown keys and wrong types
/// are errors), without validating it; the error is the reader's message.
pub(super) fn strict(t: toml::Table) -> Result<Scenario, String> {
    toml::Value::Table(t)
        .try_into()
        .map_err(|e: toml::de::Error| e.message().to_string())
}

/// Sets the dotted `key` of a scenario table to `v`. A section a scenario
/// may leave out (`[current]`, or a nested one such as `[current.tidal]`)
/// is created empty; the strict reading of the result then names any key
/// it lacks. The run options' spellings are accepted:
/// `tracking.bias_correction = "on" | "off"`, `formation.adaptive_radius =
/// "off"` (no adaptive radius).
pub(super) fn set_key(t: &mut toml::Table, key: &str, v: toml::Value) -> Result<(), ScenarioError> {
    let parts: Vec<&str> = key.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err(invalid(key, "expected a dotted key such as tracking.beta1"));
    }
    let (leaf, sections) = parts.split_last().expect("split yields at least one part");
    let mut at = t;
    let mut path = String::new();
    for s in sections {
        if !path.is_empty() {
            path.push('.');
        }
        path += s;
        let optional = path.contains('.') || OPTIONAL_SECTIONS.contains(&path.as_str());
        if at.get(*s).is_none() && optional {
            at.insert(s.to_string(), toml::Value::Table(toml::Table::new()));
        }
        at = match at.get_mut(*s) {
            Some(toml::Value::Table(sub)) => sub,
            Some(_) => return Err(invalid(key, format!("`{path}` is a value, not a section"))),
            None => {
                return Err(invalid(
                    key,
                    format!("unknown key: the scenario has no section `{path}`"),
                ))
            }
        };
    }
    if let Some(toml::Value::Table(_)) = at.get(*leaf) {
        return Err(invalid(key, "is a section: set one of its keys"));
    }
    let v = match (key, v) {
        ("tracking.bias_correction", toml::Value::String(s)) if s == "on" => {
            toml::Value::Boolean(true)
        }
        ("tracking.bias_correction", toml::Value::String(s)) if s == "off" => {
            toml::Value::Boolean(false)
        }
        ("formation.adaptive_radius", toml::Value::String(s)) if s == "off" => {
            at.remove(*leaf);
            return Ok(());
        }
        (_, v) => v,
    };
    at.insert(leaf.to_string(), v);
    Ok(())
}
