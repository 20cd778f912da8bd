//! The map's noisy corners with other noise seeds than the map's: a real drive's sensors
//! (encoders of 2^-17 rev with a bias, velocity noise 1e-3 rad/s, force noise 0.1 N, biases) on
//! both scenarios, rigid and on the softest, least damped wall: the `rnn` law stays within its
//! limits and within 2x of the `pid` baseline's force error and joint errors, whatever the seed.

use flexhil_config::{ContactKind, ControllerKind, Scenario};
use flexhil_sim::{Figures, Metrics, Simulation};

fn root() -> std::path::PathBuf {
    std::path::PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
}

fn run(file: &str, wall: bool, seed: u64, kind: ControllerKind) -> (Figures, bool) {
    let mut s = Scenario::load(&root().join(file)).unwrap();
    s.controller.kind = kind;
    let n = &mut s.sensors;
    n.seed = seed;
    n.angle_rad.quantum = std::f64::consts::TAU / 131_072.0;
    n.angle_rad.bias = 1e-4;
    n.velocity_rad_per_s.noise_std = 1e-3;
    n.velocity_rad_per_s.bias = 1e-4;
    n.force_n.noise_std = 0.1;
    n.force_n.bias = 0.05;
    if wall {
        s.contact.model = ContactKind::Compliant;
        s.contact.stiffness_n_per_m = 2e3;
        s.contact.damping_n_s_per_m = 10.0;
        s.timing.max_step_s = 1e-4;
    }
    let mut sim = Simulation::new(&s).unwrap();
    let mut m = Metrics::new(&s);
    let summary = sim.run(60.0, |r| m.add(&r.truth));
    (m.figures(), summary.numerical_fault_at_s.is_none())
}

fn merit(f: &Figures) -> [f64; 3] {
    let [lo, hi] = f.force_error_band_n;
    [lo.abs().max(hi.abs()), f.max_abs_e1_rad, f.max_abs_e2_rad]
}

#[test]
fn noisy_corners_hold_for_other_seeds() {
    for seed in [2, 3] {
        for (file, wall) in [
            ("config/default.toml", false),
            ("config/physical.toml", false),
            ("config/default.toml", true),
        ] {
            let (r, r_ok) = run(file, wall, seed, ControllerKind::Rnn);
            let (p, p_ok) = run(file, wall, seed, ControllerKind::Pid);
            assert!(
                p_ok && p.limit_exceeded.is_none(),
                "pid: {file} {wall} {seed}"
            );
            assert!(
                r_ok && r.limit_exceeded.is_none(),
                "rnn diverged: {file}, wall {wall}, seed {seed}: {r}"
            );
            let (a, b) = (merit(&r), merit(&p));
            let worst = (0..3).map(|k| a[k] / b[k]).fold(0.0f64, f64::max);
            eprintln!("{file}, wall {wall}, seed {seed}: rnn {a:?}, pid {b:?}, worst {worst:.2}");
            assert!(
                worst <= 2.0,
                "{file}, wall {wall}, seed {seed}: rnn {a:?} against pid {b:?}"
            );
        }
    }
}
