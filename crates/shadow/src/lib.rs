//! The shadow plant: the emulator's model run beside a drive, not in the loop.
//!
//! Each sensor sample of the drive is predicted by the model (`crates/plant`, the physics the
//! emulator runs) from the previous state under the torque the drive reports it applied: the
//! command answering the sample before (outcome *applied*), the last applied one (*held*), or
//! the safe action. The model starts from the drive's first active measurement (the held pose
//! before it) and is re-anchored on the measurement every horizon ([`Plant::anchor`]: the
//! measured coordinates set, the unmeasured modal state kept), so each residual —
//! measured − predicted — is the model's error over at most one horizon, not its drift since
//! t = 0. A drive that is the emulator with the same scenario gives residuals of exactly 0.
//!
//! [`Shadow`] is the predictor (no IPC, no allocation per sample), [`stats`] the residual
//! statistics and the "model valid" bound, [`replay`] the same over a recording (for
//! `flexhil identify` and the report), the `shadow` process is `flexhil_rig::shadow`.
//!
//! [`Plant::anchor`]: flexhil_plant::Plant::anchor
#![deny(missing_docs)]

pub mod replay;
pub mod stats;

use flexhil_core::deadline::SafeAction;
use flexhil_core::signals::{status, CommandOutcome, DriveState, Measurement};
use flexhil_plant::{AnyPlant, PlantError, Truth};
use flexhil_scenario::config::{Scenario, ShadowBounds};
use flexhil_wire::{shadow_status, SensorSample, ShadowSample, WIRE_VERSION};
pub use stats::{FieldSummary, ResidualStats, ShadowSummary, Signature};

/// One compared quantity of a sensor sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Field {
    /// Joint-1 angle.
    Theta1,
    /// Joint-2 angle.
    Theta2,
    /// Joint-1 velocity.
    Dtheta1,
    /// Joint-2 velocity.
    Dtheta2,
    /// Tip deflection `w_E`.
    TipDeflection,
    /// Tip force along `−e_a`.
    TipForceAxial,
    /// Tip force along `e_n`.
    TipForceTransverse,
}

impl Field {
    /// Every field, in the order of the tables.
    pub const ALL: [Field; 7] = [
        Field::Theta1,
        Field::Theta2,
        Field::Dtheta1,
        Field::Dtheta2,
        Field::TipDeflection,
        Field::TipForceAxial,
        Field::TipForceTransverse,
    ];

    /// Its key, with the unit (`theta1_rad`).
    pub fn key(self) -> &'static str {
        match self {
            Field::Theta1 => "theta1_rad",
            Field::Theta2 => "theta2_rad",
            Field::Dtheta1 => "dtheta1_rad_per_s",
            Field::Dtheta2 => "dtheta2_rad_per_s",
            Field::TipDeflection => "tip_deflection_m",
            Field::TipForceAxial => "tip_force_axial_n",
            Field::TipForceTransverse => "tip_force_transverse_n",
        }
    }

    /// Its name for people (`θ1`).
    pub fn label(self) -> &'static str {
        match self {
            Field::Theta1 => "θ1",
            Field::Theta2 => "θ2",
            Field::Dtheta1 => "θ1 rate",
            Field::Dtheta2 => "θ2 rate",
            Field::TipDeflection => "tip deflection",
            Field::TipForceAxial => "tip force, axial",
            Field::TipForceTransverse => "tip force, transverse",
        }
    }

    /// Its unit.
    pub fn unit(self) -> &'static str {
        match self {
            Field::Theta1 | Field::Theta2 => "rad",
            Field::Dtheta1 | Field::Dtheta2 => "rad/s",
            Field::TipDeflection => "m",
            Field::TipForceAxial | Field::TipForceTransverse => "N",
        }
    }

    /// The value a sensor sample measured.
    pub fn measured(self, s: &SensorSample) -> f64 {
        match self {
            Field::Theta1 => s.theta_rad[0],
            Field::Theta2 => s.theta_rad[1],
            Field::Dtheta1 => s.dtheta_rad_per_s[0],
            Field::Dtheta2 => s.dtheta_rad_per_s[1],
            Field::TipDeflection => s.tip_deflection_m,
            Field::TipForceAxial => s.tip_force_axial_n,
            Field::TipForceTransverse => s.tip_force_transverse_n,
        }
    }

    /// The value the model predicted.
    pub fn predicted(self, x: &ShadowSample) -> f64 {
        match self {
            Field::Theta1 => x.predicted_theta_rad[0],
            Field::Theta2 => x.predicted_theta_rad[1],
            Field::Dtheta1 => x.predicted_dtheta_rad_per_s[0],
            Field::Dtheta2 => x.predicted_dtheta_rad_per_s[1],
            Field::TipDeflection => x.predicted_tip_deflection_m,
            Field::TipForceAxial => x.predicted_tip_force_axial_n,
            Field::TipForceTransverse => x.predicted_tip_force_transverse_n,
        }
    }

    /// Measured − predicted.
    pub fn residual(self, x: &ShadowSample) -> f64 {
        match self {
            Field::Theta1 => x.residual_theta_rad[0],
            Field::Theta2 => x.residual_theta_rad[1],
            Field::Dtheta1 => x.residual_dtheta_rad_per_s[0],
            Field::Dtheta2 => x.residual_dtheta_rad_per_s[1],
            Field::TipDeflection => x.residual_tip_deflection_m,
            Field::TipForceAxial => x.residual_tip_force_axial_n,
            Field::TipForceTransverse => x.residual_tip_force_transverse_n,
        }
    }

    /// Its "model valid" bound (0: none).
    pub fn bound(self, b: &ShadowBounds) -> f64 {
        match self {
            Field::Theta1 | Field::Theta2 => b.theta_rad,
            Field::Dtheta1 | Field::Dtheta2 => b.dtheta_rad_per_s,
            Field::TipDeflection => b.tip_deflection_m,
            Field::TipForceAxial | Field::TipForceTransverse => b.tip_force_n,
        }
    }
}

/// How the shadow runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShadowOptions {
    /// Predicted samples per horizon (re-anchored after each).
    pub horizon_ticks: u32,
    /// The drive measures the tip deflection.
    pub deflection_measured: bool,
    /// The drive's safe action (what it applies after the hold).
    pub safe_action: SafeAction,
    /// The "model valid" bounds.
    pub bounds: ShadowBounds,
}

impl ShadowOptions {
    /// The scenario's `[shadow]` and `[hil.deadline]`.
    pub fn of(s: &Scenario) -> Self {
        let ticks = (s.shadow.horizon_s / s.timing.control_period_s).round();
        ShadowOptions {
            horizon_ticks: ticks.clamp(1.0, u32::MAX as f64) as u32,
            deflection_measured: s.shadow.deflection_measured,
            safe_action: s.hil.deadline.safe_action,
            bounds: s.shadow.valid,
        }
    }
}

/// The model beside the drive, sample by sample.
#[derive(Debug, Clone)]
pub struct Shadow {
    plant: AnyPlant,
    opts: ShadowOptions,
    prev: Option<SensorSample>,
    /// The torque of the last *applied* interval: what a held one repeats.
    last_applied_n_m: [f64; 2],
    /// Predicted samples since the last anchor.
    step: u32,
    horizon: u32,
    seq: u64,
    /// The next prediction starts a new horizon after a lost sample or command.
    restart: bool,
    /// The measurement the current horizon started from.
    horizon_start: Option<SensorSample>,
    /// Every interval of the current horizon so far was driven by the controller's command
    /// (outcome *applied*): only such horizons enter the residual's signature.
    horizon_applied: bool,
    /// Added to every anchoring measurement's `[θ1, θ2, θ̇1, θ̇2, w_E]` (zero but for
    /// `flexhil identify`, which measures how each horizon's residuals follow its start).
    anchor_shift: [f64; 5],
    /// Residual statistics of every prediction so far.
    pub stats: ResidualStats,
}

impl Shadow {
    /// The scenario's model in its initial state (the drive's held pose until it activates).
    pub fn new(s: &Scenario) -> Result<Self, PlantError> {
        let (arm, _) = flexhil_scenario::arm::build_arm(s)?;
        Ok(Self::with_plant(arm.plant, ShadowOptions::of(s)))
    }

    /// A shadow of `plant` (already in the drive's initial state).
    pub fn with_plant(plant: AnyPlant, opts: ShadowOptions) -> Self {
        Shadow {
            plant,
            opts,
            prev: None,
            last_applied_n_m: [0.0; 2],
            step: 0,
            horizon: 0,
            seq: 0,
            restart: false,
            horizon_start: None,
            horizon_applied: true,
            anchor_shift: [0.0; 5],
            stats: ResidualStats::new(opts),
        }
    }

    /// The modal state `[q_1..q_4, q̇_1..q̇_4]` of the model now (m, m/s; unused entries 0).
    pub fn modal_state(&self) -> [f64; 8] {
        let t = self.plant.truth();
        let mut m = [0.0; 8];
        m[..4].copy_from_slice(&t.q_m);
        m[4..].copy_from_slice(&t.dq_m_per_s);
        m
    }

    /// Set the model's modal state (as [`Shadow::modal_state`] gives it), the joints kept.
    pub fn set_modal_state(&mut self, m: &[f64; 8]) {
        let t = self.plant.truth();
        let n = t.n_modes;
        if self
            .plant
            .set_state(t.theta_rad, t.dtheta_rad_per_s, &m[..n], &m[4..4 + n])
            .is_ok()
        {
            self.plant.set_time_s(t.t_s);
        }
    }

    /// Shift every anchoring measurement by `[θ1 rad, θ2 rad, θ̇1 rad/s, θ̇2 rad/s, w_E m]`
    /// (the sensitivity of each horizon's prediction to its starting state).
    pub fn set_anchor_shift(&mut self, shift: [f64; 5]) {
        self.anchor_shift = shift;
    }

    /// The options.
    pub fn options(&self) -> &ShadowOptions {
        &self.opts
    }

    /// Set the model's state to a measurement's measured coordinates (finite ones only).
    fn anchor(&mut self, s: &SensorSample) {
        if Measurement::from(s).plausible() {
            let d = self.anchor_shift;
            let w = self
                .opts
                .deflection_measured
                .then_some(s.tip_deflection_m + d[4]);
            self.plant.anchor(
                [s.theta_rad[0] + d[0], s.theta_rad[1] + d[1]],
                [s.dtheta_rad_per_s[0] + d[2], s.dtheta_rad_per_s[1] + d[3]],
                w,
            );
        }
    }

    /// Start a new horizon at `s` (a lost sample or command before it).
    fn restart_at(&mut self, s: &SensorSample) {
        self.anchor(s);
        self.restart = true;
        self.step = 0;
        self.stats.restarts += 1;
    }

    /// The samples lost between `prev` and `s` before they reached the shadow: never
    /// predicted, and said so (a restart alone would hide how many).
    fn count_missed(&mut self, prev: Option<&SensorSample>, s: &SensorSample) {
        if let Some(p) = prev.filter(|p| s.seq > p.seq.wrapping_add(1)) {
            self.stats.missed += s.seq - p.seq - 1;
        }
    }

    /// Feed the drive's next sensor sample, in the order published, with the torque of the
    /// command that answered the sample before it (`None`: none was seen). Returns the
    /// prediction of an active sample that follows the previous one. No heap allocation.
    pub fn observe(
        &mut self,
        s: &SensorSample,
        answer_n_m: Option<[f64; 2]>,
    ) -> Option<ShadowSample> {
        let prev = self.prev.replace(*s);
        self.count_missed(prev.as_ref(), s);
        let active = DriveState::from_code(s.drive_state) == Some(DriveState::Active);
        let Some(prev) = prev.filter(|_| active) else {
            // inactive or in fault the brakes hold the arm: the model follows the measurement
            self.anchor(s);
            if active {
                self.restart = true;
            }
            return None;
        };
        if s.seq != prev.seq.wrapping_add(1) || s.t_mono_ns < prev.t_mono_ns {
            self.restart_at(s);
            return None;
        }
        let tau = match CommandOutcome::from_code(s.command) {
            Some(CommandOutcome::Applied) => match answer_n_m {
                Some(t) => {
                    self.last_applied_n_m = t;
                    t
                }
                None => {
                    self.restart_at(s);
                    return None;
                }
            },
            Some(CommandOutcome::Held) => self.last_applied_n_m,
            Some(CommandOutcome::SafeAction) => match self.opts.safe_action {
                SafeAction::ZeroTorque => [0.0; 2],
                SafeAction::HoldLast => self.last_applied_n_m,
            },
            _ => {
                self.restart_at(s);
                return None;
            }
        };
        // the drive's interval: the time between its two samples (the emulator integrates
        // exactly this, the same subtraction)
        let dt_s = s.t_mono_ns.saturating_sub(prev.t_mono_ns) as f64 * 1e-9;
        let flags = self.plant.advance(dt_s, tau);
        let truth = self.plant.truth();
        let mut x = self.predict(s, &truth);
        x.applied_torque_n_m = self.plant.applied_torque_n_m();
        if flags & status::NUMERICAL_FAULT != 0 {
            x.status |= shadow_status::NUMERICAL_FAULT;
        }
        if std::mem::take(&mut self.restart) {
            x.status |= shadow_status::RESTARTED;
            self.horizon += 1;
            self.step = 0;
        }
        if self.step == 0 {
            self.horizon_start = Some(prev);
            self.horizon_applied = true;
        }
        self.horizon_applied &= s.command == CommandOutcome::Applied as u32;
        self.step += 1;
        x.horizon_step = self.step;
        x.horizon = self.horizon;
        if self.stats.add(&x, s) {
            x.status |= shadow_status::OUT_OF_BOUND;
        }
        if self.step >= self.opts.horizon_ticks {
            if let (Some(h), true) = (self.horizon_start, self.horizon_applied) {
                self.stats.horizon_end(&h, s, &x);
            }
            self.anchor(s);
            x.status |= shadow_status::ANCHORED;
            self.step = 0;
            self.horizon += 1;
        }
        self.seq += 1;
        Some(x)
    }

    /// The shadow sample of the prediction `t` of `s` (residuals: measured − predicted).
    fn predict(&self, s: &SensorSample, t: &Truth) -> ShadowSample {
        let w_measured = self.opts.deflection_measured;
        ShadowSample {
            version: WIRE_VERSION,
            status: if w_measured {
                0
            } else {
                shadow_status::DEFLECTION_UNMEASURED
            },
            seq: self.seq,
            predicts_seq: s.seq,
            t_mono_ns: s.t_mono_ns,
            t_s: s.t_s,
            horizon_step: 0,
            horizon: 0,
            applied_torque_n_m: [0.0; 2],
            predicted_theta_rad: t.theta_rad,
            predicted_dtheta_rad_per_s: t.dtheta_rad_per_s,
            predicted_tip_deflection_m: t.tip_deflection_m,
            predicted_tip_force_axial_n: t.tip_force_axial_n,
            predicted_tip_force_transverse_n: t.tip_force_transverse_n,
            residual_theta_rad: [
                s.theta_rad[0] - t.theta_rad[0],
                s.theta_rad[1] - t.theta_rad[1],
            ],
            residual_dtheta_rad_per_s: [
                s.dtheta_rad_per_s[0] - t.dtheta_rad_per_s[0],
                s.dtheta_rad_per_s[1] - t.dtheta_rad_per_s[1],
            ],
            residual_tip_deflection_m: if w_measured {
                s.tip_deflection_m - t.tip_deflection_m
            } else {
                0.0
            },
            residual_tip_force_axial_n: s.tip_force_axial_n - t.tip_force_axial_n,
            residual_tip_force_transverse_n: s.tip_force_transverse_n - t.tip_force_transverse_n,
        }
    }

    /// The summary of every prediction so far.
    pub fn summary(&self, horizon_s: f64) -> ShadowSummary {
        self.stats.summary(horizon_s)
    }
}
