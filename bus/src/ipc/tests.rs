//! The waits of a subscriber: woken by a notification, by a look at its
//! samples, by a signal.

use super::*;
use std::path::PathBuf;
use std::time::Duration;
use std::time::Instant;

const SPEC: ServiceSpec = ServiceSpec {
    name: "wait-test",
    max_publishers: 2,
    max_subscribers: 2,
    buffer: 8,
};

fn fleet(tag: &str) -> Fleet {
    Fleet::new(&format!("{tag}-{}", std::process::id())).expect("fleet name")
}

/// Nothing of `fleet` is left in shared memory once its nodes are gone.
fn assert_clean(fleet: &Fleet) {
    fleet.remove_domain_if_unused();
    assert_eq!(fleet.leftover_files(), Vec::<PathBuf>::new());
}

/// Silence is a whole quiet timeout; a notification wakes the wait and
/// is taken by it, with every one sent before it, so the next wait is
/// quiet again.
#[test]
fn wait_wakes_on_a_notification_and_takes_it() {
    let fleet = fleet("wait");
    let node = fleet.node("waiter").expect("node");
    let mut tx = node.publisher::<u64>(&SPEC).expect("publisher");
    let mut rx = node.subscriber::<u64>(&SPEC).expect("subscriber");
    let quiet = Duration::from_millis(30);
    let t = Instant::now();
    assert!(!rx.wait(quiet).expect("wait"), "woken with nothing sent");
    assert!(t.elapsed() >= quiet, "a quiet wait ended early");
    for v in 1..=3 {
        tx.send(&v).expect("send");
    }
    let t = Instant::now();
    assert!(rx.wait(Duration::from_secs(20)).expect("wait"));
    assert!(
        t.elapsed() < Duration::from_secs(10),
        "woken at the timeout"
    );
    assert!(!rx.wait(quiet).expect("wait"), "a notification was left");
    let mut got = Vec::new();
    rx.drain(|v, _| got.push(*v)).expect("drain");
    assert_eq!(got, [1, 2, 3]);
    drop((tx, rx, node));
    assert_clean(&fleet);
}

/// A lockstep look: a sample already there ends it at once, without a
/// sleep; its notification stays pending (so a sender's next ones make
/// no syscall) and the next sleep takes it as a wake-up with nothing
/// new; silence is the whole look and then the whole quiet sleep.
#[test]
fn a_look_finds_a_sample_without_sleeping_and_leaves_its_notification() {
    let fleet = fleet("look");
    let node = fleet.node("looker").expect("node");
    let mut tx = node.publisher::<u64>(&SPEC).expect("publisher");
    let mut rx = node.subscriber::<u64>(&SPEC).expect("subscriber");
    let (spin, quiet) = (Duration::from_millis(20), Duration::from_millis(30));
    let t = Instant::now();
    assert!(
        !rx.wait_spinning(spin, quiet).expect("look"),
        "woken by nothing"
    );
    assert!(t.elapsed() >= quiet, "a quiet look ended early");
    tx.send(&7).expect("send");
    tx.send(&8).expect("send");
    assert!(rx
        .wait_spinning(spin, Duration::from_secs(20))
        .expect("look"));
    let mut got = Vec::new();
    rx.drain(|v, _| got.push(*v)).expect("drain");
    assert_eq!(got, [7, 8]);
    // The notifications of 7 and 8, untouched by the look.
    let t = Instant::now();
    assert!(
        rx.wait(Duration::from_secs(20)).expect("wait"),
        "no notification left"
    );
    assert!(
        t.elapsed() < Duration::from_secs(10),
        "woken at the timeout"
    );
    assert!(
        !rx.wait(quiet).expect("wait"),
        "a notification was left twice"
    );
    drop((tx, rx, node));
    assert_clean(&fleet);
}

extern "C" fn ignore(_: libc::c_int) {}

/// A signal ends a wait early, as a wake-up, never as an error.
#[test]
fn a_signal_ends_a_wait_as_a_wake_up() {
    // SAFETY: an empty handler for SIGUSR1, which nothing else in this
    // test binary uses.
    unsafe {
        let mut sa: libc::sigaction = std::mem::zeroed();
        sa.sa_sigaction = ignore as extern "C" fn(libc::c_int) as libc::sighandler_t;
        libc::sigemptyset(&mut sa.sa_mask);
        assert_eq!(libc::sigaction(libc::SIGUSR1, &sa, std::ptr::null_mut()), 0);
    }
    let (done_tx, done_rx) = std::sync::mpsc::channel();
    let (id_tx, id_rx) = std::sync::mpsc::channel();
    std::thread::scope(|s| {
        s.spawn(|| {
            // The ports stay on the thread that made them.
            let fleet = fleet("wait-signal");
            let node = fleet.node("waiter").expect("node");
            let tx = node.publisher::<u64>(&SPEC).expect("publisher");
            let rx = node.subscriber::<u64>(&SPEC).expect("subscriber");
            // SAFETY: pthread_self has no preconditions.
            id_tx.send(unsafe { libc::pthread_self() }).expect("id");
            let t = Instant::now();
            let woken = rx.wait(Duration::from_secs(60));
            done_tx
                .send((woken.map_err(|e| e.to_string()), t.elapsed()))
                .expect("done");
            drop((tx, rx, node));
            assert_clean(&fleet);
        });
        let thread = id_rx.recv().expect("the waiter's id");
        let deadline = Instant::now() + Duration::from_secs(20);
        // Signal until the wait ends: one that lands before the thread
        // is in its wait is handled and the next one ends it.
        let (woken, took) = loop {
            // SAFETY: the thread is alive until it has sent its result.
            unsafe { libc::pthread_kill(thread, libc::SIGUSR1) };
            match done_rx.recv_timeout(Duration::from_millis(5)) {
                Ok(r) => break r,
                Err(_) if Instant::now() < deadline => continue,
                Err(e) => panic!("the wait did not end on a signal: {e}"),
            }
        };
        assert_eq!(woken, Ok(true));
        assert!(took < Duration::from_secs(30), "ended at its timeout");
    });
}
