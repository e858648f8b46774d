//! `tracking.svg`: the centre's distance to the true isocline and the
//! relative radius error against time, two stacked panels, with the phases
//! (shaded, dotted lines at changes, labelled) and the faults (red lines).

use super::data::{FormationRow, Run, P};
use super::{de, draw_title, fmt_step, nice_step, FaultMark, PlotError, FAULT, FONT};
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// Figure size (px).
pub(super) const SIZE: (u32, u32) = (1400, 900);
const TITLE_H: u32 = 84;

fn phase_name(p: u32) -> &'static str {
    match p {
        1 => "forming",
        2 => "keeping",
        3 => "holding",
        _ => "unknown",
    }
}

fn phase_fill(p: u32) -> Option<RGBColor> {
    match p {
        1 => Some(RGBColor(255, 240, 200)),
        3 => Some(RGBColor(228, 228, 228)),
        0 => Some(RGBColor(240, 240, 250)),
        _ => None,
    }
}

/// Runs of constant phase: (start, end, phase).
fn phases(rows: &[FormationRow]) -> Vec<(f64, f64, u32)> {
    let mut out: Vec<(f64, f64, u32)> = Vec::new();
    for r in rows {
        match out.last_mut() {
            Some(last) if last.2 == r.phase => last.1 = r.t,
            Some(last) => {
                last.1 = r.t;
                out.push((r.t, r.t, r.phase));
            }
            None => out.push((r.t, r.t, r.phase)),
        }
    }
    out
}

/// The `q` quantile of the finite values.
fn quantile(v: impl Iterator<Item = f64>, q: f64) -> Option<f64> {
    let mut v: Vec<f64> = v.filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    Some(v[((q * (v.len() - 1) as f64).round() as usize).min(v.len() - 1)])
}

/// Three significant digits.
fn sig3(v: f64) -> String {
    let d = (2.0 - v.abs().log10().floor()).clamp(0.0, 9.0) as usize;
    format!("{v:.d$}")
}

/// One panel's content.
struct Panel<'a> {
    y_desc: &'a str,
    y: (f64, f64),
    series: Vec<P>,
    colour: RGBColor,
    /// Horizontal reference line: (value, label).
    reference: Option<(f64, String)>,
    /// Phase and fault labels at the top (upper panel only).
    labels: bool,
    x_desc: bool,
}

pub(super) fn render<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    run: &Run,
    faults: &[FaultMark],
    title: &str,
    subtitle: &str,
) -> Result<(), PlotError> {
    root.fill(&WHITE).map_err(de)?;
    let (head, body) = root.split_vertically(TITLE_H);
    draw_title(&head, title, subtitle)?;
    let (top, bottom) = body.split_vertically((SIZE.1 - TITLE_H) / 2);
    let rows = &run.formation;
    let (t0, mut t1) = match (rows.first(), rows.last()) {
        (Some(a), Some(b)) => (a.t, b.t),
        _ => (0.0, 1.0),
    };
    if t1 <= t0 {
        t1 = t0 + 1.0;
    }
    let stride = rows.len().div_ceil(super::data::MAX_POINTS).max(1);
    let r = run.radius();
    // Distance: the scale is set by the tracking after first contact (or
    // while keeping); the approach from far away is clipped at the top.
    let contact = run.first_contact();
    let after = |f: &&FormationRow| contact.map_or(f.phase == 2, |c| f.t >= c);
    let d_hi = quantile(rows.iter().filter(after).map(|f| f.distance), 0.99)
        .or_else(|| quantile(rows.iter().map(|f| f.distance), 0.99))
        .unwrap_or(1.0);
    let d_top = (1.25 * d_hi).max(r.map_or(0.0, |r| 0.08 * r)).max(1e-6);
    // Radius error in % of r_P, scaled by the formation after forming.
    let shaped = |f: &&FormationRow| f.phase != 1;
    let re = |f: &FormationRow| 100.0 * f.radius_error;
    let e_hi = quantile(rows.iter().filter(shaped).map(re), 0.99)
        .or_else(|| quantile(rows.iter().map(re), 0.99))
        .unwrap_or(1.0);
    let e_lo = quantile(rows.iter().filter(shaped).map(re), 0.01).unwrap_or(0.0);
    let ph = phases(rows);
    let upper = Panel {
        y_desc: "centre's distance to the isocline (m)",
        y: (0.0, d_top),
        series: rows
            .iter()
            .step_by(stride)
            .map(|f| (f.t, f.distance))
            .collect(),
        colour: BLACK,
        reference: r.map(|r| {
            (
                0.05 * r,
                format!("contact: 5 % of r_P = {}", sig3(0.05 * r)),
            )
        }),
        labels: true,
        x_desc: false,
    };
    panel(&top, &upper, (t0, t1), &ph, faults, contact)?;
    let lower = Panel {
        y_desc: "radius error (% of r_P)",
        y: ((1.25 * e_lo).min(0.0), (1.25 * e_hi).max(2.5)),
        series: rows.iter().step_by(stride).map(|f| (f.t, re(f))).collect(),
        colour: RGBColor(31, 119, 180),
        reference: Some((2.0, "2 %: re-formed".to_string())),
        labels: false,
        x_desc: true,
    };
    panel(&bottom, &lower, (t0, t1), &ph, faults, None)?;
    root.present().map_err(de)
}

fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    p: &Panel<'_>,
    (t0, t1): (f64, f64),
    phases: &[(f64, f64, u32)],
    faults: &[FaultMark],
    contact: Option<f64>,
) -> Result<(), PlotError> {
    let (y0, y1) = p.y;
    let mut chart = ChartBuilder::on(area)
        .margin_top(14)
        .margin_bottom(6)
        .margin_left(20)
        .margin_right(30)
        .x_label_area_size(if p.x_desc { 60 } else { 36 })
        .y_label_area_size(100)
        .build_cartesian_2d(t0..t1, y0..y1)
        .map_err(de)?;
    for (a, b, ph) in phases {
        if let Some(c) = phase_fill(*ph) {
            let rect = Rectangle::new([(*a, y0), (*b, y1)], c.filled());
            chart.plotting_area().draw(&rect).map_err(de)?;
        }
    }
    let (xs, ys) = (nice_step(t1 - t0, 10.0), nice_step(y1 - y0, 6.0));
    let fx = move |v: &f64| fmt_step(*v, xs);
    let fy = move |v: &f64| fmt_step(*v, ys);
    let mut mesh = chart.configure_mesh();
    mesh.light_line_style(WHITE.mix(0.0))
        .x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .bold_line_style(BLACK.mix(0.12))
        .label_style((FONT, 17))
        .axis_desc_style((FONT, 19))
        .y_desc(p.y_desc)
        .y_labels(6);
    if p.x_desc {
        mesh.x_desc("time (s)");
    }
    mesh.draw().map_err(de)?;
    let dotted = BLACK.mix(0.7).stroke_width(1);
    let vline = |t: f64, st: ShapeStyle| DashedPathElement::new(vec![(t, y0), (t, y1)], 4, 4, st);
    for (a, _, _) in phases.iter().skip(1) {
        chart.plotting_area().draw(&vline(*a, dotted)).map_err(de)?;
    }
    if let Some(c) = contact {
        let st = RGBColor(44, 160, 44).stroke_width(2);
        chart.plotting_area().draw(&vline(c, st)).map_err(de)?;
    }
    for f in faults {
        let l = PathElement::new(vec![(f.t, y0), (f.t, y1)], FAULT.stroke_width(2));
        chart.plotting_area().draw(&l).map_err(de)?;
    }
    if let Some((v, label)) = &p.reference {
        if *v > y0 && *v < y1 {
            let st = BLACK.mix(0.55).stroke_width(1);
            let l = DashedPathElement::new(vec![(t0, *v), (t1, *v)], 10, 6, st);
            chart.plotting_area().draw(&l).map_err(de)?;
            let style = TextStyle::from((FONT, 15))
                .color(&RGBColor(80, 80, 80))
                .pos(Pos::new(HPos::Right, VPos::Bottom));
            let text = EmptyElement::at((t1, *v)) + Text::new(label.clone(), (-6, -3), style);
            chart.plotting_area().draw(&text).map_err(de)?;
        }
    }
    // The series, broken where it is not finite and held inside the panel.
    let mut pieces: Vec<Vec<P>> = vec![Vec::new()];
    let mut clipped = false;
    for &(t, v) in &p.series {
        if v.is_finite() {
            clipped |= v > y1 || v < y0;
            pieces.last_mut().expect("piece").push((t, v.clamp(y0, y1)));
        } else if !pieces.last().expect("piece").is_empty() {
            pieces.push(Vec::new());
        }
    }
    let st = p.colour.stroke_width(2);
    chart
        .draw_series(
            pieces
                .into_iter()
                .filter(|l| l.len() >= 2)
                .map(|l| PathElement::new(l, st)),
        )
        .map_err(de)?;
    if clipped {
        let style = TextStyle::from((FONT, 15))
            .color(&RGBColor(100, 100, 100))
            .pos(Pos::new(HPos::Right, VPos::Top));
        let note = format!("axis clipped at {}", sig3(y1));
        let text = EmptyElement::at((t1, y1)) + Text::new(note, (-6, 4), style);
        chart.plotting_area().draw(&text).map_err(de)?;
    }
    if p.labels {
        top_labels(&chart, phases, faults, contact, (t1, y1))?;
    }
    Ok(())
}

type Chart<'a, DB> = ChartContext<
    'a,
    DB,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// Labels at the top of the panel next to their vertical lines, in rows so
/// that they do not overlap (a label with no free row is left out).
fn top_labels<DB: DrawingBackend>(
    chart: &Chart<'_, DB>,
    phases: &[(f64, f64, u32)],
    faults: &[FaultMark],
    contact: Option<f64>,
    (t1, y1): (f64, f64),
) -> Result<(), PlotError> {
    let area = chart.plotting_area();
    let mut labels: Vec<(f64, String, RGBColor)> = phases
        .iter()
        .map(|(a, _, ph)| (*a, phase_name(*ph).to_string(), BLACK))
        .collect();
    if let Some(c) = contact {
        labels.push((c, format!("first contact {c:.1} s"), RGBColor(30, 120, 30)));
    }
    for f in faults {
        labels.push((f.t, format!("{} {:.1} s", f.label, f.t), FAULT));
    }
    labels.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (right_px, _) = area.map_coordinate(&(t1, y1));
    const ROWS: usize = 4;
    let mut row_end = [i32::MIN; ROWS];
    for (t, text, colour) in labels {
        let style = TextStyle::from((FONT, 16)).color(&colour);
        let (w, _) = area.estimate_text_size(&text, &style).map_err(de)?;
        let (x, _) = area.map_coordinate(&(t, y1));
        // Left of the line when there is no room on its right.
        let left = x + 4 + w as i32 > right_px;
        let (x0, x1) = if left {
            (x - 4 - w as i32, x - 4)
        } else {
            (x + 4, x + 4 + w as i32)
        };
        let Some(row) = (0..ROWS).find(|&k| row_end[k] + 6 < x0) else {
            continue;
        };
        row_end[row] = x1;
        let h = if left { HPos::Right } else { HPos::Left };
        let dx = if left { -4 } else { 4 };
        let style = style.pos(Pos::new(h, VPos::Top));
        let label = EmptyElement::at((t, y1)) + Text::new(text, (dx, 4 + 21 * row as i32), style);
        area.draw(&label).map_err(de)?;
    }
    Ok(())
}
