//! The limits more than one process of the rig checks: how long a run may be, how short the
//! control period, and the ranges of the scenario keys a driver reads itself (it cannot read
//! the scenario crate's table of limits). One constant each, so that the launcher, the drivers,
//! the controller, the recorder and the offline commands refuse the same values with the same
//! words; the scenario's table of limits builds its rows from these.

use std::ops::RangeInclusive;

/// The longest run any process accepts, s (a year: past it a duration is a mistake).
pub const MAX_RUN_S: f64 = 3.2e7;

/// The control periods the rig accepts (`timing.control_period_s`), s: 10 µs (the loop's
/// floor on a PREEMPT_RT machine) to 0.1 s (slower is no longer a motion-control loop).
pub const CONTROL_PERIOD_S: RangeInclusive<f64> = 1e-5..=0.1;

/// `hil.activation_ticks`: consecutive on-time commands before a drive activates (at most
/// 100 s at 1 kHz).
pub const ACTIVATION_TICKS: RangeInclusive<u32> = 1..=100_000;

/// `hil.deadline.hold_ticks`: ticks a drive holds its last command through late ones.
pub const HOLD_TICKS: RangeInclusive<u32> = 0..=100_000;

/// The longest wait for a live viewer (`flexhil run --live-wait`, the monitor's
/// `wait_viewer_s`), s (an hour: a viewer that has not come by then will not).
pub const MAX_LIVE_WAIT_S: f64 = 3600.0;

/// What a run length allows, as every refusal of one says it (`--duration`, `--seconds`,
/// the scenario's `run.duration_s`).
pub fn run_length_allowed() -> String {
    format!("allowed: a number of seconds > 0 and at most {MAX_RUN_S:e}")
}

/// A run length (`--duration`, `--seconds`) outside `(0, MAX_RUN_S]`.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("{flag} {value}: {}", run_length_allowed())]
pub struct BadRunLength {
    /// The flag or key.
    pub flag: &'static str,
    /// The value given, s.
    pub value: f64,
}

/// `value` if it is a run length any process accepts, else the error naming `flag`.
pub fn check_run_s(flag: &'static str, value: f64) -> Result<f64, BadRunLength> {
    if value.is_finite() && value > 0.0 && value <= MAX_RUN_S {
        Ok(value)
    } else {
        Err(BadRunLength { flag, value })
    }
}

/// A control period outside [`CONTROL_PERIOD_S`].
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error(
    "timing.control_period_s = {value}: allowed: {} to {} s",
    CONTROL_PERIOD_S.start(),
    CONTROL_PERIOD_S.end()
)]
pub struct BadPeriod {
    /// The value given, s.
    pub value: f64,
}

/// `period_s` if the rig accepts it as its control period.
pub fn check_period_s(period_s: f64) -> Result<f64, BadPeriod> {
    if period_s.is_finite() && CONTROL_PERIOD_S.contains(&period_s) {
        Ok(period_s)
    } else {
        Err(BadPeriod { value: period_s })
    }
}

/// A period in whole nanoseconds, rounded to the nearest (the one conversion of the rig:
/// the driver's cycle, the controller's spin window, the jitter bench's rates).
pub fn period_ns(period_s: f64) -> u64 {
    (period_s * 1e9).round() as u64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn run_lengths_outside_a_year_or_not_positive_are_refused_by_name() {
        assert_eq!(check_run_s("--duration", 2.5), Ok(2.5));
        for v in [0.0, -1.0, f64::NAN, f64::INFINITY, MAX_RUN_S * 2.0] {
            let e = check_run_s("--duration", v).unwrap_err();
            assert!(e.to_string().starts_with("--duration "), "{e}");
            assert!(e.to_string().contains("at most 3.2e7"), "{e}");
        }
    }

    #[test]
    fn periods_are_checked_against_the_one_range_and_rounded_to_ns() {
        assert_eq!(check_period_s(1e-3), Ok(1e-3));
        assert!(check_period_s(0.5).is_err());
        assert!(check_period_s(1e-6).is_err());
        assert_eq!(
            check_period_s(0.0).unwrap_err().to_string(),
            "timing.control_period_s = 0: allowed: 0.00001 to 0.1 s"
        );
        assert_eq!(period_ns(1e-3), 1_000_000);
        assert_eq!(period_ns(1e-4), 100_000);
        // 0.0003 s is 299 999.999… ns in binary: rounded, not truncated
        assert_eq!(period_ns(0.0003), 300_000);
    }
}
