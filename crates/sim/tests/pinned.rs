//! The figures of merit of the default scenario, pinned: speed work on the plant or the
//! controller (a faster `exp`, incremental trigonometry, vectorised loops) may move results by
//! rounding, never by more than `REL` of any figure (the reports print three digits).

use flexhil_scenario::config::{ControllerKind, Scenario};
use flexhil_sim::{Figures, Metrics, Simulation};

/// Relative tolerance on every figure: rounding-level changes pass, a changed law does not.
const REL: f64 = 1e-6;

fn root() -> std::path::PathBuf {
    std::path::PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
}

fn run(file: &str, kind: ControllerKind, seconds: f64) -> Figures {
    let mut s = Scenario::load(&root().join(file)).unwrap();
    s.controller.kind = kind;
    let mut sim = Simulation::new(&s).unwrap();
    let mut m = Metrics::new(&s);
    sim.run(seconds, |r| m.add(&r.truth));
    m.figures()
}

fn close(what: &str, got: f64, want: f64) {
    let tol = REL * want.abs().max(1e-300);
    assert!(
        (got - want).abs() <= tol,
        "{what}: {got:e}, pinned {want:e} (relative {:e}, allowed {REL:e})",
        (got - want).abs() / want.abs()
    );
}

/// `want`: max |e1|, max |e2|, force error band, max |w_E| from 1 s and overall, force
/// overshoot, min f_n (20 s; `rnn` with the bounded learning of `docs/control.md`, the `pid`
/// baseline's values those of commit 1b52136).
fn check(f: &Figures, want: [f64; 8]) {
    eprintln!(
        "[{:e}, {:e}, {:e}, {:e}, {:e}, {:e}, {:e}, {:e}]",
        f.max_abs_e1_rad,
        f.max_abs_e2_rad,
        f.force_error_band_n[0],
        f.force_error_band_n[1],
        f.max_abs_tip_deflection_m,
        f.max_abs_tip_deflection_all_m,
        f.force_overshoot_n,
        f.min_contact_force_n
    );
    close("max |e1|", f.max_abs_e1_rad, want[0]);
    close("max |e2|", f.max_abs_e2_rad, want[1]);
    close("force error min", f.force_error_band_n[0], want[2]);
    close("force error max", f.force_error_band_n[1], want[3]);
    close("max |w_E| from 1 s", f.max_abs_tip_deflection_m, want[4]);
    close("max |w_E|", f.max_abs_tip_deflection_all_m, want[5]);
    close("force overshoot", f.force_overshoot_n, want[6]);
    close("min f_n", f.min_contact_force_n, want[7]);
}

#[test]
fn default_scenario_rnn_figures_are_pinned() {
    let f = run("config/default.toml", ControllerKind::Rnn, 20.0);
    check(
        &f,
        [
            1.1146817568974399e-7,
            6.140326691550513e-8,
            -7.896026447440363e-5,
            6.589952266011778e-5,
            9.048831424858626e-6,
            9.048831424858626e-6,
            2.1023527541441211e-1,
            9.969359064572613e0,
        ],
    );
}

#[test]
fn default_scenario_pid_figures_are_pinned() {
    let f = run("config/default.toml", ControllerKind::Pid, 20.0);
    check(
        &f,
        [
            1.6687531153580792e-6,
            6.622288071245208e-7,
            -9.682092080076643e-5,
            9.067102212156897e-5,
            6.569188734998413e-6,
            6.569188734998413e-6,
            1.9917570340787272e-1,
            9.999885678033406e0,
        ],
    );
}

#[test]
fn physical_scenario_rnn_figures_are_pinned() {
    let f = run("config/physical.toml", ControllerKind::Rnn, 20.0);
    check(
        &f,
        [
            1.9010846361577904e-6,
            1.6547399734889723e-6,
            -1.98997666923173e-2,
            2.160642051288164e-2,
            1.0212879260432955e-1,
            1.0212879260432955e-1,
            2.707214638074973e-2,
            9.983169139559176e-1,
        ],
    );
}
