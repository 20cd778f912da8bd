//! The composite law returns finite, saturated torques whatever it is fed, and what it is fed
//! cannot poison it: its internal state stays finite and an implausible sample teaches the
//! networks nothing (the torque's saturation alone would hide a poisoned state).

use flexhil_control::hybrid::{HybridGains, HybridLaw, Networks, Reference};
use flexhil_control::rnn::LearningRates;
use flexhil_control::Measurement;
use flexhil_core::kinematics::{Surface, TaskGeometry};
use proptest::prelude::*;

/// The test's gains: the defaults with force feedback, deflection damping and the deflection
/// in the geometry switched on, to exercise every path.
fn law_gains(rnn: bool) -> HybridGains {
    HybridGains {
        force_gain: 0.2,
        deflection_rate_gain_n_m_s_per_m: 10.0,
        deflection_in_geometry: true,
        ..HybridGains::paper(!rnn)
    }
}

fn law(rnn: bool) -> HybridLaw {
    let geometry = TaskGeometry {
        l1_m: 0.45,
        l2_m: 0.38,
        surface: Surface::paper(),
    };
    let rates = LearningRates {
        fraction: 0.1,
        cap: 0.02,
        frozen: false,
    };
    let nets = rnn.then(|| Networks::new(10, 1, 0.5, rates));
    HybridLaw::new(geometry, Reference::paper(), law_gains(rnn), nets, 1e-3)
}

fn wild() -> impl Strategy<Value = f64> {
    prop_oneof![
        -1e3f64..1e3,
        -1e300f64..1e300,
        Just(0.0),
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(f64::MIN_POSITIVE),
    ]
}

/// Every figure the law computed on its way to the torque, before the saturation.
fn internal(c: &HybridLaw) -> Vec<f64> {
    let t = c.telemetry();
    let mut v = vec![
        t.t_s,
        t.nu1d_rad,
        t.force_desired_n,
        t.force_estimate_n,
        t.force_error_n,
        t.xi,
    ];
    v.extend(t.e_rad);
    v.extend(t.de_rad_per_s);
    v.extend(t.network_output_n_m);
    v.extend(t.learning_error_n_m);
    v.extend(t.learning_rate.iter().flatten());
    if let Some(w) = c.weights() {
        for n in w {
            v.extend(n.w1.iter().flatten());
            v.extend(n.w2);
            v.extend(n.w3);
        }
    }
    v
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]
    #[test]
    fn torques_are_finite_and_saturated_and_the_state_unpoisoned_for_any_input(
        seq in prop::collection::vec(prop::array::uniform8(wild()), 1..20),
        rnn in any::<bool>(),
    ) {
        let mut c = law(rnn);
        for (k, v) in seq.iter().enumerate() {
            let m = Measurement {
                t_s: if k % 3 == 0 { v[0] } else { k as f64 * 1e-3 },
                theta_rad: [v[1], v[2]],
                dtheta_rad_per_s: [v[3], v[4]],
                tip_deflection_m: v[5],
                tip_force_axial_n: v[6],
                tip_force_transverse_n: v[7],
                status: 0,
                ..Default::default()
            };
            let before = c.weights();
            let tau = c.step(&m).tau_n_m;
            for t in tau {
                prop_assert!(t.is_finite() && t.abs() <= 20.0, "{tau:?} from {m:?}");
            }
            let state = internal(&c);
            prop_assert!(
                state.iter().all(|x| x.is_finite()),
                "a non-finite figure inside the law after {m:?}: {state:?}"
            );
            if !m.plausible() {
                prop_assert_eq!(before, c.weights(), "learned from {:?}", m);
            }
        }
    }
}

#[test]
fn the_force_row_feeds_forward_the_static_torque() {
    // at rest on the reference, pressing exactly f_d: τ = f_d·∇_θΩ (+ small PD/damping terms)
    let mut c = law(false);
    let g = TaskGeometry {
        l1_m: 0.45,
        l2_m: 0.38,
        surface: Surface::paper(),
    };
    let th1 = 0.4;
    let th2 = g.psi(th1, 0.0).unwrap();
    let w = 0.3 * std::f64::consts::TAU * 0.02;
    let (n_ea, n_en) = g.normal_components(th1 + th2);
    let xi = g.xi([th1, th2], 0.0);
    let m = Measurement {
        t_s: 0.0,
        theta_rad: [th1, th2],
        dtheta_rad_per_s: [w, xi * w],
        tip_deflection_m: 0.0,
        tip_force_axial_n: 10.0 * n_ea,
        tip_force_transverse_n: -10.0 * n_en,
        status: 0,
        ..Default::default()
    };
    let tau = c.step(&m).tau_n_m;
    let grad = g.gradient([th1, th2], 0.0);
    assert!(
        (tau[0] - 10.0 * grad[0]).abs() < 1e-9,
        "{tau:?} vs {grad:?}"
    );
    assert!((tau[1] - 10.0 * grad[1]).abs() < 1e-9);
    assert!((c.telemetry().force_estimate_n - 10.0).abs() < 1e-12);
}

/// The attack: samples of 1e200 after a normal start. The networks' weights must not
/// move (nothing is learned from an implausible sample), and weights beyond the bound are
/// refused when saved or loaded.
#[test]
fn implausible_samples_are_not_learned_from_and_diverged_weights_are_neither_saved_nor_loaded() {
    use flexhil_control::rnn::{WeightsError, MAX_ABS_WEIGHT};
    let mut c = law(true);
    let normal = |k: usize| Measurement {
        t_s: k as f64 * 1e-3,
        theta_rad: [0.6, 1.08],
        command: flexhil_control::CommandOutcome::Applied,
        ..Default::default()
    };
    for k in 0..200 {
        c.step(&normal(k));
    }
    let before = c.weights().unwrap();
    for k in 200..400 {
        let mut m = normal(k);
        m.theta_rad = [1e200, -1e200];
        m.dtheta_rad_per_s = [1e200, 1e200];
        m.tip_force_axial_n = 1e200;
        assert!(!m.plausible());
        let tau = c.step(&m).tau_n_m;
        assert!(tau.iter().all(|t| t.is_finite() && t.abs() <= 20.0));
    }
    assert_eq!(c.weights().unwrap(), before, "learned from 1e200 samples");
    // learning resumes on plausible samples
    for k in 400..600 {
        c.step(&normal(k));
    }
    assert_ne!(c.weights().unwrap(), before);

    let mut w = c.weights().unwrap();
    w[0].w3[0] = 1e205;
    assert_eq!(w[0].check(), Err(WeightsError::OutOfBound { value: 1e205 }));
    assert_eq!(
        c.set_weights(&w),
        Err(WeightsError::OutOfBound { value: 1e205 })
    );
    w[0].w3[0] = MAX_ABS_WEIGHT;
    assert_eq!(c.set_weights(&w), Ok(true));
}
