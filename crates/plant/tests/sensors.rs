//! The sensor models: an encoder's quantum, bias and noise, and the velocity a drive derives from
//! its quantised angles.

use flexhil_plant::sensors::{ChannelSpec, SensorSpec, Sensors};
use flexhil_plant::Truth;

/// 2^-17 rev, rad.
const Q: f64 = std::f64::consts::TAU / 131_072.0;

/// The arm moving at constant rates `v` from `theta0`, sampled every millisecond.
fn truth(k: usize, theta0: [f64; 2], v: [f64; 2]) -> Truth {
    let t = k as f64 * 1e-3;
    Truth {
        t_s: t,
        theta_rad: [theta0[0] + v[0] * t, theta0[1] + v[1] * t],
        dtheta_rad_per_s: v,
        ..Truth::default()
    }
}

fn encoder(bias: f64) -> SensorSpec {
    SensorSpec {
        angle: ChannelSpec {
            quantum: Q,
            bias,
            ..ChannelSpec::default()
        },
        ..SensorSpec::default()
    }
}

#[test]
fn an_encoder_reports_multiples_of_its_quantum_within_half_a_count() {
    for bias in [0.0, 1e-4] {
        let mut s = Sensors::new(encoder(bias));
        for k in 0..5000 {
            let t = truth(k, [0.4, 1.0864], [0.0377, -0.05]);
            let m = s.read(&t, 0);
            for i in 0..2 {
                let counts = m.theta_rad[i] / Q;
                assert!((counts - counts.round()).abs() < 1e-6, "{counts} counts");
                let err = m.theta_rad[i] - (t.theta_rad[i] + bias);
                assert!(err.abs() <= 0.5 * Q * (1.0 + 1e-9), "error {err} > q/2");
            }
            // the velocity channel is untouched: a velocity sensor
            assert_eq!(m.dtheta_rad_per_s, t.dtheta_rad_per_s);
        }
    }
}

#[test]
fn noise_has_its_standard_deviation_and_the_same_seed_the_same_readings() {
    let spec = SensorSpec {
        seed: 7,
        velocity: ChannelSpec {
            noise_std: 1e-3,
            ..ChannelSpec::default()
        },
        ..SensorSpec::default()
    };
    let (mut a, mut b) = (Sensors::new(spec), Sensors::new(spec));
    let n = 20_000;
    let mut sum2 = 0.0;
    for k in 0..n {
        let t = truth(k, [0.4, 1.0], [0.02, 0.0]);
        let (ma, mb) = (a.read(&t, 0), b.read(&t, 0));
        assert_eq!(ma, mb);
        let e = ma.dtheta_rad_per_s[0] - 0.02;
        sum2 += e * e;
    }
    let std = (sum2 / n as f64).sqrt();
    assert!((std / 1e-3 - 1.0).abs() < 0.03, "std {std}");
}

#[test]
fn a_derived_velocity_is_the_difference_quotient_of_the_reported_angles() {
    // rates of 0.406 and −0.6625 counts per tick
    let counts_per_tick = [0.406, -0.6625];
    let v = [counts_per_tick[0] * Q / 1e-3, counts_per_tick[1] * Q / 1e-3];
    for n in [1usize, 4, 16] {
        let spec = SensorSpec {
            velocity_window: Some(n),
            ..encoder(0.0)
        };
        let mut s = Sensors::new(spec);
        let mut angles = Vec::new();
        let mut sum2 = [0.0; 2];
        let samples = 20_000;
        for k in 0..samples {
            let t = truth(k, [0.4, 1.0864], v);
            let m = s.read(&t, 0);
            angles.push(m.theta_rad);
            for i in 0..2 {
                let want = if k >= n {
                    (m.theta_rad[i] - angles[k - n][i]) / (n as f64 * 1e-3)
                } else {
                    // the window starts full, as if the arm had moved steadily before
                    v[i]
                };
                let tol = if k >= n {
                    1e-9
                } else {
                    1.01 * Q / (n as f64 * 1e-3)
                };
                assert!(
                    (m.dtheta_rad_per_s[i] - want).abs() <= tol,
                    "n {n}, sample {k}, joint {i}: {} against {want}",
                    m.dtheta_rad_per_s[i]
                );
                sum2[i] += (m.dtheta_rad_per_s[i] - v[i]).powi(2);
            }
        }
        for (i, s2) in sum2.iter().enumerate() {
            // at a steady rate of c counts per tick a window of n ticks spans n·c counts, of
            // which it reports the whole part or one more: with f = frac(n·c) the error is
            // −f·q or (1 − f)·q, RMS q·√(f(1 − f))/(n·T) (over positions uniform in a count,
            // f(1 − f) averages 1/6: q/(n·T·√6), docs/plant-model.md)
            let f = (n as f64 * counts_per_tick[i]).rem_euclid(1.0);
            let want = Q * (f * (1.0 - f)).sqrt() / (n as f64 * 1e-3);
            let rms = (s2 / samples as f64).sqrt();
            assert!(
                (rms / want - 1.0).abs() < 0.02,
                "n {n}, joint {i}: RMS {rms:.4e} rad/s, quantisation predicts {want:.4e}"
            );
        }
    }
}

#[test]
fn a_command_delay_applies_each_torque_that_many_ticks_late() {
    use flexhil_plant::contact::{ContactModel, ForceModel};
    let spec = crate::common::spec(2, ContactModel::None, ForceModel::Physical);
    for delay in [0usize, 1, 3] {
        let mut arm = flexhil_plant::Arm::new(&spec).unwrap();
        arm.set_command_delay(delay, [0.5, -0.5]);
        for k in 0..10 {
            let tau = [k as f64, -(k as f64)];
            arm.step(1e-3, tau);
            let want = if k >= delay {
                [(k - delay) as f64, -((k - delay) as f64)]
            } else {
                [0.5, -0.5]
            };
            assert_eq!(
                arm.plant.applied_torque_n_m(),
                want,
                "delay {delay}, tick {k}"
            );
        }
    }
}

#[test]
fn a_state_beyond_the_models_range_is_a_numerical_fault_with_its_reason() {
    use flexhil_plant::contact::{ContactModel, ForceModel};
    use flexhil_plant::{ModelLimits, PlantFault};
    let mut spec = crate::common::spec(2, ContactModel::None, ForceModel::Physical);
    spec.limits = ModelLimits {
        max_tip_deflection_m: 0.01,
        ..ModelLimits::NONE
    };
    let mut arm = flexhil_plant::Arm::new(&spec).unwrap();
    arm.plant
        .set_state([0.4, 1.0], [0.0; 2], &[0.0; 2], &[0.0; 2])
        .unwrap();
    // a torque pulse swings link 2: the beam bends past 1 cm
    let mut fault_at = None;
    for k in 0..2000 {
        arm.step(1e-3, [0.0, 5.0]);
        if arm.status() & flexhil_core::signals::status::NUMERICAL_FAULT != 0 {
            fault_at = Some(k);
            break;
        }
    }
    assert!(fault_at.is_some(), "no fault");
    let (t, why) = arm.plant.fault().unwrap();
    match why {
        PlantFault::TipDeflection { value_m, limit_m } => {
            assert!(value_m.abs() > 0.01 && limit_m == 0.01, "{why}");
        }
        other => panic!("{other}"),
    }
    assert!(
        t > 0.0 && why.to_string().contains("small-deflection range"),
        "{t} {why}"
    );
}
