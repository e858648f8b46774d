//! The progress line on the terminal (quiet when stderr is not a terminal).

use std::io::Write;
use std::time::Instant;

pub(crate) struct Progress {
    show: bool,
    total: u64,
    dt: f64,
    started: Instant,
    last_draw: Option<Instant>,
}

impl Progress {
    pub(crate) fn new(show: bool, total: u64, dt: f64) -> Self {
        Progress {
            show,
            total,
            dt,
            started: Instant::now(),
            last_draw: None,
        }
    }

    /// Redraws at most 10 times a second.
    pub(crate) fn update(
        &mut self,
        tick: u64,
        phase: &str,
        vehicles: usize,
        distance: Option<f64>,
    ) {
        if !self.show
            || self
                .last_draw
                .is_some_and(|t| t.elapsed().as_millis() < 100)
        {
            return;
        }
        self.last_draw = Some(Instant::now());
        let frac = (tick as f64 / self.total.max(1) as f64).min(1.0);
        let width = 24;
        let filled = (frac * width as f64) as usize;
        let rate = tick as f64 / self.started.elapsed().as_secs_f64().max(1e-9);
        let mut line = format!(
            "\r[{}{}] {:6.1}/{:.0} s  {:>7.0} ticks/s",
            "#".repeat(filled),
            "-".repeat(width - filled),
            tick as f64 * self.dt,
            self.total as f64 * self.dt,
            rate
        );
        if !phase.is_empty() {
            line += &format!("  {phase:<8} {vehicles} vehicles");
        }
        if let Some(d) = distance.filter(|d| d.is_finite()) {
            line += &format!("  distance to isocline {d:8.2}");
        }
        let mut err = std::io::stderr();
        let _ = write!(err, "{line}\x1b[K");
        let _ = err.flush();
    }

    pub(crate) fn finish(&mut self) {
        if self.show && self.last_draw.is_some() {
            let _ = writeln!(std::io::stderr());
        }
    }
}
