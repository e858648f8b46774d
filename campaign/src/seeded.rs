//! `launch.sh compare --seeds N`: every method on seeds 1..=N of every
//! scenario, in the reference loop on every core (summaries only); the
//! table gives each method's mean and 95 % interval, and says per scenario
//! whether the best method's lead is larger than the intervals.

use crate::method::{with_method, Method};
use crate::sweep::{run_one, Keep};
use fleet_common::rundir::{RunDir, Summary};
use fleet_common::scenario::Scenario;
use fleet_common::stats::{stats, Stats};
use fleet_launcher::options::UsageError;
use fleet_world::metrics::TrueIsocline;
use fleet_world::terrain::load_terrain;
use std::fmt::Write as _;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

struct Job {
    scenario: usize,
    method: usize,
    sc: Scenario,
}

/// Runs the seeded comparison into `out` (which exists and is empty).
pub(crate) fn run_seeded(
    methods: &[Method],
    scenarios: &[Scenario],
    bounds: Option<[f64; 2]>,
    out: &Path,
    n: u64,
) -> Result<(), UsageError> {
    let mut terrains = Vec::new();
    let mut truths = Vec::new();
    for sc in scenarios {
        let t = load_terrain(&sc.terrain, Path::new("."))
            .map_err(|e| UsageError(format!("{}: terrain: {e}", sc.name)))?;
        fleet_world::current::load_scenario_grids(sc, Path::new("."))
            .map_err(|e| UsageError(format!("{}: {e}", sc.name)))?;
        truths.push(Arc::new(TrueIsocline::extract(&t, sc.level)));
        terrains.push(t);
    }
    let mut jobs = Vec::new();
    for (si, base) in scenarios.iter().enumerate() {
        for (mi, &m) in methods.iter().enumerate() {
            for seed in 1..=n {
                let mut sc = with_method(base, m, bounds);
                sc.seed = seed;
                sc.validate()?;
                jobs.push(Job {
                    scenario: si,
                    method: mi,
                    sc,
                });
            }
        }
    }
    let results: Mutex<Vec<Option<Result<Summary, String>>>> =
        Mutex::new((0..jobs.len()).map(|_| None).collect());
    let next = AtomicUsize::new(0);
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    eprintln!(
        "compare: {} scenarios × {} methods × {n} seeds = {} runs on {threads} threads",
        scenarios.len(),
        methods.len(),
        jobs.len()
    );
    std::thread::scope(|s| {
        for _ in 0..threads.min(jobs.len()) {
            s.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some(j) = jobs.get(i) else { break };
                let dir = out
                    .join(&j.sc.name)
                    .join(methods[j.method].label())
                    .join(format!("seed-{}", j.sc.seed));
                let r = std::fs::create_dir_all(&dir)
                    .map_err(|e| format!("{}: {e}", dir.display()))
                    .and_then(|_| {
                        run_one(
                            &j.sc,
                            &terrains[j.scenario],
                            Some(&truths[j.scenario]),
                            &dir,
                            Keep::Summary,
                            || false,
                        )
                    })
                    .and_then(|s| s.ok_or_else(|| "stopped".to_string()))
                    .and_then(|s| {
                        let rd = RunDir::new(&dir);
                        rd.write_scenario(&j.sc).map_err(|e| e.to_string())?;
                        rd.write_summary(&s).map_err(|e| e.to_string())?;
                        Ok(s)
                    });
                results.lock().expect("not poisoned")[i] = Some(r);
            });
        }
    });
    let results = results.into_inner().expect("not poisoned");
    let md = table(methods, scenarios, &jobs, &results, n);
    std::fs::write(out.join("comparison.md"), &md)
        .map_err(|e| UsageError(format!("comparison.md: {e}")))?;
    println!("{md}");
    println!("Results: {}", out.display());
    Ok(())
}

fn table(
    methods: &[Method],
    scenarios: &[Scenario],
    jobs: &[Job],
    results: &[Option<Result<Summary, String>>],
    n: u64,
) -> String {
    let mut o = String::new();
    let _ = writeln!(
        o,
        "# Comparison over seeds 1..={n} (reference mode; distances from first contact to the end, in % of the nominal r_P; mean ± half-width of its 95 % interval, Student's t)\n"
    );
    let _ = writeln!(
        o,
        "| scenario | method | runs | no contact | holding | failed | RMS | p95 | coverage | loop s |"
    );
    let _ = writeln!(o, "|---|---|---|---|---|---|---|---|---|---|");
    let mut verdicts = String::new();
    for (si, sc) in scenarios.iter().enumerate() {
        let mut rms: Vec<(usize, Stats)> = Vec::new();
        for (mi, m) in methods.iter().enumerate() {
            let mine: Vec<&Option<Result<Summary, String>>> = jobs
                .iter()
                .zip(results)
                .filter(|(j, _)| j.scenario == si && j.method == mi)
                .map(|(_, r)| r)
                .collect();
            let ok: Vec<&Summary> = mine
                .iter()
                .filter_map(|r| r.as_ref()?.as_ref().ok())
                .collect();
            let failed = mine.len() - ok.len();
            let holding = ok
                .iter()
                .filter(|s| s.status.starts_with("holding"))
                .count();
            let no_contact = ok
                .iter()
                .filter(|s| s.tracking.first_contact_s.is_none())
                .count();
            let fig = |f: fn(&Summary) -> Option<f64>| {
                stats(&ok.iter().filter_map(|s| f(s)).collect::<Vec<_>>())
            };
            let r = fig(|s| s.tracking.rms_distance_rel);
            let p = fig(|s| s.tracking.p95_distance_rel);
            let c = fig(|s| s.tracking.coverage);
            let l = fig(|s| s.tracking.loop_time_s);
            let show = |st: &Stats, scale: f64, d: usize| match (st.mean, st.ci95) {
                (Some(m), Some((lo, hi))) => {
                    format!("{:.d$} ± {:.d$}", scale * m, scale * (hi - lo) / 2.0)
                }
                (Some(m), None) => format!("{:.d$}", scale * m),
                _ => "—".into(),
            };
            let _ = writeln!(
                o,
                "| `{}` | {} | {} | {no_contact} | {holding} | {failed} | {} % | {} % | {} | {} |",
                sc.name,
                m.label(),
                mine.len(),
                show(&r, 100.0, 2),
                show(&p, 100.0, 2),
                show(&c, 1.0, 3),
                show(&l, 1.0, 1)
            );
            if r.mean.is_some() {
                rms.push((mi, r));
            }
        }
        rms.sort_by(|a, b| a.1.mean.unwrap_or(0.0).total_cmp(&b.1.mean.unwrap_or(0.0)));
        if let [(b, bs), (r, rs), ..] = rms.as_slice() {
            let clear = matches!((bs.ci95, rs.ci95), (Some((_, bhi)), Some((rlo, _))) if bhi < rlo);
            let _ = writeln!(
                verdicts,
                "- `{}`: lowest mean RMS **{}** ({:.2} %), next {} ({:.2} %): {}",
                sc.name,
                methods[*b].label(),
                100.0 * bs.mean.unwrap_or(0.0),
                methods[*r].label(),
                100.0 * rs.mean.unwrap_or(0.0),
                if clear {
                    "the lead is larger than the intervals (they do not overlap)"
                } else {
                    "the lead is within the intervals (they overlap): not resolved by these seeds"
                }
            );
        }
    }
    let _ = writeln!(o, "\n{verdicts}");
    let _ = writeln!(
        o,
        "Each run's directory is `<scenario>/<method>/seed-<s>/` (its summary.json and exact scenario.toml)."
    );
    o
}
