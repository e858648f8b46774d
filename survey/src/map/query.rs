//! Evaluating the interpolant on the grid, in two threads.

use super::{Method, Tin};
use crate::grid::GridSpec;
use spade::handles::FixedVertexHandle;
use spade::{HasPosition, HintGenerator, NaturalNeighbor, Point2, Triangulation};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// Rows per unit of work handed to a thread.
const BAND_ROWS: usize = 8;

/// Threads used for the queries and the gradient estimates.
const THREADS: usize = 2;

thread_local! {
    /// The vertex the last point location of this thread ended at.
    static LAST_HIT: Cell<usize> = const { Cell::new(0) };
}

/// A hint generator that remembers the last vertex found **per thread**.
///
/// spade's `LastUsedVertexHintGenerator` keeps one shared hint, so two
/// threads querying different parts of the grid would keep sending each
/// other's walks across the whole triangulation. This one keeps the hint in
/// a thread-local: each thread's walk starts where its own previous query
/// ended, next to the new cell when the cells are visited in order. A hint
/// left over from another triangulation is harmless: spade replaces an
/// out-of-range hint by vertex 0, and any in-range hint is only a starting
/// point.
#[derive(Debug, Default, Clone, Copy)]
pub(crate) struct ThreadLocalHint;

impl HintGenerator<f64> for ThreadLocalHint {
    fn get_hint(&self, _position: Point2<f64>) -> FixedVertexHandle {
        FixedVertexHandle::from_index(LAST_HIT.with(Cell::get))
    }

    fn notify_vertex_lookup(&self, vertex: FixedVertexHandle) {
        LAST_HIT.with(|c| c.set(vertex.index()));
    }

    fn notify_vertex_inserted(&mut self, vertex: FixedVertexHandle, _position: Point2<f64>) {
        LAST_HIT.with(|c| c.set(vertex.index()));
    }

    fn notify_vertex_removed(
        &mut self,
        _swapped_in_point: Option<Point2<f64>>,
        vertex: FixedVertexHandle,
        _vertex_position: Point2<f64>,
    ) {
        LAST_HIT.with(|c| c.set(vertex.index().saturating_sub(1)));
    }

    fn initialize_from_triangulation<TR, V>(_triangulation: &TR) -> Self
    where
        TR: Triangulation<Vertex = V>,
        V: HasPosition<Scalar = f64>,
    {
        ThreadLocalHint
    }
}

/// The gradient of every vertex (indexed by vertex index): the mean of its
/// readings' gradients, or else spade's estimate (the normalised sum of the
/// normals of the triangles around the vertex, which weights each triangle
/// by its area). Returns the gradients and how many were estimated. Runs in
/// two threads over halves of the vertex range.
pub(super) fn vertex_gradients(tin: &Tin) -> (Vec<[f64; 2]>, usize) {
    let n = tin.num_vertices();
    let mut gradients = vec![[0.0; 2]; n];
    let estimated = AtomicUsize::new(0);
    let chunk = n.div_ceil(THREADS).max(1);
    std::thread::scope(|s| {
        for (k, part) in gradients.chunks_mut(chunk).enumerate() {
            let estimated = &estimated;
            s.spawn(move || {
                let nn = tin.natural_neighbor();
                let mut count = 0;
                for (j, g) in part.iter_mut().enumerate() {
                    let v = tin.vertex(FixedVertexHandle::from_index(k * chunk + j));
                    *g = v.data().gradient.unwrap_or_else(|| {
                        count += 1;
                        nn.estimate_gradient(v, |h| h.data().value)
                    });
                }
                estimated.fetch_add(count, Ordering::Relaxed);
            });
        }
    });
    (gradients, estimated.into_inner())
}

/// Evaluates the interpolant at every cell centre of `spec`. Returns the
/// values (row-major, row 0 first) and the number of cells inside the hull
/// whose value came out non-finite (left `None`).
///
/// The rows are cut into bands of [`BAND_ROWS`] rows that two threads take
/// in turn; inside a band the cells are visited in a serpentine (even rows
/// west to east, odd rows east to west), so consecutive point locations are
/// one cell apart and the per-thread hint keeps every walk short.
pub(super) fn evaluate(
    tin: &Tin,
    gradients: &[[f64; 2]],
    spec: &GridSpec,
    method: Method,
) -> (Vec<Option<f64>>, usize) {
    let mut values = vec![None; spec.len()];
    let bands = Mutex::new(values.chunks_mut(BAND_ROWS * spec.ncols).enumerate());
    let non_finite = AtomicUsize::new(0);
    std::thread::scope(|s| {
        for _ in 0..THREADS {
            s.spawn(|| {
                let nn = tin.natural_neighbor();
                // The guard is dropped inside the closure: the lock is held
                // only to take the next band. A poisoned lock means the
                // other thread panicked; the scope re-raises that panic, so
                // this one just stops.
                let next_band = || bands.lock().ok().and_then(|mut b| b.next());
                let mut count = 0;
                while let Some((band, out)) = next_band() {
                    count += fill_band(&nn, gradients, spec, method, band * BAND_ROWS, out);
                }
                non_finite.fetch_add(count, Ordering::Relaxed);
            });
        }
    });
    (values, non_finite.into_inner())
}

/// Evaluates the interpolant at `points` (in the given order, which should
/// keep neighbours together: a grid's cells row by row, say), in chunks
/// that two threads take in turn. Returns the values and the number that
/// came out non-finite (left `None`).
pub(super) fn evaluate_points(
    tin: &Tin,
    gradients: &[[f64; 2]],
    points: &[[f64; 2]],
    method: Method,
) -> (Vec<Option<f64>>, usize) {
    const CHUNK: usize = 4096;
    let mut values = vec![None; points.len()];
    let chunks = Mutex::new(values.chunks_mut(CHUNK).zip(points.chunks(CHUNK)));
    let non_finite = AtomicUsize::new(0);
    std::thread::scope(|s| {
        for _ in 0..THREADS {
            s.spawn(|| {
                let nn = tin.natural_neighbor();
                let next = || chunks.lock().ok().and_then(|mut c| c.next());
                let mut count = 0;
                while let Some((out, pts)) = next() {
                    for (o, &[x, y]) in out.iter_mut().zip(pts) {
                        let v = interpolate(&nn, gradients, method, Point2::new(x, y));
                        count += usize::from(v.is_some_and(|v| !v.is_finite()));
                        *o = v.filter(|v| v.is_finite());
                    }
                }
                non_finite.fetch_add(count, Ordering::Relaxed);
            });
        }
    });
    (values, non_finite.into_inner())
}

/// The interpolant at `p` (`None` outside the hull).
fn interpolate(
    nn: &NaturalNeighbor<'_, Tin>,
    gradients: &[[f64; 2]],
    method: Method,
    p: Point2<f64>,
) -> Option<f64> {
    match method {
        Method::NaturalNeighbour => nn.interpolate(|v| v.data().value, p),
        Method::SibsonC1 { flatness } => {
            nn.interpolate_gradient(|v| v.data().value, |v| gradients[v.index()], flatness, p)
        }
    }
}

/// Interpolates the cells of one band (rows `first_row..`, `out` holding
/// whole rows) in serpentine order; returns how many came out non-finite.
fn fill_band(
    nn: &NaturalNeighbor<'_, Tin>,
    gradients: &[[f64; 2]],
    spec: &GridSpec,
    method: Method,
    first_row: usize,
    out: &mut [Option<f64>],
) -> usize {
    let mut non_finite = 0;
    for (i, (col, row)) in serpentine(spec.ncols, out.len() / spec.ncols) {
        let [x, y] = spec.centre(col, first_row + row);
        let v = interpolate(nn, gradients, method, Point2::new(x, y));
        if v.is_some_and(|v| !v.is_finite()) {
            non_finite += 1;
        }
        out[i] = v.filter(|v| v.is_finite());
    }
    non_finite
}

/// The cells of a band of `rows` rows of `ncols` cells in serpentine order:
/// `(index in the band, (col, row in the band))`.
fn serpentine(ncols: usize, rows: usize) -> impl Iterator<Item = (usize, (usize, usize))> {
    (0..rows).flat_map(move |r| {
        (0..ncols).map(move |k| {
            let c = if r.is_multiple_of(2) {
                k
            } else {
                ncols - 1 - k
            };
            (r * ncols + c, (c, r))
        })
    })
}
