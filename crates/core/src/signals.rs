//! The hardware interface of the two-link arm, in SI units.
//!
//! The controller sees the arm only through [`Measurement`] and drives it only through
//! [`TorqueCommand`]: whether the other side is the offline plant, the HIL emulator or a real
//! motor driver is invisible to it (the ros2_control split of hardware from controller).
#![deny(missing_docs)]

/// What a real motor driver reports at one sampling instant (`docs/plant-model.md`,
/// "Sensors"). Never contains ground truth that a real rig could not measure.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Measurement {
    /// Sampling time, seconds since the start of the run.
    pub t_s: f64,
    /// Joint angles `θ1, θ2`, rad.
    pub theta_rad: [f64; 2],
    /// Joint velocities `θ̇1, θ̇2`, rad/s.
    pub dtheta_rad_per_s: [f64; 2],
    /// Tip deflection `w_E` of link 2 from its strain gauges, m.
    pub tip_deflection_m: f64,
    /// Tip force along `−e_a` (the paper's axial force `Q`, eq. (47)), N.
    pub tip_force_axial_n: f64,
    /// Tip force along `e_n` (transverse to the undeformed link 2), N.
    pub tip_force_transverse_n: f64,
    /// Status bits of the driver, see [`status`].
    pub status: u32,
    /// The driver's lifecycle state when it sampled.
    pub drive_state: DriveState,
    /// What became of the last torque command (the one for the interval that ended here).
    pub command: CommandOutcome,
}

/// The largest readings a real arm of this kind can give; a sample beyond them is a sensor or
/// driver fault, and the controller neither learns nor integrates from it (it still answers,
/// its torque saturated). Angles may wind up, hence the generous angle bound. The one
/// definition of "plausible" ([`Measurement::plausible`]): the controller's law and
/// `flexhil check-driver` both use it (`docs/driver-contract.md`, "Plausible samples").
pub mod plausible {
    /// `|θ|`, rad.
    pub const ANGLE_RAD: f64 = 1.0e3;
    /// `|θ̇|`, rad/s.
    pub const RATE_RAD_PER_S: f64 = 1.0e3;
    /// `|w_E|`, m.
    pub const DEFLECTION_M: f64 = 10.0;
    /// Tip force components, N.
    pub const FORCE_N: f64 = 1.0e6;
}

impl Measurement {
    /// Every reading finite and within [`plausible`], the bounds included: `|θ|`, `|θ̇|`,
    /// `|w_E|` and both tip force components. The time stamp is not a reading: the
    /// controller's clock bridges a bad one, and `check-driver` checks it apart.
    #[inline]
    pub fn plausible(&self) -> bool {
        let within = |x: f64, b: f64| x.is_finite() && x.abs() <= b;
        self.theta_rad
            .iter()
            .all(|&x| within(x, plausible::ANGLE_RAD))
            && self
                .dtheta_rad_per_s
                .iter()
                .all(|&x| within(x, plausible::RATE_RAD_PER_S))
            && within(self.tip_deflection_m, plausible::DEFLECTION_M)
            && within(self.tip_force_axial_n, plausible::FORCE_N)
            && within(self.tip_force_transverse_n, plausible::FORCE_N)
    }
}

/// The lifecycle state of a motor driver (ros2_control's inactive/active, CiA 402's
/// "switched on" / "operation enabled" / "fault").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[repr(u32)]
pub enum DriveState {
    /// Publishing samples, torque off, the arm held (brakes): waiting for on-time commands.
    Inactive = 1,
    /// Torque enabled: commands are applied (or held, or replaced by the safe action).
    #[default]
    Active = 2,
    /// A fault stopped the drive (torque off, arm held); it does not re-activate by itself.
    Fault = 3,
}

impl DriveState {
    /// Every state: code, name, meaning.
    pub const NAMES: [(u32, &str, &str); 3] = [
        (
            1,
            "Inactive",
            "publishing samples, torque off, the arm held: waiting for on-time commands",
        ),
        (
            2,
            "Active",
            "torque enabled: commands are applied (or held, or replaced by the safe action)",
        ),
        (
            3,
            "Fault",
            "a fault stopped the drive (torque off, arm held)",
        ),
    ];

    /// The state of a wire code, `None` for an unknown code.
    pub fn from_code(c: u32) -> Option<Self> {
        match c {
            1 => Some(DriveState::Inactive),
            2 => Some(DriveState::Active),
            3 => Some(DriveState::Fault),
            _ => None,
        }
    }
}

/// What the driver did with the last command: the controller learns and integrates only from
/// intervals its own command drove (bumpless transfer).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[repr(u32)]
pub enum CommandOutcome {
    /// No command drove the interval: the drive was inactive (or in fault).
    NotApplied = 0,
    /// The command answering the previous sample was applied (saturated if flagged so).
    #[default]
    Applied = 1,
    /// No valid command was on time: the last good one was held.
    Held = 2,
    /// Commands were missing for longer than the hold: the safe action was applied.
    SafeAction = 3,
}

impl CommandOutcome {
    /// Every outcome: code, name, meaning.
    pub const NAMES: [(u32, &str, &str); 4] = [
        (
            0,
            "NotApplied",
            "no command drove the interval (the drive was inactive or in fault)",
        ),
        (
            1,
            "Applied",
            "the command answering the previous sample was applied",
        ),
        (
            2,
            "Held",
            "no valid command was on time: the last good one was held",
        ),
        (
            3,
            "SafeAction",
            "commands were missing for longer than the hold: the safe action was applied",
        ),
    ];

    /// The outcome of a wire code, `None` for an unknown code.
    pub fn from_code(c: u32) -> Option<Self> {
        match c {
            0 => Some(CommandOutcome::NotApplied),
            1 => Some(CommandOutcome::Applied),
            2 => Some(CommandOutcome::Held),
            3 => Some(CommandOutcome::SafeAction),
            _ => None,
        }
    }

    /// The controller's own command drove the interval.
    pub fn applied(self) -> bool {
        self == CommandOutcome::Applied
    }
}

/// Why a drive faulted: the `fault_code` of a sensor sample (0 while there is no fault). A
/// fault takes the torque off at once; the drive stays in [`DriveState::Fault`] until an
/// explicit reset, and only a new activation gives it torque again.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[repr(u32)]
pub enum FaultCode {
    /// No fault.
    #[default]
    None = 0,
    /// A phase current beyond the drive's limit (CiA 402 error code 0x2310).
    Overcurrent = 1,
    /// DC-link overvoltage (0x3210).
    Overvoltage = 2,
    /// DC-link undervoltage (0x3220).
    Undervoltage = 3,
    /// Drive or motor over-temperature (0x4310).
    OverTemperature = 4,
    /// The position encoder failed or lost counts (0x7305).
    Encoder = 5,
    /// The position left its following-error window (0x8611).
    FollowingError = 6,
    /// The fieldbus stopped answering (EtherCAT working counter, CAN heartbeat: 0x8130).
    BusLost = 7,
    /// The safe-torque-off input opened (0x5441).
    SafeTorqueOff = 8,
    /// The emulated arm's state went non-finite (emulator only; status bit `NUMERICAL_FAULT`).
    Numerical = 9,
    /// Another fault of the drive: its own error code is in the sample's `fault_detail`.
    Other = 10,
}

impl FaultCode {
    /// Every fault code: code, name, meaning.
    pub const NAMES: [(u32, &str, &str); 11] = [
        (0, "None", "no fault"),
        (1, "Overcurrent", "a phase current beyond the drive's limit"),
        (2, "Overvoltage", "DC-link overvoltage"),
        (3, "Undervoltage", "DC-link undervoltage"),
        (4, "OverTemperature", "drive or motor over-temperature"),
        (5, "Encoder", "the position encoder failed"),
        (
            6,
            "FollowingError",
            "the position left its following-error window",
        ),
        (7, "BusLost", "the fieldbus stopped answering"),
        (8, "SafeTorqueOff", "the safe-torque-off input opened"),
        (9, "Numerical", "the emulated arm's state went non-finite"),
        (
            10,
            "Other",
            "another fault of the drive (its own code in fault_detail)",
        ),
    ];

    /// The fault of a wire code, `None` for an unknown code.
    pub fn from_code(c: u32) -> Option<Self> {
        use FaultCode::*;
        [
            None,
            Overcurrent,
            Overvoltage,
            Undervoltage,
            OverTemperature,
            Encoder,
            FollowingError,
            BusLost,
            SafeTorqueOff,
            Numerical,
            Other,
        ]
        .into_iter()
        .find(|f| *f as u32 == c)
    }

    /// The contract's CiA 402 error code (object 0x603F) of the fault, for a drive that has
    /// none of its own or answers an injection whose value is 0 (the contract's "Faults"
    /// table): 0 for none, the emulator's numerical fault and "other".
    ///
    /// ```
    /// use flexhil_core::signals::FaultCode;
    /// assert_eq!(FaultCode::Encoder.error_code(), 0x7305);
    /// assert_eq!(FaultCode::Other.error_code(), 0);
    /// ```
    pub const fn error_code(self) -> u32 {
        match self {
            FaultCode::Overcurrent => 0x2310,
            FaultCode::Overvoltage => 0x3210,
            FaultCode::Undervoltage => 0x3220,
            FaultCode::OverTemperature => 0x4310,
            FaultCode::Encoder => 0x7305,
            FaultCode::FollowingError => 0x8611,
            FaultCode::BusLost => 0x8130,
            FaultCode::SafeTorqueOff => 0x5441,
            FaultCode::None | FaultCode::Numerical | FaultCode::Other => 0,
        }
    }

    /// The fault's name in plain words ("encoder", "over-temperature", …).
    pub fn words(self) -> &'static str {
        match self {
            FaultCode::None => "no fault",
            FaultCode::Overcurrent => "overcurrent",
            FaultCode::Overvoltage => "overvoltage",
            FaultCode::Undervoltage => "undervoltage",
            FaultCode::OverTemperature => "over-temperature",
            FaultCode::Encoder => "encoder fault",
            FaultCode::FollowingError => "following error",
            FaultCode::BusLost => "bus lost",
            FaultCode::SafeTorqueOff => "safe torque off",
            FaultCode::Numerical => "numerical fault of the emulated arm",
            FaultCode::Other => "drive fault",
        }
    }

    /// The name accepted on command lines (`encoder`, `over-temperature`, …).
    pub fn from_words(s: &str) -> Option<Self> {
        let s = s.trim().to_ascii_lowercase().replace('_', "-");
        Self::NAMES
            .iter()
            .filter_map(|(c, _, _)| Self::from_code(*c))
            .find(|f| {
                f.words() == s
                    || f.words().split(' ').next() == Some(s.as_str())
                    || format!("{f:?}").to_ascii_lowercase() == s.replace('-', "")
            })
    }
}

/// A fault a drive reports from its `write` or `read` (`flexhil_driver::Drive`): its
/// [`FaultCode`] and the drive's own error code (CiA 402 object 0x603F, a vendor code; 0 if
/// none).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Fault {
    /// Why.
    pub code: FaultCode,
    /// The drive's own error code (0: none).
    pub detail: u32,
}

impl Fault {
    /// A fault with no detail.
    pub const fn new(code: FaultCode) -> Self {
        Fault { code, detail: 0 }
    }
}

impl std::fmt::Display for Fault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} (fault code {})", self.code.words(), self.code as u32)?;
        if self.detail != 0 {
            write!(f, ", the drive's error code 0x{:04X}", self.detail)?;
        }
        Ok(())
    }
}

impl std::error::Error for Fault {}

/// Status bits carried by a [`Measurement`].
pub mod status {
    /// The last torque command held NaN or infinity and was replaced by zero.
    pub const NON_FINITE_TORQUE: u32 = 1 << 0;
    /// The last torque command exceeded the limit and was saturated.
    pub const TORQUE_SATURATED: u32 = 1 << 1;
    /// The emulated contact pulled on the tip (`f_n < 0`): unphysical for a real surface.
    pub const CONTACT_PULLING: u32 = 1 << 2;
    /// The plant's mass matrix could not be factorised: the state is held.
    pub const NUMERICAL_FAULT: u32 = 1 << 3;
    /// Commands were late for longer than allowed: the safe action is applied.
    pub const SAFE_ACTION: u32 = 1 << 4;
    /// The command used this tick is a held (stale) one.
    pub const COMMAND_HELD: u32 = 1 << 5;
    /// A command that answered the expected sample held NaN or infinity: it was refused (a
    /// miss), never applied.
    pub const COMMAND_REFUSED: u32 = 1 << 6;
    /// Every bit defined above (a driver sets no other).
    pub const ALL: u32 = (1 << 7) - 1;

    /// Every bit with its name and meaning, in bit order (for schemas and reports; a test
    /// keeps it in step with the constants above).
    pub const NAMES: [(u32, &str, &str); 7] = [
        (
            NON_FINITE_TORQUE,
            "NON_FINITE_TORQUE",
            "the last command held NaN or infinity and was replaced by zero",
        ),
        (
            TORQUE_SATURATED,
            "TORQUE_SATURATED",
            "the last command exceeded the torque limit and was saturated",
        ),
        (
            CONTACT_PULLING,
            "CONTACT_PULLING",
            "the emulated contact pulled on the tip (f_n < 0)",
        ),
        (
            NUMERICAL_FAULT,
            "NUMERICAL_FAULT",
            "the plant's state went non-finite: it holds its last good state",
        ),
        (
            SAFE_ACTION,
            "SAFE_ACTION",
            "commands were late for longer than allowed: the safe action is applied",
        ),
        (
            COMMAND_HELD,
            "COMMAND_HELD",
            "the command used this tick is a held (stale) one",
        ),
        (
            COMMAND_REFUSED,
            "COMMAND_REFUSED",
            "a command answering the expected sample held NaN or infinity and was refused",
        ),
    ];

    /// The names of the bits set in `word`, e.g. `"SAFE_ACTION|COMMAND_HELD"` (`""` for 0).
    pub fn names(word: u32) -> String {
        let mut out = String::new();
        for (bit, name, _) in NAMES {
            if word & bit != 0 {
                if !out.is_empty() {
                    out.push('|');
                }
                out.push_str(name);
            }
        }
        if word & !ALL != 0 {
            if !out.is_empty() {
                out.push('|');
            }
            out.push_str(&format!("UNKNOWN(0x{:x})", word & !ALL));
        }
        out
    }
}

/// Joint torques commanded to the drivers, N·m.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TorqueCommand {
    /// `τ1` (joint 1 against the base) and `τ2` (joint 2, link 1 against link 2's shaft), N·m.
    pub tau_n_m: [f64; 2],
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each reading of a measurement, settable by index.
    fn with(i: usize, x: f64) -> Measurement {
        let mut m = Measurement::default();
        match i {
            0 => m.theta_rad[0] = x,
            1 => m.theta_rad[1] = x,
            2 => m.dtheta_rad_per_s[0] = x,
            3 => m.dtheta_rad_per_s[1] = x,
            4 => m.tip_deflection_m = x,
            5 => m.tip_force_axial_n = x,
            _ => m.tip_force_transverse_n = x,
        }
        m
    }

    const BOUNDS: [f64; 7] = [
        plausible::ANGLE_RAD,
        plausible::ANGLE_RAD,
        plausible::RATE_RAD_PER_S,
        plausible::RATE_RAD_PER_S,
        plausible::DEFLECTION_M,
        plausible::FORCE_N,
        plausible::FORCE_N,
    ];

    #[test]
    fn a_reading_on_its_bound_is_plausible_and_the_next_number_beyond_is_not() {
        assert!(Measurement::default().plausible());
        for (i, b) in BOUNDS.into_iter().enumerate() {
            for sign in [1.0, -1.0] {
                assert!(with(i, sign * b).plausible(), "reading {i} at {}", sign * b);
                let beyond = sign * f64::from_bits(b.to_bits() + 1);
                assert!(!with(i, beyond).plausible(), "reading {i} at {beyond}");
            }
        }
    }

    /// `docs/driver-contract.md` states the bounds these constants are.
    #[test]
    fn the_driver_contract_states_these_bounds() {
        let doc = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../docs/driver-contract.md"
        ))
        .expect("docs/driver-contract.md");
        for said in [
            format!("\\|θ\\| ≤ {} rad", plausible::ANGLE_RAD),
            format!("\\|θ̇\\| ≤ {} rad/s", plausible::RATE_RAD_PER_S),
            format!("\\|w_E\\| ≤ {} m", plausible::DEFLECTION_M),
            format!("\\|F\\| ≤ {:e} N", plausible::FORCE_N),
        ] {
            assert!(
                doc.contains(&said),
                "docs/driver-contract.md lacks {said:?}"
            );
        }
    }

    #[test]
    fn a_non_finite_reading_is_implausible_and_the_time_stamp_is_not_a_reading() {
        for i in 0..BOUNDS.len() {
            for x in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                assert!(!with(i, x).plausible(), "reading {i} = {x}");
            }
        }
        let m = Measurement {
            t_s: f64::NAN,
            ..Measurement::default()
        };
        assert!(m.plausible());
    }
}
