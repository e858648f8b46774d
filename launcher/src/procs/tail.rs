//! The last lines of every process's output, kept by the launcher itself
//! so that they still show when the log file cannot be written.

use std::collections::VecDeque;
use std::fs::File;
use std::io::{BufRead, BufReader, Write};
use std::path::PathBuf;
use std::sync::{Arc, Mutex};

/// The last lines a process wrote, and whether its log could be written.
#[derive(Debug, Default)]
pub struct LogTail {
    lines: VecDeque<String>,
    /// The first failure to write the log file.
    pub write_error: Option<String>,
}

impl LogTail {
    /// Lines kept per process.
    pub const KEEP: usize = 40;

    /// The line that says why the process ended: its last error (the
    /// process's own `name: ...` line, or a tracing line at ERROR), else
    /// its last line.
    pub fn last_error_line(&self) -> Option<String> {
        self.lines
            .iter()
            .rev()
            .find(|l| l.contains(" ERROR ") || (l.contains(": ") && !l.contains(" INFO ")))
            .or_else(|| self.lines.back())
            .map(|l| l.trim().to_string())
    }
}

/// The last lines of one process, shared with the thread that copies its
/// output into its log file.
pub type Tail = Arc<Mutex<LogTail>>;

/// Copies a child's output (`from`, its stdout and stderr) into its log
/// file `log` at `path`, keeping the last lines in memory. A failure to
/// write the file is noted once; the copying goes on (the child must
/// never block on a full pipe), so the last lines are still there.
pub fn tee(from: std::io::PipeReader, mut log: File, path: PathBuf) -> Tail {
    let tail: Tail = Arc::new(Mutex::new(LogTail::default()));
    let t = tail.clone();
    let shown = path.display().to_string();
    let spawned = std::thread::Builder::new()
        .name("log-tee".into())
        .spawn(move || {
            let mut r = BufReader::new(from);
            let mut line = Vec::new();
            let mut broken = false;
            loop {
                line.clear();
                match r.read_until(b'\n', &mut line) {
                    Ok(0) | Err(_) => break,
                    Ok(_) => {}
                }
                if !broken {
                    if let Err(e) = log.write_all(&line) {
                        broken = true;
                        if let Ok(mut t) = t.lock() {
                            t.write_error = Some(format!("cannot write {}: {e}", path.display()));
                        }
                    }
                }
                let text = String::from_utf8_lossy(&line).trim_end().to_string();
                if let Ok(mut t) = t.lock() {
                    if t.lines.len() == LogTail::KEEP {
                        t.lines.pop_front();
                    }
                    t.lines.push_back(text);
                }
            }
        });
    if let Err(e) = spawned {
        tracing::warn!("cannot start the log copier for {shown}: {e}");
    }
    tail
}

/// What a failed process left to say: its last error line, and the log
/// (or why the log could not be written).
pub fn failure_note(tail: &Tail, log: &std::path::Path) -> String {
    let Ok(t) = tail.lock() else {
        return format!("see {}", log.display());
    };
    let last = t
        .last_error_line()
        .map(|l| format!("its last line: `{l}`; "))
        .unwrap_or_default();
    match &t.write_error {
        Some(e) => format!("{last}its log is incomplete: {e}"),
        None => format!("{last}see {}", log.display()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_last_error_line_is_the_processs_own_error() {
        let mut t = LogTail::default();
        for l in [
            "2026-12-16T10:00:00Z  INFO fleet_world::process: world up mode=\"lockstep\"",
            "world: cannot write /x/vehicles.csv: No space left on device (os error 28)",
        ] {
            t.lines.push_back(l.to_string());
        }
        assert_eq!(
            t.last_error_line().unwrap(),
            "world: cannot write /x/vehicles.csv: No space left on device (os error 28)"
        );
        let empty = LogTail::default();
        assert_eq!(empty.last_error_line(), None);
    }
}
