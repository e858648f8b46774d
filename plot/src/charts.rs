//! A campaign's figures, as SVG text: a figure against an axis of settings
//! with its 95 % interval ([`bands_svg`]), a heat map over two axes
//! ([`heatmap_svg`]), and grouped bars ([`bars_svg`]). They take plain
//! numbers, so that any campaign (a sweep, a comparison, a survey's) draws
//! through them; the data's meaning stays with the caller.

use super::{de, ensure_font, PlotError, FONT};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// The series' colours, in order (Tableau 10).
const COLOURS: [RGBColor; 8] = [
    RGBColor(0x4e, 0x79, 0xa7),
    RGBColor(0xf2, 0x8e, 0x2b),
    RGBColor(0xe1, 0x57, 0x59),
    RGBColor(0x76, 0xb7, 0xb2),
    RGBColor(0x59, 0xa1, 0x4f),
    RGBColor(0xb0, 0x7a, 0xa1),
    RGBColor(0xed, 0xc9, 0x48),
    RGBColor(0x9c, 0x75, 0x5f),
];

fn colour(j: usize) -> RGBColor {
    COLOURS[j % COLOURS.len()]
}

/// One value of a series: the mean and its 95 % interval (when there is
/// one), over `n` runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Point {
    pub mean: f64,
    pub ci95: Option<(f64, f64)>,
    pub n: usize,
}

/// A named series over the x labels (`None` where no run has the figure).
#[derive(Debug, Clone, PartialEq)]
pub struct Band {
    pub label: String,
    pub points: Vec<Option<Point>>,
}

/// A number for an axis or a label: four decimals, or scientific notation
/// for the very small and the very large.
pub fn fmt(v: f64) -> String {
    if v != 0.0 && (v.abs() < 1e-3 || v.abs() >= 1e5) {
        format!("{v:.2e}")
    } else {
        format!("{v:.4}")
    }
}

/// Draws into an SVG held in memory.
fn svg_of(
    size: (u32, u32),
    draw: impl FnOnce(DrawingArea<SVGBackend, plotters::coord::Shift>) -> Result<(), PlotError>,
) -> Result<String, PlotError> {
    ensure_font()?;
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, size).into_drawing_area();
        root.fill(&WHITE).map_err(de)?;
        draw(root.clone())?;
        root.present().map_err(de)?;
    }
    Ok(out)
}

/// The y range of every mean and interval end, padded by 5 %; `None` when
/// no series has a finite value.
fn y_range(series: &[Band]) -> Option<(f64, f64)> {
    let vals = series
        .iter()
        .flat_map(|b| b.points.iter().flatten())
        .flat_map(|p| {
            let (lo, hi) = p.ci95.unwrap_or((p.mean, p.mean));
            [p.mean, lo, hi]
        })
        .filter(|v| v.is_finite());
    let (mut lo, mut hi) = vals.fold((f64::MAX, f64::MIN), |(a, b), v| (a.min(v), b.max(v)));
    if lo > hi {
        return None;
    }
    if hi - lo < 1e-12 * hi.abs().max(1.0) {
        lo -= 0.5 * lo.abs().max(1e-9);
        hi += 0.5 * hi.abs().max(1e-9);
    }
    let pad = 0.05 * (hi - lo);
    Some((lo - pad, hi + pad))
}

/// Each series' means against the x labels, joined by a line, with their
/// 95 % intervals as error bars (each series shifted a little so that the
/// intervals do not hide each other), a legend, and a note under the plot.
pub fn bands_svg(
    title: &str,
    x_labels: &[String],
    y_label: &str,
    series: &[Band],
    note: &str,
) -> Result<String, PlotError> {
    svg_of((760, 440), |root| {
        let Some((lo, hi)) = y_range(series) else {
            let style = TextStyle::from((FONT, 16)).pos(Pos::new(HPos::Left, VPos::Top));
            root.draw(&Text::new(title.to_string(), (20, 12), style.clone()))
                .map_err(de)?;
            return root
                .draw(&Text::new("no run has this figure", (20, 60), style))
                .map_err(de);
        };
        let n = x_labels.len().max(1);
        let mut chart = ChartBuilder::on(&root)
            .caption(title, (FONT, 16))
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(70)
            .right_y_label_area_size(if series.iter().any(|b| !b.label.is_empty()) {
                170
            } else {
                0
            })
            .build_cartesian_2d(-0.5f64..n as f64 - 0.5, lo..hi)
            .map_err(de)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(n)
            .x_label_formatter(&|x| {
                let i = x.round();
                match (i - x).abs() < 1e-6 && i >= 0.0 {
                    true => x_labels.get(i as usize).cloned().unwrap_or_default(),
                    false => String::new(),
                }
            })
            .y_desc(y_label)
            .y_label_formatter(&|v| fmt(*v))
            .label_style((FONT, 12))
            .draw()
            .map_err(de)?;
        let ns = series.len().max(1) as f64;
        for (j, band) in series.iter().enumerate() {
            let c = colour(j);
            let dx = (j as f64 - (ns - 1.0) / 2.0) * 0.04;
            let pts: Vec<(f64, Point)> = band
                .points
                .iter()
                .enumerate()
                .filter_map(|(i, p)| p.map(|p| (i as f64 + dx, p)))
                .collect();
            let line = chart
                .draw_series(LineSeries::new(pts.iter().map(|(x, p)| (*x, p.mean)), c))
                .map_err(de)?;
            if !band.label.is_empty() {
                line.label(band.label.clone()).legend(move |(x, y)| {
                    Rectangle::new([(x, y - 5), (x + 10, y + 5)], c.filled())
                });
            }
            chart
                .draw_series(pts.iter().filter_map(|(x, p)| {
                    p.ci95
                        .map(|(a, b)| ErrorBar::new_vertical(*x, a, p.mean, b, c.filled(), 8))
                }))
                .map_err(de)?;
            chart
                .draw_series(
                    pts.iter()
                        .map(|(x, p)| Circle::new((*x, p.mean), 3, c.filled())),
                )
                .map_err(de)?;
        }
        if series.iter().any(|b| !b.label.is_empty()) {
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .label_font((FONT, 12))
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK.mix(0.3))
                .draw()
                .map_err(de)?;
        }
        let (_, h) = root.dim_in_pixel();
        let style = TextStyle::from((FONT, 11)).pos(Pos::new(HPos::Left, VPos::Bottom));
        root.draw(&Text::new(note.to_string(), (80, h as i32 - 2), style))
            .map_err(de)
    })
}

/// One value per cell of `x_labels` (across) × `y_labels` (down), shaded
/// from light (low) to dark blue (high), each cell's value written in it
/// (`values[y][x]`, `None` for a cell without a figure, shown grey).
pub fn heatmap_svg(
    title: &str,
    x_labels: &[String],
    y_labels: &[String],
    values: &[Vec<Option<f64>>],
    cell_text: impl Fn(f64) -> String,
) -> Result<String, PlotError> {
    let (nx, ny) = (x_labels.len().max(1), y_labels.len().max(1));
    let cell_w = (560.0 / nx as f64).min(120.0);
    let cell_h = (360.0 / ny as f64).min(60.0);
    let size = (
        (170.0 + cell_w * nx as f64) as u32,
        (130.0 + cell_h * ny as f64) as u32,
    );
    let (lo, hi) = values
        .iter()
        .flatten()
        .flatten()
        .fold((f64::MAX, f64::MIN), |(a, b), v| (a.min(*v), b.max(*v)));
    svg_of(size, |root| {
        let mut chart = ChartBuilder::on(&root)
            .caption(title, (FONT, 15))
            .margin(12)
            .x_label_area_size(30)
            .y_label_area_size(110)
            .build_cartesian_2d(0f64..nx as f64, ny as f64..0f64)
            .map_err(de)?;
        let label = |labels: &[String], v: f64| {
            let i = v - 0.5;
            match (i - i.round()).abs() < 1e-6 && i >= 0.0 {
                true => labels.get(i.round() as usize).cloned().unwrap_or_default(),
                false => String::new(),
            }
        };
        chart
            .configure_mesh()
            .disable_mesh()
            .x_labels(2 * nx + 1)
            .y_labels(2 * ny + 1)
            .x_label_formatter(&|x| label(x_labels, *x))
            .y_label_formatter(&|y| label(y_labels, *y))
            .label_style((FONT, 12))
            .draw()
            .map_err(de)?;
        for (j, row) in values.iter().enumerate() {
            for (i, v) in row.iter().enumerate() {
                let (x, y) = (i as f64, j as f64);
                let t = v.map(|m| if hi > lo { (m - lo) / (hi - lo) } else { 0.5 });
                let fill = match t {
                    // Low is light, high is dark blue.
                    Some(t) => RGBColor(
                        (240.0 - 190.0 * t) as u8,
                        (245.0 - 150.0 * t) as u8,
                        (255.0 - 80.0 * t) as u8,
                    ),
                    None => RGBColor(0xee, 0xee, 0xee),
                };
                chart
                    .draw_series([Rectangle::new([(x, y), (x + 1.0, y + 1.0)], fill.filled())])
                    .map_err(de)?;
                let ink = if t.is_some_and(|t| t > 0.6) {
                    WHITE
                } else {
                    BLACK
                };
                let text = v.map(&cell_text).unwrap_or_else(|| "—".into());
                let style = TextStyle::from((FONT, 12))
                    .color(&ink)
                    .pos(Pos::new(HPos::Center, VPos::Center));
                chart
                    .draw_series([Text::new(text, (x + 0.5, y + 0.5), style)])
                    .map_err(de)?;
            }
        }
        Ok(())
    })
}

/// Grouped bars: for each group (a scenario, say) one bar per series (a
/// method), its value written above it, and a legend of the series.
pub fn bars_svg(
    title: &str,
    groups: &[String],
    series: &[(String, Vec<Option<f64>>)],
    y_label: &str,
) -> Result<String, PlotError> {
    let vmax = series
        .iter()
        .flat_map(|(_, v)| v.iter().flatten())
        .fold(1.0f64, |a, b| a.max(*b))
        * 1.15;
    let (ng, ns) = (groups.len().max(1), series.len().max(1));
    svg_of((900, 440), |root| {
        let mut chart = ChartBuilder::on(&root)
            .caption(title, (FONT, 15))
            .margin(12)
            .x_label_area_size(30)
            .y_label_area_size(60)
            .build_cartesian_2d(0f64..ng as f64, 0f64..vmax)
            .map_err(de)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(2 * ng + 1)
            .x_label_formatter(&|x| {
                let i = x - 0.5;
                match (i - i.round()).abs() < 1e-6 && i >= 0.0 {
                    true => groups.get(i.round() as usize).cloned().unwrap_or_default(),
                    false => String::new(),
                }
            })
            .y_desc(y_label)
            .label_style((FONT, 12))
            .draw()
            .map_err(de)?;
        let bar = 0.8 / ns as f64;
        for (j, (name, values)) in series.iter().enumerate() {
            let c = colour(j);
            let bars = values.iter().enumerate().filter_map(|(g, v)| {
                let x0 = g as f64 + 0.1 + bar * j as f64;
                v.map(|v| Rectangle::new([(x0, 0.0), (x0 + 0.9 * bar, v)], c.filled()))
            });
            chart
                .draw_series(bars)
                .map_err(de)?
                .label(name.clone())
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 10, y + 5)], c.filled()));
            let style = TextStyle::from((FONT, 10)).pos(Pos::new(HPos::Center, VPos::Bottom));
            let labels = values.iter().enumerate().filter_map(|(g, v)| {
                let x = g as f64 + 0.1 + bar * (j as f64 + 0.45);
                v.map(|v| Text::new(format!("{v:.2}"), (x, v), style.clone()))
            });
            chart.draw_series(labels).map_err(de)?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .label_font((FONT, 12))
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK.mix(0.3))
            .draw()
            .map_err(de)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(mean: f64) -> Option<Point> {
        Some(Point {
            mean,
            ci95: Some((mean - 0.1, mean + 0.1)),
            n: 20,
        })
    }

    /// Every chart is an SVG document that names what it shows.
    #[test]
    fn charts_are_svg_with_their_labels() {
        let xs = vec!["20".to_string(), "40".to_string(), "80".to_string()];
        let bands = vec![
            Band {
                label: "strategy = sigmoid".into(),
                points: vec![p(1.0), None, p(1.5)],
            },
            Band {
                label: "strategy = lookahead".into(),
                points: vec![p(2.0), p(2.5), p(3.0)],
            },
        ];
        let svg = bands_svg("rms against beta1", &xs, "rms", &bands, "95 % intervals").unwrap();
        assert!(svg.starts_with("<svg"), "{}", &svg[..80]);
        for s in [
            "rms against beta1",
            "strategy = lookahead",
            "95 % intervals",
            "40",
        ] {
            assert!(svg.contains(s), "bands lack {s:?}");
        }
        let empty = bands_svg("nothing", &xs, "rms", &[], "").unwrap();
        assert!(empty.contains("no run has this figure"));
        let values = vec![vec![Some(0.01), None], vec![Some(0.02), Some(0.03)]];
        let ys = vec!["a".to_string(), "b".to_string()];
        let heat = heatmap_svg("heat", &xs[..2], &ys, &values, |m| {
            format!("{:.2}", 100.0 * m)
        })
        .unwrap();
        for s in ["heat", "1.00", "3.00", "—"] {
            assert!(heat.contains(s), "the heat map lacks {s:?}");
        }
        let bars = bars_svg(
            "RMS",
            &["short-fig5a".to_string()],
            &[("gradient-kf".to_string(), vec![Some(2.5)])],
            "% of r_P",
        )
        .unwrap();
        for s in ["short-fig5a", "gradient-kf", "2.50"] {
            assert!(bars.contains(s), "the bars lack {s:?}");
        }
    }
}
