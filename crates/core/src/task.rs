//! What the law is asked to do and the settings it is asked to do it with: the reference
//! (`ν1d(t)` and the desired force, the paper's section VI), the gains of the hybrid law and
//! where it takes its rates from, and the law's fixed sizes. Plain data, no behaviour beyond
//! evaluating the reference: the scenario carries them (its `[reference]` and
//! `[controller.hybrid]` sections are these structs, key for key), the law reads them
//! (`flexhil_control`), and the figures judge a run against the same reference, without the
//! scenario linking the law.

use serde::{Deserialize, Serialize};

/// Most hidden units a network may have (fixed so that the law's step never allocates).
pub const MAX_HIDDEN: usize = 32;

/// Most entries an open-loop schedule may have (fixed so that `step` never allocates).
pub const MAX_ENTRIES: usize = 64;

/// Where the law takes its joint rates and accelerations from (`[controller.hybrid]
/// rate_estimator`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RateEstimator {
    /// The scenario decides: [`RateEstimator::Observer`] where its angles are quantised or
    /// its velocities are differenced from them, [`RateEstimator::Measured`] otherwise (a law
    /// built without a scenario takes the measured rates).
    #[default]
    Auto,
    /// The drive's reported velocities; the acceleration their first-order filtered
    /// derivative (`derivative_filter_s`).
    Measured,
    /// The tracking observer on the reported angles (`flexhil_control::rates::RateObserver`);
    /// the reported velocities are not used.
    Observer,
}

/// `ν1d(t) = offset + amplitude·sin(2π·f·t)`, `ν2d = 0`, and the desired force: also the
/// scenario's `[reference]` section, key for key (defaults: [`Reference::paper`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Reference {
    /// Offset, rad (paper: 0.4).
    pub offset_rad: f64,
    /// Amplitude, rad (paper: 0.3).
    pub amplitude_rad: f64,
    /// Frequency, Hz (paper: 0.04π rad/s = 0.02 Hz).
    pub frequency_hz: f64,
    /// Desired contact force `f_d`, N (paper: 10).
    pub force_n: f64,
    /// Duration of a smooth (C¹) ramp of `f_d` from `force_initial_n`, s; 0 for a step.
    pub force_ramp_s: f64,
    /// Where the ramp starts, N (a small preload keeps the contact pressing from t = 0).
    pub force_initial_n: f64,
}

impl Default for Reference {
    fn default() -> Self {
        Reference::paper()
    }
}

impl Reference {
    /// The paper's: `0.4 + 0.3·sin(0.04π·t)` rad, `f_d = 10 N` as a step.
    pub fn paper() -> Self {
        Reference {
            offset_rad: 0.4,
            amplitude_rad: 0.3,
            frequency_hz: 0.02,
            force_n: 10.0,
            force_ramp_s: 0.0,
            force_initial_n: 0.0,
        }
    }

    /// `(ν1d, ν̇1d, ν̈1d)` at `t_s`.
    #[inline]
    pub fn motion(&self, t_s: f64) -> [f64; 3] {
        self.motion_from(self.phase_rad(t_s).sin_cos())
    }

    /// The sinusoid's phase `2π·f·t`, rad.
    #[inline]
    pub fn phase_rad(&self, t_s: f64) -> f64 {
        std::f64::consts::TAU * self.frequency_hz * t_s
    }

    /// [`Self::motion`] from the sine and cosine of [`Self::phase_rad`].
    #[inline]
    pub fn motion_from(&self, (s, c): (f64, f64)) -> [f64; 3] {
        let w = std::f64::consts::TAU * self.frequency_hz;
        [
            self.offset_rad + self.amplitude_rad * s,
            self.amplitude_rad * w * c,
            -self.amplitude_rad * w * w * s,
        ]
    }

    /// `f_d(t)`, N: `f0 + (f_d − f0)·(3r² − 2r³)` with `r = t/ramp` during the ramp.
    #[inline]
    pub fn force(&self, t_s: f64) -> f64 {
        if self.force_ramp_s > 0.0 && t_s < self.force_ramp_s {
            let r = (t_s / self.force_ramp_s).max(0.0);
            self.force_initial_n + (self.force_n - self.force_initial_n) * r * r * (3.0 - 2.0 * r)
        } else {
            self.force_n
        }
    }
}

/// Gains and options of the law: also the scenario's `[controller.hybrid]` section, key for
/// key (defaults: [`HybridGains::paper`]`(true)`; the `rnn` law ignores `ki_n_m_per_rad_s`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HybridGains {
    /// `kp1`, N·m/rad.
    pub kp_n_m_per_rad: f64,
    /// `kd1`, N·m·s/rad.
    pub kd_n_m_s_per_rad: f64,
    /// `ki1` of the position PID (`pid` only), N·m/(rad·s).
    pub ki_n_m_per_rad_s: f64,
    /// Force feedback gain `kf` (N of feedback per N of error; `|kf| < 1` for the one-tick loop).
    pub force_gain: f64,
    /// Force integral gain `kif`, 1/s.
    pub force_integral_per_s: f64,
    /// Bound on `|kif·∫e_f|`, N (anti-windup).
    pub force_integral_limit_n: f64,
    /// Time constant of the first-order low-pass of the force error before its integral, s
    /// (a stiff wall's lightly damped contact mode then sees no integral action).
    pub force_error_filter_s: f64,
    /// Tip-deflection-rate feedback on joint 1, N·m·s/m (0: off).
    pub deflection_rate_gain_n_m_s_per_m: f64,
    /// Damping of the measured normal velocity `Ω̇ = b1·θ̇1 + b2·θ̇2` in the force row, N·s/m
    /// (zero on a rigid surface; damps a compliant wall's contact mode).
    pub normal_damping_n_s_per_m: f64,
    /// Time constant of the first-order low-pass of that normal velocity, s (a stiff wall's
    /// fast contact mode, where the loop's delay turns damping around, is left alone).
    pub normal_damping_filter_s: f64,
    /// Time constant of the first-order filtered derivatives (acceleration, deflection rate), s.
    pub derivative_filter_s: f64,
    /// Whether the controller's geometry includes the measured tip deflection (the paper's
    /// eq. (46) `b(θ1, θ2, w_E)`; eq. (11) omits it).
    pub deflection_in_geometry: bool,
    /// Allow force feedback (`force_gain`, `force_integral_per_s`) with the `physical` force
    /// model, whose force sensor is non-collocated (refused otherwise: it destabilises).
    pub noncollocated_force_feedback: bool,
    /// Torque limits the controller saturates to, N·m.
    pub torque_limit_n_m: [f64; 2],
    /// Where the joint rates and accelerations come from (`flexhil_control::rates`).
    pub rate_estimator: RateEstimator,
    /// The tracking observer's bandwidth `ω_o` (its three poles), rad/s; 0: from the
    /// encoder's quantum (`flexhil_control::rates::bandwidth_for_quantum`, resolved with the
    /// scenario).
    pub rate_observer_bandwidth_rad_per_s: f64,
}

impl Default for HybridGains {
    fn default() -> Self {
        HybridGains::paper(true)
    }
}

impl HybridGains {
    /// The defaults of `config/default.toml` (`kp1 = 100`, `kd1 = 20`, the force row as
    /// feed-forward plus integral); `pid` adds the position integral `ki1 = 200`.
    pub fn paper(pid: bool) -> Self {
        HybridGains {
            kp_n_m_per_rad: 100.0,
            kd_n_m_s_per_rad: 20.0,
            ki_n_m_per_rad_s: if pid { 200.0 } else { 0.0 },
            force_gain: 0.0,
            force_integral_per_s: 20.0,
            force_integral_limit_n: 5.0,
            force_error_filter_s: 0.0,
            deflection_rate_gain_n_m_s_per_m: 0.0,
            normal_damping_n_s_per_m: 50.0,
            normal_damping_filter_s: 0.0,
            derivative_filter_s: 0.005,
            deflection_in_geometry: false,
            noncollocated_force_feedback: false,
            torque_limit_n_m: [20.0, 20.0],
            rate_estimator: RateEstimator::Auto,
            rate_observer_bandwidth_rad_per_s: 0.0,
        }
    }
}
