//! The ports of a service: a publisher that notifies after each send, and
//! a subscriber that sleeps on its listener until notified (or looks
//! without sleeping), then drains its samples; every sample carries the
//! sender's message layout fingerprint.

use super::error::{ReceiveError, SendError, WaitCause, WaitError};
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use std::fmt::Debug;
use std::time::Duration;

/// The user header of every sample: the sender's message layout
/// fingerprint ([`crate::msg::layout`]). A receiver drops (and counts) a
/// sample whose fingerprint is not its own: across hosts, a peer built for
/// another architecture, byte order or version.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, ZeroCopySend)]
#[repr(C)]
#[type_name("isocline_fleet::WireHeader::v1")]
pub struct WireHeader {
    pub layout: u64,
}

/// Publisher + notifier of one service.
#[derive(Debug)]
pub struct Pub<T: Debug + ZeroCopySend + Copy + 'static> {
    pub(super) publisher: Publisher<ipc::Service, T, WireHeader>,
    pub(super) notifier: Notifier<ipc::Service>,
    pub name: &'static str,
    pub sent: u64,
}

impl<T: Debug + ZeroCopySend + Copy + 'static> Pub<T> {
    /// Writes `value` into a loaned sample, sends it and wakes the readers.
    pub fn send(&mut self, value: &T) -> Result<(), SendError> {
        self.send_with_layout(value, crate::msg::layout::fingerprint())
    }

    /// [`Self::send`] with another layout fingerprint in the header: for
    /// tests of the refusal of a foreign peer.
    #[doc(hidden)]
    pub fn send_with_layout(&mut self, value: &T, layout: u64) -> Result<(), SendError> {
        let mut sample = self
            .publisher
            .loan_uninit()
            .map_err(|cause| SendError::Loan {
                service: self.name,
                cause,
            })?;
        *sample.user_header_mut() = WireHeader { layout };
        let sample = sample.write_payload(*value);
        sample.send().map_err(|cause| SendError::Send {
            service: self.name,
            cause,
        })?;
        self.notifier.notify().map_err(|cause| SendError::Notify {
            service: self.name,
            cause,
        })?;
        self.sent += 1;
        Ok(())
    }

    /// Unique id of this publisher (what receivers see as the sender).
    pub fn id(&self) -> u128 {
        self.publisher.id().value()
    }
}

/// Sleeps in `ppoll(2)` until `listener`'s socket is readable or `timeout`
/// passes: true if readable. A signal ends the sleep early and counts as
/// readable (a wake-up: the caller looks at its samples and its stop flag).
fn poll_readable(listener: &Listener<ipc::Service>, timeout: Duration) -> std::io::Result<bool> {
    // SAFETY: the descriptor belongs to the listener, which outlives the
    // call; ppoll only reads it.
    let fd = unsafe { listener.file_descriptor().native_handle() };
    let mut pfd = libc::pollfd {
        fd,
        events: libc::POLLIN,
        revents: 0,
    };
    let ts = libc::timespec {
        tv_sec: timeout.as_secs().min(i32::MAX as u64) as libc::time_t,
        tv_nsec: timeout.subsec_nanos() as libc::c_long,
    };
    // SAFETY: one valid pollfd, a valid timespec, no signal mask change.
    let rc = unsafe { libc::ppoll(&mut pfd, 1, &ts, std::ptr::null()) };
    if rc >= 0 {
        return Ok(rc > 0);
    }
    let e = std::io::Error::last_os_error();
    if e.kind() == std::io::ErrorKind::Interrupted {
        Ok(true)
    } else {
        Err(e)
    }
}

/// How long a linked reader woken without a sample waits for it.
pub const RELAY_GRACE: Duration = Duration::from_millis(2);

/// Subscriber + listener of one service.
#[derive(Debug)]
pub struct Sub<T: Debug + ZeroCopySend + Copy + 'static> {
    pub(super) subscriber: Subscriber<ipc::Service, T, WireHeader>,
    pub(super) listener: Option<Listener<ipc::Service>>,
    pub name: &'static str,
    pub received: u64,
    /// Samples dropped because their layout fingerprint is not ours (also
    /// counted in `received`, never handed to the caller).
    pub foreign: u64,
    pub(super) linked: bool,
}

impl<T: Debug + ZeroCopySend + Copy + 'static> Sub<T> {
    /// Sleeps until a notification arrives or `timeout` passes; false only
    /// when the whole timeout passed in silence. Pending notifications are
    /// consumed. A quiet subscriber sleeps for the whole timeout. A wait
    /// interrupted by a signal returns as a wake-up, never as an error.
    ///
    /// The sleep is a `ppoll(2)` on the listener's socket, then iceoryx2's
    /// non-blocking `try_wait` takes the notifications: two or three
    /// syscalls a wake-up. iceoryx2's own `timed_wait` makes seven (it switches the
    /// socket to blocking and back with two `fcntl` each way and sets its
    /// receive timeout with `setsockopt` before every wait), and a wake-up
    /// is what a tick of sleeping readers is made of (12 a tick at N = 5;
    /// a lockstep reader looks first, [`Self::wait_spinning`]).
    ///
    /// A wake-up with nothing to take (a notification another wait took
    /// already, or one iceoryx2 did not count) is a wake-up, not a quiet
    /// slice: taking it for silence made the callers list the nodes
    /// (milliseconds each) in the middle of a tick.
    pub fn wait(&self, timeout: Duration) -> Result<bool, WaitError> {
        let Some(listener) = &self.listener else {
            std::thread::sleep(timeout);
            return Ok(false);
        };
        let ready = poll_readable(listener, timeout).map_err(|e| WaitError {
            service: self.name,
            cause: WaitCause::Poll(e),
        })?;
        let n = match listener.try_wait(|_| {}) {
            Ok(n) => n,
            Err(iceoryx2::port::listener::ListenerWaitError::InterruptSignal) => 0,
            Err(cause) => {
                return Err(WaitError {
                    service: self.name,
                    cause: WaitCause::Listener(cause),
                })
            }
        };
        // `ppoll` says not ready only once the whole timeout has passed.
        let woken = ready || n > 0;
        if woken && self.linked {
            self.await_relayed_sample();
        }
        Ok(woken)
    }

    /// [`Self::wait`] for a reader whose sample is due right away (a
    /// lockstep hop: the sender is at work on it, or the rest of a batch is
    /// right behind the first): for up to `spin` it gives its CPU away
    /// (`sched_yield`) and looks for a sample without sleeping, and only
    /// then sleeps as [`Self::wait`] does. A yield runs whoever has work
    /// on this CPU, the sender among them; a reader found looking needs no
    /// wake-up, which on some hosts costs tens of microseconds. It looks
    /// at the subscriber's queue in shared memory rather than at the
    /// listener (a `try_wait` is a syscall or two per look); the sample's
    /// notification stays pending, so the sender's next ones make no
    /// syscall, and the next sleep takes them all at once.
    pub fn wait_spinning(&self, spin: Duration, timeout: Duration) -> Result<bool, WaitError> {
        if self.listener.is_none() || spin.is_zero() {
            return self.wait(timeout);
        }
        let start = std::time::Instant::now();
        while start.elapsed() < spin.min(timeout) {
            // The samples themselves, in shared memory: no syscall per
            // look. Their notifications stay queued; the next `wait`
            // takes them in one go.
            if self.subscriber.has_samples().unwrap_or(true) {
                return Ok(true);
            }
            std::thread::yield_now();
        }
        self.wait(timeout.saturating_sub(start.elapsed()))
    }

    /// The link tunnel relays a service's samples and its notifications
    /// through separate bridges, in an order of its own: a notification
    /// from another host can arrive a moment before its sample, and nothing
    /// wakes the reader again when the sample lands. So on a linked host a
    /// wake-up without a sample waits briefly for one: polled every 20 µs,
    /// at most [`RELAY_GRACE`] (the tunnel moves both in one pass, tens of
    /// microseconds apart).
    fn await_relayed_sample(&self) {
        let start = std::time::Instant::now();
        while !self.subscriber.has_samples().unwrap_or(true) && start.elapsed() < RELAY_GRACE {
            std::thread::sleep(Duration::from_micros(20)); // sync-ok: bounded wait for a relayed sample
        }
    }

    /// Receives every pending sample: `f(payload, sender's node id)`. A
    /// sample with another layout fingerprint is dropped and counted in
    /// `foreign` (the first one of each port is logged as an error).
    pub fn drain(&mut self, mut f: impl FnMut(&T, u128)) -> Result<usize, ReceiveError> {
        let mut n = 0;
        let ours = crate::msg::layout::fingerprint();
        loop {
            match self.subscriber.receive() {
                Ok(Some(sample)) => {
                    let id = sample.header().node_id().value();
                    n += 1;
                    let theirs = sample.user_header().layout;
                    if theirs != ours {
                        if self.foreign == 0 {
                            tracing::error!(
                                service = self.name,
                                "refused a sample whose message layout fingerprint is {theirs:016x}, \
                                 ours is {ours:016x}: its sender was built for another architecture, \
                                 byte order or version of isocline-fleet (every host of a fleet must \
                                 run the same build for the same architecture)"
                            );
                        }
                        self.foreign += 1;
                        continue;
                    }
                    f(sample.payload(), id);
                }
                Ok(None) => break,
                Err(cause) => {
                    return Err(ReceiveError {
                        service: self.name,
                        cause,
                    })
                }
            }
        }
        self.received += n as u64;
        Ok(n)
    }
}
