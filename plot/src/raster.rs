//! The PNG backend: everything is rasterised at twice the size and averaged
//! down (anti-aliasing for lines, polygons and markers), text is laid out
//! with `ab_glyph` directly (plotters 0.3.7's own `ab_glyph` text drops each
//! glyph's side bearing, which spaces letters unevenly), and strokes are
//! drawn as segments with round joins (one coverage mask per translucent
//! stroke, so joins do not darken). The result is written by plotters'
//! `BitMapBackend` (its `image` PNG encoder).

use ab_glyph::{point, Font, FontRef, PxScale, ScaleFont};
use plotters::prelude::*;
use plotters_backend::text_anchor::{HPos, VPos};
use plotters_backend::{
    BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingErrorKind,
};
use std::path::Path;

/// Supersampling factor.
const S: i32 = 2;

#[derive(Debug)]
pub(super) struct RasterError(String);

impl std::fmt::Display for RasterError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for RasterError {}

type Res = Result<(), DrawingErrorKind<RasterError>>;

/// A stroke style at supersampled size.
struct Pen {
    color: BackendColor,
    width: u32,
}

impl BackendStyle for Pen {
    fn color(&self) -> BackendColor {
        self.color
    }
    fn stroke_width(&self) -> u32 {
        self.width
    }
}

/// Pixel bounds (x0, y0, x1, y1), inclusive.
type Bounds = (i32, i32, i32, i32);

/// A supersampled RGB surface, or a coverage mask (and the bounds of what
/// was drawn into it) when `mask` is set.
struct Surface<'b> {
    w: i32,
    h: i32,
    rgb: &'b mut [u8],
    mask: Option<(&'b mut [u8], &'b mut Bounds)>,
}

impl DrawingBackend for Surface<'_> {
    type ErrorType = RasterError;
    fn get_size(&self) -> (u32, u32) {
        (self.w as u32, self.h as u32)
    }
    fn ensure_prepared(&mut self) -> Res {
        Ok(())
    }
    fn present(&mut self) -> Res {
        Ok(())
    }
    fn draw_pixel(&mut self, (x, y): BackendCoord, c: BackendColor) -> Res {
        if x < 0 || y < 0 || x >= self.w || y >= self.h {
            return Ok(());
        }
        let i = (y * self.w + x) as usize;
        let a = c.alpha.clamp(0.0, 1.0);
        match &mut self.mask {
            Some((m, bb)) => {
                m[i] = m[i].max((a * 255.0).round() as u8);
                **bb = (bb.0.min(x), bb.1.min(y), bb.2.max(x), bb.3.max(y));
            }
            None => blend(&mut self.rgb[3 * i..3 * i + 3], c.rgb, a),
        }
        Ok(())
    }
}

fn blend(px: &mut [u8], rgb: (u8, u8, u8), a: f64) {
    for (p, c) in px.iter_mut().zip([rgb.0, rgb.1, rgb.2]) {
        *p = (f64::from(*p) * (1.0 - a) + f64::from(c) * a).round() as u8;
    }
}

/// A stroke of `width` (supersampled px): a quad per segment, a disc per joint.
fn stroke(s: &mut Surface<'_>, pts: &[BackendCoord], color: BackendColor, width: u32) -> Res {
    if width <= 1 {
        for seg in pts.windows(2) {
            s.draw_line(seg[0], seg[1], &Pen { color, width: 1 })?;
        }
        return Ok(());
    }
    let r = f64::from(width) / 2.0;
    for seg in pts.windows(2) {
        let (a, b) = (seg[0], seg[1]);
        let (dx, dy) = (f64::from(b.0 - a.0), f64::from(b.1 - a.1));
        let l = dx.hypot(dy);
        if l == 0.0 {
            continue;
        }
        let (nx, ny) = (-dy / l * r, dx / l * r);
        let q = |p: BackendCoord, sx: f64| {
            let x = f64::from(p.0) + 0.5 + sx * nx;
            let y = f64::from(p.1) + 0.5 + sx * ny;
            (x.floor() as i32, y.floor() as i32)
        };
        s.fill_polygon([q(a, 1.0), q(b, 1.0), q(b, -1.0), q(a, -1.0)], &color)?;
    }
    if width >= 3 {
        let n = pts.len();
        for p in pts.iter().take(n.saturating_sub(1)).skip(1) {
            s.draw_circle(
                *p,
                (r - 0.5).max(1.0) as u32,
                &Pen { color, width: 1 },
                true,
            )?;
        }
    }
    Ok(())
}

/// The PNG figure of `size` logical pixels, written to `path` on `present`.
pub(super) struct Png<'a> {
    path: &'a Path,
    size: (u32, u32),
    rgb: Vec<u8>,
    mask: Vec<u8>,
    font: FontRef<'static>,
    written: bool,
}

impl<'a> Png<'a> {
    pub(crate) fn new(
        path: &'a Path,
        size: (u32, u32),
        font: &'static [u8],
    ) -> Result<Self, ab_glyph::InvalidFont> {
        let n = (size.0 as usize * S as usize) * (size.1 as usize * S as usize);
        Ok(Png {
            path,
            size,
            rgb: vec![255; 3 * n],
            mask: vec![0; n],
            font: FontRef::try_from_slice(font)?,
            written: false,
        })
    }

    fn surface(&mut self) -> Surface<'_> {
        Surface {
            w: self.size.0 as i32 * S,
            h: self.size.1 as i32 * S,
            rgb: &mut self.rgb,
            mask: None,
        }
    }

    /// Strokes a path: opaque ones straight onto the image, translucent
    /// ones through the coverage mask (each pixel blended once).
    fn path(&mut self, pts: &[BackendCoord], style: BackendColor, width: u32) -> Res {
        let pts: Vec<BackendCoord> = pts.iter().map(|p| (p.0 * S, p.1 * S)).collect();
        let width = width * S as u32;
        if style.alpha >= 1.0 {
            return stroke(&mut self.surface(), &pts, style, width);
        }
        let (w, h) = (self.size.0 as i32 * S, self.size.1 as i32 * S);
        let mut bb = (i32::MAX, i32::MAX, i32::MIN, i32::MIN);
        let opaque = BackendColor {
            alpha: 1.0,
            rgb: style.rgb,
        };
        let mut m = Surface {
            w,
            h,
            rgb: &mut [],
            mask: Some((&mut self.mask, &mut bb)),
        };
        stroke(&mut m, &pts, opaque, width)?;
        for y in bb.1.max(0)..=bb.3.min(h - 1) {
            for x in bb.0.max(0)..=bb.2.min(w - 1) {
                let i = (y * w + x) as usize;
                if self.mask[i] > 0 {
                    let a = style.alpha * f64::from(self.mask[i]) / 255.0;
                    blend(&mut self.rgb[3 * i..3 * i + 3], style.rgb, a);
                    self.mask[i] = 0;
                }
            }
        }
        Ok(())
    }

    /// Glyph pixels of `text` at `size` (logical px) relative to the anchor,
    /// before rotation, and the text's (width, height).
    fn layout(&self, text: &str, size: f64, h: HPos, v: VPos) -> (Vec<(i32, i32, f32)>, f32, f32) {
        let font = self.font.as_scaled(PxScale::from(size as f32 * S as f32));
        let width = {
            let (mut x, mut prev) = (0.0, None);
            for c in text.chars() {
                let id = font.glyph_id(c);
                x += prev.map_or(0.0, |p| font.kern(p, id)) + font.h_advance(id);
                prev = Some(id);
            }
            x
        };
        let height = font.ascent() - font.descent();
        let dx = match h {
            HPos::Left => 0.0,
            HPos::Center => -width / 2.0,
            HPos::Right => -width,
        };
        let dy = match v {
            VPos::Top => 0.0,
            VPos::Center => -height / 2.0,
            VPos::Bottom => -height,
        };
        let mut px = Vec::new();
        let (mut caret, mut prev) = (0.0, None);
        for c in text.chars() {
            let id = font.glyph_id(c);
            caret += prev.map_or(0.0, |p| font.kern(p, id));
            let g = id.with_scale_and_position(font.scale(), point(dx + caret, dy + font.ascent()));
            if let Some(o) = self.font.outline_glyph(g) {
                let b = o.px_bounds();
                let (x0, y0) = (b.min.x as i32, b.min.y as i32);
                o.draw(|x, y, cov| px.push((x0 + x as i32, y0 + y as i32, cov.min(1.0))));
            }
            caret += font.h_advance(id);
            prev = Some(id);
        }
        (px, width / S as f32, height / S as f32)
    }
}

impl DrawingBackend for Png<'_> {
    type ErrorType = RasterError;

    fn get_size(&self) -> (u32, u32) {
        self.size
    }

    fn ensure_prepared(&mut self) -> Res {
        Ok(())
    }

    /// Averages the supersampled image down and writes the PNG.
    fn present(&mut self) -> Res {
        if self.written {
            return Ok(());
        }
        let (w, h) = (self.size.0 as usize, self.size.1 as usize);
        let sw = w * S as usize;
        let mut small = vec![0u8; 3 * w * h];
        for y in 0..h {
            for x in 0..w {
                for c in 0..3 {
                    let mut sum = 0u32;
                    for j in 0..S as usize {
                        for i in 0..S as usize {
                            let k = 3 * ((y * S as usize + j) * sw + x * S as usize + i) + c;
                            sum += u32::from(self.rgb[k]);
                        }
                    }
                    small[3 * (y * w + x) + c] = (sum as f32 / (S * S) as f32).round() as u8;
                }
            }
        }
        let err = |e: String| DrawingErrorKind::DrawingError(RasterError(e));
        let mut png = BitMapBackend::new(self.path, self.size);
        png.blit_bitmap((0, 0), self.size, &small)
            .map_err(|e| err(e.to_string()))?;
        png.present().map_err(|e| err(e.to_string()))?;
        self.written = true;
        Ok(())
    }

    fn draw_pixel(&mut self, (x, y): BackendCoord, color: BackendColor) -> Res {
        let mut s = self.surface();
        for j in 0..S {
            for i in 0..S {
                s.draw_pixel((x * S + i, y * S + j), color)?;
            }
        }
        Ok(())
    }

    fn draw_line<St: BackendStyle>(
        &mut self,
        from: BackendCoord,
        to: BackendCoord,
        style: &St,
    ) -> Res {
        self.path(&[from, to], style.color(), style.stroke_width())
    }

    fn draw_path<St: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        style: &St,
    ) -> Res {
        let pts: Vec<BackendCoord> = path.into_iter().collect();
        self.path(&pts, style.color(), style.stroke_width())
    }

    fn draw_rect<St: BackendStyle>(
        &mut self,
        ul: BackendCoord,
        br: BackendCoord,
        style: &St,
        fill: bool,
    ) -> Res {
        if !fill {
            let (a, b) = (ul, br);
            let pts = [a, (b.0, a.1), b, (a.0, b.1), a];
            return self.path(&pts, style.color(), style.stroke_width());
        }
        let (a, b) = ((ul.0 * S, ul.1 * S), (br.0 * S + S - 1, br.1 * S + S - 1));
        self.surface().draw_rect(
            a,
            b,
            &Pen {
                color: style.color(),
                width: 1,
            },
            true,
        )
    }

    fn draw_circle<St: BackendStyle>(
        &mut self,
        c: BackendCoord,
        r: u32,
        style: &St,
        fill: bool,
    ) -> Res {
        let pen = Pen {
            color: style.color(),
            width: style.stroke_width() * S as u32,
        };
        self.surface()
            .draw_circle((c.0 * S, c.1 * S), r * S as u32, &pen, fill)
    }

    fn fill_polygon<St: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        vert: I,
        style: &St,
    ) -> Res {
        let v: Vec<BackendCoord> = vert.into_iter().map(|p| (p.0 * S, p.1 * S)).collect();
        self.surface().fill_polygon(
            v,
            &Pen {
                color: style.color(),
                width: 1,
            },
        )
    }

    fn draw_text<T: BackendTextStyle>(&mut self, text: &str, style: &T, pos: BackendCoord) -> Res {
        let color = style.color();
        if color.alpha == 0.0 {
            return Ok(());
        }
        let anchor = style.anchor();
        let (px, _, _) = self.layout(text, style.size(), anchor.h_pos, anchor.v_pos);
        let trans = style.transform();
        let mut s = self.surface();
        for (x, y, cov) in px {
            let (x, y) = trans.transform(x, y);
            let c = BackendColor {
                alpha: color.alpha * f64::from(cov),
                rgb: color.rgb,
            };
            s.draw_pixel((pos.0 * S + x, pos.1 * S + y), c)?;
        }
        Ok(())
    }

    fn estimate_text_size<T: BackendTextStyle>(
        &self,
        text: &str,
        style: &T,
    ) -> Result<(u32, u32), DrawingErrorKind<RasterError>> {
        let (_, w, h) = self.layout(text, style.size(), HPos::Left, VPos::Top);
        Ok((w.ceil() as u32, h.ceil() as u32))
    }
}
