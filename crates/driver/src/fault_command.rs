//! `flexhil fault --domain D reset | inject FAULT`: the request sent to the domain's driver
//! ([`crate::request`]) and its answer in plain words.

use crate::request::{self, Answer, RequestError};
use flexhil_core::signals::{Fault, FaultCode};
use std::time::Duration;

/// How long the driver has to answer.
pub const WAIT: Duration = Duration::from_secs(1);

/// What to ask the driver.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FaultAction {
    /// Leave its fault.
    Reset,
    /// Fault now with this code.
    Inject(FaultCode),
}

/// Why no request was sent.
#[derive(Debug, thiserror::Error)]
pub enum FaultCommandError {
    /// The domain name was refused (exit code 2).
    #[error(transparent)]
    Domain(#[from] flexhil_wire::DomainError),
    /// An unknown fault name (exit code 2).
    #[error(
        "fault {0:?}: allowed: overcurrent, overvoltage, undervoltage, over-temperature, \
         encoder, following, bus, safe, numerical, other"
    )]
    UnknownFault(String),
    /// Neither `reset` nor `inject FAULT` (exit code 2).
    #[error(
        "allowed: `flexhil fault --domain D reset` or `flexhil fault --domain D inject FAULT`"
    )]
    Usage,
    /// The request could not be sent (exit code 1).
    #[error(transparent)]
    Request(#[from] RequestError),
}

impl FaultCommandError {
    /// 2 for bad input, 1 when the request could not be sent.
    pub fn exit_code(&self) -> u8 {
        match self {
            FaultCommandError::Request(_) => 1,
            _ => 2,
        }
    }
}

impl FaultAction {
    /// The action of `flexhil fault ACTION [FAULT]`.
    ///
    /// ```
    /// use flexhil_driver::fault_command::{FaultAction, FaultCommandError};
    /// use flexhil_driver::FaultCode;
    ///
    /// assert!(matches!(FaultAction::parse("reset", None), Ok(FaultAction::Reset)));
    /// let over = FaultAction::parse("inject", Some("over-temperature"));
    /// assert!(matches!(over, Ok(FaultAction::Inject(FaultCode::OverTemperature))));
    /// let e = FaultAction::parse("inject", Some("gremlins")).unwrap_err();
    /// assert!(matches!(e, FaultCommandError::UnknownFault(_)));
    /// assert_eq!(e.exit_code(), 2, "bad input");
    /// assert!(FaultAction::parse("inject", Some("none")).is_err(), "no fault is no fault");
    /// ```
    pub fn parse(action: &str, fault: Option<&str>) -> Result<Self, FaultCommandError> {
        match (action, fault) {
            ("reset", None) => Ok(FaultAction::Reset),
            ("inject", Some(c)) => match FaultCode::from_words(c) {
                Some(f) if f != FaultCode::None => Ok(FaultAction::Inject(f)),
                _ => Err(FaultCommandError::UnknownFault(c.to_string())),
            },
            _ => Err(FaultCommandError::Usage),
        }
    }
}

/// The driver's answer to one action.
#[derive(Debug, Clone)]
pub struct FaultOutcome {
    /// The domain asked.
    pub domain: String,
    /// What was asked.
    pub action: FaultAction,
    /// What the driver answered.
    pub answer: Answer,
}

impl flexhil_rt::Outcome for FaultOutcome {
    /// 0 when the driver did what was asked, 1 when it did not (a fault that persists, or
    /// no answer).
    fn exit_code(&self) -> u8 {
        match (self.answer, self.action) {
            (Answer::Reset(_), _) | (Answer::Faulted(_), FaultAction::Inject(_)) => 0,
            _ => 1,
        }
    }

    /// The driver's answer on stdout, its silence on stderr.
    fn print(
        &self,
        stdout: &mut dyn std::io::Write,
        stderr: &mut dyn std::io::Write,
    ) -> std::io::Result<()> {
        match self.heard() {
            true => writeln!(stdout, "{self}"),
            false => writeln!(stderr, "{self}"),
        }
    }
}

impl FaultOutcome {
    /// The driver answered (the command prints the outcome on stdout, a silence on stderr).
    pub fn heard(&self) -> bool {
        !matches!(self.answer, Answer::Silent)
    }
}

impl std::fmt::Display for FaultOutcome {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let domain = &self.domain;
        match (self.answer, self.action) {
            (Answer::Reset(c), _) => write!(
                f,
                "the drive left the fault ({}): inactive, it activates again once the \
                 controller's commands are on time",
                c.words()
            ),
            (Answer::Faulted(x), FaultAction::Inject(_)) => write!(
                f,
                "the drive faulted: {x}; torque off until `flexhil fault --domain {domain} reset`"
            ),
            (Answer::Faulted(x), FaultAction::Reset) => write!(f, "the fault persists: {x}"),
            (Answer::Refused(why), _) => write!(
                f,
                "the driver in domain {domain} refused the request: {}",
                flexhil_wire::refusal::words(why)
            ),
            (Answer::Silent, action) => write!(
                f,
                "no answer from a driver in domain {domain} within 1 s: {}",
                match action {
                    FaultAction::Reset => "no driver, or one that does not answer its requests",
                    FaultAction::Inject(_) => "no driver, or one that does not answer its requests",
                }
            ),
        }
    }
}

/// `flexhil fault --domain D ACTION [FAULT]`: the request sent, the driver's answer.
pub fn fault(
    domain: &str,
    action: &str,
    fault: Option<&str>,
) -> Result<FaultOutcome, FaultCommandError> {
    flexhil_wire::domain_prefix(domain)?;
    let action = FaultAction::parse(action, fault)?;
    let answer = match action {
        FaultAction::Reset => request::reset(domain, WAIT)?,
        FaultAction::Inject(c) => request::inject(domain, Fault::new(c), WAIT)?,
    };
    Ok(FaultOutcome {
        domain: domain.to_string(),
        action,
        answer,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use flexhil_rt::Outcome as _;

    #[test]
    fn actions_are_parsed_and_a_bad_one_names_what_is_allowed() {
        assert_eq!(
            FaultAction::parse("reset", None).unwrap(),
            FaultAction::Reset
        );
        assert_eq!(
            FaultAction::parse("inject", Some("encoder")).unwrap(),
            FaultAction::Inject(FaultCode::from_words("encoder").unwrap())
        );
        let e = FaultAction::parse("inject", Some("gremlins")).unwrap_err();
        assert!(e.to_string().contains("allowed: overcurrent"), "{e}");
        assert_eq!(e.exit_code(), 2);
        for (a, f) in [("reset", Some("encoder")), ("inject", None), ("kick", None)] {
            let e = FaultAction::parse(a, f).unwrap_err();
            assert!(matches!(e, FaultCommandError::Usage), "{a} {f:?}: {e}");
        }
    }

    #[test]
    fn a_silence_is_not_heard_and_fails() {
        let o = FaultOutcome {
            domain: "d".into(),
            action: FaultAction::Reset,
            answer: Answer::Silent,
        };
        assert!(!o.heard());
        assert_eq!(o.exit_code(), 1);
        assert!(o
            .to_string()
            .contains("no driver, or one that does not answer"));
    }
}
