//! Result plots of a run, written into the run directory
//! (docs/architecture.md, "Run directory contract") in the style of the paper's figures 5 and 6:
//!
//! - `plot.svg` and `plot.png` (1400 × 1100): the terrain as filled
//!   contours with a colour bar, the true isocline in bold, each vehicle's
//!   path, the formation centre's path, polygon snapshots, the start and the
//!   injected faults, in field units with equal aspect;
//! - `tracking.svg`: the centre's distance to the true isocline and the
//!   relative radius error against time, with phase changes and faults.
//!
//! Pure Rust: plotters' SVG and bitmap backends, text through `ab_glyph`
//! with the embedded DejaVu Sans (`plot/assets/`), so it needs no system
//! font or library.

pub mod charts;
mod data;
mod map;
mod raster;
pub mod survey;
mod tracking;

use fleet_common::rundir::log_write;
use fleet_common::Vec2;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::register_font;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;
use std::sync::OnceLock;

use data::P;
use fleet_world::metrics::TrueIsocline;
use fleet_world::terrain::Terrain;

/// A fault to mark on the plots.
///
/// `label` names the fault without its time, e.g. `"vehicle-2 killed"`; the
/// plots append the time (`"vehicle-2 killed 30.0 s"`). `at` is where it
/// happened (the killed vehicle's position); `None` marks it at the
/// formation centre's position at time `t`.
#[derive(Debug, Clone, PartialEq)]
pub struct FaultMark {
    pub label: String,
    pub t: f64,
    pub at: Option<Vec2>,
}

#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    #[error("{0}")]
    Io(#[from] std::io::Error),
    #[error("bad csv {file} line {line}: {reason}")]
    Csv {
        file: String,
        line: usize,
        reason: String,
    },
    #[error("plotting: {0}")]
    Draw(String),
}

impl From<fleet_common::rundir::RunDirError> for PlotError {
    fn from(e: fleet_common::rundir::RunDirError) -> Self {
        use fleet_common::rundir::RunDirError as E;
        match e {
            E::Read { source, .. } | E::Write { source, .. } => PlotError::Io(source),
            E::Csv { path, line, reason } => PlotError::Csv {
                file: path.display().to_string(),
                line,
                reason,
            },
            other => PlotError::Draw(other.to_string()),
        }
    }
}

/// Reads RUN_DIR/vehicles.csv and RUN_DIR/formation.csv (and
/// RUN_DIR/summary.json, if there, for the RMS distance and the first
/// contact) and writes plot.svg, plot.png and tracking.svg there.
///
/// `title` heads both figures (scenario name and strategy, say); a second
/// line gives the RMS distance to the isocline after first contact.
pub fn write_plots(
    run_dir: &Path,
    terrain: &Terrain,
    truth: &TrueIsocline,
    title: &str,
    faults: &[FaultMark],
) -> Result<(), PlotError> {
    ensure_font()?;
    let run = data::Run::load(run_dir)?;
    let subtitle = subtitle(&run);
    let scene = map::Scene::new(&run, terrain, truth, faults);
    let svg = run_dir.join("plot.svg");
    log_write(&svg);
    map::render(
        SVGBackend::new(&svg, map::SIZE).into_drawing_area(),
        &scene,
        title,
        &subtitle,
    )?;
    let png = run_dir.join("plot.png");
    log_write(&png);
    let backend = raster::Png::new(&png, map::SIZE, FONT_DATA)
        .map_err(|e| PlotError::Draw(format!("the embedded font: {e}")))?;
    map::render(backend.into_drawing_area(), &scene, title, &subtitle)?;
    let tr = run_dir.join("tracking.svg");
    log_write(&tr);
    tracking::render(
        SVGBackend::new(&tr, tracking::SIZE).into_drawing_area(),
        &run,
        faults,
        title,
        &subtitle,
    )
}

fn subtitle(run: &data::Run) -> String {
    let span = match (run.formation.first(), run.formation.last()) {
        (Some(a), Some(b)) => b.t - a.t,
        _ => 0.0,
    };
    let tracking = match (run.rms_distance(), run.first_contact()) {
        (Some(rms), Some(t0)) => {
            format!("RMS distance to the isocline {rms:.2} m (after first contact at {t0:.1} s)")
        }
        _ => "no contact with the isocline".to_string(),
    };
    format!(
        "{tracking}  ·  {} vehicles  ·  {span:.0} s simulated",
        run.vehicle_count()
    )
}

/// The title (large) and the subtitle (figures of the run), centred.
fn draw_title<DB: DrawingBackend>(
    head: &DrawingArea<DB, Shift>,
    title: &str,
    subtitle: &str,
) -> Result<(), PlotError> {
    let (w, _) = head.dim_in_pixel();
    let top = Pos::new(HPos::Center, VPos::Top);
    let t = TextStyle::from((FONT, 32)).pos(top);
    head.draw(&Text::new(title, (w as i32 / 2, 14), t))
        .map_err(de)?;
    let st = TextStyle::from((FONT, 20))
        .color(&RGBColor(60, 60, 60))
        .pos(top);
    head.draw(&Text::new(subtitle, (w as i32 / 2, 54), st))
        .map_err(de)
}

/// The family the embedded font is registered as.
const FONT: &str = "sans-serif";
static FONT_DATA: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

fn ensure_font() -> Result<(), PlotError> {
    static OK: OnceLock<bool> = OnceLock::new();
    let ok = *OK.get_or_init(|| register_font(FONT, FontStyle::Normal, FONT_DATA).is_ok());
    if ok {
        Ok(())
    } else {
        Err(PlotError::Draw("the embedded font does not load".into()))
    }
}

/// Maps any plotters error to [`PlotError::Draw`].
fn de<E: std::fmt::Display>(e: E) -> PlotError {
    PlotError::Draw(e.to_string())
}

const ISOCLINE: RGBColor = RGBColor(230, 97, 1);
const FAULT: RGBColor = RGBColor(214, 39, 40);
const LAND: RGBColor = RGBColor(190, 190, 190);

/// One colour per vehicle: the Tableau palette without its orange and red
/// (the isocline's and the faults'), then golden-angle hues.
fn vehicle_colour(k: usize) -> RGBColor {
    const TAB: [RGBColor; 8] = [
        RGBColor(31, 119, 180),
        RGBColor(44, 160, 44),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(90, 90, 90),
        RGBColor(158, 158, 24),
        RGBColor(23, 160, 180),
    ];
    if k < TAB.len() {
        return TAB[k];
    }
    let h = ((k - TAB.len()) as f64 * 137.508) % 360.0 / 360.0;
    let c = HSLColor(h, 0.65, 0.4).to_rgba();
    RGBColor(c.0, c.1, c.2)
}

/// A step of 1, 2 or 5 × 10^k giving about `n` intervals over `span`.
fn nice_step(span: f64, n: f64) -> f64 {
    let raw = (span / n).abs().max(f64::MIN_POSITIVE);
    let mag = 10f64.powf(raw.log10().floor());
    let f = raw / mag;
    let m = if f < 1.5 {
        1.0
    } else if f < 3.5 {
        2.0
    } else if f < 7.5 {
        5.0
    } else {
        10.0
    };
    m * mag
}

/// A tick value with as many decimals as `step` needs.
fn fmt_step(v: f64, step: f64) -> String {
    let d = (-step.log10().floor()).clamp(0.0, 6.0) as usize;
    let s = format!("{v:.d$}");
    // No "-0".
    if s.starts_with('-') && s[1..].chars().all(|c| c == '0' || c == '.') {
        s[1..].to_string()
    } else {
        s
    }
}

/// An axis-aligned window in data coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Win {
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
}

/// Liang–Barsky: the part of segment `p`–`q` inside `w`.
fn clip_segment(p: P, q: P, w: &Win) -> Option<(P, P)> {
    if !(p.0.is_finite() && p.1.is_finite() && q.0.is_finite() && q.1.is_finite()) {
        return None;
    }
    let (dx, dy) = (q.0 - p.0, q.1 - p.1);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (pp, qq) in [
        (-dx, p.0 - w.x0),
        (dx, w.x1 - p.0),
        (-dy, p.1 - w.y0),
        (dy, w.y1 - p.1),
    ] {
        if pp == 0.0 {
            if qq < 0.0 {
                return None;
            }
        } else {
            let r = qq / pp;
            if pp < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
            if t0 > t1 {
                return None;
            }
        }
    }
    let at = |t: f64| (p.0 + t * dx, p.1 + t * dy);
    Some((
        if t0 > 0.0 { at(t0) } else { p },
        if t1 < 1.0 { at(t1) } else { q },
    ))
}

/// Drops points closer than `eps` to the last kept one (keeps the last):
/// no more points than the figure can show.
fn thin(pts: &[P], eps: f64) -> Vec<P> {
    let mut out: Vec<P> = Vec::with_capacity(pts.len());
    for (k, p) in pts.iter().enumerate() {
        let far = out
            .last()
            .is_none_or(|q| (p.0 - q.0).hypot(p.1 - q.1) >= eps);
        if far || k + 1 == pts.len() {
            out.push(*p);
        }
    }
    out
}

/// The pieces of a polyline inside `w` (plotters does not clip).
fn clip_polyline(pts: &[P], w: &Win) -> Vec<Vec<P>> {
    let mut out = Vec::new();
    let mut cur: Vec<P> = Vec::new();
    for s in pts.windows(2) {
        match clip_segment(s[0], s[1], w) {
            Some((a, b)) => {
                if cur.last() != Some(&a) {
                    if cur.len() >= 2 {
                        out.push(std::mem::take(&mut cur));
                    }
                    cur.clear();
                    cur.push(a);
                }
                cur.push(b);
            }
            None => {
                if cur.len() >= 2 {
                    out.push(std::mem::take(&mut cur));
                }
                cur.clear();
            }
        }
    }
    if cur.len() >= 2 {
        out.push(cur);
    }
    out
}
