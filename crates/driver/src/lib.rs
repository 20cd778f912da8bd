//! The hardware side of the rig: the [`Drive`] trait a motor driver implements, the drive
//! [`lifecycle`], and the generic driver [`host`] ([`run_driver`]) that owns everything that is
//! not hardware — the cycle clock, the deadline gate, the lifecycle, the timing histograms, the
//! events, the IPC and the command line (the ros2_control split of hardware from controller).
//!
//! The plant emulator (`crates/emulator`) is one `Drive`; a real drive (EtherCAT, CAN, a
//! vendor SDK) is another, and nothing in the host knows which it drives. A Rust driver depends
//! on this crate and [`flexhil_wire`] alone; drivers in other languages follow
//! `docs/driver-contract.md` and the C header `crates/wire/include/flexhil_wire.h`.
#![deny(missing_docs)]

pub mod cia402;
pub mod cli;
pub mod fault_command;
pub mod host;
pub mod lifecycle;
pub mod null;
pub mod request;

/// The rig's clock: CLOCK_MONOTONIC and absolute-deadline sleeps.
pub mod clock {
    pub use flexhil_rt::{now_ns, sleep_until_ns};
}

pub use flexhil_core::signals::{
    status, CommandOutcome, DriveState, Fault, FaultCode, Measurement,
};
pub use flexhil_wire::GroundTruthSample;
pub use host::{run_driver, DriverOptions, Host, HostError, HostPorts};

/// The cycle a drive's callbacks run in ([`Drive::begin_cycle`]).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[repr(C)]
pub struct CycleContext {
    /// The cycle number `k` (due at `t0 + k·T`; skipped cycles leave gaps).
    pub tick: u64,
    /// The `seq` of the sample this cycle publishes.
    pub seq: u64,
    /// The wake stamp (the sample's `t_mono_ns`), CLOCK_MONOTONIC ns.
    pub wake_ns: u64,
    /// The run's time (the sample's `t_s`: since the first activation, 0 before), s.
    pub t_s: f64,
}

/// One motor drive (or a set of them on one bus) of the two-link arm, as the host sees it.
///
/// The host calls, once: [`configure`](Drive::configure) (the ports are open, no sample yet).
/// Then, every cycle, in this order:
/// 1. [`wait_next_cycle`](Drive::wait_next_cycle) with the cycle's deadline;
/// 2. on a reset request while in fault, [`reset_fault`](Drive::reset_fault); on an injection
///    request (`--test-faults`, not in fault), [`inject_fault`](Drive::inject_fault);
/// 3. on a cycle that activates the drive (the first, and the first after each fault reset),
///    [`activate`](Drive::activate);
/// 4. active: [`write`](Drive::write) (the command, a held one or the safe action); inactive
///    or in fault: [`hold`](Drive::hold);
/// 5. [`read`](Drive::read), in every state (in fault too: its error is then ignored and the
///    last good measurement published);
/// 6. on a new fault (`write` or `read` failed, an injection the drive cannot do, the
///    emulator's numerical fault): [`safe_stop`](Drive::safe_stop), on that very cycle;
///
/// and at the end [`deactivate`](Drive::deactivate).
///
/// A fault is `write` or `read` returning `Err(Fault)`: the host takes the torque off at once
/// (`safe_stop`), publishes the fault state with its code on that very cycle's sample (with
/// `command` = not applied), and holds the arm until a reset request and a new activation.
///
/// `wait_next_cycle`, `write`, `hold` and `read` are the real-time path: they must not
/// allocate, lock, log or panic.
///
/// A drive of two joints against a viscous load (`θ̇ = τ/b`), and the host's steps 3 to 5
/// for three cycles whose commands are all on time ([`run_driver`] does the same with the
/// clock and the IPC around it):
///
/// ```
/// use flexhil_core::deadline::DeadlinePolicy;
/// use flexhil_driver::lifecycle::Lifecycle;
/// use flexhil_driver::{CommandOutcome, Drive, DriveState, Fault, Measurement};
///
/// struct Viscous {
///     theta_rad: [f64; 2],
///     tau_n_m: [f64; 2],
///     enabled: bool,
/// }
///
/// impl Drive for Viscous {
///     type Error = std::convert::Infallible;
///     fn name(&self) -> &'static str {
///         "viscous-drive"
///     }
///     fn activate(&mut self) -> Result<(), Self::Error> {
///         self.enabled = true;
///         Ok(())
///     }
///     fn write(&mut self, tau_n_m: [f64; 2], _: CommandOutcome) -> Result<(), Fault> {
///         self.tau_n_m = tau_n_m;
///         Ok(())
///     }
///     fn hold(&mut self) {
///         self.tau_n_m = [0.0; 2];
///     }
///     fn read(&mut self) -> Result<Measurement, Fault> {
///         // one 1 ms cycle under the torque, against b = 2 N·m·s/rad
///         let rate = self.tau_n_m.map(|t| t / 2.0);
///         for i in 0..2 {
///             self.theta_rad[i] += rate[i] * 1e-3;
///         }
///         Ok(Measurement {
///             theta_rad: self.theta_rad,
///             dtheta_rad_per_s: rate,
///             ..Measurement::default()
///         })
///     }
///     fn safe_stop(&mut self) {
///         self.tau_n_m = [0.0; 2];
///         self.enabled = false;
///     }
/// }
///
/// let mut drive = Viscous { theta_rad: [0.0; 2], tau_n_m: [0.0; 2], enabled: false };
/// let mut life = Lifecycle::new(DeadlinePolicy::default(), 2);
/// drive.configure().unwrap();
/// let mut states = Vec::new();
/// for _ in 0..3 {
///     let plan = life.tick(Some([1.0, -1.0]));
///     if plan.activated {
///         drive.activate().unwrap();
///     }
///     match plan.state {
///         DriveState::Active => drive.write(plan.tau_n_m, plan.outcome).unwrap(),
///         _ => drive.hold(),
///     }
///     drive.read().unwrap();
///     states.push(plan.state);
/// }
/// // two on-time commands activate it; from then on the torque drives the joints
/// use DriveState::{Active, Inactive};
/// assert_eq!(states, [Inactive, Active, Active]);
/// assert!(drive.enabled);
/// assert!((drive.theta_rad[0] - 2.0 * 0.5e-3).abs() < 1e-15);
/// assert!((drive.theta_rad[1] + 2.0 * 0.5e-3).abs() < 1e-15);
/// drive.deactivate();
/// assert!(!drive.enabled, "the default deactivate is the safe stop");
/// ```
pub trait Drive {
    /// The drive's own error (bus down, drive refused to enable, …).
    type Error: std::error::Error + Send + Sync + 'static;

    /// Whether the drive publishes emulated ground truth ([`Drive::ground_truth`]); a real
    /// drive has none.
    const PUBLISHES_GROUND_TRUTH: bool = false;

    /// Whether the drive's arm is the scenario's plant model (an emulator of it): declared
    /// in the capability word (`capability::SCENARIO_PLANT`), so that `flexhil check-driver`
    /// judges the torque the arm responds to against the model.
    const SCENARIO_PLANT: bool = false;

    /// The process's name: its iceoryx2 node name and the name of its timing report.
    fn name(&self) -> &'static str;

    /// Bring the hardware up with torque off (and the holding brakes on, if the axes have any).
    fn configure(&mut self) -> Result<(), Self::Error> {
        Ok(())
    }

    /// Wait for the next cycle, due at `deadline_ns` on CLOCK_MONOTONIC, and return the
    /// CLOCK_MONOTONIC time of the wake-up. The default sleeps with `clock_nanosleep` on the
    /// absolute deadline; a bus driver returns when its bus cycle comes (its clock is the
    /// bus's, the deadline a hint). `deadline_ns` is always `t0 + k·T` for the cycle `k` due
    /// next: after a wake a period or more late, the host skips the missed cycles (`tick`
    /// jumps, `TicksSkipped`), so the next `deadline_ns` is that many periods further on.
    #[inline]
    fn wait_next_cycle(&mut self, deadline_ns: u64) -> u64 {
        flexhil_rt::sleep_until_ns(deadline_ns);
        flexhil_rt::now_ns()
    }

    /// The cycle under way (after the wake, before anything else of it): its tick, the
    /// sample's `seq`, the wake stamp and the run's time, for a drive that logs or times
    /// its own work ("fault at t = 4 s"). The default ignores it.
    #[inline]
    fn begin_cycle(&mut self, cycle: CycleContext) {
        let _ = cycle;
    }

    /// Enable torque (CiA 402 "switch on" and "enable operation"; release any brakes). Called
    /// when the controller's commands have been on time for the configured number of
    /// consecutive cycles: once, and again after each fault reset.
    fn activate(&mut self) -> Result<(), Self::Error>;

    /// Apply `tau_n_m` (already chosen by the deadline policy: `outcome` says whether it is the
    /// controller's command, a held one or the safe action — zero torque or the last command,
    /// still a write: the safe action never brakes) for the cycle that starts now.
    /// Saturate at the drive's limits and say so in the next [`Measurement`]'s status.
    /// `Err`: the drive faulted and did not take the torque (overcurrent, bus lost, …).
    ///
    /// A real drive's torque acts from now until the next cycle, so its effect shows from the
    /// next sample; an emulating drive integrates its arm here over the last period under this
    /// torque (the emulator's zero-order hold, as `flexhil sim`: the effect shows in this
    /// cycle's sample), or emulates the real drive's timing (`docs/driver-contract.md`).
    fn write(&mut self, tau_n_m: [f64; 2], outcome: CommandOutcome) -> Result<(), Fault>;

    /// A cycle without torque (inactive, fault): torque off; holding brakes, if the axes have
    /// any, hold the arm (the emulator freezes its state).
    fn hold(&mut self);

    /// What the drive measures now. The host fills `t_s`, `drive_state` and `command` and
    /// adds its own status bits; the drive sets its own (saturation, numerical fault, …).
    /// `Err`: the drive faulted (encoder, over-temperature, …); the host publishes the last
    /// good measurement with the fault state.
    fn read(&mut self) -> Result<Measurement, Fault>;

    /// Stop now: torque off, brakes on if any (a fault, or the end of a run).
    fn safe_stop(&mut self);

    /// Clear the fault (CiA 402 "fault reset"), called on a reset request while in fault.
    /// `Err` with the fault that persists: the drive stays in fault. The host then waits for
    /// a new activation before it calls [`write`](Drive::write) again.
    fn reset_fault(&mut self) -> Result<(), Fault> {
        Ok(())
    }

    /// A test bench's request (a driver started with `--test-faults`): make the hardware
    /// fault with `fault` at its next `write` or `read` — this cycle's — and latch it, as
    /// hardware latches a fault, until [`reset_fault`](Drive::reset_fault) clears it. A
    /// `fault.detail` of 0 (what `flexhil fault inject` and the checker send): report the
    /// drive's own error code for that fault, if it has one. `false` (the default): the drive
    /// cannot, and the host faults as if it had, with `fault` as it came.
    fn inject_fault(&mut self, fault: Fault) -> bool {
        let _ = fault;
        false
    }

    /// Torque off at the end of the run.
    fn deactivate(&mut self) {
        self.safe_stop();
    }

    /// Emulated ground truth of the state just read (emulators only); the host fills `seq`,
    /// `t_mono_ns`, `status` and `t_s`.
    #[inline]
    fn ground_truth(&self) -> Option<GroundTruthSample> {
        None
    }
}
