//! The font that figures are drawn with, shipped in the repository so that text renders on a
//! machine without any fonts installed: DejaVu Sans 2.37 (`common/fonts/DejaVuSans.ttf`, as in
//! Debian's `fonts-dejavu-core`; its licence is `common/fonts/DejaVuSans-LICENSE.txt`).
//!
//! The crates that draw (the actor's episode and flow figures, the learner's report figures and
//! learning curve) call [`register_with_plotters`] before drawing and then ask plotters for the
//! family [`SANS_SERIF`]. That function, and `common`'s dependency on plotters, come with the
//! optional `plotters` feature; without it `common` does not depend on plotters.

/// The family name figures ask for.
pub const SANS_SERIF: &str = "sans-serif";

/// DejaVu Sans, regular, as a TrueType file.
pub const DEJAVU_SANS_TTF: &[u8] = include_bytes!("../fonts/DejaVuSans.ttf");

/// The shipped font could not be registered with plotters (its bytes are not a font plotters can
/// load).
#[cfg(feature = "plotters")]
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("the shipped font common/fonts/DejaVuSans.ttf does not load")]
pub struct FontError;

/// Registers [`DEJAVU_SANS_TTF`] with plotters as the regular style of the family [`SANS_SERIF`].
///
/// The registration happens once per process; every later call returns the first call's outcome
/// without registering again, so each figure may call this before it draws.
#[cfg(feature = "plotters")]
pub fn register_with_plotters() -> Result<(), FontError> {
    static REGISTERED: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    let registered = REGISTERED.get_or_init(|| {
        plotters::style::register_font(
            SANS_SERIF,
            plotters::style::FontStyle::Normal,
            DEJAVU_SANS_TTF,
        )
        .is_ok()
    });
    if *registered {
        Ok(())
    } else {
        Err(FontError)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_font_is_a_truetype_file() {
        // TrueType files open with the version 1.0 tag and hold a glyph table.
        assert_eq!(&DEJAVU_SANS_TTF[..4], &[0, 1, 0, 0]);
        assert!(DEJAVU_SANS_TTF.windows(4).any(|w| w == b"glyf"));
    }

    #[cfg(feature = "plotters")]
    #[test]
    fn the_shipped_font_registers_with_plotters_once_and_stays_registered() {
        assert_eq!(register_with_plotters(), Ok(()));
        assert_eq!(register_with_plotters(), Ok(()));
        let font = plotters::style::FontDesc::new(
            plotters::style::FontFamily::Name(SANS_SERIF),
            20.0,
            plotters::style::FontStyle::Normal,
        );
        let (w, h) = font
            .box_size("Gain %")
            .expect("the registered font lays out text");
        assert!(w > 0 && h > 0, "{w} × {h}");
    }
}
