//! Microbenchmarks of the world: one integration step of the fleet, the
//! readings, and point-to-true-isocline distance queries.
//!
//! Run: `cargo bench -p fleet-world --bench world -- --warm-up-time 1 --measurement-time 2`

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use fleet_common::geom::v2;
use fleet_common::scenario::Scenario;
use fleet_world::metrics::TrueIsocline;
use fleet_world::{Terrain, World};

/// A world of N vehicles at the scenario's start (hills terrain), and a
/// command per vehicle: (200 units/s, 0.5 rad/s), i.e. circles of radius
/// 400, which keep the fleet inside the terrain however long the bench runs.
fn world(n: usize) -> (World, Vec<Option<(f64, f64)>>) {
    let mut sc = Scenario::builtin("paper-fig5a").expect("built-in scenario");
    sc.vehicles = n;
    let w = World::new(&sc, Terrain::Hills);
    let cmds = (0..n)
        .map(|i| Some((200.0, 0.5 + 0.01 * i as f64)))
        .collect();
    (w, cmds)
}

fn bench_step(c: &mut Criterion) {
    let mut g = c.benchmark_group("world");
    for n in [5usize, 32] {
        let (mut w, cmds) = world(n);
        g.bench_function(format!("step/N={n}"), |b| {
            b.iter(|| w.step(black_box(&cmds)))
        });
        let (w2, _) = world(n);
        g.bench_function(format!("reading_all/N={n}"), |b| {
            b.iter(|| {
                let mut s = 0.0;
                for i in 0..n {
                    s += black_box(&w2).reading(i).unwrap_or(0.0);
                }
                s
            })
        });
        // What the world does per tick: integrate, then read every vehicle.
        let (mut w3, _) = world(n);
        let mut readings = vec![None; n];
        g.bench_function(format!("step+readings/N={n}"), |b| {
            b.iter(|| {
                w3.step(black_box(&cmds));
                for (i, r) in readings.iter_mut().enumerate() {
                    *r = w3.reading(i);
                }
                black_box(&readings);
            })
        });
        assert!(w3.reading(0).is_some(), "the fleet left the terrain");
    }
    g.finish();
}

fn bench_distance(c: &mut Criterion) {
    let truth = TrueIsocline::extract(&Terrain::Hills, 4000.0);
    let idx = &truth.index;
    let mut g = c.benchmark_group("contour/distance");
    // 30 units off the contour (which crosses the negative x axis at
    // x ≈ -1412.4): the typical query of the tracking metrics.
    let near = v2(-1442.4, 0.0);
    // The start area of the paper scenarios, about 1200 units away.
    let start = v2(-2300.0, -1100.0);
    // Far from every contour cell, in a corner of the domain.
    let far = v2(-5900.0, 5900.0);
    for (name, p) in [("near", near), ("start", start), ("far", far)] {
        println!("contour/distance/{name}: {:.1}", idx.distance(p));
        g.bench_function(name, |b| b.iter(|| idx.distance(black_box(p))));
    }
    g.finish();
}

criterion_group!(benches, bench_step, bench_distance);
criterion_main!(benches);
