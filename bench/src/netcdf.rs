//! `launch.sh bench netcdf`: a 1-degree window of a file of GEBCO's shape
//! (15 arc-second global grid, 86 400 × 43 200 16-bit heights, 7.5 GB of
//! data) loaded as terrain: its wall time and the process's peak memory
//! (docs/terrain.md "NetCDF"). The file is written at bench time as
//! NetCDF-3 64-bit offset, sparse: only the window's rows hold data, the
//! rest is a hole the file system does not store. It is deleted after.

use crate::{line, BenchError};
use fleet_common::scenario::{TerrainConfig, TerrainKind};
use std::io::{Seek, SeekFrom, Write};
use std::path::Path;
use std::time::Instant;

/// GEBCO 2024's grid: nodes every 15″, centres from -89.99792° and
/// -179.99792°.
const NLAT: usize = 43_200;
const NLON: usize = 86_400;
const STEP: f64 = 1.0 / 240.0;
/// The window: 1° × 1° over the Strait of Georgia.
const WINDOW: [f64; 4] = [48.75, -124.25, 49.75, -123.25];

fn lat(j: usize) -> f64 {
    -90.0 + (j as f64 + 0.5) * STEP
}
fn lon(i: usize) -> f64 {
    -180.0 + (i as f64 + 0.5) * STEP
}

/// The synthetic heights: a bowl 400 m deep at the window's centre.
fn height(la: f64, lo: f64) -> i16 {
    let (dy, dx) = (la - 49.25, (lo + 123.75) * 49.25f64.to_radians().cos());
    (-400.0 + 600.0 * (dx * dx + dy * dy)).round() as i16
}

fn name(h: &mut Vec<u8>, s: &str) {
    h.extend((s.len() as u32).to_be_bytes());
    h.extend(s.as_bytes());
    h.resize(h.len().next_multiple_of(4), 0);
}

fn text_attr(h: &mut Vec<u8>, key: &str, value: &str) {
    name(h, key);
    h.extend(2u32.to_be_bytes()); // NC_CHAR
    name(h, value);
}

/// The CDF-2 header: dimensions lat, lon; variables lat, lon (double,
/// CF units) and elevation(lat, lon) (short, `_FillValue` -32767).
fn header(begins: [u64; 3]) -> Vec<u8> {
    let mut h = b"CDF\x02".to_vec();
    h.extend(0u32.to_be_bytes());
    h.extend(0x0Au32.to_be_bytes());
    h.extend(2u32.to_be_bytes());
    for (n, len) in [("lat", NLAT), ("lon", NLON)] {
        name(&mut h, n);
        h.extend((len as u32).to_be_bytes());
    }
    h.extend([0u8; 8]);
    h.extend(0x0Bu32.to_be_bytes());
    h.extend(3u32.to_be_bytes());
    let vars = [
        ("lat", vec![0u32], "degrees_north", 6u32, NLAT * 8),
        ("lon", vec![1], "degrees_east", 6, NLON * 8),
        ("elevation", vec![0, 1], "m", 3, NLAT * NLON * 2),
    ];
    for (k, (n, dims, units, ty, size)) in vars.iter().enumerate() {
        name(&mut h, n);
        h.extend((dims.len() as u32).to_be_bytes());
        for d in dims {
            h.extend(d.to_be_bytes());
        }
        h.extend(0x0Cu32.to_be_bytes());
        h.extend((if k == 2 { 2u32 } else { 1 }).to_be_bytes());
        text_attr(&mut h, "units", units);
        if k == 2 {
            name(&mut h, "_FillValue");
            h.extend(3u32.to_be_bytes()); // NC_SHORT
            h.extend(1u32.to_be_bytes());
            h.extend((-32767i16).to_be_bytes());
            h.extend([0u8; 2]);
        }
        h.extend(ty.to_be_bytes());
        // vsize is a 32-bit field; a larger variable (the last) says 2³²-1.
        h.extend(u32::try_from(*size).unwrap_or(u32::MAX).to_be_bytes());
        h.extend(begins[k].to_be_bytes());
    }
    h
}

/// Writes the sparse file: the header, the coordinates, the window's rows.
fn write(path: &Path) -> std::io::Result<u64> {
    let len = header([0; 3]).len() as u64;
    let b1 = len + 8 * NLAT as u64;
    let b2 = b1 + 8 * NLON as u64;
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    f.write_all(&header([len, b1, b2]))?;
    for j in 0..NLAT {
        f.write_all(&lat(j).to_be_bytes())?;
    }
    for i in 0..NLON {
        f.write_all(&lon(i).to_be_bytes())?;
    }
    let total = b2 + 2 * (NLAT * NLON) as u64;
    let rows =
        |a: f64, b: f64| ((a + 90.0) / STEP - 2.0) as usize..((b + 90.0) / STEP + 2.0) as usize;
    let cols =
        ((WINDOW[1] + 180.0) / STEP - 2.0) as usize..((WINDOW[3] + 180.0) / STEP + 2.0) as usize;
    for j in rows(WINDOW[0], WINDOW[2]) {
        f.seek(SeekFrom::Start(b2 + 2 * (j * NLON + cols.start) as u64))?;
        for i in cols.clone() {
            f.write_all(&height(lat(j), lon(i)).to_be_bytes())?;
        }
    }
    let mut file = f.into_inner().map_err(|e| e.into_error())?;
    file.set_len(total)?;
    file.flush()?;
    Ok(total)
}

/// The process's peak resident memory so far, MB.
fn peak_rss_mb() -> f64 {
    // SAFETY: getrusage fills the struct it is given.
    let mut u: libc::rusage = unsafe { std::mem::zeroed() };
    unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut u) };
    u.ru_maxrss as f64 / 1024.0
}

/// Writes the file, loads the window as terrain, prints the figures.
pub fn run_netcdf() -> Result<(), BenchError> {
    let dir = std::env::temp_dir().join(format!("fleet-bench-netcdf-{}", std::process::id()));
    let file_err = |path: &Path| {
        let path = path.to_path_buf();
        move |source| BenchError::File { path, source }
    };
    std::fs::create_dir_all(&dir).map_err(file_err(&dir))?;
    let path = dir.join("gebco_shape.nc");
    let size = write(&path).map_err(file_err(&path));
    let result = size.and_then(|size| {
        let before = peak_rss_mb();
        let cfg = TerrainConfig {
            kind: TerrainKind::Grid,
            file: Some(path.display().to_string()),
            window: Some(WINDOW),
            ..TerrainConfig::default()
        };
        let t = Instant::now();
        let terrain = fleet_world::terrain::load_terrain(&cfg, Path::new("."))
            .map_err(|e| BenchError::Scenario(e.to_string()))?;
        let wall = t.elapsed().as_secs_f64();
        let Some(src) = terrain.source() else {
            return Err(BenchError::Scenario("the window is not a grid".into()));
        };
        line("netcdf_gebco_file_gb", None, size as f64 / 1e9, "GB");
        line(
            "netcdf_window_nodes",
            None,
            (src.ncols * src.nrows) as f64,
            "nodes",
        );
        line("netcdf_window_load_s", None, wall, "s");
        line("netcdf_window_peak_rss_mb", None, peak_rss_mb(), "MB");
        line("netcdf_peak_rss_before_load_mb", None, before, "MB");
        Ok(())
    });
    let _ = std::fs::remove_dir_all(&dir);
    result
}
