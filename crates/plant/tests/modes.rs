//! Modal roots, frequencies, orthogonality and the static tip deflection.

use flexhil_plant::modes::{modal_roots, BeamModes};
use flexhil_plant::ArmParams;

#[test]
fn default_roots_and_frequencies_match_the_spec() {
    let p = ArmParams::paper();
    let mu = p.beam.m2_kg / (p.beam.rho_kg_per_m * p.beam.l2_m);
    assert!((mu - 3.096).abs() < 1e-3, "mu = {mu}");
    let m = BeamModes::new(&p.beam, 2).unwrap();
    let x: Vec<f64> = m.shapes.iter().map(|s| s.beta_l).collect();
    assert!((x[0] - 0.974).abs() < 1e-3, "{x:?}");
    assert!((x[1] - 3.964).abs() < 1e-3, "{x:?}");
    let f: Vec<f64> = m
        .omega_rad_per_s
        .iter()
        .map(|w| w / std::f64::consts::TAU)
        .collect();
    assert!((f[0] - 2.54).abs() < 0.01, "{f:?}");
    assert!((f[1] - 42.0).abs() < 0.1, "{f:?}");
}

#[test]
fn no_tip_mass_gives_the_textbook_roots() {
    let x = modal_roots(0.0, 4);
    for (got, want) in x
        .iter()
        .zip([1.875_104_07, 4.694_091_13, 7.854_757_44, 10.995_540_73])
    {
        assert!((got - want).abs() < 1e-7, "{got} vs {want}");
    }
}

#[test]
fn shapes_are_tip_normalised_and_satisfy_the_boundary_conditions() {
    let p = ArmParams::paper();
    let l = p.beam.l2_m;
    let m = BeamModes::new(&p.beam, 4).unwrap();
    for (s, w) in m.shapes.iter().zip(&m.omega_rad_per_s) {
        let root = s.eval(0.0);
        let tip = s.eval(l);
        assert!(root[0].abs() < 1e-12 && root[1].abs() < 1e-10, "{root:?}");
        assert!((tip[0] - 1.0).abs() < 1e-12);
        assert!(
            tip[2].abs() < 1e-9 * s.beta_per_m.powi(2),
            "moment at tip {tip:?}"
        );
        // shear balance with the tip mass: EI·ψ'''(L) = −ω²·M2·ψ(L)
        let lhs = p.beam.ei_n_m2 * tip[3];
        let rhs = -w * w * p.beam.m2_kg * tip[0];
        assert!((lhs - rhs).abs() < 1e-8 * rhs.abs(), "{lhs} vs {rhs}");
    }
}

#[test]
fn modes_are_orthogonal_and_stiffness_is_omega_squared_mass() {
    let p = ArmParams::paper();
    let m = BeamModes::new(&p.beam, 4).unwrap();
    for i in 0..4 {
        let k = m.stiffness_n_per_m[i][i];
        let w2m = m.omega_rad_per_s[i].powi(2) * m.mass_kg[i][i];
        assert!((k - w2m).abs() < 1e-9 * k, "mode {i}: K = {k}, ω²m = {w2m}");
        for j in 0..4 {
            if i != j {
                assert!(m.mass_kg[i][j].abs() < 1e-10 * m.mass_kg[i][i]);
                assert!(m.stiffness_n_per_m[i][j].abs() < 1e-9 * k);
            }
        }
    }
}

fn static_tip_deflection(n: usize, f_n: f64) -> f64 {
    let p = ArmParams::paper();
    let m = BeamModes::new(&p.beam, n).unwrap();
    // K·q = F·ψ(L2) = F for every mode; w_E = Σ q. Solve by Gaussian elimination.
    let mut a = m.stiffness_n_per_m.clone();
    let mut b = vec![f_n; n];
    for c in 0..n {
        for r in c + 1..n {
            let f = a[r][c] / a[c][c];
            for k in c..n {
                a[r][k] -= f * a[c][k];
            }
            b[r] -= f * b[c];
        }
    }
    let mut q = vec![0.0; n];
    for r in (0..n).rev() {
        q[r] = (b[r] - (r + 1..n).map(|k| a[r][k] * q[k]).sum::<f64>()) / a[r][r];
    }
    q.iter().sum()
}

#[test]
fn static_tip_deflection_matches_beam_theory() {
    let p = ArmParams::paper();
    let exact = 2.0 * p.beam.l2_m.powi(3) / (3.0 * p.beam.ei_n_m2);
    for n in 1..=4 {
        let w = static_tip_deflection(n, 2.0);
        let rel = (w - exact) / exact;
        assert!(rel.abs() < 0.01, "{n} modes: {rel}");
        assert!(rel <= 0.0, "assumed modes are stiffer than the beam: {rel}");
    }
    // golden truncation errors of the spec
    let r1 = (static_tip_deflection(1, 2.0) - exact) / exact;
    let r2 = (static_tip_deflection(2, 2.0) - exact) / exact;
    assert!((r1 + 1.5e-4).abs() < 0.3e-4, "1 mode: {r1}");
    assert!((r2 + 5.4e-6).abs() < 1.0e-6, "2 modes: {r2}");
}
