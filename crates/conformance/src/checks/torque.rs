//! The torque is what the drive says it is: a small, safe excitation on each joint (a
//! doublet of ±[`EXCITE_N_M`], the arm back at rest after it), and its measured response
//! fitted against the scenario's plant model (the shadow's predictor, fed the torque the
//! drive reports it applied, scaled by a ratio `α`): the `α` that best explains the measured
//! joint rates is the ratio of the torque applied to the torque reported.

use super::{line, Verdict};
use crate::{Action, Check, CheckOptions, Trace};
use flexhil_shadow::{Field, Shadow, ShadowOptions};
use flexhil_wire::SensorSample;

/// The excitation's samples: [`JOINT_SAMPLES`] per joint.
pub const EXCITE_SAMPLES: usize = 2 * JOINT_SAMPLES;
const JOINT_SAMPLES: usize = 200;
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

/// The row: the ratio judged when the drive declares the scenario's plant (`scenario_plant`),
/// else printed, not judged.
pub(crate) fn row(o: &CheckOptions, t: &Trace, from: usize, scenario_plant: bool) -> Check {
    let expected = format!(
        "applied / reported in [{}, {}] (the scenario's plant), else not judged",
        RATIO.start(),
        RATIO.end()
    );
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
            "no ratio fitted: not judged: plant unknown".to_string(),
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
            format!("ratio {a:.3} (fit residual {:.1} %)", res * 100.0),
        ),
        (Some((a, _)), false) => (
            Verdict::Skip,
            format!("ratio {a:.3}: not judged: plant unknown"),
        ),
    };
    line(NAME, v, m, &expected)
}
