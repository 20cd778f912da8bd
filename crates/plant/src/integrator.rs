//! Fixed-step classical Runge–Kutta (order 4) for the second-order system `z̈ = f(z, ż)`.
//!
//! Fixed steps keep the offline simulator deterministic and let the HIL emulator advance by
//! exactly the wall-clock time that passed. The convergence test in `tests/convergence.rs`
//! measures the order (≈ 4) and justifies the default maximum step.

use nalgebra::SVector;

/// One RK4 step of size `h_s` for `z̈ = accel(z, ż)`, given the first stage
/// `k1a = accel(z, ż)` (often known already); returns the new `(z, ż)`.
#[inline]
pub fn rk4_step<const N: usize>(
    mut accel: impl FnMut(&SVector<f64, N>, &SVector<f64, N>) -> SVector<f64, N>,
    z: &SVector<f64, N>,
    zd: &SVector<f64, N>,
    k1a: SVector<f64, N>,
    h_s: f64,
) -> (SVector<f64, N>, SVector<f64, N>) {
    let k1v = *zd;
    let z2 = z + k1v * (0.5 * h_s);
    let v2 = zd + k1a * (0.5 * h_s);
    let k2a = accel(&z2, &v2);
    let z3 = z + v2 * (0.5 * h_s);
    let v3 = zd + k2a * (0.5 * h_s);
    let k3a = accel(&z3, &v3);
    let z4 = z + v3 * h_s;
    let v4 = zd + k3a * h_s;
    let k4a = accel(&z4, &v4);
    let zn = z + (k1v + v2 * 2.0 + v3 * 2.0 + v4) * (h_s / 6.0);
    let vn = zd + (k1a + k2a * 2.0 + k3a * 2.0 + k4a) * (h_s / 6.0);
    (zn, vn)
}

/// Number of equal substeps for an interval `dt_s` so that none exceeds `max_step_s`.
#[inline]
pub fn substeps(dt_s: f64, max_step_s: f64) -> u32 {
    let n = (dt_s / max_step_s * (1.0 - 1e-9)).ceil();
    if n.is_finite() && n >= 1.0 {
        n.min(1e6) as u32
    } else {
        1
    }
}
