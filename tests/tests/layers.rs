//! The workspace's shape, as Cargo sees it: every crate in its layer,
//! depending only on layers below it (so that no import circle between
//! crates can be written: Cargo refuses one), and the mathematics of the
//! world, the vehicles and the coordinator building without the bus.

use std::collections::BTreeMap;
use std::process::Command;

/// Each crate's layer, bottom up: a crate may depend on crates of lower
/// layers only (its dev-dependencies too, but for the tests crate, which
/// tests everything, and the reference loop's tests, which use its
/// scratch folders).
const LAYERS: [(&str, u32); 15] = [
    ("fleet-common", 0),
    ("fleet-survey", 0),
    ("fleet-bus", 1),
    ("fleet-world", 2),
    ("fleet-vehicle", 2),
    ("fleet-coordinator", 2),
    ("fleet-sim", 3),
    ("fleet-plot", 3),
    ("fleet-launcher", 4),
    ("fleet-bridge", 4),
    ("fleet-campaign", 5),
    ("fleet-ros2", 5),
    ("fleet-bench", 6),
    ("fleet-cli", 7),
    ("fleet-tests", 8),
];

fn cargo(args: &[&str]) -> String {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = Command::new(cargo)
        .args(args)
        .current_dir(crate::golden::root())
        .output()
        .expect("cargo runs");
    assert!(
        out.status.success(),
        "cargo {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).expect("cargo prints UTF-8")
}

#[test]
fn every_crate_depends_only_on_lower_layers() {
    let meta: serde_json::Value = serde_json::from_str(&cargo(&[
        "metadata",
        "--format-version",
        "1",
        "--no-deps",
        "--offline",
    ]))
    .expect("cargo metadata is JSON");
    let layer: BTreeMap<&str, u32> = LAYERS.into_iter().collect();
    let packages = meta["packages"].as_array().expect("packages");
    let mut seen = Vec::new();
    for p in packages {
        let name = p["name"].as_str().expect("a name");
        let Some(&own) = layer.get(name) else {
            panic!("{name} is a workspace crate with no layer in LAYERS");
        };
        seen.push(name);
        for d in p["dependencies"].as_array().expect("dependencies") {
            let dep = d["name"].as_str().expect("a dependency's name");
            let Some(&theirs) = layer.get(dep) else {
                continue;
            };
            let dev = d["kind"].as_str() == Some("dev");
            let allowed = theirs < own || (dev && name == "fleet-sim" && dep == "fleet-tests");
            assert!(
                allowed,
                "{name} (layer {own}) depends on {dep} (layer {theirs})"
            );
        }
    }
    assert_eq!(
        seen.len(),
        LAYERS.len(),
        "a crate of LAYERS is gone: {seen:?}"
    );
}

#[test]
fn the_mathematics_builds_without_the_bus() {
    for krate in [
        "fleet-survey",
        "fleet-world",
        "fleet-vehicle",
        "fleet-coordinator",
        "fleet-sim",
        "fleet-plot",
    ] {
        let tree = cargo(&[
            "tree",
            "--offline",
            "-p",
            krate,
            "--no-default-features",
            "-e",
            "normal",
            "--prefix",
            "none",
        ]);
        for bus in ["iceoryx2", "fleet-bus", "clap", "tracing-subscriber"] {
            assert!(
                !tree.lines().any(|l| l.starts_with(&format!("{bus} "))),
                "{krate} without its default features depends on {bus}:\n{tree}"
            );
        }
    }
    // And with them, the processes do use the bus.
    let tree = cargo(&[
        "tree",
        "--offline",
        "-p",
        "fleet-world",
        "-e",
        "normal",
        "--prefix",
        "none",
    ]);
    assert!(tree.lines().any(|l| l.starts_with("iceoryx2 ")), "{tree}");
}
