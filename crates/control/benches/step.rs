//! One step of each controller at the default settings (RNN: h = 5 per joint, learning on).
//! Run: `cargo bench -p flexhil-control`.
use criterion::{criterion_group, criterion_main, Criterion};
use flexhil_control::hybrid::{HybridGains, HybridLaw, Networks, Reference};
use flexhil_control::rnn::{DiagonalRnn, LearningRates};
use flexhil_control::Measurement;
use flexhil_kinematics::{Surface, TaskGeometry};
use std::hint::black_box;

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
    let nets = rnn.then(|| Networks::new(5, 1, 0.5, rates));
    HybridLaw::new(
        geometry,
        Reference::paper(),
        HybridGains::paper(!rnn),
        nets,
        1e-3,
    )
}

fn bench(c: &mut Criterion) {
    for (name, rnn) in [("rnn_h5", true), ("pid", false)] {
        let mut l = law(rnn);
        let mut k = 0u64;
        c.bench_function(&format!("controller_step_{name}"), |b| {
            b.iter(|| {
                k += 1;
                let t = k as f64 * 1e-3;
                let m = Measurement {
                    t_s: t,
                    theta_rad: [0.4 + 1e-4 * (t * 7.0).sin(), 1.0875],
                    dtheta_rad_per_s: [0.0377, 0.02],
                    tip_deflection_m: 1e-5,
                    tip_force_axial_n: 7.6,
                    tip_force_transverse_n: 6.4,
                    status: 0,
                    ..Default::default()
                };
                black_box(l.step(black_box(&m)))
            })
        });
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
