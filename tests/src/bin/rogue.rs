//! `rogue`: a hostile process for tests. It joins a fleet's namespace and
//! publishes garbage on every service at a high rate: NaN and infinite
//! numbers, unknown vehicle ids, stale and far-future ticks, out-of-range
//! values, and plausible-looking messages that impersonate the world, the
//! coordinator and the vehicles. Every one must be rejected and counted.
//!
//! `rogue --fleet NAME --vehicles N [--rate HZ] [--seconds S]`

use clap::Parser;
use fleet_bus::ipc::{self, Fleet};
use fleet_bus::msg::{
    Command, FaultSignal, Report, SetpointEntry, SetpointFrame, StatusMsg, TruthFrame, VehicleTruth,
};
use std::time::{Duration, Instant};

#[derive(Parser)]
struct Args {
    #[arg(long)]
    fleet: String,
    #[arg(long)]
    vehicles: usize,
    /// Bursts per second (each burst: one of every kind on every service).
    #[arg(long, default_value_t = 500.0)]
    rate: f64,
    /// Stop after this long, or when the fleet's world is gone.
    #[arg(long, default_value_t = 600.0)]
    seconds: f64,
    /// Send everything with another message layout fingerprint in the
    /// header (a peer of another build, architecture or byte order).
    #[arg(long)]
    foreign_layout: bool,
}

/// Sends `v`, with a foreign layout fingerprint if `layout` is set.
fn snd<T: std::fmt::Debug + ipc::ZeroCopySend + Copy + 'static>(
    p: &mut ipc::Pub<T>,
    v: &T,
    layout: Option<u64>,
) {
    let _ = match layout {
        Some(l) => p.send_with_layout(v, l),
        None => p.send(v),
    };
}

fn main() {
    let a = Args::parse();
    fleet_bus::process::init_logging();
    let fleet = Fleet::new(&a.fleet).expect("fleet name");
    let node = fleet.node("rogue").expect("node");
    let mut truth = node.publisher::<TruthFrame>(&ipc::TRUTH).expect("truth");
    let mut report = node.publisher::<Report>(&ipc::REPORT).expect("report");
    let mut setpoint = node
        .publisher::<SetpointFrame>(&ipc::SETPOINT)
        .expect("setpoint");
    let mut command = node.publisher::<Command>(&ipc::COMMAND).expect("command");
    let mut status = node.publisher::<StatusMsg>(&ipc::STATUS).expect("status");
    let mut fault = node.publisher::<FaultSignal>(&ipc::FAULT).expect("fault");
    let mut ack = node.publisher::<FaultSignal>(&ipc::FAULT_ACK).expect("ack");
    let n = a.vehicles;
    let lay = a
        .foreign_layout
        .then(|| fleet_bus::msg::layout::fingerprint() ^ 0xa5a5_a5a5);
    let start = Instant::now();
    let period = Duration::from_secs_f64(1.0 / a.rate);
    let mut sent = 0u64;
    let mut k = 0u64;
    while start.elapsed().as_secs_f64() < a.seconds && !ipc::termination_requested() {
        k += 1;
        if k.is_multiple_of(100) && !fleet.is_alive(fleet_bus::process::WORLD_NODE) {
            break;
        }
        let bad = [f64::NAN, f64::INFINITY, -f64::INFINITY, 1e300];
        let x = bad[(k % 4) as usize];
        let tick = [0u64, 1 << 40, k][(k % 3) as usize];
        let v = (k % (n as u64 + 3)) as u32; // sometimes an unknown id
                                             // Reports and commands: broken values, and plausible impostors.
        snd(
            &mut report,
            &Report {
                tick,
                vehicle: v,
                flags: 1,
                x,
                y: 0.0,
                theta: 0.0,
                measurement: x,
            },
            lay,
        );
        snd(
            &mut report,
            &Report {
                tick: k,
                vehicle: (k % n as u64) as u32,
                flags: 1,
                x: -2300.0,
                y: -1100.0,
                theta: 0.1,
                measurement: 4000.0,
            },
            lay,
        );
        snd(
            &mut command,
            &Command {
                tick,
                vehicle: v,
                _pad: 0,
                sent_ns: 0,
                v: x,
                omega: x,
            },
            lay,
        );
        snd(
            &mut command,
            &Command {
                tick: k,
                vehicle: (k % n as u64) as u32,
                _pad: 0,
                sent_ns: 0,
                v: 600.0,
                omega: 3.0,
            },
            lay,
        );
        // Frames: wrong sizes, NaNs, and a plausible fake.
        let mut t = TruthFrame::new(tick, n + (k % 2) as usize);
        t.vehicles[0] = VehicleTruth {
            x,
            y: x,
            theta: x,
            value: x,
            flags: 3,
            _pad: 0,
            v: x,
            omega: 0.0,
        };
        snd(&mut truth, &t, lay);
        let mut fake = TruthFrame::new(k, n);
        for e in fake.vehicles.iter_mut().take(n) {
            *e = VehicleTruth {
                x: 0.0,
                y: 0.0,
                theta: 0.0,
                value: 4000.0,
                flags: 3,
                _pad: 0,
                v: 0.0,
                omega: 0.0,
            };
        }
        snd(&mut truth, &fake, lay);
        let mut sp = SetpointFrame::new(tick, (k % 5) as u32, n);
        sp.entries[0] = SetpointEntry {
            kind: (k % 7) as u32,
            _pad: 0,
            a: [x, x],
            b: [x, -1.0],
        };
        snd(&mut setpoint, &sp, lay);
        let mut fake_sp = SetpointFrame::new(k, 2, n);
        for e in fake_sp.entries.iter_mut().take(n) {
            *e = SetpointEntry {
                kind: 3,
                _pad: 0,
                a: [0.0, 0.0],
                b: [0.0, 0.0],
            };
        }
        snd(&mut setpoint, &fake_sp, lay);
        let mut st = StatusMsg::empty();
        st.tick = tick;
        st.phase = (k % 5) as u32;
        st.centroid = [x, x];
        st.curve_len = 1000;
        snd(&mut status, &st, lay);
        snd(
            &mut fault,
            &FaultSignal {
                tick,
                index: 77,
                _pad: 0,
            },
            lay,
        );
        snd(
            &mut ack,
            &FaultSignal {
                tick,
                index: 77,
                _pad: 0,
            },
            lay,
        );
        sent += 13;
        std::thread::sleep(period); // pacing of a load generator, not synchronisation
    }
    println!("rogue sent {sent} messages");
}
