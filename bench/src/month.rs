//! `launch.sh bench month`: a mission at the scale of Leonard et al.'s
//! glider fleet (6 vehicles, 24 simulated days), in lockstep over
//! acoustic links with the recording on and a vehicle killed and
//! restarted on the way: its wall time, its speed and the size of its run
//! directory with the default rows kept (docs/long-missions.md). The run
//! directory is kept (`--out`, default `runs/bench-month-<time>`).

use crate::{line, run_one, BenchError};
use fleet_common::rundir::RunDir;
use fleet_common::scenario::{resolve_file, Scenario};
use fleet_launcher::options::Mode;
use std::path::{Path, PathBuf};

/// The scenario file, under the project's `scenarios/`.
const SCENARIO: &str = "month-strait-of-georgia.toml";
/// A simulated day, s.
const DAY: f64 = 86_400.0;

/// Runs the month (`quick`: its first day) into `out`.
pub fn run_month(root: &Path, out: &Path, quick: bool) -> Result<(), BenchError> {
    let file = root.join("scenarios").join(SCENARIO);
    let text = std::fs::read_to_string(&file).map_err(|source| BenchError::File {
        path: file.clone(),
        source,
    })?;
    let mut sc = Scenario::from_toml(&text)
        .map_err(|e| BenchError::Scenario(format!("{}: {e}", file.display())))?;
    if let Some(t) = &sc.terrain.file {
        sc.terrain.file = Some(resolve_file(t, &root.join("scenarios")));
    }
    // The kill on day 5 (quick: after 6 h), the restart an hour later.
    let (duration, kill_s) = match quick {
        true => (DAY, 0.25 * DAY),
        false => (sc.duration, 5.0 * DAY),
    };
    sc.duration = duration;
    std::fs::create_dir_all(out).map_err(|source| BenchError::File {
        path: out.to_path_buf(),
        source,
    })?;
    eprintln!(
        "bench month: {} vehicles, {:.0} simulated days ({} ticks), lockstep, acoustic links, \
         --record, vehicle 3 killed at {:.0} h and restarted an hour later; rows of one tick in {}",
        sc.vehicles,
        duration / DAY,
        sc.ticks(),
        kill_s / 3600.0,
        sc.row_every()
    );
    // `out/run.toml` and the run directory `out/run`, with a progress line.
    let s = run_one(out, "run", &sc, Mode::Lockstep, |a| {
        a.quiet = false;
        a.record = true;
        a.kill = vec![format!("3@{kill_s}")];
        a.restart = vec![format!("3@{}", kill_s + 3600.0)];
    })?;
    let dir = out.join("run");
    let n = Some(sc.vehicles);
    line("month_sim_days", n, s.sim_time_s / DAY, "days");
    line("month_wall_time", n, s.wall_time_s, "s");
    if let Some(r) = s.ticks_per_s {
        line("month_ticks_per_s", n, r, "ticks/s");
    }
    // The world measures the run on every tick, and keeps what it needs
    // for that in memory: its peak is the mission's memory cost.
    for st in RunDir::new(&dir).read_ipc_stats()? {
        if st.node == "world" || st.node == "coordinator" {
            line(
                &format!("month_peak_rss_{}", st.node),
                n,
                st.max_rss_kb as f64 / 1024.0,
                "MB",
            );
        }
    }
    for (name, bytes) in sizes(&dir)? {
        line(&format!("month_size_{name}"), n, bytes as f64 / 1e6, "MB");
    }
    if let Some(r) = s.tracking.rms_distance_rel {
        line("month_rms_distance_rel", n, r, "r_P");
    }
    if let Some(c) = s.tracking.coverage {
        line("month_coverage", n, c, "fraction");
    }
    eprintln!(
        "bench month: {} ({}), run directory {}",
        s.status,
        s.reason.as_deref().unwrap_or("as planned"),
        dir.display()
    );
    Ok(())
}

/// The run directory's size in bytes, whole (`total`) and of each of its
/// large files.
fn sizes(dir: &Path) -> Result<Vec<(String, u64)>, BenchError> {
    let read = |p: &Path| {
        std::fs::read_dir(p).map_err(|source| BenchError::File {
            path: p.to_path_buf(),
            source,
        })
    };
    let mut total = 0;
    let mut out = Vec::new();
    let mut stack: Vec<PathBuf> = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in read(&d)?.flatten() {
            let Ok(m) = e.metadata() else { continue };
            if m.is_dir() {
                stack.push(e.path());
                continue;
            }
            total += m.len();
            let name = e.file_name().to_string_lossy().into_owned();
            if ["vehicles.csv", "formation.csv", "bus.rec"].contains(&name.as_str()) {
                out.push((name.replace('.', "_"), m.len()));
            }
        }
    }
    out.sort();
    out.push(("total".into(), total));
    Ok(out)
}
