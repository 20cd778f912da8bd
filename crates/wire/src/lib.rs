//! The wire contract between the flexhil processes, and the contract a real motor-driver
//! process implements to take the plant emulator's place (`docs/architecture.md`).
//!
//! Every sample is `#[repr(C)]`, fixed-size, plain numbers only, with an explicit versioned
//! iceoryx2 `type_name` (a peer built against another [`WIRE_VERSION`] fails to open the
//! service with `IncompatibleTypes`), a version field, a sequence number and
//! `CLOCK_MONOTONIC` timestamps. All services of one run live under one iceoryx2 prefix, the
//! run's *domain* ([`domain_config`]), so two runs never see each other.
#![deny(missing_docs)]

#[cfg(feature = "ipc")]
use iceoryx2::prelude::*;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// The wire version as a literal, the one place it is written: [`WIRE_VERSION`] and every
/// sample's iceoryx2 `type_name` (`flexhil.<Name>.v3`) are made from it. The C header states
/// the same number; `tests/c_header.rs` checks it.
macro_rules! wire_version {
    () => {
        3
    };
}

/// Version of every sample layout below; part of each `type_name`.
pub const WIRE_VERSION: u32 = wire_version!();

/// A sample type of the contract, named `flexhil.<Name>.v<WIRE_VERSION>`: the name iceoryx2
/// checks when a peer opens a service, and the live view's schema name (the recording names
/// the channel's `ros2msg` schema after it: `flexhil_v<WIRE_VERSION>/msg/<Name>`). It
/// needs no iceoryx2, so the offline tools (the recording's reader, the report) name the
/// samples without linking the IPC.
///
/// ```
/// use flexhil_wire::{EventSample, SensorSample, TorqueCommandSample, WireSample, WIRE_VERSION};
///
/// assert_eq!(SensorSample::TYPE_NAME, format!("flexhil.SensorSample.v{WIRE_VERSION}"));
/// assert_eq!(TorqueCommandSample::TYPE_NAME, "flexhil.TorqueCommand.v3");
/// assert_eq!(EventSample::TYPE_NAME, "flexhil.Event.v3");
/// ```
pub trait WireSample {
    /// `flexhil.<Name>.v<WIRE_VERSION>`.
    const TYPE_NAME: &'static str;
}

/// [`WireSample`], and with the `ipc` feature `unsafe impl ZeroCopySend` with the same name.
macro_rules! wire_type {
    ($t:ty, $name:literal) => {
        impl WireSample for $t {
            const TYPE_NAME: &'static str = concat!("flexhil.", $name, ".v", wire_version!());
        }
        // SAFETY: `$t` is `#[repr(C)]`, plain numbers only (no pointers, no padding holes: the
        // C header test checks every offset), so it is valid in any process that maps it.
        #[cfg(feature = "ipc")]
        unsafe impl ZeroCopySend for $t {
            unsafe fn type_name() -> &'static str {
                <$t as WireSample>::TYPE_NAME
            }
        }
    };
}

pub mod channels;
pub mod convert;
#[cfg(feature = "ipc")]
pub mod domain;
#[cfg(feature = "ipc")]
pub mod identity;
pub mod keys;
pub mod meaning;
#[cfg(feature = "ipc")]
pub mod peers;
#[cfg(feature = "ipc")]
pub mod ports;
#[cfg(feature = "ipc")]
pub mod process_cli;

#[cfg(feature = "ipc")]
pub use domain::{domain_config, domain_files, domain_prefix, remove_domain_files, DomainError};
pub use flexhil_core::signals::{CommandOutcome, DriveState, Fault, FaultCode};

/// Service names (under the run's domain prefix).
pub mod service {
    /// Sensor samples, plant (or driver) → controller, recorder.
    pub const SENSOR: &str = "flexhil/sensor";
    /// Event: a sensor sample was published.
    pub const SENSOR_READY: &str = "flexhil/sensor/ready";
    /// Torque commands, controller → plant (or driver), recorder.
    pub const COMMAND: &str = "flexhil/command";
    /// Controller telemetry → recorder.
    pub const TELEMETRY: &str = "flexhil/telemetry";
    /// Emulator ground truth → recorder (a real driver publishes none).
    pub const TRUTH: &str = "flexhil/truth";
    /// Lifecycle and fault events of every process.
    pub const EVENTS: &str = "flexhil/events";
    /// The shadow plant's prediction of each sensor sample and its residual → recorder, monitor.
    pub const SHADOW: &str = "flexhil/shadow";
    /// Live parameter changes, the live view (monitor) → controller, recorder.
    pub const PARAMETERS: &str = "flexhil/parameters";
}

/// Bits of [`SensorSample::status`] (the driver's status word): the hardware interface's own
/// bits, one definition for the in-process and the wire form.
pub use flexhil_core::signals::status;

/// What a motor driver reports each tick (the plant emulator is one such driver).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[repr(C)]
pub struct SensorSample {
    /// [`WIRE_VERSION`].
    pub version: u32,
    /// Status bits, see [`status`].
    pub status: u32,
    /// The driver's lifecycle state, a [`DriveState`] code (1 inactive, 2 active, 3 fault).
    pub drive_state: u32,
    /// What this cycle did with the command answering the previous sample, a
    /// [`CommandOutcome`] code (0 not applied, 1 applied, 2 held, 3 safe action): 1 only when
    /// that command is the torque the drive took; 0 while inactive and in fault, the fault
    /// cycle included (`docs/driver-contract.md`, "Which interval").
    pub command: u32,
    /// Why the drive is in fault, a [`FaultCode`] (0 unless `drive_state` is 3).
    pub fault_code: u32,
    /// The drive's own error code for the fault (CiA 402 object 0x603F, a vendor code; 0 if
    /// none or no fault).
    pub fault_detail: u32,
    /// Sample number, from 0, +1 per published sample: a gap is a lost sample.
    pub seq: u64,
    /// Tick number `k` of the clock (`t0 + k·T`): skipped ticks leave gaps here, not in `seq`.
    pub tick: u64,
    /// CLOCK_MONOTONIC of the cycle's wake-up, ns: stamped before the commands are taken and
    /// before the drive's `read` (which follows within the cycle's compute), so it is the
    /// instant commands are judged by (one sent before it was on time), not the reading's own.
    pub t_mono_ns: u64,
    /// Time since the first activation, s (0 while the drive has never been active; it runs
    /// on through a fault and a re-activation).
    pub t_s: f64,
    /// Joint angles, rad.
    pub theta_rad: [f64; 2],
    /// Joint velocities, rad/s.
    pub dtheta_rad_per_s: [f64; 2],
    /// Tip deflection of link 2, m.
    pub tip_deflection_m: f64,
    /// Tip force along `−e_a` (axial, the paper's `Q`), N.
    pub tip_force_axial_n: f64,
    /// Tip force along `e_n` (transverse), N.
    pub tip_force_transverse_n: f64,
}

/// The controller's answer to one sensor sample.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[repr(C)]
pub struct TorqueCommandSample {
    /// [`WIRE_VERSION`].
    pub version: u32,
    /// Reserved for the controller's fault bits; none are defined yet, always 0.
    pub status: u32,
    /// The command's own sequence number.
    pub seq: u64,
    /// `seq` of the sensor sample this command answers.
    pub answers_seq: u64,
    /// CLOCK_MONOTONIC when the controller received that sample, ns.
    pub t_recv_ns: u64,
    /// CLOCK_MONOTONIC when this command was sent, ns.
    pub t_send_ns: u64,
    /// Joint torques, N·m.
    pub tau_n_m: [f64; 2],
}

/// The controller's internals at one step.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[repr(C)]
pub struct TelemetrySample {
    /// [`WIRE_VERSION`].
    pub version: u32,
    /// Reserved, 0.
    pub reserved: u32,
    /// Same as the command's `seq`.
    pub seq: u64,
    /// `seq` of the sensor sample answered.
    pub answers_seq: u64,
    /// CLOCK_MONOTONIC at the end of the step, ns.
    pub t_mono_ns: u64,
    /// Compute time of the step, ns.
    pub compute_ns: u64,
    /// Joint errors `[ν1d − θ1, Ψ(ν1d) − θ2]`, rad.
    pub e_rad: [f64; 2],
    /// `ν1d`, rad.
    pub nu1d_rad: f64,
    /// `f_d`, N.
    pub force_desired_n: f64,
    /// `f_n` estimated from the tip force sensor, N.
    pub force_estimate_n: f64,
    /// `N1`, `N2`, N·m.
    pub network_output_n_m: [f64; 2],
    /// `ε1`, `ε2`, N·m.
    pub learning_error_n_m: [f64; 2],
    /// `[α1, α2, α3]` of joint 1's network, then joint 2's.
    pub learning_rate: [f64; 6],
}

/// The emulator's ground truth (emulator only: `EMULATED_GROUND_TRUTH` marks it).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[repr(C)]
pub struct GroundTruthSample {
    /// [`WIRE_VERSION`].
    pub version: u32,
    /// Always [`GroundTruthSample::EMULATED_GROUND_TRUTH`].
    pub marker: u32,
    /// Same as the sensor sample's `seq`.
    pub seq: u64,
    /// Same as the sensor sample's `t_mono_ns`.
    pub t_mono_ns: u64,
    /// Number of valid modal entries.
    pub n_modes: u32,
    /// Status bits of the tick.
    pub status: u32,
    /// Time since the run's first tick, s.
    pub t_s: f64,
    /// `θ1, θ2`, rad.
    pub theta_rad: [f64; 2],
    /// `θ̇1, θ̇2`, rad/s.
    pub dtheta_rad_per_s: [f64; 2],
    /// Modal coordinates, m.
    pub q_m: [f64; 4],
    /// Modal rates, m/s.
    pub dq_m_per_s: [f64; 4],
    /// `w_E`, m.
    pub tip_deflection_m: f64,
    /// Tip position, m.
    pub tip_xy_m: [f64; 2],
    /// `f_n` (> 0 pressing), N.
    pub contact_force_n: f64,
    /// `Ω`, m.
    pub constraint_m: f64,
    /// `T + V`, J.
    pub energy_j: f64,
    /// Torque applied over the interval that ended at this tick, N·m.
    pub applied_torque_n_m: [f64; 2],
    /// Real time that interval lasted, s.
    pub dt_s: f64,
}

wire_type!(SensorSample, "SensorSample");
wire_type!(TorqueCommandSample, "TorqueCommand");
wire_type!(TelemetrySample, "ControllerTelemetry");
wire_type!(GroundTruthSample, "EmulatorGroundTruth");
wire_type!(EventSample, "Event");
wire_type!(ParameterSample, "Parameter");

impl GroundTruthSample {
    /// The marker value: "this is emulated ground truth, not a measurement".
    pub const EMULATED_GROUND_TRUTH: u32 = 0x4754_4d45; // "EMTG"
}

/// Which process an [`EventSample`] comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum Source {
    /// The plant emulator (or a real driver).
    Plant = 1,
    /// The controller.
    Controller = 2,
    /// The recorder.
    Recorder = 3,
    /// The launcher.
    Launcher = 4,
    /// The shadow plant.
    Shadow = 5,
    /// The live-view monitor.
    Monitor = 6,
}

/// What an [`EventSample`] reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum EventKind {
    /// The process is set up and running its loop.
    Ready = 1,
    /// The process is stopping (`value`: its exit code).
    Stopping = 2,
    /// A command was late (`value`: ticks of lateness).
    DeadlineMiss = 3,
    /// The safe action was engaged (`value`: ticks since the last good command).
    SafeAction = 4,
    /// Commands are on time again.
    Recovered = 5,
    /// The plant is silent: the controller's watchdog fired (`value`: ms silent).
    PlantSilent = 6,
    /// A sample with another wire version arrived (`value`: its version).
    VersionMismatch = 7,
    /// A real-time setting was refused by the OS (`code`: errno).
    RtRefused = 8,
    /// Ticks were skipped because the emulator woke late (`value`: ticks skipped).
    TicksSkipped = 9,
    /// The drive enabled torque (`value`: `activation_ticks`; `code`: 0 the first activation,
    /// 1 a new controller took over, 2 a re-activation after a fault reset).
    Activated = 10,
    /// The drive disabled torque and holds the arm (`code`: the [`DriveState`] it went to).
    Deactivated = 11,
    /// A command answering the expected sample held NaN or infinity and was refused.
    CommandRefused = 12,
    /// The drive faulted and took the torque off (`code`: the [`FaultCode`], `value`: the
    /// drive's own error code).
    DriveFault = 13,
    /// A request to the driver: reset the fault (`code`: the [`FaultCode`] acknowledged, 0 any).
    ResetRequest = 14,
    /// The drive left the fault after a reset request: inactive, it activates again on on-time
    /// commands (`code`: the [`FaultCode`] cleared).
    FaultReset = 15,
    /// A request to a driver started with `--test-faults`: fault now as if the hardware had
    /// (`code`: the [`FaultCode`]; test benches and `flexhil check-driver` only).
    InjectFault = 16,
    /// The driver's answer to a request it does not honour (`code`: the request's kind,
    /// `value`: the reason, [`refusal`]).
    RequestRefused = 17,
    /// A request to the driver: say what you can do (answered by `Capabilities`).
    DescribeRequest = 18,
    /// The driver's capability word (`code`: [`capability`] bits), in answer to a
    /// `DescribeRequest`; a driver's `Ready` carries the same word in its `code`.
    Capabilities = 19,
    /// The recorder: a run of consecutive samples whose reading was not plausible ended (or
    /// the run did): `code` the first one's channel ([`IMPLAUSIBLE_CHANNELS`], 1-based),
    /// `value` how many samples, `t_mono_ns` the first one's stamp.
    ImplausibleSamples = 20,
    /// The controller applied a live parameter change (`code`: the [`parameter`], `value`: the
    /// new value, `t_mono_ns`: the stamp of the first sensor sample answered with it).
    ParameterSet = 21,
    /// The live view refused a parameter change (`code`: the [`parameter`], `value`: the
    /// value refused; the viewer is told why).
    ParameterRefused = 22,
}

/// The channels an `ImplausibleSamples` event names by its `code` (1-based), as
/// `flexhil_core::signals`' plausibility check names them.
pub const IMPLAUSIBLE_CHANNELS: [&str; 7] = [
    "θ1",
    "θ2",
    "θ̇1",
    "θ̇2",
    "w_E",
    "tip force (axial)",
    "tip force (transverse)",
];

/// The bits of a driver's capability word (the `code` of its `Ready` and `Capabilities`
/// events): what it declares it can do, so that a checker judges every probe it declares
/// instead of assuming.
pub mod capability {
    /// It honours `InjectFault` requests (started with `--test-faults`).
    pub const FAULT_INJECTION: u32 = 1 << 0;
    /// Its arm is the scenario's plant model (an emulator of it): the response to a torque
    /// can be judged against the model.
    pub const SCENARIO_PLANT: u32 = 1 << 1;
    /// Every defined bit.
    pub const ALL: u32 = FAULT_INJECTION | SCENARIO_PLANT;
    /// Every bit: (bit, name, meaning).
    pub const NAMES: [(u32, &str, &str); 2] = [
        (
            FAULT_INJECTION,
            "FAULT_INJECTION",
            "honours InjectFault requests (--test-faults)",
        ),
        (
            SCENARIO_PLANT,
            "SCENARIO_PLANT",
            "its arm is the scenario's plant model",
        ),
    ];
}

/// Why a driver refused a request (the `value` of its `RequestRefused` event).
pub mod refusal {
    /// A reset request while not in fault: nothing to reset.
    pub const NOT_IN_FAULT: u32 = 1;
    /// An injection to a driver not started with `--test-faults`.
    pub const NO_FAULT_INJECTION: u32 = 2;
    /// An injection while already in fault.
    pub const ALREADY_IN_FAULT: u32 = 3;
    /// A fault code outside the table (or 0), or a reset naming another fault than the
    /// drive's.
    pub const BAD_CODE: u32 = 4;
    /// Every reason: (value, meaning).
    pub const NAMES: [(u32, &str); 4] = [
        (NOT_IN_FAULT, "not in fault: nothing to reset"),
        (
            NO_FAULT_INJECTION,
            "not started with --test-faults: no fault injection",
        ),
        (ALREADY_IN_FAULT, "already in fault"),
        (
            BAD_CODE,
            "the code is not a fault of the table, or not the drive's fault",
        ),
    ];

    /// The words of a reason, "an unknown reason" for another value.
    pub fn words(reason: u32) -> &'static str {
        NAMES
            .iter()
            .find(|(r, _)| *r == reason)
            .map_or("an unknown reason", |(_, w)| w)
    }
}

impl Source {
    /// Every source: code, name, meaning.
    pub const NAMES: [(u32, &str, &str); 6] = [
        (1, "Plant", "the plant emulator or a real driver"),
        (2, "Controller", "the controller"),
        (3, "Recorder", "the recorder"),
        (4, "Launcher", "the launcher"),
        (5, "Shadow", "the shadow plant"),
        (6, "Monitor", "the live-view monitor"),
    ];
}

impl EventKind {
    /// Every kind: code, name, meaning (with what `code` and `value` carry).
    pub const NAMES: [(u32, &str, &str); 22] = [
        (1, "Ready", "the process is set up and about to run its loop; code (a driver): its capability word"),
        (2, "Stopping", "the process is leaving its loop"),
        (3, "DeadlineMiss", "the command for this cycle was late or missing (held or safe action); value: 1, one miss"),
        (4, "SafeAction", "the safe action was engaged (torque off, brakes)"),
        (5, "Recovered", "commands are on time again"),
        (6, "PlantSilent", "the controller's watchdog fired; value: ms silent"),
        (7, "VersionMismatch", "a sample with another wire version arrived; value: its version"),
        (8, "RtRefused", "a real-time setting was refused by the OS; code: errno"),
        (9, "TicksSkipped", "ticks were skipped because the driver woke late; value: ticks skipped"),
        (10, "Activated", "the drive enabled torque; value: activation_ticks; code 0 the first activation, 1 a new controller took over, 2 a re-activation after a fault reset"),
        (11, "Deactivated", "the drive disabled torque and holds the arm; code: the drive state it went to (3: a fault)"),
        (12, "CommandRefused", "a command answering the expected sample held NaN or infinity and was refused; value: the seq it answered"),
        (13, "DriveFault", "the drive faulted and took the torque off; code: the fault code; value: the drive's own error code"),
        (14, "ResetRequest", "a request to the driver to reset its fault; code: the fault code acknowledged (0: any)"),
        (15, "FaultReset", "the drive left the fault after a reset request (inactive now); code: the fault code cleared"),
        (16, "InjectFault", "a test bench's request to a driver started with --test-faults: fault now; code: the fault code"),
        (17, "RequestRefused", "the driver's answer to a request it does not honour; code: the request's kind; value: the reason (1 not in fault, 2 no fault injection, 3 already in fault, 4 a code outside the table or not the drive's fault)"),
        (18, "DescribeRequest", "a request to the driver: say what it can do (answered by Capabilities)"),
        (19, "Capabilities", "the driver's capability word; code: bit 0 fault injection, bit 1 its arm is the scenario's plant model"),
        (20, "ImplausibleSamples", "the recorder: a run of samples whose reading was not plausible (never used); code: the first one's channel (1 θ1, 2 θ2, 3 θ1 rate, 4 θ2 rate, 5 w_E, 6 axial force, 7 transverse force); value: how many samples; t_mono_ns: the first one's stamp"),
        (21, "ParameterSet", "the controller applied a live parameter change; code: the parameter (1 kp1, 2 kd1, 3 ki1, 4 kf, 5 kif, 6 the force set-point, 7 the reference's amplitude); value: the new value; t_mono_ns: the stamp of the first sensor sample answered with it"),
        (22, "ParameterRefused", "the live view refused a parameter change; code: the parameter; value: the value refused"),
    ];

    /// The kind of a wire code, `None` for an unknown code.
    ///
    /// ```
    /// use flexhil_wire::EventKind;
    ///
    /// for (code, name, _) in EventKind::NAMES {
    ///     let kind = EventKind::from_code(code).expect("every named code is a kind");
    ///     assert_eq!((kind as u32, format!("{kind:?}")), (code, name.to_string()));
    /// }
    /// assert_eq!(EventKind::from_code(0), None);
    /// assert_eq!(EventKind::from_code(EventKind::NAMES.len() as u32 + 1), None);
    /// ```
    pub fn from_code(c: u32) -> Option<Self> {
        use EventKind::*;
        [
            Ready,
            Stopping,
            DeadlineMiss,
            SafeAction,
            Recovered,
            PlantSilent,
            VersionMismatch,
            RtRefused,
            TicksSkipped,
            Activated,
            Deactivated,
            CommandRefused,
            DriveFault,
            ResetRequest,
            FaultReset,
            InjectFault,
            RequestRefused,
            DescribeRequest,
            Capabilities,
            ImplausibleSamples,
            ParameterSet,
            ParameterRefused,
        ]
        .into_iter()
        .find(|k| *k as u32 == c)
    }
}

/// A lifecycle or fault event.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[repr(C)]
pub struct EventSample {
    /// [`WIRE_VERSION`].
    pub version: u32,
    /// [`Source`] as `u32`.
    pub source: u32,
    /// [`EventKind`] as `u32`.
    pub kind: u32,
    /// Kind-specific code (an errno, a bit mask).
    pub code: u32,
    /// The publisher's own event counter.
    pub seq: u64,
    /// CLOCK_MONOTONIC, ns.
    pub t_mono_ns: u64,
    /// Kind-specific value.
    pub value: f64,
}

/// A live parameter change, from the live view to the controller: applied at the next tick
/// boundary (before the controller answers its next sensor sample), already checked against
/// the scenario's limits by the live view.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[repr(C)]
pub struct ParameterSample {
    /// [`WIRE_VERSION`].
    pub version: u32,
    /// Which parameter, a code of [`parameter::PARAMETERS`].
    pub parameter: u32,
    /// The publisher's own sample number, from 0, +1 per sample.
    pub seq: u64,
    /// CLOCK_MONOTONIC when the change was asked for, ns.
    pub t_mono_ns: u64,
    /// The new value, in the parameter's unit.
    pub value: f64,
}

/// The parameters a run takes while it goes (`ParameterSample::parameter`, the `code` of the
/// `ParameterSet` and `ParameterRefused` events): each named by its scenario key, which is
/// also its name in the live view.
pub mod parameter {
    /// The position gain `kp1`.
    pub const KP: u32 = 1;
    /// The rate gain `kd1`.
    pub const KD: u32 = 2;
    /// The position integral gain `ki1` (the `pid` law only).
    pub const KI: u32 = 3;
    /// The force gain `kf`.
    pub const FORCE_GAIN: u32 = 4;
    /// The force integral gain `kif`.
    pub const FORCE_INTEGRAL: u32 = 5;
    /// The force set-point `f_d`.
    pub const FORCE_SETPOINT: u32 = 6;
    /// The reference's amplitude.
    pub const AMPLITUDE: u32 = 7;

    /// One live parameter.
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    pub struct LiveParameter {
        /// Its code.
        pub code: u32,
        /// Its scenario key and its name in the live view.
        pub key: &'static str,
        /// What it is, in words ("the force set-point").
        pub words: &'static str,
        /// Its unit (empty: a pure number).
        pub unit: &'static str,
    }

    /// Every live parameter, in code order.
    pub const PARAMETERS: [LiveParameter; 7] = [
        LiveParameter {
            code: KP,
            key: "controller.hybrid.kp_n_m_per_rad",
            words: "the position gain kp1",
            unit: "N·m/rad",
        },
        LiveParameter {
            code: KD,
            key: "controller.hybrid.kd_n_m_s_per_rad",
            words: "the rate gain kd1",
            unit: "N·m·s/rad",
        },
        LiveParameter {
            code: KI,
            key: "controller.hybrid.ki_n_m_per_rad_s",
            words: "the position integral gain ki1",
            unit: "N·m/(rad·s)",
        },
        LiveParameter {
            code: FORCE_GAIN,
            key: "controller.hybrid.force_gain",
            words: "the force gain kf",
            unit: "",
        },
        LiveParameter {
            code: FORCE_INTEGRAL,
            key: "controller.hybrid.force_integral_per_s",
            words: "the force integral gain kif",
            unit: "1/s",
        },
        LiveParameter {
            code: FORCE_SETPOINT,
            key: "reference.force_n",
            words: "the force set-point",
            unit: "N",
        },
        LiveParameter {
            code: AMPLITUDE,
            key: "reference.amplitude_rad",
            words: "the reference's amplitude",
            unit: "rad",
        },
    ];

    /// The parameter of a code, `None` for another code.
    ///
    /// ```
    /// use flexhil_wire::parameter;
    ///
    /// assert_eq!(parameter::of_code(6).unwrap().key, "reference.force_n");
    /// assert_eq!(parameter::of_key("reference.force_n").unwrap().code, parameter::FORCE_SETPOINT);
    /// assert!(parameter::of_code(0).is_none() && parameter::of_key("kp").is_none());
    /// ```
    pub fn of_code(code: u32) -> Option<&'static LiveParameter> {
        PARAMETERS.iter().find(|p| p.code == code)
    }

    /// The parameter of a scenario key, `None` for a key that is no live parameter.
    pub fn of_key(key: &str) -> Option<&'static LiveParameter> {
        PARAMETERS.iter().find(|p| p.key == key)
    }
}

impl EventSample {
    /// An operator's request to the driver (`ResetRequest`, `InjectFault`: `flexhil fault`,
    /// the checker's fault probes). Requests are heard from any process of the user: a reset
    /// only makes a faulted drive inactive (a new activation by the run's own controller is
    /// needed for torque), and an injection is honoured only by a test bench
    /// (`--test-faults`); the launcher names who sent them.
    ///
    /// ```
    /// use flexhil_wire::{refusal, EventKind, EventSample, FaultCode, Source};
    ///
    /// let inject = EventSample {
    ///     source: Source::Launcher as u32,
    ///     kind: EventKind::InjectFault as u32,
    ///     code: FaultCode::Encoder as u32,
    ///     ..EventSample::default()
    /// };
    /// assert!(inject.is_request());
    /// // the driver's answer is an event, not a request
    /// let refused = EventSample {
    ///     kind: EventKind::RequestRefused as u32,
    ///     value: refusal::NO_FAULT_INJECTION as f64,
    ///     ..inject
    /// };
    /// assert!(!refused.is_request());
    /// assert_eq!(refusal::words(refused.value as u32), "not started with --test-faults: no fault injection");
    /// assert_eq!(refusal::words(99), "an unknown reason");
    /// ```
    pub fn is_request(&self) -> bool {
        self.kind == EventKind::ResetRequest as u32
            || self.kind == EventKind::InjectFault as u32
            || self.kind == EventKind::DescribeRequest as u32
    }
}

/// The shadow plant's prediction of one sensor sample: the emulator's model beside the drive,
/// fed the torque the drive reports it applied, re-anchored on the measurement every horizon
/// (`docs/architecture.md`, "The shadow plant"). Residuals are measured − predicted.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[repr(C)]
pub struct ShadowSample {
    /// [`WIRE_VERSION`].
    pub version: u32,
    /// Bits of [`ShadowSample::status`]: [`shadow_status`].
    pub status: u32,
    /// The shadow's own sample number, from 0.
    pub seq: u64,
    /// `seq` of the sensor sample this one predicts.
    pub predicts_seq: u64,
    /// That sensor sample's CLOCK_MONOTONIC stamp, ns.
    pub t_mono_ns: u64,
    /// That sensor sample's time since activation, s.
    pub t_s: f64,
    /// Ticks predicted since the last anchor on a measurement (1 on the first after it).
    pub horizon_step: u32,
    /// The horizon's number, from 0 (one per anchor).
    pub horizon: u32,
    /// The torque fed to the model over the interval that ended at the sample, N·m.
    pub applied_torque_n_m: [f64; 2],
    /// Predicted joint angles, rad.
    pub predicted_theta_rad: [f64; 2],
    /// Predicted joint velocities, rad/s.
    pub predicted_dtheta_rad_per_s: [f64; 2],
    /// Predicted tip deflection, m.
    pub predicted_tip_deflection_m: f64,
    /// Predicted tip force along `−e_a`, N.
    pub predicted_tip_force_axial_n: f64,
    /// Predicted tip force along `e_n`, N.
    pub predicted_tip_force_transverse_n: f64,
    /// Joint angle residuals, rad.
    pub residual_theta_rad: [f64; 2],
    /// Joint velocity residuals, rad/s.
    pub residual_dtheta_rad_per_s: [f64; 2],
    /// Tip deflection residual, m (0 when the drive does not measure it: see `status`).
    pub residual_tip_deflection_m: f64,
    /// Axial tip force residual, N.
    pub residual_tip_force_axial_n: f64,
    /// Transverse tip force residual, N.
    pub residual_tip_force_transverse_n: f64,
}

wire_type!(ShadowSample, "ShadowSample");

/// Bits of [`ShadowSample::status`].
pub mod shadow_status {
    /// The model was re-anchored on this sample's measurement after predicting it: the next
    /// sample starts a new horizon.
    pub const ANCHORED: u32 = 1 << 0;
    /// A sample or the command it answers was lost before this one: the horizon restarted
    /// from the last measurement seen (this sample is the first of a new horizon).
    pub const RESTARTED: u32 = 1 << 1;
    /// The drive does not measure the tip deflection: its residual is not computed.
    pub const DEFLECTION_UNMEASURED: u32 = 1 << 2;
    /// A residual exceeds the scenario's "model valid" bound.
    pub const OUT_OF_BOUND: u32 = 1 << 3;
    /// The model's state went non-finite: it held its last good state.
    pub const NUMERICAL_FAULT: u32 = 1 << 4;

    /// Every bit with its name and meaning, in bit order.
    pub const NAMES: [(u32, &str, &str); 5] = [
        (
            ANCHORED,
            "ANCHORED",
            "the model was re-anchored on this sample's measurement after predicting it",
        ),
        (
            RESTARTED,
            "RESTARTED",
            "a sample or a command was lost before this one: the horizon restarted",
        ),
        (
            DEFLECTION_UNMEASURED,
            "DEFLECTION_UNMEASURED",
            "the drive does not measure the tip deflection: no residual",
        ),
        (
            OUT_OF_BOUND,
            "OUT_OF_BOUND",
            "a residual exceeds the scenario's model-valid bound",
        ),
        (
            NUMERICAL_FAULT,
            "NUMERICAL_FAULT",
            "the model's state went non-finite: it held its last good state",
        ),
    ];
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layouts_are_fixed() {
        // include/flexhil_wire.h states these sizes (checked field by field in tests/c_header.rs)
        assert_eq!(std::mem::size_of::<SensorSample>(), 112);
        assert_eq!(std::mem::size_of::<TorqueCommandSample>(), 56);
        assert_eq!(std::mem::align_of::<SensorSample>(), 8);
    }

    #[test]
    fn every_type_name_carries_the_wire_version() {
        let names = [
            SensorSample::TYPE_NAME,
            TorqueCommandSample::TYPE_NAME,
            TelemetrySample::TYPE_NAME,
            GroundTruthSample::TYPE_NAME,
            EventSample::TYPE_NAME,
            ShadowSample::TYPE_NAME,
            ParameterSample::TYPE_NAME,
        ];
        for n in names {
            assert!(
                n.starts_with("flexhil.") && n.ends_with(&format!(".v{WIRE_VERSION}")),
                "{n} does not end in .v{WIRE_VERSION}"
            );
        }
    }

    #[test]
    fn event_kinds_round_trip() {
        for c in 0..30 {
            if let Some(k) = EventKind::from_code(c) {
                assert_eq!(k as u32, c);
            }
        }
        assert_eq!(EventKind::from_code(10), Some(EventKind::Activated));
        assert_eq!(EventKind::from_code(99), None);
    }
}
