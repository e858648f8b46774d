//! The `fleet-bridge` binary's command line on bad input: one line, exit 2,
//! nothing written. (Also what makes `cargo test` build the binary that the
//! launcher runs for `--live`, `--mcap`, `export-mcap` and `top`.)

use std::process::Command;

fn bridge() -> Command {
    Command::new(env!("CARGO_BIN_EXE_fleet-bridge"))
}

#[test]
fn export_mcap_of_a_missing_run_directory_is_one_line_and_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("no-such-run");
    let out = bridge().arg("export-mcap").arg(&missing).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    let lines: Vec<&str> = stderr.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "{stderr}");
    assert!(lines[0].starts_with("error:"), "{stderr}");
    assert!(!missing.exists());
}

#[test]
fn a_live_address_that_does_not_parse_is_one_line_and_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let out = bridge()
        .args([
            "live",
            "--fleet",
            "cli-test-none",
            "--addr",
            "not an address",
        ])
        .arg("--run-dir")
        .arg(dir.path())
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.starts_with("error:"), "{stderr}");
    assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
}

#[test]
fn top_with_a_bad_wait_is_refused() {
    let out = bridge()
        .args(["top", "--fleet", "cli-test-none", "--wait=-1"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--wait"));
}
