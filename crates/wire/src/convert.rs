//! Between the wire samples and the hardware interface's in-process types
//! ([`flexhil_core::signals`]): the only place a field is copied from one to the other.

use crate::{SensorSample, WIRE_VERSION};
use flexhil_core::signals::{CommandOutcome, DriveState, Measurement};

/// The measurement a sensor sample carries (unknown state or outcome codes read as
/// [`DriveState::Fault`] and [`CommandOutcome::NotApplied`]: never as "applied"; nor does any
/// sample of a drive in fault, whatever its `command` says, so a controller never integrates
/// or learns from a faulted interval).
impl From<&SensorSample> for Measurement {
    #[inline]
    fn from(s: &SensorSample) -> Self {
        let drive_state = DriveState::from_code(s.drive_state).unwrap_or(DriveState::Fault);
        Measurement {
            t_s: s.t_s,
            theta_rad: s.theta_rad,
            dtheta_rad_per_s: s.dtheta_rad_per_s,
            tip_deflection_m: s.tip_deflection_m,
            tip_force_axial_n: s.tip_force_axial_n,
            tip_force_transverse_n: s.tip_force_transverse_n,
            status: s.status,
            drive_state,
            command: match drive_state {
                DriveState::Active => {
                    CommandOutcome::from_code(s.command).unwrap_or(CommandOutcome::NotApplied)
                }
                DriveState::Inactive | DriveState::Fault => CommandOutcome::NotApplied,
            },
        }
    }
}

impl SensorSample {
    /// The sensor sample of a measurement, with the driver's counters and clock (no fault:
    /// the host sets `fault_code` and `fault_detail`).
    ///
    /// A measurement crosses the wire unchanged, and a sample that claims its command was
    /// applied while its drive is in fault reads as not applied:
    ///
    /// ```
    /// use flexhil_core::signals::Measurement;
    /// use flexhil_wire::{CommandOutcome, DriveState, SensorSample, WIRE_VERSION};
    ///
    /// let m = Measurement {
    ///     t_s: 0.25,
    ///     theta_rad: [0.4, 1.2],
    ///     tip_force_axial_n: 9.5,
    ///     drive_state: DriveState::Active,
    ///     command: CommandOutcome::Held,
    ///     ..Measurement::default()
    /// };
    /// let s = SensorSample::from_measurement(&m, 7, 9, 1_000_000);
    /// assert_eq!((s.version, s.seq, s.tick, s.drive_state), (WIRE_VERSION, 7, 9, 2));
    /// assert_eq!(Measurement::from(&s), m);
    ///
    /// let lying = SensorSample {
    ///     drive_state: DriveState::Fault as u32,
    ///     command: CommandOutcome::Applied as u32,
    ///     ..s
    /// };
    /// assert_eq!(Measurement::from(&lying).command, CommandOutcome::NotApplied);
    /// ```
    #[inline]
    pub fn from_measurement(m: &Measurement, seq: u64, tick: u64, t_mono_ns: u64) -> Self {
        SensorSample {
            version: WIRE_VERSION,
            status: m.status,
            drive_state: m.drive_state as u32,
            command: m.command as u32,
            fault_code: 0,
            fault_detail: 0,
            seq,
            tick,
            t_mono_ns,
            t_s: m.t_s,
            theta_rad: m.theta_rad,
            dtheta_rad_per_s: m.dtheta_rad_per_s,
            tip_deflection_m: m.tip_deflection_m,
            tip_force_axial_n: m.tip_force_axial_n,
            tip_force_transverse_n: m.tip_force_transverse_n,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_measurement_survives_the_wire() {
        let m = Measurement {
            t_s: 1.5,
            theta_rad: [0.4, 1.1],
            dtheta_rad_per_s: [0.1, -0.2],
            tip_deflection_m: 1e-4,
            tip_force_axial_n: 7.0,
            tip_force_transverse_n: -6.0,
            status: 0b10_0000,
            drive_state: DriveState::Active,
            command: CommandOutcome::Held,
        };
        let s = SensorSample::from_measurement(&m, 7, 9, 123);
        assert_eq!(
            (s.seq, s.tick, s.t_mono_ns, s.version),
            (7, 9, 123, WIRE_VERSION)
        );
        assert_eq!(Measurement::from(&s), m);
        let bad = SensorSample {
            drive_state: 77,
            command: 77,
            ..s
        };
        let m2 = Measurement::from(&bad);
        assert_eq!(m2.drive_state, DriveState::Fault);
        assert!(!m2.command.applied());
        // a faulted or inactive drive's sample never reads as applied, whatever it claims
        for state in [DriveState::Fault, DriveState::Inactive] {
            let lying = SensorSample {
                drive_state: state as u32,
                command: CommandOutcome::Applied as u32,
                ..s
            };
            assert_eq!(
                Measurement::from(&lying).command,
                CommandOutcome::NotApplied
            );
        }
    }
}
