//! The `vehicle` binary refuses bad arguments with one clear line. (This
//! integration test also makes `cargo test` build the binary that the
//! fleet tests start.)

use std::process::Command;

const VEHICLE: &str = env!("CARGO_BIN_EXE_vehicle");

fn scenario_file(dir: &std::path::Path) -> std::path::PathBuf {
    let p = dir.join("scenario.toml");
    std::fs::write(&p, fleet_common::scenario::Scenario::default().to_toml()).unwrap();
    p
}

#[test]
fn a_missing_scenario_file_is_named() {
    let out = Command::new(VEHICLE)
        .args([
            "--id",
            "0",
            "--fleet",
            "cli-test",
            "--scenario",
            "/nonexistent/s.toml",
            "--out",
            "/tmp",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("/nonexistent/s.toml"), "{err}");
}

#[test]
fn an_id_outside_the_fleet_is_refused() {
    let dir = std::env::temp_dir().join(format!("vehicle-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let sc = scenario_file(&dir);
    let out = Command::new(VEHICLE)
        .args([
            "--id",
            "7",
            "--fleet",
            "cli-test",
            "--scenario",
            sc.to_str().unwrap(),
            "--out",
            dir.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--id 7") && err.contains("5 vehicles"),
        "{err}"
    );
}
