//! Assumed modes of link 2: a clamped Euler–Bernoulli beam carrying the tip mass `M2`.
//!
//! Characteristic equation, shapes and normalisation follow `plant-model.md`, "Mode shapes".
//! Every modal integral the dynamics needs is computed here, once, by composite Gauss–Legendre
//! quadrature; nothing in this module runs on the real-time path.

use gauss_quad::GaussLegendre;
use std::num::NonZeroUsize;

use crate::{BeamParams, PlantError};

/// Most modes the plant supports (the configuration allows 1–4).
pub const MAX_MODES: usize = 4;

/// Left-hand side of the characteristic equation divided by `cosh x` (bounded for large `x`):
/// `sech x + cos x + μ·x·(cos x·tanh x − sin x)`, zero at the modal roots `x = β·L2`.
pub fn characteristic(x: f64, mu: f64) -> f64 {
    1.0 / x.cosh() + x.cos() + mu * x * (x.cos() * x.tanh() - x.sin())
}

/// The first `n` positive roots `x = β·L2` of the characteristic equation for mass ratio
/// `μ = M2/(ρ·L2)`, by a sign scan and bisection to machine precision.
pub fn modal_roots(mu: f64, n: usize) -> Vec<f64> {
    let mut roots = Vec::with_capacity(n);
    let step = 1e-2;
    let mut x0 = 1e-6;
    let mut f0 = characteristic(x0, mu);
    while roots.len() < n {
        let x1 = x0 + step;
        let f1 = characteristic(x1, mu);
        if f0 == 0.0 || f0.signum() != f1.signum() {
            let (mut lo, mut hi, mut flo) = (x0, x1, f0);
            for _ in 0..200 {
                let mid = 0.5 * (lo + hi);
                if mid <= lo || mid >= hi {
                    break;
                }
                let fm = characteristic(mid, mu);
                if fm.signum() == flo.signum() {
                    lo = mid;
                    flo = fm;
                } else {
                    hi = mid;
                }
            }
            roots.push(0.5 * (lo + hi));
        }
        x0 = x1;
        f0 = f1;
    }
    roots
}

/// One clamped–tip-mass beam mode, scaled so that `ψ(L2) = 1`.
///
/// The textbook form `cosh βr − cos βr − σ(sinh βr − sin βr)` cancels catastrophically for
/// large `βr`; with `1 − σ` computed as `(sin x − cos x − e^{−x})/(sinh x + sin x)` it becomes
/// `½(1−σ)e^{y} + ½(1+σ)e^{−y} − cos y + σ sin y` (`y = βr`), which has no cancellation.
#[derive(Debug, Clone, Copy)]
pub struct ModeShape {
    /// `β`, 1/m.
    pub beta_per_m: f64,
    /// `x = β·L2`, the root of the characteristic equation.
    pub beta_l: f64,
    sigma: f64,
    one_minus_sigma: f64,
    scale: f64,
}

impl ModeShape {
    /// The mode of root `x = β·L2` for a beam of length `l2_m`.
    pub fn new(beta_l: f64, l2_m: f64) -> Self {
        let x = beta_l;
        let den = x.sinh() + x.sin();
        let sigma = (x.cosh() + x.cos()) / den;
        let one_minus_sigma = (x.sin() - x.cos() - (-x).exp()) / den;
        let mut m = ModeShape {
            beta_per_m: x / l2_m,
            beta_l: x,
            sigma,
            one_minus_sigma,
            scale: 1.0,
        };
        m.scale = 1.0 / m.raw(x)[0];
        m
    }

    /// Unscaled shape and its first three derivatives with respect to `y = βr`.
    fn raw(&self, y: f64) -> [f64; 4] {
        let (s, oms) = (self.sigma, self.one_minus_sigma);
        let ep = 0.5 * oms * y.exp();
        let em = 0.5 * (1.0 + s) * (-y).exp();
        let (sy, cy) = y.sin_cos();
        [
            ep + em - cy + s * sy,
            ep - em + sy + s * cy,
            ep + em + cy - s * sy,
            ep - em - sy - s * cy,
        ]
    }

    /// `[ψ(r), ψ'(r), ψ''(r), ψ'''(r)]` at arclength `r_m`, derivatives with respect to `r`.
    pub fn eval(&self, r_m: f64) -> [f64; 4] {
        let d = self.raw(self.beta_per_m * r_m);
        let b = self.beta_per_m;
        [
            self.scale * d[0],
            self.scale * b * d[1],
            self.scale * b * b * d[2],
            self.scale * b * b * b * d[3],
        ]
    }
}

/// The modes of link 2 and every integral of them the equations of motion use. "dm" below
/// is the beam's `ρ·dr` plus the tip mass `M2` at `r = L2`.
#[derive(Debug, Clone)]
pub struct BeamModes {
    /// The mode shapes, lowest first.
    pub shapes: Vec<ModeShape>,
    /// Natural frequencies of the clamped beam with tip mass, rad/s: `ω = β²·sqrt(EI/ρ)`.
    pub omega_rad_per_s: Vec<f64>,
    /// `∫ψ_i dm`, kg·m/m (tip-normalised shapes are dimensionless).
    pub first_moment_kg: Vec<f64>,
    /// `∫r·ψ_i dm`, kg·m.
    pub arm_moment_kg_m: Vec<f64>,
    /// Modal mass matrix `∫ψ_i·ψ_j dm`, kg (diagonal up to quadrature error).
    pub mass_kg: Vec<Vec<f64>>,
    /// Modal stiffness matrix `EI·∫ψ_i''·ψ_j'' dr`, N/m.
    pub stiffness_n_per_m: Vec<Vec<f64>>,
}

/// Composite Gauss–Legendre: `panels` equal panels of `order` points on `[0, l]`.
pub(crate) fn integrate(l: f64, mut f: impl FnMut(f64) -> f64) -> f64 {
    const PANELS: usize = 32;
    let rule = GaussLegendre::new(NonZeroUsize::new(12).expect("nonzero"));
    let h = l / PANELS as f64;
    (0..PANELS)
        .map(|p| rule.integrate(p as f64 * h, (p + 1) as f64 * h, &mut f))
        .sum()
}

impl BeamModes {
    /// Roots, shapes and modal integrals of the first `n` modes (1 to [`MAX_MODES`]).
    pub fn new(beam: &BeamParams, n: usize) -> Result<Self, PlantError> {
        if !(1..=MAX_MODES).contains(&n) {
            return Err(PlantError::Modes(n));
        }
        let (l, rho, m2) = (beam.l2_m, beam.rho_kg_per_m, beam.m2_kg);
        let mu = m2 / (rho * l);
        let roots = modal_roots(mu, n);
        let shapes: Vec<ModeShape> = roots.iter().map(|&x| ModeShape::new(x, l)).collect();
        let omega = shapes
            .iter()
            .map(|s| s.beta_per_m * s.beta_per_m * (beam.ei_n_m2 / rho).sqrt())
            .collect();
        let tip = |s: &ModeShape| s.eval(l)[0];
        let first = shapes
            .iter()
            .map(|s| rho * integrate(l, |r| s.eval(r)[0]) + m2 * tip(s))
            .collect();
        let arm = shapes
            .iter()
            .map(|s| rho * integrate(l, |r| r * s.eval(r)[0]) + m2 * l * tip(s))
            .collect();
        let mass = shapes
            .iter()
            .map(|si| {
                shapes
                    .iter()
                    .map(|sj| {
                        rho * integrate(l, |r| si.eval(r)[0] * sj.eval(r)[0])
                            + m2 * tip(si) * tip(sj)
                    })
                    .collect()
            })
            .collect();
        let stiffness = shapes
            .iter()
            .map(|si| {
                shapes
                    .iter()
                    .map(|sj| beam.ei_n_m2 * integrate(l, |r| si.eval(r)[2] * sj.eval(r)[2]))
                    .collect()
            })
            .collect();
        Ok(BeamModes {
            shapes,
            omega_rad_per_s: omega,
            first_moment_kg: first,
            arm_moment_kg_m: arm,
            mass_kg: mass,
            stiffness_n_per_m: stiffness,
        })
    }

    /// Number of modes.
    pub fn len(&self) -> usize {
        self.shapes.len()
    }

    /// Always false: a beam has at least one mode.
    pub fn is_empty(&self) -> bool {
        self.shapes.is_empty()
    }

    /// Transverse deflection `w(r) = Σ ψ_i(r)·q_i`, m.
    pub fn deflection_m(&self, r_m: f64, q_m: &[f64]) -> f64 {
        self.shapes
            .iter()
            .zip(q_m)
            .map(|(s, q)| s.eval(r_m)[0] * q)
            .sum()
    }
}
