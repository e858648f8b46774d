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

use clap::Args;
use fleet_common::rundir::{RunDir, Summary};
use fleet_common::scenario::{Scenario, Strategy};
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
    /// reference (in-process, identical to lockstep) | lockstep.
    #[arg(long, default_value = "reference")]
    pub mode: String,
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

/// One row of the comparison.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Method {
    Paper(Strategy),
    BiasCorrected,
    Adaptive,
    GradientKf,
}

impl Method {
    pub const ALL: [Method; 6] = [
        Method::Paper(Strategy::NormalTangent),
        Method::Paper(Strategy::Sigmoid),
        Method::Paper(Strategy::Lookahead),
        Method::BiasCorrected,
        Method::Adaptive,
        Method::GradientKf,
    ];

    pub fn label(self) -> &'static str {
        match self {
            Method::Paper(s) => s.as_str(),
            Method::BiasCorrected => "bias-corrected",
            Method::Adaptive => "adaptive-radius",
            Method::GradientKf => "gradient-kf",
        }
    }
}

/// Default bounds of the adaptive method, × r_P.
pub const ADAPTIVE_DEFAULT: [f64; 2] = [0.4, 1.5];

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
pub struct Row {
    pub scenario: String,
    pub method: Method,
    pub dir: PathBuf,
    pub summary: Option<Summary>,
    pub error: Option<String>,
}

/// `base` run with method `m` (`bounds`: the adaptive method's, if given).
pub fn with_method(base: &Scenario, m: Method, bounds: Option<[f64; 2]>) -> Scenario {
    let mut sc = base.clone();
    sc.tracking.bias_correction = false;
    sc.formation.adaptive_radius = None;
    match m {
        Method::Paper(s) => sc.tracking.strategy = s,
        Method::BiasCorrected => {
            sc.tracking.strategy = Strategy::NormalTangent;
            sc.tracking.bias_correction = true;
        }
        Method::Adaptive => {
            sc.tracking.strategy = Strategy::NormalTangent;
            let r = sc.formation.radius;
            sc.formation.adaptive_radius =
                Some(bounds.unwrap_or([ADAPTIVE_DEFAULT[0] * r, ADAPTIVE_DEFAULT[1] * r]));
        }
        Method::GradientKf => sc.tracking.strategy = Strategy::GradientKf,
    }
    sc
}

/// Runs the comparison; prints the table and writes comparison.md/.svg.
pub fn run(a: &CompareArgs) -> Result<PathBuf, UsageError> {
    if !matches!(a.mode.as_str(), "reference" | "lockstep") {
        return Err(UsageError(format!(
            "--mode {}: compare runs in reference or lockstep mode",
            a.mode
        )));
    }
    if let Some(n) = a.seeds {
        if a.mode != "reference" {
            return Err(UsageError(format!(
                "--seeds {n} --mode {}: compare with seeds runs in reference mode",
                a.mode
            )));
        }
        if !(2..=100_000).contains(&n) {
            return Err(UsageError(format!(
                "--seeds {n}: expected 2 to 100000 (an interval needs two runs)"
            )));
        }
    }
    let methods: Vec<Method> = match &a.only {
        None => Method::ALL.to_vec(),
        Some(list) => list
            .split(',')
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
            .collect::<Result<_, _>>()?,
    };
    let scenarios = if a.scenario.is_empty() {
        default_scenarios()
    } else {
        a.scenario.clone()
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
        let (sc, _) = resolve_scenario(&args)?;
        resolved.push(sc);
    }
    std::fs::create_dir_all(&out)
        .map_err(|e| UsageError(format!("--out {}: {e}", out.display())))?;
    if let Some(n) = a.seeds {
        return crate::seeded::run_seeded(a, &methods, &resolved, bounds, &out, n).map(|_| out);
    }
    let mut rows = Vec::new();
    let mut k = 0;
    for base in &resolved {
        for &m in &methods {
            k += 1;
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
                mode: a.mode.clone(),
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
                    Outcome::Interrupted => {
                        return Err(UsageError("interrupted".into()));
                    }
                },
            };
            rows.push(Row {
                scenario: sc.name.clone(),
                method: m,
                dir,
                summary,
                error,
            });
        }
    }
    let md = table(&rows, &a.mode);
    std::fs::write(out.join("comparison.md"), &md)
        .map_err(|e| UsageError(format!("comparison.md: {e}")))?;
    std::fs::write(out.join("comparison.svg"), svg(&rows))
        .map_err(|e| UsageError(format!("comparison.svg: {e}")))?;
    println!("{md}");
    println!("Results: {}", out.display());
    Ok(out)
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

/// A grouped bar chart of the RMS distance (% of r_P), one group per scenario.
pub fn svg(rows: &[Row]) -> String {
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
    let colours = [
        "#4e79a7", "#f28e2b", "#e15759", "#76b7b2", "#59a14f", "#b07aa1",
    ];
    let vmax = rows
        .iter()
        .filter_map(|r| r.summary.as_ref().and_then(rms_pct))
        .fold(1.0f64, f64::max)
        * 1.1;
    let (w, h, left, top, bottom) = (900.0, 420.0, 60.0, 40.0, 60.0);
    let plot_h = h - top - bottom;
    let group_w = (w - left - 20.0) / scen.len().max(1) as f64;
    let bar_w = group_w * 0.8 / meth.len().max(1) as f64;
    let mut o = String::new();
    let _ = writeln!(
        o,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="sans-serif" font-size="12">"#
    );
    let _ = writeln!(
        o,
        r#"<rect width="100%" height="100%" fill="white"/><text x="{left}" y="20" font-size="14">RMS distance of the centre to the true isocline, % of r_P</text>"#
    );
    for k in 0..=4 {
        let v = vmax * k as f64 / 4.0;
        let y = top + plot_h * (1.0 - v / vmax);
        let _ = writeln!(
            o,
            r##"<line x1="{left}" x2="{}" y1="{y:.1}" y2="{y:.1}" stroke="#ddd"/><text x="{}" y="{:.1}" text-anchor="end">{v:.1}</text>"##,
            w - 20.0,
            left - 5.0,
            y + 4.0
        );
    }
    for (i, s) in scen.iter().enumerate() {
        let x0 = left + group_w * i as f64 + group_w * 0.1;
        for (j, m) in meth.iter().enumerate() {
            let v = rows
                .iter()
                .find(|r| r.scenario == *s && r.method == *m)
                .and_then(|r| r.summary.as_ref().and_then(rms_pct));
            let x = x0 + bar_w * j as f64;
            if let Some(v) = v {
                let bh = plot_h * v / vmax;
                let _ = writeln!(
                    o,
                    r#"<rect x="{x:.1}" y="{:.1}" width="{:.1}" height="{bh:.1}" fill="{}"><title>{} {}: {v:.2} %</title></rect><text x="{:.1}" y="{:.1}" text-anchor="middle" font-size="9">{v:.2}</text>"#,
                    top + plot_h - bh,
                    bar_w * 0.9,
                    colours[j % colours.len()],
                    s,
                    m.label(),
                    x + bar_w * 0.45,
                    top + plot_h - bh - 3.0
                );
            }
        }
        let _ = writeln!(
            o,
            r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">{s}</text>"#,
            x0 + group_w * 0.4,
            top + plot_h + 18.0
        );
    }
    for (j, m) in meth.iter().enumerate() {
        let x = left + 140.0 * j as f64;
        let y = h - 15.0;
        let _ = writeln!(
            o,
            r#"<rect x="{x}" y="{}" width="10" height="10" fill="{}"/><text x="{}" y="{y}">{}</text>"#,
            y - 9.0,
            colours[j % colours.len()],
            x + 14.0,
            m.label()
        );
    }
    o.push_str("</svg>\n");
    o
}
