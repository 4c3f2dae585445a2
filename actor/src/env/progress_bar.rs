//! Terminal progress bars for the physics' progress reports: an [`indicatif::ProgressBar`] is a
//! [`Progress`] observer (hidden when stderr is not a terminal).

use indicatif::{ProgressBar, ProgressStyle};

use crate::physics::progress::Progress;

impl Progress for ProgressBar {
    fn begin(&self, total: u64) {
        self.set_length(total);
        self.set_position(0);
    }

    fn describe(&self, what: &str) {
        self.set_message(what.to_string());
    }

    fn advance(&self, units: u64) {
        self.inc(units);
    }
}

/// A bar on stderr drawn with the indicatif `template` (`{msg}` shows the physics' descriptions).
pub fn bar(template: &str) -> ProgressBar {
    ProgressBar::new(0).with_style(
        ProgressStyle::with_template(template)
            .expect("valid progress template")
            .progress_chars("=> "),
    )
}
