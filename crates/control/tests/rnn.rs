//! The learning rule: exact sensitivities (finite differences), rate bounds, reset, weights.

use flexhil_control::rnn::{exp, DiagonalRnn, Kernel, LearningRates, Weights, WeightsError};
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

/// Theorem 1's bounds computed here from the weights and the input, not by the network's own
/// `rate_bounds`: `α3 < 2/h`, `α2 < (1/h)/w³max²`, `α1 < (1/(h+3))/(w³max·x_max)²` (eqs.
/// (44)–(45) through `w³`). The rates the network uses are the configured fraction of these,
/// `α1`, `α2` capped; a network that computed its bounds wrongly (or from other weights than
/// the ones it steps from) fails here.
#[test]
fn learning_rates_never_exceed_their_bounds() {
    let cfg = LearningRates {
        fraction: 0.5,
        cap: 0.05,
        frozen: false,
    };
    let h = 10;
    let mut n = DiagonalRnn::new(h, 1, 0.5);
    let mut r = ChaCha8Rng::seed_from_u64(2);
    let (mut capped, mut uncapped) = (0, 0);
    for x in inputs(5000, 7) {
        n.forward(x);
        let w3max = n.weights().w3.iter().fold(0.0f64, |a, w| a.max(w.abs()));
        let xmax = x.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let theorem = [
            (1.0 / (h as f64 + 3.0)) / (w3max * xmax).powi(2),
            (1.0 / h as f64) / (w3max * w3max),
            2.0 / h as f64,
        ];
        let used = n.learn(r.gen_range(-5.0..5.0), &cfg);
        for k in 0..3 {
            let expected = if k < 2 {
                (cfg.fraction * theorem[k]).min(cfg.cap)
            } else {
                cfg.fraction * theorem[k]
            };
            assert!(
                used[k] >= 0.0 && used[k] < theorem[k],
                "alpha{} = {} >= Theorem 1's {}",
                k + 1,
                used[k],
                theorem[k]
            );
            assert!(
                (used[k] - expected).abs() <= 1e-12 * expected,
                "alpha{} = {} but the fraction of the bound, capped, is {expected}",
                k + 1,
                used[k]
            );
        }
        if cfg.fraction * theorem[1] > cfg.cap {
            capped += 1;
        } else {
            uncapped += 1;
        }
    }
    // both regimes were exercised: the cap while w³ is small, the bound once it has grown
    assert!(
        capped > 0 && uncapped > 0,
        "{capped} capped, {uncapped} not"
    );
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

/// Every kernel does the same IEEE operations unit by unit: the same outputs and weights, bit
/// for bit, over a long learning run, for unit counts that fill lane groups and that do not
/// (the padding units must stay silent).
#[test]
fn every_kernel_gives_the_same_bits() {
    let cfg = LearningRates {
        fraction: 0.3,
        cap: 0.05,
        frozen: false,
    };
    let fast = Kernel::detect();
    if fast == Kernel::Portable {
        eprintln!("this CPU runs the portable kernel only: nothing to compare it with");
    }
    for h in [1, 3, 4, 5, 8, 13, 32] {
        let mut a = DiagonalRnn::new(h, 11, 0.7);
        let mut b = a.clone();
        assert!(a.set_kernel(Kernel::Portable));
        assert!(b.set_kernel(fast));
        let mut r = ChaCha8Rng::seed_from_u64(h as u64);
        for x in inputs(3000, 5) {
            let (oa, ob) = (a.forward(x), b.forward(x));
            assert_eq!(oa.to_bits(), ob.to_bits(), "h = {h}: outputs {oa} vs {ob}");
            let eps = r.gen_range(-5.0..5.0);
            assert_eq!(a.learn(eps, &cfg), b.learn(eps, &cfg));
        }
        let (mut wa, mut wb) = (Vec::new(), Vec::new());
        a.for_each_weight(|w| wa.push(w.to_bits()));
        b.for_each_weight(|w| wb.push(w.to_bits()));
        assert_eq!(wa, wb, "h = {h}: weights differ between kernels");
        assert_eq!(wa.len(), 5 * h);
        assert!(
            a.weights().w3.iter().all(|w| w.abs() > 0.0),
            "h = {h}: every unit learned"
        );
    }
}

#[test]
fn a_kernel_the_cpu_lacks_is_refused() {
    let mut n = DiagonalRnn::new(5, 1, 0.5);
    assert_eq!(n.kernel(), Kernel::detect());
    assert_eq!(n.set_kernel(Kernel::Avx2), Kernel::Avx2.available());
    assert!(n.set_kernel(Kernel::Portable));
    assert_eq!(n.kernel(), Kernel::Portable);
}

fn ulps(a: f64, b: f64) -> u64 {
    (a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs()
}

/// The sigmoid's `exp` against libm: within 1 ulp wherever `eˣ` is a normal number, and
/// exact at 0; clamped to `e^±708` beyond; NaN stays NaN.
#[test]
fn the_networks_exp_is_within_an_ulp_of_libm() {
    let mut r = ChaCha8Rng::seed_from_u64(1);
    let mut worst = 0;
    for i in 0..200_000 {
        // dense near 0 (where the sigmoid works), and across the whole range
        let x: f64 = if i % 2 == 0 {
            r.gen_range(-40.0..40.0)
        } else {
            r.gen_range(-708.0..708.0)
        };
        worst = worst.max(ulps(exp(x), x.exp()));
    }
    for x in [
        1e-300,
        -1e-300,
        1e-17,
        -1e-17,
        0.5 * std::f64::consts::LN_2,
        -0.34657359,
    ] {
        worst = worst.max(ulps(exp(x), x.exp()));
    }
    assert!(worst <= 1, "worst error {worst} ulp");
    assert_eq!(exp(0.0), 1.0);
    assert_eq!(exp(1000.0), exp(708.0));
    assert!(exp(708.0).is_finite());
    assert_eq!(exp(-1000.0), exp(-708.0));
    assert!(exp(-708.0) > 0.0 && exp(-708.0).is_normal());
    assert!(exp(f64::NAN).is_nan());
}
