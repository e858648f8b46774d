//! Scratch directories for tests: unique per call (a `tempfile` directory
//! under the system temporary directory), removed on drop unless
//! `KEEP_TEST_RUNS` is set (then their path is printed and they stay).

use std::path::{Path, PathBuf};

/// A unique directory, removed when dropped.
#[derive(Debug)]
pub struct Scratch {
    dir: Option<tempfile::TempDir>,
    path: PathBuf,
}

impl Scratch {
    pub fn new(tag: &str) -> Self {
        let dir = tempfile::Builder::new()
            .prefix(&format!("isocline-fleet-{tag}-"))
            .tempdir()
            .expect("create scratch dir");
        Scratch {
            path: dir.path().to_path_buf(),
            dir: Some(dir),
        }
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    pub fn join(&self, p: &str) -> PathBuf {
        self.path.join(p)
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if std::env::var_os("KEEP_TEST_RUNS").is_some() {
            if let Some(d) = self.dir.take() {
                eprintln!("kept {}", d.keep().display());
            }
        }
    }
}
