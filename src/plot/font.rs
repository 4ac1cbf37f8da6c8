//! The font of every figure: DejaVu Sans, shipped in `assets/fonts/` and compiled in, so figures
//! need no system fonts (plotters' `ab_glyph` text backend has none until one is registered,
//! and fails with `FontUnavailable`).

use std::sync::Once;

use plotters::style::FontStyle;

/// DejaVu Sans (Bitstream Vera derivative, free license: see the DejaVu fonts' LICENSE).
static DEJAVU_SANS: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// The family name the figures ask for.
pub const FAMILY: &str = "sans-serif";

/// Registers DejaVu Sans as `sans-serif` (normal, bold and oblique map to it). Idempotent and
/// thread-safe: call before drawing.
pub fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        for style in [
            FontStyle::Normal,
            FontStyle::Bold,
            FontStyle::Oblique,
            FontStyle::Italic,
        ] {
            if plotters::style::register_font(FAMILY, style, DEJAVU_SANS).is_err() {
                unreachable!("the embedded DejaVu Sans is a valid TrueType font");
            }
        }
    });
}

#[cfg(test)]
mod tests {
    #[test]
    fn registering_twice_is_harmless() {
        super::register_font();
        super::register_font();
    }
}
