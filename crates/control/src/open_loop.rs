//! A piecewise-constant torque schedule.

use crate::{Controller, Measurement, TorqueCommand};

pub use flexhil_core::task::MAX_ENTRIES;

/// `τ(t)` = the torque of the last entry whose start time is `≤ t` (zero before the first).
#[derive(Debug, Clone)]
pub struct OpenLoop {
    start_s: [f64; MAX_ENTRIES],
    tau_n_m: [[f64; 2]; MAX_ENTRIES],
    len: usize,
}

/// A schedule that is too long or not sorted by time.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScheduleError {
    /// More than [`MAX_ENTRIES`] entries.
    #[error("{0} schedule entries: allowed at most {MAX_ENTRIES}")]
    TooLong(usize),
    /// Start times must increase.
    #[error("schedule entry {0} starts before the one before it")]
    NotSorted(usize),
}

impl OpenLoop {
    /// A schedule of `(start_s, [τ1, τ2] N·m)` entries in increasing time.
    ///
    /// ```
    /// use flexhil_control::open_loop::{OpenLoop, ScheduleError};
    /// use flexhil_control::{Controller, Measurement};
    ///
    /// let mut c = OpenLoop::new(&[(0.5, [1.0, 0.0]), (1.0, [0.0, -1.0])])?;
    /// let at = |t_s| Measurement { t_s, ..Measurement::default() };
    /// assert_eq!(c.step(&at(0.0)).tau_n_m, [0.0, 0.0], "zero before the first entry");
    /// assert_eq!(c.step(&at(0.5)).tau_n_m, [1.0, 0.0]);
    /// assert_eq!(c.step(&at(7.0)).tau_n_m, [0.0, -1.0], "the last entry holds");
    ///
    /// let unsorted = OpenLoop::new(&[(1.0, [1.0, 0.0]), (0.5, [0.0; 2])]);
    /// assert_eq!(unsorted.unwrap_err(), ScheduleError::NotSorted(1));
    /// # Ok::<(), ScheduleError>(())
    /// ```
    pub fn new(entries: &[(f64, [f64; 2])]) -> Result<Self, ScheduleError> {
        if entries.len() > MAX_ENTRIES {
            return Err(ScheduleError::TooLong(entries.len()));
        }
        let mut s = OpenLoop {
            start_s: [0.0; MAX_ENTRIES],
            tau_n_m: [[0.0; 2]; MAX_ENTRIES],
            len: entries.len(),
        };
        for (i, (t, tau)) in entries.iter().enumerate() {
            if i > 0 && *t < entries[i - 1].0 {
                return Err(ScheduleError::NotSorted(i));
            }
            s.start_s[i] = *t;
            s.tau_n_m[i] = *tau;
        }
        Ok(s)
    }
}

impl Controller for OpenLoop {
    fn step(&mut self, m: &Measurement) -> TorqueCommand {
        let mut tau = [0.0; 2];
        for i in 0..self.len {
            if self.start_s[i] <= m.t_s {
                tau = self.tau_n_m[i];
            }
        }
        TorqueCommand { tau_n_m: tau }
    }
}
