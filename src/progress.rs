//! How a bake reports progress, without knowing how it is shown.

/// Receives a bake's progress: first the amount of work, then increments.
pub trait Progress: Sync {
    /// The total amount of work, in the backend's units (rows, light directions).
    fn set_total(&self, total: u64);
    /// `n` more units done.
    fn inc(&self, n: u64);
}

/// Progress that goes nowhere.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoProgress;

impl Progress for NoProgress {
    fn set_total(&self, _: u64) {}
    fn inc(&self, _: u64) {}
}

impl Progress for indicatif::ProgressBar {
    fn set_total(&self, total: u64) {
        self.set_length(total);
    }
    fn inc(&self, n: u64) {
        indicatif::ProgressBar::inc(self, n);
    }
}

/// Milliseconds since `t` (every phase time in `--stats` is taken with it).
pub fn ms_since(t: std::time::Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}
