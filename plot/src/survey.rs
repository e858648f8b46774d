//! A survey's `map.png`: four panels over the map's cells, the truth, the
//! reconstruction, their difference, and the vehicles' tracks with the
//! charted and the true isolines.

use super::{de, ensure_font, raster, PlotError, FONT, FONT_DATA};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// A grid of values to shade: rows from the north, `None` not drawn.
#[derive(Debug, Clone, PartialEq)]
pub struct Raster {
    pub ncols: usize,
    pub nrows: usize,
    pub values: Vec<Option<f64>>,
}

/// What `map.png` shows, every position in the map's own units (its
/// extent `[west, south, east, north]`).
#[derive(Debug, Clone, PartialEq)]
pub struct SurveyFigure {
    pub title: String,
    pub extent: [f64; 4],
    pub truth: Raster,
    pub map: Raster,
    pub error: Raster,
    /// Each vehicle's track.
    pub tracks: Vec<Vec<[f64; 2]>>,
    /// The charted isolines, and the true ones.
    pub charted: Vec<Vec<[f64; 2]>>,
    pub true_lines: Vec<Vec<[f64; 2]>>,
}

/// The figure's size, pixels.
const SIZE: (u32, u32) = (1400, 1250);
/// At most this many blocks across or down a panel: larger grids are shown
/// by the mean of each block.
const BLOCKS: usize = 220;

/// Writes `fig` as the PNG `path`.
pub fn survey_png(path: &Path, fig: &SurveyFigure) -> Result<(), PlotError> {
    ensure_font()?;
    let backend = raster::Png::new(path, SIZE, FONT_DATA)
        .map_err(|e| PlotError::Draw(format!("the embedded font: {e}")))?;
    let root = backend.into_drawing_area();
    root.fill(&WHITE).map_err(de)?;
    let (head, body) = root.split_vertically(50);
    head.draw(&Text::new(
        fig.title.clone(),
        (20, 12),
        TextStyle::from((FONT, 26)),
    ))
    .map_err(de)?;
    let panels = body.split_evenly((2, 2));
    let range = value_range(&fig.truth);
    shade(&panels[0], fig, &fig.truth, "truth", range, sequential)?;
    shade(
        &panels[1],
        fig,
        &fig.map,
        "reconstruction",
        range,
        sequential,
    )?;
    let e = error_range(&fig.error);
    shade(
        &panels[2],
        fig,
        &fig.error,
        "error (map − truth)",
        (-e, e),
        diverging,
    )?;
    tracks(&panels[3], fig)?;
    root.present().map_err(de)
}

fn value_range(r: &Raster) -> (f64, f64) {
    let (lo, hi) = r
        .values
        .iter()
        .flatten()
        .fold((f64::MAX, f64::MIN), |(a, b), v| (a.min(*v), b.max(*v)));
    if lo < hi {
        (lo, hi)
    } else {
        (lo - 1.0, lo + 1.0)
    }
}

/// The error scale: ± its 95th percentile of |error|.
fn error_range(r: &Raster) -> f64 {
    let mut v: Vec<f64> = r.values.iter().flatten().map(|e| e.abs()).collect();
    if v.is_empty() {
        return 1.0;
    }
    v.sort_by(f64::total_cmp);
    v[((v.len() as f64 * 0.95) as usize).min(v.len() - 1)].max(1e-12)
}

fn sequential(u: f64) -> RGBColor {
    let u = u.clamp(0.0, 1.0);
    // Deep to shallow: dark blue to pale yellow.
    let (a, b) = ((20.0, 40.0, 110.0), (250.0, 240.0, 170.0));
    let m = |p: f64, q: f64| (p + (q - p) * u).round() as u8;
    RGBColor(m(a.0, b.0), m(a.1, b.1), m(a.2, b.2))
}

fn diverging(u: f64) -> RGBColor {
    let u = u.clamp(0.0, 1.0) * 2.0 - 1.0;
    let w = 255.0;
    let (r, g, b) = if u < 0.0 {
        (w + u * 200.0, w + u * 150.0, w)
    } else {
        (w, w - u * 150.0, w - u * 200.0)
    };
    RGBColor(r as u8, g as u8, b as u8)
}

/// A chart of the map's extent in `area`, captioned.
fn chart<'a, DB: DrawingBackend + 'a>(
    area: &'a DrawingArea<DB, Shift>,
    fig: &SurveyFigure,
    caption: &str,
) -> Result<
    ChartContext<
        'a,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    PlotError,
> {
    let [w, s, e, n] = fig.extent;
    let mut c = ChartBuilder::on(area)
        .caption(caption, (FONT, 20))
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(60)
        .build_cartesian_2d(w..e, s..n)
        .map_err(de)?;
    c.configure_mesh()
        .disable_mesh()
        .x_labels(5)
        .y_labels(5)
        .label_style((FONT, 12))
        .draw()
        .map_err(de)?;
    Ok(c)
}

/// One raster shaded by `colour` over `range`, in blocks.
fn shade<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    fig: &SurveyFigure,
    r: &Raster,
    caption: &str,
    (lo, hi): (f64, f64),
    colour: fn(f64) -> RGBColor,
) -> Result<(), PlotError> {
    let mut c = chart(area, fig, caption)?;
    let [w, s, e, n] = fig.extent;
    let step = r.ncols.max(r.nrows).div_ceil(BLOCKS).max(1);
    let (cw, ch) = ((e - w) / r.ncols as f64, (n - s) / r.nrows as f64);
    let mut cells = Vec::new();
    for row in (0..r.nrows).step_by(step) {
        for col in (0..r.ncols).step_by(step) {
            let (mut sum, mut k) = (0.0, 0usize);
            for rr in row..(row + step).min(r.nrows) {
                for cc in col..(col + step).min(r.ncols) {
                    if let Some(v) = r.values[rr * r.ncols + cc] {
                        sum += v;
                        k += 1;
                    }
                }
            }
            if k == 0 {
                continue;
            }
            let u = (sum / k as f64 - lo) / (hi - lo);
            let x0 = w + col as f64 * cw;
            let y1 = n - row as f64 * ch;
            let x1 = (x0 + step as f64 * cw).min(e);
            let y0 = (y1 - step as f64 * ch).max(s);
            cells.push(Rectangle::new([(x0, y0), (x1, y1)], colour(u).filled()));
        }
    }
    c.draw_series(cells).map_err(de)?;
    Ok(())
}

/// The vehicles' tracks, the true isolines (grey) and the charted ones
/// (red).
fn tracks<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    fig: &SurveyFigure,
) -> Result<(), PlotError> {
    let mut c = chart(area, fig, "tracks, charted (red) and true (grey) isolines")?;
    let thin = |l: &[[f64; 2]]| -> Vec<(f64, f64)> {
        let step = l.len().div_ceil(4000).max(1);
        l.iter().step_by(step).map(|p| (p[0], p[1])).collect()
    };
    for (k, t) in fig.tracks.iter().enumerate() {
        let col = Palette99::pick(k).mix(0.6);
        c.draw_series(LineSeries::new(thin(t), col)).map_err(de)?;
    }
    for l in &fig.true_lines {
        c.draw_series(LineSeries::new(
            thin(l),
            RGBColor(120, 120, 120).stroke_width(2),
        ))
        .map_err(de)?;
    }
    for l in &fig.charted {
        c.draw_series(LineSeries::new(
            thin(l),
            RGBColor(200, 30, 30).stroke_width(1),
        ))
        .map_err(de)?;
    }
    Ok(())
}
