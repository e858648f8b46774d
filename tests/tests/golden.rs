//! The pinned runs of `tests/golden/vehicles_csv.sha256`: each line a run
//! (its modes and its launcher arguments) and the sha256 its
//! `vehicles.csv` must have.

use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};

/// The repository's root.
pub(crate) fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("the tests crate is one folder below the root")
        .to_path_buf()
}

/// One pinned run.
#[derive(Debug, Clone)]
pub(crate) struct Pin {
    pub sha256: String,
    pub modes: Vec<String>,
    /// The launcher's arguments, repository paths made absolute.
    pub args: Vec<String>,
}

/// Every pin of the file, in its order.
pub(crate) fn pins() -> Vec<Pin> {
    let path = root().join("tests/golden/vehicles_csv.sha256");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    text.lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .map(|l| {
            let f: Vec<&str> = l.split('|').map(str::trim).collect();
            assert_eq!(
                f.len(),
                3,
                "{}: `{l}` is not `sha | modes | args`",
                path.display()
            );
            let args = f[2]
                .split_whitespace()
                .map(
                    |a| match a.starts_with("tests/") || a.starts_with("scenarios/") {
                        true => root().join(a).to_string_lossy().into_owned(),
                        false => a.to_string(),
                    },
                )
                .collect();
            Pin {
                sha256: f[0].to_string(),
                modes: f[1].split_whitespace().map(String::from).collect(),
                args,
            }
        })
        .collect()
}

/// The pin whose arguments are exactly `args` (as written in the file).
pub(crate) fn pin(args: &str) -> Pin {
    let want: Vec<&str> = args.split_whitespace().collect();
    pins()
        .into_iter()
        .find(|p| {
            p.args.len() == want.len()
                && p.args
                    .iter()
                    .zip(&want)
                    .all(|(a, w)| a == w || a.ends_with(&format!("/{w}")))
        })
        .unwrap_or_else(|| panic!("no pin for `{args}`"))
}

/// The sha256 of a file, in hex.
pub(crate) fn sha256(path: &Path) -> String {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    Sha256::digest(&bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}
