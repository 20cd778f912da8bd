//! The scenario schema. Defaults are the paper's set-up (Table I, `X + Y = 1`, rigid contact,
//! the `paper` force model); `config/default.toml` spells every one of them out.

use flexhil_core::kinematics::TaskGeometry;
use flexhil_core::task::{HybridGains, Reference};
use flexhil_plant::contact::Surface;
use flexhil_plant::sensors::ChannelSpec;
use flexhil_plant::ArmParams;
use serde::{Deserialize, Serialize};

/// A whole scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Scenario {
    /// Bodies of the arm.
    pub plant: PlantSection,
    /// The surface and how it reacts.
    pub contact: ContactSection,
    /// Sensor imperfections.
    pub sensors: SensorsSection,
    /// Initial state.
    pub initial: InitialSection,
    /// Desired motion and force.
    pub reference: Reference,
    /// The controller.
    pub controller: ControllerSection,
    /// Control period and integrator.
    pub timing: TimingSection,
    /// Run length.
    pub run: RunSection,
    /// Bounds on the tracking errors: beyond them a run is a fault, not figures of merit.
    pub limits: LimitsSection,
    /// The HIL process set: deadlines, watchdog, real-time options.
    pub hil: HilSection,
    /// The shadow plant: the model run beside the drive, its residuals and their bound.
    pub shadow: ShadowSection,
}

/// `[shadow]`: the emulator's plant run beside the drive (`flexhil run --shadow`), fed the
/// torque the drive applied and re-anchored on its measurement every horizon.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ShadowSection {
    /// Run the shadow plant (`flexhil run --shadow` sets it).
    pub enabled: bool,
    /// Re-anchor the model on the measurement this often, s: each residual is the model's
    /// error over at most one horizon, not its drift since the start.
    pub horizon_s: f64,
    /// The drive measures the tip deflection (false: a drive without strain gauges; its
    /// deflection is neither compared nor anchored).
    pub deflection_measured: bool,
    /// The "model valid" bounds of |residual|: one exceeded is a fault of the run (exit 3).
    pub valid: ShadowBounds,
}

impl Default for ShadowSection {
    fn default() -> Self {
        ShadowSection {
            enabled: false,
            horizon_s: 0.1,
            deflection_measured: true,
            valid: ShadowBounds::default(),
        }
    }
}

/// `[shadow.valid]`: the largest |measured − predicted| the model is trusted with; 0: no bound.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct ShadowBounds {
    /// Joint angles, rad.
    pub theta_rad: f64,
    /// Joint velocities, rad/s.
    pub dtheta_rad_per_s: f64,
    /// Tip deflection, m.
    pub tip_deflection_m: f64,
    /// Tip force components, N.
    pub tip_force_n: f64,
}

/// `[limits]`: the verdict of a run (offline and HIL). A run whose force or joint error goes
/// beyond these after the settling window (from 1 s, or the end of the force ramp) has
/// diverged: its summary names the fault and its time instead of presenting figures of merit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LimitsSection {
    /// Largest `|f_d − f_n|`, N.
    pub force_error_n: f64,
    /// Largest `|e1|` (the position along the surface), rad; `|e2|` too on a run without a
    /// surface (with one, e2 holds the wall's static give: the force loop's business).
    pub joint_error_rad: f64,
    /// After each activation, re-activation and recovery from the safe action, the errors
    /// are judged only once this long has passed (the first window also waits for the force
    /// ramp's end), s: the loop's time to settle.
    pub settle_s: f64,
}

impl Default for LimitsSection {
    fn default() -> Self {
        LimitsSection {
            force_error_n: 5.0,
            joint_error_rad: 0.05,
            settle_s: 1.0,
        }
    }
}

/// `[hil]`: the process set of `flexhil run`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HilSection {
    /// The driver process in the emulator's place: the program and its own arguments (the
    /// launcher appends `--domain D --config F --out DIR --duration S [--no-rt]`, see
    /// `docs/driver-contract.md`); empty: `plant-emulator`.
    pub driver: Vec<String>,
    /// Consecutive on-time commands before the driver enables torque (the run's t = 0).
    pub activation_ticks: u32,
    /// What the plant does with late commands.
    pub deadline: flexhil_core::deadline::DeadlinePolicy,
    /// The controller's watchdog: a silent plant is reported after this long, ms.
    pub watchdog_ms: u64,
    /// The recorder flushes its file at least this often, ms.
    pub recorder_flush_ms: u64,
    /// Real-time options of the plant emulator.
    pub plant_rt: flexhil_rt::RtOptions,
    /// Real-time options of the controller.
    pub controller_rt: flexhil_rt::RtOptions,
    /// Real-time options of the recorder (not in the real-time path).
    pub recorder_rt: flexhil_rt::RtOptions,
    /// How the controller waits for the next sensor sample.
    pub controller_wait: ControllerWait,
    /// What the launcher does when the controller dies.
    pub restart: RestartSection,
}

/// `[hil.controller_wait]`: how the controller waits for a sensor sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerWait {
    /// `auto` (the default), `event` or `spin`.
    pub mode: WaitMode,
    /// `spin`: start polling this long before the next sample is due, µs (at least the
    /// period: poll all the time).
    pub spin_window_us: u64,
}

impl Default for ControllerWait {
    fn default() -> Self {
        ControllerWait {
            mode: WaitMode::Auto,
            spin_window_us: 50,
        }
    }
}

/// `auto` waits on the doorbell at periods of this many µs or more, and polls below: at
/// 10 kHz the doorbell's hand-over (sensor → command p50 26–35 µs measured on a VM, the
/// wake-up on the other CPU included) is a third of the period, and most deadline misses there are the sample not yet in the
/// controller's hands (`docs/performance.md`, the layouts table: polling halves them).
pub const AUTO_SPIN_BELOW_US: u64 = 500;

impl std::fmt::Display for ControllerWait {
    /// The wait in words, as the benchmarks' settings say it.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let window = self.spin_window_us;
        match self.mode {
            WaitMode::Event => write!(f, "event (the doorbell, through a wait set)"),
            WaitMode::Spin => write!(f, "spin (polls from {window} µs before each sample is due)"),
            WaitMode::Auto => write!(
                f,
                "auto (the doorbell at periods of {AUTO_SPIN_BELOW_US} µs or more; below, polls \
                 from {window} µs before each sample is due)"
            ),
        }
    }
}

impl ControllerWait {
    /// The wait the controller runs at a control period of `period_s`: `auto` resolved to
    /// `event` or `spin`.
    pub fn effective(&self, period_s: f64) -> WaitMode {
        match self.mode {
            WaitMode::Auto if period_s * 1e6 < AUTO_SPIN_BELOW_US as f64 => WaitMode::Spin,
            WaitMode::Auto => WaitMode::Event,
            m => m,
        }
    }
}

/// How the controller waits for a sensor sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum WaitMode {
    /// Sleep on the driver's doorbell event (no CPU while waiting; the wake-up costs an
    /// event hand-over, ~10–20 µs on a VM).
    Event,
    /// Sleep until `spin_window_us` before the next sample is due (the last one's stamp plus
    /// a period), then poll the subscriber: a sub-µs hand-over for that much CPU per tick.
    Spin,
    /// `event` at periods of [`AUTO_SPIN_BELOW_US`] or more, `spin` below.
    Auto,
}

/// `[hil.restart]`: the controller's restart policy (off by default).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RestartSection {
    /// Restart a controller that died, from its last weights checkpoint.
    pub controller: bool,
    /// Restarts per run at most.
    pub max_restarts: u32,
    /// The controller checkpoints its weights this often, ms (0: never).
    pub checkpoint_ms: u64,
}

impl Default for RestartSection {
    fn default() -> Self {
        RestartSection {
            controller: false,
            max_restarts: 3,
            checkpoint_ms: 1000,
        }
    }
}

impl Default for HilSection {
    fn default() -> Self {
        HilSection {
            driver: Vec::new(),
            activation_ticks: 20,
            deadline: flexhil_core::deadline::DeadlinePolicy::default(),
            watchdog_ms: 50,
            recorder_flush_ms: 200,
            plant_rt: flexhil_rt::RtOptions {
                fifo_priority: Some(80),
                mlockall: true,
                cpu: None,
                dma_latency_zero: true,
                strict: false,
            },
            controller_rt: flexhil_rt::RtOptions {
                fifo_priority: Some(70),
                mlockall: true,
                cpu: None,
                dma_latency_zero: false,
                strict: false,
            },
            recorder_rt: flexhil_rt::RtOptions::default(),
            controller_wait: ControllerWait::default(),
            restart: RestartSection::default(),
        }
    }
}

/// `[plant]`: the arm's bodies (paper Table I, plus the spec's `M2`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlantSection {
    /// Number of assumed modes of link 2, 1–4.
    pub modes: usize,
    /// Link-1 length `L1`, m.
    pub l1_m: f64,
    /// Inertia of link 1 and rotor 1 about joint 1, kg·m².
    pub j1_kg_m2: f64,
    /// Mass of motor 2, kg.
    pub mh_kg: f64,
    /// Rotor inertia of motor 2, kg·m².
    pub jh_kg_m2: f64,
    /// Link-2 length `L2`, m.
    pub l2_m: f64,
    /// Link-2 mass per length `ρ`, kg/m.
    pub rho_kg_per_m: f64,
    /// Link-2 flexural rigidity `EI`, N·m².
    pub ei_n_m2: f64,
    /// Tip mass `M2`, kg.
    pub m2_kg: f64,
    /// Viscous friction of joints 1 and 2, N·m·s/rad.
    pub joint_friction_n_m_s_per_rad: [f64; 2],
    /// Modal damping ratio `ζ` of every mode.
    pub modal_damping_ratio: f64,
    /// Torque limits of motors 1 and 2, N·m.
    pub torque_limit_n_m: [f64; 2],
    /// The beam model's range: a tip deflection beyond this fraction of `L2` is a numerical
    /// fault (the assumed modes are a small-deflection model).
    pub max_tip_deflection_ratio: f64,
}

impl Default for PlantSection {
    fn default() -> Self {
        let p = ArmParams::paper();
        PlantSection {
            modes: p.modes,
            l1_m: p.l1_m,
            j1_kg_m2: p.j1_kg_m2,
            mh_kg: p.mh_kg,
            jh_kg_m2: p.jh_kg_m2,
            l2_m: p.beam.l2_m,
            rho_kg_per_m: p.beam.rho_kg_per_m,
            ei_n_m2: p.beam.ei_n_m2,
            m2_kg: p.beam.m2_kg,
            joint_friction_n_m_s_per_rad: p.joint_friction_n_m_s_per_rad,
            modal_damping_ratio: p.modal_damping_ratio,
            torque_limit_n_m: p.torque_limit_n_m,
            max_tip_deflection_ratio: 0.5,
        }
    }
}

/// Contact model names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ContactKind {
    /// Bilateral ideal constraint.
    Rigid,
    /// Unilateral spring–damper wall.
    Compliant,
    /// Free motion.
    None,
}

/// Force model names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ForceModelKind {
    /// Deflected tip on the surface, force through the tip Jacobian.
    Physical,
    /// Undeformed tip on the surface, force on the joints (the paper's eqs. (6), (11)).
    Paper,
}

/// `[contact]`: the surface `a·X + b·Y = c` and its reaction.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ContactSection {
    /// `rigid`, `compliant` or `none`.
    pub model: ContactKind,
    /// `paper` or `physical`.
    pub force_model: ForceModelKind,
    /// Normal x component `a` (normalised with `b` on load).
    pub a: f64,
    /// Normal y component `b`.
    pub b: f64,
    /// Right-hand side `c`, m (scaled with `a`, `b`).
    pub c_m: f64,
    /// Wall stiffness of the `compliant` model, N/m.
    pub stiffness_n_per_m: f64,
    /// Wall damping of the `compliant` model, N·s/m.
    pub damping_n_s_per_m: f64,
    /// `rigid`: a held point farther than this from the surface is a numerical fault, m.
    pub max_constraint_drift_m: f64,
    /// `compliant`: a penetration deeper than this is a numerical fault, m.
    pub max_penetration_m: f64,
}

impl Default for ContactSection {
    fn default() -> Self {
        ContactSection {
            model: ContactKind::Rigid,
            force_model: ForceModelKind::Paper,
            a: 1.0,
            b: 1.0,
            c_m: 1.0,
            stiffness_n_per_m: 2.0e4,
            damping_n_s_per_m: 50.0,
            max_constraint_drift_m: 1e-6,
            max_penetration_m: 0.05,
        }
    }
}

/// `[sensors]`: noise, bias and quantisation, off by default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensorsSection {
    /// Seed of the noise stream.
    pub seed: u64,
    /// Joint angles, rad.
    pub angle_rad: ChannelSpec,
    /// Joint velocities, rad/s.
    pub velocity_rad_per_s: ChannelSpec,
    /// Tip deflection, m.
    pub deflection_m: ChannelSpec,
    /// Tip force, N.
    pub force_n: ChannelSpec,
    /// Where the joint velocities come from.
    pub velocity_source: VelocitySource,
    /// `angle-difference`: the window of the difference quotient, samples (1 to 64).
    pub velocity_window_ticks: usize,
}

/// Where a drive's joint velocities come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum VelocitySource {
    /// A velocity sensor (or the drive's own estimate), through `velocity_rad_per_s`.
    Sensor,
    /// The difference quotient of the reported (quantised) angles over
    /// `velocity_window_ticks` samples, then `velocity_rad_per_s` on top.
    AngleDifference,
}

impl Default for SensorsSection {
    fn default() -> Self {
        SensorsSection {
            seed: 1,
            angle_rad: ChannelSpec::default(),
            velocity_rad_per_s: ChannelSpec::default(),
            deflection_m: ChannelSpec::default(),
            force_n: ChannelSpec::default(),
            velocity_source: VelocitySource::Sensor,
            velocity_window_ticks: 1,
        }
    }
}

/// How the initial state is given.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InitialKind {
    /// On the surface: `θ2 = Ψ(θ1)`, in static equilibrium under `static_force_n`.
    OnSurface,
    /// Free: the full state as given.
    Free,
}

/// `[initial]`: the initial state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct InitialSection {
    /// `on_surface` or `free`.
    pub kind: InitialKind,
    /// `on_surface`: joint-1 angle, rad.
    pub theta1_rad: f64,
    /// `on_surface`: joint-1 velocity, rad/s (`θ̇2` follows from the constraint).
    pub dtheta1_rad_per_s: f64,
    /// `on_surface`: start at the reference's velocity `ν̇1d(0)` instead of
    /// `dtheta1_rad_per_s` (no jolt into a moving reference: the first mode stays quiet).
    pub match_reference_velocity: bool,
    /// `on_surface`: the pressing force the initial pose is in static equilibrium under, N.
    pub static_force_n: f64,
    /// `free`: joint angles, rad.
    pub theta_rad: [f64; 2],
    /// `free`: joint velocities, rad/s.
    pub dtheta_rad_per_s: [f64; 2],
    /// `free`: modal coordinates, m (one per mode).
    pub q_m: Vec<f64>,
    /// `free`: modal velocities, m/s (one per mode).
    pub dq_m_per_s: Vec<f64>,
}

impl Default for InitialSection {
    fn default() -> Self {
        InitialSection {
            kind: InitialKind::OnSurface,
            theta1_rad: 0.4,
            dtheta1_rad_per_s: 0.0,
            match_reference_velocity: true,
            static_force_n: 0.0,
            theta_rad: [0.4, 1.0],
            dtheta_rad_per_s: [0.0; 2],
            q_m: vec![0.0; 2],
            dq_m_per_s: vec![0.0; 2],
        }
    }
}

/// `[controller.rnn]`: the networks and their learning.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RnnSection {
    /// Hidden units per network, 1 to 32.
    pub hidden_units: usize,
    /// Seed of the weight initialisation.
    pub seed: u64,
    /// Input weights start uniform in ±this.
    pub init_scale: f64,
    /// Fraction of each learning-rate bound used, (0, 1).
    pub learning_rate_fraction: f64,
    /// Cap on the input and feedback layers' rates.
    pub learning_rate_cap: f64,
    /// No learning (the weights stay as loaded or initialised).
    pub frozen: bool,
    /// Multipliers of [position, velocity, acceleration] at the network input.
    pub input_scale: [f64; 3],
    /// Feed the desired motion rather than the measured one.
    pub desired_inputs: bool,
    /// Bounds on each network's incremental gain (N1, N2) from its [position, velocity,
    /// acceleration] inputs: N·m/rad, N·m·s/rad, N·m·s²/rad (`docs/control.md`).
    pub max_gain: [[f64; 3]; 2],
    /// Bound on each network's output, N·m.
    pub max_output_n_m: f64,
    /// Dynamic normalisation of the learning rates: for each network, the RMS of its learning
    /// error's fast part at which its rates are halved, N·m.
    pub normalising_torque_n_m: [f64; 2],
    /// The high-pass that takes the learning errors' fast part, time constant, s.
    pub normalising_highpass_s: f64,
    /// The averaging time of the fast part's power, s.
    pub normalising_window_s: f64,
    /// The smallest factor each network's rates are divided down to.
    pub normalising_floor: [f64; 2],
}

impl Default for RnnSection {
    fn default() -> Self {
        RnnSection {
            hidden_units: 5,
            seed: 1,
            init_scale: 0.5,
            learning_rate_fraction: 0.1,
            learning_rate_cap: 0.02,
            frozen: false,
            input_scale: [1.0, 10.0, 100.0],
            desired_inputs: false,
            max_gain: [[1.0, 0.01, 0.003], [1.0, 0.01, 0.001]],
            max_output_n_m: 2.0,
            normalising_torque_n_m: [3e-3, 1e-2],
            normalising_highpass_s: 0.2,
            normalising_window_s: 0.1,
            normalising_floor: [0.04, 0.0],
        }
    }
}

/// Controller names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ControllerKind {
    /// The paper's law with a diagonal RNN per joint.
    Rnn,
    /// The same law without networks, PID position feedback.
    Pid,
    /// Piecewise-constant torque schedule.
    OpenLoop,
    /// Joint PD to a fixed pose.
    PdHold,
}

impl ControllerKind {
    /// The name as a scenario file spells it (`rnn`, `pid`, `open-loop`, `pd-hold`).
    pub fn name(self) -> &'static str {
        match self {
            ControllerKind::Rnn => "rnn",
            ControllerKind::Pid => "pid",
            ControllerKind::OpenLoop => "open-loop",
            ControllerKind::PdHold => "pd-hold",
        }
    }
}

/// One entry of an open-loop schedule.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScheduleEntry {
    /// Start time, s.
    pub t_s: f64,
    /// Torques from then on, N·m.
    pub tau_n_m: [f64; 2],
}

/// `[controller.open_loop]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct OpenLoopSection {
    /// Entries in increasing time (at most 64).
    pub schedule: Vec<ScheduleEntry>,
}

/// `[controller.pd_hold]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PdHoldSection {
    /// Target pose, rad; absent: where the arm starts (offline: the initial state; in a HIL
    /// run: the drive's first sensor sample, the controller building no arm).
    pub theta_rad: Option<[f64; 2]>,
    /// Proportional gains, N·m/rad.
    pub kp_n_m_per_rad: [f64; 2],
    /// Derivative gains, N·m·s/rad.
    pub kd_n_m_s_per_rad: [f64; 2],
}

impl Default for PdHoldSection {
    fn default() -> Self {
        PdHoldSection {
            theta_rad: None,
            kp_n_m_per_rad: [50.0, 50.0],
            kd_n_m_s_per_rad: [5.0, 5.0],
        }
    }
}

/// `[controller]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerSection {
    /// Which controller runs.
    pub kind: ControllerKind,
    /// Gains of `rnn` and `pid`.
    pub hybrid: HybridGains,
    /// Networks of `rnn`.
    pub rnn: RnnSection,
    /// Settings of `open-loop`.
    pub open_loop: OpenLoopSection,
    /// Settings of `pd-hold`.
    pub pd_hold: PdHoldSection,
}

impl Default for ControllerSection {
    fn default() -> Self {
        ControllerSection {
            kind: ControllerKind::Rnn,
            hybrid: HybridGains::default(),
            rnn: RnnSection::default(),
            open_loop: OpenLoopSection::default(),
            pd_hold: PdHoldSection::default(),
        }
    }
}

/// `[timing]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TimingSection {
    /// Control period, s (1 ms: the paper's rig and the HIL tick).
    pub control_period_s: f64,
    /// Largest RK4 substep of the plant, s (see `docs/performance.md` for why 1 ms suffices).
    pub max_step_s: f64,
    /// Extra loop delay: the emulated drive applies each command this many ticks late
    /// (0 to 16).
    pub command_delay_ticks: usize,
}

impl Default for TimingSection {
    fn default() -> Self {
        TimingSection {
            control_period_s: 1e-3,
            max_step_s: 1e-3,
            command_delay_ticks: 0,
        }
    }
}

/// `[run]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RunSection {
    /// Run length, s.
    pub duration_s: f64,
}

impl Default for RunSection {
    fn default() -> Self {
        RunSection { duration_s: 10.0 }
    }
}

impl Scenario {
    /// The task geometry the controller is configured with.
    pub fn task(&self) -> TaskGeometry {
        TaskGeometry {
            l1_m: self.plant.l1_m,
            l2_m: self.plant.l2_m,
            surface: self.surface(),
        }
    }

    /// `θ̇1` at the start: the reference's velocity if `initial.match_reference_velocity`.
    pub fn initial_dtheta1_rad_per_s(&self) -> f64 {
        if self.initial.match_reference_velocity {
            self.reference.motion(0.0)[1]
        } else {
            self.initial.dtheta1_rad_per_s
        }
    }

    /// The surface, normalised (a validated scenario always has one).
    pub fn surface(&self) -> Surface {
        Surface::new(self.contact.a, self.contact.b, self.contact.c_m).unwrap_or(Surface::paper())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn auto_waits_on_the_doorbell_at_1_khz_and_polls_at_10_khz() {
        let auto = ControllerWait::default();
        assert_eq!(auto.mode, WaitMode::Auto);
        assert_eq!(auto.effective(1e-3), WaitMode::Event);
        assert_eq!(auto.effective(5e-4), WaitMode::Event);
        assert_eq!(auto.effective(4.99e-4), WaitMode::Spin);
        assert_eq!(auto.effective(1e-4), WaitMode::Spin);
        // a mode asked for is kept at every rate
        for mode in [WaitMode::Event, WaitMode::Spin] {
            let w = ControllerWait { mode, ..auto };
            assert_eq!(w.effective(1e-4), mode);
            assert_eq!(w.effective(1e-3), mode);
        }
    }

    #[test]
    fn the_default_scenario_file_asks_for_auto() {
        let s: Scenario = toml::from_str(flexhil_rt::scenario_file::DEFAULT_TOML).unwrap();
        assert_eq!(s.hil.controller_wait.mode, WaitMode::Auto);
    }
}
