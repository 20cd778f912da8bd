//! What the codes and bits of the samples mean, as text for the recording's JSON Schemas
//! (Foxglove, PlotJuggler and a Python reader show the schema, not the Rust docs).

use crate::{status, CommandOutcome, DriveState, EventKind, FaultCode, Source};

fn codes(rows: &[(u32, &str, &str)]) -> String {
    rows.iter()
        .map(|(c, n, m)| format!("{c} = {n} ({m})"))
        .collect::<Vec<_>>()
        .join("; ")
}

/// The status word's bits.
pub fn status_bits() -> String {
    let bits = status::NAMES
        .iter()
        .map(|(b, n, m)| format!("bit {} (value {b}) {n}: {m}", b.trailing_zeros()))
        .collect::<Vec<_>>()
        .join("; ");
    format!("Status bits, OR-ed: {bits}. No other bit is set.")
}

/// The descriptions to put on the fields of the sample whose iceoryx2 type name is
/// `type_name`: `(field, description)`; empty for a sample without codes.
///
/// ```
/// use flexhil_wire::meaning::field_notes;
/// use flexhil_wire::{SensorSample, TelemetrySample, WireSample};
///
/// let notes = field_notes(SensorSample::TYPE_NAME);
/// let (_, state) = notes.iter().find(|(f, _)| *f == "drive_state").unwrap();
/// assert!(state.contains("1 = Inactive") && state.contains("3 = Fault"), "{state}");
/// assert!(field_notes(TelemetrySample::TYPE_NAME).is_empty(), "the telemetry has no codes");
/// ```
pub fn field_notes(type_name: &str) -> Vec<(&'static str, String)> {
    let base = type_name.split(".v").next().unwrap_or(type_name);
    match base {
        "flexhil.SensorSample" => vec![
            ("status", status_bits()),
            (
                "drive_state",
                format!(
                    "The driver's lifecycle state: {}.",
                    codes(&DriveState::NAMES)
                ),
            ),
            (
                "command",
                format!(
                    "What this cycle did with the command answering the previous sample (1 only \
                     when that command is the torque the drive took; 0 while inactive and in \
                     fault, the fault cycle included): {}.",
                    codes(&CommandOutcome::NAMES)
                ),
            ),
            (
                "fault_code",
                format!(
                    "Why the drive is in fault (0 unless drive_state is 3; it stays until a \
                     reset request): {}.",
                    codes(&FaultCode::NAMES)
                ),
            ),
            (
                "fault_detail",
                "The drive's own error code for the fault (CiA 402 object 0x603F or a vendor \
                 code; 0 if none)."
                    .to_string(),
            ),
        ],
        "flexhil.EmulatorGroundTruth" => vec![("status", status_bits())],
        "flexhil.ShadowSample" => vec![(
            "status",
            format!(
                "Status bits, OR-ed: {}.",
                crate::shadow_status::NAMES
                    .iter()
                    .map(|(b, n, m)| format!("bit {} (value {b}) {n}: {m}", b.trailing_zeros()))
                    .collect::<Vec<_>>()
                    .join("; ")
            ),
        )],
        "flexhil.TorqueCommand" => vec![(
            "status",
            "Reserved for the controller's fault bits; none are defined, always 0.".to_string(),
        )],
        "flexhil.Event" => vec![
            (
                "source",
                format!(
                    "The process that sent the event: {}.",
                    codes(&Source::NAMES)
                ),
            ),
            (
                "kind",
                format!("What the event reports: {}.", codes(&EventKind::NAMES)),
            ),
            (
                "code",
                "Kind-specific code, as the kind's description says (0 where it says nothing)."
                    .to_string(),
            ),
            (
                "value",
                "Kind-specific value, as the kind's description says (0 where it says nothing)."
                    .to_string(),
            ),
        ],
        _ => Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_bit_state_outcome_and_event_is_named_once_in_step_with_its_code() {
        let mut all = 0;
        for (i, (b, _, _)) in status::NAMES.iter().enumerate() {
            assert_eq!(*b, 1 << i);
            all |= b;
        }
        assert_eq!(all, status::ALL);
        for (c, n, _) in DriveState::NAMES {
            assert_eq!(format!("{:?}", DriveState::from_code(c).unwrap()), n);
        }
        for (c, n, _) in CommandOutcome::NAMES {
            assert_eq!(format!("{:?}", CommandOutcome::from_code(c).unwrap()), n);
        }
        for (c, n, _) in EventKind::NAMES {
            assert_eq!(format!("{:?}", EventKind::from_code(c).unwrap()), n);
        }
        assert_eq!(EventKind::NAMES.len(), 22);
        for (c, n, _) in FaultCode::NAMES {
            assert_eq!(format!("{:?}", FaultCode::from_code(c).unwrap()), n);
        }
        assert_eq!(
            status::names(status::SAFE_ACTION | status::COMMAND_HELD),
            "SAFE_ACTION|COMMAND_HELD"
        );
        assert_eq!(status::names(1 << 9), "UNKNOWN(0x200)");
        let s = status_bits();
        assert!(s.contains("bit 4 (value 16) SAFE_ACTION"), "{s}");
    }
}
