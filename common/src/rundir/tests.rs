use super::*;

fn scratch(tag: &str) -> RunDir {
    let p = std::env::temp_dir().join(format!("rundir-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&p);
    std::fs::create_dir_all(&p).unwrap();
    RunDir::new(p)
}

#[test]
fn csv_rows_round_trip_exactly() {
    let d = scratch("csv");
    let mut w = d.create_csvs().unwrap();
    let v = VehicleRow {
        id: 3,
        x: 0.1 + 0.2,
        y: -1e-300,
        theta: std::f64::consts::PI,
        v: 600.0,
        omega: -0.0,
        measured: None,
        true_value: Some(4000.000000001),
        alive: true,
    };
    w.vehicles(0.01, &[v]).unwrap();
    let f = FormationRecord {
        t: 0.01,
        centroid: (1.5, -2.25),
        desired_centre: (3.0, 4.0),
        phase: 2,
        active: 5,
        isocline_found: true,
        distance: 0.125,
        level_error: -3.5,
        radius_error: 1e-13,
        angle_error: 2e-13,
        joining: 1,
        survey: None,
    };
    w.formation(&f).unwrap();
    w.flush().unwrap();
    let back = d.read_vehicles().unwrap();
    assert_eq!(back, vec![VehicleRecord { t: 0.01, row: v }]);
    assert_eq!(d.read_formation().unwrap(), vec![f]);
    std::fs::remove_dir_all(d.path()).unwrap();
}

#[test]
fn a_bad_csv_names_the_file_and_line() {
    let d = scratch("bad");
    std::fs::write(d.file(FORMATION), format!("{FORMATION_HEADER}\n0,1,2\n")).unwrap();
    let e = d.read_formation().unwrap_err().to_string();
    assert!(e.contains("formation.csv line 2"), "{e}");
    assert!(e.contains("3 fields, the header has 13"), "{e}");
    std::fs::write(d.file(VEHICLES), "t,vehicle\n").unwrap();
    let e = d.read_vehicles().unwrap_err().to_string();
    assert!(e.contains("no column `x`"), "{e}");
    std::fs::remove_dir_all(d.path()).unwrap();
}

#[test]
fn summary_round_trips_with_nulls() {
    let d = scratch("sum");
    let s = Summary {
        scenario: "x".into(),
        tracking: Tracking {
            rms_distance: finite(f64::NAN),
            coverage: Some(1.0),
            ..Default::default()
        },
        ..Default::default()
    };
    d.write_summary(&s).unwrap();
    let text = std::fs::read_to_string(d.file(SUMMARY)).unwrap();
    assert!(text.contains("\"rms_distance\": null"), "{text}");
    assert_eq!(d.read_summary().unwrap(), s);
    std::fs::remove_dir_all(d.path()).unwrap();
}
