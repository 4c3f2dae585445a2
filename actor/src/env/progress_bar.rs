//! Terminal progress bars for the physics' progress reports: an [`indicatif::ProgressBar`] is a
//! [`Progress`] observer (hidden when stderr is not a terminal).

use indicatif::{ProgressBar, ProgressStyle};

use crate::physics::layout::Layout;
use crate::physics::lut::{LutGrid, YawLut};
use crate::physics::optimize::SteadyExpert;
use crate::physics::progress::Progress;
use crate::physics::turbine::Turbine;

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

/// Builds a yaw look-up table, showing a progress bar on the terminal.
pub fn build_lut(
    grid: LutGrid,
    layout: &Layout,
    turbine: &Turbine,
    expert: &SteadyExpert,
) -> YawLut {
    let progress = bar("{msg} [{bar:40}] {pos}/{len} cases, {elapsed} (eta {eta})");
    let lut = YawLut::build(grid, layout, turbine, expert, &progress);
    progress.finish_and_clear();
    lut
}
