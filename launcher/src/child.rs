//! A child process's basics, below both the fleet's processes
//! ([`crate::procs`]) and the hosts' link tunnels ([`crate::hosts`]):
//! where the fleet's binaries are, and stopping a child politely.

use std::path::{Path, PathBuf};
use std::process::Child;
use std::time::{Duration, Instant};

/// The binaries of the fleet: next to the launcher's own executable, or
/// in `$FLEET_BIN_DIR` (a folder of other builds, or of wrappers that run
/// a process under a debugger or a profiler).
pub fn bin_dir() -> PathBuf {
    if let Some(d) = std::env::var_os("FLEET_BIN_DIR").filter(|d| !d.is_empty()) {
        return PathBuf::from(d);
    }
    std::env::current_exe()
        .ok()
        .and_then(|p| p.parent().map(Path::to_path_buf))
        .unwrap_or_else(|| PathBuf::from("."))
}

/// Sends SIGTERM (a polite stop: the process cleans up its resources).
pub fn terminate(child: &Child) {
    // SAFETY: kill(2) on a pid we own; no memory is touched.
    unsafe {
        libc::kill(child.id() as i32, libc::SIGTERM);
    }
}

/// Waits up to `grace` for `child` to end by itself (reaped if it did);
/// whether it did.
pub fn wait_child(child: &mut Child, grace: Duration) -> bool {
    let end = Instant::now() + grace;
    loop {
        if let Ok(Some(_)) = child.try_wait() {
            return true;
        }
        if Instant::now() >= end {
            return false;
        }
        std::thread::sleep(Duration::from_millis(5)); // sync-ok: polling a child's exit, bounded by `grace`
    }
}

/// SIGTERM, up to `grace` to exit, then SIGKILL; reaped either way.
pub fn stop_child(child: &mut Child, grace: Duration) {
    terminate(child);
    if !wait_child(child, grace) {
        let _ = child.kill();
        let _ = child.wait();
    }
}
