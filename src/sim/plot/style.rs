//! The look shared by all figures: sizes and margins in pixels, the font and its sizes, dash
//! pattern, legend geometry and the colour of every series.
//!
//! The font is bundled: DejaVu Sans (`fonts/DejaVuSans.ttf`, licence in `fonts/LICENSE`), read
//! by the pure-Rust `ab_glyph`, so that no system font library (fontconfig, freetype) or
//! installed font is needed. [`register_font`] hands it to plotters, which sizes the legends
//! with it; `text.rs` measures every other text, and draws the PNG text, with [`bundled_font`].

use std::sync::{Once, OnceLock};

use ab_glyph::FontRef;
use plotters::style::{FontStyle, RGBColor};

/// Default figure size, pixels.
pub(super) const FIGURE_SIZE: (u32, u32) = (1000, 700);
/// Smallest and largest height of the top view, whose height follows the aspect of the walk,
/// pixels.
pub(super) const TOP_VIEW_HEIGHT: (u32, u32) = (500, 900);
/// Estimated height of a caption, pixels (only used to choose the top view height).
pub(super) const CAPTION_HEIGHT_ESTIMATE: u32 = 40;
/// Margin around every chart, pixels.
pub(super) const MARGIN: u32 = 12;
/// Height of the x label area (tick labels and axis description), pixels.
pub(super) const X_LABEL_AREA: u32 = 45;
/// Width of the y label area, pixels.
pub(super) const Y_LABEL_AREA: u32 = 70;

/// Font family of every text; the name the bundled font is registered under (and the family
/// the SVG files name).
pub(super) const FONT: &str = "sans-serif";
/// Font size of a figure caption.
pub(super) const CAPTION_FONT_SIZE: u32 = 24;
/// Font size of the tick labels.
pub(super) const TICK_FONT_SIZE: u32 = 15;
/// Font size of the axis descriptions.
pub(super) const AXIS_DESC_FONT_SIZE: u32 = 17;
/// Font size of the legend.
pub(super) const LEGEND_FONT_SIZE: u32 = 15;

/// Dash length of dashed lines, pixels.
pub(super) const DASH: u32 = 6;
/// Gap between the dashes of dashed lines, pixels.
pub(super) const DASH_GAP: u32 = 4;
/// Length of a line sample in a legend, pixels.
pub(super) const LEGEND_SAMPLE: i32 = 24;
/// Approximate size of a legend box as fractions of the plotting area (width, height).
pub(super) const LEGEND_BOX: (f64, f64) = (0.3, 0.35);

/// Footprints in the top view.
pub(super) const FOOTPRINT_GREY: RGBColor = RGBColor(110, 110, 110);
/// Ankle paths in the top view.
pub(super) const ANKLE_GREY: RGBColor = RGBColor(150, 150, 150);
/// The CoM, in every figure.
pub(super) const COM_RED: RGBColor = RGBColor(220, 30, 30);
/// The mean velocity over the horizon.
pub(super) const MEAN_GREEN: RGBColor = RGBColor(0, 150, 0);
/// The reference velocity.
pub(super) const REFERENCE_BLUE: RGBColor = RGBColor(30, 60, 220);
/// Left single support band.
pub(super) const LEFT_BAND: RGBColor = RGBColor(60, 120, 230);
/// Right single support band.
pub(super) const RIGHT_BAND: RGBColor = RGBColor(240, 140, 30);
/// Double support band.
pub(super) const DOUBLE_BAND: RGBColor = RGBColor(120, 120, 120);
/// Opacity of the support bands.
pub(super) const BAND_ALPHA: f64 = 0.2;
/// Major grid lines.
pub(super) const GRID_BOLD: RGBColor = RGBColor(205, 205, 205);
/// Minor grid lines.
pub(super) const GRID_LIGHT: RGBColor = RGBColor(238, 238, 238);
/// Legend border.
pub(super) const LEGEND_BORDER: RGBColor = RGBColor(160, 160, 160);

/// DejaVu Sans 2.37, Book.
static DEJAVU_SANS: &[u8] = include_bytes!("fonts/DejaVuSans.ttf");

/// Registers the bundled font with plotters as [`FONT`], once per process. Plotters looks its
/// fonts up there only (there is no system font lookup), so this comes before any drawing.
pub(super) fn register_font() {
    static REGISTERED: Once = Once::new();
    REGISTERED.call_once(|| {
        let registered = plotters::style::register_font(FONT, FontStyle::Normal, DEJAVU_SANS);
        assert!(registered.is_ok(), "the bundled DejaVuSans.ttf parses");
    });
}

/// The bundled font, parsed once.
pub(super) fn bundled_font() -> &'static FontRef<'static> {
    static PARSED: OnceLock<FontRef<'static>> = OnceLock::new();
    PARSED.get_or_init(|| {
        FontRef::try_from_slice(DEJAVU_SANS).expect("the bundled DejaVuSans.ttf parses")
    })
}

#[cfg(test)]
mod tests {
    use plotters::style::FontDesc;

    use super::*;

    #[test]
    fn registered_font_measures_text() {
        register_font();
        register_font();
        let font = FontDesc::new(FONT.into(), f64::from(TICK_FONT_SIZE), FontStyle::Normal);
        let (w, h) = font
            .box_size("t [s]")
            .expect("the registered font is found");
        assert!(w > 10 && h > 5, "{w} x {h} px");
        let (wide, _) = font.box_size("t [s] — CoM").expect("non-ASCII text");
        assert!(wide > w);
    }
}
