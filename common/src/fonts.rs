//! The font that figures are drawn with, shipped in the repository so that text renders on a
//! machine without any fonts installed: DejaVu Sans 2.37 (`common/fonts/DejaVuSans.ttf`, as in
//! Debian's `fonts-dejavu-core`; its licence is `common/fonts/DejaVuSans-LICENSE.txt`).
//!
//! The crates that draw (the actor's episode figure, the learner's learning curve) register these
//! bytes with plotters under the family name [`SANS_SERIF`] before drawing; `common` itself does
//! not depend on plotters.

/// The family name figures ask for.
pub const SANS_SERIF: &str = "sans-serif";

/// DejaVu Sans, regular, as a TrueType file.
pub const DEJAVU_SANS_TTF: &[u8] = include_bytes!("../fonts/DejaVuSans.ttf");

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_font_is_a_truetype_file() {
        // TrueType files open with the version 1.0 tag and hold a glyph table.
        assert_eq!(&DEJAVU_SANS_TTF[..4], &[0, 1, 0, 0]);
        assert!(DEJAVU_SANS_TTF.windows(4).any(|w| w == b"glyf"));
    }
}
