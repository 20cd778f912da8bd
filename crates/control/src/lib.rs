//! Controllers of the two-link arm. Each is a pure, allocation-free `step` from a
//! [`Measurement`] to a [`TorqueCommand`]; none knows whether the arm is emulated or real.
//!
//! - [`open_loop`]: a piecewise-constant torque schedule.
//! - [`pd_hold`]: joint PD to a fixed pose.
#![deny(missing_docs)]

pub mod open_loop;
pub mod pd_hold;

pub use flexhil_signals::{Measurement, TorqueCommand};

/// A controller of the arm.
pub trait Controller {
    /// The torque to apply from `m.t_s` until the next sample. Must not allocate, lock, log or
    /// panic, and must return finite torques for any input.
    fn step(&mut self, m: &Measurement) -> TorqueCommand;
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
}

impl Controller for AnyController {
    #[inline]
    fn step(&mut self, m: &Measurement) -> TorqueCommand {
        let cmd = match self {
            AnyController::OpenLoop(c) => c.step(m),
            AnyController::PdHold(c) => c.step(m),
        };
        finite(cmd)
    }
}

/// Replace any non-finite torque by zero (the last line of defence on the RT path).
#[inline]
pub fn finite(mut cmd: TorqueCommand) -> TorqueCommand {
    for t in &mut cmd.tau_n_m {
        if !t.is_finite() {
            *t = 0.0;
        }
    }
    cmd
}
