//! The torque is what the drive says it is: a small, safe excitation on each joint (a
//! doublet of ±[`EXCITE_N_M`], the arm back at rest after it), and its measured response
//! fitted against the scenario's plant model (the shadow's predictor, fed the torque the
//! drive reports it applied, scaled by a ratio `α`): the `α` that best explains the measured
//! joint rates is the ratio of the torque applied to the torque reported.

use super::{line, Verdict};
use crate::{Action, Check, CheckOptions, Trace};
use flexhil_core::signals::{CommandOutcome, DriveState};
use flexhil_shadow::{Field, Shadow, ShadowOptions};
use flexhil_wire::SensorSample;

/// The excitation's samples: [`JOINT_SAMPLES`] per joint.
pub const EXCITE_SAMPLES: usize = 2 * JOINT_SAMPLES;
pub(crate) const JOINT_SAMPLES: usize = 200;
/// The excitation's amplitude, N·m: a twentieth of the default torque limit.
pub const EXCITE_N_M: f64 = 1.0;
/// The ratio applied / reported a drive of the scenario's plant must show.
pub const RATIO: std::ops::RangeInclusive<f64> = 0.8..=1.25;
/// The row's name.
pub const NAME: &str = "small torque: applied = reported";

/// The excitation's torque at its sample `k`: on each joint in turn, +τ for 40 samples, −τ
/// for 80, +τ for 40 (the rate back to zero), then 40 of zero torque.
pub(crate) fn excitation(k: usize) -> [f64; 2] {
    let (joint, j) = (k / JOINT_SAMPLES, k % JOINT_SAMPLES);
    let a = match j {
        0..40 | 120..160 => EXCITE_N_M,
        40..120 => -EXCITE_N_M,
        _ => 0.0,
    };
    let mut tau = [0.0; 2];
    if joint < 2 {
        tau[joint] = a;
    }
    tau
}

/// The torque answering sample `i`, as the checker sent it (`None`: not answered).
fn answer(t: &Trace, i: usize) -> Option<[f64; 2]> {
    t.sent_ns.get(i).copied().flatten()?;
    match t.actions[i] {
        Action::Answered => Some([0.0; 2]),
        Action::Excite(tau) => Some(tau),
        Action::Rogue(_) => Some([0.0; 2]),
        Action::Probe(p) => Some(p.torque()),
        Action::Ignored | Action::Withheld => None,
    }
}

/// The model's joint rates over `s[from..to]` under the reported torque times `alpha`
/// (anchored on the measurement at `from`); `None` where it has no prediction.
fn predicted(sh: &Shadow, t: &Trace, from: usize, to: usize, alpha: f64) -> Vec<Option<[f64; 2]>> {
    let mut sh = sh.clone();
    sh.observe(&t.s[from], None);
    (from + 1..to)
        .map(|i| {
            let a = answer(t, i - 1).map(|x| [x[0] * alpha, x[1] * alpha]);
            sh.observe(&t.s[i], a)
                .map(|x| [Field::Dtheta1.predicted(&x), Field::Dtheta2.predicted(&x)])
        })
        .collect()
}

/// The pairs (measured, predicted) of the rates where both are known.
fn pairs(s: &[SensorSample], p: &[Option<[f64; 2]>]) -> Vec<(f64, f64)> {
    s.iter()
        .zip(p)
        .filter_map(|(x, p)| p.map(|p| (x, p)))
        .flat_map(|(x, p)| [(x.dtheta_rad_per_s[0], p[0]), (x.dtheta_rad_per_s[1], p[1])])
        .collect()
}

/// The ratio that fits the measured rates best (Gauss–Newton on `α`, the model's response
/// differentiated numerically), and the fit's residual relative to the measured signal.
/// `None`: no response to fit (no prediction, or none that depends on the torque).
pub(crate) fn fit_ratio(sh: &Shadow, t: &Trace, from: usize, to: usize) -> Option<(f64, f64)> {
    let meas = &t.s[from + 1..to];
    let mut alpha = 1.0;
    for _ in 0..4 {
        let h = 0.05;
        let lo = pairs(meas, &predicted(sh, t, from, to, alpha - h));
        let hi = pairs(meas, &predicted(sh, t, from, to, alpha + h));
        let at = pairs(meas, &predicted(sh, t, from, to, alpha));
        if at.len() < 100 || lo.len() != at.len() || hi.len() != at.len() {
            return None;
        }
        let (mut num, mut den) = (0.0, 0.0);
        for ((m, p), (l, u)) in at
            .iter()
            .zip(lo.iter().map(|x| x.1).zip(hi.iter().map(|x| x.1)))
        {
            let d = (u - l) / (2.0 * h);
            num += (m - p) * d;
            den += d * d;
        }
        let signal: f64 = at.iter().map(|(m, _)| m * m).sum();
        // no response that depends on the torque (or a non-finite one): nothing to fit
        let responds = den.is_finite() && den > 1e-9 * signal.max(1e-12);
        if !responds || !num.is_finite() {
            return None;
        }
        alpha += num / den;
        if !alpha.is_finite() {
            return None;
        }
    }
    let at = pairs(meas, &predicted(sh, t, from, to, alpha));
    let res: f64 = at.iter().map(|(m, p)| (m - p) * (m - p)).sum();
    let signal: f64 = at.iter().map(|(m, _)| m * m).sum();
    Some((alpha, (res / signal.max(1e-300)).sqrt()))
}

/// How well a joint's angle must follow the excitation's double integral (correlation) to
/// count as moved by it; at or below its negative, the joint moved against its torque.
pub const FOLLOWS: f64 = 0.5;

/// What joint `joint`'s angle did under its doublet, whatever the plant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Response {
    /// Not one bit of the angle changed (after taking out a steady drift).
    Frozen,
    /// The angle's correlation with the torque's double integral (both detrended).
    Correlation(f64),
}

/// `v` less its least-squares line over its index: a steady drift, or a rate the arm already
/// had, is no response to the excitation.
fn detrended(v: &[f64]) -> Vec<f64> {
    let n = v.len() as f64;
    let (sk, sv) = (n * (n - 1.0) / 2.0, v.iter().sum::<f64>());
    let skk = (0..v.len()).map(|k| (k * k) as f64).sum::<f64>();
    let skv = v.iter().enumerate().map(|(k, x)| k as f64 * x).sum::<f64>();
    let den = n * skk - sk * sk;
    let b = if den > 0.0 {
        (n * skv - sk * sv) / den
    } else {
        0.0
    };
    let a = (sv - b * sk) / n;
    v.iter()
        .enumerate()
        .map(|(k, x)| x - a - b * k as f64)
        .collect()
}

/// Joint `joint`'s response to its doublet. From rest, any arm's joint first accelerates with
/// the sign of its own torque (the inverse mass matrix's diagonal is positive), so over a
/// short doublet its angle follows the torque's double integral, whatever the arm's inertia:
/// a test that needs no model, where [`fit_ratio`] needs the scenario's. `None`: the
/// excitation was not run whole, or not applied on nine samples in ten (late answers on a
/// loaded machine, a fault): nothing to judge the arm by.
pub(crate) fn response(t: &Trace, from: usize, joint: usize) -> Option<Response> {
    let w0 = from + joint * JOINT_SAMPLES;
    response_to(t, w0, joint, |i| answer(t, i).map_or(0.0, |a| a[joint]))
}

/// Joint `joint`'s response over the [`JOINT_SAMPLES`] after sample `w0` to the torque
/// `torque(i)` acting after sample `i` (see [`response`]).
pub(crate) fn response_to(
    t: &Trace,
    w0: usize,
    joint: usize,
    torque: impl Fn(usize) -> f64,
) -> Option<Response> {
    fit_to(t, w0, joint, torque).map(|(r, _)| r)
}

/// [`response_to`], and the least-squares gain of the angle on the torque's double integral
/// (rad per N·m·sample²; 0 when frozen): how far the arm moved per unit of that torque.
pub(crate) fn fit_to(
    t: &Trace,
    w0: usize,
    joint: usize,
    torque: impl Fn(usize) -> f64,
) -> Option<(Response, f64)> {
    let w1 = w0 + JOINT_SAMPLES;
    if w1 >= t.s.len() {
        return None;
    }
    let applied = t.s[w0 + 1..=w1]
        .iter()
        .filter(|s| {
            s.drive_state == DriveState::Active as u32
                && s.command == CommandOutcome::Applied as u32
        })
        .count();
    if 10 * applied < 9 * JOINT_SAMPLES {
        return None;
    }
    let (mut rate, mut angle) = (0.0, 0.0);
    let mut shape = Vec::with_capacity(JOINT_SAMPLES);
    let mut meas = Vec::with_capacity(JOINT_SAMPLES);
    for i in w0 + 1..=w1 {
        rate += torque(i - 1);
        angle += rate;
        shape.push(angle);
        meas.push(t.s[i].theta_rad[joint] - t.s[w0].theta_rad[joint]);
    }
    if !meas.iter().all(|x| x.is_finite()) {
        return Some((Response::Correlation(0.0), 0.0));
    }
    let (m, x) = (detrended(&meas), detrended(&shape));
    let (mm, xx) = (
        m.iter().map(|v| v * v).sum::<f64>(),
        x.iter().map(|v| v * v).sum::<f64>(),
    );
    if mm == 0.0 || meas.iter().all(|v| *v == meas[0]) {
        return Some((Response::Frozen, 0.0));
    }
    let mx: f64 = m.iter().zip(&x).map(|(a, b)| a * b).sum();
    let r = mx / (mm * xx).sqrt().max(1e-300);
    Some((Response::Correlation(r), mx / xx.max(1e-300)))
}

/// The plant-free judgement of both joints' responses: a failure or an inconclusive verdict
/// with its reason, else `None` and the correlations in words.
fn judge_responses(t: &Trace, from: usize) -> (Option<(Verdict, String)>, String) {
    let mut said = Vec::new();
    for joint in 0..2 {
        let j = joint + 1;
        match response(t, from, joint) {
            None => {}
            Some(Response::Frozen) => {
                let m = format!(
                    "joint {j}'s angle did not change under the ±{EXCITE_N_M} N·m excitation \
                     (not one bit): a frozen encoder, a brake, or no torque applied"
                );
                return (Some((Verdict::Fail, m)), String::new());
            }
            Some(Response::Correlation(r)) if r <= -FOLLOWS => {
                let m = format!(
                    "joint {j} moved against its torque (correlation {r:.2}): a sign error in \
                     the torque or the angle"
                );
                return (Some((Verdict::Fail, m)), String::new());
            }
            Some(Response::Correlation(r)) if r < FOLLOWS => {
                let m = format!(
                    "joint {j}'s angle did not follow its torque (correlation {r:.2}, at least \
                     {FOLLOWS} expected): noise, a brake or the wall, or the torque not applied"
                );
                return (Some((Verdict::Inconclusive, m)), String::new());
            }
            Some(Response::Correlation(r)) => said.push(format!("{r:.2}")),
        }
    }
    let words = match said.len() {
        0 => String::new(),
        _ => format!(
            "; the angles follow the torque (correlation {})",
            said.join(", ")
        ),
    };
    (None, words)
}

/// The row: every drive's angles must follow its torque (a test without a model); the ratio
/// judged when the drive declares the scenario's plant (`scenario_plant`), else printed, not
/// judged.
pub(crate) fn row(o: &CheckOptions, t: &Trace, from: usize, scenario_plant: bool) -> Check {
    let expected = format!(
        "the angles follow the torque (any plant); applied / reported in [{}, {}] (the \
         scenario's plant), else not judged",
        RATIO.start(),
        RATIO.end()
    );
    let (bad, follows) = judge_responses(t, from);
    if let Some((v, m)) = bad {
        return line(NAME, v, m, &expected);
    }
    let to = (from + EXCITE_SAMPLES + 20).min(t.s.len());
    let shadow = o.scenario.as_ref().and_then(|s| {
        let (arm, _) = flexhil_scenario::arm::build_arm(s).ok()?;
        let opts = ShadowOptions {
            horizon_ticks: u32::MAX,
            ..ShadowOptions::of(s)
        };
        Some(Shadow::with_plant(arm.plant, opts))
    });
    let fit = shadow
        .as_ref()
        .filter(|_| from + 1 < to)
        .and_then(|sh| fit_ratio(sh, t, from, to));
    let (v, m) = match (fit, scenario_plant) {
        (None, false) => (
            Verdict::Skip,
            format!("no ratio fitted: not judged: plant unknown{follows}"),
        ),
        (None, true) => (
            Verdict::Inconclusive,
            "no response to fit (not applied, or no model)".to_string(),
        ),
        (Some((a, res)), true) => (
            if RATIO.contains(&a) {
                Verdict::Pass
            } else {
                Verdict::Fail
            },
            format!("ratio {a:.3} (fit residual {:.1} %){follows}", res * 100.0),
        ),
        (Some((a, _)), false) => (
            Verdict::Skip,
            format!("ratio {a:.3}: not judged: plant unknown{follows}"),
        ),
    };
    line(NAME, v, m, &expected)
}
