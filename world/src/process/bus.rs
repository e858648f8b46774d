//! The bus recording (`--record`): every message the world sends or
//! receives, with the gate's verdict, flushed once per tick. A long
//! mission keeps the accepted messages of every k-th tick only
//! (`output.record_period`); a refused message is always kept.

use fleet_bus::gate::{Gate, Rule};
use fleet_bus::ipc;
use fleet_bus::msg::Validate;
use fleet_bus::record::{self, Frame, Payload};
use std::path::PathBuf;

/// The recording could not be created or written.
#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    /// The scenario to put into the header cannot be read.
    #[error("{}: {source}", path.display())]
    Scenario {
        /// The scenario file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The recording file cannot be created.
    #[error("{}: {source}", path.display())]
    Create {
        /// The recording file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// Writing the recording failed (a full disk, most often).
    #[error("recording bus.rec: {0}")]
    Write(#[source] std::io::Error),
}

/// The open recording. The first write error is kept and ends the run;
/// nothing is written after it.
pub(crate) struct Bus {
    w: record::Writer,
    err: Option<std::io::Error>,
    failed: bool,
    /// Accepted messages are kept for ticks 0, `every`, 2 `every`, ...
    every: u64,
}

impl Bus {
    /// Creates `path` with `header`, keeping the accepted messages of
    /// every `every`-th tick.
    pub(crate) fn create(
        path: PathBuf,
        header: &record::Header,
        every: u64,
    ) -> Result<Bus, RecordingError> {
        let w = record::Writer::create(&path, header)
            .map_err(|source| RecordingError::Create { path, source })?;
        Ok(Bus {
            w,
            err: None,
            failed: false,
            every: every.max(1),
        })
    }

    /// Whether a message of tick `tick` is kept.
    fn keeps(&self, tick: u64, accepted: bool) -> bool {
        !self.failed && (!accepted || tick.is_multiple_of(self.every))
    }

    /// Records one message of tick `tick` if it is kept; `payload` is
    /// built only then.
    pub(crate) fn put(
        &mut self,
        tick: u64,
        sender: u128,
        accepted: bool,
        payload: impl FnOnce() -> Payload,
    ) {
        if !self.keeps(tick, accepted) {
            return;
        }
        let frame = Frame {
            tick,
            recv_ns: ipc::monotonic_ns(),
            sender,
            accepted,
            payload: payload(),
        };
        if let Err(e) = self.w.write(&frame) {
            self.err = Some(e);
            self.failed = true;
        }
    }

    /// Flushes what the tick wrote; the first error of the run, if any.
    pub(crate) fn flush(&mut self) -> Result<(), RecordingError> {
        if !self.failed {
            if let Err(e) = self.w.flush() {
                self.err = Some(e);
                self.failed = true;
            }
        }
        match self.err.take() {
            Some(e) => Err(RecordingError::Write(e)),
            None => Ok(()),
        }
    }

    /// Frames and bytes written so far.
    pub(crate) fn written(&self) -> (u64, u64) {
        (self.w.frames, self.w.bytes)
    }
}

/// Records a message the world itself sends (built only when recording:
/// a truth frame is 2.6 kB).
pub(crate) fn put_own(bus: &mut Option<Bus>, tick: u64, payload: impl FnOnce() -> Payload) {
    if let Some(b) = bus {
        b.put(tick, 0, true, payload);
    }
}

/// The gate's verdict on `m`, recorded with it when recording. `payload`
/// is built only when recording (a status is 4.4 kB).
pub(crate) fn pass<M: Validate>(
    gate: &mut Gate,
    bus: &mut Option<Bus>,
    tick: u64,
    m: &M,
    sender: u128,
    rule: &Rule<'_>,
    payload: impl FnOnce() -> Payload,
) -> bool {
    gate.admit_with(m, sender, rule, |accepted| {
        if let Some(b) = bus {
            b.put(tick, sender, accepted, payload);
        }
    })
}
