//! `launch.sh compare`: every method on the same scenarios and seeds, one
//! complete run directory per (scenario, method), and a table of the
//! figures of merit (`comparison.md`) with a bar chart (`comparison.svg`).
//!
//! Methods: the paper's three strategies as the scenario configures them
//! (bias correction and adaptive radius forced off), strategy 1 with bias
//! correction, strategy 1 with the adaptive radius, and the `gradient-kf`
//! baseline. Each run is an ordinary launcher run (default `--mode
//! reference`, which writes byte for byte what the lockstep fleet writes, a
//! test checks that; `--mode lockstep` runs the processes).

pub use crate::method::{with_method, Method, ADAPTIVE_DEFAULT};
use clap::Args;
use fleet_common::rundir::{RunDir, Summary};
use fleet_common::scenario::Scenario;
use fleet_launcher::options::{RunArgs, UsageError};
use fleet_launcher::resolve::{parse_adaptive_radius, resolve_scenario};
use fleet_launcher::{execute, plan, Outcome};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Options of `launch.sh compare`.
#[derive(Args, Debug, Clone, Default)]
pub struct CompareArgs {
    /// A scenario file or built-in name (repeatable; default: paper-fig5a,
    /// paper-fig5b and the real-bathymetry scenarios under scenarios/).
    #[arg(long, value_name = "FILE|NAME")]
    pub scenario: Vec<String>,
    /// Output directory (default runs/compare-<time>).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// reference (in-process, identical to lockstep) or lockstep.
    #[arg(long, value_enum, default_value_t = crate::RunMode::Reference)]
    pub mode: crate::RunMode,
    /// Seed of every run (default: each scenario's own).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Bounds of the adaptive method, MIN,MAX (default 0.4,1.5 × r_P).
    #[arg(long, value_name = "MIN,MAX")]
    pub adaptive_radius: Option<String>,
    /// Only these methods, comma-separated: normal-tangent, sigmoid,
    /// lookahead, bias-corrected, adaptive-radius, gradient-kf.
    #[arg(long, value_name = "M,M,...")]
    pub only: Option<String>,
    /// Fleet name prefix (lockstep mode).
    #[arg(long, default_value = "compare")]
    pub fleet: String,
    /// Run every method on seeds 1..=N (reference mode, on every core):
    /// the table gives each method's mean with its 95 % interval and says
    /// whether the best method's lead exceeds the intervals.
    #[arg(long, value_name = "N", conflicts_with = "seed")]
    pub seeds: Option<u64>,
}

/// The default scenarios: two paper runs and every real-terrain file.
pub fn default_scenarios() -> Vec<String> {
    let mut v = vec!["paper-fig5a".to_string(), "paper-fig5b".to_string()];
    let dir = if Path::new("scenarios").is_dir() {
        PathBuf::from("scenarios")
    } else {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios")
    };
    for f in ["strait-of-georgia.toml", "strait-of-georgia-km.toml"] {
        let p = dir.join(f);
        if p.is_file() {
            v.push(p.to_string_lossy().into_owned());
        }
    }
    v
}

/// One finished run.
#[derive(Debug)]
pub struct Row {
    pub scenario: String,
    pub method: Method,
    pub dir: PathBuf,
    pub summary: Option<Summary>,
    pub error: Option<String>,
}

/// Runs the comparison; prints the table and writes comparison.md/.svg.
pub fn run(a: &CompareArgs) -> Result<PathBuf, UsageError> {
    if let Some(n) = a.seeds {
        if a.mode != crate::RunMode::Reference {
            return Err(UsageError(format!(
                "--seeds {n} --mode {}: compare with seeds runs in reference mode",
                a.mode.as_str()
            )));
        }
        if !(2..=100_000).contains(&n) {
            return Err(UsageError(format!(
                "--seeds {n}: expected 2 to 100000 (an interval needs two runs)"
            )));
        }
    }
    let methods = methods(a.only.as_deref())?;
    let scenarios = match a.scenario.is_empty() {
        true => default_scenarios(),
        false => a.scenario.clone(),
    };
    let bounds = a
        .adaptive_radius
        .as_deref()
        .map(parse_adaptive_radius)
        .transpose()?;
    let out = a.out.clone().unwrap_or_else(|| {
        PathBuf::from("runs").join(format!("compare-{}", fleet_launcher::report::timestamp()))
    });
    if std::fs::read_dir(&out).is_ok_and(|mut d| d.next().is_some()) {
        return Err(UsageError(format!(
            "--out {}: the directory exists and is not empty",
            out.display()
        )));
    }
    // Resolve every scenario first: a bad one fails before any run.
    let mut resolved = Vec::new();
    for spec in &scenarios {
        let args = RunArgs {
            scenario: Some(spec.clone()),
            seed: a.seed,
            ..Default::default()
        };
        resolved.push(resolve_scenario(&args)?);
    }
    std::fs::create_dir_all(&out)
        .map_err(|e| UsageError(format!("--out {}: {e}", out.display())))?;
    if let Some(n) = a.seeds {
        return crate::seeded::run_seeded(&methods, &resolved, bounds, &out, n).map(|_| out);
    }
    let mut rows = Vec::new();
    for base in &resolved {
        for &m in &methods {
            let k = rows.len() + 1;
            rows.push(run_method(a, base, m, bounds, &out, k)?);
        }
    }
    let md = table(&rows, a.mode.as_str());
    std::fs::write(out.join("comparison.md"), &md)
        .map_err(|e| UsageError(format!("comparison.md: {e}")))?;
    let chart = svg(&rows).map_err(|e| UsageError(format!("comparison.svg: {e}")))?;
    std::fs::write(out.join("comparison.svg"), chart)
        .map_err(|e| UsageError(format!("comparison.svg: {e}")))?;
    println!("{md}");
    println!("Results: {}", out.display());
    Ok(out)
}

/// The methods `--only` names (all by default).
fn methods(only: Option<&str>) -> Result<Vec<Method>, UsageError> {
    let Some(list) = only else {
        return Ok(Method::ALL.to_vec());
    };
    list.split(',')
        .map(|l| {
            Method::ALL
                .into_iter()
                .find(|m| m.label() == l.trim())
                .ok_or_else(|| {
                    UsageError(format!(
                        "--only {list}: `{l}` is not one of {}",
                        Method::ALL.map(|m| m.label()).join(", ")
                    ))
                })
        })
        .collect()
}

/// Runs method `m` on `base` (the `k`-th run of the comparison) into
/// `out/<scenario>/<method>`.
fn run_method(
    a: &CompareArgs,
    base: &Scenario,
    m: Method,
    bounds: Option<[f64; 2]>,
    out: &Path,
    k: usize,
) -> Result<Row, UsageError> {
    let sc = with_method(base, m, bounds);
    let sdir = out.join(&sc.name);
    let _ = std::fs::create_dir_all(&sdir);
    let file = sdir.join(format!("{}.toml", m.label()));
    std::fs::write(&file, sc.to_toml())
        .map_err(|e| UsageError(format!("{}: {e}", file.display())))?;
    let dir = sdir.join(m.label());
    let args = RunArgs {
        scenario: Some(file.to_string_lossy().into_owned()),
        out: Some(dir.clone()),
        mode: a.mode.into(),
        speed: 1.0,
        fleet: format!("{}-{}-{k}", a.fleet, std::process::id()),
        quiet: true,
        ..Default::default()
    };
    eprintln!("compare: {} / {} ...", sc.name, m.label());
    let (summary, error) = match plan(&args) {
        Err(e) => (None, Some(e.to_string())),
        Ok(p) => match execute(&args, p) {
            Outcome::Completed(d) => (read_summary(&d), None),
            Outcome::Failed(why) => (read_summary(&dir), Some(why.to_string())),
            Outcome::Interrupted => return Err(UsageError("interrupted".into())),
        },
    };
    Ok(Row {
        scenario: sc.name.clone(),
        method: m,
        dir,
        summary,
        error,
    })
}

fn read_summary(dir: &Path) -> Option<Summary> {
    RunDir::new(dir).read_summary().ok()
}

/// RMS distance in % of the nominal r_P, or None.
pub fn rms_pct(s: &Summary) -> Option<f64> {
    s.tracking.rms_distance_rel.map(|x| 100.0 * x)
}

/// The markdown table.
pub fn table(rows: &[Row], mode: &str) -> String {
    let mut o = String::new();
    let _ = writeln!(
        o,
        "# Comparison ({mode} mode; distances from first contact to the end, in % of the nominal r_P)\n"
    );
    let _ = writeln!(
        o,
        "| scenario | method | RMS | p95 | max | coverage | loop s | RMS path curvature 1/unit | RMS ω rad/s | radius RMS err | status |"
    );
    let _ = writeln!(o, "|---|---|---|---|---|---|---|---|---|---|---|");
    for r in rows {
        let Some(s) = &r.summary else {
            let _ = writeln!(
                o,
                "| `{}` | {} | — | — | — | — | — | — | — | — | {} |",
                r.scenario,
                r.method.label(),
                r.error.as_deref().unwrap_or("failed").replace('|', "/")
            );
            continue;
        };
        let t = &s.tracking;
        let pct = |v: Option<f64>| {
            v.map(|x| format!("{:.2} %", 100.0 * x))
                .unwrap_or_else(|| "—".into())
        };
        let num =
            |v: Option<f64>, d: usize| v.map(|x| format!("{x:.d$}")).unwrap_or_else(|| "—".into());
        let max = t
            .max_distance
            .map(|m| format!("{:.2} %", 100.0 * m / s.formation_radius))
            .unwrap_or_else(|| "—".into());
        let _ = writeln!(
            o,
            "| `{}` | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            r.scenario,
            r.method.label(),
            pct(t.rms_distance_rel),
            pct(t.p95_distance_rel),
            max,
            t.coverage
                .map(|c| format!("{:.3}", c))
                .unwrap_or_else(|| "—".into()),
            num(t.loop_time_s, 1),
            s.smoothness
                .rms_path_curvature
                .map(|x| format!("{x:.2e}"))
                .unwrap_or_else(|| "—".into()),
            num(s.smoothness.rms_omega, 3),
            pct(s.formation.rms_radius_error_rel),
            match &r.error {
                Some(e) => e.replace('|', "/"),
                None => s.status.clone(),
            }
        );
    }
    let _ = writeln!(
        o,
        "\nEach run's directory is `<scenario>/<method>/`; its exact scenario is `<scenario>/<method>.toml`."
    );
    o
}

/// The bar chart of `comparison.svg`: the RMS distance (% of r_P) of every
/// method, grouped by scenario.
pub fn svg(rows: &[Row]) -> Result<String, fleet_plot::PlotError> {
    let mut scen: Vec<&str> = Vec::new();
    let mut meth: Vec<Method> = Vec::new();
    for r in rows {
        if !scen.contains(&r.scenario.as_str()) {
            scen.push(&r.scenario);
        }
        if !meth.contains(&r.method) {
            meth.push(r.method);
        }
    }
    let series: Vec<(String, Vec<Option<f64>>)> = meth
        .iter()
        .map(|m| {
            let values = scen
                .iter()
                .map(|s| {
                    rows.iter()
                        .find(|r| r.scenario == *s && r.method == *m)
                        .and_then(|r| r.summary.as_ref().and_then(rms_pct))
                })
                .collect();
            (m.label().to_string(), values)
        })
        .collect();
    let groups: Vec<String> = scen.iter().map(|s| s.to_string()).collect();
    fleet_plot::charts::bars_svg(
        "RMS distance of the centre to the true isocline, % of r_P",
        &groups,
        &series,
        "% of r_P",
    )
}
