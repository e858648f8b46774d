//! The benchmark's figures: per terrain, the path to chart 1, 2, 3 levels
//! by each pattern and their ratio, the crossover, and the map RMSE ratios
//! at equal path; each a mean with its 95 % interval over the seeds.
//! Printed as JSON lines, and written as `report.md` and SVG figures.

use super::runs::Maps;
use super::SeedResult;
use fleet_common::stats::{stats, Stats};
use fleet_plot::charts::{bands_svg, Band, Point};
use serde_json::json;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Every terrain's seeds.
#[derive(Debug, Default)]
pub(crate) struct Results {
    terrains: Vec<(&'static str, Vec<SeedResult>)>,
}

/// The figures of one terrain.
#[derive(Debug, Clone, Default)]
struct Figures {
    /// The isocline survey's whole path, the lawnmowers' at equal path.
    iso_total: Stats,
    iso_path: Vec<Stats>,
    lawn_path: Vec<Stats>,
    lawn_spacing: Vec<Stats>,
    ratio: Vec<Stats>,
    crossover: Stats,
    /// Seeds whose lawnmower is cheaper from the first level.
    lawn_cheaper_from_first: usize,
    nn_ratio: Stats,
    c1_ratio: Stats,
    nn_steep_ratio: Stats,
    c1_steep_ratio: Stats,
    iso_c1_over_nn: Stats,
    lawn_c1_over_nn: Stats,
    iso_nn_rmse: Stats,
    lawn_nn_rmse: Stats,
    iso_covered: Stats,
    lawn_covered: Stats,
    runs: usize,
}

fn ratio(a: Option<f64>, b: Option<f64>) -> Option<f64> {
    match (a, b) {
        (Some(a), Some(b)) if b > 0.0 && a.is_finite() => Some(a / b),
        _ => None,
    }
}

fn st(v: impl Iterator<Item = Option<f64>>) -> Stats {
    let xs: Vec<f64> = v.flatten().filter(|x| x.is_finite()).collect();
    stats(&xs)
}

impl Figures {
    fn of(seeds: &[SeedResult]) -> Figures {
        let k_max = seeds
            .iter()
            .map(|s| s.isocline.levels.len())
            .max()
            .unwrap_or(0);
        let mut f = Figures {
            iso_total: st(seeds.iter().map(|s| Some(s.isocline.path_km))),
            runs: seeds.iter().map(|s| s.searched + 2).sum(),
            ..Figures::default()
        };
        for k in 1..=k_max {
            let lawn = |s: &SeedResult| s.cheapest.get(k - 1).cloned().flatten();
            f.iso_path
                .push(st(seeds.iter().map(|s| s.isocline.path_to(k))));
            f.lawn_path
                .push(st(seeds.iter().map(|s| lawn(s).map(|l| l.path_km))));
            f.lawn_spacing
                .push(st(seeds.iter().map(|s| lawn(s).map(|l| l.spacing))));
            f.ratio.push(st(seeds
                .iter()
                .map(|s| ratio(s.isocline.path_to(k), lawn(s).map(|l| l.path_km)))));
        }
        // The crossover: the isocline survey's path grows by a level's
        // worth per level (its first level includes the way there); the
        // lawnmower's is that of the one charting every level.
        let crossings: Vec<Option<f64>> = seeds
            .iter()
            .map(|s| {
                let n = s.isocline.levels.len();
                let (a, last) = (s.isocline.path_to(1)?, s.isocline.path_to(n)?);
                let l = s.cheapest.get(n - 1).cloned().flatten()?.path_km;
                let b = (last - a) / (n - 1).max(1) as f64;
                (b > 0.0).then(|| 1.0 + (l - a) / b)
            })
            .collect();
        f.lawn_cheaper_from_first = crossings.iter().flatten().filter(|&&k| k < 1.0).count();
        f.crossover = st(crossings.into_iter());
        let pair = |get: fn(&Maps) -> Option<f64>| {
            st(seeds.iter().map(|s| {
                let m = s.matched.as_ref()?;
                ratio(get(&s.isocline.maps), get(&m.maps))
            }))
        };
        f.nn_ratio = pair(|m| m.nn_rmse);
        f.c1_ratio = pair(|m| m.c1_rmse);
        f.nn_steep_ratio = pair(|m| m.nn_steep);
        f.c1_steep_ratio = pair(|m| m.c1_steep);
        f.iso_c1_over_nn = st(seeds
            .iter()
            .map(|s| ratio(s.isocline.maps.c1_rmse, s.isocline.maps.nn_rmse)));
        f.lawn_c1_over_nn = st(seeds.iter().map(|s| {
            let m = s.matched.as_ref()?;
            ratio(m.maps.c1_rmse, m.maps.nn_rmse)
        }));
        f.iso_nn_rmse = st(seeds.iter().map(|s| s.isocline.maps.nn_rmse));
        f.lawn_nn_rmse = st(seeds.iter().map(|s| s.matched.as_ref()?.maps.nn_rmse));
        f.iso_covered = st(seeds.iter().map(|s| Some(s.isocline.maps.covered)));
        f.lawn_covered = st(seeds.iter().map(|s| Some(s.matched.as_ref()?.maps.covered)));
        f
    }
}

/// `mean [lo, hi] (n)`.
fn show(s: &Stats, digits: usize) -> String {
    match (s.mean, s.ci95) {
        (Some(m), Some((lo, hi))) => {
            format!("{m:.digits$} [{lo:.digits$}, {hi:.digits$}] (n={})", s.n)
        }
        (Some(m), None) => format!("{m:.digits$} (n={})", s.n),
        _ => "—".into(),
    }
}

fn point(s: &Stats) -> Option<Point> {
    s.mean.map(|mean| Point {
        mean,
        ci95: s.ci95,
        n: s.n,
    })
}

fn js(s: &Stats) -> serde_json::Value {
    json!({"mean": s.mean, "ci95": s.ci95.map(|(a, b)| [a, b]), "n": s.n})
}

impl Results {
    pub(super) fn push(&mut self, terrain: &'static str, seeds: Vec<SeedResult>) {
        self.terrains.push((terrain, seeds));
    }

    /// Prints the last terrain's figures as JSON lines.
    pub(super) fn print_terrain(&self, name: &str) {
        let Some((_, seeds)) = self.terrains.iter().find(|(n, _)| *n == name) else {
            return;
        };
        let f = Figures::of(seeds);
        for (k, r) in f.ratio.iter().enumerate() {
            println!(
                "{}",
                json!({"measure": "survey_path_ratio", "terrain": name, "levels": k + 1,
                       "isoclines_km": js(&f.iso_path[k]), "lawnmower_km": js(&f.lawn_path[k]),
                       "lawnmower_spacing": js(&f.lawn_spacing[k]),
                       "value": js(r), "target": if k == 0 { Some(0.3) } else { None }})
            );
        }
        println!(
            "{}",
            json!({"measure": "survey_crossover_levels", "terrain": name, "value": js(&f.crossover),
                   "lawnmower_cheaper_from_the_first": f.lawn_cheaper_from_first})
        );
        println!(
            "{}",
            json!({"measure": "survey_map_rmse_ratio_equal_path", "terrain": name,
                   "natural_neighbour": js(&f.nn_ratio), "sibson_c1": js(&f.c1_ratio),
                   "steep_natural_neighbour": js(&f.nn_steep_ratio), "steep_sibson_c1": js(&f.c1_steep_ratio),
                   "isoclines_c1_over_nn": js(&f.iso_c1_over_nn), "lawnmower_c1_over_nn": js(&f.lawn_c1_over_nn)})
        );
    }

    /// Writes `report.md` and the figures into `out`; the report's path.
    pub(super) fn write(&self, out: &Path, seeds: usize) -> Result<PathBuf, String> {
        let figs: Vec<(&str, Figures)> = self
            .terrains
            .iter()
            .map(|(n, s)| (*n, Figures::of(s)))
            .collect();
        let mut md = String::new();
        let _ = writeln!(
            md,
            "# Survey benchmark\n\n{seeds} seed(s) a terrain asked; `n` is how many gave the figure. \
             Means with their 95 % intervals (Student's t over the seeds). A chart passes at a mean \
             distance ≤ r_P/10 over ≥ 95 % of the isobath's reachable length.\n"
        );
        let _ = writeln!(
            md,
            "## Path to chart the first k levels (km, all vehicles)\n\n\
             | terrain | k | isoclines | cheapest lawnmower | its lane spacing | ratio |\n|---|---|---|---|---|---|"
        );
        for (name, f) in &figs {
            for k in 0..f.ratio.len() {
                let _ = writeln!(
                    md,
                    "| {name} | {} | {} | {} | {} | {} |",
                    k + 1,
                    show(&f.iso_path[k], 1),
                    show(&f.lawn_path[k], 1),
                    show(&f.lawn_spacing[k], 0),
                    show(&f.ratio[k], 3)
                );
            }
        }
        let _ = writeln!(
            md,
            "\n## Crossover: levels past which the lawnmower is cheaper\n\n\
             | terrain | levels | seeds where the lawnmower is cheaper from the first |\n|---|---|---|"
        );
        for (name, f) in &figs {
            let _ = writeln!(
                md,
                "| {name} | {} | {} of {} |",
                show(&f.crossover, 2),
                f.lawn_cheaper_from_first,
                f.crossover.n
            );
        }
        let _ = writeln!(
            md,
            "\n## Map RMSE at equal path: isoclines over lawnmower\n\n\
             | terrain | path, km | natural neighbour | Sibson C¹ | steep half, NN | steep half, C¹ | C¹/NN isoclines | C¹/NN lawnmower | RMSE isoclines | RMSE lawnmower | covered isoclines | covered lawnmower |\n|---|---|---|---|---|---|---|---|---|---|---|---|"
        );
        for (name, f) in &figs {
            let _ = writeln!(
                md,
                "| {name} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                show(&f.iso_total, 1),
                show(&f.nn_ratio, 3),
                show(&f.c1_ratio, 3),
                show(&f.nn_steep_ratio, 3),
                show(&f.c1_steep_ratio, 3),
                show(&f.iso_c1_over_nn, 3),
                show(&f.lawn_c1_over_nn, 3),
                show(&f.iso_nn_rmse, 2),
                show(&f.lawn_nn_rmse, 2),
                show(&f.iso_covered, 3),
                show(&f.lawn_covered, 3),
            );
        }
        let runs: usize = figs.iter().map(|(_, f)| f.runs).sum();
        let _ = writeln!(md, "\n{runs} runs in all.");
        self.svgs(out, &figs)?;
        let _ = writeln!(
            md,
            "\n![path](survey-path.svg)\n\n![ratio](survey-path-ratio.svg)\n\n![map](survey-map-ratio.svg)"
        );
        let path = out.join("report.md");
        std::fs::write(&path, md).map_err(|e| format!("{}: {e}", path.display()))?;
        Ok(path)
    }

    fn svgs(&self, out: &Path, figs: &[(&str, Figures)]) -> Result<(), String> {
        let k_max = figs.iter().map(|(_, f)| f.ratio.len()).max().unwrap_or(0);
        let ks: Vec<String> = (1..=k_max)
            .map(|k| format!("{k} level{}", if k == 1 { "" } else { "s" }))
            .collect();
        let mut path_bands = Vec::new();
        let mut ratio_bands = Vec::new();
        for (name, f) in figs {
            path_bands.push(Band {
                label: format!("{name}: isoclines"),
                points: f.iso_path.iter().map(point).collect(),
            });
            path_bands.push(Band {
                label: format!("{name}: lawnmower"),
                points: f.lawn_path.iter().map(point).collect(),
            });
            ratio_bands.push(Band {
                label: name.to_string(),
                points: f.ratio.iter().map(point).collect(),
            });
        }
        let names: Vec<String> = figs.iter().map(|(n, _)| n.to_string()).collect();
        let map_bands: Vec<Band> = [
            ("natural neighbour", 0),
            ("Sibson C¹", 1),
            ("steep half, NN", 2),
            ("steep half, C¹", 3),
        ]
        .iter()
        .map(|&(label, i)| Band {
            label: label.into(),
            points: figs
                .iter()
                .map(|(_, f)| {
                    point(
                        [
                            &f.nn_ratio,
                            &f.c1_ratio,
                            &f.nn_steep_ratio,
                            &f.c1_steep_ratio,
                        ][i],
                    )
                })
                .collect(),
        })
        .collect();
        let files = [
            (
                "survey-path.svg",
                bands_svg(
                    "Path to chart the first k isobaths to r_P/10",
                    &ks,
                    "km, all vehicles",
                    &path_bands,
                    "the lawnmower: the cheapest of a lane-spacing ladder at two orientations",
                ),
            ),
            (
                "survey-path-ratio.svg",
                bands_svg(
                    "Isocline survey's path over the cheapest lawnmower's",
                    &ks,
                    "ratio",
                    &ratio_bands,
                    "below 1: the isocline survey is cheaper; the target for one isobath is 0.3",
                ),
            ),
            (
                "survey-map-ratio.svg",
                bands_svg(
                    "Map RMSE at equal path: isoclines over lawnmower",
                    &names,
                    "ratio",
                    &map_bands,
                    "above 1: the lawnmower's map is better",
                ),
            ),
        ];
        for (name, svg) in files {
            let svg = svg.map_err(|e| format!("{name}: {e}"))?;
            let p = out.join(name);
            std::fs::write(&p, svg).map_err(|e| format!("{}: {e}", p.display()))?;
        }
        Ok(())
    }
}
