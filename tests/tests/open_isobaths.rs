//! Open isobaths: isoclines that are not closed loops in water, but run off
//! the grid's edge or into the coast. The fleet follows such a line to its
//! end, turns round, follows it back, and so on (docs/method.md §13); the
//! world's guard keeps every vehicle in water and on the grid. Coverage is
//! of the stretch the formation can reach (`tracking.reachable_length`),
//! and the summary counts the turns.
//!
//! 1. A shelf edge across the whole grid (both ends at the grid's edge).
//! 2. An isobath from the grid's edge into the coast (NODATA land).
//! 3. Lockstep over IPC equals the reference loop byte for byte on that
//!    coast, read from a GeoTIFF.
//!
//! Each test prints its measured numbers.

use fleet_common::geom::Vec2;
use fleet_common::rundir::Metrics;
use fleet_common::scenario::{Scenario, TerrainKind};
use fleet_sim::run_reference;
use fleet_tests::harness::{assert_nothing_left, Launch, Ran};
use fleet_tests::scratch::Scratch;
use fleet_world::sim::auto_start;
use fleet_world::terrain::load_terrain;
use std::path::Path;
use std::time::Duration;

const NODATA: f64 = -99999.0;

/// A grid of `nx × ny` cells of `h` metres centred on the origin, `None`
/// for land.
pub(crate) struct Grid {
    nx: usize,
    ny: usize,
    h: f64,
    values: Vec<Option<f64>>,
}

impl Grid {
    pub(crate) fn new(nx: usize, ny: usize, h: f64, f: impl Fn(Vec2) -> Option<f64>) -> Grid {
        let mut values = Vec::with_capacity(nx * ny);
        // Rows from the north, as both formats store them.
        for row in (0..ny).rev() {
            for col in 0..nx {
                values.push(f(Vec2::new(
                    Self::corner(nx, h) + (col as f64 + 0.5) * h,
                    Self::corner(ny, h) + (row as f64 + 0.5) * h,
                )));
            }
        }
        Grid { nx, ny, h, values }
    }

    pub(crate) fn corner(n: usize, h: f64) -> f64 {
        -0.5 * n as f64 * h
    }

    pub(crate) fn write_asc(&self, path: &Path) {
        let (x0, y0) = (Self::corner(self.nx, self.h), Self::corner(self.ny, self.h));
        let mut text = format!(
            "ncols {}\nnrows {}\nxllcorner {x0}\nyllcorner {y0}\ncellsize {}\nNODATA_value {NODATA}\n",
            self.nx, self.ny, self.h
        );
        for row in self.values.chunks(self.nx) {
            let line: Vec<String> = row
                .iter()
                .map(|v| format!("{:.6}", v.unwrap_or(NODATA)))
                .collect();
            text.push_str(&line.join(" "));
            text.push('\n');
        }
        std::fs::write(path, text).unwrap();
    }

    /// f32 samples, LZW, striped; NODATA in GDAL_NODATA; a projected CRS
    /// in metres (UTM 10N) with the north-west corner as tie point.
    fn write_geotiff(&self, path: &Path) {
        use tiff::encoder::{colortype::Gray32Float, Compression, TiffEncoder};
        use tiff::tags::Tag;
        let file = std::fs::File::create(path).unwrap();
        let mut enc = TiffEncoder::new(std::io::BufWriter::new(file))
            .unwrap()
            .with_compression(Compression::Lzw);
        let mut img = enc
            .new_image::<Gray32Float>(self.nx as u32, self.ny as u32)
            .unwrap();
        let (x_nw, y_nw) = (
            Self::corner(self.nx, self.h),
            -Self::corner(self.ny, self.h),
        );
        let d = img.encoder();
        d.write_tag(Tag::Unknown(33550), &[self.h, self.h, 0.0][..])
            .unwrap();
        d.write_tag(Tag::Unknown(33922), &[0.0, 0.0, 0.0, x_nw, y_nw, 0.0][..])
            .unwrap();
        let keys: [u16; 16] = [1, 1, 0, 3, 1024, 0, 1, 1, 1025, 0, 1, 1, 3072, 0, 1, 32610];
        d.write_tag(Tag::Unknown(34735), &keys[..]).unwrap();
        d.write_tag(Tag::Unknown(42113), format!("{NODATA}").as_str())
            .unwrap();
        let data: Vec<f32> = self
            .values
            .iter()
            .map(|v| v.unwrap_or(NODATA) as f32)
            .collect();
        img.write_data(&data).unwrap();
    }
}

/// A shelf edge in metres of altitude: -40 m on the shelf (west), -260 m
/// in the deep (east); the -150 m isobath meanders from the south edge of
/// the grid to the north edge (8 km × 5 km, 50 m cells).
fn shelf(p: Vec2) -> f64 {
    let x0 = 300.0 * (std::f64::consts::TAU * p.y / 2500.0).sin();
    -150.0 - 110.0 * ((p.x - x0) / 800.0).tanh()
}

/// The same shelf with land north of a coast that runs from (-4 km,
/// 2.2 km) to (4 km, 0.6 km): its -150 m isobath runs from the south edge
/// into the coast.
fn coast(p: Vec2) -> Option<f64> {
    (p.y < 1400.0 - 0.2 * p.x).then(|| shelf(p))
}

/// The default scenario on `file` at `level`, from `--start auto`.
pub(crate) fn scenario_on(file: &Path, level: f64, duration: f64) -> Scenario {
    let mut sc = Scenario {
        name: "open-isobath".into(),
        ..Scenario::default()
    };
    sc.terrain.kind = TerrainKind::Grid;
    sc.terrain.file = Some(file.to_string_lossy().into_owned());
    sc.level = level;
    sc.duration = duration;
    let terrain = load_terrain(&sc.terrain, Path::new(".")).unwrap();
    sc.start.centre = auto_start(&sc, &terrain).unwrap();
    sc
}

/// Runs `sc` through the reference loop and checks what every open
/// isobath must show: first contact, every vehicle in water at every tick,
/// the guard at work at the ends, turns at both ends and coverage of the
/// reachable stretch. Returns the metrics.
fn follows_to_both_ends_and_back(sc: &Scenario, tag: &str) -> Metrics {
    let terrain = load_terrain(&sc.terrain, Path::new(".")).unwrap();
    let scratch = Scratch::new(tag);
    let m = run_reference(sc, terrain, scratch.path(), &[], |_, _, _| {}).unwrap();
    let rows = fleet_tests::harness::assert_always_in_water(scratch.path(), tag);
    assert_eq!(rows, sc.ticks() * sc.vehicles as u64);
    let t = &m.tracking;
    let line = format!(
        "{tag}: first contact {:?} s, isobath {:.0} m, reachable {:.0} m, coverage {:.4}, turns {:?}, \
         guard stops {}, RMS {:.4} r_P, max {:.1} m",
        t.first_contact_s,
        t.isocline_length.unwrap_or(f64::NAN),
        t.reachable_length.unwrap_or(f64::NAN),
        t.coverage.unwrap_or(f64::NAN),
        t.turns,
        m.guard_stops,
        t.rms_distance_rel.unwrap_or(f64::NAN),
        t.max_distance.unwrap_or(f64::NAN),
    );
    println!("{line}");
    assert!(t.first_contact_s.is_some(), "{line}");
    assert!(
        t.reachable_length.is_some(),
        "{line}: the isobath is not open"
    );
    assert!(m.guard_stops > 0, "{line}: the fleet never reached an end");
    assert!(
        t.turns.unwrap_or(0) >= 2,
        "{line}: did not turn at both ends"
    );
    assert!(t.coverage.unwrap_or(0.0) >= 0.95, "{line}");
    m
}

#[test]
fn a_shelf_edge_across_the_grid_is_followed_to_both_edges_and_back() {
    let scratch = Scratch::new("shelf");
    let file = scratch.join("shelf.asc");
    Grid::new(160, 100, 50.0, |p| Some(shelf(p))).write_asc(&file);
    let sc = scenario_on(&file, -150.0, 60.0);
    follows_to_both_ends_and_back(&sc, "shelf edge");
}

#[test]
fn an_isobath_into_the_coast_is_followed_to_the_coast_and_back() {
    let scratch = Scratch::new("coast");
    let file = scratch.join("coast.asc");
    Grid::new(160, 100, 50.0, coast).write_asc(&file);
    let sc = scenario_on(&file, -150.0, 60.0);
    follows_to_both_ends_and_back(&sc, "coast");
}

/// Runs the default scenario on the grid `file` at the -150 m level for
/// 30 s from `start`, as a lockstep fleet over iceoryx2 (fleet `tag`) and
/// through the reference loop; both must succeed.
pub(crate) fn lockstep_and_reference(tag: &str, file: &Path, start: &str) -> (Ran, Ran) {
    let common = |tag: &str| {
        Launch::new(tag).args(&[
            "--terrain",
            file.to_str().unwrap(),
            "--level",
            "-150",
            "--start",
            start,
            "--duration",
            "30",
        ])
    };
    let lockstep = common(tag).mode("lockstep").run();
    assert!(
        lockstep.status.success(),
        "lockstep: {}\n{}",
        lockstep.status,
        lockstep.stderr
    );
    let reference = common(&format!("{tag}-reference"))
        .mode("reference")
        .no_fleet_arg()
        .deadline(Duration::from_secs(120))
        .run();
    assert!(
        reference.status.success(),
        "reference: {}\n{}",
        reference.status,
        reference.stderr
    );
    (lockstep, reference)
}

/// The coast as a GeoTIFF, run as a lockstep fleet over iceoryx2 and by
/// the reference loop: the same vehicles.csv, byte for byte, turns
/// included.
#[test]
fn lockstep_equals_reference_on_a_geotiff_coast() {
    let scratch = Scratch::new("coast-tif");
    let tif = scratch.join("coast.tif");
    Grid::new(160, 100, 50.0, coast).write_geotiff(&tif);
    let (lockstep, reference) = lockstep_and_reference("coasttif", &tif, "auto");
    let va = std::fs::read(lockstep.file("vehicles.csv")).unwrap();
    let vb = std::fs::read(reference.file("vehicles.csv")).unwrap();
    let s = lockstep.summary();
    println!(
        "GeoTIFF coast, lockstep: {} bytes of vehicles.csv, turns {:?}, guard stops {}, coverage {:?}",
        va.len(),
        s.tracking.turns,
        s.guard_stops,
        s.tracking.coverage
    );
    assert!(va.len() > 1_000_000, "{} bytes", va.len());
    assert!(
        s.guard_stops > 0 && s.tracking.turns.unwrap_or(0) >= 1,
        "{s:?}"
    );
    assert!(
        va == vb,
        "lockstep vehicles.csv differs from the reference run"
    );
    assert_eq!(s.messages.rejected, 0);
    assert_nothing_left(&lockstep.fleet);
}
