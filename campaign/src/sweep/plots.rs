//! A sweep's plots: each metric of `summary.csv` against each axis (the
//! mean with its 95 % interval; one line per value of the other axis when
//! there are two), and with two axes a heat map of the mean RMS. The data
//! is chosen here; the drawing is the plot crate's.

use super::spec::Sweep;
use super::SettingRow;
use fleet_common::stats::Stats;
use fleet_plot::charts::{bands_svg, heatmap_svg, Band, Point};
use fleet_plot::PlotError;

/// (file name, SVG) of every plot.
pub(super) fn plots(
    s: &Sweep,
    table: &[SettingRow],
    metrics: &[&str],
) -> Result<Vec<(String, String)>, PlotError> {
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
            let bands: Vec<Band> = series
                .into_iter()
                .map(|(label, pts)| Band {
                    label,
                    points: pts.into_iter().map(|p| p.and_then(point)).collect(),
                })
                .collect();
            out.push((
                format!("{}-vs-{}.svg", short, a.key.replace('.', "_")),
                bands_svg(
                    &format!("{short} against {}", a.key),
                    &labels,
                    short,
                    &bands,
                    "mean and 95 % interval of the mean over the seeds",
                )?,
            ));
        }
    }
    if s.axes.len() == 2 {
        out.push((
            "heatmap-rms_distance_rel.svg".into(),
            heat_map(s, table, &combos)?,
        ));
    }
    Ok(out)
}

/// A setting's figure as a plotted point (none without a mean).
fn point(st: Stats) -> Option<Point> {
    st.mean.map(|mean| Point {
        mean,
        ci95: st.ci95,
        n: st.n,
    })
}

/// The mean RMS distance (the first statistic) of every setting, over the
/// two axes.
fn heat_map(s: &Sweep, table: &[SettingRow], combos: &[Vec<usize>]) -> Result<String, PlotError> {
    let (ax, ay) = (&s.axes[0], &s.axes[1]);
    let mut values = vec![vec![None; ax.values.len()]; ay.values.len()];
    for (i, c) in combos.iter().enumerate() {
        values[c[1]][c[0]] = table[i].3[0].mean;
    }
    let xs: Vec<String> = (0..ax.values.len()).map(|i| ax.label(i)).collect();
    let ys: Vec<String> = (0..ay.values.len()).map(|j| ay.label(j)).collect();
    heatmap_svg(
        &format!(
            "mean RMS distance, % of r_P: {} (across) × {} (down)",
            ax.key, ay.key
        ),
        &xs,
        &ys,
        &values,
        |m| format!("{:.2}", 100.0 * m),
    )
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
