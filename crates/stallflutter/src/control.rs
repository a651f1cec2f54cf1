//! Cancellation and progress of a long analysis: a [`Control`] is handed to every
//! long analysis (flutter and static sweeps, the HB branch, march sweeps, calibration,
//! reproduction, studies), which checks its cancel flag at natural points (per speed, per
//! continuation step, per integrator step, per candidate, per point) and reports
//! `(done, total, label)` to its progress callback. A cancelled analysis returns
//! [`Cancelled`] as its error: never a partial result that looks complete.
//!
//! The flag is an `Arc<AtomicBool>` so that the front end (Python's signal handler, a
//! terminal's Ctrl-C) can set it from another thread while the analysis runs.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// The progress callback of a [`Control`]: `(done, total, label)`, where `label` names the
/// stage (e.g. `"flutter"`, `"hb"`, `"march up"`); `total` may grow while a stage runs
/// (a continuation's point limit is an upper bound).
pub type ProgressFn = dyn Fn(usize, usize, &str) + Send + Sync;

/// Cancel flag and progress callback of one analysis run; cheap to clone (shared pointers).
/// [`Control::default`] never cancels and reports nothing.
#[derive(Clone, Default)]
pub struct Control {
    cancel: Option<Arc<AtomicBool>>,
    progress: Option<Arc<ProgressFn>>,
}

impl std::fmt::Debug for Control {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Control")
            .field("cancelled", &self.is_cancelled())
            .field("progress", &self.progress.is_some())
            .finish()
    }
}

/// The error of an analysis stopped through its [`Control`]'s cancel flag.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("cancelled")]
pub struct Cancelled;

impl Control {
    /// A control that never cancels and reports nothing (the same as `default()`).
    pub fn none() -> Control {
        Control::default()
    }

    /// A control whose run stops once `flag` is set (by any thread).
    pub fn with_flag(flag: Arc<AtomicBool>) -> Control {
        Control {
            cancel: Some(flag),
            progress: None,
        }
    }

    /// The same control with `progress` called as the run advances.
    pub fn with_progress(mut self, progress: Arc<ProgressFn>) -> Control {
        self.progress = Some(progress);
        self
    }

    /// The same cancel flag without progress reports: for a sub-analysis whose own counts
    /// would confuse the caller's (e.g. the Hopf search inside an HB run).
    pub fn quiet(&self) -> Control {
        Control {
            cancel: self.cancel.clone(),
            progress: None,
        }
    }

    /// The cancel flag, created on first use, so that a caller can share it (set it to stop).
    pub fn flag(&mut self) -> Arc<AtomicBool> {
        self.cancel
            .get_or_insert_with(|| Arc::new(AtomicBool::new(false)))
            .clone()
    }

    /// Ask the run to stop (it stops at its next check).
    pub fn cancel(&mut self) {
        self.flag().store(true, Ordering::Relaxed);
    }

    /// Whether the run was asked to stop.
    pub fn is_cancelled(&self) -> bool {
        self.cancel
            .as_ref()
            .is_some_and(|f| f.load(Ordering::Relaxed))
    }

    /// `Err(Cancelled)` once the run was asked to stop: the check at a natural point.
    pub fn check(&self) -> Result<(), Cancelled> {
        if self.is_cancelled() {
            Err(Cancelled)
        } else {
            Ok(())
        }
    }

    /// Report `done` of `total` steps of stage `label`.
    pub fn progress(&self, done: usize, total: usize, label: &str) {
        if let Some(p) = &self.progress {
            p(done, total, label);
        }
    }
}

/// Whether `error` or one of its sources is [`Cancelled`].
pub fn is_cancelled(error: &(dyn std::error::Error + 'static)) -> bool {
    let mut e: Option<&(dyn std::error::Error + 'static)> = Some(error);
    while let Some(x) = e {
        if x.is::<Cancelled>() {
            return true;
        }
        e = x.source();
    }
    false
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, thiserror::Error)]
    enum Outer {
        #[error(transparent)]
        Inner(#[from] Inner),
    }
    #[derive(Debug, thiserror::Error)]
    enum Inner {
        #[error("{0}")]
        Cancelled(#[from] Cancelled),
    }

    #[test]
    fn a_flag_set_elsewhere_cancels_and_is_found_through_wrapping_errors() {
        let flag = Arc::new(AtomicBool::new(false));
        let c = Control::with_flag(flag.clone());
        assert_eq!(c.check(), Ok(()));
        flag.store(true, Ordering::Relaxed);
        assert_eq!(c.check(), Err(Cancelled));
        assert!(c.quiet().is_cancelled());
        assert!(!Control::none().is_cancelled());
        let e = Outer::from(Inner::from(Cancelled));
        assert!(is_cancelled(&e));
    }
}
