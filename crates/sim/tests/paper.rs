//! The paper's figures, offline, with the paper's parameters and rigid contact.

use flexhil_control::Controller;
use flexhil_scenario::config::{ControllerKind, Scenario};
use flexhil_sim::{Figures, Metrics, Simulation};

fn root() -> std::path::PathBuf {
    std::path::PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
}

fn run(s: &Scenario, seconds: f64) -> Figures {
    let mut sim = Simulation::new(s).unwrap();
    let mut m = Metrics::new(s);
    sim.run(seconds, |r| m.add(&r.truth));
    m.figures()
}

fn with(kind: ControllerKind, file: &str) -> Scenario {
    let mut s = Scenario::load(&root().join(file)).unwrap();
    s.controller.kind = kind;
    s
}

#[test]
fn paper_model_rnn_meets_the_papers_figures_and_beats_pid() {
    let rnn = run(&with(ControllerKind::Rnn, "config/default.toml"), 30.0);
    let pid = run(&with(ControllerKind::Pid, "config/default.toml"), 30.0);
    eprintln!("rnn {rnn:?}\npid {pid:?}");
    assert!(rnn.max_abs_e1_rad <= 1e-4, "{rnn:?}");
    assert!(rnn.max_abs_e2_rad <= 6e-4, "{rnn:?}");
    assert!(
        rnn.force_error_band_n[0] >= -0.2 && rnn.force_error_band_n[1] <= 0.2,
        "{rnn:?}"
    );
    assert!(rnn.max_abs_tip_deflection_m <= 0.5e-3, "{rnn:?}");
    assert!(rnn.min_contact_force_n > 0.0, "{rnn:?}");
    assert!(
        rnn.max_abs_e1_rad < pid.max_abs_e1_rad,
        "rnn {rnn:?} pid {pid:?}"
    );
}

#[test]
fn physical_model_both_laws_hold_the_contact_for_a_minute() {
    for kind in [ControllerKind::Rnn, ControllerKind::Pid] {
        let s = with(kind, "config/physical.toml");
        let f = run(&s, 60.0);
        eprintln!("{kind:?} {f:?}");
        assert!(f.min_contact_force_n > 0.0, "{kind:?}: contact lost {f:?}");
        assert!(
            f.force_error_band_n[0] >= -0.2 && f.force_error_band_n[1] <= 0.2,
            "{kind:?} {f:?}"
        );
        assert!(f.max_abs_e1_rad < 1e-3, "{kind:?} {f:?}");
        // link 2 really is bent by the contact force
        assert!(f.max_abs_tip_deflection_m > 0.04, "{kind:?} {f:?}");
    }
}

#[test]
fn learning_rates_stay_inside_their_bounds_in_closed_loop() {
    let s = with(ControllerKind::Rnn, "config/default.toml");
    let mut sim = Simulation::new(&s).unwrap();
    let h = s.controller.rnn.hidden_units as f64;
    let f = s.controller.rnn.learning_rate_fraction;
    let cap = s.controller.rnn.learning_rate_cap;
    let mut learned = false;
    for _ in 0..5000 {
        sim.tick();
        let t = sim.controller.telemetry();
        for a in t.learning_rate {
            assert!(a[2] <= f * 2.0 / h + 1e-15 && a[2] < 2.0 / h, "{a:?}");
            assert!(a[0] <= cap && a[1] <= cap, "{a:?}");
        }
        learned |= t.network_output_n_m[0].abs() > 0.0;
    }
    assert!(learned);
}
