//! Range checks: the first value out of range is reported with its key and what is allowed.

use crate::config::limits::{limit, Violation};
use crate::config::schema::*;
use flexhil_plant::contact::{ContactGeometry, ForceModel, Surface};

type Check = Result<(), Violation>;

fn bad(key: &str, value: impl std::fmt::Debug, allowed: &str) -> Violation {
    Violation::new(key, value, allowed.to_string())
}

/// The number `v` of `key` against its row of the table of limits.
fn number(key: &str, v: f64) -> Check {
    limit(key).check(v)
}

/// Each number of the list `key` against its row.
fn each(key: &str, v: &[f64]) -> Check {
    limit(key).check_each(key, v)
}

/// The whole number `n` of `key` against its row.
fn count<N: TryInto<u64> + Copy + std::fmt::Debug>(key: &str, n: N) -> Check {
    limit(key).check_count(key, n)
}

impl Scenario {
    /// Check every value against its allowed range (the table of limits, [`crate::config::limits`]),
    /// and the values that must agree with one another; the first refused is reported.
    pub fn validate(&self) -> Result<(), Violation> {
        self.validate_plant()?;
        self.validate_contact()?;
        self.validate_sensors()?;
        self.validate_timing()?;
        self.validate_hil()?;
        self.validate_shadow()?;
        self.validate_initial()?;
        self.validate_controller()
    }

    /// `[plant]`: the arm's dimensions, masses, friction and limits.
    fn validate_plant(&self) -> Check {
        let p = &self.plant;
        count("plant.modes", p.modes)?;
        number("plant.l1_m", p.l1_m)?;
        number("plant.l2_m", p.l2_m)?;
        number("plant.rho_kg_per_m", p.rho_kg_per_m)?;
        number("plant.ei_n_m2", p.ei_n_m2)?;
        number("plant.j1_kg_m2", p.j1_kg_m2)?;
        number("plant.mh_kg", p.mh_kg)?;
        number("plant.jh_kg_m2", p.jh_kg_m2)?;
        number("plant.m2_kg", p.m2_kg)?;
        each(
            "plant.joint_friction_n_m_s_per_rad",
            &p.joint_friction_n_m_s_per_rad,
        )?;
        number("plant.modal_damping_ratio", p.modal_damping_ratio)?;
        each("plant.torque_limit_n_m", &p.torque_limit_n_m)?;
        number("plant.max_tip_deflection_ratio", p.max_tip_deflection_ratio)
    }

    /// `[contact]`: a surface with a normal, the compliant wall's stiffness where it is one,
    /// and how far the model may be left.
    fn validate_contact(&self) -> Check {
        let c = &self.contact;
        number("contact.a", c.a)?;
        number("contact.b", c.b)?;
        number("contact.c_m", c.c_m)?;
        if Surface::new(c.a, c.b, c.c_m).is_none() {
            return Err(bad(
                "contact.a, contact.b",
                (c.a, c.b),
                "allowed: a nonzero normal (a, b)",
            ));
        }
        if c.model == ContactKind::Compliant {
            number("contact.stiffness_n_per_m", c.stiffness_n_per_m)?;
            number("contact.damping_n_s_per_m", c.damping_n_s_per_m)?;
        }
        number("contact.max_constraint_drift_m", c.max_constraint_drift_m)?;
        number("contact.max_penetration_m", c.max_penetration_m)
    }

    /// `[sensors]`: each channel's noise, bias and quantum, the velocity filter's window.
    fn validate_sensors(&self) -> Check {
        let s = &self.sensors;
        for (name, ch) in [
            ("angle_rad", &s.angle_rad),
            ("velocity_rad_per_s", &s.velocity_rad_per_s),
            ("deflection_m", &s.deflection_m),
            ("force_n", &s.force_n),
        ] {
            let key = |field: &str| format!("sensors.{name}.{field}");
            limit("sensors.*.noise_std").check_as(&key("noise_std"), ch.noise_std)?;
            limit("sensors.*.bias").check_as(&key("bias"), ch.bias)?;
            limit("sensors.*.quantum").check_as(&key("quantum"), ch.quantum)?;
        }
        count("sensors.velocity_window_ticks", s.velocity_window_ticks)
    }

    /// `[timing]`, `[run]` and `[limits]`: the period, the integrator's step, the command's
    /// delay, the run's length and the divergence bounds.
    fn validate_timing(&self) -> Check {
        let t = &self.timing;
        number("timing.control_period_s", t.control_period_s)?;
        number("timing.max_step_s", t.max_step_s)?;
        count("timing.command_delay_ticks", t.command_delay_ticks)?;
        number("run.duration_s", self.run.duration_s)?;
        number("limits.force_error_n", self.limits.force_error_n)?;
        number("limits.joint_error_rad", self.limits.joint_error_rad)?;
        number("limits.settle_s", self.limits.settle_s)
    }

    /// `[hil]`: the start-up, the deadline policy, the driver's command, restarts, the
    /// controller's wait, the watchdog, the recorder, each process's real-time options.
    fn validate_hil(&self) -> Check {
        let h = &self.hil;
        count("hil.activation_ticks", h.activation_ticks)?;
        count("hil.deadline.hold_ticks", h.deadline.hold_ticks)?;
        if h.driver.first().is_some_and(|p| p.trim().is_empty()) {
            return Err(bad(
                "hil.driver",
                format!("{:?}", h.driver),
                "allowed: [] (plant-emulator) or [\"program\", \"arg\", ...]",
            ));
        }
        count("hil.restart.max_restarts", h.restart.max_restarts)?;
        count("hil.restart.checkpoint_ms", h.restart.checkpoint_ms)?;
        count(
            "hil.controller_wait.spin_window_us",
            h.controller_wait.spin_window_us,
        )?;
        count("hil.watchdog_ms", h.watchdog_ms)?;
        count("hil.recorder_flush_ms", h.recorder_flush_ms)?;
        for (name, o) in [
            ("plant_rt", &h.plant_rt),
            ("controller_rt", &h.controller_rt),
            ("recorder_rt", &h.recorder_rt),
        ] {
            if let Some(c) = o.cpu {
                limit("hil.*.cpu").check_count(&format!("hil.{name}.cpu"), c)?;
            }
            if let Some(p) = o.fifo_priority {
                limit("hil.*.fifo_priority")
                    .check_count(&format!("hil.{name}.fifo_priority"), p)?;
            }
        }
        Ok(())
    }

    /// `[shadow]`: a horizon of at least one control period, the validity bounds.
    fn validate_shadow(&self) -> Check {
        let sh = &self.shadow;
        let period = self.timing.control_period_s;
        if !crate::config::limits::admits_horizon(sh.horizon_s, period) {
            return Err(bad(
                "shadow.horizon_s",
                sh.horizon_s,
                &format!(
                    "allowed: one control period ({period} s) to {} s",
                    crate::config::limits::MAX_HORIZON_S
                ),
            ));
        }
        number("shadow.valid.theta_rad", sh.valid.theta_rad)?;
        number("shadow.valid.dtheta_rad_per_s", sh.valid.dtheta_rad_per_s)?;
        number("shadow.valid.tip_deflection_m", sh.valid.tip_deflection_m)?;
        number("shadow.valid.tip_force_n", sh.valid.tip_force_n)
    }

    /// `[initial]`: on the surface within the arm's reach, or a free state of the plant's size.
    fn validate_initial(&self) -> Check {
        let i = &self.initial;
        match i.kind {
            InitialKind::OnSurface => {
                number("initial.theta1_rad", i.theta1_rad)?;
                number("initial.dtheta1_rad_per_s", i.dtheta1_rad_per_s)?;
                number("initial.static_force_n", i.static_force_n)?;
                if self.contact.model == ContactKind::None {
                    return Err(bad(
                        "initial.kind",
                        "on_surface",
                        "allowed with contact.model = \"none\": \"free\"",
                    ));
                }
                let g = ContactGeometry {
                    l1_m: self.plant.l1_m,
                    l2_m: self.plant.l2_m,
                    surface: self.surface(),
                    force_model: ForceModel::Paper,
                };
                if g.psi(i.theta1_rad).is_none() {
                    return Err(bad(
                        "initial.theta1_rad",
                        i.theta1_rad,
                        &format!("the surface is out of the arm's reach there; {}", reach(&g)),
                    ));
                }
            }
            InitialKind::Free => {
                each("initial.theta_rad", &i.theta_rad)?;
                each("initial.dtheta_rad_per_s", &i.dtheta_rad_per_s)?;
                each("initial.q_m", &i.q_m)?;
                each("initial.dq_m_per_s", &i.dq_m_per_s)?;
                let n = self.plant.modes;
                for (key, v) in [
                    ("initial.q_m", &i.q_m),
                    ("initial.dq_m_per_s", &i.dq_m_per_s),
                ] {
                    if v.len() != n {
                        return Err(bad(key, v, &format!("allowed: {n} entries (plant.modes)")));
                    }
                }
            }
        }
        Ok(())
    }

    /// The reference and the law: the trajectory within reach, the gains of the hybrid law,
    /// the networks, and what the chosen kind of controller needs.
    fn validate_controller(&self) -> Check {
        self.validate_reference()?;
        self.validate_hybrid()?;
        self.validate_rnn()?;
        match self.controller.kind {
            ControllerKind::Rnn | ControllerKind::Pid => self.validate_force_loop(),
            ControllerKind::OpenLoop => self.validate_open_loop(),
            ControllerKind::PdHold => self.validate_pd_hold(),
        }
    }

    /// `[reference]`: finite, and `offset ± amplitude` where the arm reaches the surface.
    fn validate_reference(&self) -> Check {
        let r = &self.reference;
        number("reference.offset_rad", r.offset_rad)?;
        number("reference.amplitude_rad", r.amplitude_rad)?;
        number("reference.frequency_hz", r.frequency_hz)?;
        number("reference.force_n", r.force_n)?;
        number("reference.force_ramp_s", r.force_ramp_s)?;
        number("reference.force_initial_n", r.force_initial_n)?;
        let task = self.task();
        for th1 in [
            r.offset_rad - r.amplitude_rad.abs(),
            r.offset_rad + r.amplitude_rad.abs(),
        ] {
            if task.psi(th1, 0.0).is_none() {
                let allowed = match task.reach_rad() {
                    Some([lo, hi]) => format!(
                        "the trajectory leaves the arm's reach at theta1 = {th1:.3} rad; allowed: offset ± amplitude within [{lo:.3}, {hi:.3}] rad"
                    ),
                    None => "the surface is out of reach everywhere".to_string(),
                };
                return Err(bad(
                    "reference.offset_rad, reference.amplitude_rad",
                    (r.offset_rad, r.amplitude_rad),
                    &allowed,
                ));
            }
        }
        Ok(())
    }

    /// `[controller.hybrid]`: the gains of the law (24), its filters and torque limit.
    fn validate_hybrid(&self) -> Check {
        let h = &self.controller.hybrid;
        let key = |field: &str| format!("controller.hybrid.{field}");
        for (field, v) in [
            ("kp_n_m_per_rad", h.kp_n_m_per_rad),
            ("kd_n_m_s_per_rad", h.kd_n_m_s_per_rad),
            ("ki_n_m_per_rad_s", h.ki_n_m_per_rad_s),
            ("force_gain", h.force_gain),
            ("force_integral_per_s", h.force_integral_per_s),
            ("force_integral_limit_n", h.force_integral_limit_n),
            (
                "deflection_rate_gain_n_m_s_per_m",
                h.deflection_rate_gain_n_m_s_per_m,
            ),
            ("normal_damping_n_s_per_m", h.normal_damping_n_s_per_m),
            ("derivative_filter_s", h.derivative_filter_s),
            (
                "rate_observer_bandwidth_rad_per_s",
                h.rate_observer_bandwidth_rad_per_s,
            ),
        ] {
            number(&key(field), v)?;
        }
        each("controller.hybrid.torque_limit_n_m", &h.torque_limit_n_m)
    }

    /// `[controller.rnn]`: the networks' size, learning rate and output normalisation.
    fn validate_rnn(&self) -> Check {
        let n = &self.controller.rnn;
        count("controller.rnn.hidden_units", n.hidden_units)?;
        number("controller.rnn.init_scale", n.init_scale)?;
        number(
            "controller.rnn.learning_rate_fraction",
            n.learning_rate_fraction,
        )?;
        number("controller.rnn.learning_rate_cap", n.learning_rate_cap)?;
        each("controller.rnn.input_scale", &n.input_scale)?;
        each("controller.rnn.max_gain", &n.max_gain[0])?;
        each("controller.rnn.max_gain", &n.max_gain[1])?;
        number("controller.rnn.max_output_n_m", n.max_output_n_m)?;
        each(
            "controller.rnn.normalising_torque_n_m",
            &n.normalising_torque_n_m,
        )?;
        number(
            "controller.rnn.normalising_highpass_s",
            n.normalising_highpass_s,
        )?;
        number(
            "controller.rnn.normalising_window_s",
            n.normalising_window_s,
        )?;
        for f in n.normalising_floor {
            number("controller.rnn.normalising_floor", f)?;
        }
        Ok(())
    }

    /// `[controller.open_loop]`: at most as many entries as the law holds, finite, in order.
    fn validate_open_loop(&self) -> Check {
        let s = &self.controller.open_loop.schedule;
        let rows = limit("controller.open_loop.schedule");
        if !rows.admits(s.len() as f64) {
            return Err(bad(
                "controller.open_loop.schedule",
                format!("{} entries", s.len()),
                &rows.allowed(),
            ));
        }
        for (k, e) in s.iter().enumerate() {
            let key = |field: &str| format!("controller.open_loop.schedule[{k}].{field}");
            limit("controller.open_loop.schedule[*].t_s").check_as(&key("t_s"), e.t_s)?;
            limit("controller.open_loop.schedule[*].tau_n_m")
                .check_each(&key("tau_n_m"), &e.tau_n_m)?;
            if k > 0 && e.t_s < s[k - 1].t_s {
                return Err(bad(
                    &key("t_s"),
                    e.t_s,
                    "allowed: start times in increasing order",
                ));
            }
        }
        Ok(())
    }

    /// `[controller.pd_hold]`: a finite pose to hold and gains ≥ 0.
    fn validate_pd_hold(&self) -> Check {
        let p = &self.controller.pd_hold;
        if let Some(th) = p.theta_rad {
            each("controller.pd_hold.theta_rad", &th)?;
        }
        each("controller.pd_hold.kp_n_m_per_rad", &p.kp_n_m_per_rad)?;
        each("controller.pd_hold.kd_n_m_s_per_rad", &p.kd_n_m_s_per_rad)
    }
}

impl Scenario {
    /// Force feedback from the tip's sensor with the `physical` force model is refused: the
    /// sensor then sits at the far end of the flexible link (non-collocated), and every force
    /// gain tried destabilised the constrained mode (`docs/control.md`).
    fn validate_force_loop(&self) -> Check {
        let h = &self.controller.hybrid;
        if self.contact.force_model != ForceModelKind::Physical || h.noncollocated_force_feedback {
            return Ok(());
        }
        let allowed = "unsupported with contact.force_model = \"physical\": the tip's force \
            sensor is at the far end of the flexible link (non-collocated) and force feedback \
            from it destabilises the constrained mode; allowed: 0 (the feed-forward b2·f_d of \
            config/physical.toml), or controller.hybrid.noncollocated_force_feedback = true \
            to try it anyway";
        if h.force_integral_per_s != 0.0 {
            return Err(bad(
                "controller.hybrid.force_integral_per_s",
                h.force_integral_per_s,
                allowed,
            ));
        }
        if h.force_gain != 0.0 {
            return Err(bad("controller.hybrid.force_gain", h.force_gain, allowed));
        }
        Ok(())
    }
}

/// "allowed: theta1 in about [lo, hi] rad".
pub(crate) fn reach(g: &ContactGeometry) -> String {
    match g.task().reach_rad() {
        Some([lo, hi]) => format!("allowed: theta1 in about [{lo:.3}, {hi:.3}] rad"),
        None => "the surface is out of reach for every theta1".to_string(),
    }
}
