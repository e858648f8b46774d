//! The axes of a NetCDF grid variable: what each dimension's coordinate
//! variable says it is (CF `units`, `standard_name`, `axis`, or the name),
//! and where its equally spaced nodes are.

use netcdf_reader::{NcFile, NcVariable};

/// What a dimension's coordinate variable measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Role {
    Lat,
    Lon,
    /// Projected x (easting, metres or the field's units).
    X,
    Y,
    Time,
    Depth,
    Unknown,
}

/// A string attribute of `v`, trimmed; `None` when absent or not text.
pub(super) fn text_attr(v: &NcVariable, name: &str) -> Option<String> {
    v.attribute(name)
        .and_then(|a| a.value.as_string())
        .map(|s| s.trim().trim_end_matches('\0').to_string())
}

/// The role CF gives a coordinate variable (name `name`, variable `v` if
/// the file has one).
pub(super) fn role(name: &str, v: Option<&NcVariable>) -> Role {
    let lower = name.to_ascii_lowercase();
    let units = v
        .and_then(|v| text_attr(v, "units"))
        .unwrap_or_default()
        .to_ascii_lowercase();
    let standard = v
        .and_then(|v| text_attr(v, "standard_name"))
        .unwrap_or_default()
        .to_ascii_lowercase();
    let axis = v
        .and_then(|v| text_attr(v, "axis"))
        .unwrap_or_default()
        .to_ascii_uppercase();
    let u = units.replace(' ', "");
    if matches!(
        u.as_str(),
        "degrees_north" | "degree_north" | "degree_n" | "degrees_n" | "degreen" | "degreesn"
    ) || standard == "latitude"
        || (u.is_empty() && matches!(lower.as_str(), "lat" | "latitude"))
    {
        return Role::Lat;
    }
    if matches!(
        u.as_str(),
        "degrees_east" | "degree_east" | "degree_e" | "degrees_e" | "degreee" | "degreese"
    ) || standard == "longitude"
        || (u.is_empty() && matches!(lower.as_str(), "lon" | "long" | "longitude"))
    {
        return Role::Lon;
    }
    if units.contains(" since ") || standard == "time" || axis == "T" || lower == "time" {
        return Role::Time;
    }
    if standard == "projection_x_coordinate" || axis == "X" || lower == "x" {
        return Role::X;
    }
    if standard == "projection_y_coordinate" || axis == "Y" || lower == "y" {
        return Role::Y;
    }
    if standard == "depth"
        || axis == "Z"
        || v.is_some_and(|v| text_attr(v, "positive").is_some())
        || matches!(lower.as_str(), "depth" | "z" | "lev" | "level" | "deptht")
    {
        return Role::Depth;
    }
    Role::Unknown
}

/// The nodes of a grid axis: `n` values `first + i · step` (`step` may be
/// negative: a descending axis).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Regular {
    pub(super) first: f64,
    pub(super) step: f64,
    pub(super) n: usize,
}

impl Regular {
    /// The axis of coordinate variable `name` (values `c`): at least two
    /// values, equally spaced to 1 % of a cell (float32 coordinates of a
    /// fine grid are no better), strictly monotonic. The step is the end
    /// to end span over `n - 1`, so that coordinates written as
    /// `first + i · step` give back the step they were written with.
    pub(super) fn of(name: &str, c: &[f64]) -> Result<Regular, String> {
        let n = c.len();
        if n < 2 {
            return Err(format!(
                "coordinate `{name}` has {n} value(s); a grid needs at least 2 along each axis"
            ));
        }
        if let Some(i) = c.iter().position(|v| !v.is_finite()) {
            return Err(format!("coordinate `{name}`[{i}] is not a finite number"));
        }
        let step = (c[n - 1] - c[0]) / (n - 1) as f64;
        if step == 0.0 || !step.is_finite() {
            return Err(format!(
                "coordinate `{name}` does not change along its axis"
            ));
        }
        for (i, &v) in c.iter().enumerate() {
            let off = (v - (c[0] + i as f64 * step)) / step;
            if off.abs() > 0.01 {
                return Err(format!(
                    "coordinate `{name}` is not equally spaced: value {i} is {v}, {off:.3} cell \
                     off the line from {} to {} (regrid it first, e.g. \
                     `cdo remapbil` or `gdalwarp`)",
                    c[0],
                    c[n - 1]
                ));
            }
        }
        Ok(Regular {
            first: c[0],
            step,
            n,
        })
    }

    /// The value of node `i`.
    pub(super) fn at(&self, i: usize) -> f64 {
        self.first + i as f64 * self.step
    }

    /// The lowest and highest node values.
    pub(super) fn range(&self) -> (f64, f64) {
        let last = self.at(self.n - 1);
        (self.first.min(last), self.first.max(last))
    }

    /// The index range `start..end` (in the file's order) of the nodes
    /// within `[lo, hi]` (either order), at least two of them.
    pub(super) fn window(&self, name: &str, lo: f64, hi: f64) -> Result<(usize, usize), String> {
        let (lo, hi) = (lo.min(hi), lo.max(hi));
        let a = (lo - self.first) / self.step;
        let b = (hi - self.first) / self.step;
        let (a, b) = (a.min(b), a.max(b));
        let eps = 1e-9;
        let start = (a - eps).ceil().max(0.0);
        let end = ((b + eps).floor() + 1.0).min(self.n as f64);
        let (rlo, rhi) = self.range();
        // (NaN bounds give NaN here: refused too.)
        if end - start < 2.0 || (end - start).is_nan() {
            return Err(format!(
                "the window's {name} from {lo} to {hi} holds {} node(s) of the grid's {name}s \
                 ({rlo} to {rhi}, every {}); it needs at least 2",
                (end - start).max(0.0),
                self.step.abs()
            ));
        }
        Ok((start as usize, end as usize))
    }
}

/// The values of the 1-D coordinate variable of dimension `dim`.
pub(super) fn coordinate(file: &NcFile, dim: &str, var: &str) -> Result<Vec<f64>, String> {
    let Ok(v) = file.variable(dim) else {
        return Err(format!(
            "`{var}`'s dimension `{dim}` has no coordinate variable `{dim}` (CF needs one, \
             holding the {dim} of every node)"
        ));
    };
    if v.dimensions().len() != 1 || v.dimensions()[0].name != dim {
        return Err(format!(
            "`{dim}` is not a coordinate variable: it should have the one dimension `{dim}`"
        ));
    }
    let vals = file
        .read_variable_as_f64(dim)
        .map_err(|e| format!("cannot read coordinate `{dim}`: {e}"))?;
    Ok(vals.iter().copied().collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_descending_axis_has_a_negative_step_and_windows_in_file_order() {
        let c: Vec<f64> = (0..10).map(|i| 50.0 - 0.25 * i as f64).collect();
        let r = Regular::of("lat", &c).unwrap();
        assert_eq!((r.first, r.step, r.n), (50.0, -0.25, 10));
        assert_eq!(r.range(), (47.75, 50.0));
        // 49.0 .. 49.6: nodes 50 - 0.25 i in it are i = 2 (49.5), 3, 4 (49.0).
        assert_eq!(r.window("latitude", 49.6, 49.0).unwrap(), (2, 5));
        assert!(r.window("latitude", 49.1, 49.2).is_err());
    }

    #[test]
    fn uneven_axes_are_refused_with_the_node() {
        let e = Regular::of("lat", &[0.0, 1.0, 2.5, 3.0]).unwrap_err();
        assert!(e.contains("value 2 is 2.5"), "{e}");
    }
}
