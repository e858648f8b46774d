//! How the command line resolves into one validated scenario: the
//! scenario file or built-in name, `--set`, then the other options.

use crate::options::{RunArgs, UsageError};
use fleet_common::scenario::{Scenario, ScenarioError, TerrainKind, BUILTIN_NAMES};
use std::path::{Path, PathBuf};

/// Parses `--adaptive-radius MIN,MAX` (0 < MIN ≤ MAX, finite); the
/// scenario's validation then checks MIN against the safety margin.
pub fn parse_adaptive_radius(r: &str) -> Result<[f64; 2], UsageError> {
    let v: Vec<Option<f64>> = r.split(',').map(|x| x.trim().parse::<f64>().ok()).collect();
    match v.as_slice() {
        [Some(lo), Some(hi)] if lo.is_finite() && hi.is_finite() && *lo > 0.0 && lo <= hi => {
            Ok([*lo, *hi])
        }
        _ => Err(UsageError(format!(
            "--adaptive-radius {r}: expected MIN,MAX with 0 < MIN ≤ MAX, e.g. --adaptive-radius 40,150"
        ))),
    }
}

/// `LAT,LON` in degrees: each part a number with a hemisphere letter
/// (`49.25N`, `123.6W`) or a degree sign (`-123.6°`); with `plain`, bare
/// numbers too. `None` if `s` is not that.
pub fn parse_lat_lon(s: &str, plain: bool) -> Option<[f64; 2]> {
    let part = |p: &str, pos: char, neg: char| -> Option<f64> {
        let p = p.trim();
        let (body, sign, marked) = if let Some(b) = p.strip_suffix(pos) {
            (b, 1.0, true)
        } else if let Some(b) = p.strip_suffix(neg) {
            (b, -1.0, true)
        } else {
            (p, 1.0, false)
        };
        let (body, marked) = match body.trim().strip_suffix('°') {
            Some(b) => (b, true),
            None => (body.trim(), marked),
        };
        if !(marked || plain) {
            return None;
        }
        let v: f64 = body.trim().parse().ok()?;
        v.is_finite().then_some(sign * v)
    };
    let (lat, lon) = s.split_once(',')?;
    let lat = part(lat, 'N', 'S')?;
    let lon = part(lon, 'E', 'W')?;
    ((-90.0..=90.0).contains(&lat) && (-180.0..=360.0).contains(&lon)).then_some([lat, lon])
}

/// `--window A,B,C,D`: four finite numbers.
fn parse_window(w: &str) -> Result<[f64; 4], UsageError> {
    let v: Vec<f64> = w
        .split(',')
        .map(|t| t.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .unwrap_or_default();
    match v.as_slice() {
        [a, b, c, d] if v.iter().all(|x| x.is_finite()) => Ok([*a, *b, *c, *d]),
        _ => Err(UsageError(format!(
            "--window {w}: expected LAT0,LON0,LAT1,LON1 in degrees (or X0,Y0,X1,Y1 on a \
             projected grid), e.g. --window 49.0,-124.5,50.0,-123.5"
        ))),
    }
}

/// The run's scenario: `--scenario` (a file if it exists or ends in
/// `.toml`, else a built-in name; your own `--terrain` without one gets the
/// method's defaults), then every `--set`, then the other options;
/// validated.
pub fn resolve_scenario(a: &RunArgs) -> Result<Scenario, UsageError> {
    let (mut sc, base) = base_scenario(a)?;
    apply_set(&mut sc, &a.set)?;
    apply_options(&mut sc, a)?;
    if let Some(t) = &a.terrain {
        sc.terrain.kind = TerrainKind::Grid;
        sc.terrain.file = Some(t.to_string_lossy().to_string());
    }
    // Terrain paths become absolute so every process finds the file: a
    // scenario file's relative to its folder, `--terrain`'s to the
    // working directory.
    sc.resolve_current_files(&base);
    let base_for_file = match a.terrain.is_some() {
        true => PathBuf::from("."),
        false => base,
    };
    if let Some(f) = &sc.terrain.file {
        sc.terrain.file = Some(fleet_common::scenario::resolve_file(f, &base_for_file));
    }
    sc.validate()?;
    Ok(sc)
}

/// The scenario `--scenario` names, and the folder its relative paths are
/// relative to.
fn base_scenario(a: &RunArgs) -> Result<(Scenario, PathBuf), UsageError> {
    let here = PathBuf::from(".");
    match a.scenario.as_deref() {
        // Your own terrain: the method's defaults (unit-free control, bias
        // correction), not the paper's reproduction of its figure 5(a).
        None if a.terrain.is_some() => {
            let name = a
                .terrain
                .as_deref()
                .and_then(Path::file_stem)
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_else(|| "terrain".into());
            let sc = Scenario {
                name,
                ..Scenario::default()
            };
            Ok((sc, here))
        }
        None => Ok((Scenario::builtin("paper-fig5a").expect("built-in"), here)),
        Some(s) if s.ends_with(".toml") || Path::new(s).is_file() => {
            let text = std::fs::read_to_string(s)
                .map_err(|e| UsageError(format!("scenario file {s}: {e}")))?;
            let sc = Scenario::from_toml(&text)
                .map_err(|e| UsageError(format!("scenario file {s}: {e}")))?;
            let base = Path::new(s)
                .parent()
                .map(Path::to_path_buf)
                .unwrap_or_default();
            Ok((sc, base))
        }
        Some(name) => {
            let sc = Scenario::builtin(name).ok_or_else(|| {
                UsageError(format!(
                    "--scenario {name}: no such file, and not a built-in scenario ({})",
                    BUILTIN_NAMES.join(", ")
                ))
            })?;
            Ok((sc, here))
        }
    }
}

/// Every `--set KEY=VALUE`, set and then validated once: pairs that are
/// only valid together pass in any order. The error names the pair as the
/// user wrote it.
fn apply_set(sc: &mut Scenario, set: &[String]) -> Result<(), UsageError> {
    let mut pairs = Vec::with_capacity(set.len());
    for kv in set {
        let Some((key, value)) = kv.split_once('=') else {
            return Err(UsageError(format!(
                "--set {kv}: expected KEY=VALUE, e.g. --set tracking.beta1=0.5"
            )));
        };
        let key = key.trim();
        let value = fleet_common::scenario::parse_value(key, value.trim())
            .map_err(|e| UsageError(format!("--set {kv}: {e}")))?;
        pairs.push((key.to_string(), value));
    }
    if pairs.is_empty() {
        return Ok(());
    }
    *sc = sc.with_values(&pairs).map_err(|e| {
        let named = match &e {
            ScenarioError::Invalid { key, .. } => set
                .iter()
                .find(|kv| kv.split('=').next().map(str::trim) == Some(key)),
            _ => None,
        };
        match named {
            Some(kv) => UsageError(format!("--set {kv}: {e}")),
            None => UsageError(format!("--set: {e}")),
        }
    })?;
    Ok(())
}

/// The options that set scenario keys directly (`--vehicles`, `--level`,
/// ..., `--start X,Y`).
fn apply_options(sc: &mut Scenario, a: &RunArgs) -> Result<(), UsageError> {
    if let Some(n) = a.vehicles {
        sc.vehicles = n;
    }
    if let Some(c) = a.level {
        sc.level = c;
    }
    if let Some(d) = a.duration {
        sc.duration = d;
    }
    if let Some(s) = a.seed {
        sc.seed = s;
    }
    if let Some(p) = a.row_period {
        sc.output.row_period = Some(p);
    }
    if a.every_tick {
        sc.output.row_period = Some(0.0);
        sc.output.record_period = Some(0.0);
    }
    if let Some(s) = a.strategy {
        sc.tracking.strategy = s;
    }
    if let Some(b) = a.bias_correction {
        sc.tracking.bias_correction = b.is_on();
    }
    if let Some(r) = &a.adaptive_radius {
        sc.formation.adaptive_radius = Some(parse_adaptive_radius(r)?);
    }
    if let Some(v) = &a.var {
        sc.terrain.var = Some(v.clone());
    }
    if let Some(w) = &a.window {
        sc.terrain.window = Some(parse_window(w)?);
    }
    if let Some(d) = a.depth {
        sc.terrain.depth = Some(d);
    }
    if let Some(o) = &a.origin {
        let ll = parse_lat_lon(o, true).ok_or_else(|| {
            UsageError(format!(
                "--origin {o}: expected LAT,LON in degrees, e.g. --origin 49.25,-123.6"
            ))
        })?;
        sc.terrain.origin = Some(ll);
    }
    // `auto` and `LAT,LON` are placed on the terrain by the plan.
    if let Some(s) = a
        .start
        .as_ref()
        .filter(|s| *s != "auto" && parse_lat_lon(s, false).is_none())
    {
        let parsed: Vec<Option<f64>> = s.split(',').map(|v| v.trim().parse::<f64>().ok()).collect();
        match parsed.as_slice() {
            [Some(x), Some(y)] if x.is_finite() && y.is_finite() => sc.start.centre = [*x, *y],
            _ => {
                return Err(UsageError(format!(
                    "--start {s}: expected X,Y, e.g. --start -2300,-1100"
                )))
            }
        }
    }
    Ok(())
}
