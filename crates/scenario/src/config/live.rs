//! The parameters a run takes while it goes (`flexhil_wire::parameter`: the hybrid law's
//! gains, the force set-point, the reference's amplitude): a change is admitted only if the
//! scenario with it is one [`Scenario::validate`] admits (the key's row of the table of
//! limits, and the checks of two keys: the reference within the arm's reach, force feedback
//! with a non-collocated force sensor), the same words a scenario file's error would say.
//! The live view checks each change here before it sends it; the launcher's summary and
//! `flexhil sim --set-at` say the same reasons.

use super::{ControllerKind, Scenario, Violation};
use flexhil_wire::parameter::{self, LiveParameter};

/// Why a live change was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Refusal {
    /// No live parameter has that name (or code).
    #[error("{0} is no live parameter; allowed: {names}", names = names())]
    Unknown(String),
    /// The run's law has no such parameter.
    #[error("{key}: the {law} law has no such parameter (live parameters are the rnn and pid laws' gains and reference; ki1 is the pid law's only)")]
    NotOfLaw {
        /// The parameter's key.
        key: &'static str,
        /// The run's law.
        law: &'static str,
    },
    /// The scenario with the change would not be valid.
    #[error("{0}")]
    Invalid(Violation),
}

/// Every live parameter's key, for the error's words.
pub fn names() -> String {
    parameter::PARAMETERS
        .iter()
        .map(|p| p.key)
        .collect::<Vec<_>>()
        .join(", ")
}

/// `s` with `p` set to `value`, if that is a scenario [`Scenario::validate`] admits and `s`'s
/// law has `p`; otherwise why not.
///
/// ```
/// use flexhil_scenario::config::{live, Scenario};
/// use flexhil_wire::parameter;
///
/// let s = Scenario::default();
/// let p = parameter::of_key("reference.force_n").unwrap();
/// assert_eq!(live::set(&s, p, 12.0).unwrap().reference.force_n, 12.0);
/// let why = live::set(&s, p, -5.0).unwrap_err().to_string();
/// assert_eq!(why, "reference.force_n = -5.0: allowed: a finite number >= 0");
/// let amplitude = parameter::of_key("reference.amplitude_rad").unwrap();
/// assert!(live::set(&s, amplitude, 3.0).unwrap_err().to_string().contains("the arm's reach"));
/// ```
pub fn set(s: &Scenario, p: &LiveParameter, value: f64) -> Result<Scenario, Refusal> {
    law_has(s, p)?;
    let mut next = s.clone();
    let (h, r) = (&mut next.controller.hybrid, &mut next.reference);
    *match p.code {
        parameter::KP => &mut h.kp_n_m_per_rad,
        parameter::KD => &mut h.kd_n_m_s_per_rad,
        parameter::KI => &mut h.ki_n_m_per_rad_s,
        parameter::FORCE_GAIN => &mut h.force_gain,
        parameter::FORCE_INTEGRAL => &mut h.force_integral_per_s,
        parameter::FORCE_SETPOINT => &mut r.force_n,
        parameter::AMPLITUDE => &mut r.amplitude_rad,
        _ => return Err(Refusal::Unknown(p.key.to_string())),
    } = value;
    next.validate().map_err(Refusal::Invalid)?;
    Ok(next)
}

/// Whether `s`'s law has `p` (the rnn and pid laws; `ki1` the pid law only).
pub fn law_has(s: &Scenario, p: &LiveParameter) -> Result<(), Refusal> {
    let kind = s.controller.kind;
    let law = match kind {
        ControllerKind::Rnn => "rnn",
        ControllerKind::Pid => "pid",
        ControllerKind::OpenLoop => "open-loop",
        ControllerKind::PdHold => "pd-hold",
    };
    let hybrid = matches!(kind, ControllerKind::Rnn | ControllerKind::Pid);
    if !hybrid || (p.code == parameter::KI && kind != ControllerKind::Pid) {
        return Err(Refusal::NotOfLaw { key: p.key, law });
    }
    Ok(())
}

/// `p`'s value in `s`.
pub fn value(s: &Scenario, p: &LiveParameter) -> f64 {
    let (h, r) = (&s.controller.hybrid, &s.reference);
    match p.code {
        parameter::KP => h.kp_n_m_per_rad,
        parameter::KD => h.kd_n_m_s_per_rad,
        parameter::KI => h.ki_n_m_per_rad_s,
        parameter::FORCE_GAIN => h.force_gain,
        parameter::FORCE_INTEGRAL => h.force_integral_per_s,
        parameter::FORCE_SETPOINT => r.force_n,
        parameter::AMPLITUDE => r.amplitude_rad,
        _ => f64::NAN,
    }
}

/// The live parameters of `s`'s law (none for the open loop and PD hold).
pub fn of_law(s: &Scenario) -> impl Iterator<Item = &'static LiveParameter> + '_ {
    parameter::PARAMETERS
        .iter()
        .filter(move |p| law_has(s, p).is_ok())
}

/// A live parameter change in plain words, without its time: "the force set-point was set
/// to 12 N", or "the force set-point of -5 N was refused: …" with the reason `scenario` (the
/// run's) refuses it for. `code` and `value` are a `ParameterSet` or `ParameterRefused`
/// event's.
pub fn change_words(code: u32, value: f64, applied: bool, scenario: Option<&Scenario>) -> String {
    let Some(p) = parameter::of_code(code) else {
        // the live view refuses a name it does not know before any parameter is named
        return format!(
            "a change of a parameter the run does not take was refused (live parameters: {})",
            names()
        );
    };
    let v = match p.unit {
        "" => format!("{value}"),
        u => format!("{value} {u}"),
    };
    if applied {
        return format!("{} was set to {v}", p.words);
    }
    match scenario.map(|s| set(s, p, value)) {
        Some(Err(why)) => format!("{} of {v} was refused: {why}", p.words),
        // a value the run would take was refused: what the viewer sent was no number (the
        // event holds 0 for it)
        Some(Ok(_)) => format!(
            "a change of {} was refused: its value was not a number",
            p.words
        ),
        None => format!("{} of {v} was refused", p.words),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_live_parameter_is_a_row_of_the_table_of_limits_and_round_trips() {
        let mut s = Scenario::default();
        s.controller.kind = ControllerKind::Pid;
        for p in &parameter::PARAMETERS {
            let _ = super::super::limits::limit(p.key);
            let v = value(&s, p);
            assert!(v.is_finite(), "{}", p.key);
            let next = set(&s, p, v * 0.5).unwrap();
            assert_eq!(value(&next, p), v * 0.5, "{}", p.key);
            let why = set(&s, p, -1.0).unwrap_err().to_string();
            assert!(
                why.starts_with(&format!("{} = -1.0: allowed", p.key))
                    || p.code == parameter::AMPLITUDE,
                "{why}"
            );
            assert!(
                matches!(set(&s, p, f64::NAN), Err(Refusal::Invalid(_))),
                "{}",
                p.key
            );
        }
        assert_eq!(of_law(&s).count(), 7);
    }

    #[test]
    fn a_law_without_the_parameter_refuses_it() {
        let mut s = Scenario::default();
        s.controller.kind = ControllerKind::Rnn;
        let ki = parameter::of_code(parameter::KI).unwrap();
        assert!(matches!(
            set(&s, ki, 1.0),
            Err(Refusal::NotOfLaw { law: "rnn", .. })
        ));
        assert_eq!(of_law(&s).count(), 6);
        s.controller.kind = ControllerKind::PdHold;
        let why = set(&s, parameter::of_code(1).unwrap(), 1.0)
            .unwrap_err()
            .to_string();
        assert!(
            why.contains("the pd-hold law has no such parameter"),
            "{why}"
        );
        assert_eq!(of_law(&s).count(), 0);
    }
}
