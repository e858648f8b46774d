//! Microbenchmarks of the coordinator's method: Wachspress evaluation,
//! isocline reconstruction and one whole coordinator tick.
//!
//! Targets (the project's): a coordinator tick with 5 vehicles
//! (reconstruction + tracking) under 20 µs; a Wachspress value + gradient
//! with N = 5 under 100 ns.
//!
//! The formation is a regular N-gon centred on the level-4000 contour of the
//! `hills` terrain. `fleet-coordinator` does not depend on `fleet-world`, so
//! the hills formula (docs/method.md §9, `fleet_world::terrain::hills`) is
//! copied here as [`hills`]. The centre [`CONTOUR_POINT`] = (-1412.4118, 0)
//! is where the negative x axis crosses `hills = 4000` (found once by
//! bisection: `hills(CONTOUR_POINT) = 4000.000`).
//!
//! Before the timings, the number of heap allocations per call of each
//! measured function is printed (a counting wrapper around the system
//! allocator; its cost is one relaxed atomic add per allocation).
//!
//! Run: `cargo bench -p fleet-coordinator --bench method -- --warm-up-time 1 --measurement-time 2`

use criterion::{black_box, criterion_group, criterion_main, BenchmarkId, Criterion};
use fleet_common::geom::{v2, Vec2};
use fleet_common::scenario::Scenario;
use fleet_coordinator::interp::Wachspress;
use fleet_coordinator::isocline::{reconstruct, TraceParams};
use fleet_coordinator::{Coordinator, Report};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicU64, Ordering};

/// Counts allocations (alloc, alloc_zeroed, realloc) made through it.
struct Counting;

static ALLOCS: AtomicU64 = AtomicU64::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: forwarded unchanged; the caller upholds `alloc`'s contract.
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: as for `alloc`.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: `ptr` was allocated by `System` through this wrapper.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` was allocated by `System` through this wrapper.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Mean heap allocations per call of `f` over `reps` calls.
fn allocs_per_call(reps: u64, mut f: impl FnMut()) -> f64 {
    let before = ALLOCS.load(Ordering::Relaxed);
    for _ in 0..reps {
        f();
    }
    (ALLOCS.load(Ordering::Relaxed) - before) as f64 / reps as f64
}

/// `fleet_world::terrain::hills`, copied (see the module doc).
fn hills(p: Vec2) -> f64 {
    let q = p - v2(2550.0, 0.0);
    5750.0 * (-p.norm_squared() / (2.0 * 1650.0 * 1650.0)).exp()
        + 1800.0 * (-q.norm_squared() / (2.0 * 1270.0 * 1270.0)).exp()
}

/// A point of the hills level-4000 contour (negative x axis).
const CONTOUR_POINT: Vec2 = Vec2::new(-1_412.411_755_656_205, 0.0);
const LEVEL: f64 = 4000.0;
const SIZES: [usize; 5] = [3, 5, 8, 16, 32];

/// Regular CCW N-gon of radius `r` around `c` (vertex 0 at angle `phase`).
fn regular(n: usize, r: f64, c: Vec2, phase: f64) -> Vec<Vec2> {
    (0..n)
        .map(|k| {
            let a = phase + std::f64::consts::TAU * k as f64 / n as f64;
            c + v2(a.cos(), a.sin()) * r
        })
        .collect()
}

/// Formation radius for N vehicles: 100 for the pentagon, sides kept about
/// the pentagon's (118) for larger N.
fn radius_for(n: usize) -> f64 {
    100.0 * n as f64 / 5.0
}

fn params() -> TraceParams {
    TraceParams {
        level: LEVEL,
        step: 5.0,
        newton_iters: 2,
        max_steps: 4000,
        safety_margin: 10.0,
    }
}

fn bench_wachspress(c: &mut Criterion) {
    let mut g = c.benchmark_group("wachspress");
    for n in SIZES {
        // Radius 100 for every N (as the brief asks), on the contour.
        let verts = regular(n, 100.0, CONTOUR_POINT, 0.3);
        let vals: Vec<f64> = verts.iter().map(|&q| hills(q)).collect();
        let w = Wachspress::new(&verts, 1e-6, 1e-3).expect("regular polygon");
        // Interior point, off-centre (not on any symmetry axis).
        let p = CONTOUR_POINT + v2(17.0, -23.0);
        assert!(w.value_gradient(&vals, p).is_some());
        let a = allocs_per_call(1000, || {
            black_box(w.value_gradient(black_box(&vals), black_box(p)));
        });
        println!("allocs/call wachspress/value_gradient/N={n}: {a}");
        g.bench_function(BenchmarkId::new("value", format!("N={n}")), |b| {
            b.iter(|| w.value(black_box(&vals), black_box(p)))
        });
        g.bench_function(BenchmarkId::new("value_gradient", format!("N={n}")), |b| {
            b.iter(|| w.value_gradient(black_box(&vals), black_box(p)))
        });
    }
    g.finish();
}

fn bench_reconstruct(c: &mut Criterion) {
    let mut g = c.benchmark_group("reconstruct");
    for n in SIZES {
        let verts = regular(n, radius_for(n), CONTOUR_POINT, 0.3);
        let vals: Vec<f64> = verts.iter().map(|&q| hills(q)).collect();
        let w = Wachspress::new(&verts, 1e-6, 1e-3).expect("regular polygon");
        let iso = reconstruct(&w, &vals, &params()).expect("contour crosses the polygon");
        let a = allocs_per_call(100, || {
            black_box(reconstruct(black_box(&w), black_box(&vals), &params()));
        });
        println!(
            "reconstruct/N={n}: r_P = {}, {} points kept, {} piece(s), outcome {:?}; allocs/call {a}",
            radius_for(n),
            iso.points.len(),
            iso.pieces,
            iso.outcome()
        );
        g.bench_function(format!("N={n}"), |b| {
            b.iter(|| reconstruct(black_box(&w), black_box(&vals), black_box(&params())))
        });
    }
    g.finish();
}

/// A coordinator in phase 2 (keeping, tracking) around N vehicles on a
/// regular polygon on the contour, and those vehicles' reports.
fn keeping_coordinator(n: usize) -> (Coordinator, Vec<Report>) {
    let mut sc = Scenario::builtin("paper-fig5a").expect("built-in scenario");
    sc.vehicles = n;
    sc.formation.radius = radius_for(n);
    let reports: Vec<Report> = regular(n, sc.formation.radius, CONTOUR_POINT, 0.3)
        .into_iter()
        .enumerate()
        .map(|(id, pos)| Report {
            id,
            pos,
            theta: 0.0,
            measurement: Some(hills(pos)),
        })
        .collect();
    let mut co = Coordinator::new(&sc);
    co.resume_keeping(&reports);
    (co, reports)
}

fn bench_tick(c: &mut Criterion) {
    let mut g = c.benchmark_group("coordinator/step");
    for n in SIZES {
        let (mut co, reports) = keeping_coordinator(n);
        let (sp, st) = co.step(1, &reports);
        assert_eq!(sp.len(), n);
        assert!(st.isocline_found, "N={n}: no isocline");
        assert!(st.polygon_error.is_none());
        let mut tick = 2u64;
        let a = allocs_per_call(1000, || {
            black_box(co.step(tick, black_box(&reports)));
            tick += 1;
        });
        println!(
            "coordinator/step/N={n}: phase {:?}, {} curve points, {} piece(s); allocs/call {a}",
            st.phase,
            st.curve.len(),
            st.pieces
        );
        g.bench_function(format!("N={n}"), |b| {
            b.iter(|| {
                tick += 1;
                co.step(black_box(tick), black_box(&reports))
            })
        });
        // The positions stay fixed, so the reconstruction is the same every
        // tick; check the benchmarked state was still tracking at the end.
        let (_, st) = co.step(tick + 1, &reports);
        assert!(
            st.isocline_found,
            "N={n}: lost the isocline while benchmarking"
        );
    }
    g.finish();
}

criterion_group!(benches, bench_wachspress, bench_reconstruct, bench_tick);
criterion_main!(benches);
