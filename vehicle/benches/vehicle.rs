//! Microbenchmarks of the vehicle's controller: one on-board command step
//! with a leader setpoint, and the bare point tracker (eqs 25-27).
//!
//! Run: `cargo bench -p fleet-vehicle --bench vehicle -- --warm-up-time 1 --measurement-time 2`

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use fleet_common::control::Setpoint;
use fleet_common::geom::v2;
use fleet_common::scenario::Scenario;
use fleet_vehicle::{Onboard, PointTracker, TrackerGains};

fn bench_controller(c: &mut Criterion) {
    let sc = Scenario::builtin("paper-fig5a").expect("built-in scenario");
    let mut g = c.benchmark_group("vehicle");

    // Vehicle 12 units behind-left of a leader moving along +x at 100 units/s.
    let pos = v2(-1400.0, 5.0);
    let theta = 0.2;
    let sp = Setpoint::Leader {
        point: v2(-1390.0, -2.0),
        velocity: v2(100.0, 0.0),
    };
    let mut onboard = Onboard::new(&sc, 0);
    g.bench_function("onboard/command/leader", |b| {
        b.iter(|| {
            onboard.command(
                black_box(0),
                black_box(pos),
                black_box(theta),
                black_box(Some(&sp)),
            )
        })
    });

    let gains = TrackerGains {
        k_v: sc.vehicle.k_v,
        k_omega: sc.vehicle.k_omega,
        hold_radius: sc.vehicle.hold_radius,
        omega_max: sc.vehicle.omega_max,
        v_max: sc.vehicle.v_max,
    };
    let mut tracker = PointTracker::new();
    let (leader, vel) = (v2(-1390.0, -2.0), v2(100.0, 0.0));
    g.bench_function("tracker/step", |b| {
        b.iter(|| {
            tracker.step(
                black_box(&gains),
                black_box(pos),
                black_box(theta),
                black_box(leader),
                black_box(vel),
            )
        })
    });
    g.finish();
}

criterion_group!(benches, bench_controller);
criterion_main!(benches);
