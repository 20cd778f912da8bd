//! The task's planar geometry, as a real rig's configuration would describe it: the arm's link
//! lengths and the surface line. Both the plant (to emulate contact) and the controller (for
//! the paper's reduced-order quantities, eqs. (11)–(17) and (46)–(51)) use it; neither learns
//! anything about the other through it.
#![deny(missing_docs)]

pub mod near;

use std::f64::consts::PI;

/// A straight surface `a·X + b·Y = c` with `(a, b)` a unit normal pointing away from the base.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Surface {
    /// x component of the unit normal.
    pub a: f64,
    /// y component of the unit normal.
    pub b: f64,
    /// Distance of the line from the origin along the normal, m.
    pub c_m: f64,
}

impl Surface {
    /// The line `a·X + b·Y = c`, rescaled so that `(a, b)` is a unit vector. `None` when
    /// `(a, b)` is zero or not finite.
    pub fn new(a: f64, b: f64, c: f64) -> Option<Self> {
        let n = a.hypot(b);
        (n > 0.0 && n.is_finite() && c.is_finite()).then(|| Surface {
            a: a / n,
            b: b / n,
            c_m: c / n,
        })
    }

    /// The paper's `X + Y = 1`.
    pub fn paper() -> Self {
        Surface::new(1.0, 1.0, 1.0).expect("valid")
    }
}

/// The constraint's local quantities at one pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Local {
    /// `∂Ω/∂θ1`, m.
    pub b1: f64,
    /// `∂Ω/∂θ2`, m.
    pub b2: f64,
    /// `n·e_a`.
    pub n_ea: f64,
    /// `n·e_n`.
    pub n_en: f64,
}

/// Link lengths and the surface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TaskGeometry {
    /// Link-1 length `L1`, m.
    pub l1_m: f64,
    /// Link-2 length `L2`, m.
    pub l2_m: f64,
    /// The surface.
    pub surface: Surface,
}

impl TaskGeometry {
    /// `Ψ(θ1, w_E)`: the `θ2` that puts the tip, deflected by `w_m` along `e_n`, on the surface
    /// (`w_m = 0`: the undeformed tip, the spec's `Ψ`). Branch of the paper's closed form (elbow
    /// away from the surface); `None` where the surface is out of reach.
    ///
    /// With `α = atan2(a, b)`: `n·e_a = sin(φ + α)`, `n·e_n = cos(φ + α)`, so
    /// `L2·n·e_a + w·n·e_n = R·sin(φ + α + γ)` with `R = √(L2² + w²)`, `γ = atan2(w, L2)`.
    pub fn psi(&self, theta1_rad: f64, w_m: f64) -> Option<f64> {
        self.psi_with(theta1_rad, w_m, self.alpha_rad())
    }

    /// `α = atan2(a, b)`: the angle with `n·e_a = sin(φ + α)`, constant for a surface.
    pub fn alpha_rad(&self) -> f64 {
        self.surface.a.atan2(self.surface.b)
    }

    /// [`Self::psi`] with `α` ([`Self::alpha_rad`]) computed once by the caller.
    #[inline]
    pub fn psi_with(&self, theta1_rad: f64, w_m: f64, alpha_rad: f64) -> Option<f64> {
        self.psi_from(theta1_rad, theta1_rad.sin_cos(), w_m, alpha_rad, f64::asin)
    }

    /// [`Self::psi_with`] from `(sin θ1, cos θ1)` given and the arcsine `asin` to use (a
    /// tracker of [`near`] on the real-time path).
    #[inline]
    pub fn psi_from(
        &self,
        theta1_rad: f64,
        (s1, c1): (f64, f64),
        w_m: f64,
        alpha_rad: f64,
        asin: impl FnOnce(f64) -> f64,
    ) -> Option<f64> {
        let Surface { a, b, c_m } = self.surface;
        let (r, gamma) = if w_m == 0.0 {
            (self.l2_m, 0.0)
        } else {
            (self.l2_m.hypot(w_m), w_m.atan2(self.l2_m))
        };
        let s = (c_m - self.l1_m * (a * c1 + b * s1)) / r;
        (s.abs() <= 1.0).then(|| PI - asin(s) - gamma - alpha_rad - theta1_rad)
    }

    /// `[b1, b2] = ∂Ω/∂θ` of the tip deflected by `w_m` (the paper's `b1`, `b2`, eq. (17);
    /// `w_m = 0` for the undeformed tip).
    pub fn gradient(&self, theta_rad: [f64; 2], w_m: f64) -> [f64; 2] {
        let l = self.local(theta_rad, w_m);
        [l.b1, l.b2]
    }

    /// `b1`, `b2` and `n·e_a`, `n·e_n` at one pose, from two `sin_cos` calls.
    #[inline]
    pub fn local(&self, theta_rad: [f64; 2], w_m: f64) -> Local {
        self.local_from(
            theta_rad[0].sin_cos(),
            (theta_rad[0] + theta_rad[1]).sin_cos(),
            w_m,
        )
    }

    /// [`Self::local`] from `(sin θ1, cos θ1)` and `(sin φ, cos φ)`, `φ = θ1 + θ2`, given.
    #[inline]
    pub fn local_from(&self, (s1, c1): (f64, f64), (sp, cp): (f64, f64), w_m: f64) -> Local {
        let Surface { a, b, .. } = self.surface;
        let (n_ea, n_en) = self.normal_from((sp, cp));
        let g2 = self.l2_m * n_en - w_m * n_ea;
        Local {
            b1: self.l1_m * (-a * s1 + b * c1) + g2,
            b2: g2,
            n_ea,
            n_en,
        }
    }

    /// `ξ = dΨ/dθ1 = −b1/b2` (the paper's eq. (15)).
    pub fn xi(&self, theta_rad: [f64; 2], w_m: f64) -> f64 {
        let [b1, b2] = self.gradient(theta_rad, w_m);
        -b1 / b2
    }

    /// `(n·e_a, n·e_n)` for link 2 at absolute angle `φ`.
    pub fn normal_components(&self, phi_rad: f64) -> (f64, f64) {
        self.normal_from(phi_rad.sin_cos())
    }

    /// [`Self::normal_components`] from `(sin φ, cos φ)`.
    #[inline]
    fn normal_from(&self, (sp, cp): (f64, f64)) -> (f64, f64) {
        let Surface { a, b, .. } = self.surface;
        (a * cp + b * sp, -a * sp + b * cp)
    }

    /// `f_n` from the tip force measured in link 2's root frame (axial along `−e_a`, the
    /// paper's `Q`, and transverse along `e_n`): the surface pushes with `F = −f_n·n`, so
    /// `f_n = −F·n = Q·(n·e_a) − F_t·(n·e_n)`. Exact; the paper's eq. (49) uses `Q` alone and
    /// divides by `n·e_a`.
    pub fn contact_force_n(&self, phi_rad: f64, axial_n: f64, transverse_n: f64) -> f64 {
        let (n_ea, n_en) = self.normal_components(phi_rad);
        axial_n * n_ea - transverse_n * n_en
    }

    /// The `θ1` interval where the surface is in reach of the undeformed arm, by a scan
    /// (`None` if nowhere).
    pub fn reach_rad(&self) -> Option<[f64; 2]> {
        let n = 20_000;
        let xs = (0..=n).map(|k| -PI + 2.0 * PI * k as f64 / n as f64);
        let ok: Vec<f64> = xs.filter(|&x| self.psi(x, 0.0).is_some()).collect();
        Some([*ok.first()?, *ok.last()?])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn g() -> TaskGeometry {
        TaskGeometry {
            l1_m: 0.45,
            l2_m: 0.38,
            surface: Surface::paper(),
        }
    }

    #[test]
    fn psi_puts_the_tip_on_the_surface_with_and_without_deflection() {
        for w in [0.0, 0.01, -0.05, 0.09] {
            for th1 in [0.1, 0.4, 0.7, 1.2] {
                let th2 = g().psi(th1, w).unwrap();
                let phi = th1 + th2;
                let x = 0.45 * th1.cos() + 0.38 * phi.cos() - w * phi.sin();
                let y = 0.45 * th1.sin() + 0.38 * phi.sin() + w * phi.cos();
                assert!((x + y - 1.0).abs() < 1e-12, "w {w} th1 {th1}");
            }
        }
        // the spec's golden value
        assert!((g().psi(0.4, 0.0).unwrap() - 1.0875).abs() < 5e-4);
    }

    #[test]
    fn xi_is_the_derivative_of_psi() {
        for w in [0.0, 0.03] {
            let th1 = 0.5;
            let h = 1e-6;
            let fd = (g().psi(th1 + h, w).unwrap() - g().psi(th1 - h, w).unwrap()) / (2.0 * h);
            let xi = g().xi([th1, g().psi(th1, w).unwrap()], w);
            assert!((fd - xi).abs() < 1e-8, "{fd} vs {xi}");
        }
    }

    #[test]
    fn reach_matches_the_spec() {
        let [lo, hi] = g().reach_rad().unwrap();
        assert!(
            (lo - 0.029).abs() < 5e-3 && (hi - 1.54).abs() < 5e-3,
            "{lo} {hi}"
        );
    }
}
