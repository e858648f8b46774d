//! How fast a campaign runs: a sweep of many short runs on every core
//! against one job, and its memory.

use super::*;

/// What campaigns spend their time in: the reference loop of
/// `paper-fig5a` with and without its per-tick rows, and `sweep` runs of
/// it (summaries only) on one job and on every core, with the sweep's
/// peak memory (which must not grow with the number of runs).
pub(crate) fn campaign_speed(dir: &Path, quick: bool) -> Result<(), BenchError> {
    use fleet_campaign::sweep::{run_one, Keep};
    let sc = Scenario::builtin("paper-fig5a").expect("built-in");
    let terrain = fleet_world::terrain::load_terrain(&sc.terrain, Path::new("."))
        .map_err(|e| UsageError(format!("terrain: {e}")))?;
    for (keep, measure) in [
        (Keep::Csv, "reference_rows_ticks_per_s"),
        (Keep::Summary, "reference_no_rows_ticks_per_s"),
    ] {
        let d = dir.join(measure);
        std::fs::create_dir_all(&d).map_err(|source| BenchError::File {
            path: d.clone(),
            source,
        })?;
        let s = run_one(&sc, &terrain, None, &d, keep, || false)
            .map_err(UsageError)?
            .ok_or(BenchError::Interrupted)?;
        line(measure, Some(5), s.ticks_per_s.unwrap_or(0.0), "ticks/s");
    }
    reference_split(&sc, &terrain)?;
    let exe = std::env::current_exe().map_err(BenchError::Spawn)?;
    let sweep = |runs: usize, jobs: usize| -> Result<(f64, f64), BenchError> {
        let spec = dir.join(format!("sweep-{runs}.toml"));
        std::fs::write(&spec, format!("base = \"paper-fig5a\"\nseeds = {runs}\n")).map_err(
            |source| BenchError::File {
                path: spec.clone(),
                source,
            },
        )?;
        let out = dir.join(format!("sweep-{runs}-{jobs}"));
        let t = Instant::now();
        let o = std::process::Command::new(&exe)
            .arg("sweep")
            .arg(&spec)
            .arg("--out")
            .arg(&out)
            .args(["--quiet", "--jobs", &jobs.to_string()])
            .output()
            .map_err(BenchError::Spawn)?;
        let wall = t.elapsed().as_secs_f64();
        if !o.status.success() {
            return Err(BenchError::Peer("a sweep failed"));
        }
        let _ = std::fs::remove_dir_all(&out);
        let text = String::from_utf8_lossy(&o.stdout);
        let rss = text
            .split("peak RSS ")
            .nth(1)
            .and_then(|r| r.split_whitespace().next())
            .and_then(|v| v.parse().ok())
            .unwrap_or(0.0);
        Ok((wall, rss))
    };
    let runs = if quick { 20 } else { 200 };
    let all = num_cpus();
    let (w1, _) = sweep(runs, 1)?;
    // Peak memory at the same --jobs for both sizes: it is that of the
    // runs at once, not of the number of runs.
    let (wn, rss_small) = sweep(runs, all)?;
    line_at("sweep_runs_per_s", 5, "jobs-1", runs as f64 / w1, "runs/s");
    line_at(
        "sweep_runs_per_s",
        5,
        "jobs-all",
        runs as f64 / wn,
        "runs/s",
    );
    line("sweep_jobs_all_over_jobs_1", Some(5), w1 / wn, "ratio");
    let big = if quick { 100 } else { 1000 };
    let (wb, rss_big) = sweep(big, all)?;
    line(&format!("sweep_{big}_runs_wall_s"), Some(5), wb, "s");
    line(
        &format!("sweep_{runs}_runs_peak_rss_mb"),
        Some(5),
        rss_small,
        "MB",
    );
    line(
        &format!("sweep_{big}_runs_peak_rss_mb"),
        Some(5),
        rss_big,
        "MB",
    );
    Ok(())
}
