//! The `fleet` binary's own command line. Beyond what it checks, this
//! integration test makes `cargo test --workspace` build the `fleet`
//! binary (cargo builds a package's binaries for its integration tests
//! only), which every process test in `fleet-tests` runs.

use std::process::Command;

fn fleet(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_fleet"))
        .args(args)
        .output()
        .expect("the fleet binary runs")
}

#[test]
fn help_names_every_public_subcommand() {
    let out = fleet(&["--help"]);
    assert!(out.status.success(), "{out:?}");
    let help = String::from_utf8_lossy(&out.stdout);
    for sub in ["survey", "bench", "compare", "sweep", "export-mcap", "top"] {
        assert!(
            help.lines().any(|l| l.trim_start().starts_with(sub)),
            "`fleet --help` does not list `{sub}`:\n{help}"
        );
    }
    // Hidden peers of the benchmarks stay out of the help.
    assert!(!help.contains("bench-echo"), "{help}");
}

#[test]
fn an_unknown_option_is_one_error_and_exit_2() {
    let out = fleet(&["--no-such-option"]);
    assert_eq!(out.status.code(), Some(2), "{out:?}");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.starts_with("error:"), "{err}");
    assert!(err.contains("--no-such-option"), "{err}");
}
