//! The surface `Ω = a·X + b·Y − c = 0`, which point of the arm it holds, and the contact force.
//!
//! Conventions of `plant-model.md`, "Contact with the surface": `(a, b)` is a unit normal, the
//! base is on `Ω < 0`, the surface pushes the tip with `F = −f_n·(a, b)`, `f_n > 0` pressing.
//! The generalised contact force is `−f_n·∇_zΩ` for both force models; they differ only in which
//! point `Ω` is evaluated at.

use nalgebra::SVector;

use crate::Trig;

pub use flexhil_core::kinematics::{Surface, TaskGeometry};

/// Which point the surface holds and where its force acts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ForceModel {
    /// The deflected tip `p_E` on the surface; the force acts through the tip Jacobian on every
    /// coordinate, so pressing also bends link 2.
    Physical,
    /// The undeformed tip `p_E0 = p2 + L2·e_a` on the surface, the force on the joints only
    /// (the paper's eqs. (6) and (11)).
    Paper,
}

/// How the surface reacts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ContactModel {
    /// Free motion.
    None,
    /// Bilateral ideal constraint, Lagrange multiplier at acceleration level plus projection.
    Rigid,
    /// Unilateral spring–damper wall: `f_n = max(0, k·Ω + d·Ω̇)` while `Ω > 0`.
    Compliant {
        /// Wall stiffness, N/m.
        stiffness_n_per_m: f64,
        /// Wall damping, N·s/m.
        damping_n_s_per_m: f64,
    },
}

/// Planar kinematics of the held point: `Ω`, its gradient and its velocity-product term.
#[derive(Debug, Clone, Copy)]
pub struct ContactGeometry {
    /// Link-1 length, m.
    pub l1_m: f64,
    /// Link-2 length, m.
    pub l2_m: f64,
    /// The surface.
    pub surface: Surface,
    /// Which point is held.
    pub force_model: ForceModel,
}

/// `Ω`, `∇_zΩ` and `J̇·ż` at one state.
#[derive(Debug, Clone, Copy)]
pub struct ConstraintEval<const N: usize> {
    /// Signed distance of the held point beyond the surface, m (`> 0`: penetrating).
    pub omega_m: f64,
    /// `∂Ω/∂z`.
    pub grad: SVector<f64, N>,
    /// `d/dt(∇Ω)·ż`: the part of `Ω̈` not proportional to `z̈`, m/s².
    pub grad_dot_zd: f64,
}

impl ContactGeometry {
    /// Evaluate the constraint of the held point at `(z, ż)`.
    #[inline]
    pub fn eval<const N: usize>(
        &self,
        z: &SVector<f64, N>,
        zd: &SVector<f64, N>,
    ) -> ConstraintEval<N> {
        self.eval_trig(z, zd, &Trig::of(z.as_slice()))
    }

    /// [`Self::eval`] with the state's sines and cosines already known.
    #[inline]
    pub fn eval_trig<const N: usize>(
        &self,
        z: &SVector<f64, N>,
        zd: &SVector<f64, N>,
        t: &Trig,
    ) -> ConstraintEval<N> {
        let Surface { a, b, c_m } = self.surface;
        let (l1, l2) = (self.l1_m, self.l2_m);
        let (s1, c1, sp, cp) = (t.s1, t.c1, t.sp, t.cp);
        let (t1d, phid) = (zd[0], zd[0] + zd[1]);
        // n·e1, n·e1⊥, n·e_a, n·e_n
        let n_e1 = a * c1 + b * s1;
        let n_e1p = -a * s1 + b * c1;
        let n_ea = a * cp + b * sp;
        let n_en = -a * sp + b * cp;
        let mut grad = SVector::<f64, N>::zeros();
        let (omega_m, grad_dot_zd) = match self.force_model {
            ForceModel::Paper => {
                grad[0] = l1 * n_e1p + l2 * n_en;
                grad[1] = l2 * n_en;
                let om = l1 * n_e1 + l2 * n_ea - c_m;
                (om, -l1 * t1d * t1d * n_e1 - l2 * phid * phid * n_ea)
            }
            ForceModel::Physical => {
                let w = z.rows(2, N - 2).sum();
                let wd = zd.rows(2, N - 2).sum();
                grad[0] = l1 * n_e1p + l2 * n_en - w * n_ea;
                grad[1] = l2 * n_en - w * n_ea;
                for k in 2..N {
                    grad[k] = n_en; // ψ_i(L2) = 1
                }
                let om = l1 * n_e1 + l2 * n_ea + w * n_en - c_m;
                let acc = -l1 * t1d * t1d * n_e1
                    - (l2 * phid + 2.0 * wd) * phid * n_ea
                    - w * phid * phid * n_en;
                (om, acc)
            }
        };
        ConstraintEval {
            omega_m,
            grad,
            grad_dot_zd,
        }
    }

    /// The task geometry (lengths and surface) this contact acts on.
    pub fn task(&self) -> TaskGeometry {
        TaskGeometry {
            l1_m: self.l1_m,
            l2_m: self.l2_m,
            surface: self.surface,
        }
    }

    /// `Ψ(θ1)` of the undeformed tip; `None` where the surface is out of reach.
    pub fn psi(&self, theta1_rad: f64) -> Option<f64> {
        self.task().psi(theta1_rad, 0.0)
    }

    /// `[b1, b2] = ∂Ω/∂θ` of the undeformed tip.
    pub fn joint_gradient(&self, theta1_rad: f64, theta2_rad: f64) -> [f64; 2] {
        self.task().gradient([theta1_rad, theta2_rad], 0.0)
    }
}
