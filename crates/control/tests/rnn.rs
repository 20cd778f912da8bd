//! The learning rule: exact sensitivities (finite differences), rate bounds, reset, weights.

use flexhil_control::rnn::{DiagonalRnn, LearningRates, Weights, WeightsError};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn inputs(n: usize, seed: u64) -> Vec<[f64; 3]> {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            [
                r.gen_range(-1.0..1.0),
                r.gen_range(-2.0..2.0),
                r.gen_range(-3.0..3.0),
            ]
        })
        .collect()
}

fn net_with_output_weights(h: usize) -> DiagonalRnn {
    let mut n = DiagonalRnn::new(h, 3, 0.8);
    let mut r = ChaCha8Rng::seed_from_u64(9);
    for j in 0..h {
        *n.weight_mut(3, j, 0) = r.gen_range(-1.0..1.0);
    }
    n
}

fn output_after(n: &DiagonalRnn, xs: &[[f64; 3]]) -> f64 {
    let mut n = n.clone();
    n.reset_state();
    xs.iter().map(|x| n.forward(*x)).last().unwrap()
}

/// dynamic backpropagation (eqs. (33)–(35), with w³ in (34)) against central differences of
/// the output after a whole input sequence
#[test]
fn recursive_sensitivities_match_finite_differences() {
    let h = 6;
    let base = net_with_output_weights(h);
    let xs = inputs(40, 5);
    let mut n = base.clone();
    n.reset_state();
    for x in &xs {
        n.forward(*x);
    }
    let mut worst: f64 = 0.0;
    for j in 0..h {
        let mut cases: Vec<(u8, usize, f64)> = vec![(3, 0, n.grad_w3(j)), (2, 0, n.grad_w2(j))];
        for m in 0..3 {
            cases.push((1, m, n.grad_w1(j, m)));
        }
        for (layer, m, analytic) in cases {
            let eps = 1e-6;
            let mut p = base.clone();
            *p.weight_mut(layer, j, m) += eps;
            let mut q = base.clone();
            *q.weight_mut(layer, j, m) -= eps;
            let fd = (output_after(&p, &xs) - output_after(&q, &xs)) / (2.0 * eps);
            let rel = (analytic - fd).abs() / fd.abs().max(1e-3);
            worst = worst.max(rel);
            assert!(
                rel < 1e-6,
                "layer {layer} unit {j} input {m}: {analytic} vs {fd}"
            );
        }
    }
    eprintln!("worst relative gradient error {worst:e}");
}

/// The printed eq. (34), with w² where w³ belongs, is measurably wrong.
#[test]
fn the_printed_w2_gradient_is_wrong() {
    let base = net_with_output_weights(4);
    let xs = inputs(40, 6);
    let mut n = base.clone();
    n.reset_state();
    for x in &xs {
        n.forward(*x);
    }
    let j = 1;
    let eps = 1e-6;
    let mut p = base.clone();
    *p.weight_mut(2, j, 0) += eps;
    let mut q = base.clone();
    *q.weight_mut(2, j, 0) -= eps;
    let fd = (output_after(&p, &xs) - output_after(&q, &xs)) / (2.0 * eps);
    let w2 = *base.clone().weight_mut(2, j, 0);
    let w3 = *base.clone().weight_mut(3, j, 0);
    let printed = n.grad_w2(j) / w3 * w2;
    assert!((printed - fd).abs() > 0.1 * fd.abs(), "{printed} vs {fd}");
}

#[test]
fn learning_rates_never_exceed_their_bounds() {
    let cfg = LearningRates {
        fraction: 0.5,
        cap: 0.05,
        frozen: false,
    };
    let mut n = DiagonalRnn::new(10, 1, 0.5);
    let mut r = ChaCha8Rng::seed_from_u64(2);
    for x in inputs(5000, 7) {
        n.forward(x);
        let bounds = n.rate_bounds();
        let eps = r.gen_range(-5.0..5.0);
        let used = n.learn(eps, &cfg);
        for k in 0..3 {
            assert!(
                used[k] >= 0.0 && used[k] < bounds[k],
                "alpha{} = {} >= {}",
                k + 1,
                used[k],
                bounds[k]
            );
            assert!(used[k] <= cfg.fraction * bounds[k] + 1e-15);
        }
        assert!(used[0] <= cfg.cap && used[1] <= cfg.cap);
        assert_eq!(
            used[2],
            cfg.fraction * 2.0 / 10.0,
            "Theorem 1: alpha3 = f·2/h"
        );
    }
    // it did learn: output weights moved away from zero
    assert!(n.weights().w3.iter().any(|w| w.abs() > 1e-3));
}

#[test]
fn frozen_networks_do_not_learn() {
    let cfg = LearningRates {
        fraction: 0.5,
        cap: 0.05,
        frozen: true,
    };
    let mut n = DiagonalRnn::new(5, 1, 0.5);
    let w0 = n.weights();
    for x in inputs(100, 1) {
        n.forward(x);
        assert_eq!(n.learn(1.0, &cfg), [0.0; 3]);
    }
    assert_eq!(n.weights(), w0);
}

#[test]
fn reset_restores_the_initial_recurrent_state() {
    let n0 = net_with_output_weights(5);
    let xs = inputs(30, 3);
    let mut a = n0.clone();
    let first: Vec<f64> = xs.iter().map(|x| a.forward(*x)).collect();
    a.reset_state();
    assert_eq!(a.output(), 0.0);
    for k in 0..5 {
        assert_eq!(a.grad_w2(k), 0.0);
        assert_eq!(a.grad_w1(k, 0), 0.0);
    }
    let again: Vec<f64> = xs.iter().map(|x| a.forward(*x)).collect();
    assert_eq!(first, again);
}

#[test]
fn weights_round_trip_and_bad_weights_are_refused() {
    let mut a = net_with_output_weights(5);
    let w = a.weights();
    let mut b = DiagonalRnn::new(5, 99, 0.1);
    b.set_weights(&w).unwrap();
    assert_eq!(b.weights(), w);
    let xs = inputs(10, 4);
    a.reset_state();
    for x in &xs {
        assert_eq!(a.forward(*x), b.forward(*x));
    }
    let mut small = DiagonalRnn::new(4, 1, 0.1);
    assert_eq!(
        small.set_weights(&w),
        Err(WeightsError::Size { got: 5, want: 4 })
    );
    let mut nan = w.clone();
    nan.w3[0] = f64::NAN;
    assert_eq!(b.set_weights(&nan), Err(WeightsError::NonFinite));
    let _: Weights = w;
}
