//! The font the actor's figures write their text with: the one shipped in [`common::fonts`],
//! registered with plotters once per process, so text renders on a machine without fonts.

use std::sync::Once;

use common::fonts::{DEJAVU_SANS_TTF, SANS_SERIF};
use plotters::style::FontStyle;

/// The family name to ask plotters for.
pub const FONT: &str = SANS_SERIF;

/// Registers the shipped font with plotters (once per process).
pub fn register_font() {
    static REGISTERED: Once = Once::new();
    REGISTERED.call_once(|| {
        let registered =
            plotters::style::register_font(SANS_SERIF, FontStyle::Normal, DEJAVU_SANS_TTF);
        assert!(
            registered.is_ok(),
            "the shipped font is a valid TrueType file"
        );
    });
}
