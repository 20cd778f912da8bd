//! Range checks: the first value out of range is reported with its key and what is allowed.

use crate::schema::*;
use flexhil_control::open_loop::MAX_ENTRIES;
use flexhil_plant::contact::{ContactGeometry, ForceModel, Surface};

/// A value out of range.
#[derive(Debug, Clone, PartialEq)]
pub struct Violation {
    /// Dotted key.
    pub key: String,
    /// The value as written.
    pub value: String,
    /// What is allowed.
    pub allowed: String,
}

type Check = Result<(), Violation>;

fn bad(key: &str, value: impl std::fmt::Debug, allowed: &str) -> Violation {
    Violation {
        key: key.to_string(),
        value: format!("{value:?}"),
        allowed: allowed.to_string(),
    }
}

fn positive(key: &str, v: f64) -> Check {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(bad(key, v, "allowed: a finite number > 0"))
    }
}

fn non_negative(key: &str, v: f64) -> Check {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(bad(key, v, "allowed: a finite number >= 0"))
    }
}

fn finite(key: &str, v: f64) -> Check {
    if v.is_finite() {
        Ok(())
    } else {
        Err(bad(key, v, "allowed: a finite number"))
    }
}

fn range(key: &str, v: f64, lo: f64, hi: f64) -> Check {
    if v.is_finite() && (lo..=hi).contains(&v) {
        Ok(())
    } else {
        Err(bad(key, v, &format!("allowed: {lo} to {hi}")))
    }
}

fn each(key: &str, v: &[f64], f: fn(&str, f64) -> Check) -> Check {
    for x in v {
        f(key, *x).map_err(|mut e| {
            e.value = format!("{v:?}");
            e
        })?;
    }
    Ok(())
}

impl Scenario {
    /// Check every value against its allowed range.
    pub fn validate(&self) -> Result<(), Violation> {
        let p = &self.plant;
        if !(1..=4).contains(&p.modes) {
            return Err(bad("plant.modes", p.modes, "allowed: 1 to 4"));
        }
        positive("plant.l1_m", p.l1_m)?;
        positive("plant.l2_m", p.l2_m)?;
        positive("plant.rho_kg_per_m", p.rho_kg_per_m)?;
        positive("plant.ei_n_m2", p.ei_n_m2)?;
        non_negative("plant.j1_kg_m2", p.j1_kg_m2)?;
        non_negative("plant.mh_kg", p.mh_kg)?;
        non_negative("plant.jh_kg_m2", p.jh_kg_m2)?;
        non_negative("plant.m2_kg", p.m2_kg)?;
        each(
            "plant.joint_friction_n_m_s_per_rad",
            &p.joint_friction_n_m_s_per_rad,
            non_negative,
        )?;
        range("plant.modal_damping_ratio", p.modal_damping_ratio, 0.0, 1.0)?;
        each("plant.torque_limit_n_m", &p.torque_limit_n_m, positive)?;
        positive("plant.max_tip_deflection_ratio", p.max_tip_deflection_ratio)?;

        let c = &self.contact;
        finite("contact.a", c.a)?;
        finite("contact.b", c.b)?;
        finite("contact.c_m", c.c_m)?;
        if Surface::new(c.a, c.b, c.c_m).is_none() {
            return Err(bad(
                "contact.a, contact.b",
                (c.a, c.b),
                "allowed: a nonzero normal (a, b)",
            ));
        }
        if c.model == ContactKind::Compliant {
            positive("contact.stiffness_n_per_m", c.stiffness_n_per_m)?;
            non_negative("contact.damping_n_s_per_m", c.damping_n_s_per_m)?;
        }
        positive("contact.max_constraint_drift_m", c.max_constraint_drift_m)?;
        positive("contact.max_penetration_m", c.max_penetration_m)?;

        let s = &self.sensors;
        for (name, ch) in [
            ("angle_rad", &s.angle_rad),
            ("velocity_rad_per_s", &s.velocity_rad_per_s),
            ("deflection_m", &s.deflection_m),
            ("force_n", &s.force_n),
        ] {
            non_negative(&format!("sensors.{name}.noise_std"), ch.noise_std)?;
            finite(&format!("sensors.{name}.bias"), ch.bias)?;
            non_negative(&format!("sensors.{name}.quantum"), ch.quantum)?;
        }
        if !(1..=flexhil_plant::sensors::MAX_VELOCITY_WINDOW).contains(&s.velocity_window_ticks) {
            return Err(bad(
                "sensors.velocity_window_ticks",
                s.velocity_window_ticks,
                "allowed: 1 to 64 samples",
            ));
        }

        let t = &self.timing;
        let period = &flexhil_rt::CONTROL_PERIOD_S;
        range(
            "timing.control_period_s",
            t.control_period_s,
            *period.start(),
            *period.end(),
        )?;
        range("timing.max_step_s", t.max_step_s, 1e-7, 0.01)?;
        if t.command_delay_ticks > flexhil_plant::MAX_COMMAND_DELAY_TICKS {
            return Err(bad(
                "timing.command_delay_ticks",
                t.command_delay_ticks,
                "allowed: 0 to 16 ticks",
            ));
        }
        positive("run.duration_s", self.run.duration_s)?;
        // bounded as `--duration` is: past a year a duration is a mistake (1e20 s never ends)
        range(
            "run.duration_s",
            self.run.duration_s,
            0.0,
            flexhil_rt::MAX_RUN_S,
        )?;
        positive("limits.force_error_n", self.limits.force_error_n)?;
        positive("limits.joint_error_rad", self.limits.joint_error_rad)?;

        let h = &self.hil;
        if !(1..=100_000).contains(&h.activation_ticks) {
            return Err(bad(
                "hil.activation_ticks",
                h.activation_ticks,
                "allowed: 1 to 100000",
            ));
        }
        if h.deadline.hold_ticks > 100_000 {
            return Err(bad(
                "hil.deadline.hold_ticks",
                h.deadline.hold_ticks,
                "allowed: 0 to 100000",
            ));
        }
        if h.driver.first().is_some_and(|p| p.trim().is_empty()) {
            return Err(bad(
                "hil.driver",
                format!("{:?}", h.driver),
                "allowed: [] (plant-emulator) or [\"program\", \"arg\", ...]",
            ));
        }
        if h.restart.max_restarts > 100 {
            return Err(bad(
                "hil.restart.max_restarts",
                h.restart.max_restarts,
                "allowed: 0 to 100",
            ));
        }
        if h.restart.checkpoint_ms != 0 && !(10..=3_600_000).contains(&h.restart.checkpoint_ms) {
            return Err(bad(
                "hil.restart.checkpoint_ms",
                h.restart.checkpoint_ms,
                "allowed: 0 (never) or 10 to 3600000",
            ));
        }
        if !(1..=1_000_000).contains(&h.controller_wait.spin_window_us) {
            return Err(bad(
                "hil.controller_wait.spin_window_us",
                h.controller_wait.spin_window_us,
                "allowed: 1 to 1000000",
            ));
        }
        if !(1..=10_000).contains(&h.watchdog_ms) {
            return Err(bad("hil.watchdog_ms", h.watchdog_ms, "allowed: 1 to 10000"));
        }
        if !(10..=10_000).contains(&h.recorder_flush_ms) {
            return Err(bad(
                "hil.recorder_flush_ms",
                h.recorder_flush_ms,
                "allowed: 10 to 10000",
            ));
        }
        for (name, o) in [
            ("plant_rt", &h.plant_rt),
            ("controller_rt", &h.controller_rt),
            ("recorder_rt", &h.recorder_rt),
        ] {
            if let Some(c) = o.cpu {
                if c >= flexhil_rt::MAX_CPUS {
                    return Err(bad(
                        &format!("hil.{name}.cpu"),
                        c,
                        "allowed: 0 to 1023 (a CPU number of this machine)",
                    ));
                }
            }
            if let Some(p) = o.fifo_priority {
                if !(1..=99).contains(&p) {
                    return Err(bad(
                        &format!("hil.{name}.fifo_priority"),
                        p,
                        "allowed: 1 to 99",
                    ));
                }
            }
        }
        let sh = &self.shadow;
        let period = self.timing.control_period_s;
        if !(sh.horizon_s.is_finite() && sh.horizon_s >= period && sh.horizon_s <= 3600.0) {
            return Err(bad(
                "shadow.horizon_s",
                sh.horizon_s,
                &format!("allowed: one control period ({period} s) to 3600 s"),
            ));
        }
        non_negative("shadow.valid.theta_rad", sh.valid.theta_rad)?;
        non_negative("shadow.valid.dtheta_rad_per_s", sh.valid.dtheta_rad_per_s)?;
        non_negative("shadow.valid.tip_deflection_m", sh.valid.tip_deflection_m)?;
        non_negative("shadow.valid.tip_force_n", sh.valid.tip_force_n)?;
        self.validate_initial()?;
        self.validate_controller()
    }

    fn validate_initial(&self) -> Check {
        let i = &self.initial;
        match i.kind {
            InitialKind::OnSurface => {
                finite("initial.theta1_rad", i.theta1_rad)?;
                finite("initial.dtheta1_rad_per_s", i.dtheta1_rad_per_s)?;
                finite("initial.static_force_n", i.static_force_n)?;
                non_negative("initial.static_force_n", i.static_force_n)?;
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
                each("initial.theta_rad", &i.theta_rad, finite)?;
                each("initial.dtheta_rad_per_s", &i.dtheta_rad_per_s, finite)?;
                each("initial.q_m", &i.q_m, finite)?;
                each("initial.dq_m_per_s", &i.dq_m_per_s, finite)?;
                let n = self.plant.modes;
                if i.q_m.len() != n {
                    return Err(bad(
                        "initial.q_m",
                        &i.q_m,
                        &format!("allowed: {n} entries (plant.modes)"),
                    ));
                }
                if i.dq_m_per_s.len() != n {
                    return Err(bad(
                        "initial.dq_m_per_s",
                        &i.dq_m_per_s,
                        &format!("allowed: {n} entries (plant.modes)"),
                    ));
                }
            }
        }
        Ok(())
    }

    fn validate_controller(&self) -> Check {
        let c = &self.controller;
        let r = &self.reference;
        finite("reference.offset_rad", r.offset_rad)?;
        finite("reference.amplitude_rad", r.amplitude_rad)?;
        non_negative("reference.frequency_hz", r.frequency_hz)?;
        non_negative("reference.force_n", r.force_n)?;
        non_negative("reference.force_ramp_s", r.force_ramp_s)?;
        non_negative("reference.force_initial_n", r.force_initial_n)?;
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
        let h = &c.hybrid;
        non_negative("controller.hybrid.kp_n_m_per_rad", h.kp_n_m_per_rad)?;
        non_negative("controller.hybrid.kd_n_m_s_per_rad", h.kd_n_m_s_per_rad)?;
        non_negative("controller.hybrid.ki_n_m_per_rad_s", h.ki_n_m_per_rad_s)?;
        range("controller.hybrid.force_gain", h.force_gain, 0.0, 0.9)?;
        non_negative(
            "controller.hybrid.force_integral_per_s",
            h.force_integral_per_s,
        )?;
        non_negative(
            "controller.hybrid.force_integral_limit_n",
            h.force_integral_limit_n,
        )?;
        non_negative(
            "controller.hybrid.deflection_rate_gain_n_m_s_per_m",
            h.deflection_rate_gain_n_m_s_per_m,
        )?;
        non_negative(
            "controller.hybrid.normal_damping_n_s_per_m",
            h.normal_damping_n_s_per_m,
        )?;
        non_negative(
            "controller.hybrid.derivative_filter_s",
            h.derivative_filter_s,
        )?;
        each(
            "controller.hybrid.torque_limit_n_m",
            &h.torque_limit_n_m,
            positive,
        )?;
        let n = &c.rnn;
        if !(1..=flexhil_control::rnn::MAX_HIDDEN).contains(&n.hidden_units) {
            return Err(bad(
                "controller.rnn.hidden_units",
                n.hidden_units,
                "allowed: 1 to 32",
            ));
        }
        non_negative("controller.rnn.init_scale", n.init_scale)?;
        if !(n.learning_rate_fraction > 0.0 && n.learning_rate_fraction < 1.0) {
            return Err(bad(
                "controller.rnn.learning_rate_fraction",
                n.learning_rate_fraction,
                "allowed: a fraction of the Theorem-1 bound, 0 < f < 1",
            ));
        }
        non_negative("controller.rnn.learning_rate_cap", n.learning_rate_cap)?;
        each("controller.rnn.input_scale", &n.input_scale, finite)?;
        each("controller.rnn.max_gain", &n.max_gain[0], positive)?;
        each("controller.rnn.max_gain", &n.max_gain[1], positive)?;
        positive("controller.rnn.max_output_n_m", n.max_output_n_m)?;
        each(
            "controller.rnn.normalising_torque_n_m",
            &n.normalising_torque_n_m,
            positive,
        )?;
        positive(
            "controller.rnn.normalising_highpass_s",
            n.normalising_highpass_s,
        )?;
        positive(
            "controller.rnn.normalising_window_s",
            n.normalising_window_s,
        )?;
        for f in n.normalising_floor {
            range("controller.rnn.normalising_floor", f, 0.0, 1.0)?;
        }
        match c.kind {
            ControllerKind::Rnn | ControllerKind::Pid => self.validate_force_loop()?,
            ControllerKind::OpenLoop => {
                let s = &c.open_loop.schedule;
                if s.len() > MAX_ENTRIES {
                    return Err(bad(
                        "controller.open_loop.schedule",
                        format!("{} entries", s.len()),
                        &format!("allowed: at most {MAX_ENTRIES} entries"),
                    ));
                }
                for (k, e) in s.iter().enumerate() {
                    finite(&format!("controller.open_loop.schedule[{k}].t_s"), e.t_s)?;
                    each(
                        &format!("controller.open_loop.schedule[{k}].tau_n_m"),
                        &e.tau_n_m,
                        finite,
                    )?;
                    if k > 0 && e.t_s < s[k - 1].t_s {
                        return Err(bad(
                            &format!("controller.open_loop.schedule[{k}].t_s"),
                            e.t_s,
                            "allowed: start times in increasing order",
                        ));
                    }
                }
            }
            ControllerKind::PdHold => {
                let p = &c.pd_hold;
                if let Some(th) = p.theta_rad {
                    each("controller.pd_hold.theta_rad", &th, finite)?;
                }
                each(
                    "controller.pd_hold.kp_n_m_per_rad",
                    &p.kp_n_m_per_rad,
                    non_negative,
                )?;
                each(
                    "controller.pd_hold.kd_n_m_s_per_rad",
                    &p.kd_n_m_s_per_rad,
                    non_negative,
                )?;
            }
        }
        Ok(())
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
