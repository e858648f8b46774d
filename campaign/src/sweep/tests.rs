use super::*;

#[test]
fn a_lockstep_sweep_places_its_jobs_round_robin_without_probing_per_case() {
    assert_eq!(JobCpus::choose(&Cpus::All, &[]), JobCpus::Unpinned);
    assert_eq!(JobCpus::Unpinned.for_job(3), "all");
    let each = JobCpus::choose(&Cpus::List(vec![2, 5]), &[]);
    assert_eq!(each, JobCpus::OneEach(vec![2, 5]));
    let jobs: Vec<String> = (0..5).map(|j| each.for_job(j)).collect();
    assert_eq!(jobs, ["2", "5", "2", "5", "2"]);
    // Nothing to run: nothing to measure.
    assert_eq!(JobCpus::choose(&Cpus::Auto, &[]), JobCpus::Unpinned);
}

#[test]
fn a_run_that_never_reached_the_isocline_is_no_contact_not_failed() {
    let of = |status: &str, contact: Option<f64>| {
        status_class(&serde_json::json!({
            "status": status,
            "tracking": { "first_contact_s": contact }
        }))
    };
    assert_eq!(of("no-contact", None), "no-contact");
    assert_eq!(of("completed", None), "no-contact");
    assert_eq!(of("completed", Some(12.8)), "completed");
    assert_eq!(of("holding", Some(3.0)), "holding");
    assert_eq!(of("degraded", Some(3.0)), "degraded");
    assert_eq!(of("failed", None), "failed");
    assert_eq!(of("interrupted", Some(1.0)), "failed");
}
use fleet_world::terrain::load_terrain;

/// The summary without what depends on when and how fast it ran (two
/// runs can straddle a second of the provenance's date).
fn without_timings(mut s: Summary) -> Summary {
    s.wall_time_s = 0.0;
    s.tick_loop_s = None;
    s.ticks_per_s = None;
    if let Some(p) = &mut s.provenance {
        p.date.clear();
    }
    s
}

#[test]
fn metrics_only_runs_measure_exactly_what_csv_runs_measure() {
    let dir = std::env::temp_dir().join(format!("sweep-keep-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    for name in ["paper-fig5a", "paper-fig5b"] {
        let mut sc = Scenario::builtin(name).unwrap();
        sc.duration = 15.0;
        sc.seed = 3;
        let terrain = load_terrain(&sc.terrain, Path::new(".")).unwrap();
        let csv_dir = dir.join(format!("{name}-csv"));
        let bare_dir = dir.join(format!("{name}-bare"));
        std::fs::create_dir_all(&bare_dir).unwrap();
        let with_rows = run_one(&sc, &terrain, None, &csv_dir, Keep::Csv, || false)
            .unwrap()
            .unwrap();
        let bare = run_one(&sc, &terrain, None, &bare_dir, Keep::Summary, || false)
            .unwrap()
            .unwrap();
        let truth = Arc::new(TrueIsocline::extract(&terrain, sc.level));
        let shared = run_one(
            &sc,
            &terrain,
            Some(&truth),
            &bare_dir,
            Keep::Summary,
            || false,
        )
        .unwrap()
        .unwrap();
        assert_eq!(
            without_timings(shared),
            without_timings(bare.clone()),
            "{name}"
        );
        assert!(with_rows.tracking.first_contact_s.is_some(), "{name}");
        assert_eq!(
            without_timings(bare),
            without_timings(with_rows.clone()),
            "{name}"
        );
        // The files are there with rows, and nothing without.
        let m = RunDir::new(&csv_dir).read_metrics().unwrap();
        assert_eq!(m.tracking, with_rows.tracking);
        assert_eq!(
            RunDir::new(&csv_dir).read_formation().unwrap().len() as u64,
            sc.ticks()
        );
        assert_eq!(std::fs::read_dir(&bare_dir).unwrap().count(), 0);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_stop_request_ends_the_run_without_a_summary() {
    let mut sc = Scenario::builtin("paper-fig5a").unwrap();
    sc.duration = 5.0;
    let terrain = load_terrain(&sc.terrain, Path::new(".")).unwrap();
    let r = run_one(&sc, &terrain, None, Path::new("."), Keep::Summary, || true).unwrap();
    assert!(r.is_none());
}

#[test]
fn csv_fields_are_quoted_when_needed() {
    assert_eq!(csv_field("a"), "a");
    assert_eq!(csv_field("[40.0, 150.0]"), "\"[40.0, 150.0]\"");
    assert_eq!(csv_field("say \"x\""), "\"say \"\"x\"\"\"");
    let cols = metric_columns();
    for c in [
        "tracking.rms_distance_rel",
        "final_phase",
        "vehicles.final_active",
    ] {
        assert!(cols.iter().any(|x| x == c), "{c} in {cols:?}");
    }
    assert!(!cols.iter().any(|x| x == "wall_time_s" || x == "status"));
}
