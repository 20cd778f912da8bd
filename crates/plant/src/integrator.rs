//! Fixed-step classical Runge–Kutta (order 4) for the second-order system `z̈ = f(z, ż)`, and
//! the two-stage Gauss–Legendre method (order 4, symmetric) for a beam stiffer than the
//! configured step follows (`docs/plant-model.md`, "Integration").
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

/// Most fixed-point sweeps of one [`gauss2_step`]: the sweep contracts by about `(ω·h)²/24`
/// on the stiffest mode (0.0023 at the plant's `ω·h` ≤ 0.236); on the stiff 4-mode beam they
/// stop after 6 on average; the cap bounds the real-time cost if they do not converge.
pub const GAUSS2_MAX_SWEEPS: u32 = 12;

/// The sweeps stop when no stage acceleration moved by more than this share of the largest:
/// the symmetric method's energy error stays at ~1e-9 of `T + V` over 1.5 s (a tolerance at
/// rounding, 4 ulp, took 7.6 sweeps for the same figure).
pub const GAUSS2_TOLERANCE: f64 = 1e-12;

/// One step of size `h_s` of the two-stage Gauss–Legendre method (order 4, symmetric,
/// A-stable) for `z̈ = accel(z, ż)`, with `k1a = accel(z, ż)` as the stages' predictor;
/// returns the new `(z, ż)`.
///
/// Why, where RK4 is fast: every explicit method damps an undamped mode by `|R(iω·h)| < 1`,
/// RK4 by `(ω·h)⁶/144` a step, which on a stiff beam takes 2.5e-4 of `T + V` a half second.
/// The Gauss stages conserve `½·żᵀM·ż + ½·zᵀK·z` of a linear oscillator exactly (a quadratic
/// invariant) and, being symmetric (time-reversible under `ż → −ż`), leave no secular drift on
/// the nonlinear arm either. The stages are written in their accelerations `A_i` only
/// (`Z_i = z + c_i·h·ż + h²·Σ (A²)_ij·A_j`, `V_i = ż + h·Σ a_ij·A_j`), so the sweep's
/// contraction on a mode of `ω` is `(ω·h)²·ρ(A²)`, not `ω·h·ρ(A)`.
#[inline]
pub fn gauss2_step<const N: usize>(
    mut accel: impl FnMut(&SVector<f64, N>, &SVector<f64, N>) -> SVector<f64, N>,
    z: &SVector<f64, N>,
    zd: &SVector<f64, N>,
    k1a: SVector<f64, N>,
    h_s: f64,
) -> (SVector<f64, N>, SVector<f64, N>) {
    // Butcher tableau: c = ½ ∓ √3/6, A = [[¼, ¼ − √3/6], [¼ + √3/6, ¼]], b = [½, ½]
    let s = 3f64.sqrt() / 6.0;
    let (c1, c2) = (0.5 - s, 0.5 + s);
    let (a12, a21) = (0.25 - s, 0.25 + s);
    // A² = [[1/24, a12/2], [a21/2, 1/24]]; bᵀA = [(¼ + a21)/2, (a12 + ¼)/2]
    let (aa12, aa21) = (0.5 * a12, 0.5 * a21);
    let (h, h2) = (h_s, h_s * h_s);
    let (mut g1, mut g2) = (k1a, k1a);
    for _ in 0..GAUSS2_MAX_SWEEPS {
        let z1 = z + zd * (c1 * h) + (g1 * (1.0 / 24.0) + g2 * aa12) * h2;
        let v1 = zd + (g1 * 0.25 + g2 * a12) * h;
        let z2 = z + zd * (c2 * h) + (g1 * aa21 + g2 * (1.0 / 24.0)) * h2;
        let v2 = zd + (g1 * a21 + g2 * 0.25) * h;
        let n1 = accel(&z1, &v1);
        let n2 = accel(&z2, &v2);
        let change = (n1 - g1).amax().max((n2 - g2).amax());
        let scale = n1.amax().max(n2.amax());
        (g1, g2) = (n1, n2);
        // converged (or not finite: the caller flags the state)
        if change <= GAUSS2_TOLERANCE * scale || !change.is_finite() {
            break;
        }
    }
    let zn = z + zd * h + (g1 * (0.5 * (0.25 + a21)) + g2 * (0.5 * (a12 + 0.25))) * h2;
    let vn = zd + (g1 + g2) * (0.5 * h);
    (zn, vn)
}
