//! The run directory as a contract: the same `vehicles.csv` as the release
//! these checksums were recorded from, and one writer for every file.

use fleet_tests::harness::Launch;
use std::collections::BTreeMap;
use std::path::Path;

/// Every pinned run of `tests/golden/vehicles_csv.sha256`, in each of its
/// modes, writes the `vehicles.csv` it pins, and leaves nothing behind.
#[test]
fn vehicles_csv_is_unchanged_in_every_mode() {
    for (k, pin) in crate::golden::pins().into_iter().enumerate() {
        for mode in &pin.modes {
            let r = Launch::new(&format!("golden-{k}-{mode}"))
                .mode(mode)
                .args_owned(pin.args.clone())
                .run();
            assert!(r.status.success(), "{:?} {mode}: {}", pin.args, r.stderr);
            assert_eq!(
                crate::golden::sha256(&r.file("vehicles.csv")),
                pin.sha256,
                "{:?} in {mode}",
                pin.args
            );
        }
    }
}

/// The files each process says it writes ("run directory: writes FILE"
/// in its log; the launcher's on its stderr).
fn writers(dir: &Path, launcher_stderr: &str) -> BTreeMap<String, Vec<String>> {
    let mut logs = vec![("launcher".to_string(), launcher_stderr.to_string())];
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if let Some(node) = name.strip_suffix(".log") {
            logs.push((node.to_string(), std::fs::read_to_string(e.path()).unwrap()));
        }
    }
    let mut by_file: BTreeMap<String, Vec<String>> = BTreeMap::new();
    for (who, text) in logs {
        for line in text.lines() {
            if let Some(rest) = line.split("run directory: writes ").nth(1) {
                let file = rest.split_whitespace().next().unwrap_or("").to_string();
                by_file.entry(file).or_default().push(who.clone());
            }
        }
    }
    by_file
}

/// Who must write each file of a lockstep run with `--record`.
fn owner(file: &str) -> Option<String> {
    match file {
        "scenario.toml" | "summary.json" | "plot.svg" | "plot.png" | "tracking.svg" => {
            Some("launcher".into())
        }
        "vehicles.csv" | "formation.csv" | "metrics.json" | "bus.rec" => Some("world".into()),
        f => f
            .strip_prefix("ipc-")
            .and_then(|n| n.strip_suffix(".json"))
            .map(str::to_string),
    }
}

#[test]
fn every_run_directory_file_has_one_writer() {
    let r = Launch::new("writers")
        .scenario("paper-fig5a")
        .mode("lockstep")
        .args(&[
            "--duration",
            "30",
            "--record",
            "--kill",
            "1@2",
            "--restart",
            "1@3",
        ])
        .run();
    assert!(r.status.success(), "{}", r.stderr);
    let (out, stderr) = (&r.out, &r.stderr);
    let by_file = writers(out, stderr);
    let mut files: Vec<String> = std::fs::read_dir(out)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    files.sort();
    for f in &files {
        if f.ends_with(".log") {
            continue; // each process's own log, written by its logger
        }
        let want = owner(f).unwrap_or_else(|| panic!("{f}: a file nobody should write"));
        let got = by_file.get(f).cloned().unwrap_or_default();
        assert_eq!(got, vec![want], "{f}: writers {got:?}");
    }
    for (f, who) in &by_file {
        assert!(
            files.contains(f),
            "{who:?} said it writes {f}, which is not there"
        );
    }
    assert!(files.iter().any(|f| f == "metrics.json"), "{files:?}");
}
