//! Helpers shared by the physics tests.
#![allow(dead_code)]

use flexhil_plant::contact::{ContactModel, ForceModel, Surface};
use flexhil_plant::modes::BeamModes;
use flexhil_plant::sensors::SensorSpec;
use flexhil_plant::{ArmParams, PlantSpec, Truth};
use gauss_quad::GaussLegendre;
use std::num::NonZeroUsize;

pub fn spec(modes: usize, contact: ContactModel, force_model: ForceModel) -> PlantSpec {
    let mut arm = ArmParams::paper();
    arm.modes = modes;
    arm.torque_limit_n_m = [1e6; 2];
    PlantSpec {
        arm,
        surface: Surface::paper(),
        contact,
        force_model,
        max_step_s: 1.25e-4,
        sensors: SensorSpec::default(),
        limits: flexhil_plant::ModelLimits::NONE,
    }
}

/// Independent kinematics: position and velocity of beam point `r` in world coordinates.
pub fn point(p: &ArmParams, m: &BeamModes, z: &[f64], zd: &[f64], r: f64) -> ([f64; 2], [f64; 2]) {
    let (t1, phi) = (z[0], z[0] + z[1]);
    let (t1d, phid) = (zd[0], zd[0] + zd[1]);
    let mut w = 0.0;
    let mut wd = 0.0;
    for (i, s) in m.shapes.iter().enumerate() {
        let psi = s.eval(r)[0];
        w += psi * z[2 + i];
        wd += psi * zd[2 + i];
    }
    let ea = [phi.cos(), phi.sin()];
    let en = [-phi.sin(), phi.cos()];
    let p2 = [p.l1_m * t1.cos(), p.l1_m * t1.sin()];
    let p2d = [-p.l1_m * t1d * t1.sin(), p.l1_m * t1d * t1.cos()];
    let pos = [p2[0] + r * ea[0] + w * en[0], p2[1] + r * ea[1] + w * en[1]];
    // d/dt e_a = φ̇ e_n, d/dt e_n = −φ̇ e_a
    let vel = [
        p2d[0] + r * phid * en[0] + wd * en[0] - w * phid * ea[0],
        p2d[1] + r * phid * en[1] + wd * en[1] - w * phid * ea[1],
    ];
    (pos, vel)
}

pub fn quad(l: f64, f: impl Fn(f64) -> f64) -> f64 {
    let rule = GaussLegendre::new(NonZeroUsize::new(20).unwrap());
    (0..40)
        .map(|k| rule.integrate(k as f64 * l / 40.0, (k + 1) as f64 * l / 40.0, &f))
        .sum()
}

/// The spec's kinetic energy integral, evaluated body by body.
pub fn kinetic_energy_direct(p: &ArmParams, m: &BeamModes, z: &[f64], zd: &[f64]) -> f64 {
    let l2 = p.beam.l2_m;
    let v2 = |v: [f64; 2]| v[0] * v[0] + v[1] * v[1];
    let (_, p2d) = point(p, m, z, zd, 0.0);
    let phid = zd[0] + zd[1];
    let beam = quad(l2, |r| p.beam.rho_kg_per_m * v2(point(p, m, z, zd, r).1));
    let tip = p.beam.m2_kg * v2(point(p, m, z, zd, l2).1);
    0.5 * (p.j1_kg_m2 * zd[0] * zd[0] + p.mh_kg * v2(p2d) + p.jh_kg_m2 * phid * phid + beam + tip)
}

/// Angular momentum about joint 1, evaluated body by body.
pub fn angular_momentum_direct(p: &ArmParams, m: &BeamModes, z: &[f64], zd: &[f64]) -> f64 {
    let l2 = p.beam.l2_m;
    let cross = |(a, b): ([f64; 2], [f64; 2])| a[0] * b[1] - a[1] * b[0];
    let phid = zd[0] + zd[1];
    let beam = quad(l2, |r| p.beam.rho_kg_per_m * cross(point(p, m, z, zd, r)));
    p.j1_kg_m2 * zd[0]
        + p.mh_kg * cross(point(p, m, z, zd, 0.0))
        + p.jh_kg_m2 * phid
        + beam
        + p.beam.m2_kg * cross(point(p, m, z, zd, l2))
}

pub fn zvec(t: &Truth) -> (Vec<f64>, Vec<f64>) {
    let n = t.n_modes;
    let z = t.theta_rad.iter().chain(&t.q_m[..n]).copied().collect();
    let zd = t
        .dtheta_rad_per_s
        .iter()
        .chain(&t.dq_m_per_s[..n])
        .copied()
        .collect();
    (z, zd)
}
