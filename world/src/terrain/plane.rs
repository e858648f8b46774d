//! The local tangent plane a grid in longitude and latitude is projected
//! onto (WGS84, east and north in metres from an origin), and the geodesy
//! that measures how good that projection is.

/// Largest extent, in degrees of latitude or longitude, of a geographic
/// grid: beyond it a single tangent plane distorts too much.
pub const MAX_GEOGRAPHIC_SPAN_DEG: f64 = 20.0;

/// How a geographic grid was put into metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TangentPlane {
    /// Latitude of the origin (0, 0), the centre of the source grid (degrees).
    pub origin_lat_deg: f64,
    /// Longitude of the origin (degrees east).
    pub origin_lon_deg: f64,
    /// The source cell's size at the origin, east and north (metres).
    pub source_cell_m: (f64, f64),
    /// Worst distance over the grid between a point's tangent-plane position
    /// and its position by exact geodesic distance and bearing from the
    /// origin (metres).
    pub projection_error_m: f64,
}

impl TangentPlane {
    /// (latitude, longitude) in degrees of the point (`x`, `y`) metres east
    /// and north of the origin on the plane; `None` beyond the limb.
    pub fn to_lat_lon(&self, x: f64, y: f64) -> Option<(f64, f64)> {
        Enu::new(self.origin_lat_deg, self.origin_lon_deg).inverse(x, y)
    }

    /// (x, y) metres east and north of the origin of (`lat`, `lon`) degrees.
    pub fn to_xy(&self, lat: f64, lon: f64) -> (f64, f64) {
        Enu::new(self.origin_lat_deg, self.origin_lon_deg).forward(lat, lon)
    }
}

/// A GeoTIFF read into a grid.
/// WGS84 semi-major axis (m).
pub(super) const WGS84_A: f64 = 6_378_137.0;
/// WGS84 flattening.
pub(super) const WGS84_F: f64 = 1.0 / 298.257_223_563;
/// WGS84 first eccentricity squared.
pub(super) const WGS84_E2: f64 = WGS84_F * (2.0 - WGS84_F);

/// The WGS84 tangent plane at (`lat0`, `lon0`): east and north in metres of
/// the orthogonal projection of a point of the ellipsoid onto the plane
/// tangent at the origin (local ENU with the up component dropped).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Enu {
    lat0: f64,
    lon0: f64,
    sin0: f64,
    cos0: f64,
    /// The origin in the frame rotated so that its longitude is 0.
    o: [f64; 3],
}

impl Enu {
    /// The plane at (`lat0_deg`, `lon0_deg`).
    pub(crate) fn new(lat0_deg: f64, lon0_deg: f64) -> Self {
        let lat0 = lat0_deg.to_radians();
        let (sin0, cos0) = lat0.sin_cos();
        let n0 = WGS84_A / (1.0 - WGS84_E2 * sin0 * sin0).sqrt();
        Enu {
            lat0: lat0_deg,
            lon0: lon0_deg,
            sin0,
            cos0,
            o: [n0 * cos0, 0.0, n0 * (1.0 - WGS84_E2) * sin0],
        }
    }

    /// (east, north) of (`lat_deg`, `lon_deg`).
    pub(crate) fn forward(&self, lat_deg: f64, lon_deg: f64) -> (f64, f64) {
        let (s, c) = lat_deg.to_radians().sin_cos();
        let (sl, cl) = wrap_deg(lon_deg - self.lon0).to_radians().sin_cos();
        let n = WGS84_A / (1.0 - WGS84_E2 * s * s).sqrt();
        let p = [n * c * cl, n * c * sl, n * (1.0 - WGS84_E2) * s];
        let d = [p[0] - self.o[0], p[1], p[2] - self.o[2]];
        (d[1], -self.sin0 * d[0] + self.cos0 * d[2])
    }

    /// (lat, lon) in degrees of the ellipsoid point that projects to
    /// (`east`, `north`) on the origin's side; `None` beyond the limb.
    pub(crate) fn inverse(&self, east: f64, north: f64) -> Option<(f64, f64)> {
        let (a2, b2) = (WGS84_A * WGS84_A, WGS84_A * WGS84_A * (1.0 - WGS84_E2));
        let q = |u: [f64; 3], v: [f64; 3]| (u[0] * v[0] + u[1] * v[1]) / a2 + u[2] * v[2] / b2;
        let w = [-north * self.sin0, east, north * self.cos0];
        let up = [self.cos0, 0.0, self.sin0];
        let p = [self.o[0] + w[0], w[1], self.o[2] + w[2]];
        // q(O + w + t·up) = 1 with q(O) = 1: a t² + b t + c = 0.
        let a = q(up, up);
        let b = 2.0 * q(p, up);
        let c = 2.0 * q(self.o, w) + q(w, w);
        let disc = b * b - 4.0 * a * c;
        if disc < 0.0 || !disc.is_finite() {
            return None;
        }
        let t = -2.0 * c / (b + disc.sqrt());
        let x = [p[0] + t * up[0], p[1], p[2] + t * up[2]];
        let lon = wrap_deg(self.lon0 + x[1].atan2(x[0]).to_degrees());
        let lat = x[2].atan2((1.0 - WGS84_E2) * x[0].hypot(x[1])).to_degrees();
        Some((lat, lon))
    }

    /// The position of (`lat_deg`, `lon_deg`) in the ellipsoidal azimuthal
    /// equidistant projection at the origin: geodesic distance `s` along
    /// bearing `α`, as (s·sin α, s·cos α); `None` if Vincenty's iteration
    /// fails (near-antipodal points only).
    pub(crate) fn azimuthal_equidistant(&self, lat_deg: f64, lon_deg: f64) -> Option<(f64, f64)> {
        let (s, az) = vincenty_inverse(self.lat0, self.lon0, lat_deg, lon_deg)?;
        Some((s * az.sin(), s * az.cos()))
    }
}

/// `d` wrapped into (-180, 180].
pub(super) fn wrap_deg(d: f64) -> f64 {
    let w = d.rem_euclid(360.0);
    if w > 180.0 {
        w - 360.0
    } else {
        w
    }
}

/// Vincenty's inverse geodesic problem on WGS84: distance (m) and initial
/// bearing (radians clockwise from north) from point 1 to point 2.
pub(super) fn vincenty_inverse(lat1: f64, lon1: f64, lat2: f64, lon2: f64) -> Option<(f64, f64)> {
    let f = WGS84_F;
    let b = WGS84_A * (1.0 - f);
    let l = wrap_deg(lon2 - lon1).to_radians();
    let u1 = ((1.0 - f) * lat1.to_radians().tan()).atan();
    let u2 = ((1.0 - f) * lat2.to_radians().tan()).atan();
    let (su1, cu1) = u1.sin_cos();
    let (su2, cu2) = u2.sin_cos();
    let mut lambda = l;
    for _ in 0..200 {
        let (sl, cl) = lambda.sin_cos();
        let sin_sigma = ((cu2 * sl).powi(2) + (cu1 * su2 - su1 * cu2 * cl).powi(2)).sqrt();
        if sin_sigma == 0.0 {
            return Some((0.0, 0.0));
        }
        let cos_sigma = su1 * su2 + cu1 * cu2 * cl;
        let sigma = sin_sigma.atan2(cos_sigma);
        let sin_alpha = cu1 * cu2 * sl / sin_sigma;
        let cos2_alpha = 1.0 - sin_alpha * sin_alpha;
        let cos_2sm = if cos2_alpha != 0.0 {
            cos_sigma - 2.0 * su1 * su2 / cos2_alpha
        } else {
            0.0
        };
        let c = f / 16.0 * cos2_alpha * (4.0 + f * (4.0 - 3.0 * cos2_alpha));
        let prev = lambda;
        lambda = l
            + (1.0 - c)
                * f
                * sin_alpha
                * (sigma
                    + c * sin_sigma * (cos_2sm + c * cos_sigma * (-1.0 + 2.0 * cos_2sm * cos_2sm)));
        if (lambda - prev).abs() < 1e-13 {
            let u_sq = cos2_alpha * (WGS84_A * WGS84_A - b * b) / (b * b);
            let big_a =
                1.0 + u_sq / 16384.0 * (4096.0 + u_sq * (-768.0 + u_sq * (320.0 - 175.0 * u_sq)));
            let big_b = u_sq / 1024.0 * (256.0 + u_sq * (-128.0 + u_sq * (74.0 - 47.0 * u_sq)));
            let d_sigma = big_b
                * sin_sigma
                * (cos_2sm
                    + big_b / 4.0
                        * (cos_sigma * (-1.0 + 2.0 * cos_2sm * cos_2sm)
                            - big_b / 6.0
                                * cos_2sm
                                * (-3.0 + 4.0 * sin_sigma * sin_sigma)
                                * (-3.0 + 4.0 * cos_2sm * cos_2sm)));
            let s = b * big_a * (sigma - d_sigma);
            let (sl, cl) = lambda.sin_cos();
            let az = (cu2 * sl).atan2(cu1 * su2 - su1 * cu2 * cl);
            return Some((s, az));
        }
    }
    None
}
