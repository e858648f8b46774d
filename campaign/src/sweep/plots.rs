//! A sweep's plots, plain SVG: each metric of `summary.csv` against each
//! axis (the mean with its 95 % interval; one line per value of the other
//! axis when there are two), and with two axes a heat map of the mean RMS.

use super::spec::Sweep;
use super::SettingRow;
use fleet_common::stats::Stats;
use std::fmt::Write as _;

const COLOURS: [&str; 8] = [
    "#4e79a7", "#f28e2b", "#e15759", "#76b7b2", "#59a14f", "#b07aa1", "#edc948", "#9c755f",
];

/// (file name, SVG) of every plot.
pub fn plots(s: &Sweep, table: &[SettingRow], metrics: &[&str]) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let combos: Vec<Vec<usize>> = combos_of(s, table);
    for (ax, a) in s.axes.iter().enumerate() {
        // The series: one per value of the first other axis (all others
        // at their first value), or one series.
        let other = (0..s.axes.len()).find(|&k| k != ax);
        for (mi, m) in metrics.iter().enumerate() {
            let short = m.rsplit('.').next().unwrap_or(m);
            let mut series: Vec<(String, Vec<Option<Stats>>)> = Vec::new();
            let n_series = other.map_or(1, |o| s.axes[o].values.len());
            for sv in 0..n_series {
                let name = other.map_or(String::new(), |o| {
                    format!("{} = {}", s.axes[o].key, s.axes[o].label(sv))
                });
                let pts = (0..a.values.len())
                    .map(|xv| {
                        combos
                            .iter()
                            .position(|c| {
                                c[ax] == xv
                                    && c.iter().enumerate().all(|(k, v)| {
                                        k == ax || *v == if Some(k) == other { sv } else { 0 }
                                    })
                            })
                            .map(|i| table[i].3[mi])
                    })
                    .collect();
                series.push((name, pts));
            }
            let labels: Vec<String> = (0..a.values.len()).map(|i| a.label(i)).collect();
            out.push((
                format!("{}-vs-{}.svg", short, a.key.replace('.', "_")),
                line_plot(&format!("{short} against {}", a.key), &labels, &series),
            ));
        }
    }
    if s.axes.len() == 2 {
        out.push((
            "heatmap-rms_distance_rel.svg".into(),
            heat_map(s, table, &combos),
        ));
    }
    out
}

fn combos_of(s: &Sweep, table: &[SettingRow]) -> Vec<Vec<usize>> {
    table
        .iter()
        .map(|row| {
            s.axes
                .iter()
                .zip(&row.0)
                .map(|(a, l)| (0..a.values.len()).find(|&i| a.label(i) == *l).unwrap_or(0))
                .collect()
        })
        .collect()
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

fn line_plot(title: &str, xs: &[String], series: &[(String, Vec<Option<Stats>>)]) -> String {
    let (w, h, left, right, top, bottom) = (760.0, 440.0, 80.0, 200.0, 40.0, 60.0);
    let pw = w - left - right;
    let ph = h - top - bottom;
    let vals: Vec<f64> = series
        .iter()
        .flat_map(|(_, p)| p.iter().flatten())
        .flat_map(|st| {
            let (lo, hi) = st
                .ci95
                .unwrap_or((st.mean.unwrap_or(0.0), st.mean.unwrap_or(0.0)));
            st.mean.map(|_| [lo, hi])
        })
        .flatten()
        .filter(|v| v.is_finite())
        .collect();
    let mut o = String::new();
    let _ = writeln!(
        o,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="sans-serif" font-size="12"><rect width="100%" height="100%" fill="white"/><text x="{left}" y="22" font-size="14">{}</text>"#,
        esc(title)
    );
    if vals.is_empty() {
        let _ = writeln!(
            o,
            r#"<text x="{left}" y="{}">no run has this figure</text></svg>"#,
            top + 40.0
        );
        return o;
    }
    let (mut lo, mut hi) = vals
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), v| (a.min(*v), b.max(*v)));
    if hi - lo < 1e-12 * hi.abs().max(1.0) {
        lo -= 0.5 * lo.abs().max(1e-9);
        hi += 0.5 * hi.abs().max(1e-9);
    }
    let pad = 0.05 * (hi - lo);
    let (lo, hi) = (lo - pad, hi + pad);
    let y = |v: f64| top + ph * (1.0 - (v - lo) / (hi - lo));
    let n = xs.len().max(1);
    let x = |i: usize| left + pw * (i as f64 + 0.5) / n as f64;
    for k in 0..=4 {
        let v = lo + (hi - lo) * k as f64 / 4.0;
        let _ = writeln!(
            o,
            r##"<line x1="{left}" x2="{}" y1="{:.1}" y2="{:.1}" stroke="#ddd"/><text x="{}" y="{:.1}" text-anchor="end">{}</text>"##,
            left + pw,
            y(v),
            y(v),
            left - 5.0,
            y(v) + 4.0,
            fmt(v)
        );
    }
    for (i, l) in xs.iter().enumerate() {
        let _ = writeln!(
            o,
            r#"<text x="{:.1}" y="{}" text-anchor="middle">{}</text>"#,
            x(i),
            top + ph + 18.0,
            esc(l)
        );
    }
    let ns = series.len().max(1) as f64;
    for (j, (name, pts)) in series.iter().enumerate() {
        let c = COLOURS[j % COLOURS.len()];
        // A small offset per series so the intervals do not hide each other.
        let dx = (j as f64 - (ns - 1.0) / 2.0) * 6.0;
        let mut path = String::new();
        for (i, p) in pts.iter().enumerate() {
            let Some(st) = p else { continue };
            let Some(m) = st.mean else { continue };
            let px = x(i) + dx;
            path += &format!(
                "{}{:.1},{:.1} ",
                if path.is_empty() { "M" } else { "L" },
                px,
                y(m)
            );
            if let Some((a, b)) = st.ci95 {
                let _ = writeln!(
                    o,
                    r#"<line x1="{px:.1}" x2="{px:.1}" y1="{:.1}" y2="{:.1}" stroke="{c}"/><line x1="{:.1}" x2="{:.1}" y1="{:.1}" y2="{:.1}" stroke="{c}"/><line x1="{:.1}" x2="{:.1}" y1="{:.1}" y2="{:.1}" stroke="{c}"/>"#,
                    y(a),
                    y(b),
                    px - 4.0,
                    px + 4.0,
                    y(a),
                    y(a),
                    px - 4.0,
                    px + 4.0,
                    y(b),
                    y(b)
                );
            }
            let _ = writeln!(
                o,
                r#"<circle cx="{px:.1}" cy="{:.1}" r="3" fill="{c}"><title>{} {}: mean {} (n = {})</title></circle>"#,
                y(m),
                esc(name),
                esc(&xs[i]),
                fmt(m),
                st.n
            );
        }
        let _ = writeln!(o, r#"<path d="{path}" fill="none" stroke="{c}"/>"#);
        if !name.is_empty() {
            let ly = top + 16.0 * j as f64;
            let _ = writeln!(
                o,
                r#"<rect x="{}" y="{}" width="10" height="10" fill="{c}"/><text x="{}" y="{}">{}</text>"#,
                left + pw + 15.0,
                ly,
                left + pw + 30.0,
                ly + 9.0,
                esc(name)
            );
        }
    }
    let _ = writeln!(
        o,
        r#"<text x="{left}" y="{}" font-size="11">mean and 95 % interval of the mean over the seeds</text></svg>"#,
        h - 12.0
    );
    o
}

fn heat_map(s: &Sweep, table: &[SettingRow], combos: &[Vec<usize>]) -> String {
    let (ax, ay) = (&s.axes[0], &s.axes[1]);
    let (nx, ny) = (ax.values.len(), ay.values.len());
    let (left, top, cell_w, cell_h) = (
        120.0,
        50.0,
        (560.0 / nx as f64).min(120.0),
        (360.0 / ny as f64).min(60.0),
    );
    let w = left + cell_w * nx as f64 + 40.0;
    let h = top + cell_h * ny as f64 + 70.0;
    let means: Vec<Option<f64>> = combos
        .iter()
        .enumerate()
        .map(|(i, _)| table[i].3[0].mean)
        .collect();
    let (lo, hi) = means
        .iter()
        .flatten()
        .fold((f64::MAX, f64::MIN), |(a, b), v| (a.min(*v), b.max(*v)));
    let mut o = String::new();
    let _ = writeln!(
        o,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="sans-serif" font-size="12"><rect width="100%" height="100%" fill="white"/><text x="10" y="22" font-size="14">mean RMS distance, % of r_P: {} (across) × {} (down)</text>"#,
        esc(&ax.key),
        esc(&ay.key)
    );
    for (i, c) in combos.iter().enumerate() {
        let (x, y) = (left + cell_w * c[0] as f64, top + cell_h * c[1] as f64);
        let (fill, text) = match means[i] {
            Some(m) => {
                let t = if hi > lo { (m - lo) / (hi - lo) } else { 0.5 };
                // Low (good) is light, high is dark blue.
                let r = (240.0 - 190.0 * t) as u8;
                let g = (245.0 - 150.0 * t) as u8;
                let b = (255.0 - 80.0 * t) as u8;
                (format!("rgb({r},{g},{b})"), format!("{:.2}", 100.0 * m))
            }
            None => ("#eee".into(), "—".into()),
        };
        let colour = if means[i].is_some_and(|m| hi > lo && (m - lo) / (hi - lo) > 0.6) {
            "white"
        } else {
            "black"
        };
        let _ = writeln!(
            o,
            r#"<rect x="{x:.1}" y="{y:.1}" width="{cell_w:.1}" height="{cell_h:.1}" fill="{fill}" stroke="white"/><text x="{:.1}" y="{:.1}" text-anchor="middle" fill="{colour}">{text}</text>"#,
            x + cell_w / 2.0,
            y + cell_h / 2.0 + 4.0
        );
    }
    for i in 0..nx {
        let _ = writeln!(
            o,
            r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">{}</text>"#,
            left + cell_w * (i as f64 + 0.5),
            top + cell_h * ny as f64 + 18.0,
            esc(&ax.label(i))
        );
    }
    for j in 0..ny {
        let _ = writeln!(
            o,
            r#"<text x="{:.1}" y="{:.1}" text-anchor="end">{}</text>"#,
            left - 6.0,
            top + cell_h * (j as f64 + 0.5) + 4.0,
            esc(&ay.label(j))
        );
    }
    o.push_str("</svg>\n");
    o
}

fn fmt(v: f64) -> String {
    if v != 0.0 && (v.abs() < 1e-3 || v.abs() >= 1e5) {
        format!("{v:.2e}")
    } else {
        format!("{v:.4}")
    }
}
