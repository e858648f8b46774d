//! `plot.svg` / `plot.png`: the run over the terrain (paper figs 5 and 6).

use super::data::{Run, P};
use super::{
    clip_polyline, de, draw_title, fmt_step, nice_step, thin, vehicle_colour, FaultMark, PlotError,
    Win, FAULT, FONT, ISOCLINE, LAND,
};
use fleet_common::geom::v2;
use fleet_world::contour::marching_squares;
use fleet_world::metrics::TrueIsocline;
use fleet_world::terrain::{Bounds, Terrain};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// Figure size (px).
pub(super) const SIZE: (u32, u32) = (1400, 1100);
const TITLE_H: u32 = 84;
/// Right column: colour bar above, legend below.
const SIDE_W: u32 = 290;
const BAR_H: u32 = 520;
const MARGIN: u32 = 20;
const X_LABELS: u32 = 60;
const Y_LABELS: u32 = 95;
/// Terrain raster columns across the window.
const COLS: usize = 300;
/// Vehicles named one by one in the legend up to this many.
const LEGEND_VEHICLES: usize = 8;

/// Everything the figure shows, in data coordinates, clipped to the window.
pub(super) struct Scene {
    win: Win,
    /// Terrain cells merged into runs along x: (rectangle, colour).
    cells: Vec<(Win, RGBColor)>,
    /// Band boundaries (contour levels), the value range and the contour lines.
    levels: Vec<f64>,
    vmin: f64,
    vmax: f64,
    has_land: bool,
    contours: Vec<Vec<P>>,
    level: f64,
    truth: Vec<Vec<P>>,
    /// (id, pieces, position at the end).
    vehicles: Vec<(usize, Vec<Vec<P>>, Option<P>)>,
    centre: Vec<Vec<P>>,
    start: Option<P>,
    polygons: Vec<Vec<P>>,
    snapshot_every: f64,
    faults: Vec<(P, String)>,
    /// Axis labels: metres, and on a grid that came in degrees, from which
    /// origin.
    x_desc: String,
    y_desc: String,
}

/// Pixel size of the map's plotting area (see `render`'s layout).
fn plot_px() -> (f64, f64) {
    let w = SIZE.0 - SIDE_W - 2 * MARGIN - Y_LABELS;
    let h = SIZE.1 - TITLE_H - 2 * MARGIN - X_LABELS;
    (w as f64, h as f64)
}

/// Lighter viridis: readable under coloured paths.
fn colormap(u: f64) -> RGBColor {
    const V: [(f64, f64, f64); 9] = [
        (68.0, 1.0, 84.0),
        (71.0, 44.0, 122.0),
        (59.0, 81.0, 139.0),
        (44.0, 113.0, 142.0),
        (33.0, 144.0, 141.0),
        (39.0, 173.0, 129.0),
        (92.0, 200.0, 99.0),
        (170.0, 220.0, 50.0),
        (253.0, 231.0, 37.0),
    ];
    let x = u.clamp(0.0, 1.0) * (V.len() - 1) as f64;
    let i = (x.floor() as usize).min(V.len() - 2);
    let f = x - i as f64;
    let (a, b) = (V[i], V[i + 1]);
    let mix = |p: f64, q: f64| {
        let c = p + (q - p) * f;
        (c + (255.0 - c) * 0.45).round() as u8
    };
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

fn closed(points: &[fleet_common::Vec2], closed: bool) -> Vec<P> {
    let mut v: Vec<P> = points.iter().map(|p| (p.x, p.y)).collect();
    if closed && v.len() > 2 {
        v.push(v[0]);
    }
    v
}

/// Bounding box accumulator.
struct BBox(Option<Win>);

impl BBox {
    fn add(&mut self, p: P) {
        if !(p.0.is_finite() && p.1.is_finite()) {
            return;
        }
        let w = self.0.get_or_insert(Win {
            x0: p.0,
            x1: p.0,
            y0: p.1,
            y1: p.1,
        });
        w.x0 = w.x0.min(p.0);
        w.x1 = w.x1.max(p.0);
        w.y0 = w.y0.min(p.1);
        w.y1 = w.y1.max(p.1);
    }
}

/// The plot window: all paths and faults, the truth near them, padded by
/// 10 % and widened to the plotting area's aspect ratio (equal scales).
fn window(run: &Run, truth: &TrueIsocline, terrain: &Terrain, faults: &[(P, String)]) -> Win {
    let mut b = BBox(None);
    run.vehicles
        .iter()
        .flat_map(|v| v.segments.iter().flatten())
        .chain(run.formation.iter().map(|f| &f.c))
        .chain(faults.iter().map(|f| &f.0))
        .for_each(|p| b.add(*p));
    let tp = truth.lines().iter().flat_map(|l| l.points.iter());
    let mut w = match b.0 {
        Some(w) => {
            let e = 0.15 * (w.x1 - w.x0).max(w.y1 - w.y0);
            let near = |p: &&fleet_common::Vec2| {
                p.x >= w.x0 - e && p.x <= w.x1 + e && p.y >= w.y0 - e && p.y <= w.y1 + e
            };
            tp.filter(near).for_each(|p| b.add((p.x, p.y)));
            b.0.unwrap_or(w)
        }
        None => {
            tp.for_each(|p| b.add((p.x, p.y)));
            let tb = terrain.bounds();
            b.0.unwrap_or(Win {
                x0: tb.min.x,
                x1: tb.max.x,
                y0: tb.min.y,
                y1: tb.max.y,
            })
        }
    };
    let ext = (w.x1 - w.x0).max(w.y1 - w.y0).max(1.0);
    let (cx, cy) = ((w.x0 + w.x1) / 2.0, (w.y0 + w.y1) / 2.0);
    let (hw, hh) = (
        ((w.x1 - w.x0).max(0.05 * ext)) * 0.6,
        ((w.y1 - w.y0).max(0.05 * ext)) * 0.6,
    );
    let (pw, ph) = plot_px();
    let scale = (hw / pw).max(hh / ph);
    w = Win {
        x0: cx - scale * pw,
        x1: cx + scale * pw,
        y0: cy - scale * ph,
        y1: cy + scale * ph,
    };
    w
}

impl Scene {
    /// Vehicle paths are thinner when there are many.
    fn path_width(&self) -> u32 {
        if self.vehicles.len() > LEGEND_VEHICLES {
            1
        } else {
            2
        }
    }

    pub(crate) fn new(
        run: &Run,
        terrain: &Terrain,
        truth: &TrueIsocline,
        faults: &[FaultMark],
    ) -> Self {
        let faults: Vec<(P, String)> = faults
            .iter()
            .filter_map(|f| {
                let at = f.at.map(|p| (p.x, p.y)).or_else(|| run.centre_at(f.t))?;
                Some((at, format!("{} {:.1} s", f.label, f.t)))
            })
            .collect();
        let win = window(run, truth, terrain, &faults);
        // Points closer than a pixel apart are not drawn.
        let eps = (win.x1 - win.x0) / plot_px().0;
        let clip_all = |lines: &mut dyn Iterator<Item = Vec<P>>| -> Vec<Vec<P>> {
            lines
                .flat_map(|l| clip_polyline(&thin(&l, eps), &win))
                .collect()
        };
        let mut s = Scene {
            win,
            cells: Vec::new(),
            levels: Vec::new(),
            vmin: 0.0,
            vmax: 1.0,
            has_land: false,
            contours: Vec::new(),
            level: truth.level,
            truth: clip_all(&mut truth.lines().iter().map(|l| closed(&l.points, l.closed))),
            vehicles: run
                .vehicles
                .iter()
                .map(|v| (v.id, clip_all(&mut v.segments.iter().cloned()), v.last))
                .collect(),
            centre: Vec::new(),
            start: run.formation.first().map(|f| f.c),
            polygons: run
                .snapshots
                .iter()
                .map(|s| {
                    let mut v = s.vertices.clone();
                    v.push(v[0]);
                    v
                })
                .flat_map(|l| clip_polyline(&l, &win))
                .collect(),
            snapshot_every: run.snapshot_every,
            faults,
            x_desc: "x (m)".into(),
            y_desc: "y (m)".into(),
        };
        if let Some(p) = terrain.tangent_plane() {
            let (lat, lon) = (p.origin_lat_deg, p.origin_lon_deg);
            let ns = if lat < 0.0 { 'S' } else { 'N' };
            let ew = if lon < 0.0 { 'W' } else { 'E' };
            s.x_desc = format!("x (m east of {:.4}°{ns} {:.4}°{ew})", lat.abs(), lon.abs());
            s.y_desc = "y (m north)".into();
        }
        let stride = run.formation.len().div_ceil(super::data::MAX_POINTS).max(1);
        let mut centre: Vec<P> = run.formation.iter().step_by(stride).map(|f| f.c).collect();
        if let Some(last) = run
            .formation
            .last()
            .filter(|_| !(run.formation.len() - 1).is_multiple_of(stride))
        {
            centre.push(last.c);
        }
        s.centre = clip_polyline(&thin(&centre, eps), &win);
        s.terrain(terrain);
        s
    }

    /// Rasterises the field over the window into bands between nice levels,
    /// and traces those levels with marching squares.
    fn terrain(&mut self, terrain: &Terrain) {
        let w = self.win;
        let dx = (w.x1 - w.x0) / COLS as f64;
        let rows = (((w.y1 - w.y0) / dx).round() as usize).max(1);
        let dy = (w.y1 - w.y0) / rows as f64;
        let mut vals = Vec::with_capacity(COLS * rows);
        for j in 0..rows {
            for i in 0..COLS {
                let p = v2(w.x0 + (i as f64 + 0.5) * dx, w.y0 + (j as f64 + 0.5) * dy);
                vals.push(terrain.value(p).filter(|v| v.is_finite()));
            }
        }
        let finite = || vals.iter().flatten().copied();
        let (lo, hi) = (
            finite().fold(f64::INFINITY, f64::min),
            finite().fold(f64::NEG_INFINITY, f64::max),
        );
        self.has_land = vals.iter().any(Option::is_none);
        if !(lo.is_finite() && hi.is_finite()) {
            self.cells.push((w, LAND));
            return;
        }
        let hi = if hi > lo { hi } else { lo + 1.0 };
        let step = nice_step(hi - lo, 10.0);
        let mut l = (lo / step).floor() * step + step;
        while l < hi {
            if l > lo {
                self.levels.push(l);
            }
            l += step;
        }
        (self.vmin, self.vmax) = (lo, hi);
        let colours: Vec<RGBColor> = (0..=self.levels.len())
            .map(|b| {
                let a = if b == 0 { lo } else { self.levels[b - 1] };
                let z = self.levels.get(b).copied().unwrap_or(hi);
                colormap(((a + z) / 2.0 - lo) / (hi - lo))
            })
            .collect();
        let band = |v: Option<f64>| v.map(|v| self.levels.partition_point(|l| *l <= v));
        for j in 0..rows {
            let row = &vals[j * COLS..(j + 1) * COLS];
            let mut i0 = 0;
            while i0 < COLS {
                let b = band(row[i0]);
                let mut i1 = i0 + 1;
                while i1 < COLS && band(row[i1]) == b {
                    i1 += 1;
                }
                let r = Win {
                    x0: w.x0 + i0 as f64 * dx,
                    x1: w.x0 + i1 as f64 * dx,
                    y0: w.y0 + j as f64 * dy,
                    y1: w.y0 + (j + 1) as f64 * dy,
                };
                self.cells.push((r, b.map_or(LAND, |b| colours[b])));
                i0 = i1;
            }
        }
        let bounds = Bounds::new(v2(w.x0, w.y0), v2(w.x1, w.y1));
        let f = |p| terrain.value(p);
        for &l in &self.levels {
            for line in marching_squares(&f, bounds, dx, l) {
                // Tiny loops are noise (rugged terrain), not contours.
                if line.points.len() >= 8 {
                    let l = thin(&closed(&line.points, line.closed), dx / 3.0);
                    self.contours.extend(clip_polyline(&l, &w));
                }
            }
        }
    }
}

pub(super) fn render<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    s: &Scene,
    title: &str,
    subtitle: &str,
) -> Result<(), PlotError> {
    root.fill(&WHITE).map_err(de)?;
    let (head, body) = root.split_vertically(TITLE_H);
    draw_title(&head, title, subtitle)?;
    let (main, side) = body.split_horizontally(SIZE.0 - SIDE_W);
    let (bar, legend) = side.split_vertically(BAR_H);
    let w = s.win;
    let mut chart = ChartBuilder::on(&main)
        .margin(MARGIN)
        .x_label_area_size(X_LABELS)
        .y_label_area_size(Y_LABELS)
        .build_cartesian_2d(w.x0..w.x1, w.y0..w.y1)
        .map_err(de)?;
    debug_assert_eq!(
        chart.plotting_area().dim_in_pixel(),
        (plot_px().0 as u32, plot_px().1 as u32)
    );
    let step = nice_step(w.x1 - w.x0, 8.0);
    let fmt = move |v: &f64| fmt_step(*v, step);
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(s.x_desc.as_str())
        .y_desc(s.y_desc.as_str())
        .label_style((FONT, 18))
        .axis_desc_style((FONT, 21))
        .x_labels(8)
        .y_labels(8)
        .x_label_formatter(&fmt)
        .y_label_formatter(&fmt)
        .draw()
        .map_err(de)?;
    let cells = s.cells.iter();
    chart
        .draw_series(cells.map(|(r, c)| Rectangle::new([(r.x0, r.y0), (r.x1, r.y1)], c.filled())))
        .map_err(de)?;
    let thin = BLACK.mix(0.3).stroke_width(1);
    let lines = |v: &[Vec<P>], st: ShapeStyle| {
        v.iter()
            .map(move |l| PathElement::new(l.clone(), st))
            .collect::<Vec<_>>()
    };
    chart.draw_series(lines(&s.contours, thin)).map_err(de)?;
    chart
        .draw_series(lines(&s.truth, ISOCLINE.stroke_width(6)))
        .map_err(de)?;
    for (k, (_, pieces, _)) in s.vehicles.iter().enumerate() {
        chart
            .draw_series(lines(
                pieces,
                vehicle_colour(k).stroke_width(s.path_width()),
            ))
            .map_err(de)?;
    }
    let poly = RGBColor(30, 30, 30).mix(0.75).stroke_width(1);
    chart.draw_series(lines(&s.polygons, poly)).map_err(de)?;
    chart
        .draw_series(lines(&s.centre, BLACK.stroke_width(3)))
        .map_err(de)?;
    let ends = s
        .vehicles
        .iter()
        .enumerate()
        .filter_map(|(k, v)| Some((k, v.2?)));
    chart
        .draw_series(ends.map(|(k, p)| {
            EmptyElement::at(p)
                + Circle::new((0, 0), 5, vehicle_colour(k).filled())
                + Circle::new((0, 0), 5, BLACK.stroke_width(1))
        }))
        .map_err(de)?;
    if let Some(p) = s.start {
        let style = TextStyle::from((FONT, 19)).pos(Pos::new(HPos::Left, VPos::Center));
        chart
            .draw_series(std::iter::once(
                EmptyElement::at(p)
                    + Circle::new((0, 0), 8, BLACK.filled())
                    + Text::new("start", (13, 0), style),
            ))
            .map_err(de)?;
    }
    draw_faults(&chart, s)?;
    draw_colour_bar(&bar, s)?;
    draw_legend(&legend, s)?;
    root.present().map_err(de)
}

type Chart<'a, DB> = ChartContext<
    'a,
    DB,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// A red ✕ at each fault with its label on a white box, to the side with
/// more room, moved down when it would overlap an earlier label.
fn draw_faults<DB: DrawingBackend>(chart: &Chart<'_, DB>, s: &Scene) -> Result<(), PlotError> {
    let area = chart.plotting_area();
    let style = TextStyle::from((FONT, 18)).color(&FAULT);
    let mut placed: Vec<(i32, i32, i32, i32)> = Vec::new();
    for (p, label) in &s.faults {
        let (px, py) = area.map_coordinate(p);
        let (tw, th) = area.estimate_text_size(label, &style).map_err(de)?;
        let (tw, th) = (tw as i32 + 10, th as i32 + 8);
        let right = p.0 < s.win.x0 + 0.7 * (s.win.x1 - s.win.x0);
        let x0 = if right { 14 } else { -14 - tw };
        let mut y0 = -th / 2;
        let overlaps = |y0: i32, b: &(i32, i32, i32, i32)| {
            px + x0 < b.2 && px + x0 + tw > b.0 && py + y0 < b.3 && py + y0 + th > b.1
        };
        while placed.iter().any(|b| overlaps(y0, b)) {
            y0 += th + 2;
        }
        placed.push((px + x0, py + y0, px + x0 + tw, py + y0 + th));
        let pos = Pos::new(HPos::Left, VPos::Center);
        chart
            .plotting_area()
            .draw(
                &(EmptyElement::at(*p)
                    + Cross::new((0, 0), 9, FAULT.stroke_width(4))
                    + Rectangle::new([(x0, y0), (x0 + tw, y0 + th)], WHITE.mix(0.85).filled())
                    + Rectangle::new([(x0, y0), (x0 + tw, y0 + th)], FAULT.stroke_width(1))
                    + Text::new(label.clone(), (x0 + 5, y0 + th / 2), style.pos(pos))),
            )
            .map_err(de)?;
    }
    Ok(())
}

fn draw_colour_bar<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    s: &Scene,
) -> Result<(), PlotError> {
    const BAR_W: u32 = 42;
    const LABELS: u32 = 110;
    let mut cb = ChartBuilder::on(area)
        .margin_top(MARGIN)
        .margin_bottom(20)
        .margin_left(62)
        .margin_right(SIDE_W - 62 - BAR_W - LABELS)
        .right_y_label_area_size(LABELS)
        .build_cartesian_2d(0.0..1.0, s.vmin..s.vmax)
        .map_err(de)?;
    let step = nice_step(s.vmax - s.vmin, 10.0);
    let fmt = move |v: &f64| fmt_step(*v, step);
    cb.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_labels(12)
        .set_all_tick_mark_size(6)
        .y_label_formatter(&fmt)
        .label_style((FONT, 17))
        .axis_desc_style((FONT, 19))
        .y_desc("field value (m)")
        .draw()
        .map_err(de)?;
    let mut edges = vec![s.vmin];
    edges.extend(&s.levels);
    edges.push(s.vmax);
    let n = edges.len() - 1;
    cb.draw_series((0..n).map(|b| {
        let c = colormap(((edges[b] + edges[b + 1]) / 2.0 - s.vmin) / (s.vmax - s.vmin));
        Rectangle::new([(0.0, edges[b]), (1.0, edges[b + 1])], c.filled())
    }))
    .map_err(de)?;
    cb.draw_series(
        s.levels
            .iter()
            .map(|l| PathElement::new(vec![(0.0, *l), (1.0, *l)], BLACK.mix(0.3))),
    )
    .map_err(de)?;
    cb.draw_series(std::iter::once(Rectangle::new(
        [(0.0, s.vmin), (1.0, s.vmax)],
        BLACK,
    )))
    .map_err(de)?;
    if s.level > s.vmin && s.level < s.vmax {
        let l = s.level;
        let style = TextStyle::from((FONT, 17)).pos(Pos::new(HPos::Right, VPos::Center));
        cb.draw_series(std::iter::once(
            EmptyElement::at((0.0, l))
                + PathElement::new(vec![(-8, 0), (BAR_W as i32, 0)], ISOCLINE.stroke_width(4))
                + Text::new(format!("{l}"), (-11, 0), style),
        ))
        .map_err(de)?;
    }
    Ok(())
}

/// The legend, drawn by hand below the colour bar (outside the map).
fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    s: &Scene,
) -> Result<(), PlotError> {
    enum Key {
        Line(ShapeStyle),
        Polygon,
        Disk,
        Cross,
        Patch(RGBColor),
    }
    let mut keys = vec![
        (
            Key::Line(ISOCLINE.stroke_width(6)),
            format!("true isocline, level {}", s.level),
        ),
        (
            Key::Line(BLACK.stroke_width(3)),
            "formation centre".to_string(),
        ),
    ];
    let nv = s.vehicles.len();
    for (k, (id, _, _)) in s.vehicles.iter().enumerate().take(LEGEND_VEHICLES) {
        keys.push((
            Key::Line(vehicle_colour(k).stroke_width(s.path_width())),
            format!("vehicle-{id}"),
        ));
    }
    if nv > LEGEND_VEHICLES {
        keys.push((
            Key::Line(vehicle_colour(LEGEND_VEHICLES).stroke_width(s.path_width())),
            format!("… {} more vehicles", nv - LEGEND_VEHICLES),
        ));
    }
    keys.push((
        Key::Polygon,
        format!("formation every {:.0} s", s.snapshot_every),
    ));
    keys.push((Key::Disk, "start".to_string()));
    if !s.faults.is_empty() {
        keys.push((Key::Cross, "fault".to_string()));
    }
    if s.has_land {
        keys.push((Key::Patch(LAND), "land / no data".to_string()));
    }
    keys.push((
        Key::Line(BLACK.mix(0.3).stroke_width(1)),
        "terrain contours".to_string(),
    ));
    let style = TextStyle::from((FONT, 17)).pos(Pos::new(HPos::Left, VPos::Center));
    let (x, mut y) = (28, 16);
    for (key, text) in keys {
        let at = EmptyElement::at((x, y));
        let res = match key {
            Key::Line(st) => area.draw(&(at + PathElement::new(vec![(0, 0), (34, 0)], st))),
            Key::Polygon => {
                let pts: Vec<(i32, i32)> = (0..=5)
                    .map(|k| {
                        let a =
                            std::f64::consts::TAU * k as f64 / 5.0 - std::f64::consts::FRAC_PI_2;
                        (17 + (11.0 * a.cos()) as i32, (11.0 * a.sin()) as i32)
                    })
                    .collect();
                area.draw(&(at + PathElement::new(pts, RGBColor(30, 30, 30).stroke_width(1))))
            }
            Key::Disk => area.draw(&(at + Circle::new((17, 0), 8, BLACK.filled()))),
            Key::Cross => area.draw(&(at + Cross::new((17, 0), 9, FAULT.stroke_width(4)))),
            Key::Patch(c) => area.draw(&(at + Rectangle::new([(5, -9), (29, 9)], c.filled()))),
        };
        res.map_err(de)?;
        area.draw(&Text::new(text, (x + 44, y), style.clone()))
            .map_err(de)?;
        y += 26;
    }
    Ok(())
}
