//! Controllers of the two-link arm. Each is a pure, allocation-free `step` from a
//! [`Measurement`] to a [`TorqueCommand`]; none knows whether the arm is emulated or real.
//!
//! - [`hybrid`]: the paper's composite position/force law, with a diagonal RNN per joint
//!   ([`rnn`], the learning rule) or as the PID baseline.
//! - [`open_loop`]: a piecewise-constant torque schedule.
//! - [`pd_hold`]: joint PD to a fixed pose.
//!
//! A controller answers one sample with one torque, and keeps its state from one to the next:
//!
//! ```
//! use flexhil_control::pd_hold::PdHold;
//! use flexhil_control::{Controller, Measurement};
//!
//! // hold the pose of the first sample: τ = Kp·(θ* − θ) − Kd·θ̇
//! let mut c = PdHold {
//!     theta_rad: None,
//!     kp_n_m_per_rad: [100.0, 50.0],
//!     kd_n_m_s_per_rad: [10.0, 5.0],
//!     feedforward_n_m: [0.0; 2],
//! };
//! let at = |theta_rad, dtheta_rad_per_s| Measurement {
//!     theta_rad,
//!     dtheta_rad_per_s,
//!     ..Measurement::default()
//! };
//! assert_eq!(c.step(&at([0.4, 1.0], [0.0; 2])).tau_n_m, [0.0, 0.0]);
//! // 0.01 rad below the held pose and moving away from it at 0.1 rad/s: both terms push back
//! let tau = c.step(&at([0.39, 1.0], [-0.1, 0.0])).tau_n_m;
//! assert!((tau[0] - (100.0 * 0.01 + 10.0 * 0.1)).abs() < 1e-12);
//! assert_eq!(tau[1], 0.0);
//! ```
#![deny(missing_docs)]

pub mod hybrid;
pub mod open_loop;
pub mod pd_hold;
pub mod rates;
pub mod rnn;
pub mod weights;

pub use flexhil_core::signals::{CommandOutcome, Measurement, TorqueCommand};

/// A controller of the arm.
pub trait Controller {
    /// The torque to apply from `m.t_s` until the next sample. Must not allocate, lock, log or
    /// panic, and must return finite torques for any input.
    fn step(&mut self, m: &Measurement) -> TorqueCommand;

    /// What the last step computed (zeros for controllers without internals).
    fn telemetry(&self) -> Telemetry {
        Telemetry::default()
    }
}

/// The controller's internals at one step, for recording and reports.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Telemetry {
    /// Time of the step, s.
    pub t_s: f64,
    /// Joint errors `[ν1d − θ1, Ψ(ν1d) − θ2]`, rad.
    pub e_rad: [f64; 2],
    /// Joint-1 rate error, rad/s (joint 2: 0).
    pub de_rad_per_s: [f64; 2],
    /// `ν1d`, rad.
    pub nu1d_rad: f64,
    /// `f_d`, N.
    pub force_desired_n: f64,
    /// `f_n` estimated from the tip force sensor, N.
    pub force_estimate_n: f64,
    /// `f_d − f_n`, N.
    pub force_error_n: f64,
    /// `N1`, `N2`, N·m.
    pub network_output_n_m: [f64; 2],
    /// `ε1`, `ε2`: the feedback torques the networks learn from, N·m.
    pub learning_error_n_m: [f64; 2],
    /// `[α1, α2, α3]` used by each network.
    pub learning_rate: [[f64; 3]; 2],
    /// `ξ = dΨ/dν1`.
    pub xi: f64,
}

/// Every controller kind, for static dispatch on the real-time path. Variants stay inline
/// (no `Box`): a controller is built once and never touches the heap afterwards.
#[derive(Debug, Clone)]
#[allow(clippy::large_enum_variant)]
pub enum AnyController {
    /// See [`open_loop::OpenLoop`].
    OpenLoop(open_loop::OpenLoop),
    /// See [`pd_hold::PdHold`].
    PdHold(pd_hold::PdHold),
    /// See [`hybrid::HybridLaw`] (`rnn` and `pid`).
    Hybrid(hybrid::HybridLaw),
}

impl Controller for AnyController {
    #[inline]
    fn step(&mut self, m: &Measurement) -> TorqueCommand {
        let cmd = match self {
            AnyController::OpenLoop(c) => c.step(m),
            AnyController::PdHold(c) => c.step(m),
            AnyController::Hybrid(c) => c.step(m),
        };
        finite(cmd)
    }

    fn telemetry(&self) -> Telemetry {
        match self {
            AnyController::Hybrid(c) => c.telemetry(),
            _ => Telemetry::default(),
        }
    }
}

impl AnyController {
    /// Set a live parameter ([`hybrid::HybridLaw::set_parameter`]); `false` for a law that
    /// has none (open loop, PD hold) or a code or value it refuses. No allocation.
    #[inline]
    pub fn set_parameter(&mut self, code: u32, value: f64) -> bool {
        match self {
            AnyController::Hybrid(c) => c.set_parameter(code, value),
            _ => false,
        }
    }
}

/// Replace any non-finite torque by zero (the last line of defence on the RT path).
///
/// ```
/// use flexhil_control::{finite, TorqueCommand};
///
/// let cmd = finite(TorqueCommand { tau_n_m: [f64::NAN, -2.5] });
/// assert_eq!(cmd.tau_n_m, [0.0, -2.5]);
/// ```
#[inline]
pub fn finite(mut cmd: TorqueCommand) -> TorqueCommand {
    for t in &mut cmd.tau_n_m {
        if !t.is_finite() {
            *t = 0.0;
        }
    }
    cmd
}
