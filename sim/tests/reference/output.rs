//! `[output]`: a run that keeps fewer rows writes exactly the full run's
//! rows of ticks 0, k, 2k, ... and of its last tick, and measures the same
//! metrics, bit for bit (they are taken from every tick either way).

use fleet_common::rundir::Metrics;
use fleet_common::scenario::{Scenario, AUTO_ROW_TICKS};
use fleet_sim::run_reference;
use fleet_tests::scratch::Scratch;
use fleet_world::terrain::load_terrain;
use std::path::Path;

/// The lines of `file` in `dir` after the header, and the header.
fn lines(dir: &Path, file: &str) -> (String, Vec<String>) {
    let text = std::fs::read_to_string(dir.join(file)).unwrap();
    let mut it = text.lines().map(str::to_string);
    let header = it.next().expect("a header");
    (header, it.collect())
}

fn run(sc: &Scenario, tag: &str) -> (Scratch, Metrics) {
    let terrain = load_terrain(&sc.terrain, Path::new(".")).unwrap();
    let dir = Scratch::new(tag);
    let m = run_reference(sc, terrain, dir.path(), &[], |_, _, _| {}).unwrap();
    (dir, m)
}

/// The rows a file thinned to one tick in `k` must hold: those of ticks
/// 0, k, 2k, ... and of the last tick, `per_tick` lines a tick.
fn thinned(full: &[String], per_tick: usize, k: usize) -> Vec<String> {
    let ticks = full.len() / per_tick;
    let mut keep: Vec<usize> = (0..ticks).step_by(k).collect();
    if keep.last() != Some(&(ticks - 1)) {
        keep.push(ticks - 1);
    }
    keep.iter()
        .flat_map(|t| full[t * per_tick..(t + 1) * per_tick].iter().cloned())
        .collect()
}

#[test]
fn a_row_period_keeps_every_kth_row_of_the_full_files_and_the_same_metrics() {
    let full_sc = Scenario::builtin("paper-fig5a").unwrap();
    // 37 ticks of 0.01 s; the run's 6,000 ticks end off that grid (5,999
    // is not a multiple of 37), so the last tick is written on its own.
    let thin_sc = full_sc.with_value("output.row_period", "0.37").unwrap();
    assert_eq!((full_sc.row_every(), thin_sc.row_every()), (1, 37));
    let (full, mf) = run(&full_sc, "rows-full");
    let (thin, mt) = run(&thin_sc, "rows-thin");
    let n = full_sc.vehicles;
    for (file, per_tick) in [("vehicles.csv", n), ("formation.csv", 1)] {
        let (hf, rf) = lines(full.path(), file);
        let (ht, rt) = lines(thin.path(), file);
        assert_eq!(hf, ht, "{file}: the header");
        assert_eq!(rf.len(), 6_000 * per_tick, "{file}: the full run's rows");
        let want = thinned(&rf, per_tick, 37);
        assert_eq!(rt.len(), (163 + 1) * per_tick, "{file}: rows kept");
        assert!(
            rt == want,
            "{file}: not the full file's rows of every 37th tick and the last"
        );
    }
    assert!(mf.tracking.first_contact_s.is_some(), "the run tracked");
    // Everything but the wall clock's figures, compared as printed (every
    // bit of each number).
    let measured = |m: &Metrics| {
        format!(
            "{} {:?} {:?} {:?} {}",
            m.ticks, m.tracking, m.formation, m.smoothness, m.guard_stops
        )
    };
    assert_eq!(
        measured(&mf),
        measured(&mt),
        "the thinned run measured other metrics"
    );
}

/// Left to its default, a run of more than 200,000 ticks keeps about
/// 200,000 ticks' rows (here one in two), and a shorter one every tick.
#[test]
fn by_default_a_long_run_keeps_about_the_auto_count_of_ticks() {
    let mut sc = Scenario::builtin("paper-fig5a").unwrap();
    sc.duration = (AUTO_ROW_TICKS + 2) as f64 * sc.dt;
    assert_eq!(sc.ticks(), AUTO_ROW_TICKS + 2);
    let (dir, m) = run(&sc, "rows-auto");
    let (_, rows) = lines(dir.path(), "formation.csv");
    // ticks 0, 2, ..., 200,000 and the last, 200,001
    assert_eq!(rows.len() as u64, AUTO_ROW_TICKS / 2 + 2);
    assert_eq!(m.ticks, AUTO_ROW_TICKS + 2, "the metrics saw every tick");
    let t = |l: &String| l.split(',').next().unwrap().parse::<f64>().unwrap();
    assert!((t(&rows[1]) - 2.0 * sc.dt).abs() < 1e-12, "{}", rows[1]);
    let mut every = sc.clone();
    every.duration = AUTO_ROW_TICKS as f64 * sc.dt;
    assert_eq!(every.row_every(), 1);
}
