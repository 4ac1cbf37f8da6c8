//! The figures' font: DejaVu Sans, embedded (assets/fonts/DejaVuSans.ttf), registered with
//! plotters' ab_glyph text backend under the family name "sans-serif". Without registration,
//! plotters with ab_glyph fails every text operation with `FontUnavailable`.

use std::sync::Once;

use plotters::style::{FontStyle, register_font as plotters_register};

/// The family name the figures use.
pub const FAMILY: &str = "sans-serif";

static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
static REGISTER: Once = Once::new();

/// Register the embedded font (idempotent; cheap after the first call).
pub fn register_font() {
    REGISTER.call_once(|| {
        for style in [FontStyle::Normal, FontStyle::Bold] {
            plotters_register(FAMILY, style, FONT)
                .unwrap_or_else(|_| panic!("the embedded DejaVuSans.ttf is a valid font"));
        }
    });
}
