//! Why the hosts of a fleet could not be set up or changed.

use std::path::{Path, PathBuf};

/// Why the hosts of a fleet could not be set up or changed.
#[derive(Debug, thiserror::Error)]
pub enum HostError {
    #[error("{}: {source}", path.display())]
    File {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("cannot run `{program}`: {source}")]
    Exec {
        program: String,
        source: std::io::Error,
    },
    #[error("`ip {args}` failed: {stderr}")]
    Ip { args: String, stderr: String },
    #[error("installing the link tunnel {exe} failed ({status}); see {}", log.display())]
    Install {
        exe: &'static str,
        status: std::process::ExitStatus,
        log: PathBuf,
    },
    #[error("the link tunnel of host {host} exited ({status}); see {}", log.display())]
    TunnelExited {
        host: String,
        status: std::process::ExitStatus,
        log: PathBuf,
    },
    #[error("no free TCP port on 127.0.0.1: {0}")]
    NoPort(std::io::Error),
    #[error("the hosts' iceoryx2 domains: {0}")]
    Ipc(Box<dyn std::error::Error + Send + Sync>),
}

pub(super) fn file_err(path: &Path) -> impl FnOnce(std::io::Error) -> HostError + '_ {
    move |source| HostError::File {
        path: path.to_path_buf(),
        source,
    }
}
