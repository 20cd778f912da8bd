//! The composite hybrid position/force law (the paper's eq. (53), made dimensionally
//! consistent; derivation in `docs/control.md`), with a diagonal RNN per joint (`rnn`) or
//! without networks and with PID position feedback (`pid`, the paper's baseline).
//!
//! With `u = T_rᵀ·τ = [τ1 + ξ·τ2, τ2]`, the reduced model (15)–(17) reads
//! `m*11·ν̈1 + c*1 = u1` along the surface and `f_n·b2 = u2 − m*21·ν̈1 − c*2` across it
//! (`T_rᵀ·[b1, b2] = [0, b2]`: the force drops out of the motion row). So
//!
//! ```text
//! u1 = kp1·e1 + kd1·ė1 (+ ki1·∫e1, pid) + N1
//! u2 = b2·(f_d + kf·e_f + kif·∫e_f) + N2
//! τ  = T_r⁻ᵀ·u = [u1 − ξ·u2, u2]
//! ```
//!
//! N1 learns from `ε1 = kp1·e1 + kd1·ė1` (feedback-error learning, eqs. (26)–(29)); N2 learns
//! from the force row's feedback torque `ε2 = b2·(kf·e_f + kif·∫e_f)`, the part of `m*21·ν̈1 +
//! c*2` the feed-forward `b2·f_d` does not supply.

use flexhil_core::kinematics::near::{NearAsin, NearSinCos};
use flexhil_core::kinematics::TaskGeometry;

use crate::rates::{RateEstimator, RateObserver};
use crate::rnn::{DiagonalRnn, LearningRates, Weights, WeightsError, INPUTS};
use crate::{Measurement, Telemetry, TorqueCommand};
use flexhil_core::signals::plausible;

pub use flexhil_core::task::{HybridGains, Reference};

/// The dynamic normalisation of the learning rates (`docs/control.md`, "Keeping the learning
/// bounded"): every rate is divided by `m² = 1 + P/τ0²`, where `P` is the running power of
/// the learning errors' fast part (what a high-pass of time constant `highpass_s` lets
/// through, averaged over `window_s`). Noise, a ringing mode or a loop near its margin all
/// show there; the slow, repeatable part of the feedback torque, which the networks are
/// there to learn, does not.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Normalisation {
    /// `τ0` of each network: its learning error's fast RMS at which its rates are halved,
    /// N·m (infinite: off).
    pub torque_n_m: [f64; 2],
    /// Time constant of the high-pass that takes the fast part, s.
    pub highpass_s: f64,
    /// Averaging time of its power, s.
    pub window_s: f64,
    /// The smallest factor each network's rates are divided down to.
    pub floor: [f64; 2],
}

impl Normalisation {
    /// No normalisation (the paper's rates).
    pub const OFF: Normalisation = Normalisation {
        torque_n_m: [f64::INFINITY; 2],
        highpass_s: 0.2,
        window_s: 1.0,
        floor: [0.0; 2],
    };
}

/// The network part of the `rnn` law.
#[derive(Debug, Clone)]
pub struct Networks {
    /// One network per joint.
    pub nets: [DiagonalRnn; 2],
    /// Learning-rate settings.
    pub rates: LearningRates,
    /// Multipliers applied to `[position, velocity, acceleration]` before the network.
    pub input_scale: [f64; INPUTS],
    /// Feed the networks the desired motion instead of the measured (option of the paper's
    /// scheme; joint 2's desired motion is `Ψ(ν1d)`).
    pub desired_inputs: bool,
    /// The dynamic normalisation of the learning rates.
    pub normalisation: Normalisation,
}

impl Networks {
    /// Two networks of `h` units (seeds `seed`, `seed + 1`) with the default input scaling
    /// `[1, 10, 100]` and measured inputs.
    pub fn new(h: usize, seed: u64, init_scale: f64, rates: LearningRates) -> Self {
        Networks {
            nets: [
                DiagonalRnn::new(h, seed, init_scale),
                DiagonalRnn::new(h, seed.wrapping_add(1), init_scale),
            ],
            rates,
            input_scale: [1.0, 10.0, 100.0],
            desired_inputs: false,
            normalisation: Normalisation::OFF,
        }
    }
}

/// The composite law; `networks: None` with `ki1 > 0` is the PID baseline.
///
/// One step of the PD law (no networks, `ki1 = 0`) on the paper's task, the arm's undeformed
/// tip on the surface at the reference's start, not pressing yet:
///
/// ```
/// use flexhil_control::hybrid::{HybridGains, HybridLaw, Reference};
/// use flexhil_control::Measurement;
/// use flexhil_core::kinematics::{Surface, TaskGeometry};
///
/// let k = std::f64::consts::FRAC_1_SQRT_2; // the surface X + Y = 1 m, normalised
/// let task = TaskGeometry {
///     l1_m: 0.45,
///     l2_m: 0.38,
///     surface: Surface { a: k, b: k, c_m: k },
/// };
/// let reference = Reference::paper(); // ν1d(t) = 0.4 + 0.3·sin(0.04π·t) rad, f_d = 10 N
/// let [nu1d_rad, dnu1d_rad_per_s, _] = reference.motion(0.0);
/// assert_eq!(nu1d_rad, 0.4);
/// assert!((dnu1d_rad_per_s - 0.3 * 0.04 * std::f64::consts::PI).abs() < 1e-12);
///
/// let gains = HybridGains::paper(false);
/// let mut law = HybridLaw::new(task, reference, gains, None, 1e-3);
/// let theta2_rad = task.psi(0.4, 0.0).expect("the surface is in reach");
/// let m = Measurement {
///     theta_rad: [0.4, theta2_rad],
///     ..Measurement::default()
/// };
/// let tau = law.step(&m).tau_n_m;
/// let t = law.telemetry();
/// assert!(t.e_rad[0].abs() < 1e-12 && t.e_rad[1].abs() < 1e-9, "on the reference");
/// assert_eq!(t.force_desired_n, 10.0);
/// assert_eq!(t.force_error_n, 10.0, "no contact force measured yet");
/// // the force row asks for a torque, within the limits
/// assert!(tau.iter().zip(gains.torque_limit_n_m).all(|(t, l)| t.abs() <= l));
/// assert!(tau[1].abs() > 0.1, "{tau:?}");
/// ```
#[derive(Debug, Clone)]
pub struct HybridLaw {
    geometry: TaskGeometry,
    reference: Reference,
    gains: HybridGains,
    networks: Option<Networks>,
    period_s: f64,
    /// The surface's `α` (constant).
    alpha_rad: f64,
    // filter and integrator state
    started: bool,
    t_prev_s: f64,
    v_prev: [f64; 2],
    accel: [f64; 2],
    /// The joints' tracking observers (`rate_estimator = "observer"`).
    observers: Option<[RateObserver; 2]>,
    w_prev_m: f64,
    w_rate_m_per_s: f64,
    /// The low-passed normal velocity of the held point, m/s.
    normal_rate_m_per_s: f64,
    /// The low-passed force error, N.
    ef_slow_n: f64,
    int_e1: f64,
    int_ef: f64,
    /// The learning errors' slow parts (low-passed), N·m.
    eps_slow: [f64; 2],
    /// Running power of their fast parts, N²·m².
    eps_fast_power: [f64; 2],
    /// The normalisation's filter gains at the nominal period, `[high-pass, window]`.
    normalising_gains: [f64; 2],
    /// The last plausible sample's readings (what the law uses in place of an implausible one).
    last_good: Reading,
    /// The step's trigonometry, carried from tick to tick (`flexhil_core::kinematics::near`): the
    /// reference's phase, `θ1`, `φ = θ1 + θ2`, `ν1d`, and `Ψ(ν1d)`'s arcsine.
    trig: [NearSinCos; 4],
    asin_psi: NearAsin,
    telemetry: Telemetry,
}

impl HybridLaw {
    /// A law for the task `geometry` at the nominal control period `period_s`.
    pub fn new(
        geometry: TaskGeometry,
        reference: Reference,
        gains: HybridGains,
        networks: Option<Networks>,
        period_s: f64,
    ) -> Self {
        let normalising_gains = networks.as_ref().map_or([0.0; 2], |n| {
            let c = n.normalisation;
            [
                period_s / (c.highpass_s + period_s),
                period_s / (c.window_s + period_s),
            ]
        });
        HybridLaw {
            alpha_rad: geometry.alpha_rad(),
            geometry,
            reference,
            gains,
            networks,
            period_s,
            started: false,
            t_prev_s: 0.0,
            v_prev: [0.0; 2],
            accel: [0.0; 2],
            observers: (gains.rate_estimator == RateEstimator::Observer).then(|| {
                let w = match gains.rate_observer_bandwidth_rad_per_s {
                    0.0 => crate::rates::bandwidth_for_quantum(0.0),
                    w => w,
                };
                [RateObserver::new(w, period_s); 2]
            }),
            w_prev_m: 0.0,
            w_rate_m_per_s: 0.0,
            normal_rate_m_per_s: 0.0,
            ef_slow_n: 0.0,
            int_e1: 0.0,
            int_ef: 0.0,
            eps_slow: [0.0; 2],
            eps_fast_power: [0.0; 2],
            normalising_gains,
            last_good: Reading::default(),
            trig: [NearSinCos::new(); 4],
            asin_psi: NearAsin::new(),
            telemetry: Telemetry::default(),
        }
    }

    /// Forget filters, integrators and the networks' recurrent state (weights are kept).
    pub fn reset(&mut self) {
        self.started = false;
        self.accel = [0.0; 2];
        if let Some(o) = &mut self.observers {
            o.iter_mut().for_each(RateObserver::reset);
        }
        self.w_rate_m_per_s = 0.0;
        self.normal_rate_m_per_s = 0.0;
        self.ef_slow_n = 0.0;
        self.int_e1 = 0.0;
        self.int_ef = 0.0;
        self.eps_slow = [0.0; 2];
        self.eps_fast_power = [0.0; 2];
        self.trig = [NearSinCos::new(); 4];
        self.asin_psi = NearAsin::new();
        if let Some(n) = &mut self.networks {
            for net in &mut n.nets {
                net.reset_state();
            }
        }
    }

    /// The networks, if this is the `rnn` law.
    pub fn networks(&self) -> Option<&Networks> {
        self.networks.as_ref()
    }

    /// Mutable networks (to load weights).
    pub fn networks_mut(&mut self) -> Option<&mut Networks> {
        self.networks.as_mut()
    }

    /// Both networks' weights (`rnn` only), to save so a restarted controller resumes.
    pub fn weights(&self) -> Option<[Weights; 2]> {
        self.networks
            .as_ref()
            .map(|n| [n.nets[0].weights(), n.nets[1].weights()])
    }

    /// Restore both networks' weights; `Ok(false)` for a law without networks.
    pub fn set_weights(&mut self, w: &[Weights; 2]) -> Result<bool, WeightsError> {
        let Some(n) = &mut self.networks else {
            return Ok(false);
        };
        n.nets[0].set_weights(&w[0])?;
        n.nets[1].set_weights(&w[1])?;
        Ok(true)
    }

    /// Set a live parameter (`flexhil_wire::parameter`: 1 `kp1`, 2 `kd1`, 3 `ki1`, 4 `kf`, 5
    /// `kif`, 6 the force set-point `f_d`, 7 the reference's amplitude), from the next step
    /// on; whether `code` is one (a non-finite value is refused too). The range is the
    /// caller's to check (the scenario's limits, `flexhil_scenario::config::live`). The
    /// filters, integrators and networks keep their state: a gain change is bumpless in the
    /// integrators' sense (eq. (24)'s `∫e` carries on), a set-point or amplitude change is a
    /// step of the reference. No allocation.
    ///
    /// ```
    /// use flexhil_control::hybrid::{HybridGains, HybridLaw, Reference};
    /// use flexhil_core::kinematics::{Surface, TaskGeometry};
    ///
    /// let k = std::f64::consts::FRAC_1_SQRT_2;
    /// let task = TaskGeometry { l1_m: 0.45, l2_m: 0.38, surface: Surface { a: k, b: k, c_m: k } };
    /// let mut law = HybridLaw::new(task, Reference::paper(), HybridGains::paper(true), None, 1e-3);
    /// assert!(law.set_parameter(6, 12.0));
    /// assert_eq!(law.reference().force_n, 12.0);
    /// assert!(law.set_parameter(1, 150.0));
    /// assert_eq!(law.gains().kp_n_m_per_rad, 150.0);
    /// assert!(!law.set_parameter(99, 1.0) && !law.set_parameter(2, f64::NAN));
    /// assert_eq!(law.gains().kd_n_m_s_per_rad, HybridGains::paper(true).kd_n_m_s_per_rad);
    /// ```
    #[inline]
    pub fn set_parameter(&mut self, code: u32, value: f64) -> bool {
        if !value.is_finite() {
            return false;
        }
        let slot = match code {
            1 => &mut self.gains.kp_n_m_per_rad,
            2 => &mut self.gains.kd_n_m_s_per_rad,
            3 => &mut self.gains.ki_n_m_per_rad_s,
            4 => &mut self.gains.force_gain,
            5 => &mut self.gains.force_integral_per_s,
            6 => &mut self.reference.force_n,
            7 => &mut self.reference.amplitude_rad,
            _ => return false,
        };
        *slot = value;
        true
    }

    /// The law's gains now (live changes included).
    pub fn gains(&self) -> &HybridGains {
        &self.gains
    }

    /// The law's reference now (live changes included).
    pub fn reference(&self) -> &Reference {
        &self.reference
    }

    /// What the last step computed.
    pub fn telemetry(&self) -> Telemetry {
        self.telemetry
    }

    /// One control step: the paper's eq. (53), `τ = T_r⁻ᵀ·[u1, u2]`, made dimensionally
    /// consistent (module doc, `docs/control.md`). The steps, in the order the paper builds
    /// the law: the sample and its filtered derivatives, the reduced-order geometry (eqs.
    /// (11)–(17), (46)–(51)), the motion row, the force row, the networks (eqs. (26)–(36)), the
    /// torque. No allocation; finite, saturated torques for any input.
    #[inline]
    pub fn step(&mut self, m: &Measurement) -> TorqueCommand {
        let (t, dt) = self.clock(m.t_s);
        let plausible = m.plausible();
        let mut r = self.accept(m, plausible);
        self.estimate(&mut r, dt, plausible);
        self.differentiate(&r, t, dt, plausible);
        let wg = if self.gains.deflection_in_geometry {
            r.tip_deflection_m
        } else {
            0.0
        };
        let c = self.contact(r.theta_rad, r.tip_force_n, wg);
        // bumpless transfer: integrate and learn only from intervals our own command drove
        // (an inactive drive, a held command or the safe action say nothing of the law), and
        // never from an implausible sample (a faulty sensor must not poison the networks)
        let applied = m.command.applied() && plausible;
        let mo = self.motion_row(t, dt, &r, applied);
        let fo = self.force_row(t, dt, &c, r.dtheta_rad_per_s, plausible, applied);
        let th2d = self.desired_theta2(mo.nu1d, wg);
        let (mut u1, mut u2) = (mo.u1, fo.u2);
        let mut n_out = [0.0; 2];
        let mut alpha = [[0.0; 3]; 2];
        if let Some(n) = self.networks_terms(&r, &mo, th2d, [mo.eps1, fo.eps2], applied) {
            (n_out, alpha) = n;
            u1 += n_out[0];
            u2 += n_out[1];
        }
        let tau = saturated([u1 - c.xi * u2, u2], self.gains.torque_limit_n_m);
        self.telemetry = Telemetry {
            t_s: t,
            e_rad: [mo.e1, th2d - r.theta_rad[1]],
            de_rad_per_s: [mo.de1, 0.0],
            nu1d_rad: mo.nu1d,
            force_desired_n: fo.f_d,
            force_estimate_n: c.f_n,
            force_error_n: fo.e_f,
            network_output_n_m: n_out,
            learning_error_n_m: [mo.eps1, fo.eps2],
            learning_rate: alpha,
            xi: c.xi,
        };
        TorqueCommand { tau_n_m: tau }
    }

    /// The step's time `t` and interval `dt`, s (a non-finite stamp counts as one period on).
    /// No equation of the paper: its law runs at a fixed period; a real drive's clock jitters,
    /// jumps and fails, and the filters and integrators below integrate over `dt`.
    #[inline(always)]
    fn clock(&self, t_s: f64) -> (f64, f64) {
        let t = if t_s.is_finite() {
            t_s
        } else {
            self.t_prev_s + self.period_s
        };
        // a clock that jumps (a driver restarted, a garbage stamp) must not wind the filters
        // and integrators up: no interval counts for more than MAX_DT_PERIODS periods
        let dt = if self.started && t > self.t_prev_s {
            (t - self.t_prev_s).min(MAX_DT_PERIODS * self.period_s)
        } else {
            self.period_s
        };
        (t, dt)
    }

    /// The readings the law uses: the measured `θ`, `θ̇`, `w_E` and tip forces of eqs. (46)–(49)
    /// if the sample is plausible, else the last plausible sample's.
    #[inline(always)]
    fn accept(&mut self, m: &Measurement, plausible: bool) -> Reading {
        // A sample outside `signals::plausible` (a sensor or driver fault: a 1e306 m
        // deflection, a 1e300 rad/s rate) is replaced by the last plausible one: the filters,
        // integrators and the networks' recurrent state see only plausible samples, and the
        // law recovers at the next good one (the torque meanwhile is the last good sample's).
        if plausible {
            self.last_good = Reading {
                theta_rad: m.theta_rad,
                dtheta_rad_per_s: m.dtheta_rad_per_s,
                tip_deflection_m: m.tip_deflection_m,
                tip_force_n: [m.tip_force_axial_n, m.tip_force_transverse_n],
            };
        } else if !self.started {
            self.last_good = Reading {
                theta_rad: within2(m.theta_rad, plausible::ANGLE_RAD),
                dtheta_rad_per_s: within2(m.dtheta_rad_per_s, plausible::RATE_RAD_PER_S),
                tip_deflection_m: within(m.tip_deflection_m, plausible::DEFLECTION_M),
                tip_force_n: [
                    within(m.tip_force_axial_n, plausible::FORCE_N),
                    within(m.tip_force_transverse_n, plausible::FORCE_N),
                ],
            };
        }
        self.last_good
    }

    /// The tracking observers' rates in place of the reported ones (`rate_estimator =
    /// "observer"`, `crate::rates`), updated from plausible samples only. The angle stays the
    /// encoder's (the observer's `θ̂` bought nothing measurable and lags a jerk).
    #[inline(always)]
    fn estimate(&mut self, r: &mut Reading, dt: f64, plausible: bool) {
        let Some(obs) = self.observers.as_mut() else {
            return;
        };
        for i in 0..2 {
            let [_, w, _] = if plausible {
                obs[i].update(r.theta_rad[i], dt)
            } else {
                obs[i].state()
            };
            r.dtheta_rad_per_s[i] = w;
        }
    }

    /// The first-order filtered derivatives: the joint accelerations, the RNN's third input
    /// `x3` of eq. (30) ("differentiating the velocity using a first-order filter", Sec. IV-A),
    /// and the tip deflection rate `ẇ_E`; then the sample becomes the previous one.
    #[inline(always)]
    fn differentiate(&mut self, r: &Reading, t: f64, dt: f64, plausible: bool) {
        let (thd, w) = (r.dtheta_rad_per_s, r.tip_deflection_m);
        // y += a·(Δx/dt − y) with a = dt/(T_f + dt), written y += (Δx − dt·y)/(T_f + dt) so
        // that the one division depends on the clock only, not on the measurement
        let inv_span = 1.0 / (self.gains.derivative_filter_s + dt);
        if self.started && plausible {
            for i in 0..2 {
                let dv = thd[i] - self.v_prev[i];
                self.accel[i] += (dv - dt * self.accel[i]) * inv_span;
            }
            self.w_rate_m_per_s += (w - self.w_prev_m - dt * self.w_rate_m_per_s) * inv_span;
        }
        self.started = true;
        self.t_prev_s = t;
        self.v_prev = thd;
        self.w_prev_m = w;
    }

    /// The reduced-order geometry at the measured `θ` (and `w_E` if `wg` carries it): `b1`,
    /// `b2` of eqs. (16)–(17), `ξ = −b1/b2` (the `T_r` of eq. (14) that makes the contact
    /// force drop out of the motion row), and the normal force `f_n` from the tip-force sensor
    /// (eqs. (46)–(51)).
    #[inline(always)]
    fn contact(&mut self, th: [f64; 2], tip_force_n: [f64; 2], wg: f64) -> Contact {
        let [_, t_th1, t_phi, _] = &mut self.trig;
        let local = self
            .geometry
            .local_from(t_th1.at(th[0]), t_phi.at(th[0] + th[1]), wg);
        let b2 = if local.b2.abs() > 1e-6 {
            local.b2
        } else {
            1e-6f64.copysign(local.b2)
        };
        Contact {
            b1: local.b1,
            b2_raw: local.b2,
            b2,
            xi: -local.b1 / b2,
            // f_n = Q·(n·e_a) − F_t·(n·e_n), as TaskGeometry::contact_force_n
            f_n: tip_force_n[0] * local.n_ea - tip_force_n[1] * local.n_en,
        }
    }

    /// The motion row of eq. (53): `u1 = kp1·e1 + kd1·ė1 (+ ki1·∫e1) − k_w·ẇ_E`, with
    /// `e1 = ν1d − θ1` and the learning error `ε1 = kp1·e1 + kd1·ė1` of eqs. (26)–(28).
    #[inline(always)]
    fn motion_row(&mut self, t: f64, dt: f64, r: &Reading, applied: bool) -> MotionRow {
        let g = &self.gains;
        let (th, thd) = (r.theta_rad, r.dtheta_rad_per_s);
        let [nu1d, dnu1d, ddnu1d] = self
            .reference
            .motion_from(self.trig[0].at(self.reference.phase_rad(t)));
        let e1 = nu1d - th[0];
        let de1 = dnu1d - thd[0];
        let eps1 = g.kp_n_m_per_rad * e1 + g.kd_n_m_s_per_rad * de1;
        if applied {
            self.int_e1 += e1 * dt;
        }
        let u1 = eps1 + g.ki_n_m_per_rad_s * self.int_e1
            - g.deflection_rate_gain_n_m_s_per_m * self.w_rate_m_per_s;
        MotionRow {
            nu1d,
            dnu1d,
            ddnu1d,
            e1,
            de1,
            eps1,
            u1,
        }
    }

    /// The force row of eq. (53), in N·m rather than the printed bare `e_λ` (eq. (52)):
    /// `u2 = b2·(f_d − c_n·Ω̇ + kf·e_f + kif·∫e_f)`, where `b2·f_d` is the static torque of
    /// eq. (17) and `ε2 = b2·(kf·e_f + kif·∫e_f)` is N2's learning error.
    #[inline(always)]
    fn force_row(
        &mut self,
        t: f64,
        dt: f64,
        c: &Contact,
        thd: [f64; 2],
        plausible: bool,
        applied: bool,
    ) -> ForceRow {
        let g = &self.gains;
        let f_d = self.reference.force(t);
        let e_f = f_d - c.f_n;
        let lim = g.force_integral_limit_n;
        if applied {
            let ef = if g.force_error_filter_s > 0.0 {
                self.ef_slow_n += (e_f - self.ef_slow_n) * dt / (g.force_error_filter_s + dt);
                self.ef_slow_n
            } else {
                e_f
            };
            self.int_ef = (self.int_ef + g.force_integral_per_s * ef * dt).clamp(-lim, lim);
        }
        let eps2 = c.b2 * (g.force_gain * e_f + self.int_ef);
        let normal_rate = c.b1 * thd[0] + c.b2_raw * thd[1];
        if g.normal_damping_filter_s == 0.0 {
            self.normal_rate_m_per_s = normal_rate;
        } else if plausible {
            self.normal_rate_m_per_s +=
                (normal_rate - self.normal_rate_m_per_s) * dt / (g.normal_damping_filter_s + dt);
        }
        let u2 = c.b2 * (f_d - g.normal_damping_n_s_per_m * self.normal_rate_m_per_s) + eps2;
        ForceRow { f_d, e_f, eps2, u2 }
    }

    /// Joint 2's desired angle `Ψ(ν1d)` of eqs. (11)–(13) (NaN where the surface is out of
    /// reach).
    #[inline(always)]
    fn desired_theta2(&mut self, nu1d: f64, wg: f64) -> f64 {
        let asin_psi = &mut self.asin_psi;
        self.geometry
            .psi_from(nu1d, self.trig[3].at(nu1d), wg, self.alpha_rad, |s| {
                asin_psi.at(s)
            })
            .unwrap_or(f64::NAN)
    }

    /// The networks' terms (`rnn` only): N1 on the motion row, N2 on the force row, their
    /// outputs by eqs. (30)–(32), then, on an applied interval, one feedback-error learning
    /// step each on `E_i = ε_i²/2` (eqs. (29), (33)–(36)). Returns the outputs, N·m, and the
    /// learning rates used.
    #[inline(always)]
    fn networks_terms(
        &mut self,
        r: &Reading,
        mo: &MotionRow,
        th2d: f64,
        eps: [f64; 2],
        applied: bool,
    ) -> Option<([f64; 2], [[f64; 3]; 2])> {
        let n = self.networks.as_mut()?;
        let (th, thd) = (r.theta_rad, r.dtheta_rad_per_s);
        // with the observer's rates the networks get no acceleration: its derivative (or the
        // observer's own α̂) is the encoder's quantum scaled by ~ω_o², and the input buys
        // nothing measurable (docs/control.md, "Rates for quantised angles")
        let acc = if self.observers.is_some() {
            [0.0; 2]
        } else {
            self.accel
        };
        let xs = if n.desired_inputs {
            [[mo.nu1d, mo.dnu1d, mo.ddnu1d], [finite(th2d), 0.0, 0.0]]
        } else {
            [[th[0], thd[0], acc[0]], [th[1], thd[1], acc[1]]]
        };
        let scale = if applied {
            normalised_rate(
                &n.normalisation,
                self.normalising_gains,
                eps,
                &mut self.eps_slow,
                &mut self.eps_fast_power,
            )
        } else {
            [1.0; 2]
        };
        let mut n_out = [0.0; 2];
        let mut alpha = [[0.0; 3]; 2];
        for i in 0..2 {
            let x = [
                xs[i][0] * n.input_scale[0],
                xs[i][1] * n.input_scale[1],
                xs[i][2] * n.input_scale[2],
            ];
            n_out[i] = n.nets[i].forward(x);
            alpha[i] = if applied {
                n.nets[i].learn_scaled(eps[i], &n.rates, scale[i])
            } else {
                n.nets[i].rates(&n.rates)
            };
        }
        Some((n_out, alpha))
    }
}

/// `τ = T_r⁻ᵀ·u` of eq. (53), given as `tau`, saturated to `±limit`; 0 for a non-finite torque.
#[inline(always)]
fn saturated(mut tau: [f64; 2], limit_n_m: [f64; 2]) -> [f64; 2] {
    for i in 0..2 {
        let l = limit_n_m[i];
        tau[i] = if tau[i].is_finite() {
            tau[i].clamp(-l, l)
        } else {
            0.0
        };
    }
    tau
}

/// The step's reduced-order geometry (eqs. (14)–(17), (46)–(51)).
#[derive(Debug, Clone, Copy)]
struct Contact {
    /// `b1 = ∂Ω/∂θ1`, m.
    b1: f64,
    /// `b2 = ∂Ω/∂θ2` as computed, m.
    b2_raw: f64,
    /// `b2` kept at least 1e-6 m from zero (it divides), m.
    b2: f64,
    /// `ξ = −b1/b2`.
    xi: f64,
    /// The normal contact force, N.
    f_n: f64,
}

/// The motion row's signals (eq. (53), first row).
#[derive(Debug, Clone, Copy)]
struct MotionRow {
    /// `ν1d`, rad.
    nu1d: f64,
    /// `ν̇1d`, rad/s.
    dnu1d: f64,
    /// `ν̈1d`, rad/s².
    ddnu1d: f64,
    /// `e1 = ν1d − θ1`, rad.
    e1: f64,
    /// `ė1`, rad/s.
    de1: f64,
    /// N1's learning error `ε1`, N·m.
    eps1: f64,
    /// `u1` before the network, N·m.
    u1: f64,
}

/// The force row's signals (eq. (53), second row).
#[derive(Debug, Clone, Copy)]
struct ForceRow {
    /// `f_d`, N.
    f_d: f64,
    /// `e_f = f_d − f_n`, N.
    e_f: f64,
    /// N2's learning error `ε2`, N·m.
    eps2: f64,
    /// `u2` before the network, N·m.
    u2: f64,
}

/// Each network's `1/m²` of [`Normalisation`] after this step's learning errors `eps`
/// (updating the slow parts and the fast parts' powers). The filters are averages: they run at
/// the nominal period's gains `k` (`[high-pass, window]`), whatever the tick's jitter.
#[inline]
fn normalised_rate(
    c: &Normalisation,
    k: [f64; 2],
    eps: [f64; 2],
    slow: &mut [f64; 2],
    power: &mut [f64; 2],
) -> [f64; 2] {
    let mut out = [1.0; 2];
    for i in 0..2 {
        let t0 = c.torque_n_m[i];
        if t0 == f64::INFINITY {
            continue;
        }
        let e = finite(eps[i]);
        slow[i] += (e - slow[i]) * k[0];
        let f = e - slow[i];
        power[i] += (f * f - power[i]) * k[1];
        out[i] = (1.0 / (1.0 + power[i] / (t0 * t0))).max(c.floor[i]);
    }
    out
}

/// Intervals longer than this many control periods count as this long (filters, integrators).
const MAX_DT_PERIODS: f64 = 10.0;

/// The readings of one sample the law uses.
#[derive(Debug, Clone, Copy, Default)]
struct Reading {
    theta_rad: [f64; 2],
    dtheta_rad_per_s: [f64; 2],
    tip_deflection_m: f64,
    /// Axial, transverse, N.
    tip_force_n: [f64; 2],
}

/// `x` if finite, clamped to `±bound`; 0 for NaN.
#[inline]
fn within(x: f64, bound: f64) -> f64 {
    finite(x.clamp(-bound, bound))
}

#[inline]
fn within2(x: [f64; 2], bound: f64) -> [f64; 2] {
    [within(x[0], bound), within(x[1], bound)]
}

#[inline]
fn finite(x: f64) -> f64 {
    if x.is_finite() {
        x
    } else {
        0.0
    }
}
