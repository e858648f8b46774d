//! The `fleet-ros2` binary's command line on bad input: one line, exit 2.
//! (Also what makes `cargo test` build the binary that the launcher runs
//! for `--ros2`.)

use std::process::Command;

fn bridge() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_fleet-ros2"));
    c.env_remove("ROS_DOMAIN_ID");
    c
}

/// Runs it and returns its exit code and its stderr's non-empty lines.
fn refused(c: &mut Command) -> (Option<i32>, Vec<String>) {
    let out = c.output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    let lines = stderr
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(str::to_string)
        .collect();
    (out.status.code(), lines)
}

#[test]
fn a_bad_domain_is_one_line_and_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let base = |c: &mut Command| {
        c.args(["--fleet", "ros2-cli-none", "--run-dir"])
            .arg(dir.path());
    };
    let mut c = bridge();
    base(&mut c);
    c.args(["--domain", "300"]);
    let (code, lines) = refused(&mut c);
    assert_eq!(code, Some(2), "{lines:?}");
    assert_eq!(lines.len(), 1, "{lines:?}");
    assert!(lines[0].starts_with("error: --ros2 300"), "{lines:?}");
    let mut c = bridge();
    base(&mut c);
    c.env("ROS_DOMAIN_ID", "abc");
    let (code, lines) = refused(&mut c);
    assert_eq!((code, lines.len()), (Some(2), 1), "{lines:?}");
    assert!(lines[0].contains("ROS_DOMAIN_ID abc"), "{lines:?}");
}

#[test]
fn a_missing_option_is_one_line_and_exit_2() {
    let (code, lines) = refused(bridge().args(["--run-dir", "/nonexistent"]));
    assert_eq!(code, Some(2), "{lines:?}");
    assert_eq!(lines.len(), 1, "{lines:?}");
    assert!(lines[0].contains("--fleet"), "{lines:?}");
}
