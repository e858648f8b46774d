//! Grids in longitude and latitude: a synthetic field known in metres (the
//! paper's `hills`) written in degrees as a GeoTIFF is projected onto the
//! local tangent plane and tracked with RMS ≤ 5 % of r_P measured in
//! metres; `vehicles.csv` gains `lat,lon` columns that agree with the
//! projection to 1e-6 degrees; `--start LAT,LON` and `--origin` take
//! degrees; an `.asc` with a geographic `.prj` is projected the same way,
//! and one whose header only looks like degrees gets a warning.

use fleet_common::geom::v2;
use fleet_common::scenario::{TerrainConfig, TerrainKind};
use fleet_tests::harness::Launch;
use fleet_tests::scratch::Scratch;
use fleet_world::terrain::hills;
use fleet_world::terrain::load_terrain;
use std::path::Path;
use std::time::Duration;

/// Mean Earth radius of the sphere the test field is laid out on. The
/// reader projects on WGS84, which differs by well under 1 %: the field's
/// metres and the plane's agree to that.
const R: f64 = 6_371_000.0;
const LAT0: f64 = 45.0;
const LON0: f64 = 10.0;

/// (east, north) metres of (lat, lon) from (LAT0, LON0) on the sphere.
fn sphere_xy(lat: f64, lon: f64) -> (f64, f64) {
    (
        R * LAT0.to_radians().cos() * (lon - LON0).to_radians(),
        R * (lat - LAT0).to_radians(),
    )
}

/// `hills`, centred on (LAT0, LON0): hills' own x is offset by its
/// domain's centre (1000, 0).
fn field(lat: f64, lon: f64) -> f64 {
    let (x, y) = sphere_xy(lat, lon);
    hills(v2(x + 1000.0, y))
}

struct Grid {
    lon_w: f64,
    lat_n: f64,
    dlon: f64,
    dlat: f64,
    w: usize,
    h: usize,
}

impl Grid {
    /// ~55 m cells over the `hills` domain (14 × 12 km) about the centre.
    fn new(dlon: f64, dlat: f64) -> Grid {
        let span_lon = (14_000.0 / (R * LAT0.to_radians().cos())).to_degrees();
        let span_lat = (12_000.0 / R).to_degrees();
        let w = (span_lon / dlon).floor() as usize + 1;
        let h = (span_lat / dlat).floor() as usize + 1;
        Grid {
            lon_w: LON0 - 0.5 * (w - 1) as f64 * dlon,
            lat_n: LAT0 + 0.5 * (h - 1) as f64 * dlat,
            dlon,
            dlat,
            w,
            h,
        }
    }

    /// Values north row first.
    fn values(&self) -> Vec<f64> {
        let mut v = Vec::with_capacity(self.w * self.h);
        for j in 0..self.h {
            for i in 0..self.w {
                let lat = self.lat_n - j as f64 * self.dlat;
                let lon = self.lon_w + i as f64 * self.dlon;
                v.push(field(lat, lon));
            }
        }
        v
    }

    fn write_geotiff(&self, path: &Path) {
        use tiff::encoder::{colortype::Gray64Float, TiffEncoder};
        use tiff::tags::Tag;
        let file = std::fs::File::create(path).unwrap();
        let mut enc = TiffEncoder::new(std::io::BufWriter::new(file)).unwrap();
        let mut img = enc
            .new_image::<Gray64Float>(self.w as u32, self.h as u32)
            .unwrap();
        let d = img.encoder();
        d.write_tag(Tag::Unknown(33550), &[self.dlon, self.dlat, 0.0][..])
            .unwrap();
        // Pixel is area: the tie point is the north-west cell's corner.
        let corner = [
            0.0,
            0.0,
            0.0,
            self.lon_w - 0.5 * self.dlon,
            self.lat_n + 0.5 * self.dlat,
            0.0,
        ];
        d.write_tag(Tag::Unknown(33922), &corner[..]).unwrap();
        // Geographic (1024 = 2), pixel is area, WGS 84 (2048 = 4326), degrees.
        let keys: [u16; 20] = [
            1, 1, 0, 4, 1024, 0, 1, 2, 1025, 0, 1, 1, 2048, 0, 1, 4326, 2054, 0, 1, 9102,
        ];
        d.write_tag(Tag::Unknown(34735), &keys[..]).unwrap();
        img.write_data(&self.values()).unwrap();
    }

    /// The same grid as an ESRI ASCII grid in degrees (square cells only).
    fn write_asc(&self, path: &Path) {
        assert_eq!(self.dlon, self.dlat);
        let mut text = format!(
            "ncols {}\nnrows {}\nxllcorner {}\nyllcorner {}\ncellsize {}\n",
            self.w,
            self.h,
            self.lon_w - 0.5 * self.dlon,
            self.lat_n - (self.h as f64 - 0.5) * self.dlat,
            self.dlon
        );
        for row in self.values().chunks(self.w) {
            let line: Vec<String> = row.iter().map(|v| v.to_string()).collect();
            text.push_str(&line.join(" "));
            text.push('\n');
        }
        std::fs::write(path, text).unwrap();
    }
}

fn column(header: &str, name: &str) -> usize {
    header
        .split(',')
        .position(|c| c == name)
        .unwrap_or_else(|| panic!("no column {name} in {header}"))
}

#[test]
fn a_geographic_geotiff_is_tracked_in_metres_with_lat_lon_columns() {
    let dir = Scratch::new("geographic");
    let tif = dir.join("hills_degrees.tif");
    let g = Grid::new(0.0007, 0.0005);
    g.write_geotiff(&tif);
    // The paper's start, (-2300, -1100) in hills' frame, in degrees.
    let (slat, slon) = (
        LAT0 + (-1100.0 / R).to_degrees(),
        LON0 + (-3300.0 / (R * LAT0.to_radians().cos())).to_degrees(),
    );
    let start = format!("{slat:.7}N,{slon:.7}E");
    let r = Launch::new("geographic")
        .no_fleet_arg()
        .mode("reference")
        .args(&["--terrain", tif.to_str().unwrap(), "--start", &start])
        .deadline(Duration::from_secs(120))
        .run();
    assert_eq!(r.status.code(), Some(0), "{}", r.stderr);
    let out = &r.out;
    let s = r.summary();
    let rms = s.tracking.rms_distance_rel.expect("contact");
    let cov = s.tracking.coverage.unwrap();
    println!(
        "geographic hills: RMS {:.4} r_P, coverage {cov:.4}, first contact {:?} s",
        rms, s.tracking.first_contact_s
    );
    assert!(rms <= 0.05, "RMS {rms} r_P");
    assert!(cov >= 0.95, "coverage {cov}");

    // The start went onto the plane where the field says it is.
    let mut cfg = TerrainConfig {
        kind: TerrainKind::Grid,
        file: Some(tif.to_string_lossy().into_owned()),
        ..TerrainConfig::default()
    };
    let terrain = load_terrain(&cfg, Path::new(".")).unwrap();
    let plane = terrain
        .tangent_plane()
        .expect("a geographic grid has a plane");
    assert!((plane.origin_lat_deg - LAT0).abs() < 1e-9);
    assert!((plane.origin_lon_deg - LON0).abs() < 1e-9);
    let sc = fleet_common::scenario::Scenario::from_toml(
        &std::fs::read_to_string(out.join("scenario.toml")).unwrap(),
    )
    .unwrap();
    let (sx, sy) = (sc.start.centre[0], sc.start.centre[1]);
    assert!(
        (sx + 3300.0).abs() < 0.01 * 3300.0 && (sy + 1100.0).abs() < 0.01 * 1100.0,
        "start ({sx}, {sy}) m"
    );

    // lat,lon columns: the projection's, to 1e-6 degrees, and the sphere's
    // positions to well under 1 % of the distance from the origin.
    let text = std::fs::read_to_string(out.join("vehicles.csv")).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap();
    assert!(header.ends_with(",lat,lon"), "{header}");
    let (cx, cy, clat, clon) = (
        column(header, "x"),
        column(header, "y"),
        column(header, "lat"),
        column(header, "lon"),
    );
    let mut rows = 0;
    for line in lines.step_by(37) {
        let f: Vec<&str> = line.split(',').collect();
        let num = |i: usize| f[i].parse::<f64>().unwrap();
        let (x, y, lat, lon) = (num(cx), num(cy), num(clat), num(clon));
        let (plat, plon) = plane.to_lat_lon(x, y).unwrap();
        assert!(
            (lat - plat).abs() < 1e-6 && (lon - plon).abs() < 1e-6,
            "{line}"
        );
        let (bx, by) = plane.to_xy(lat, lon);
        assert!(
            (bx - x).hypot(by - y) < 1e-3,
            "{line}: back to ({bx}, {by})"
        );
        let (ex, ey) = sphere_xy(lat, lon);
        assert!(
            (ex - x).hypot(ey - y) < 0.01 * x.hypot(y) + 1.0,
            "{line}: the sphere puts it at ({ex}, {ey})"
        );
        rows += 1;
    }
    assert!(rows > 500, "{rows} rows checked");

    // --origin moves the plane's origin; the field stays where it is.
    cfg.origin = Some([LAT0 + 0.01, LON0 - 0.02]);
    let moved = load_terrain(&cfg, Path::new(".")).unwrap();
    let p2 = moved.tangent_plane().unwrap();
    assert_eq!(
        (p2.origin_lat_deg, p2.origin_lon_deg),
        (LAT0 + 0.01, LON0 - 0.02)
    );
    let (x, y) = p2.to_xy(LAT0, LON0);
    // Both resample the source bilinearly on their own nodes: they agree
    // with the field to the interpolation's error (h²/8 · |f''| ≈ 1 here).
    let want = field(LAT0, LON0);
    let at_old = terrain.value(v2(0.0, 0.0)).unwrap();
    let at_new = moved.value(v2(x, y)).unwrap();
    assert!(
        (at_old - want).abs() < 2.0 && (at_new - want).abs() < 2.0,
        "{want}: {at_old} (centre origin), {at_new} (moved origin)"
    );
}

#[test]
fn an_asc_in_degrees_needs_a_prj_and_is_projected_with_one() {
    let dir = Scratch::new("asc-degrees");
    let asc = dir.join("hills_degrees.asc");
    let g = Grid::new(0.0006, 0.0006);
    g.write_asc(&asc);
    let cfg = TerrainConfig {
        kind: TerrainKind::Grid,
        file: Some(asc.to_string_lossy().into_owned()),
        ..TerrainConfig::default()
    };
    // Without a .prj: taken as is (metres), with a warning on the run.
    let t = load_terrain(&cfg, Path::new(".")).unwrap();
    assert!(t.tangent_plane().is_none());
    let r = Launch::new("asc-degrees")
        .no_fleet_arg()
        .loud()
        .mode("reference")
        .args(&["--terrain", asc.to_str().unwrap()])
        .deadline(Duration::from_secs(60))
        .run();
    assert!(
        r.stderr.contains("look like degrees"),
        "no hint: {}",
        r.stderr
    );
    // With a geographic .prj: projected, as a GeoTIFF in degrees is.
    std::fs::write(
        dir.join("hills_degrees.prj"),
        r#"GEOGCS["WGS 84",DATUM["WGS_1984",SPHEROID["WGS 84",6378137,298.257223563]],PRIMEM["Greenwich",0],UNIT["degree",0.0174532925199433]]"#,
    )
    .unwrap();
    let t = load_terrain(&cfg, Path::new(".")).unwrap();
    let plane = t.tangent_plane().expect("projected");
    assert!((plane.origin_lat_deg - LAT0).abs() < 1e-9);
    let b = t.bounds();
    assert!(b.width() > 13_000.0 && b.height() > 11_000.0, "{b:?}");
    // A .prj that is not a coordinate system is refused by name.
    std::fs::write(dir.join("hills_degrees.prj"), "hello").unwrap();
    let e = load_terrain(&cfg, Path::new(".")).unwrap_err().to_string();
    assert!(e.contains("hills_degrees.prj"), "{e}");
}
