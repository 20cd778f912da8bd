//! CiA 402 (IEC 61800-7-201), the drive profile of EtherCAT (CoE) and CANopen servo drives,
//! and how the rig's lifecycle maps onto it; with a mock CiA 402 axis (the slave's
//! statusword/controlword state machine in cyclic synchronous torque mode, with fault
//! injection) and a [`Drive`] over two of them, the master side a real EtherCAT or CANopen
//! driver implements.
//!
//! | CiA 402 state | statusword (mask) | flexhil `drive_state` |
//! |---|---|---|
//! | not ready to switch on | `0x00` (`0x4F`) | — (before `configure`) |
//! | switch on disabled | `0x40` (`0x4F`) | inactive (after a fault reset, until switched on again) |
//! | ready to switch on | `0x21` (`0x6F`) | inactive |
//! | switched on | `0x23` (`0x6F`) | inactive (configured, brakes on, waiting for on-time commands) |
//! | operation enabled | `0x27` (`0x6F`) | active |
//! | quick stop active | `0x07` (`0x6F`) | — (the host's safe stop at the end of a run; no sample) |
//! | fault reaction active | `0x0F` (`0x4F`) | fault (the fault cycle: torque being removed) |
//! | fault | `0x08` (`0x4F`) | fault (until a reset request) |
//!
//! The rig's transitions: `configure` = shutdown, switch on (2, 3); `activate` = enable
//! operation (4); a fault = the drive's own fault reaction (13, 14), seen in the statusword;
//! `reset_fault` = fault reset (15, the rising edge of controlword bit 7), then shutdown and
//! switch on (2, 3) so that the next activation is one "enable operation" again; `safe_stop`
//! = quick stop (11, 12); `deactivate` = shutdown, disable voltage (8, 7).

use crate::{CommandOutcome, Drive, Fault, FaultCode, Measurement};

/// Statusword (object 0x6041) bits.
pub mod sw {
    /// Ready to switch on.
    pub const READY_TO_SWITCH_ON: u16 = 1 << 0;
    /// Switched on.
    pub const SWITCHED_ON: u16 = 1 << 1;
    /// Operation enabled.
    pub const OPERATION_ENABLED: u16 = 1 << 2;
    /// Fault.
    pub const FAULT: u16 = 1 << 3;
    /// Voltage enabled.
    pub const VOLTAGE_ENABLED: u16 = 1 << 4;
    /// Quick stop (active low: 0 = a quick stop is under way).
    pub const QUICK_STOP: u16 = 1 << 5;
    /// Switch on disabled.
    pub const SWITCH_ON_DISABLED: u16 = 1 << 6;
}

/// Controlword (object 0x6040) commands.
pub mod cw {
    /// Shutdown (transitions 2, 6, 8).
    pub const SHUTDOWN: u16 = 0x0006;
    /// Switch on (3), also "disable operation" (5).
    pub const SWITCH_ON: u16 = 0x0007;
    /// Enable operation (4, 16).
    pub const ENABLE_OPERATION: u16 = 0x000F;
    /// Disable voltage (7, 9, 10, 12).
    pub const DISABLE_VOLTAGE: u16 = 0x0000;
    /// Quick stop (7, 10, 11).
    pub const QUICK_STOP: u16 = 0x0002;
    /// Fault reset: its rising edge (15).
    pub const FAULT_RESET: u16 = 0x0080;
}

/// Modes of operation (object 0x6060): cyclic synchronous torque.
pub const MODE_CST: i8 = 10;

/// The states of the CiA 402 power drive state machine.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum State {
    /// Not ready to switch on (self-test).
    NotReadyToSwitchOn,
    /// Switch on disabled.
    SwitchOnDisabled,
    /// Ready to switch on.
    ReadyToSwitchOn,
    /// Switched on (power stage ready, no torque).
    SwitchedOn,
    /// Operation enabled (torque follows the target).
    OperationEnabled,
    /// Quick stop active (braking to standstill).
    QuickStopActive,
    /// Fault reaction active (the drive removes the torque).
    FaultReactionActive,
    /// Fault.
    Fault,
}

/// The state as the standard names it: `operation enabled`, `switch on disabled`, ….
impl std::fmt::Display for State {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        use State::*;
        f.write_str(match self {
            NotReadyToSwitchOn => "not ready to switch on",
            SwitchOnDisabled => "switch on disabled",
            ReadyToSwitchOn => "ready to switch on",
            SwitchedOn => "switched on",
            OperationEnabled => "operation enabled",
            QuickStopActive => "quick stop active",
            FaultReactionActive => "fault reaction active",
            Fault => "fault",
        })
    }
}

impl State {
    /// The statusword's state bits for this state.
    pub fn statusword(self) -> u16 {
        use State::*;
        match self {
            NotReadyToSwitchOn => 0x00,
            SwitchOnDisabled => 0x40,
            ReadyToSwitchOn => 0x21,
            SwitchedOn => 0x23,
            OperationEnabled => 0x27,
            QuickStopActive => 0x07,
            FaultReactionActive => 0x0F,
            Fault => 0x08,
        }
    }

    /// The state a statusword says (the standard's masks), `None` for none.
    pub fn from_statusword(w: u16) -> Option<State> {
        use State::*;
        [
            (0x4F, NotReadyToSwitchOn),
            (0x4F, SwitchOnDisabled),
            (0x6F, ReadyToSwitchOn),
            (0x6F, SwitchedOn),
            (0x6F, OperationEnabled),
            (0x6F, QuickStopActive),
            (0x4F, FaultReactionActive),
            (0x4F, Fault),
        ]
        .into_iter()
        .find(|(mask, s)| w & mask == s.statusword())
        .map(|(_, s)| s)
    }

    /// The state after `controlword` (the previous one `prev`, for fault reset's edge), or the
    /// same state for a command that does not apply in it.
    ///
    /// The rig's `configure` and `activate` (transitions 2, 3, 4), then a fault and its reset
    /// (15, on the rising edge of bit 7 only):
    ///
    /// ```
    /// use flexhil_driver::cia402::{cw, State};
    ///
    /// let mut s = State::SwitchOnDisabled;
    /// for (controlword, then) in [
    ///     (cw::SHUTDOWN, State::ReadyToSwitchOn),
    ///     (cw::SWITCH_ON, State::SwitchedOn),
    ///     (cw::ENABLE_OPERATION, State::OperationEnabled),
    /// ] {
    ///     s = s.after(controlword, 0);
    ///     assert_eq!(s, then);
    ///     assert_eq!(State::from_statusword(s.statusword() | 0x0200), Some(then));
    /// }
    /// let fault = State::Fault;
    /// assert_eq!(fault.after(cw::FAULT_RESET, 0), State::SwitchOnDisabled);
    /// assert_eq!(fault.after(cw::FAULT_RESET, cw::FAULT_RESET), State::Fault, "no edge");
    /// assert_eq!(State::OperationEnabled.to_string(), "operation enabled");
    /// ```
    pub fn after(self, controlword: u16, prev: u16) -> State {
        use State::*;
        let is = |mask: u16, value: u16| controlword & mask == value;
        let shutdown = is(0x87, 0x06);
        let switch_on = is(0x8F, 0x07);
        let enable = is(0x8F, 0x0F);
        let disable_voltage = is(0x82, 0x00);
        let quick_stop = is(0x86, 0x02);
        let reset_edge = controlword & cw::FAULT_RESET != 0 && prev & cw::FAULT_RESET == 0;
        match self {
            NotReadyToSwitchOn => SwitchOnDisabled,
            SwitchOnDisabled if shutdown => ReadyToSwitchOn,
            ReadyToSwitchOn if switch_on => SwitchedOn,
            ReadyToSwitchOn if enable => OperationEnabled,
            ReadyToSwitchOn | SwitchedOn if disable_voltage || quick_stop => SwitchOnDisabled,
            SwitchedOn if enable => OperationEnabled,
            SwitchedOn if shutdown => ReadyToSwitchOn,
            OperationEnabled if switch_on => SwitchedOn,
            OperationEnabled if shutdown => ReadyToSwitchOn,
            OperationEnabled if disable_voltage => SwitchOnDisabled,
            OperationEnabled if quick_stop => QuickStopActive,
            QuickStopActive if enable => OperationEnabled,
            QuickStopActive if disable_voltage => SwitchOnDisabled,
            Fault if reset_edge => SwitchOnDisabled,
            s => s,
        }
    }
}

/// The fault code of a CiA 402 error code (object 0x603F, CiA 402 / DS 301 classes).
pub fn fault_of_error_code(code: u16) -> FaultCode {
    match code {
        0x2300..=0x23FF => FaultCode::Overcurrent,
        0x3210..=0x321F => FaultCode::Overvoltage,
        0x3220..=0x322F => FaultCode::Undervoltage,
        0x4000..=0x4FFF => FaultCode::OverTemperature,
        0x5441 => FaultCode::SafeTorqueOff,
        0x7300..=0x73FF => FaultCode::Encoder,
        0x8611 => FaultCode::FollowingError,
        0x8100..=0x81FF | 0x8700 => FaultCode::BusLost,
        _ => FaultCode::Other,
    }
}

/// A representative CiA 402 error code for a fault code (fault injection).
///
/// ```
/// use flexhil_driver::cia402::{error_code_of, fault_of_error_code};
/// use flexhil_driver::FaultCode;
///
/// assert_eq!(error_code_of(FaultCode::Encoder), 0x7305);
/// for (code, _, _) in FaultCode::NAMES {
///     let f = FaultCode::from_code(code).unwrap();
///     if !matches!(f, FaultCode::None | FaultCode::Numerical) {
///         assert_eq!(fault_of_error_code(error_code_of(f)), f, "{f:?} survives the bus");
///     }
/// }
/// ```
pub fn error_code_of(f: FaultCode) -> u16 {
    match f.error_code() {
        // on the bus a fault without a code of its own is CiA 402's generic error
        0 => 0x1000,
        code => code as u16,
    }
}

/// What one bus cycle returns from an axis (the input PDO).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inputs {
    /// Statusword (0x6041).
    pub statusword: u16,
    /// Position actual value (0x6064), encoder counts.
    pub position_counts: i64,
    /// Velocity actual value (0x606C), counts/s.
    pub velocity_counts_per_s: f64,
    /// Torque actual value (0x6077), per mille of the rated torque.
    pub torque_permille: i16,
    /// Error code (0x603F), 0 without a fault.
    pub error_code: u16,
}

/// A mock CiA 402 servo axis: the state machine, cyclic synchronous torque mode on a rotor
/// of inertia `inertia_kg_m2`, and fault injection. Each [`MockAxis::exchange`] is one bus
/// cycle (output PDO in, input PDO out).
#[derive(Debug, Clone)]
pub struct MockAxis {
    state: State,
    prev_controlword: u16,
    mode: i8,
    /// Rated torque (0x6076), N·m: target and actual torque are per mille of it.
    pub rated_torque_n_m: f64,
    /// Encoder counts per radian.
    pub counts_per_rad: f64,
    inertia_kg_m2: f64,
    angle_rad: f64,
    rate_rad_per_s: f64,
    torque_permille: i16,
    error_code: u16,
    /// An injected fault's error code, raised at the next cycle.
    pending: Option<u16>,
    /// The injected fault's cause persists: a fault reset does not clear it.
    pub persistent: bool,
}

impl MockAxis {
    /// An axis at `angle_rad`, not ready to switch on (its self-test runs on the first cycle).
    pub fn new(angle_rad: f64, inertia_kg_m2: f64, rated_torque_n_m: f64) -> Self {
        MockAxis {
            state: State::NotReadyToSwitchOn,
            prev_controlword: 0,
            mode: 0,
            rated_torque_n_m,
            counts_per_rad: 2f64.powi(20) / std::f64::consts::TAU,
            inertia_kg_m2,
            angle_rad,
            rate_rad_per_s: 0.0,
            torque_permille: 0,
            error_code: 0,
            pending: None,
            persistent: false,
        }
    }

    /// The state now.
    pub fn state(&self) -> State {
        self.state
    }

    /// Modes of operation (0x6060), written by the master at configuration.
    pub fn set_mode(&mut self, mode: i8) {
        self.mode = mode;
    }

    /// Raise the CiA 402 error `code` at the next cycle.
    pub fn inject(&mut self, code: u16) {
        self.pending = Some(code);
    }

    /// One bus cycle of `dt_s`: apply the controlword and the target torque (per mille of the
    /// rated torque), move the rotor, return the inputs.
    pub fn exchange(&mut self, controlword: u16, target_permille: i16, dt_s: f64) -> Inputs {
        let prev = std::mem::replace(&mut self.prev_controlword, controlword);
        self.state = match self.state {
            // the reaction takes one cycle: then the fault, the torque off
            State::FaultReactionActive => State::Fault,
            State::Fault
                if self.persistent
                    && controlword & cw::FAULT_RESET != 0
                    && prev & cw::FAULT_RESET == 0 =>
            {
                State::Fault
            }
            // braked to standstill: the quick stop ends in switch on disabled
            State::QuickStopActive if self.rate_rad_per_s == 0.0 => State::SwitchOnDisabled,
            s => s.after(controlword, prev),
        };
        if self.state == State::SwitchOnDisabled && self.error_code != 0 && !self.persistent {
            self.error_code = 0;
            self.pending = None;
        }
        if let Some(code) = self.pending.take() {
            if !matches!(self.state, State::Fault | State::FaultReactionActive) {
                self.state = State::FaultReactionActive;
            }
            self.error_code = code;
            if self.persistent {
                self.pending = Some(code);
            }
        }
        let torque_n_m = match self.state {
            State::OperationEnabled if self.mode == MODE_CST => {
                self.torque_permille = target_permille.clamp(-3000, 3000);
                self.torque_permille as f64 * 1e-3 * self.rated_torque_n_m
            }
            State::QuickStopActive => {
                // the quick-stop ramp: the rated torque against the motion, to standstill
                self.torque_permille = 0;
                let brake = self.rated_torque_n_m / self.inertia_kg_m2 * dt_s;
                if self.rate_rad_per_s.abs() <= brake {
                    self.rate_rad_per_s = 0.0;
                    0.0
                } else {
                    -self.rated_torque_n_m.copysign(self.rate_rad_per_s)
                }
            }
            _ => {
                // no torque: the holding brake is on
                self.torque_permille = 0;
                self.rate_rad_per_s = 0.0;
                0.0
            }
        };
        self.rate_rad_per_s += torque_n_m / self.inertia_kg_m2 * dt_s;
        self.angle_rad += self.rate_rad_per_s * dt_s;
        self.inputs()
    }

    fn inputs(&self) -> Inputs {
        let mut w = self.state.statusword();
        if !matches!(
            self.state,
            State::NotReadyToSwitchOn | State::SwitchOnDisabled
        ) {
            w |= sw::VOLTAGE_ENABLED;
        }
        Inputs {
            statusword: w,
            position_counts: (self.angle_rad * self.counts_per_rad).round() as i64,
            velocity_counts_per_s: self.rate_rad_per_s * self.counts_per_rad,
            torque_permille: self.torque_permille,
            error_code: self.error_code,
        }
    }
}

/// Why a CiA 402 drive did not reach a state.
#[derive(Debug, thiserror::Error)]
#[error(
    "axis {axis}: expected {wanted} after the controlword, the statusword 0x{statusword:04X} says {}",
    got.map_or("no state of the machine".to_string(), |s| s.to_string())
)]
pub struct Cia402Error {
    /// Which axis (0, 1).
    pub axis: usize,
    /// The state the master asked for.
    pub wanted: State,
    /// The state the statusword says.
    pub got: Option<State>,
    /// The statusword.
    pub statusword: u16,
}

/// Two mock CiA 402 axes as the arm's [`Drive`], in cyclic synchronous torque mode: the master
/// side of a real EtherCAT/CANopen driver, one bus cycle per `write`/`hold`.
#[derive(Debug, Clone)]
pub struct Cia402Drive {
    /// The axes (joint 1, joint 2).
    pub axes: [MockAxis; 2],
    inputs: [Inputs; 2],
    /// The torque limit, N·m (saturated at it, flagged).
    pub limit_n_m: [f64; 2],
    saturated: bool,
    last_ns: u64,
    dt_s: f64,
}

impl Cia402Drive {
    /// Two axes at `theta_rad`, rotors of 0.3 kg·m², rated 10 N·m, the torque limited at
    /// `limit_n_m`.
    pub fn new(theta_rad: [f64; 2], limit_n_m: [f64; 2]) -> Self {
        let axes = [
            MockAxis::new(theta_rad[0], 0.3, 10.0),
            MockAxis::new(theta_rad[1], 0.3, 10.0),
        ];
        let inputs = [axes[0].inputs(), axes[1].inputs()];
        Cia402Drive {
            axes,
            inputs,
            limit_n_m,
            saturated: false,
            last_ns: 0,
            dt_s: 1e-3,
        }
    }

    /// One bus cycle of every axis with `controlword` and the targets.
    fn cycle(&mut self, controlword: u16, target_permille: [i16; 2]) {
        for i in 0..2 {
            self.inputs[i] = self.axes[i].exchange(controlword, target_permille[i], self.dt_s);
        }
    }

    /// Send `controlword` until every axis is in `wanted` (a few bus cycles at most).
    fn reach(&mut self, controlword: u16, wanted: State) -> Result<(), Cia402Error> {
        for _ in 0..4 {
            self.cycle(controlword, [0, 0]);
            if self
                .inputs
                .iter()
                .all(|x| State::from_statusword(x.statusword) == Some(wanted))
            {
                return Ok(());
            }
        }
        let axis = (0..2)
            .find(|&i| State::from_statusword(self.inputs[i].statusword) != Some(wanted))
            .unwrap_or(0);
        Err(Cia402Error {
            axis,
            wanted,
            got: State::from_statusword(self.inputs[axis].statusword),
            statusword: self.inputs[axis].statusword,
        })
    }

    /// The fault an axis reports, if any.
    fn fault(&self) -> Option<Fault> {
        self.inputs
            .iter()
            .find(|x| x.statusword & sw::FAULT != 0)
            .map(|x| Fault {
                code: fault_of_error_code(x.error_code),
                detail: x.error_code as u32,
            })
    }

    fn tick_clock(&mut self) {
        let now = crate::clock::now_ns();
        self.dt_s = if self.last_ns == 0 {
            1e-3
        } else {
            (now.saturating_sub(self.last_ns) as f64 * 1e-9).min(0.01)
        };
        self.last_ns = now;
    }
}

impl Drive for Cia402Drive {
    type Error = Cia402Error;

    fn name(&self) -> &'static str {
        "cia402-drive"
    }

    fn configure(&mut self) -> Result<(), Cia402Error> {
        for a in &mut self.axes {
            a.set_mode(MODE_CST);
        }
        self.cycle(cw::DISABLE_VOLTAGE, [0, 0]); // self-test: switch on disabled
        self.reach(cw::SHUTDOWN, State::ReadyToSwitchOn)?;
        self.reach(cw::SWITCH_ON, State::SwitchedOn)
    }

    fn activate(&mut self) -> Result<(), Cia402Error> {
        self.reach(cw::ENABLE_OPERATION, State::OperationEnabled)
    }

    fn write(&mut self, tau_n_m: [f64; 2], _outcome: CommandOutcome) -> Result<(), Fault> {
        self.tick_clock();
        let mut target = [0i16; 2];
        self.saturated = false;
        for i in 0..2 {
            let t = tau_n_m[i].clamp(-self.limit_n_m[i], self.limit_n_m[i]);
            self.saturated |= t != tau_n_m[i];
            target[i] = (t / self.axes[i].rated_torque_n_m * 1e3).round() as i16;
        }
        self.cycle(cw::ENABLE_OPERATION, target);
        match self.fault() {
            Some(f) => Err(f),
            None => Ok(()),
        }
    }

    fn hold(&mut self) {
        self.tick_clock();
        // switched on, no torque (brakes), or in fault: nothing commanded
        let in_fault = self.fault().is_some();
        self.cycle(
            if in_fault {
                cw::DISABLE_VOLTAGE
            } else {
                cw::SWITCH_ON
            },
            [0, 0],
        );
    }

    fn read(&mut self) -> Result<Measurement, Fault> {
        if let Some(f) = self.fault() {
            return Err(f);
        }
        let a = &self.axes;
        Ok(Measurement {
            theta_rad: [0, 1].map(|i| self.inputs[i].position_counts as f64 / a[i].counts_per_rad),
            dtheta_rad_per_s: [0, 1]
                .map(|i| self.inputs[i].velocity_counts_per_s / a[i].counts_per_rad),
            status: if self.saturated {
                crate::status::TORQUE_SATURATED
            } else {
                0
            },
            ..Measurement::default()
        })
    }

    fn safe_stop(&mut self) {
        if self.fault().is_none() {
            for _ in 0..100 {
                self.cycle(cw::QUICK_STOP, [0, 0]);
                if self
                    .inputs
                    .iter()
                    .all(|x| State::from_statusword(x.statusword) != Some(State::QuickStopActive))
                {
                    break;
                }
            }
            let _ = self.reach(cw::SHUTDOWN, State::ReadyToSwitchOn);
            let _ = self.reach(cw::SWITCH_ON, State::SwitchedOn);
        }
    }

    fn deactivate(&mut self) {
        self.safe_stop();
        self.cycle(cw::DISABLE_VOLTAGE, [0, 0]);
    }

    fn reset_fault(&mut self) -> Result<(), Fault> {
        self.cycle(cw::DISABLE_VOLTAGE, [0, 0]);
        self.cycle(cw::FAULT_RESET, [0, 0]);
        if let Some(f) = self.fault() {
            return Err(f);
        }
        self.reach(cw::SHUTDOWN, State::ReadyToSwitchOn)
            .and_then(|_| self.reach(cw::SWITCH_ON, State::SwitchedOn))
            .map_err(|_| self.fault().unwrap_or(Fault::new(FaultCode::Other)))
    }

    fn inject_fault(&mut self, f: Fault) -> bool {
        self.axes[0].inject(error_code_of(f.code));
        true
    }
}

#[cfg(test)]
mod tests {
    use super::State::*;
    use super::{cw, fault_of_error_code, sw, Cia402Drive, MockAxis, State, MODE_CST};
    use crate::{CommandOutcome, Drive, FaultCode};

    #[test]
    fn a_state_not_reached_is_said_in_the_standards_words() {
        let e = super::Cia402Error {
            axis: 1,
            wanted: OperationEnabled,
            got: State::from_statusword(0x0008),
            statusword: 0x0008,
        };
        assert_eq!(
            e.to_string(),
            "axis 1: expected operation enabled after the controlword, the statusword 0x0008 \
             says fault"
        );
        let none = super::Cia402Error { got: None, ..e };
        assert!(none.to_string().ends_with("says no state of the machine"));
    }

    #[test]
    fn every_state_is_read_back_from_its_statusword_with_any_other_bits() {
        for s in [
            NotReadyToSwitchOn,
            SwitchOnDisabled,
            ReadyToSwitchOn,
            SwitchedOn,
            OperationEnabled,
            QuickStopActive,
            FaultReactionActive,
            Fault,
        ] {
            assert_eq!(State::from_statusword(s.statusword()), Some(s));
            // voltage enabled, warning, remote, target reached do not change the state
            let noisy = s.statusword() | sw::VOLTAGE_ENABLED | 0x0680;
            assert_eq!(State::from_statusword(noisy), Some(s), "{s:?}");
        }
    }

    #[test]
    fn the_controlword_drives_the_standard_transitions_and_no_others() {
        let t = |s: State, c: u16| s.after(c, 0);
        assert_eq!(t(SwitchOnDisabled, cw::SHUTDOWN), ReadyToSwitchOn); // 2
        assert_eq!(t(ReadyToSwitchOn, cw::SWITCH_ON), SwitchedOn); // 3
        assert_eq!(t(SwitchedOn, cw::ENABLE_OPERATION), OperationEnabled); // 4
        assert_eq!(t(OperationEnabled, cw::SWITCH_ON), SwitchedOn); // 5
        assert_eq!(t(SwitchedOn, cw::SHUTDOWN), ReadyToSwitchOn); // 6
        assert_eq!(t(ReadyToSwitchOn, cw::DISABLE_VOLTAGE), SwitchOnDisabled); // 7
        assert_eq!(t(OperationEnabled, cw::SHUTDOWN), ReadyToSwitchOn); // 8
        assert_eq!(t(OperationEnabled, cw::DISABLE_VOLTAGE), SwitchOnDisabled); // 9
        assert_eq!(t(SwitchedOn, cw::QUICK_STOP), SwitchOnDisabled); // 10
        assert_eq!(t(OperationEnabled, cw::QUICK_STOP), QuickStopActive); // 11
        assert_eq!(t(QuickStopActive, cw::DISABLE_VOLTAGE), SwitchOnDisabled); // 12
        assert_eq!(Fault.after(cw::FAULT_RESET, 0), SwitchOnDisabled); // 15: the edge
        assert_eq!(
            Fault.after(cw::FAULT_RESET, cw::FAULT_RESET),
            Fault,
            "no edge"
        );
        assert_eq!(t(QuickStopActive, cw::ENABLE_OPERATION), OperationEnabled); // 16
                                                                                // no shortcut: switch on disabled cannot enable, a fault ignores everything else
        assert_eq!(t(SwitchOnDisabled, cw::ENABLE_OPERATION), SwitchOnDisabled);
        for c in [
            cw::SHUTDOWN,
            cw::SWITCH_ON,
            cw::ENABLE_OPERATION,
            cw::QUICK_STOP,
        ] {
            assert_eq!(t(Fault, c), Fault);
        }
    }

    #[test]
    fn an_injected_fault_removes_the_torque_through_the_fault_reaction() {
        let mut a = MockAxis::new(0.0, 0.3, 10.0);
        a.set_mode(MODE_CST);
        for c in [
            cw::DISABLE_VOLTAGE,
            cw::SHUTDOWN,
            cw::SWITCH_ON,
            cw::ENABLE_OPERATION,
        ] {
            a.exchange(c, 0, 1e-3);
        }
        let x = a.exchange(cw::ENABLE_OPERATION, 500, 1e-3);
        assert_eq!(State::from_statusword(x.statusword), Some(OperationEnabled));
        assert_eq!(x.torque_permille, 500, "cyclic synchronous torque");
        assert!(x.velocity_counts_per_s > 0.0);
        a.inject(0x7305);
        let x = a.exchange(cw::ENABLE_OPERATION, 500, 1e-3);
        assert_eq!(
            State::from_statusword(x.statusword),
            Some(FaultReactionActive)
        );
        assert_eq!((x.torque_permille, x.error_code), (0, 0x7305));
        let x = a.exchange(cw::ENABLE_OPERATION, 500, 1e-3);
        assert_eq!(State::from_statusword(x.statusword), Some(Fault));
        assert_eq!(fault_of_error_code(x.error_code), FaultCode::Encoder);
        // it stays there until the edge of fault reset, then needs the whole way up again
        for _ in 0..5 {
            let x = a.exchange(cw::ENABLE_OPERATION, 500, 1e-3);
            assert_eq!(
                (State::from_statusword(x.statusword), x.torque_permille),
                (Some(Fault), 0)
            );
        }
        a.exchange(cw::DISABLE_VOLTAGE, 0, 1e-3);
        let x = a.exchange(cw::FAULT_RESET, 0, 1e-3);
        assert_eq!(State::from_statusword(x.statusword), Some(SwitchOnDisabled));
        assert_eq!(x.error_code, 0);
        let x = a.exchange(cw::ENABLE_OPERATION, 500, 1e-3);
        assert_eq!(State::from_statusword(x.statusword), Some(SwitchOnDisabled));
    }

    #[test]
    fn the_drive_goes_through_the_host_sequence_fault_reset_and_reactivation() {
        let mut d = Cia402Drive::new([0.4, 1.0], [20.0, 20.0]);
        let state = |d: &Cia402Drive| [d.axes[0].state(), d.axes[1].state()];
        d.configure().unwrap();
        assert_eq!(state(&d), [SwitchedOn; 2]);
        d.hold();
        assert_eq!(state(&d), [SwitchedOn; 2], "inactive: switched on, brakes");
        d.activate().unwrap();
        assert_eq!(state(&d), [OperationEnabled; 2]);
        d.write([5.0, 50.0], CommandOutcome::Applied).unwrap();
        let m = d.read().unwrap();
        assert_ne!(
            m.status & crate::status::TORQUE_SATURATED,
            0,
            "50 N·m saturated at 20"
        );
        assert_eq!(d.axes[1].inputs().torque_permille, 2000);
        assert!(d.inject_fault(crate::Fault::new(FaultCode::OverTemperature)));
        let f = d.write([5.0, 5.0], CommandOutcome::Applied).unwrap_err();
        assert_eq!((f.code, f.detail), (FaultCode::OverTemperature, 0x4310));
        assert_eq!(d.read().unwrap_err(), f);
        d.safe_stop();
        d.hold();
        assert_eq!(state(&d)[0], Fault, "a fault stays");
        // a cause that persists: the reset is refused
        d.axes[0].persistent = true;
        d.axes[0].inject(0x4310);
        assert_eq!(
            d.reset_fault().unwrap_err().code,
            FaultCode::OverTemperature
        );
        d.axes[0].persistent = false;
        d.reset_fault().unwrap();
        assert_eq!(state(&d), [SwitchedOn; 2], "ready for a new activation");
        d.activate().unwrap();
        d.write([1.0, 1.0], CommandOutcome::Applied).unwrap();
        assert!(d.read().is_ok());
        d.deactivate();
        assert_eq!(state(&d), [SwitchOnDisabled; 2]);
    }
}
