//! ESRI ASCII grids (`.asc`), docs/architecture.md "Terrain input".
//!
//! Format: a header of `key value` lines, keys case-insensitive and in any
//! order: `ncols`, `nrows`, `xllcorner` or `xllcenter`, `yllcorner` or
//! `yllcenter`, `cellsize`, optional `NODATA_value`; then `nrows` rows of
//! `ncols` numbers, the first row being the northernmost. Values are tokens
//! separated by any whitespace and may span lines arbitrarily, but exactly
//! `nrows · ncols` of them are required. `xllcorner` is the lower-left corner
//! of the lower-left cell (its centre is `corner + cellsize/2`), `xllcenter`
//! that cell's centre.
//!
//! The parser is strict and never panics: every problem is a [`GridError`]
//! naming the header key or the line (counted from 1) to fix. Grids larger
//! than [`MAX_CELLS`] cells are refused before anything is allocated.
//!
//! Units: coordinates and `cellsize` in field units (metres for real
//! terrain); values in the field's unit.

use std::path::Path;

use super::grid::{AscGrid, GridError, MAX_CELLS};

/// The text of an ESRI ASCII grid of `ncols` × `nrows` cells of `cell`
/// whose south-west corner is at `(xll, yll)`, valued `f(x, y)` at the cell
/// centres (for tests and for writing fields such as current grids).
pub fn asc_text(
    (ncols, nrows): (usize, usize),
    (xll, yll, cell): (f64, f64, f64),
    f: impl Fn(f64, f64) -> f64,
) -> String {
    let mut text = format!(
        "ncols {ncols}\nnrows {nrows}\nxllcorner {xll}\nyllcorner {yll}\ncellsize {cell}\n\
         NODATA_value -9999\n"
    );
    for row in (0..nrows).rev() {
        let y = yll + (row as f64 + 0.5) * cell;
        let line: Vec<String> = (0..ncols)
            .map(|c| format!("{}", f(xll + (c as f64 + 0.5) * cell, y)))
            .collect();
        text.push_str(&line.join(" "));
        text.push('\n');
    }
    text
}

impl AscGrid {
    /// Parses the text of an ESRI ASCII grid; `name` becomes [`AscGrid::name`].
    ///
    /// # Errors
    /// [`GridError::Parse`], [`GridError::MissingKey`],
    /// [`GridError::BadHeader`] or [`GridError::WrongCount`], each naming the
    /// key or line at fault.
    pub fn parse(text: &str, name: &str) -> Result<Self, GridError> {
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        if text.trim().is_empty() {
            return Err(GridError::Parse {
                line: 1,
                reason: "empty input; expected an ESRI ASCII grid header \
                         (ncols, nrows, xllcorner, yllcorner, cellsize)"
                    .into(),
            });
        }
        let mut header = Header::default();
        let mut shape: Option<Shape> = None;
        let mut values: Vec<f64> = Vec::new();
        let mut found = 0usize;
        for (idx, raw) in text.lines().enumerate() {
            let line = idx + 1;
            let mut toks = raw.split_whitespace();
            let Some(first) = toks.next() else { continue };
            let s = match shape {
                Some(s) => s,
                None if first.parse::<f64>().is_err() => {
                    header.set(first, toks, line)?;
                    continue;
                }
                None => {
                    let s = header.finish()?;
                    values.reserve(s.count().min(1 << 16));
                    shape = Some(s);
                    s
                }
            };
            for tok in std::iter::once(first).chain(toks) {
                if found < s.count() {
                    values.push(parse_value(tok, line, found, s.ncols)?);
                }
                found += 1;
            }
        }
        let s = match shape {
            Some(s) => s,
            None => header.finish()?,
        };
        if found != s.count() {
            return Err(GridError::WrongCount {
                expected: s.count(),
                found,
                nrows: s.nrows,
                ncols: s.ncols,
            });
        }
        // Text rows run north to south; store south first.
        let values: Vec<f64> = values.chunks(s.ncols).rev().flatten().copied().collect();
        Ok(AscGrid::from_parts(
            s.ncols,
            s.nrows,
            s.cellsize,
            (s.x0, s.y0),
            s.nodata,
            values,
            name,
        ))
    }

    /// Reads and parses the file at `path`; the name is the file stem.
    ///
    /// # Errors
    /// [`GridError::Io`] when the file cannot be read, [`GridError::Parse`]
    /// when it is not UTF-8 text, otherwise as [`AscGrid::parse`].
    pub fn load(path: &Path) -> Result<Self, GridError> {
        let bytes = std::fs::read(path).map_err(|e| GridError::Io {
            path: path.display().to_string(),
            reason: e.to_string(),
        })?;
        let text = std::str::from_utf8(&bytes).map_err(|e| {
            let at = e.valid_up_to();
            GridError::Parse {
                line: 1 + bytes[..at].iter().filter(|&&b| b == b'\n').count(),
                reason: format!("not UTF-8 text (byte {at}); is this an ESRI ASCII grid?"),
            }
        })?;
        let name = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "grid".to_string());
        Self::parse(text, &name)
    }
}

/// A data value: finite number, or a [`GridError::Parse`] naming line, row and column.
fn parse_value(tok: &str, line: usize, index: usize, ncols: usize) -> Result<f64, GridError> {
    let at = || {
        format!(
            "row {} from the north, column {}",
            index / ncols + 1,
            index % ncols + 1
        )
    };
    match tok.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err(GridError::Parse {
            line,
            reason: format!("value {} is not a finite number ({})", show(tok), at()),
        }),
        Err(_) => Err(GridError::Parse {
            line,
            reason: format!("value {} is not a number ({})", show(tok), at()),
        }),
    }
}

/// A token quoted for an error message, shortened and with control
/// characters escaped.
fn show(tok: &str) -> String {
    let mut s: String = tok.chars().take(40).flat_map(char::escape_debug).collect();
    if tok.chars().count() > 40 {
        s.push('…');
    }
    format!("`{s}`")
}

/// The grid's shape and georeference once the header is complete.
#[derive(Debug, Clone, Copy)]
struct Shape {
    ncols: usize,
    nrows: usize,
    cellsize: f64,
    x0: f64,
    y0: f64,
    nodata: Option<f64>,
}

impl Shape {
    fn count(&self) -> usize {
        self.ncols * self.nrows
    }
}

/// Header values as read, each with the key spelling and line it came from.
#[derive(Debug, Default)]
struct Header {
    ncols: Option<(usize, usize)>,
    nrows: Option<(usize, usize)>,
    /// (value, is_corner, key, line)
    xll: Option<(f64, bool, String, usize)>,
    yll: Option<(f64, bool, String, usize)>,
    cellsize: Option<(f64, usize)>,
    nodata: Option<(f64, usize)>,
}

const KEYS: &str =
    "ncols, nrows, xllcorner, xllcenter, yllcorner, yllcenter, cellsize, NODATA_value";

/// A header key being read (lower case) and the line it is on: the
/// parsing of its value and the errors that name it.
struct Key {
    name: String,
    line: usize,
}

impl Key {
    /// The key's value is wrong for `reason`.
    fn bad(&self, reason: String) -> GridError {
        GridError::BadHeader {
            key: self.name.clone(),
            line: self.line,
            reason,
        }
    }

    /// The key was already given on line `first`.
    fn twice(&self, first: usize) -> GridError {
        self.bad(format!("given twice (first on line {first})"))
    }

    /// The value `text` as a finite number.
    fn number(&self, text: &str) -> Result<f64, GridError> {
        match text.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(self.bad(format!("{} is not a finite number", show(text)))),
        }
    }

    /// The value `text` as a count of at least 1.
    fn count(&self, text: &str) -> Result<usize, GridError> {
        match text.parse::<usize>() {
            Ok(0) => Err(self.bad("must be at least 1".into())),
            Ok(n) => Ok(n),
            Err(_) => Err(self.bad(format!("{} is not a positive integer", show(text)))),
        }
    }
}

impl Header {
    /// Records the header line `key value` found on `line`.
    fn set<'a>(
        &mut self,
        key: &str,
        mut rest: impl Iterator<Item = &'a str>,
        line: usize,
    ) -> Result<(), GridError> {
        let lower = key.to_ascii_lowercase();
        let known = matches!(
            lower.as_str(),
            "ncols"
                | "nrows"
                | "xllcorner"
                | "xllcenter"
                | "yllcorner"
                | "yllcenter"
                | "cellsize"
                | "nodata_value"
        );
        if !known {
            let reason = if self.complete() {
                format!("{} is neither a header key nor a number", show(key))
            } else {
                format!("unknown header key {} (expected one of {KEYS})", show(key))
            };
            return Err(GridError::Parse { line, reason });
        }
        let k = Key { name: lower, line };
        let Some(text) = rest.next() else {
            return Err(k.bad("no value after the key".into()));
        };
        if let Some(extra) = rest.next() {
            return Err(k.bad(format!("unexpected {} after the value", show(extra))));
        }
        match k.name.as_str() {
            "ncols" | "nrows" => self.set_size(&k, text),
            "xllcorner" | "xllcenter" | "yllcorner" | "yllcenter" => self.set_origin(&k, text),
            "cellsize" => self.set_cellsize(&k, text),
            _ => self.set_nodata(&k, text),
        }
    }

    /// `ncols` or `nrows`: a positive count, given once.
    fn set_size(&mut self, k: &Key, text: &str) -> Result<(), GridError> {
        let slot = if k.name == "ncols" {
            &mut self.ncols
        } else {
            &mut self.nrows
        };
        if let Some((_, first)) = slot {
            return Err(k.twice(*first));
        }
        *slot = Some((k.count(text)?, k.line));
        Ok(())
    }

    /// `xllcorner`, `xllcenter`, `yllcorner` or `yllcenter`: a finite
    /// number, one key per axis.
    fn set_origin(&mut self, k: &Key, text: &str) -> Result<(), GridError> {
        let lower = &k.name;
        let slot = if lower.starts_with('x') {
            &mut self.xll
        } else {
            &mut self.yll
        };
        if let Some((_, _, key, first)) = slot {
            return Err(k.bad(format!("origin already given by `{key}` on line {first}")));
        }
        *slot = Some((
            k.number(text)?,
            lower.ends_with("corner"),
            lower.clone(),
            k.line,
        ));
        Ok(())
    }

    /// `cellsize`: a positive finite number, given once.
    fn set_cellsize(&mut self, k: &Key, text: &str) -> Result<(), GridError> {
        if let Some((_, first)) = self.cellsize {
            return Err(k.twice(first));
        }
        let v = k.number(text)?;
        if v <= 0.0 {
            return Err(k.bad(format!("must be positive, got {}", show(text))));
        }
        self.cellsize = Some((v, k.line));
        Ok(())
    }

    /// `NODATA_value`: a finite number, given once.
    fn set_nodata(&mut self, k: &Key, text: &str) -> Result<(), GridError> {
        if let Some((_, first)) = self.nodata {
            return Err(k.twice(first));
        }
        self.nodata = Some((k.number(text)?, k.line));
        Ok(())
    }

    fn complete(&self) -> bool {
        self.ncols.is_some()
            && self.nrows.is_some()
            && self.xll.is_some()
            && self.yll.is_some()
            && self.cellsize.is_some()
    }

    /// Checks that every required key is present and the size is acceptable.
    fn finish(&self) -> Result<Shape, GridError> {
        let missing = |key| GridError::MissingKey { key };
        let (ncols, ncols_line) = self.ncols.ok_or(missing("ncols"))?;
        let (nrows, nrows_line) = self.nrows.ok_or(missing("nrows"))?;
        let xll = self.xll.as_ref().ok_or(missing("xllcorner|xllcenter"))?;
        let yll = self.yll.as_ref().ok_or(missing("yllcorner|yllcenter"))?;
        let (cellsize, _) = self.cellsize.ok_or(missing("cellsize"))?;
        let cells = ncols as u128 * nrows as u128;
        if cells > MAX_CELLS as u128 {
            let (key, line) = if ncols >= nrows {
                ("ncols", ncols_line)
            } else {
                ("nrows", nrows_line)
            };
            return Err(GridError::BadHeader {
                key: key.into(),
                line,
                reason: format!(
                    "ncols × nrows = {cells} cells exceeds the limit of {MAX_CELLS} cells"
                ),
            });
        }
        let centre = |v: f64, corner: bool| if corner { v + 0.5 * cellsize } else { v };
        Ok(Shape {
            ncols,
            nrows,
            cellsize,
            x0: centre(xll.0, xll.1),
            y0: centre(yll.0, yll.1),
            nodata: self.nodata.map(|(v, _)| v),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::terrain::Bounds;
    use fleet_common::geom::v2;
    use proptest::prelude::*;

    const SMALL: &str =
        "ncols 3\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 10\nNODATA_value -9999\n\
                         1 2 3\n4 5 -9999\n";

    fn header(ncols: &str, nrows: &str) -> String {
        format!("ncols {ncols}\nnrows {nrows}\nxllcenter 0\nyllcenter 0\ncellsize 1\n")
    }

    #[test]
    fn parses_and_flips_rows() {
        let g = AscGrid::parse(SMALL, "small").unwrap();
        assert_eq!((g.ncols, g.nrows, g.cellsize), (3, 2, 10.0));
        assert_eq!((g.x0, g.y0), (5.0, 5.0));
        assert_eq!(g.get(0, 0), Some(4.0)); // south row is the last text row
        assert_eq!(g.get(1, 1), Some(2.0));
        assert_eq!(g.get(2, 0), None); // NODATA
        assert_eq!(g.get(3, 0), None); // out of range
        assert_eq!(g.min_max(), Some((1.0, 5.0)));
        assert_eq!(g.bounds(), Bounds::new(v2(5.0, 5.0), v2(25.0, 15.0)));
        assert_eq!(g.name, "small");
    }

    #[test]
    fn header_keys_any_order_any_case_values_span_lines() {
        let text = "CELLSIZE 10\nyllcenter 5\nNcols 3\nXLLCENTER 5\nnodata_value -9999\nNROWS 2\n\
                    1 2\n3 4 5\n\n-9999\n";
        let a = AscGrid::parse(text, "a").unwrap();
        let b = AscGrid::parse(SMALL, "a").unwrap();
        assert_eq!(a, b);
    }

    #[test]
    fn sample_is_bilinear_and_none_on_land() {
        let g = AscGrid::parse(SMALL, "small").unwrap();
        assert_eq!(g.sample(v2(5.0, 5.0)), Some(4.0));
        assert_eq!(g.sample(v2(10.0, 5.0)), Some(4.5));
        assert_eq!(g.sample(v2(10.0, 10.0)), Some(3.0)); // (4+5+1+2)/4
        assert_eq!(g.sample(v2(15.0, 15.0)), Some(2.0));
        assert_eq!(g.sample(v2(20.0, 10.0)), None); // touches the NODATA cell
        assert_eq!(g.sample(v2(25.0, 15.0)), Some(3.0)); // centre next to land
        assert_eq!(g.sample(v2(4.9, 10.0)), None); // outside the centres
        assert_eq!(g.sample(v2(f64::NAN, 10.0)), None);
    }

    #[test]
    fn errors_name_the_key_or_line() {
        let e = AscGrid::parse(&(header("2", "2") + "1 2\n3\n"), "x").unwrap_err();
        assert_eq!(
            e,
            GridError::WrongCount {
                expected: 4,
                found: 3,
                nrows: 2,
                ncols: 2
            }
        );
        let e = AscGrid::parse(&(header("2", "2") + "1 2\n3 4 5\n"), "x").unwrap_err();
        assert!(matches!(e, GridError::WrongCount { found: 5, .. }), "{e}");
        let e = AscGrid::parse(&(header("2", "3") + "1 2\n3 4\nabc 6\n"), "x").unwrap_err();
        assert!(matches!(&e, GridError::Parse { line: 8, .. }), "{e}");
        assert!(
            e.to_string().contains("`abc`") && e.to_string().contains("row 3"),
            "{e}"
        );
        let e = AscGrid::parse(&(header("1", "1") + "inf\n"), "x").unwrap_err();
        assert!(matches!(e, GridError::Parse { line: 6, .. }), "{e}");
        let e = AscGrid::parse("ncols 1\nnrows 1\nxllcorner 0\nyllcorner 0\n5\n", "x").unwrap_err();
        assert_eq!(e, GridError::MissingKey { key: "cellsize" });
        let e = AscGrid::parse(
            "ncols 1\nnrows 1\nxllcorner 0\nyllcorner 0\ncellsize -2\n5\n",
            "x",
        )
        .unwrap_err();
        assert!(
            matches!(&e, GridError::BadHeader { key, line: 5, .. } if key == "cellsize"),
            "{e}"
        );
        let e = AscGrid::parse(&(header("0", "1")), "x").unwrap_err();
        assert!(
            matches!(&e, GridError::BadHeader { key, line: 1, .. } if key == "ncols"),
            "{e}"
        );
        let e = AscGrid::parse(&(header("1", "1") + "ncols 1\n1\n"), "x").unwrap_err();
        assert!(
            matches!(&e, GridError::BadHeader { key, line: 6, .. } if key == "ncols"),
            "{e}"
        );
        let e = AscGrid::parse(&(header("1", "1") + "xllcorner 3\n1\n"), "x").unwrap_err();
        assert!(
            matches!(&e, GridError::BadHeader { key, line: 6, .. } if key == "xllcorner"),
            "{e}"
        );
        let e = AscGrid::parse("ncols 1\nfoo 2\n", "x").unwrap_err();
        assert!(matches!(&e, GridError::Parse { line: 2, .. }), "{e}");
        assert!(e.to_string().contains("`foo`"), "{e}");
        let e = AscGrid::parse("ncols abc\n", "x").unwrap_err();
        assert!(
            matches!(&e, GridError::BadHeader { key, .. } if key == "ncols"),
            "{e}"
        );
    }

    #[test]
    fn empty_garbage_and_huge_inputs_are_errors() {
        for text in ["", "   \n\t\n", "\u{feff}"] {
            assert!(matches!(
                AscGrid::parse(text, "x"),
                Err(GridError::Parse { line: 1, .. })
            ));
        }
        let garbage = "\u{0}\u{1}\u{7f}PNG\r\n\u{1a}\n\u{fffd}\u{fffd}";
        assert!(AscGrid::parse(garbage, "x").is_err());
        // 10¹² columns: refused from the header, nothing allocated.
        let e = AscGrid::parse(&(header("1000000000000", "1") + "1 2 3\n"), "x").unwrap_err();
        assert!(
            matches!(&e, GridError::BadHeader { key, line: 1, .. } if key == "ncols"),
            "{e}"
        );
        assert!(e.to_string().contains("100000000"), "{e}");
        // Overflowing product of both sizes.
        let big = usize::MAX.to_string();
        let e = AscGrid::parse(&(header(&big, &big) + "1\n"), "x").unwrap_err();
        assert!(matches!(e, GridError::BadHeader { .. }), "{e}");
        // A declared size within the cap but no data: a count error, cheaply.
        let e = AscGrid::parse(&(header("10000", "10000") + "1\n"), "x").unwrap_err();
        assert!(matches!(e, GridError::WrongCount { found: 1, .. }), "{e}");
    }

    #[test]
    fn one_cell_grid_samples_only_its_centre() {
        let g = AscGrid::parse(&(header("1", "1") + "7\n"), "x").unwrap();
        assert_eq!(g.sample(v2(0.0, 0.0)), Some(7.0));
        assert_eq!(g.sample(v2(0.1, 0.0)), None);
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]
        #[test]
        fn parse_never_panics_on_bytes(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
            let _ = AscGrid::parse(&String::from_utf8_lossy(&bytes), "x");
        }

        #[test]
        fn parse_never_panics_on_gridlike_text(
            body in "[-0-9a-zA-Z_. \n\t]{0,200}",
            ncols in "[-0-9.e]{0,6}",
            nrows in "[-0-9.e]{0,6}",
        ) {
            let _ = AscGrid::parse(&(header(&ncols, &nrows) + &body), "x");
            let _ = AscGrid::parse(&body, "x");
        }
    }
}
