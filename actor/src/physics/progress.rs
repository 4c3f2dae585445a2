//! Progress of long computations (generating a turbulence box, building a look-up table), reported
//! to an observer: the physics says how far it is, the caller decides how to show it (the command
//! line adapts this to terminal progress bars in `crate::env::progress_bar`).

/// Receives progress reports. Every method does nothing unless an observer overrides it; reports
/// may come from several threads at once.
pub trait Progress: Sync {
    /// Work of `total` units begins; the count of done units restarts at 0.
    fn begin(&self, _total: u64) {}
    /// What is being done now, e.g. `seed 7: FFT u`.
    fn describe(&self, _what: &str) {}
    /// `units` more units are done.
    fn advance(&self, _units: u64) {}
}

/// An observer that ignores every report.
#[derive(Debug, Clone, Copy, Default)]
pub struct Silent;

impl Progress for Silent {}

/// Passes reports on to `inner`, with `prefix` put before every description (e.g. which box of a
/// library is being generated).
pub struct Prefixed<'a> {
    /// The observer that receives the reports.
    pub inner: &'a dyn Progress,
    /// Put before every description, followed by `: `.
    pub prefix: String,
}

impl Progress for Prefixed<'_> {
    fn begin(&self, total: u64) {
        self.inner.begin(total);
    }

    fn describe(&self, what: &str) {
        self.inner.describe(&format!("{}: {what}", self.prefix));
    }

    fn advance(&self, units: u64) {
        self.inner.advance(units);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Mutex;

    /// Records every report as text.
    #[derive(Default)]
    struct Log(Mutex<Vec<String>>);

    impl Progress for Log {
        fn begin(&self, total: u64) {
            self.0.lock().unwrap().push(format!("begin {total}"));
        }
        fn describe(&self, what: &str) {
            self.0.lock().unwrap().push(what.to_string());
        }
        fn advance(&self, units: u64) {
            self.0.lock().unwrap().push(format!("+{units}"));
        }
    }

    #[test]
    fn prefixed_reports_reach_the_inner_observer() {
        let log = Log::default();
        let prefixed = Prefixed {
            inner: &log,
            prefix: "box 2/16".into(),
        };
        prefixed.begin(3);
        prefixed.describe("FFT u");
        prefixed.advance(2);
        Silent.advance(1);
        assert_eq!(*log.0.lock().unwrap(), ["begin 3", "box 2/16: FFT u", "+2"]);
    }
}
