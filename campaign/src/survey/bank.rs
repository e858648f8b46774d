//! The third terrain: a bank on a sloping shelf, written as a GeoTIFF in
//! UTM zone 10 N (as a user's own survey grid would come), and a scenario
//! for it with the AUV-scale fleet of `survey-auv-hills.toml`.

use fleet_world::terrain::{geotiff, Crs, GridGeoref};
use std::path::{Path, PathBuf};

/// The grid: 8 km square, 20 m cells.
const N: usize = 400;
const CELL: f64 = 20.0;
const WEST: f64 = 480_000.0;
const NORTH: f64 = 5_420_000.0;

/// Depth (m, negative down) at `(x, y)` metres from the grid's centre: a
/// plain at 90 m sloping down to the east, and a three-lobed bank rising
/// to about 20 m, with a spur to the north-west.
pub(crate) fn depth(x: f64, y: f64) -> f64 {
    let r = x.hypot(y);
    let theta = y.atan2(x);
    let rho = r * (1.0 + 0.18 * (3.0 * theta + 0.4).sin());
    let spur =
        12.0 * (-((x + 1200.0).powi(2) + (y - 900.0).powi(2)) / (2.0 * 450.0f64.powi(2))).exp();
    -90.0 - 0.002 * x + 70.0 * (-(rho / 1500.0).powi(2)).exp() + spur
}

/// Writes `bank.tif` and `bank.toml` into `out`; the scenario's path.
pub(crate) fn write(out: &Path, root: &Path) -> Result<PathBuf, String> {
    let tif = out.join("bank.tif");
    let half = 0.5 * N as f64 * CELL;
    let mut z = Vec::with_capacity(N * N);
    for row in 0..N {
        for col in 0..N {
            let x = (col as f64 + 0.5) * CELL - half;
            let y = half - (row as f64 + 0.5) * CELL;
            z.push(Some(depth(x, y)));
        }
    }
    let georef = GridGeoref {
        ncols: N,
        nrows: N,
        west: WEST,
        north: NORTH,
        dx: CELL,
        dy: CELL,
        crs: Crs::Projected { epsg: Some(32610) },
    };
    geotiff::write::write_f32(&tif, &georef, &z, -9999.0).map_err(|e| e.to_string())?;
    let base = root.join("scenarios/survey-auv-hills.toml");
    let text = std::fs::read_to_string(&base).map_err(|e| format!("{}: {e}", base.display()))?;
    let mut sc: toml::Table = text
        .parse()
        .map_err(|e| format!("{}: {e}", base.display()))?;
    sc.insert("name".into(), "survey-auv-bank".into());
    sc.insert("level".into(), (-60.0).into());
    sc.insert("duration".into(), 60_000.0.into());
    let mut terrain = toml::Table::new();
    terrain.insert("kind".into(), "grid".into());
    terrain.insert("file".into(), "bank.tif".into());
    sc.insert("terrain".into(), terrain.into());
    // Where `--start auto` puts it: the runs read it back.
    sc.remove("start");
    let survey = sc
        .get_mut("survey")
        .and_then(|s| s.as_table_mut())
        .ok_or_else(|| format!("{}: no [survey]", base.display()))?;
    survey.insert(
        "levels".into(),
        toml::Value::Array(vec![(-60.0).into(), (-45.0).into(), (-30.0).into()]),
    );
    let file = out.join("bank.toml");
    std::fs::write(&file, toml::to_string(&sc).map_err(|e| e.to_string())?)
        .map_err(|e| format!("{}: {e}", file.display()))?;
    Ok(file)
}

#[cfg(test)]
mod tests {
    use super::depth;

    #[test]
    fn the_banks_levels_close_round_its_top() {
        // The top is shallower than the shallowest level and the plain
        // deeper than the deepest, along every direction from the centre.
        assert!(depth(0.0, 0.0) > -30.0);
        for k in 0..16 {
            let a = std::f64::consts::TAU * k as f64 / 16.0;
            assert!(depth(3500.0 * a.cos(), 3500.0 * a.sin()) < -60.0, "{a}");
        }
    }
}
