//! The integrator's measured convergence order, and the error at the default step.

use crate::common::*;
use flexhil_plant::contact::{ContactModel, ForceModel};
use flexhil_plant::modes::BeamModes;
use flexhil_plant::Plant;

/// Final `z` after `t_end` s of the given scenario with steps of `h` s.
fn run(contact: ContactModel, fm: ForceModel, h: f64, t_end: f64) -> Vec<f64> {
    let mut s = spec(2, contact, fm);
    s.max_step_s = h;
    let m = BeamModes::new(&s.arm.beam, 2).unwrap();
    let mut p = Plant::<4>::new(&s, &m);
    if contact == ContactModel::None {
        p.set_state(0.0, &[0.4, 1.0, 0.01, -0.0005], &[0.8, -1.5, 0.05, 0.02]);
    } else {
        p.place_on_surface(0.4, 0.3, 0.0).unwrap();
    }
    let ticks = (t_end / 1e-3).round() as usize;
    for k in 0..ticks {
        // a smooth torque schedule, sampled once per 1 ms tick as a controller would
        let t = k as f64 * 1e-3;
        p.advance(1e-3, [0.5 * (3.0 * t).sin(), 0.3 * (5.0 * t).cos()]);
    }
    p.z().to_vec()
}

fn err(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

fn order(contact: ContactModel, fm: ForceModel) -> (f64, f64) {
    let reference = run(contact, fm, 1e-3 / 64.0, 1.0);
    let e1 = err(&run(contact, fm, 1e-3, 1.0), &reference);
    let e2 = err(&run(contact, fm, 0.5e-3, 1.0), &reference);
    let e4 = err(&run(contact, fm, 0.25e-3, 1.0), &reference);
    let p1 = (e1 / e2).log2();
    let p2 = (e2 / e4).log2();
    eprintln!("{contact:?}/{fm:?}: errors {e1:e} {e2:e} {e4:e}; orders {p1:.2} {p2:.2}");
    (0.5 * (p1 + p2), e1)
}

#[test]
fn rk4_is_fourth_order_in_free_motion() {
    let (p, e1) = order(ContactModel::None, ForceModel::Physical);
    // docs/dynamics.md: orders 3.93–3.97 (mean 3.95), 4.9e-6 at 1 ms
    assert!((3.9..4.0).contains(&p), "measured order {p}");
    // why a 1 ms step is the default: after 1 s of brisk free motion the largest
    // coordinate error is far below anything a sensor of the rig resolves
    assert!(e1 < 5.5e-6, "error at 1 ms: {e1:e}");
}

#[test]
fn rk4_with_projection_is_fourth_order_on_the_rigid_surface() {
    for fm in [ForceModel::Paper, ForceModel::Physical] {
        let (p, e1) = order(ContactModel::Rigid, fm);
        // docs/dynamics.md: orders 3.60–3.85 (paper), 5.3–5.9 (physical); 1.1e-10 and
        // 4.4e-10 at 1 ms
        let (low, max_e1) = match fm {
            ForceModel::Paper => (3.6, 1.3e-10),
            ForceModel::Physical => (5.5, 5e-10),
        };
        assert!(p > low, "{fm:?}: measured order {p}");
        assert!(e1 < max_e1, "{fm:?}: error at 1 ms: {e1:e}");
    }
}

#[test]
fn the_substep_bound_keeps_the_highest_modes_phase_drift_within_its_tolerance() {
    use flexhil_plant::plant::{
        accurate_step_s, rk4_frequency_error, PHASE_DRIFT_TOLERANCE_RAD_PER_S,
    };
    let tol = PHASE_DRIFT_TOLERANCE_RAD_PER_S;
    // the default arm (ω_max ≈ 270 rad/s) keeps its 1 ms step: one substep per tick
    assert!(accurate_step_s(270.0) > 1e-3, "{}", accurate_step_s(270.0));
    let mut s = spec(2, ContactModel::Rigid, ForceModel::Paper);
    s.max_step_s = 1e-3;
    let m = BeamModes::new(&s.arm.beam, 2).unwrap();
    let p = Plant::<4>::new(&s, &m);
    let w = p.highest_frequency_rad_per_s();
    eprintln!(
        "default arm: ω_max = {w:.1} rad/s, ω·h = {:.3} at 1 ms",
        w * 1e-3
    );
    assert_eq!(p.substep_bound_s(), 1e-3, "ω_max = {w}");
    assert!(270.0 * rk4_frequency_error(0.27) < tol);
    // what stability alone allowed on the stiff beam: ω·h = 1, 22 rad/s of drift
    assert!(3.9e3 * rk4_frequency_error(1.0) > 20.0);
    // measured, not only by the formula: ẍ = −ω²x with RK4 at the bound for ω = 3.9e3 rad/s
    // over 2 s, its zero crossings against the true ones
    let omega = 3.9e3;
    let h = accurate_step_s(omega);
    eprintln!(
        "ω = {omega} rad/s: substep {h:.3e} s (ω·h = {:.3})",
        omega * h
    );
    let (mut x, mut v) = (
        nalgebra::SVector::<f64, 1>::new(1.0),
        nalgebra::SVector::<f64, 1>::new(0.0),
    );
    let (mut t, mut last) = (0.0, 0.0);
    let mut crossings = 0u32;
    while t < 2.0 {
        let a = x * (-omega * omega);
        let (xn, vn) =
            flexhil_plant::integrator::rk4_step(|z, _| z * (-omega * omega), &x, &v, a, h);
        if (x[0] > 0.0) != (xn[0] > 0.0) {
            last = t + h * x[0] / (x[0] - xn[0]);
            crossings += 1;
        }
        (x, v, t) = (xn, vn, t + h);
    }
    // the true k-th zero crossing of cos(ωt) is at (k − ½)·π/ω
    let drift = (last * omega - (crossings as f64 - 0.5) * std::f64::consts::PI).abs() / last;
    eprintln!("phase drift {drift:.4} rad/s measured (tolerance {tol:.4})");
    assert!(drift <= tol * 1.02, "{drift}");
}

#[test]
fn gauss_legendre_follows_a_stiff_mode_in_phase_and_keeps_its_energy() {
    use flexhil_plant::plant::{gauss2_accurate_step_s, PHASE_DRIFT_TOLERANCE_RAD_PER_S};
    // ẍ = −ω²x at the Gauss–Legendre bound for ω = 3.9e3 rad/s over 2 s: zero crossings
    // against the true ones, and ½v² + ½ω²x² against its start (RK4 loses (ω·h)⁶/72 a step)
    let omega = 3.9e3;
    let h = gauss2_accurate_step_s(omega);
    let (mut x, mut v) = (
        nalgebra::SVector::<f64, 1>::new(1.0),
        nalgebra::SVector::<f64, 1>::new(0.0),
    );
    let energy = |x: f64, v: f64| 0.5 * v * v + 0.5 * omega * omega * x * x;
    let e0 = energy(x[0], v[0]);
    let (mut t, mut last, mut worst) = (0.0, 0.0, 0.0f64);
    let mut crossings = 0u32;
    while t < 2.0 {
        let a = x * (-omega * omega);
        let (xn, vn) =
            flexhil_plant::integrator::gauss2_step(|z, _| z * (-omega * omega), &x, &v, a, h);
        if (x[0] > 0.0) != (xn[0] > 0.0) {
            last = t + h * x[0] / (x[0] - xn[0]);
            crossings += 1;
        }
        (x, v, t) = (xn, vn, t + h);
        worst = worst.max((energy(x[0], v[0]) / e0 - 1.0).abs());
    }
    let drift = (last * omega - (crossings as f64 - 0.5) * std::f64::consts::PI).abs() / last;
    eprintln!(
        "Gauss–Legendre, ω·h = {:.3}: phase drift {drift:.4} rad/s, energy {worst:.1e}",
        omega * h
    );
    assert!(drift <= PHASE_DRIFT_TOLERANCE_RAD_PER_S * 1.02, "{drift}");
    assert!(worst < 1e-11, "{worst:e}");
}
