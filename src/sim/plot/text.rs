//! Text in the bundled font, measured and drawn as plotters' TrueType text (its `ttf` feature,
//! on fontconfig and freetype) did: one em is `size / 1.24` pixels for a text style of `size`
//! (the SVG backend writes that as the `font-size`), a text is as wide as its advances and
//! kerning and one em high, and its baseline is 0.76 em below the top of that box.
//!
//! Plotters' own `ab_glyph` text differs on a bitmap: it puts every glyph's bitmap at the pen
//! position without the glyph's left side bearing, so letters sit unevenly ("1 0.0", "2. 3. 1"),
//! its baseline is half the size below the top, and it measures at a 6.5 % larger scale (for
//! DejaVu Sans) than the SVG text is drawn. [`BundledText`] wraps a backend and takes over
//! its text: measured for both backends, drawn glyph by glyph on the bitmap. Only the legend
//! boxes, which plotters sizes with its own measure, come out about 5 % wider than before.

use ab_glyph::{Font, FontRef, PxScale, ScaleFont, point};
use plotters_backend::text_anchor::{HPos, VPos};
use plotters_backend::{
    BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingBackend, DrawingErrorKind,
};

use super::style::bundled_font;

/// Pixels per em for a text style of `size`, plotters' convention.
fn em_px(size: f64) -> f64 {
    size / 1.24
}

/// Width and height, pixels, of `text` in `font` at `size`: the sum of the advances and kerning,
/// one em high (rounded down, as plotters' TrueType text measured).
fn text_box(font: &FontRef, size: f64, text: &str) -> (i32, i32) {
    let em = em_px(size);
    let mut units = 0.0_f32;
    let mut previous = None;
    for c in text.chars() {
        let id = font.glyph_id(c);
        units += font.h_advance_unscaled(id);
        if let Some(p) = previous {
            units += font.kern_unscaled(p, id);
        }
        previous = Some(id);
    }
    let units_per_em = font.units_per_em().unwrap_or(2048.0);
    ((units * em as f32 / units_per_em) as i32, em as i32)
}

/// A drawing backend whose text is measured in the bundled font and, with `draw_glyphs`, drawn
/// in it glyph by glyph (whatever family the text style names: every text of the figures is in
/// that font).
pub(super) struct BundledText<B> {
    backend: B,
    draw_glyphs: bool,
}

impl<B> BundledText<B> {
    /// For a bitmap backend: text measured and drawn here.
    pub(super) fn raster(backend: B) -> Self {
        BundledText {
            backend,
            draw_glyphs: true,
        }
    }

    /// For a backend that writes text as text (SVG): text measured here, drawn by `backend`.
    pub(super) fn vector(backend: B) -> Self {
        BundledText {
            backend,
            draw_glyphs: false,
        }
    }
}

impl<B: DrawingBackend> DrawingBackend for BundledText<B> {
    type ErrorType = B::ErrorType;

    fn get_size(&self) -> (u32, u32) {
        self.backend.get_size()
    }

    fn ensure_prepared(&mut self) -> Result<(), DrawingErrorKind<B::ErrorType>> {
        self.backend.ensure_prepared()
    }

    fn present(&mut self) -> Result<(), DrawingErrorKind<B::ErrorType>> {
        self.backend.present()
    }

    fn draw_pixel(
        &mut self,
        point: BackendCoord,
        color: BackendColor,
    ) -> Result<(), DrawingErrorKind<B::ErrorType>> {
        self.backend.draw_pixel(point, color)
    }

    fn draw_line<S: BackendStyle>(
        &mut self,
        from: BackendCoord,
        to: BackendCoord,
        style: &S,
    ) -> Result<(), DrawingErrorKind<B::ErrorType>> {
        self.backend.draw_line(from, to, style)
    }

    fn draw_rect<S: BackendStyle>(
        &mut self,
        upper_left: BackendCoord,
        bottom_right: BackendCoord,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<B::ErrorType>> {
        self.backend
            .draw_rect(upper_left, bottom_right, style, fill)
    }

    fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        style: &S,
    ) -> Result<(), DrawingErrorKind<B::ErrorType>> {
        self.backend.draw_path(path, style)
    }

    fn draw_circle<S: BackendStyle>(
        &mut self,
        center: BackendCoord,
        radius: u32,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<B::ErrorType>> {
        self.backend.draw_circle(center, radius, style, fill)
    }

    fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        vert: I,
        style: &S,
    ) -> Result<(), DrawingErrorKind<B::ErrorType>> {
        self.backend.fill_polygon(vert, style)
    }

    fn blit_bitmap(
        &mut self,
        pos: BackendCoord,
        size: (u32, u32),
        src: &[u8],
    ) -> Result<(), DrawingErrorKind<B::ErrorType>> {
        self.backend.blit_bitmap(pos, size, src)
    }

    fn estimate_text_size<S: BackendTextStyle>(
        &self,
        text: &str,
        style: &S,
    ) -> Result<(u32, u32), DrawingErrorKind<B::ErrorType>> {
        let (w, h) = text_box(bundled_font(), style.size(), text);
        Ok((w.max(0) as u32, h.max(0) as u32))
    }

    /// Anchors and rotates the text's box as plotters' default `draw_text` does, and draws the
    /// glyphs in it, antialiased in the text colour.
    fn draw_text<S: BackendTextStyle>(
        &mut self,
        text: &str,
        style: &S,
        pos: BackendCoord,
    ) -> Result<(), DrawingErrorKind<B::ErrorType>> {
        if !self.draw_glyphs {
            return self.backend.draw_text(text, style, pos);
        }
        let color = style.color();
        if color.alpha == 0.0 {
            return Ok(());
        }
        let font = bundled_font();
        let (width, height) = text_box(font, style.size(), text);
        let dx = match style.anchor().h_pos {
            HPos::Left => 0,
            HPos::Center => -width / 2,
            HPos::Right => -width,
        };
        let dy = match style.anchor().v_pos {
            VPos::Top => 0,
            VPos::Center => -height / 2,
            VPos::Bottom => -height,
        };
        let transform = style.transform();
        let (w, h) = self.get_size();
        let em = em_px(style.size()) as f32;
        let units_per_em = font.units_per_em().unwrap_or(2048.0);
        let font = font.as_scaled(PxScale::from(em * font.height_unscaled() / units_per_em));
        let baseline = em - (0.24 * em).trunc();
        let mut pen = 0.0_f32;
        let mut previous = None;
        for c in text.chars() {
            let id = font.glyph_id(c);
            if let Some(p) = previous {
                pen += font.kern(p, id);
            }
            previous = Some(id);
            // Whole-pixel origins, as plotters' TrueType text had.
            let glyph = id.with_scale_and_position(font.scale(), point(pen.trunc(), baseline));
            pen += font.h_advance(id);
            let Some(outline) = font.outline_glyph(glyph) else {
                continue; // A space.
            };
            let origin = outline.px_bounds().min;
            let mut result = Ok(());
            outline.draw(|gx, gy, coverage| {
                if coverage <= 0.0 || result.is_err() {
                    return;
                }
                let x = origin.x as i32 + gx as i32 + dx;
                let y = origin.y as i32 + gy as i32 + dy;
                let (x, y) = transform.transform(x, y);
                let (x, y) = (pos.0 + x, pos.1 + y);
                if (0..w as i32).contains(&x) && (0..h as i32).contains(&y) {
                    let ink = color.mix(f64::from(coverage.min(1.0)));
                    result = self.backend.draw_pixel((x, y), ink);
                }
            });
            result?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use plotters::prelude::*;
    use plotters_backend::text_anchor::Pos;

    use super::super::style::{FONT, TICK_FONT_SIZE, register_font};
    use super::*;

    /// The inked pixels' bounding box (x0, y0, x1, y1) of `text` drawn with its top left corner
    /// at (10, 10) on a white bitmap.
    fn ink(text: &str) -> (i32, i32, i32, i32) {
        register_font();
        let (w, h) = (120_u32, 40_u32);
        let mut buffer = vec![255_u8; (3 * w * h) as usize];
        {
            let mut backend = BundledText::raster(BitMapBackend::with_buffer(&mut buffer, (w, h)));
            let style = TextStyle::from((FONT, TICK_FONT_SIZE).into_font())
                .pos(Pos::new(HPos::Left, VPos::Top));
            backend.draw_text(text, &style, (10, 10)).expect("drawn");
            backend.present().expect("presented");
        }
        let inked = (0..w * h).filter(|k| buffer[3 * *k as usize] < 200);
        let (xs, ys): (Vec<i32>, Vec<i32>) =
            inked.map(|k| ((k % w) as i32, (k / w) as i32)).unzip();
        let (min, max) = (
            |v: &[i32]| *v.iter().min().unwrap(),
            |v: &[i32]| *v.iter().max().unwrap(),
        );
        (min(&xs), min(&ys), max(&xs), max(&ys))
    }

    #[test]
    fn text_is_measured_per_em_as_plotters_truetype_text() {
        let font = bundled_font();
        let size = f64::from(TICK_FONT_SIZE);
        assert_eq!(text_box(font, size, ""), (0, 12));
        let (one, _) = text_box(font, size, "1");
        let (ten, _) = text_box(font, size, "10.0");
        let (rest, _) = text_box(font, size, "0.0");
        assert!((ten - one - rest).abs() <= 1, "{ten} != {one} + {rest}");
    }

    #[test]
    fn glyphs_keep_their_side_bearing_and_sit_in_their_box() {
        let (x0, _, _, _) = ink("1");
        assert!(x0 >= 11, "the ink of `1` starts at {x0}, on the pen at 10");
        let (width, height) = text_box(bundled_font(), f64::from(TICK_FONT_SIZE), "x [m]");
        let (x0, y0, x1, y1) = ink("x [m]");
        assert!(
            x0 >= 10 && x1 <= 10 + width,
            "ink x {x0}..{x1}, box 10..{}",
            10 + width
        );
        // The square brackets reach from above the caps to below the baseline.
        assert!(
            y0 >= 10 && y1 <= 10 + height + 3,
            "ink y {y0}..{y1}, box 10..{}",
            10 + height
        );
    }
}
