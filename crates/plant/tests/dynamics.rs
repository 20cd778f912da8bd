//! Mass matrix, kinetic energy, conservation laws and contact.

use crate::common::*;
use flexhil_plant::contact::{ContactModel, ForceModel};
use flexhil_plant::modes::BeamModes;
use flexhil_plant::{AnyPlant, Plant};
use proptest::prelude::*;

fn plant4(
    contact: ContactModel,
    fm: ForceModel,
) -> (Plant<4>, BeamModes, flexhil_plant::PlantSpec) {
    let s = spec(2, contact, fm);
    let m = BeamModes::new(&s.arm.beam, 2).unwrap();
    (Plant::<4>::new(&s, &m), m, s)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn mass_matrix_is_spd_and_gives_the_kinetic_energy(
        th in prop::array::uniform2(-3.0f64..3.0),
        q in prop::array::uniform4(-0.1f64..0.1),
        thd in prop::array::uniform2(-5.0f64..5.0),
        qd in prop::array::uniform4(-1.0f64..1.0),
    ) {
        let s = spec(4, ContactModel::None, ForceModel::Physical);
        let m = BeamModes::new(&s.arm.beam, 4).unwrap();
        let p = Plant::<6>::new(&s, &m);
        let z = [th[0], th[1], q[0], q[1], q[2], q[3]];
        let zd = [thd[0], thd[1], qd[0], qd[1], qd[2], qd[3]];
        let mm = p.mass_matrix_at(&z);
        prop_assert!((mm - mm.transpose()).abs().max() < 1e-14);
        let eig = mm.symmetric_eigenvalues();
        prop_assert!(eig.min() > 0.0, "eigenvalues {eig}");
        let v = nalgebra::SVector::<f64, 6>::from_column_slice(&zd);
        let t_m = 0.5 * v.dot(&(mm * v));
        let t_d = kinetic_energy_direct(&s.arm, &m, &z, &zd);
        prop_assert!(((t_m - t_d) / t_d).abs() < 1e-10, "{t_m} vs {t_d}");
    }
}

/// `h = Ṁż − ½∂(żᵀMż)/∂z` against central differences of `M`.
#[test]
fn velocity_terms_match_finite_differences_of_the_mass_matrix() {
    use flexhil_plant::mass_matrix::Inertia;
    use nalgebra::SVector;
    let s = spec(3, ContactModel::None, ForceModel::Physical);
    let m = BeamModes::new(&s.arm.beam, 3).unwrap();
    let inertia = Inertia::<5>::new(&s.arm, &m);
    let z = SVector::<f64, 5>::from([0.3, 1.1, 0.02, -0.004, 0.001]);
    let zd = SVector::<f64, 5>::from([0.7, -1.3, 0.3, 0.2, -0.1]);
    let eps = 1e-6;
    let mut mdot = nalgebra::SMatrix::<f64, 5, 5>::zeros();
    let mut grad = SVector::<f64, 5>::zeros();
    for k in 0..5 {
        let mut zp = z;
        let mut zm = z;
        zp[k] += eps;
        zm[k] -= eps;
        let dm = (inertia.mass_matrix(&zp) - inertia.mass_matrix(&zm)) / (2.0 * eps);
        mdot += dm * zd[k];
        grad[k] = 0.5 * zd.dot(&(dm * zd));
    }
    let h_fd = mdot * zd - grad;
    let h = inertia.velocity_terms(&z, &zd);
    assert!(
        (h - h_fd).abs().max() < 1e-7 * h.abs().max(),
        "{h} vs {h_fd}"
    );
}

fn free_state(p: &mut Plant<4>) {
    p.set_state(0.0, &[0.4, 1.0, 0.01, -0.0005], &[0.8, -1.5, 0.05, 0.02]);
}

#[test]
fn energy_is_conserved_in_free_motion() {
    let (mut p, _, _) = plant4(ContactModel::None, ForceModel::Physical);
    free_state(&mut p);
    let e0 = p.energy_j();
    let mut worst: f64 = 0.0;
    for _ in 0..4000 {
        p.advance(0.5e-3, [0.0, 0.0]);
        worst = worst.max(((p.energy_j() - e0) / e0).abs());
    }
    assert!(worst < 1e-6, "relative energy drift {worst:e}");
}

#[test]
fn angular_momentum_about_joint_one_is_conserved_under_a_joint_two_pulse() {
    let (mut p, m, s) = plant4(ContactModel::None, ForceModel::Physical);
    free_state(&mut p);
    let l = |p: &Plant<4>| angular_momentum_direct(&s.arm, &m, p.z(), p.zd());
    let l0 = l(&p);
    let mut worst: f64 = 0.0;
    for k in 0..2000 {
        let tau2 = if (200..400).contains(&k) { 2.0 } else { 0.0 };
        p.advance(1e-3, [0.0, tau2]);
        worst = worst.max(((l(&p) - l0) / l0).abs());
    }
    // the pulse really moved the arm
    assert!(p.zd()[1].abs() > 0.1);
    assert!(worst < 1e-6, "relative momentum drift {worst:e}");
}

fn rigid_energy_test(fm: ForceModel) {
    let (mut p, _, _) = plant4(ContactModel::Rigid, fm);
    p.place_on_surface(0.4, 0.6, 0.0).unwrap();
    // excite the beam too
    let mut zd = p.zd().to_vec();
    zd[2] = 0.05;
    let z = p.z().to_vec();
    p.set_state(0.0, &z, &zd);
    // velocities back on the constraint
    p.advance(1e-9, [0.0, 0.0]);
    let e0 = p.energy_j();
    let (mut worst_e, mut worst_omega): (f64, f64) = (0.0, 0.0);
    let mut fmax: f64 = 0.0;
    for _ in 0..2000 {
        p.advance(1e-3, [0.0, 0.0]);
        let t = p.truth();
        worst_e = worst_e.max(((p.energy_j() - e0) / e0).abs());
        worst_omega = worst_omega.max(t.constraint_m.abs());
        fmax = fmax.max(t.contact_force_n.abs());
    }
    assert!(fmax > 0.01, "the constraint did work: max |f_n| = {fmax}");
    assert!(worst_e < 1e-6, "{fm:?}: relative energy drift {worst_e:e}");
    assert!(worst_omega < 1e-9, "{fm:?}: |Ω| = {worst_omega:e}");
}

#[test]
fn rigid_contact_conserves_energy_paper_model() {
    rigid_energy_test(ForceModel::Paper);
}

#[test]
fn rigid_contact_conserves_energy_physical_model() {
    rigid_energy_test(ForceModel::Physical);
}

#[test]
fn rigid_static_equilibrium_needs_the_returned_torques() {
    for fm in [ForceModel::Paper, ForceModel::Physical] {
        let (mut p, _, _) = plant4(ContactModel::Rigid, fm);
        let tau = p.place_on_surface(0.4, 0.0, 10.0).unwrap();
        for _ in 0..500 {
            p.advance(1e-3, tau);
        }
        let t = p.truth();
        assert!(
            (t.contact_force_n - 10.0).abs() < 1e-6,
            "{fm:?}: f_n = {}",
            t.contact_force_n
        );
        assert!(t.dtheta_rad_per_s[0].abs() < 1e-9 && t.dq_m_per_s[0].abs() < 1e-9);
        if fm == ForceModel::Physical {
            // the spec: about 0.09 m of deflection at θ1 = 0.4 under 10 N
            assert!(
                (t.tip_deflection_m.abs() - 0.09).abs() < 0.01,
                "w_E = {}",
                t.tip_deflection_m
            );
        } else {
            assert!(t.tip_deflection_m.abs() < 1e-12);
        }
    }
}

#[test]
fn compliant_wall_stops_a_pushing_tip_and_lets_a_pulled_tip_lift_off() {
    let mut s = spec(
        2,
        ContactModel::Compliant {
            stiffness_n_per_m: 2e4,
            damping_n_s_per_m: 50.0,
        },
        ForceModel::Paper,
    );
    s.arm.joint_friction_n_m_s_per_rad = [0.5, 0.5];
    s.arm.modal_damping_ratio = 0.1;
    let (mut arm, _) = AnyPlant::new(&s).unwrap();
    arm.place_on_surface(0.4, 0.0, 0.0).unwrap();
    // the torque that presses 5 N at this pose
    let g = s
        .geometry()
        .joint_gradient(0.4, s.geometry().psi(0.4).unwrap());
    let push = [5.0 * g[0], 5.0 * g[1]];
    // A wall holds the normal direction only: a PD on θ1 holds the tangential one.
    let hold = |t: &flexhil_plant::Truth, base: [f64; 2]| {
        [
            base[0] + 20.0 * (0.4 - t.theta_rad[0]) - 2.0 * t.dtheta_rad_per_s[0],
            base[1],
        ]
    };
    for _ in 0..3000 {
        let t = arm.truth();
        arm.advance(1e-3, hold(&t, push));
    }
    let t = arm.truth();
    assert!(
        t.dtheta_rad_per_s[0].abs() < 1e-3,
        "tip stopped: {:?}",
        t.dtheta_rad_per_s
    );
    assert!(
        (t.contact_force_n - 5.0).abs() < 0.05,
        "f_n = {}",
        t.contact_force_n
    );
    assert!(
        t.constraint_m > 0.0 && t.constraint_m < 1e-3,
        "penetration {}",
        t.constraint_m
    );
    let pull = [-push[0], -push[1]];
    let mut lifted = false;
    for _ in 0..500 {
        let t = arm.truth();
        arm.advance(1e-3, hold(&t, pull));
        let t = arm.truth();
        if t.constraint_m < -1e-3 {
            lifted = true;
            assert_eq!(t.contact_force_n, 0.0);
        }
    }
    assert!(lifted, "tip left the wall");
    // push again: the tip strikes the wall again and is stopped
    let mut struck = false;
    for _ in 0..3000 {
        let t = arm.truth();
        arm.advance(1e-3, hold(&t, push));
        struck |= arm.truth().contact_force_n > 0.0;
    }
    assert!(struck);
    let t = arm.truth();
    assert!((t.contact_force_n - 5.0).abs() < 0.1, "{t:?}");
}

#[test]
fn non_finite_torque_is_replaced_and_flagged() {
    let (mut p, _, _) = plant4(ContactModel::Rigid, ForceModel::Paper);
    p.place_on_surface(0.4, 0.0, 0.0).unwrap();
    let flags = p.advance(1e-3, [f64::NAN, f64::INFINITY]);
    assert_ne!(flags & flexhil_core::signals::status::NON_FINITE_TORQUE, 0);
    assert!(p.z().iter().all(|x| x.is_finite()));
    let flags = p.advance(1e-3, [1e9, 0.0]);
    assert_ne!(flags & flexhil_core::signals::status::TORQUE_SATURATED, 0);
}

/// `√λ_max(M⁻¹K)` by an independent route: the symmetric form `L⁻¹·K·L⁻ᵀ` with `M = L·Lᵀ`,
/// solved by nalgebra's symmetric eigen decomposition.
fn omega_max_reference(p: &Plant<6>, th2: f64, k: &[f64]) -> f64 {
    let mut z = nalgebra::SVector::<f64, 6>::zeros();
    z[1] = th2;
    let mm = p.mass_matrix_at(z.as_slice());
    let m = nalgebra::DMatrix::from_fn(6, 6, |i, j| mm[(i, j)]);
    let l = m.cholesky().unwrap().l();
    let linv = l.try_inverse().unwrap();
    let kd = nalgebra::DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(k));
    let a = &linv * kd * linv.transpose();
    let a = (&a + a.transpose()) * 0.5;
    a.symmetric_eigenvalues().max().sqrt()
}

#[test]
fn the_highest_frequency_matches_an_independent_eigen_solve_and_sets_the_substep() {
    let mut s = spec(4, ContactModel::None, ForceModel::Physical);
    s.arm.beam.ei_n_m2 = 5.0;
    s.max_step_s = 1e-3;
    let m = BeamModes::new(&s.arm.beam, 4).unwrap();
    let p = Plant::<6>::new(&s, &m);
    let mut k = vec![0.0, 0.0];
    for i in 0..4 {
        k.push(m.stiffness_n_per_m[i][i]);
    }
    let reference = [
        0.0,
        std::f64::consts::FRAC_PI_2,
        -std::f64::consts::FRAC_PI_2,
        std::f64::consts::PI,
    ]
    .iter()
    .map(|&th2| omega_max_reference(&p, th2, &k))
    .fold(0.0, f64::max);
    let w = p.highest_frequency_rad_per_s();
    assert!((w / reference - 1.0).abs() < 1e-6, "{w} vs {reference}");
    // the coupled arm is stiffer than the clamped beam's highest mode
    assert!(w >= m.omega_rad_per_s[3]);
    // the step at the default 1 ms would be unstable (ω·h > 2√2): the bound follows ω, at
    // the accurate step of the Gauss–Legendre stages that a beam this stiff runs on
    assert!(w * 1e-3 > 2.83, "ω_max = {w}");
    assert_eq!(p.scheme(), flexhil_plant::Scheme::Gauss2);
    let h = flexhil_plant::plant::gauss2_accurate_step_s(w);
    assert!((p.substep_bound_s() - h).abs() < 1e-15);
    // a sixth of RK4's phase error per step: a longer step than RK4's for the same drift
    assert!(h > 1.5 * flexhil_plant::plant::accurate_step_s(w));
}

#[test]
fn a_stiff_beam_stays_bounded_without_a_numerical_fault() {
    // the case: modes = 4, EI = 5 N·m², free motion, the default 1 ms step
    let mut s = spec(4, ContactModel::None, ForceModel::Physical);
    s.arm.beam.ei_n_m2 = 5.0;
    s.max_step_s = 1e-3;
    let m = BeamModes::new(&s.arm.beam, 4).unwrap();
    let mut p = Plant::<6>::new(&s, &m);
    let e0 = p.truth().energy_j;
    let mut flags = 0;
    for k in 0..2000 {
        let tau = if k < 100 { [0.5, -0.3] } else { [0.0; 2] };
        flags |= p.advance(1e-3, tau);
    }
    let t = p.truth();
    assert_eq!(flags & flexhil_core::signals::status::NUMERICAL_FAULT, 0);
    assert!(
        t.tip_deflection_m.abs() < 0.05,
        "|w_E| = {}",
        t.tip_deflection_m
    );
    assert!(
        t.energy_j.is_finite() && t.energy_j < e0 + 10.0,
        "{}",
        t.energy_j
    );
}

/// The end-of-step sines and cosines are carried from step to step (re-anchored on libm every
/// `REANCHOR` steps): the tip position they give stays at rounding level of libm's over a long
/// free motion, with substeps (`max_step_s` 0.125 ms) and without.
#[test]
fn carried_trigonometry_stays_at_rounding_level() {
    for dt_s in [1e-3, 1.25e-4] {
        let (mut p, _, s) = plant4(ContactModel::None, ForceModel::Physical);
        free_state(&mut p);
        let (l1, l2) = (s.arm.l1_m, s.arm.beam.l2_m);
        let mut worst: f64 = 0.0;
        for _ in 0..(20.0 / dt_s) as usize {
            p.advance(dt_s, [0.0, 0.0]);
            let t = p.truth();
            let (s1, c1) = t.theta_rad[0].sin_cos();
            let (sp, cp) = (t.theta_rad[0] + t.theta_rad[1]).sin_cos();
            let w = t.tip_deflection_m;
            let tip = [l1 * c1 + l2 * cp - w * sp, l1 * s1 + l2 * sp + w * cp];
            worst = worst.max(
                (tip[0] - t.tip_xy_m[0])
                    .abs()
                    .max((tip[1] - t.tip_xy_m[1]).abs()),
            );
        }
        assert!(worst < 1e-14, "dt {dt_s}: tip {worst:e} m from libm's");
        assert!(worst > 0.0, "dt {dt_s}: the carried values were never used");
    }
}

/// The worst `|E − E0|/E0` of `T + V` over `ticks` unforced 1 ms ticks from `(z, zd)`.
fn unforced_energy_drift<const N: usize>(
    p: &mut Plant<N>,
    z: &[f64],
    zd: &[f64],
    ticks: usize,
) -> f64 {
    p.set_state(0.0, z, zd);
    let e0 = p.truth().energy_j;
    let mut worst: f64 = 0.0;
    for _ in 0..ticks {
        p.advance(1e-3, [0.0; 2]);
        worst = worst.max(((p.truth().energy_j - e0) / e0).abs());
    }
    worst
}

#[test]
fn a_stiff_beam_keeps_its_energy_in_free_motion() {
    // 4 modes, EI = 5 N·m² (ω_max = 3.9e3 rad/s), free arm, no torque, the default 1 ms
    // tick: RK4 at its accurate substep lost 2.5e-4 of T + V a half second here (numerical
    // damping of the fast modes); the Gauss–Legendre stages keep it
    let mut s = spec(4, ContactModel::None, ForceModel::Physical);
    s.arm.beam.ei_n_m2 = 5.0;
    s.max_step_s = 1e-3;
    let m = BeamModes::new(&s.arm.beam, 4).unwrap();
    let mut p = Plant::<6>::new(&s, &m);
    assert_eq!(p.scheme(), flexhil_plant::Scheme::Gauss2);
    let z = [0.4, 1.0, 0.0005, -0.0001, 0.00002, -0.000005];
    let zd = [0.3, -0.5, 0.0, 0.0, 0.0, 0.0];
    let drift = unforced_energy_drift(&mut p, &z, &zd, 1500);
    eprintln!("stiff beam, 1.5 s unforced: relative energy drift {drift:.2e}");
    assert!(drift <= 1e-6, "{drift:e}");
    // most of the energy in the fastest modes, moving
    let z = [0.4, 1.0, 0.0, 0.0, 0.0001, -0.00005];
    let zd = [0.0, 0.0, 0.0, 0.0, 0.05, -0.1];
    let drift = unforced_energy_drift(&mut p, &z, &zd, 1500);
    eprintln!("stiff beam, fast modes excited, 1.5 s unforced: drift {drift:.2e}");
    assert!(drift <= 1e-6, "{drift:e}");
}

/// The default arm keeps RK4, one substep a tick (its speed and its committed figures); its
/// unforced drift is RK4's damping of mode 2 (`ω·h` = 0.27: `(ω·h)⁶/72` of that mode's energy
/// a step), which `docs/plant-model.md` quotes. Under Gauss–Legendre the same runs keep their
/// energy to ~1e-8.
#[test]
fn the_default_arm_keeps_rk4_and_gauss_legendre_would_keep_its_energy_too() {
    let mut s = spec(2, ContactModel::None, ForceModel::Physical);
    s.max_step_s = 1e-3;
    let m = BeamModes::new(&s.arm.beam, 2).unwrap();
    let mut p = Plant::<4>::new(&s, &m);
    assert_eq!(p.scheme(), flexhil_plant::Scheme::Rk4);
    assert_eq!(p.substep_bound_s(), 1e-3);
    let states: [([f64; 4], [f64; 4]); 2] = [
        ([0.4, 1.0, 0.0005, -0.0001], [0.3, -0.5, 0.0, 0.0]),
        ([0.4, 1.0, 0.0, -0.0002], [0.0, 0.0, 0.0, 0.05]),
    ];
    let rk4 = states.map(|(z, zd)| unforced_energy_drift(&mut p, &z, &zd, 1500));
    p.set_scheme(flexhil_plant::Scheme::Gauss2);
    assert_eq!(p.substep_bound_s(), 1e-3);
    let gauss = states.map(|(z, zd)| unforced_energy_drift(&mut p, &z, &zd, 1500));
    eprintln!("default arm, 1.5 s unforced: RK4 {rk4:?}, Gauss–Legendre {gauss:?}");
    // RK4's loss is the numerical damping, the larger the more of the energy in mode 2
    assert!(rk4[0] > 1e-5 && rk4[1] > rk4[0], "{rk4:?}");
    for g in gauss {
        assert!(g <= 1e-6, "{gauss:?}");
    }
}

/// A measured state off the rigid surface is put back on it by the smallest change of the
/// joints' coordinates: the same whatever the masses (the mass-weighted projection moved the
/// noise by a share that depends on them, a bias of a mass fitted through it).
#[test]
fn anchoring_on_a_rigid_surface_is_the_same_for_any_mass() {
    let anchored = |m2_kg: f64| {
        let mut s = spec(2, ContactModel::Rigid, ForceModel::Paper);
        s.arm.beam.m2_kg = m2_kg;
        let m = BeamModes::new(&s.arm.beam, 2).unwrap();
        let mut p = Plant::<4>::new(&s, &m);
        p.place_on_surface(0.4, 0.3, 0.0).unwrap();
        let (z, zd) = (p.z().to_vec(), p.zd().to_vec());
        // a 16-bit encoder's quantum and 1e-3 rad/s off, on both joints
        p.anchor(
            [z[0] + 9.6e-5, z[1] - 4e-5],
            [zd[0] + 1e-3, zd[1] - 1e-3],
            None,
        );
        p.advance(1e-9, [0.0; 2]);
        let t = p.truth();
        assert!(t.constraint_m.abs() < 1e-12, "Ω = {:e}", t.constraint_m);
        (p.z().to_vec(), p.zd().to_vec())
    };
    let (a, b) = (anchored(0.2), anchored(0.28));
    for k in 0..2 {
        assert!((a.0[k] - b.0[k]).abs() < 1e-12, "θ{k}: {a:?} {b:?}");
        assert!((a.1[k] - b.1[k]).abs() < 1e-9, "θ̇{k}: {a:?} {b:?}");
    }
}
