//! What a sweep computes from its case directories: `runs.csv`,
//! `summary.csv` (the statistics of every setting), the plots and
//! `report.md`.

use super::*;

/// The columns of `runs.csv` taken from `summary.json`: every number and
/// string of a summary (objects flattened to dotted names), but the
/// scenario's own settings, the timings and the per-process details.
pub fn metric_columns() -> Vec<String> {
    let v = serde_json::to_value(Summary::default()).expect("serialises");
    let mut out = Vec::new();
    flatten(&v, "", &mut out);
    out.into_iter().map(|(k, _)| k).collect()
}

const NOT_METRICS: [&str; 16] = [
    "scenario",
    "seed",
    "mode",
    "status",
    "terrain",
    "strategy",
    "level",
    "formation_radius",
    "wall_time_s",
    "tick_loop_s",
    "ticks_per_s",
    "faults",
    "ipc",
    "hosts",
    "placement",
    // Which program, command line and date: the same for every run of a
    // sweep but for the date, and no figure of the run.
    "provenance",
];

fn flatten(v: &serde_json::Value, prefix: &str, out: &mut Vec<(String, serde_json::Value)>) {
    let Some(obj) = v.as_object() else { return };
    for (k, x) in obj {
        if prefix.is_empty() && NOT_METRICS.contains(&k.as_str()) {
            continue;
        }
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match x {
            serde_json::Value::Object(_) => flatten(x, &key, out),
            serde_json::Value::Array(_) => {}
            _ => out.push((key, x.clone())),
        }
    }
}

fn lookup<'a>(v: &'a serde_json::Value, dotted: &str) -> &'a serde_json::Value {
    dotted.split('.').fold(v, |v, k| &v[k])
}

/// A JSON scalar as a CSV field (null: empty).
fn field(v: &serde_json::Value) -> String {
    match v {
        serde_json::Value::Null => String::new(),
        serde_json::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// RFC 4180 quoting where needed.
pub fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

fn csv_line(fields: impl IntoIterator<Item = String>) -> String {
    let mut line = fields
        .into_iter()
        .map(|f| csv_field(&f))
        .collect::<Vec<_>>()
        .join(",");
    line.push('\n');
    line
}

/// The class of a summary: `completed`, `no-contact` (never reached the
/// isocline), `holding` (fewer than three vehicles left), `degraded` (did
/// not do what it was for: docs/architecture.md) or `failed`.
pub fn status_class(summary: &serde_json::Value) -> &'static str {
    let status = summary["status"].as_str().unwrap_or("");
    let contact = !summary["tracking"]["first_contact_s"].is_null();
    match status {
        s if s.starts_with("holding") => "holding",
        "no-contact" => "no-contact",
        "degraded" => "degraded",
        "completed" if contact => "completed",
        "completed" => "no-contact",
        _ => "failed",
    }
}

fn num_field(x: Option<f64>) -> String {
    x.map(|v| v.to_string()).unwrap_or_default()
}

/// Writes `runs.csv`, `summary.csv` and `report.md` for `cases` (in sweep
/// order) from their directories; returns how many are missing.
pub(super) fn write_outputs(out: &Path, s: &Sweep, cases: &[&Case]) -> Result<usize, SpecError> {
    let read = read_runs(&out.join(CASES), s, cases);
    write(&out.join(RUNS_CSV), &read.runs_csv)?;
    let (sum, table) = summary_csv(s, &read.settings);
    write(&out.join(SUMMARY_CSV), &sum)?;
    write(
        &out.join(REPORT),
        &report(s, cases.len(), read.missing, read.wall_total, &table),
    )?;
    let plots = out.join(PLOTS);
    std::fs::create_dir_all(&plots).map_err(|e| io_err(&plots, e))?;
    let figures =
        plots::plots(s, &table, &STAT_METRICS).map_err(|e| SpecError(format!("plots: {e}")))?;
    for (name, svg) in figures {
        write(&plots.join(name), &svg)?;
    }
    Ok(read.missing)
}

/// One setting's runs: status counts and each statistic's samples.
struct Setting {
    combo: Vec<usize>,
    runs: usize,
    counts: [usize; STATUSES.len()],
    samples: Vec<Vec<f64>>,
}

/// What the case directories hold: `runs.csv`'s text, the settings in
/// order, the cases not run yet, and the wall time of those that ran.
struct Runs {
    runs_csv: String,
    settings: Vec<Setting>,
    missing: usize,
    wall_total: f64,
}

/// Reads every case (in the sweep's order, a setting's seeds together).
fn read_runs(cases_dir: &Path, s: &Sweep, cases: &[&Case]) -> Runs {
    let cols = metric_columns();
    let mut runs = Runs {
        runs_csv: csv_line(
            ["case".to_string()]
                .into_iter()
                .chain(s.axes.iter().map(|a| a.key.clone()))
                .chain(["seed", "status", "error"].map(String::from))
                .chain(cols.iter().cloned())
                .chain(["wall_time_s".to_string()]),
        ),
        settings: Vec::new(),
        missing: 0,
        wall_total: 0.0,
    };
    for c in cases {
        let r = read_case(cases_dir, &c.hash);
        let (status, error, summary, wall) = match &r {
            CaseResult::Missing => {
                runs.missing += 1;
                continue;
            }
            CaseResult::Done(v) => (
                status_class(v),
                String::new(),
                Some(v),
                v["wall_time_s"].as_f64().unwrap_or(0.0),
            ),
            CaseResult::Failed { error, wall_time_s } => {
                ("failed", error.clone(), None, *wall_time_s)
            }
        };
        runs.wall_total += wall;
        let mut row = vec![c.hash.clone()];
        row.extend(s.axes.iter().enumerate().map(|(k, a)| a.label(c.combo[k])));
        row.extend([c.seed.to_string(), status.to_string(), error]);
        for col in &cols {
            row.push(summary.map(|v| field(lookup(v, col))).unwrap_or_default());
        }
        row.push(wall.to_string());
        runs.runs_csv += &csv_line(row);
        let set = match runs.settings.last_mut() {
            Some(st) if st.combo == c.combo => st,
            _ => {
                runs.settings.push(Setting {
                    combo: c.combo.clone(),
                    runs: 0,
                    counts: [0; STATUSES.len()],
                    samples: vec![Vec::new(); STAT_METRICS.len()],
                });
                runs.settings.last_mut().expect("pushed")
            }
        };
        set.runs += 1;
        set.counts[STATUSES.iter().position(|x| *x == status).expect("a class")] += 1;
        if let Some(v) = summary {
            for (k, m) in STAT_METRICS.iter().enumerate() {
                if let Some(x) = lookup(v, m).as_f64() {
                    set.samples[k].push(x);
                }
            }
        }
    }
    runs
}

/// `summary.csv`'s text: per setting, the runs, the status counts and each
/// statistic's figures; and the same as rows for the report and plots.
fn summary_csv(s: &Sweep, settings: &[Setting]) -> (String, Vec<SettingRow>) {
    let short = |m: &str| m.rsplit('.').next().unwrap_or(m).to_string();
    let mut header: Vec<String> = s.axes.iter().map(|a| a.key.clone()).collect();
    header.push("runs".into());
    header.extend(STATUSES.iter().map(|x| x.replace('-', "_")));
    for m in STAT_METRICS {
        for st in ["n", "mean", "sd", "ci95_lo", "ci95_hi", "median", "p95"] {
            header.push(format!("{}_{st}", short(m)));
        }
    }
    let mut sum = csv_line(header);
    let mut table: Vec<SettingRow> = Vec::new();
    for st in settings {
        let labels: Vec<String> = s
            .axes
            .iter()
            .enumerate()
            .map(|(k, a)| a.label(st.combo[k]))
            .collect();
        let mut row = labels.clone();
        row.push(st.runs.to_string());
        row.extend(st.counts.iter().map(|c| c.to_string()));
        let figs: Vec<fleet_common::stats::Stats> = st
            .samples
            .iter()
            .map(|x| fleet_common::stats::stats(x))
            .collect();
        for f in &figs {
            row.push(f.n.to_string());
            row.push(num_field(f.mean));
            row.push(num_field(f.sd));
            row.push(num_field(f.ci95.map(|c| c.0)));
            row.push(num_field(f.ci95.map(|c| c.1)));
            row.push(num_field(f.median));
            row.push(num_field(f.p95));
        }
        table.push((labels, st.runs, st.counts, figs));
        sum += &csv_line(row);
    }
    (sum, table)
}

/// One setting for the report: axis labels, runs, status counts, figures.
pub(crate) type SettingRow = (
    Vec<String>,
    usize,
    [usize; STATUSES.len()],
    Vec<fleet_common::stats::Stats>,
);

/// `report.md`: the sweep, a table of the settings, the best setting.
fn report(s: &Sweep, runs: usize, missing: usize, wall_total: f64, table: &[SettingRow]) -> String {
    let mut o = String::new();
    let _ = writeln!(o, "# Sweep `{}`\n", s.name);
    let _ = writeln!(
        o,
        "Base scenario `{}`; {} settings × {} seeds = {} runs in these results ({} of the sweep's {}); {:.1} s of run wall time in all.\n",
        s.base.name,
        table.len(),
        s.seeds.len(),
        runs - missing,
        runs - missing,
        s.cases.len(),
        wall_total
    );
    if missing > 0 {
        let _ = writeln!(
            o,
            "**{missing} runs are missing** (an unfinished shard?).\n"
        );
    }
    for a in &s.axes {
        let _ = writeln!(
            o,
            "- axis `{}`: {}",
            a.key,
            a.values.iter().map(label).collect::<Vec<_>>().join(", ")
        );
    }
    let _ = writeln!(
        o,
        "\nRMS and p95: distance of the formation's centre to the true isocline from first contact on, % of r_P; mean with its 95 % confidence interval (Student's t) over the runs that reached the isocline. Failed, no-contact, holding and degraded runs are counted, not dropped.\n"
    );
    let axes: Vec<&str> = s.axes.iter().map(|a| a.key.as_str()).collect();
    let _ = writeln!(
        o,
        "| {}runs | no contact | holding | degraded | failed | RMS % | median RMS % | p95 RMS % | p95 distance % | coverage | loop s |",
        axes.iter().map(|a| format!("{a} | ")).collect::<String>()
    );
    let _ = writeln!(o, "|{}", "---|".repeat(axes.len() + 11));
    let pct = |x: Option<f64>| x.map(|v| format!("{:.2}", 100.0 * v)).unwrap_or("—".into());
    let mean_ci = |f: &fleet_common::stats::Stats, scale: f64, d: usize| match (f.mean, f.ci95) {
        (Some(m), Some((lo, hi))) => format!("{:.d$} ± {:.d$}", scale * m, scale * (hi - lo) / 2.0),
        (Some(m), None) => format!("{:.d$}", scale * m),
        _ => "—".into(),
    };
    for (labels, n, counts, figs) in table {
        let _ = writeln!(
            o,
            "| {}{n} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            labels.iter().map(|l| format!("{l} | ")).collect::<String>(),
            counts[1],
            counts[2],
            counts[3],
            counts[4],
            mean_ci(&figs[0], 100.0, 2),
            pct(figs[0].median),
            pct(figs[0].p95),
            mean_ci(&figs[2], 100.0, 2),
            mean_ci(&figs[3], 1.0, 3),
            mean_ci(&figs[4], 1.0, 1),
        );
    }
    // The best setting by mean RMS, and whether its lead exceeds the intervals.
    let mut ranked: Vec<(usize, f64)> = table
        .iter()
        .enumerate()
        .filter_map(|(i, t)| t.3[0].mean.map(|m| (i, m)))
        .collect();
    ranked.sort_by(|a, b| a.1.total_cmp(&b.1));
    if let [(b, _), (r, _), ..] = ranked.as_slice() {
        let name = |i: usize| table[i].0.join(", ");
        let (bf, rf) = (&table[*b].3[0], &table[*r].3[0]);
        let clear = match (bf.ci95, rf.ci95) {
            (Some((_, bhi)), Some((rlo, _))) => bhi < rlo,
            _ => false,
        };
        let _ = writeln!(
            o,
            "\nLowest mean RMS: **{}**; next: {}. {}",
            name(*b),
            name(*r),
            if clear {
                "Their 95 % intervals do not overlap: the lead is larger than the intervals."
            } else {
                "Their 95 % intervals overlap: the lead is within the noise of these seeds."
            }
        );
    }
    o
}
