//! The live view's parameters (the Foxglove protocol's `getParameters` / `setParameters`,
//! the SDK's [`ParameterHandler`]): the live parameters of the run's law
//! (`flexhil_wire::parameter`), each named by its scenario key. A change a viewer asks for is
//! checked as a scenario file would be (`flexhil_scenario::config::live`: the key's row of the
//! table of limits and the checks of two keys); an admitted one goes to the monitor's loop,
//! which sends it to the controller (`flexhil/parameters`), a refused one is told to the viewer
//! with its reason (an error status) and to the run as a `ParameterRefused` event. The handler
//! runs on the server's threads; the loop takes what it decided through a channel.

use flexhil_scenario::config::{live, Scenario};
use flexhil_wire::parameter::{self, LiveParameter};
use foxglove::websocket::{
    AnyClient, GetParametersResponder, Parameter, ParameterHandler, ParameterType, ParameterValue,
    SetParametersResponder,
};
use std::sync::mpsc::{Receiver, Sender};
use std::sync::Mutex;

/// What the handler decided about one change.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Decision {
    /// Admitted: send it to the controller.
    Admitted {
        /// The parameter's code.
        code: u32,
        /// The new value.
        value: f64,
    },
    /// Refused (code 0: no live parameter of that name).
    Refused {
        /// The parameter's code, 0 for an unknown name.
        code: u32,
        /// The value refused (0 when it was no number).
        value: f64,
    },
}

/// The handler: the scenario as changed so far (the values a viewer reads), and where its
/// decisions go.
pub struct LiveParameters {
    scenario: Mutex<Scenario>,
    decisions: Mutex<Sender<Decision>>,
}

impl LiveParameters {
    /// A handler for `scenario`'s law, and the receiving end of its decisions.
    pub fn new(scenario: Scenario) -> (Self, Receiver<Decision>) {
        let (tx, rx) = std::sync::mpsc::channel();
        let h = LiveParameters {
            scenario: Mutex::new(scenario),
            decisions: Mutex::new(tx),
        };
        (h, rx)
    }

    /// The values of `names` (all of the law's when empty), as the viewer reads them.
    pub fn values(&self, names: &[String]) -> Vec<Parameter> {
        let s = self.scenario.lock().unwrap_or_else(|e| e.into_inner());
        live::of_law(&s)
            .filter(|p| names.is_empty() || names.iter().any(|n| n == p.key))
            .map(|p| as_parameter(p, live::value(&s, p)))
            .collect()
    }

    /// Decide one change: admitted (the scenario changed), or refused with the reason in
    /// words.
    pub fn decide(&self, name: &str, value: Option<&ParameterValue>) -> Result<Decision, String> {
        let Some(p) = parameter::of_key(name) else {
            self.tell(Decision::Refused {
                code: 0,
                value: 0.0,
            });
            return Err(live::Refusal::Unknown(name.to_string()).to_string());
        };
        let v = match value {
            Some(ParameterValue::Float64(v)) => *v,
            Some(ParameterValue::Integer(i)) => *i as f64,
            _ => {
                self.tell(Decision::Refused {
                    code: p.code,
                    value: 0.0,
                });
                return Err(format!("{name}: allowed: a number, in {}", unit_words(p)));
            }
        };
        let mut s = self.scenario.lock().unwrap_or_else(|e| e.into_inner());
        let d = match live::set(&s, p, v) {
            Ok(next) => {
                *s = next;
                Ok(Decision::Admitted {
                    code: p.code,
                    value: v,
                })
            }
            Err(why) => Err((
                Decision::Refused {
                    code: p.code,
                    value: v,
                },
                why.to_string(),
            )),
        };
        drop(s);
        match d {
            Ok(d) => {
                self.tell(d);
                Ok(d)
            }
            Err((d, why)) => {
                self.tell(d);
                Err(why)
            }
        }
    }

    fn tell(&self, d: Decision) {
        let tx = self.decisions.lock().unwrap_or_else(|e| e.into_inner());
        let _ = tx.send(d);
    }
}

/// `p`'s unit in words, for an error.
fn unit_words(p: &LiveParameter) -> String {
    match p.unit {
        "" => "a pure number".to_string(),
        u => u.to_string(),
    }
}

/// `p` at `value`, as the protocol says it (a float64, typed so that `12.0` stays a float).
pub fn as_parameter(p: &LiveParameter, value: f64) -> Parameter {
    Parameter {
        name: p.key.to_string(),
        r#type: Some(ParameterType::Float64),
        value: Some(ParameterValue::Float64(value)),
    }
}

impl ParameterHandler for LiveParameters {
    fn get(
        &self,
        _client: AnyClient,
        names: Vec<String>,
        _request_id: Option<String>,
        responder: GetParametersResponder,
    ) {
        responder.respond(self.values(&names));
    }

    /// Each change decided in turn; the answer holds every parameter named with its value
    /// now (a refused one unchanged), and each refusal is an error status to the viewer.
    fn set(
        &self,
        client: AnyClient,
        parameters: Vec<Parameter>,
        _request_id: Option<String>,
        responder: SetParametersResponder,
    ) {
        let mut names = Vec::with_capacity(parameters.len());
        for p in &parameters {
            if let Err(why) = self.decide(&p.name, p.value.as_ref()) {
                client.send_error(format!("refused: {why}"));
            }
            names.push(p.name.clone());
        }
        responder.respond(self.values(&names));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_admitted_change_is_read_back_and_a_refused_one_changes_nothing() {
        let (h, rx) = LiveParameters::new(Scenario::default());
        let f = |v: f64| Some(ParameterValue::Float64(v));
        assert_eq!(
            h.decide("reference.force_n", f(12.0).as_ref()),
            Ok(Decision::Admitted {
                code: parameter::FORCE_SETPOINT,
                value: 12.0
            })
        );
        let why = h.decide("reference.force_n", f(-5.0).as_ref()).unwrap_err();
        assert_eq!(
            why,
            "reference.force_n = -5.0: allowed: a finite number >= 0"
        );
        assert!(h
            .decide("kp", f(1.0).as_ref())
            .unwrap_err()
            .contains("is no live parameter"));
        let text = Some(ParameterValue::String("x".into()));
        assert!(h
            .decide("reference.force_n", text.as_ref())
            .unwrap_err()
            .contains("a number"));
        let got = h.values(&["reference.force_n".to_string()]);
        assert_eq!(got.len(), 1);
        assert_eq!(got[0].value, Some(ParameterValue::Float64(12.0)));
        let told: Vec<Decision> = rx.try_iter().collect();
        assert_eq!(told.len(), 4);
        assert_eq!(
            told[1],
            Decision::Refused {
                code: parameter::FORCE_SETPOINT,
                value: -5.0
            }
        );
        // the default law (rnn) has every live parameter but the pid law's ki1
        assert_eq!(h.values(&[]).len(), 6);
    }
}
