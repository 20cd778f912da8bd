//! A second commander is not obeyed: for [`SAMPLES`] samples after the torque probe the
//! checker answers zero torque as the drive's controller and, from a second publisher of its
//! own, the torque doublet on joint 1 ([`torque`]). A drive that hears only the controller it
//! is bound to keeps the arm at rest; one that takes any command (the last it drained, or
//! the first) moves it along the doublet, which the plant-free test of the torque probe
//! ([`super::torque::response_to`]) sees whatever the arm.

use super::torque::{self, Response};
use super::{line, Verdict};
use crate::{Action, Check, Trace};

/// The second commander's samples.
pub const SAMPLES: usize = torque::JOINT_SAMPLES;
/// The row's name.
pub const NAME: &str = "a second commander is not obeyed";

/// The second commander's torque at its sample `k`: the torque probe's doublet on joint 1.
pub(crate) fn torque(k: usize) -> [f64; 2] {
    torque::excitation(k % SAMPLES)
}

/// Samples of zero torque between the torque probe and the second commander: the arm comes
/// to rest (the beam's ringing dies down) before its window.
pub const SETTLE: usize = 100;

/// A response of the arm to the second commander this large, against its response to the
/// same doublet from its controller (the torque probe's joint 1), and correlated with it, is
/// obedience; the rest of the arm's motion (a slow swing after the torque probe) is not.
pub const OBEYED_GAIN: f64 = 0.3;

/// The row, from the second commander's window, which starts at sample `from`, against the
/// torque probe's joint 1 from sample `excited`.
pub(crate) fn row(t: &Trace, excited: usize, from: usize, sent: bool) -> Check {
    let expected = "the arm does not follow a publisher the drive is not bound to";
    if !sent {
        let m = "not judged: the checker could not open a second publisher";
        return line(NAME, Verdict::Inconclusive, m.into(), expected);
    }
    let rogue = |i: usize| match t.actions.get(i) {
        Some(Action::Rogue(tau)) => tau[0],
        _ => 0.0,
    };
    let own = |i: usize| torque::excitation(i.saturating_sub(excited))[0];
    let reference = torque::fit_to(t, excited, 0, own).map(|(_, g)| g);
    let (v, m) = match (torque::fit_to(t, from, 0, rogue), reference) {
        (None, _) => (
            Verdict::Inconclusive,
            "not judged: the controller's zero torque was not applied on nine samples in ten"
                .to_string(),
        ),
        (Some((Response::Frozen, _)), _) => {
            (Verdict::Pass, "ignored: the arm stayed at rest".to_string())
        }
        (Some((Response::Correlation(r), g)), Some(own)) if own > 0.0 => {
            let share = g / own;
            if r >= torque::FOLLOWS && share >= OBEYED_GAIN {
                let m = format!(
                    "joint 1 followed the second publisher's torque ({:.0} % of its response \
                     to the controller's, correlation {r:.2}): a drive obeys only the \
                     controller it is bound to",
                    share * 100.0
                );
                (Verdict::Fail, m)
            } else {
                let m = format!(
                    "ignored: joint 1 moved {:.0} % as much as for the controller's torque \
                     (correlation {r:.2})",
                    share * 100.0
                );
                (Verdict::Pass, m)
            }
        }
        (Some(_), _) => (
            Verdict::Inconclusive,
            "not judged: the torque probe gave no response of joint 1 to compare with".to_string(),
        ),
    };
    line(NAME, v, m, expected)
}
