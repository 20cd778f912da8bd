//! Mass matrix `M(z)` and velocity terms `h(z, ż)` of the arm, from the kinetic energy of
//! `plant-model.md` with no term dropped. Derivation: `docs/dynamics.md`.
//!
//! `z = [θ1, θ2, q1 … qn]` with `N = n + 2`. The beam and the tip mass enter only through the
//! moments of the mass measure `dm = ρ·dr + M2·δ(r − L2)`: `m_tot`, `S0 = ∫r dm`,
//! `I0 = ∫r² dm`, `a_i = ∫ψ_i dm`, `b_i = ∫r·ψ_i dm`, `m_ij = ∫ψ_i·ψ_j dm`.

use nalgebra::{SMatrix, SVector};

use crate::{modes::BeamModes, ArmParams, Trig};

/// Inertial constants of the arm with `N − 2` modes; `M(z)` and `h(z, ż)` evaluated without
/// allocation.
#[derive(Debug, Clone)]
pub struct Inertia<const N: usize> {
    l1_m: f64,
    /// Constant part of `M11`: `J1 + Mh·L1² + Jh + L1²·m_tot + I0`.
    m11_0: f64,
    /// Constant part of `M12` and `M22`: `Jh + I0`.
    m22_0: f64,
    /// `S0 = ∫r dm`, kg·m.
    s0: f64,
    /// `a_i` at index `2 + i`, zero at the joints.
    a: SVector<f64, N>,
    /// `b_i` at index `2 + i`, zero at the joints.
    b: SVector<f64, N>,
    /// Modal masses `m_ii` (zero at the joints); `m_ij = 0` for `i ≠ j` by orthogonality.
    mqq: SVector<f64, N>,
}

impl<const N: usize> Inertia<N> {
    /// Constants for the arm `p` with link-2 modes `modes` (`modes.len() == N − 2`).
    pub fn new(p: &ArmParams, modes: &BeamModes) -> Self {
        assert_eq!(modes.len() + 2, N, "mode count must match N - 2");
        let (l2, rho, m2) = (p.beam.l2_m, p.beam.rho_kg_per_m, p.beam.m2_kg);
        let m_tot = rho * l2 + m2;
        let s0 = rho * l2 * l2 / 2.0 + m2 * l2;
        let i0 = rho * l2.powi(3) / 3.0 + m2 * l2 * l2;
        let mut a = SVector::<f64, N>::zeros();
        let mut b = SVector::<f64, N>::zeros();
        let mut mqq = SVector::<f64, N>::zeros();
        for i in 0..N - 2 {
            a[2 + i] = modes.first_moment_kg[i];
            b[2 + i] = modes.arm_moment_kg_m[i];
            mqq[2 + i] = modes.mass_kg[i][i];
        }
        Inertia {
            l1_m: p.l1_m,
            m11_0: p.j1_kg_m2
                + p.mh_kg * p.l1_m * p.l1_m
                + p.jh_kg_m2
                + p.l1_m * p.l1_m * m_tot
                + i0,
            m22_0: p.jh_kg_m2 + i0,
            s0,
            a,
            b,
            mqq,
        }
    }

    /// The mass matrix `M(z)`, symmetric positive definite; depends on `θ2` and `q` only.
    #[inline]
    pub fn mass_matrix(&self, z: &SVector<f64, N>) -> SMatrix<f64, N, N> {
        self.mass_matrix_trig(z, &Trig::of(z.as_slice()))
    }

    /// [`Self::mass_matrix`] with the state's sines and cosines already known.
    #[inline]
    pub fn mass_matrix_trig(&self, z: &SVector<f64, N>, t: &Trig) -> SMatrix<f64, N, N> {
        let (s2, c2) = (t.s2, t.c2);
        let l1 = self.l1_m;
        let w1 = self.a.dot(z); // ∫w dm
        let mq = self.mqq.component_mul(z);
        let w2 = z.dot(&mq); // ∫w² dm
        let mut m = SMatrix::<f64, N, N>::from_diagonal(&self.mqq);
        m[(0, 0)] = self.m11_0 + 2.0 * l1 * c2 * self.s0 - 2.0 * l1 * s2 * w1 + w2;
        m[(0, 1)] = self.m22_0 + l1 * c2 * self.s0 - l1 * s2 * w1 + w2;
        m[(1, 0)] = m[(0, 1)];
        m[(1, 1)] = self.m22_0 + w2;
        for k in 2..N {
            m[(0, k)] = l1 * c2 * self.a[k] + self.b[k];
            m[(k, 0)] = m[(0, k)];
            m[(1, k)] = self.b[k];
            m[(k, 1)] = self.b[k];
        }
        m
    }

    /// `M(z)` factored for solves, exploiting its structure: the modal block is constant and
    /// diagonal, so `M·x = r` reduces to the 2×2 Schur complement of the joints (the paper's
    /// `M̄ = M11 − M12·M22⁻¹·M21`, eq. (10)). `None` if `M̄` is not positive definite.
    #[inline]
    pub fn factor(&self, z: &SVector<f64, N>, t: &Trig) -> Option<MassFactor<N>> {
        let (s2, c2) = (t.s2, t.c2);
        let l1 = self.l1_m;
        let w1 = self.a.dot(z);
        let w2 = z.dot(&self.mqq.component_mul(z));
        let m00 = self.m11_0 + 2.0 * l1 * c2 * self.s0 - 2.0 * l1 * s2 * w1 + w2;
        let m01 = self.m22_0 + l1 * c2 * self.s0 - l1 * s2 * w1 + w2;
        let m11 = self.m22_0 + w2;
        let mut f = MassFactor {
            m0q: SVector::zeros(),
            m1q: self.b,
            inv_mqq: SVector::zeros(),
            s_inv: [0.0; 3],
        };
        let (mut s00, mut s01, mut s11) = (m00, m01, m11);
        for k in 2..N {
            f.m0q[k] = l1 * c2 * self.a[k] + self.b[k];
            let inv = 1.0 / self.mqq[k];
            f.inv_mqq[k] = inv;
            s00 -= f.m0q[k] * f.m0q[k] * inv;
            s01 -= f.m0q[k] * f.m1q[k] * inv;
            s11 -= f.m1q[k] * f.m1q[k] * inv;
        }
        let det = s00 * s11 - s01 * s01;
        if !(s00 > 0.0 && det > 0.0 && det.is_finite()) {
            return None;
        }
        f.s_inv = [s11 / det, -s01 / det, s00 / det];
        Some(f)
    }

    /// Coriolis and centrifugal terms `h = Ṁ·ż − ½·∂(żᵀMż)/∂z`, so that the equations of
    /// motion read `M·z̈ + h + K·z + D·ż = Q`.
    #[inline]
    pub fn velocity_terms(&self, z: &SVector<f64, N>, zd: &SVector<f64, N>) -> SVector<f64, N> {
        self.velocity_terms_trig(z, zd, &Trig::of(z.as_slice()))
    }

    /// [`Self::velocity_terms`] with the state's sines and cosines already known.
    #[inline]
    pub fn velocity_terms_trig(
        &self,
        z: &SVector<f64, N>,
        zd: &SVector<f64, N>,
        t: &Trig,
    ) -> SVector<f64, N> {
        let (s2, c2) = (t.s2, t.c2);
        let l1 = self.l1_m;
        let (t1d, t2d) = (zd[0], zd[1]);
        let phid = t1d + t2d;
        let w1 = self.a.dot(z);
        let w1d = self.a.dot(zd);
        let mq = self.mqq.component_mul(z);
        let w2d = 2.0 * mq.dot(zd);
        let g = s2 * self.s0 + c2 * w1; // −∂(M12)/∂θ2 / L1
        let m00d = -2.0 * l1 * g * t2d - 2.0 * l1 * s2 * w1d + w2d;
        let m01d = -l1 * g * t2d - l1 * s2 * w1d + w2d;
        let m11d = w2d;
        let mut h = SVector::<f64, N>::zeros();
        // Ṁ·ż
        let mut m0qd_qd = 0.0;
        for k in 2..N {
            let m0kd = -l1 * s2 * t2d * self.a[k];
            m0qd_qd += m0kd * zd[k];
            h[k] = m0kd * t1d;
        }
        h[0] = m00d * t1d + m01d * t2d + m0qd_qd;
        h[1] = m01d * t1d + m11d * t2d;
        // − ½ ∂(żᵀMż)/∂z (θ1 is cyclic)
        h[1] -= -l1 * g * t1d * phid - l1 * s2 * t1d * w1d;
        for k in 2..N {
            h[k] -= -l1 * s2 * self.a[k] * t1d * phid + mq[k] * phid * phid;
        }
        h
    }

    /// Kinetic energy `½·żᵀ·M(z)·ż`, J.
    #[inline]
    pub fn kinetic_energy_trig_j(
        &self,
        z: &SVector<f64, N>,
        zd: &SVector<f64, N>,
        t: &Trig,
    ) -> f64 {
        0.5 * zd.dot(&(self.mass_matrix_trig(z, t) * zd))
    }

    /// Kinetic energy `½·żᵀ·M(z)·ż`, J.
    pub fn kinetic_energy_j(&self, z: &SVector<f64, N>, zd: &SVector<f64, N>) -> f64 {
        0.5 * zd.dot(&(self.mass_matrix(z) * zd))
    }
}

/// `M(z)` ready for solves: the joint rows of the modal coupling, the inverse modal masses and
/// the inverse of the joints' Schur complement `M̄`.
#[derive(Debug, Clone, Copy)]
pub struct MassFactor<const N: usize> {
    /// `M_{0k}` for the modes `k ≥ 2` (zero at the joints).
    m0q: SVector<f64, N>,
    /// `M_{1k} = b_k` for the modes (zero at the joints).
    m1q: SVector<f64, N>,
    /// `1/m_kk` for the modes (zero at the joints).
    inv_mqq: SVector<f64, N>,
    /// `M̄⁻¹` as `[s00, s01, s11]`.
    s_inv: [f64; 3],
}

impl<const N: usize> MassFactor<N> {
    /// `x = M⁻¹·r` by block elimination of the diagonal modal block.
    #[inline]
    pub fn solve(&self, r: &SVector<f64, N>) -> SVector<f64, N> {
        // r_θ − M_θq·M_qq⁻¹·r_q
        let mut r0 = r[0];
        let mut r1 = r[1];
        for k in 2..N {
            let y = r[k] * self.inv_mqq[k];
            r0 -= self.m0q[k] * y;
            r1 -= self.m1q[k] * y;
        }
        let [a, b, c] = self.s_inv;
        let x0 = a * r0 + b * r1;
        let x1 = b * r0 + c * r1;
        let mut x = SVector::<f64, N>::zeros();
        x[0] = x0;
        x[1] = x1;
        for k in 2..N {
            x[k] = (r[k] - self.m0q[k] * x0 - self.m1q[k] * x1) * self.inv_mqq[k];
        }
        x
    }
}
