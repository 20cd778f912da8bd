//! `flexhil check-driver`'s flags as the user typed them, checked here (the crate that owns
//! them) with what is allowed, then the check run.

use crate::{check, CheckError, CheckOptions, Report};
use flexhil_driver::cli::{DriverSettings, StartError};
use std::path::PathBuf;

/// The longest watch `--seconds` allows, s (an hour).
pub const MAX_SECONDS: f64 = 3600.0;

/// The bounds `--max-p99-periods` allows, periods.
pub const MAX_P99_PERIODS: std::ops::RangeInclusive<f64> = 1.0..=1000.0;

/// The watch without `--seconds` and without `--probe`, s.
pub const DEFAULT_WATCH_S: f64 = 3.0;

/// `flexhil check-driver`'s flags.
#[derive(Debug, Clone)]
pub struct CheckFlags {
    /// `--domain`.
    pub domain: String,
    /// `--seconds` (default: the probe's sequence alone, or a 3 s watch).
    pub seconds: Option<f64>,
    /// `--probe`.
    pub probe: bool,
    /// `--config`.
    pub config: Option<PathBuf>,
    /// `--max-p99-periods`.
    pub max_p99_periods: f64,
    /// `--no-rt`.
    pub no_rt: bool,
}

/// Why `check-driver` did not judge the driver.
#[derive(Debug, thiserror::Error)]
pub enum CheckDriverError {
    /// `--max-p99-periods` out of range (exit code 2).
    #[error("--max-p99-periods {0}: allowed: {lo} to {hi}", lo = MAX_P99_PERIODS.start(), hi = MAX_P99_PERIODS.end())]
    MaxP99(f64),
    /// `--seconds` out of range (exit code 2).
    #[error("--seconds {0}: allowed: more than 0 and at most {MAX_SECONDS}")]
    Seconds(f64),
    /// The domain or the scenario was refused (exit code 2).
    #[error(transparent)]
    Start(#[from] StartError),
    /// The check could not run (exit code 1).
    #[error(transparent)]
    Check(#[from] CheckError),
}

impl From<flexhil_wire::DomainError> for CheckDriverError {
    fn from(e: flexhil_wire::DomainError) -> Self {
        CheckDriverError::Start(e.into())
    }
}

impl CheckDriverError {
    /// 2 for bad input, 1 when the check could not run.
    pub fn exit_code(&self) -> u8 {
        match self {
            CheckDriverError::Check(_) => 1,
            _ => 2,
        }
    }
}

impl CheckFlags {
    /// The check's options: every flag checked, the driver's settings read (the note of
    /// which scenario was used on stderr).
    pub fn options(self) -> Result<CheckOptions, CheckDriverError> {
        let p99 = self.max_p99_periods;
        if !(p99.is_finite() && MAX_P99_PERIODS.contains(&p99)) {
            return Err(CheckDriverError::MaxP99(p99));
        }
        if let Some(s) = self
            .seconds
            .filter(|s| !(s.is_finite() && *s > 0.0 && *s <= MAX_SECONDS))
        {
            return Err(CheckDriverError::Seconds(s));
        }
        // the probe: its sequence, or longer if asked; a watch: 3 s by default
        let default = if self.probe { 0.0 } else { DEFAULT_WATCH_S };
        flexhil_wire::domain_prefix(&self.domain)?;
        let settings = DriverSettings::load(self.config.as_deref())?;
        if let Some(note) = flexhil_driver::cli::config_note(self.config.as_deref()) {
            flexhil_rt::errln!("{note}");
        }
        // the plant model of the torque probe (a scenario the driver settings accept but
        // that builds no model leaves the torque row inconclusive, saying so)
        let scenario =
            flexhil_scenario::config::Scenario::load_or_default(self.config.as_deref()).ok();
        Ok(CheckOptions {
            scenario,
            domain: self.domain,
            settings,
            seconds: self.seconds.unwrap_or(default),
            probe: self.probe,
            max_p99_periods: p99,
            no_rt: self.no_rt,
            delay_probes_ns: 0,
        })
    }
}

/// `flexhil check-driver`: the flags checked, the driver judged.
pub fn check_driver(flags: CheckFlags) -> Result<Report, CheckDriverError> {
    Ok(check(&flags.options()?)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn flags() -> CheckFlags {
        CheckFlags {
            domain: "d".into(),
            seconds: None,
            probe: false,
            config: None,
            max_p99_periods: 5.0,
            no_rt: true,
        }
    }

    #[test]
    fn bad_flags_are_refused_before_the_domain_is_touched() {
        for f in [
            CheckFlags {
                max_p99_periods: 0.5,
                ..flags()
            },
            CheckFlags {
                seconds: Some(0.0),
                ..flags()
            },
            CheckFlags {
                seconds: Some(MAX_SECONDS * 2.0),
                ..flags()
            },
            CheckFlags {
                domain: "no/slashes".into(),
                ..flags()
            },
        ] {
            let e = f.options().unwrap_err();
            assert_eq!(e.exit_code(), 2, "{e}");
        }
        assert!(CheckDriverError::Seconds(0.0)
            .to_string()
            .contains("allowed: more than 0 and at most 3600"));
    }
}
