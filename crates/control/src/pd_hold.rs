//! Joint PD to a fixed pose: `τ = Kp·(θ* − θ) − Kd·θ̇ + τ_ff`.

use crate::{Controller, Measurement, TorqueCommand};

/// Joint-space PD regulator with a constant feed-forward torque.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PdHold {
    /// Target pose `θ*`, rad; `None`: the pose of the first measurement, where the drive
    /// says the arm starts (the controller never asks the plant's model).
    pub theta_rad: Option<[f64; 2]>,
    /// Proportional gains, N·m/rad.
    pub kp_n_m_per_rad: [f64; 2],
    /// Derivative gains, N·m·s/rad.
    pub kd_n_m_s_per_rad: [f64; 2],
    /// Constant feed-forward (e.g. the torque that holds a static contact force), N·m.
    pub feedforward_n_m: [f64; 2],
}

impl Controller for PdHold {
    fn step(&mut self, m: &Measurement) -> TorqueCommand {
        let target = *self.theta_rad.get_or_insert(m.theta_rad);
        let mut tau = [0.0; 2];
        for (i, t) in tau.iter_mut().enumerate() {
            *t = self.kp_n_m_per_rad[i] * (target[i] - m.theta_rad[i])
                - self.kd_n_m_s_per_rad[i] * m.dtheta_rad_per_s[i]
                + self.feedforward_n_m[i];
        }
        TorqueCommand { tau_n_m: tau }
    }
}
