//! The raw iceoryx2 event round trip between two processes (the floor of
//! a hop) and the host timer's oversleep.

use super::*;

pub(crate) const PING: ServiceSpec = ServiceSpec {
    name: "bench-ping",
    max_publishers: 2,
    max_subscribers: 2,
    buffer: 4,
};
pub(crate) const PONG: ServiceSpec = ServiceSpec {
    name: "bench-pong",
    max_publishers: 2,
    max_subscribers: 2,
    buffer: 4,
};
/// Sent as a ping: the echo peer stops.
pub(crate) const STOP: u64 = u64::MAX;

/// How late the host wakes a sleeping thread: `secs` of 10 ms sleeps
/// (the realtime fleet's own rhythm), p99 and max of the oversleep, µs.
/// A realtime latency can never have a smaller tail than this.
pub(crate) fn timer_oversleep(secs: f64) -> (f64, f64) {
    let period = Duration::from_millis(10);
    let end = Instant::now() + Duration::from_secs_f64(secs);
    let mut late = Vec::new();
    while Instant::now() < end {
        let t0 = Instant::now();
        std::thread::sleep(period);
        late.push((t0.elapsed().saturating_sub(period)).as_secs_f64() * 1e6);
    }
    late.sort_by(|a, b| a.total_cmp(b));
    let q = |f: f64| late[((f * (late.len() - 1) as f64) as usize).min(late.len() - 1)];
    (q(0.99), q(1.0))
}

pub(crate) fn num_cpus() -> usize {
    std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
}

/// p50 and p99 of `count` ping-pong round trips with an echo process (the
/// launcher binary's hidden `bench-echo` command), µs: send + notify, wait
/// + drain on each side, as every hop of the fleet does.
pub(crate) fn event_round_trip(count: usize) -> Result<(f64, f64), BenchError> {
    let fleet_name = format!("bench-rt-{}", std::process::id());
    let fleet = Fleet::new(&fleet_name).map_err(BenchError::ipc)?;
    let node = fleet.node("bench").map_err(BenchError::ipc)?;
    let mut ping = node.publisher::<u64>(&PING).map_err(BenchError::ipc)?;
    let mut pong = node.subscriber::<u64>(&PONG).map_err(BenchError::ipc)?;
    let exe = std::env::current_exe().map_err(BenchError::Spawn)?;
    let mut echo = std::process::Command::new(exe)
        .args(["bench-echo", "--fleet", &fleet_name])
        .spawn()
        .map_err(BenchError::Spawn)?;
    // Until the echo is listening.
    let start = Instant::now();
    let mut ready = false;
    while start.elapsed() < Duration::from_secs(10) && !ready {
        ping.send(&0).map_err(BenchError::ipc)?;
        pong.wait(Duration::from_millis(10))
            .map_err(BenchError::ipc)?;
        pong.drain(|_, _| ready = true).map_err(BenchError::ipc)?;
    }
    if !ready {
        let _ = echo.kill();
        return Err(BenchError::Peer("the echo process did not answer"));
    }
    let mut rtt = Vec::with_capacity(count);
    for i in 1..=count as u64 {
        let t0 = Instant::now();
        ping.send(&i).map_err(BenchError::ipc)?;
        let mut got = false;
        while !got {
            if !pong.wait(Duration::from_secs(2)).map_err(BenchError::ipc)? {
                let _ = echo.kill();
                return Err(BenchError::Peer("the echo process stopped answering"));
            }
            pong.drain(|v, _| got |= *v == i).map_err(BenchError::ipc)?;
        }
        rtt.push(t0.elapsed().as_secs_f64() * 1e6);
    }
    ping.send(&STOP).map_err(BenchError::ipc)?;
    let _ = echo.wait();
    drop((ping, pong, node));
    fleet.remove_domain_if_unused();
    rtt.sort_by(|a, b| a.total_cmp(b));
    let q = |f: f64| rtt[((f * (rtt.len() - 1) as f64) as usize).min(rtt.len() - 1)];
    Ok((q(0.5), q(0.99)))
}

/// The echo side of [`event_round_trip`].
pub fn echo(fleet_name: &str) -> i32 {
    let run = || -> Result<(), BenchError> {
        let fleet = Fleet::new(fleet_name).map_err(BenchError::ipc)?;
        let node = fleet.node("echo").map_err(BenchError::ipc)?;
        let mut ping = node.subscriber::<u64>(&PING).map_err(BenchError::ipc)?;
        let mut pong = node.publisher::<u64>(&PONG).map_err(BenchError::ipc)?;
        let start = Instant::now();
        loop {
            let mut vals = Vec::new();
            ping.drain(|v, _| vals.push(*v)).map_err(BenchError::ipc)?;
            for v in vals {
                if v == STOP {
                    return Ok(());
                }
                pong.send(&v).map_err(BenchError::ipc)?;
            }
            if !ping.wait(Duration::from_secs(1)).map_err(BenchError::ipc)?
                && start.elapsed() > Duration::from_secs(600)
            {
                return Err(BenchError::Peer("no ping for a long time"));
            }
            if ipc::termination_requested() {
                return Ok(());
            }
        }
    };
    match run() {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("bench-echo: {e}");
            1
        }
    }
}
