//! Joint rates for quantised angles: a third-order tracking observer on the encoder angle.
//!
//! A drive's encoder reports the angle in counts; a velocity differenced from it over `n`
//! ticks has a quantum of `q/(n·T)` (2.6 rad/s at 12 bits over one 1 ms tick), and the
//! acceleration the law derives from that velocity is a second difference of counts. Drive
//! firmware does not use such differences: it tracks the angle with an observer (the PLL of
//! ODrive and most servo drives is a second-order one). Brown, Schneider and Mulligan (1992,
//! IEEE TIE 39(6), "Analysis of algorithms for velocity estimation from discrete position
//! versus time data") compare fixed-time and fixed-position differences with Taylor-series
//! least-squares fits over a window: a window long enough to average the quantum lags by
//! half its length, and a fit that follows acceleration needs a third-order model. The
//! observer here is the recursive form of that third-order fit, the α-β-γ tracker: a model
//! of constant acceleration between samples,
//!
//! ```text
//! predict   θ⁻ = θ̂ + ω̂·T + α̂·T²/2,  ω⁻ = ω̂ + α̂·T,  α⁻ = α̂
//! correct   e = θ_m − θ⁻,  θ̂ = θ⁻ + l1·e,  ω̂ = ω⁻ + l2·e/T,  α̂ = α⁻ + l3·e/T²
//! ```
//!
//! with the three poles of the error dynamics `(I − L·C)·A` placed at `λ = exp(−ω_o·T)`:
//! `l1 = 1 − λ³`, `l2 = 3/2·(1 − λ)²·(1 + λ)`, `l3 = (1 − λ)³` (the characteristic polynomial
//! matched to `(z − λ)³`; test `the_observer_poles_are_where_placed`).
//!
//! **Delay.** The observer is of type 3: it follows any motion up to constant acceleration
//! with no steady error in angle, rate or acceleration, so the slow reference is not lagged; a
//! change of acceleration (a jerk) settles in about `6/ω_o` (three poles at `ω_o`). At a
//! frequency `ω` its rate estimate is `(1 + 3jx)/(1 + jx)³` of the true rate, `x = ω/ω_o`:
//! a phase lag of about `8x³` rad (an equivalent delay `8x²/ω_o`) and a gain `1 + 3x²` for small
//! `x`, and 63° of lag with 12 % gain at `x = 1` (test
//! `the_rate_estimate_follows_its_frequency_response`). At the beam's first mode, 2.75 Hz:
//! 0.02° at `ω_o = 450 rad/s` (0.04 ms), 7° at 60 rad/s. What it buys: the angle's quantum
//! `q` reaches the rate as about `q·ω_o`, not `q/T`, and the acceleration as `q·ω_o²`.
//!
//! No allocation, no division by a measurement: the gains depend on the nominal period only.

pub use flexhil_core::task::RateEstimator;

/// The rate quantum-noise budget `q·ω_o` of [`bandwidth_for_quantum`], rad/s.
pub const RATE_NOISE_BUDGET_RAD_PER_S: f64 = 0.03;
/// The bandwidth range of [`bandwidth_for_quantum`], rad/s.
pub const BANDWIDTH_RANGE_RAD_PER_S: (f64, f64) = (50.0, 450.0);

/// The observer bandwidth for an encoder of quantum `quantum_rad`: `ω_o = 0.06 rad/s ÷ q`,
/// within 40–450 rad/s (docs/control.md, "Rates for quantised angles").
pub fn bandwidth_for_quantum(quantum_rad: f64) -> f64 {
    let (lo, hi) = BANDWIDTH_RANGE_RAD_PER_S;
    if quantum_rad > 0.0 {
        (RATE_NOISE_BUDGET_RAD_PER_S / quantum_rad).clamp(lo, hi)
    } else {
        hi
    }
}

/// One joint's third-order tracking observer (module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RateObserver {
    /// Gains `[l1, l2/T, l3/T²]` at the nominal period.
    gains: [f64; 3],
    /// Estimates `[θ̂ (rad), ω̂ (rad/s), α̂ (rad/s²)]`.
    state: [f64; 3],
    started: bool,
}

impl RateObserver {
    /// An observer of bandwidth `bandwidth_rad_per_s` (its three poles at `−ω_o`) for samples
    /// every `period_s`.
    ///
    /// Fed the angles of a joint turning at a constant 0.5 rad/s, it settles on that rate
    /// within a few time constants `1/ω_o`, with no velocity measured at all:
    ///
    /// ```
    /// use flexhil_control::rates::RateObserver;
    ///
    /// let (period_s, rate_rad_per_s) = (1e-3, 0.5);
    /// let mut o = RateObserver::new(100.0, period_s);
    /// for k in 0..200 {
    ///     o.update(0.4 + rate_rad_per_s * k as f64 * period_s, period_s);
    /// }
    /// let [theta_rad, omega_rad_per_s, alpha_rad_per_s2] = o.state();
    /// assert!((theta_rad - (0.4 + rate_rad_per_s * 0.199)).abs() < 1e-6);
    /// assert!((omega_rad_per_s - rate_rad_per_s).abs() < 1e-3);
    /// assert!(alpha_rad_per_s2.abs() < 0.5);
    /// ```
    pub fn new(bandwidth_rad_per_s: f64, period_s: f64) -> Self {
        let lam = (-bandwidth_rad_per_s * period_s).exp();
        let d = 1.0 - lam;
        let t = period_s;
        RateObserver {
            gains: [
                1.0 - lam * lam * lam,
                1.5 * d * d * (1.0 + lam) / t,
                d * d * d / (t * t),
            ],
            state: [0.0; 3],
            started: false,
        }
    }

    /// Start again at the next angle (rate and acceleration zero).
    pub fn reset(&mut self) {
        self.started = false;
        self.state = [0.0; 3];
    }

    /// Take the angle `theta_rad` measured `dt_s` after the previous one; returns
    /// `[θ̂, ω̂, α̂]`. The first angle starts the observer at rest there.
    #[inline]
    pub fn update(&mut self, theta_rad: f64, dt_s: f64) -> [f64; 3] {
        if !self.started {
            self.started = true;
            self.state = [theta_rad, 0.0, 0.0];
            return self.state;
        }
        let [p, w, a] = self.state;
        let p = p + w * dt_s + 0.5 * a * dt_s * dt_s;
        let w = w + a * dt_s;
        let e = theta_rad - p;
        self.state = [
            p + self.gains[0] * e,
            w + self.gains[1] * e,
            a + self.gains[2] * e,
        ];
        self.state
    }

    /// The last estimates `[θ̂, ω̂, α̂]`.
    pub fn state(&self) -> [f64; 3] {
        self.state
    }

    /// Start from the estimates `[θ̂, ω̂, α̂]` (a test's known state).
    pub fn set_state(&mut self, state: [f64; 3]) {
        self.state = state;
        self.started = true;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The error dynamics `(I − L·C)·A` has its three eigenvalues at `λ`: its characteristic
    /// polynomial, evaluated by Faddeev–LeVerrier, is `(z − λ)³`.
    #[test]
    fn the_observer_poles_are_where_placed() {
        let (w, t) = (60.0, 1e-3);
        let o = RateObserver::new(w, t);
        let lam: f64 = (-w * t).exp();
        let a = [[1.0, t, t * t / 2.0], [0.0, 1.0, t], [0.0, 0.0, 1.0]];
        let l = o.gains;
        // M = A − L·(C·A), C·A = A's first row
        let m: [[f64; 3]; 3] =
            std::array::from_fn(|i| std::array::from_fn(|j| a[i][j] - l[i] * a[0][j]));
        let tr = m[0][0] + m[1][1] + m[2][2];
        let minors = (m[0][0] * m[1][1] - m[0][1] * m[1][0])
            + (m[0][0] * m[2][2] - m[0][2] * m[2][0])
            + (m[1][1] * m[2][2] - m[1][2] * m[2][1]);
        let det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
        assert!((tr - 3.0 * lam).abs() < 1e-12, "trace {tr}");
        assert!((minors - 3.0 * lam * lam).abs() < 1e-12, "minors {minors}");
        assert!((det - lam.powi(3)).abs() < 1e-12, "det {det}");
    }

    /// Type 3: a constant-acceleration motion is followed exactly once the start has settled.
    #[test]
    fn a_parabola_is_followed_without_lag() {
        let (t, acc, v0) = (1e-3, 0.7, -0.2);
        let mut o = RateObserver::new(60.0, t);
        let mut est = [0.0; 3];
        for k in 0..2000 {
            let s = k as f64 * t;
            est = o.update(0.3 + v0 * s + 0.5 * acc * s * s, t);
        }
        let s = 1999.0 * t;
        assert!((est[1] - (v0 + acc * s)).abs() < 1e-9, "rate {}", est[1]);
        assert!((est[2] - acc).abs() < 1e-7, "acceleration {}", est[2]);
    }

    /// The rate estimate against the true rate of a sinusoid: `(1 + 3jx)/(1 + jx)³` with
    /// `x = ω/ω_o` (module doc), measured in gain and phase at three frequencies.
    #[test]
    fn the_rate_estimate_follows_its_frequency_response() {
        let t = 1e-3;
        for (wo, f) in [
            (450.0, 2.75),
            (60.0, 2.75),
            (60.0, 60.0 / std::f64::consts::TAU),
        ] {
            let w = std::f64::consts::TAU * f;
            let mut o = RateObserver::new(wo, t);
            let (mut c, mut s, mut n) = (0.0, 0.0, 0.0);
            for k in 0..40_000 {
                let tk = k as f64 * t;
                let [_, rate, _] = o.update((w * tk).sin(), t);
                if k >= 20_000 {
                    // the estimate's parts along the true rate w·cos and its quadrature
                    c += rate * (w * tk).cos();
                    s += rate * (w * tk).sin();
                    n += 1.0;
                }
            }
            let (c, s) = (2.0 * c / n / w, 2.0 * s / n / w);
            let x = w / wo;
            let (num, den) = ((1.0f64).hypot(3.0 * x), (1.0 + x * x).powf(1.5));
            let phase = (3.0 * x).atan() - 3.0 * x.atan();
            let (gain, lag) = (c.hypot(s), (-s).atan2(c));
            assert!(
                (gain - num / den).abs() < 0.01,
                "ω_o {wo}, {f} Hz: gain {gain}"
            );
            assert!(
                (lag - phase).abs() < 0.03,
                "ω_o {wo}, {f} Hz: phase {lag} rad"
            );
        }
    }

    /// A quantised ramp: the rate differenced over one tick jumps by `q/T`; the observer's
    /// stays within a small fraction of that around the true rate.
    #[test]
    fn quantisation_reaches_the_rate_scaled_by_the_bandwidth() {
        let (t, q, v) = (1e-3, 1.5339807878856412e-3, 0.0377);
        let mut o = RateObserver::new(60.0, t);
        let mut worst: f64 = 0.0;
        for k in 0..20_000 {
            let th = (0.4 + v * k as f64 * t) / q;
            let [_, rate, _] = o.update(th.round() * q, t);
            if k > 5000 {
                worst = worst.max((rate - v).abs());
            }
        }
        // one-tick difference: 1.53 rad/s of quantum; the observer: ~q·ω_o
        assert!(worst < 2.0 * q * 60.0, "worst rate error {worst} rad/s");
    }
}
