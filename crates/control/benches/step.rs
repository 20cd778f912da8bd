//! One step of each controller at the default settings (RNN: h = 5 per joint, learning on).
//! Run: `cargo bench -p flexhil-control`.
use criterion::{criterion_group, criterion_main, Criterion};
use flexhil_control::hybrid::{HybridGains, HybridLaw, Networks, Reference};
use flexhil_control::rates::RateEstimator;
use flexhil_control::rnn::{DiagonalRnn, LearningRates};
use flexhil_control::Measurement;
use flexhil_core::kinematics::{Surface, TaskGeometry};
use std::hint::black_box;

fn law(rnn: bool, observer: bool) -> HybridLaw {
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
    let nets = rnn.then(|| Networks::new(5, 1, 0.5, rates));
    HybridLaw::new(
        geometry,
        Reference::paper(),
        HybridGains {
            rate_estimator: if observer {
                RateEstimator::Observer
            } else {
                RateEstimator::Measured
            },
            ..HybridGains::paper(!rnn)
        },
        nets,
        1e-3,
    )
}

/// The `k`-th sample of a slow motion (a 17-bit-like angle ripple on joint 1).
fn sample(k: u64) -> Measurement {
    let t = k as f64 * 1e-3;
    Measurement {
        t_s: t,
        theta_rad: [0.4 + 1e-4 * (t * 7.0).sin(), 1.0875],
        dtheta_rad_per_s: [0.0377, 0.02],
        tip_deflection_m: 1e-5,
        tip_force_axial_n: 7.6,
        tip_force_transverse_n: 6.4,
        status: 0,
        ..Default::default()
    }
}

fn bench(c: &mut Criterion) {
    for (name, rnn, observer) in [
        ("rnn_h5", true, false),
        ("pid", false, false),
        ("rnn_h5_observer", true, true),
        ("pid_observer", false, true),
    ] {
        let mut l = law(rnn, observer);
        let mut k = 0u64;
        c.bench_function(&format!("controller_step_{name}"), |b| {
            b.iter(|| {
                k += 1;
                black_box(l.step(black_box(&sample(k))))
            })
        });
    }
    percentiles();
}

/// Each step timed alone, 200 000 steps per law: the p50 and p99 of the step with the reported
/// rates and with the tracking observer's (what the observer costs on the real-time path).
fn percentiles() {
    for (name, rnn) in [("rnn_h5", true), ("pid", false)] {
        let mut p = [[0.0; 2]; 2];
        for (j, observer) in [false, true].into_iter().enumerate() {
            let mut l = law(rnn, observer);
            let mut ns: Vec<u64> = (0..200_000u64)
                .map(|k| {
                    let m = sample(k);
                    let t0 = std::time::Instant::now();
                    black_box(l.step(black_box(&m)));
                    t0.elapsed().as_nanos() as u64
                })
                .collect();
            ns.sort_unstable();
            p[j] = [ns[ns.len() / 2] as f64, ns[ns.len() * 99 / 100] as f64];
        }
        println!(
            "controller step {name}: p50 {:.0} ns, p99 {:.0} ns (reported rates); p50 {:.0} ns, p99 {:.0} ns (tracking observer)",
            p[0][0], p[0][1], p[1][0], p[1][1]
        );
    }
}

/// The network part alone: one joint's `forward` + `learn` (the law runs two per step).
fn network(c: &mut Criterion) {
    let rates = LearningRates {
        fraction: 0.1,
        cap: 0.02,
        frozen: false,
    };
    let mut net = DiagonalRnn::new(5, 1, 0.5);
    let mut k = 0u64;
    c.bench_function("rnn_forward_learn_h5", |b| {
        b.iter(|| {
            k += 1;
            let t = k as f64 * 1e-3;
            let x = [0.4 + 1e-4 * t, 0.377, 0.01 * (k % 7) as f64];
            let o = net.forward(black_box(x));
            black_box(net.learn(black_box(1e-3 - 1e-4 * o), &rates))
        })
    });
}

criterion_group!(benches, bench, network);
criterion_main!(benches);
