//! One absurd but finite sample (a sensor or driver fault) must not disable the controller: its
//! filters, integrators and networks take only plausible samples, and the torque is back to what
//! an undisturbed run commands at once.

use flexhil_control::Controller;
use flexhil_core::signals::Measurement;
use flexhil_scenario::config::{ControllerKind, Scenario};
use flexhil_sim::Simulation;

fn root() -> std::path::PathBuf {
    std::path::PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
}

/// The default scenario's run with `corrupt` applied to the sample of tick `at`: the largest
/// torque difference from the clean run at any tick and in the last half second, and the
/// contact force range after the bad tick.
fn run(kind: ControllerKind, corrupt: impl Fn(&mut Measurement)) -> (f64, f64, [f64; 2]) {
    let mut s = Scenario::load(&root().join("config/default.toml")).unwrap();
    s.controller.kind = kind;
    let mut clean = Simulation::new(&s).unwrap();
    let mut hit = Simulation::new(&s).unwrap();
    let (at, n) = (1000, 2000);
    let mut worst: f64 = 0.0;
    let mut late: f64 = 0.0;
    let mut f_range = [f64::INFINITY, f64::NEG_INFINITY];
    for k in 0..n {
        let a = clean.tick();
        let truth = hit.arm.truth();
        let mut m = hit.arm.measure_truth(&truth);
        if k == at {
            corrupt(&mut m);
        }
        let tau = hit.controller.step(&m).tau_n_m;
        hit.arm.step(1e-3, tau);
        hit.arm.plant.set_time_s((k + 1) as f64 * 1e-3);
        for i in 0..2 {
            assert!(tau[i].is_finite(), "tick {k}: torque {tau:?}");
            let d = (tau[i] - a.tau_n_m[i]).abs();
            worst = worst.max(d);
            if k >= n - 500 {
                late = late.max(d);
            }
        }
        if k > at {
            let f = hit.arm.truth().contact_force_n;
            f_range = [f_range[0].min(f), f_range[1].max(f)];
        }
    }
    (worst, late, f_range)
}

fn absurd_deflection(m: &mut Measurement) {
    m.tip_deflection_m = 1e306;
}

fn absurd_rate(m: &mut Measurement) {
    m.dtheta_rad_per_s = [1e300, -1e300];
}

#[test]
fn one_absurd_sample_leaves_the_torque_as_the_clean_runs() {
    for kind in [ControllerKind::Rnn, ControllerKind::Pid] {
        for (what, corrupt) in [
            (
                "a 1e306 m deflection",
                absurd_deflection as fn(&mut Measurement),
            ),
            ("a 1e300 rad/s rate", absurd_rate),
        ] {
            let (worst, late, f) = run(kind, corrupt);
            eprintln!(
                "{kind:?}, {what}: torque off the clean run's by at most {worst:.2e} N·m, \
                 {late:.2e} N·m in the last 0.5 s; f_n in [{:.5}, {:.5}] N after it",
                f[0], f[1]
            );
            // the bad tick repeats the previous tick's sample (and the networks skip one
            // step of learning): a few mN·m at most, never the filters' ±inf or a torque of
            // 0 for the rest of the run, and fading
            assert!(worst < 0.02, "{kind:?}, {what}: torque off by {worst} N·m");
            assert!(
                late < 2e-3,
                "{kind:?}, {what}: torque still off by {late} N·m"
            );
            assert!(
                f[0] > 9.99 && f[1] < 10.01,
                "{kind:?}, {what}: contact force {f:?} N after the bad sample"
            );
        }
    }
}
