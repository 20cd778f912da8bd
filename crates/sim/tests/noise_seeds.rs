//! The map's noisy corners with other noise seeds than the map's: a real drive's sensors
//! (encoders of 2^-17 rev with a bias, velocity noise 1e-3 rad/s, force noise 0.1 N, biases) on
//! both scenarios, rigid and on the softest, least damped wall: the `rnn` law stays within its
//! limits and within 2x of the `pid` baseline's force error and joint errors, whatever the seed;
//! and with every imperfection of the issue at once (those sensors, the tip mass doubled, one
//! tick of extra loop delay), rigid and on walls at both ends of the map's stiffness range.

use flexhil_scenario::config::{ContactKind, ControllerKind, Scenario};
use flexhil_sim::{Figures, Metrics, Simulation};

fn root() -> std::path::PathBuf {
    std::path::PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
}

fn run(file: &str, wall: bool, seed: u64, kind: ControllerKind) -> (Figures, bool) {
    let wall = wall.then_some((2e3, 10.0));
    run_with(file, wall, seed, kind, |_| {})
}

/// A 60 s run of `file` with a real drive's sensors (noise `seed`), on the rigid surface or a
/// wall of (stiffness N/m, damping N·s/m), `edit` applied last: its figures and whether the
/// plant stayed within its model's range.
fn run_with(
    file: &str,
    wall: Option<(f64, f64)>,
    seed: u64,
    kind: ControllerKind,
    edit: impl FnOnce(&mut Scenario),
) -> (Figures, bool) {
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
    if let Some((k, d)) = wall {
        s.contact.model = ContactKind::Compliant;
        s.contact.stiffness_n_per_m = k;
        s.contact.damping_n_s_per_m = d;
        s.timing.max_step_s = 1e-4;
    }
    edit(&mut s);
    let mut sim = Simulation::new(&s).unwrap();
    let mut m = Metrics::new(&s);
    let summary = sim.run(60.0, |r| m.add(&r.truth));
    (m.figures(), summary.numerical_fault_at_s.is_none())
}

fn merit(f: &Figures) -> [f64; 3] {
    let [lo, hi] = f.force_error_band_n;
    [lo.abs().max(hi.abs()), f.max_abs_e1_rad, f.max_abs_e2_rad]
}

/// `rnn` within its limits and within 2x `pid` (which holds) in each figure; the worst ratio.
fn holds(r: (Figures, bool), p: (Figures, bool), what: &str) -> f64 {
    let ((r, r_ok), (p, p_ok)) = (r, p);
    assert!(p_ok && p.limit_exceeded.is_none(), "pid: {what}: {p}");
    assert!(
        r_ok && r.limit_exceeded.is_none(),
        "rnn diverged: {what}: {r}"
    );
    let (a, b) = (merit(&r), merit(&p));
    let worst = (0..3).map(|k| a[k] / b[k]).fold(0.0f64, f64::max);
    eprintln!("{what}: rnn {a:?}, pid {b:?}, worst {worst:.2}");
    assert!(worst <= 2.0, "{what}: rnn {a:?} against pid {b:?}");
    worst
}

#[test]
fn every_imperfection_at_once_holds() {
    // the tip mass doubled (the scenario's 0.2 kg → 0.4 kg) and one tick of extra delay, with a
    // real drive's sensors: rigid, and the map's softest and stiffest walls at their
    // extreme dampings (the stiff, least damped wall with delay is where both laws fail)
    let heavy_and_late = |s: &mut Scenario| {
        s.plant.m2_kg *= 2.0;
        s.timing.command_delay_ticks = 1;
    };
    for (file, wall) in [
        ("config/default.toml", None),
        ("config/physical.toml", None),
        ("config/default.toml", Some((2e3, 10.0))),
        ("config/default.toml", Some((1e6, 2000.0))),
        ("config/physical.toml", Some((2e3, 10.0))),
    ] {
        let r = run_with(file, wall, 1, ControllerKind::Rnn, heavy_and_late);
        let p = run_with(file, wall, 1, ControllerKind::Pid, heavy_and_late);
        holds(
            r,
            p,
            &format!("{file}, wall {wall:?}, tip mass x2, delay 1"),
        );
    }
}

#[test]
fn noisy_corners_hold_for_other_seeds() {
    for seed in [2, 3] {
        for (file, wall) in [
            ("config/default.toml", false),
            ("config/physical.toml", false),
            ("config/default.toml", true),
        ] {
            let r = run(file, wall, seed, ControllerKind::Rnn);
            let p = run(file, wall, seed, ControllerKind::Pid);
            holds(r, p, &format!("{file}, wall {wall}, seed {seed}"));
        }
    }
}
