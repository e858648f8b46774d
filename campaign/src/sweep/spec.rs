//! A sweep's specification: the base scenario, fixed overrides, the axes
//! and the seeds, parsed strictly; and the cases it expands to, each an
//! exact validated scenario identified by the FNV-1a hash of its TOML.

use fleet_bus::msg::layout::fnv1a;
use fleet_common::scenario::Scenario;
use fleet_launcher::options::RunArgs;
use fleet_launcher::resolve::resolve_scenario;
use fleet_world::metrics::TrueIsocline;
use fleet_world::sim::check_start;
use fleet_world::terrain::load_terrain;
use fleet_world::Terrain;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;

/// A bad specification: one line naming the key.
#[derive(Debug, Clone, PartialEq)]
pub struct SpecError(pub String);

impl std::fmt::Display for SpecError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for SpecError {}

fn err<T>(msg: impl Into<String>) -> Result<T, SpecError> {
    Err(SpecError(msg.into()))
}

/// The file as written.
#[derive(Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct SpecFile {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    name: Option<String>,
    base: Option<String>,
    seeds: Option<toml::Value>,
    #[serde(default, skip_serializing_if = "toml::Table::is_empty")]
    set: toml::Table,
    #[serde(default)]
    axis: Vec<AxisFile>,
}

#[derive(Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct AxisFile {
    key: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    values: Option<Vec<toml::Value>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    range: Option<RangeFile>,
}

#[derive(Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct RangeFile {
    from: toml::Value,
    to: toml::Value,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    step: Option<toml::Value>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    count: Option<usize>,
}

/// One axis: a scenario key and its values.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// The dotted scenario key (`tracking.beta1`).
    pub key: String,
    pub values: Vec<toml::Value>,
}

impl Axis {
    /// How value `i` is written in the CSVs.
    pub fn label(&self, i: usize) -> String {
        label(&self.values[i])
    }
}

/// A value as written in the CSVs: strings bare, the rest as TOML.
pub fn label(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// One run of the sweep.
#[derive(Debug, Clone)]
pub struct Case {
    /// Position in the sweep's order (axes outermost first, seed innermost).
    pub index: usize,
    /// The index of each axis's value.
    pub combo: Vec<usize>,
    pub seed: u64,
    pub sc: Scenario,
    /// FNV-1a of the scenario's TOML, 16 hex digits: the case's name.
    pub hash: String,
    /// Index into [`Sweep::terrains`].
    pub terrain: usize,
    /// Index into [`Sweep::truths`].
    pub truth: usize,
}

/// A resolved sweep.
#[derive(Debug)]
pub struct Sweep {
    pub name: String,
    /// The base scenario with the fixed overrides (`set`) applied.
    pub base: Scenario,
    pub axes: Vec<Axis>,
    pub seeds: Vec<u64>,
    pub cases: Vec<Case>,
    pub terrains: Vec<Terrain>,
    /// The true isocline of each (terrain, level) of the cases, extracted
    /// once.
    pub truths: Vec<Arc<TrueIsocline>>,
    /// FNV-1a of the axes and every case's hash, in order: two directories
    /// hold slices of the same sweep iff their ids are equal.
    pub id: String,
}

impl Sweep {
    /// Number of settings (combinations of axis values).
    pub fn settings(&self) -> usize {
        self.cases.len() / self.seeds.len().max(1)
    }
}

/// Short names for the run options that are scenario keys.
pub fn canonical_key(key: &str) -> &str {
    match key {
        "strategy" => "tracking.strategy",
        "bias_correction" | "bias-correction" => "tracking.bias_correction",
        "adaptive_radius" | "adaptive-radius" => "formation.adaptive_radius",
        k => k,
    }
}

/// Line of byte offset `at` in `text`.
fn line_of(text: &str, at: usize) -> usize {
    text[..at.min(text.len())].matches('\n').count() + 1
}

/// Reads and expands the specification at `path`.
pub fn load(path: &Path) -> Result<Sweep, SpecError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| SpecError(format!("sweep spec {}: {e}", path.display())))?;
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    parse(&text, &dir).map_err(|SpecError(m)| SpecError(format!("{}: {m}", path.display())))
}

/// Parses a specification; relative paths are relative to `dir`.
pub fn parse(text: &str, dir: &Path) -> Result<Sweep, SpecError> {
    let f: SpecFile = toml::from_str(text).map_err(|e| {
        let line = e.span().map(|s| line_of(text, s.start));
        SpecError(match line {
            Some(l) => format!("line {l}: {}", e.message()),
            None => e.message().to_string(),
        })
    })?;
    let base = parse_base(&f, dir)?;
    let seeds = parse_seeds(f.seeds.clone())?;
    let axes = parse_axes(&f)?;
    let total: usize = axes
        .iter()
        .map(|a| a.values.len())
        .try_fold(seeds.len(), |acc, n| acc.checked_mul(n))
        .filter(|n| *n <= 10_000_000)
        .ok_or_else(|| SpecError("the sweep has more than 10^7 runs".into()))?;
    let mut shared = Shared::default();
    let cases = expand(&base, &axes, &seeds, total, dir, &mut shared)?;
    let id = sweep_id(&axes, &cases);
    Ok(Sweep {
        name: f.name.unwrap_or_else(|| base.name.clone()),
        base,
        axes,
        seeds,
        cases,
        terrains: shared.terrains,
        truths: shared.truths,
        id,
    })
}

/// The base scenario (`base`, a file relative to `dir` or a built-in name)
/// with the fixed overrides of `[set]`.
fn parse_base(f: &SpecFile, dir: &Path) -> Result<Scenario, SpecError> {
    let Some(base_name) = &f.base else {
        return err(
            "`base`: missing (a scenario file or a built-in name, e.g. base = \"paper-fig5a\")",
        );
    };
    let p = dir.join(base_name);
    let base_arg = match base_name.ends_with(".toml") || p.is_file() {
        true => p.to_string_lossy().into_owned(),
        false => base_name.clone(),
    };
    let base = resolve_scenario(&RunArgs {
        scenario: Some(base_arg),
        ..Default::default()
    })
    .map_err(|e| SpecError(format!("`base` = {base_name:?}: {e}")))?;
    let mut fixed = Vec::new();
    flatten_set(&f.set, "", &mut fixed);
    for (key, _) in fixed.iter_mut() {
        *key = canonical_key(key).to_string();
        if key == "seed" {
            return err("`set.seed`: the seeds are set by `seeds`");
        }
    }
    scenario_with(&base, &fixed, dir).map_err(|m| SpecError(format!("`set`: {m}")))
}

/// The axes: each a key swept once, over its `values` or its `range`,
/// neither empty nor repeating a value.
fn parse_axes(f: &SpecFile) -> Result<Vec<Axis>, SpecError> {
    let mut axes = Vec::new();
    for (i, a) in f.axis.iter().enumerate() {
        let key = canonical_key(&a.key).to_string();
        let what = format!("axis {} (`{}`)", i + 1, a.key);
        if key == "seed" {
            return err(format!(
                "{what}: the seeds are set by `seeds`, not by an axis"
            ));
        }
        if axes.iter().any(|x: &Axis| x.key == key) {
            return err(format!("{what}: the key is swept twice"));
        }
        let values = match (&a.values, &a.range) {
            (Some(v), None) => v.clone(),
            (None, Some(r)) => {
                expand_range(r).map_err(|m| SpecError(format!("{what}: `range`: {m}")))?
            }
            (Some(_), Some(_)) => {
                return err(format!("{what}: give `values` or `range`, not both"))
            }
            (None, None) => return err(format!("{what}: no `values` and no `range`")),
        };
        if values.is_empty() {
            return err(format!(
                "{what}: the axis is empty (it needs at least one value)"
            ));
        }
        if values.len() > 100_000 {
            return err(format!("{what}: {} values, more than 10^5", values.len()));
        }
        for (j, v) in values.iter().enumerate() {
            if values[..j].contains(v) {
                return err(format!("{what}: the value {} appears twice", label(v)));
            }
        }
        axes.push(Axis { key, values });
    }
    Ok(axes)
}

/// The terrains and true isoclines the cases share, each loaded once.
#[derive(Default)]
struct Shared {
    terrains: Vec<Terrain>,
    terrain_keys: Vec<String>,
    truths: Vec<Arc<TrueIsocline>>,
    truth_keys: Vec<(usize, u64)>,
}

impl Shared {
    /// The index of `sc`'s terrain, loaded if new.
    fn terrain(&mut self, sc: &Scenario) -> Result<usize, String> {
        let key = toml::to_string(&sc.terrain).expect("terrain serialises");
        if let Some(i) = self.terrain_keys.iter().position(|k| *k == key) {
            return Ok(i);
        }
        let t = load_terrain(&sc.terrain, Path::new(".")).map_err(|e| format!("terrain: {e}"))?;
        self.terrains.push(t);
        self.terrain_keys.push(key);
        Ok(self.terrains.len() - 1)
    }

    /// The index of the true isocline of `level` on terrain `terrain`.
    fn truth(&mut self, terrain: usize, level: f64) -> usize {
        let key = (terrain, level.to_bits());
        if let Some(i) = self.truth_keys.iter().position(|k| *k == key) {
            return i;
        }
        self.truths.push(Arc::new(TrueIsocline::extract(
            &self.terrains[terrain],
            level,
        )));
        self.truth_keys.push(key);
        self.truths.len() - 1
    }
}

/// Every case, validated, before any run: each setting (mixed-radix digits
/// of the axes, the first outermost) × every seed.
fn expand(
    base: &Scenario,
    axes: &[Axis],
    seeds: &[u64],
    total: usize,
    dir: &Path,
    shared: &mut Shared,
) -> Result<Vec<Case>, SpecError> {
    let mut cases = Vec::with_capacity(total);
    let mut seen: BTreeMap<String, usize> = BTreeMap::new();
    let mut combo = vec![0usize; axes.len()];
    for setting in 0..total / seeds.len() {
        let mut rest = setting;
        for (k, a) in axes.iter().enumerate().rev() {
            combo[k] = rest % a.values.len();
            rest /= a.values.len();
        }
        let pairs: Vec<(String, toml::Value)> = axes
            .iter()
            .enumerate()
            .map(|(k, a)| (a.key.clone(), a.values[combo[k]].clone()))
            .collect();
        let at = || {
            axes.iter()
                .enumerate()
                .map(|(k, a)| format!("{} = {}", a.key, a.label(combo[k])))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let at_err = |m: String| SpecError(format!("at {}: {m}", at()));
        let sc = scenario_with(base, &pairs, dir).map_err(at_err)?;
        let terrain = shared.terrain(&sc).map_err(at_err)?;
        check_start(&sc, &shared.terrains[terrain]).map_err(|e| at_err(e.to_string()))?;
        fleet_world::current::load_scenario_grids(&sc, Path::new("."))
            .map_err(|e| at_err(e.to_string()))?;
        let truth = shared.truth(terrain, sc.level);
        for &seed in seeds {
            let mut sc = sc.clone();
            sc.seed = seed;
            let hash = case_hash(&sc);
            let index = cases.len();
            if let Some(j) = seen.insert(hash.clone(), index) {
                return err(format!(
                    "runs {} and {} are the same scenario (two axis values that change nothing?)",
                    j + 1,
                    index + 1
                ));
            }
            cases.push(Case {
                index,
                combo: combo.clone(),
                seed,
                sc,
                hash,
                terrain,
                truth,
            });
        }
    }
    Ok(cases)
}

/// The sweep's identity: its axes' keys and its cases' hashes.
fn sweep_id(axes: &[Axis], cases: &[Case]) -> String {
    let mut id_text = String::new();
    for a in axes {
        id_text += &a.key;
        id_text.push('\n');
    }
    for c in cases {
        id_text += &c.hash;
        id_text.push('\n');
    }
    format!("{:016x}", fnv1a(id_text.as_bytes()))
}

/// FNV-1a of the scenario's TOML.
pub fn case_hash(sc: &Scenario) -> String {
    format!("{:016x}", fnv1a(sc.to_toml().as_bytes()))
}

/// The specification in normal form: the base (with `set`) in `base.toml`
/// next to it, every axis as a list of values, the seeds as a list. It
/// expands to the same cases (a sweep's directory carries it, so `merge`
/// and resuming need nothing else).
pub fn normal_form(s: &Sweep) -> (String, String) {
    let f = SpecFile {
        name: Some(s.name.clone()),
        base: Some("base.toml".into()),
        seeds: Some(toml::Value::Array(
            s.seeds
                .iter()
                .map(|&x| toml::Value::Integer(x as i64))
                .collect(),
        )),
        set: toml::Table::new(),
        axis: s
            .axes
            .iter()
            .map(|a| AxisFile {
                key: a.key.clone(),
                values: Some(a.values.clone()),
                range: None,
            })
            .collect(),
    };
    (
        toml::to_string(&f).expect("a spec serialises"),
        s.base.to_toml(),
    )
}

fn parse_seeds(v: Option<toml::Value>) -> Result<Vec<u64>, SpecError> {
    let bad = |why: &str| {
        err(format!(
            "`seeds`: {why} (e.g. seeds = 20 for seeds 1..=20, seeds = [3, 7], or seeds = {{ from = 100, count = 20 }})"
        ))
    };
    let seed_of = |x: &toml::Value| match x {
        toml::Value::Integer(i) if *i >= 0 => Some(*i as u64),
        _ => None,
    };
    let seeds: Vec<u64> = match v {
        None => return bad("missing"),
        Some(toml::Value::Integer(n)) if (1..=1_000_000).contains(&n) => (1..=n as u64).collect(),
        Some(toml::Value::Integer(n)) => return bad(&format!("{n} seeds: expected 1 to 10^6")),
        Some(toml::Value::Array(a)) => {
            let mut s = Vec::new();
            for x in &a {
                match seed_of(x) {
                    Some(v) => s.push(v),
                    None => return bad(&format!("{x} is not a seed (a whole number ≥ 0)")),
                }
            }
            s
        }
        Some(toml::Value::Table(t)) => {
            if let Some(k) = t.keys().find(|k| *k != "from" && *k != "count") {
                return bad(&format!("unknown key `{k}`"));
            }
            let from = t.get("from").map(seed_of).unwrap_or(Some(1));
            let count = t.get("count").and_then(seed_of);
            match (from, count) {
                (Some(f), Some(c)) if (1..=1_000_000).contains(&c) => {
                    (f..f.saturating_add(c)).collect()
                }
                _ => return bad("`from` and `count` must be whole numbers, 1 ≤ count ≤ 10^6"),
            }
        }
        Some(other) => {
            return bad(&format!(
                "{} is not a count, a list or a range",
                other.type_str()
            ))
        }
    };
    if seeds.is_empty() {
        return bad("no seeds");
    }
    for (i, s) in seeds.iter().enumerate() {
        if seeds[..i].contains(s) {
            return bad(&format!("seed {s} appears twice"));
        }
    }
    Ok(seeds)
}

fn num(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Integer(i) => Some(*i as f64),
        toml::Value::Float(f) if f.is_finite() => Some(*f),
        _ => None,
    }
}

fn expand_range(r: &RangeFile) -> Result<Vec<toml::Value>, String> {
    let (Some(from), Some(to)) = (num(&r.from), num(&r.to)) else {
        return Err("`from` and `to` must be finite numbers".into());
    };
    match (&r.step, r.count) {
        (Some(step), None) => {
            let Some(st) = num(step) else {
                return Err("`step` must be a finite number".into());
            };
            if st == 0.0 || (to - from) * st < 0.0 {
                return Err(format!("step {st} does not lead from {from} to {to}"));
            }
            let n = ((to - from) / st + 1e-9).floor() as i64 + 1;
            if n > 100_000 {
                return Err(format!("{n} values, more than 10^5"));
            }
            let ints = matches!(
                (&r.from, &r.to, step),
                (
                    toml::Value::Integer(_),
                    toml::Value::Integer(_),
                    toml::Value::Integer(_)
                )
            );
            Ok((0..n)
                .map(|k| match (ints, &r.from, step) {
                    (true, toml::Value::Integer(a), toml::Value::Integer(s)) => {
                        toml::Value::Integer(a + k * s)
                    }
                    _ => toml::Value::Float(from + k as f64 * st),
                })
                .collect())
        }
        (None, Some(n)) => {
            if n == 0 || n > 100_000 {
                return Err(format!("count = {n}: expected 1 to 10^5"));
            }
            Ok((0..n)
                .map(|k| {
                    let x = if n == 1 {
                        from
                    } else {
                        from + (to - from) * k as f64 / (n - 1) as f64
                    };
                    toml::Value::Float(x)
                })
                .collect())
        }
        _ => Err("give either `step` or `count`".into()),
    }
}

/// `[set]` as (dotted key, value): nested tables become dotted keys.
fn flatten_set(t: &toml::Table, prefix: &str, out: &mut Vec<(String, toml::Value)>) {
    for (k, v) in t {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            toml::Value::Table(sub) => flatten_set(sub, &key, out),
            v => out.push((key, v.clone())),
        }
    }
}

/// `base` with `pairs` set and validated (as `--set` sets them: any order,
/// the run options' spellings taken); relative files in what the pairs set
/// are relative to `dir`, the spec's folder.
fn scenario_with(
    base: &Scenario,
    pairs: &[(String, toml::Value)],
    dir: &Path,
) -> Result<Scenario, String> {
    let mut sc = base.with_values(pairs).map_err(|e| e.to_string())?;
    if let Some(f) = &sc.terrain.file {
        sc.terrain.file = Some(fleet_common::scenario::resolve_file(f, dir));
    }
    sc.resolve_current_files(dir);
    Ok(sc)
}

/// `--shard K/M`: 1 ≤ K ≤ M.
pub fn parse_shard(s: &str) -> Result<(usize, usize), SpecError> {
    let bad = |why: &str| {
        err(format!(
            "--shard {s}: {why} (K/M with 1 ≤ K ≤ M, e.g. --shard 2/8)"
        ))
    };
    let Some((k, m)) = s.split_once('/') else {
        return bad("expected K/M");
    };
    let (Ok(k), Ok(m)) = (k.trim().parse::<usize>(), m.trim().parse::<usize>()) else {
        return bad("K and M must be whole numbers");
    };
    if m == 0 {
        return bad("M must be at least 1");
    }
    if k == 0 || k > m {
        return bad(&format!("K must be between 1 and {m}"));
    }
    Ok((k, m))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sweep(text: &str) -> Result<Sweep, SpecError> {
        parse(text, Path::new("."))
    }

    #[test]
    fn expands_axes_and_seeds_in_order() {
        let s = sweep(
            "base = \"paper-fig5a\"\nseeds = 2\n[set]\nduration = 1.0\n\
             [[axis]]\nkey = \"tracking.beta1\"\nvalues = [20.0, 40]\n\
             [[axis]]\nkey = \"strategy\"\nvalues = [\"sigmoid\", \"lookahead\", \"normal-tangent\"]\n",
        )
        .unwrap();
        assert_eq!(s.cases.len(), 12);
        assert_eq!(s.settings(), 6);
        let c = &s.cases[3];
        assert_eq!((c.combo.clone(), c.seed), (vec![0, 1], 2));
        assert_eq!(c.sc.tracking.beta1, 20.0);
        assert_eq!(c.sc.duration, 1.0);
        assert_eq!(s.cases[7].sc.tracking.beta1, 40.0);
        assert_eq!(c.hash, case_hash(&c.sc));
        // The normal form expands to the same sweep.
        let (spec, base) = normal_form(&s);
        let dir = std::env::temp_dir().join(format!("sweep-spec-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("base.toml"), base).unwrap();
        let back = parse(&spec, &dir).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
        assert_eq!(back.id, s.id);
    }

    #[test]
    fn ranges() {
        let s = sweep(
            "base = \"paper-fig5a\"\nseeds = [5]\n\
             [[axis]]\nkey = \"vehicles\"\nrange = { from = 3, to = 7, step = 2 }\n\
             [[axis]]\nkey = \"sensor.noise_level\"\nrange = { from = 0.0, to = 1.0, count = 3 }\n\
             [[axis]]\nkey = \"adaptive_radius\"\nvalues = [\"off\", [40.0, 150.0]]\n\
             [[axis]]\nkey = \"bias_correction\"\nvalues = [\"on\", false]\n",
        )
        .unwrap();
        assert_eq!(s.cases.len(), 3 * 3 * 2 * 2);
        assert_eq!(s.axes[0].values, vec![3.into(), 5.into(), 7.into()]);
        assert_eq!(s.axes[1].label(1), "0.5");
        assert_eq!(s.cases[0].sc.formation.adaptive_radius, None);
        assert!(s.cases[0].sc.tracking.bias_correction);
        assert_eq!(s.cases[2].sc.formation.adaptive_radius, Some([40.0, 150.0]));
    }

    fn rejects(text: &str, needle: &str) {
        let e = sweep(text).expect_err("an error").0;
        assert!(e.contains(needle), "{e:?} lacks {needle:?}");
    }

    #[test]
    fn sections_left_out_as_defaults_are_sweepable() {
        let s = sweep(
            "base = \"paper-fig5a\"\nseeds = 1\n[set]\ncomms.model = \"acoustic\"\n\
             comms.gateway = [0.0, 0.0]\n[[axis]]\nkey = \"comms.coordination\"\n\
             values = [\"delay-aware\", \"naive\"]\n",
        )
        .unwrap_or_else(|e| panic!("{}", e.0));
        assert_eq!(s.cases.len(), 2);
        assert_eq!(
            s.cases[1].sc.comms.coordination,
            fleet_common::scenario::Coordination::Naive
        );
    }

    #[test]
    fn an_axis_may_set_a_section_the_base_leaves_out() {
        let s = sweep(
            "base = \"paper-fig5a\"\nseeds = 1\n\
             [[axis]]\nkey = \"current.velocity\"\nvalues = [[0.0, 0.0], [80.0, 0.0]]\n\
             [[axis]]\nkey = \"current.tidal.period\"\nvalues = [20.0]\n",
        );
        // The tide has keys without defaults: the strict reading names one.
        let Err(e) = s else {
            panic!("a tide without its keys")
        };
        let e = e.to_string();
        assert!(
            e.contains("current.tidal.period") && e.contains("missing field"),
            "{e}"
        );
        let s = sweep(
            "base = \"paper-fig5a\"\nseeds = 1\n\
             [[axis]]\nkey = \"current.velocity\"\nvalues = [[0.0, 0.0], [80.0, 0.0]]\n\
             [[axis]]\nkey = \"navigation.fix_interval\"\nvalues = [5.0]\n",
        )
        .unwrap();
        assert_eq!(s.cases.len(), 2);
        let c = s.cases[1].sc.current.as_ref().unwrap();
        assert_eq!(c.velocity, [80.0, 0.0]);
        assert_eq!(s.cases[1].sc.navigation.as_ref().unwrap().fix_interval, 5.0);
    }

    #[test]
    fn bad_specs_name_the_key() {
        let ok = "base = \"paper-fig5a\"\nseeds = 2\n";
        rejects("base = \"paper-fig5a\"\nseedz = 2\n", "seedz");
        rejects("base = \"paper-fig5a\"\n", "`seeds`: missing");
        rejects(
            &format!("{ok}[[axis]]\nkey = \"tracking.betaX\"\nvalues = [1.0]\n"),
            "betaX",
        );
        rejects(
            &format!("{ok}[[axis]]\nkey = \"trackin.beta1\"\nvalues = [1.0]\n"),
            "no section `trackin`",
        );
        rejects(
            &format!("{ok}[[axis]]\nkey = \"tracking.beta1\"\nvalues = []\n"),
            "empty",
        );
        rejects(
            &format!("{ok}[[axis]]\nkey = \"tracking.beta1\"\nvalues = [\"fast\"]\n"),
            "invalid type",
        );
        rejects(
            &format!("{ok}[[axis]]\nkey = \"tracking.beta1\"\nvalues = [-1.0]\n"),
            "tracking.beta1",
        );
        rejects(
            &format!("{ok}[[axis]]\nkey = \"tracking\"\nvalues = [1.0]\n"),
            "is a section",
        );
        rejects(&format!("{ok}[set]\nvehicles = 2\n"), "vehicles");
        rejects("base = \"paper-fig9\"\nseeds = 1\n", "paper-fig9");
        for s in ["0/0", "4/3", "0/3", "x/2", "1"] {
            assert!(parse_shard(s).is_err(), "{s}");
        }
        assert_eq!(parse_shard("3/3"), Ok((3, 3)));
    }
}
