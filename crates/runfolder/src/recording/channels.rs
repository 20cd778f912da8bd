//! The channels of a run's recording and the samples they hold: each wire sample (from
//! `crates/wire`) with its schema annotated with what its codes and bits mean; a command
//! with its latency ([`RecordedCommand`]); and an event with its names ([`RecordedEvent`])
//! (`flexhil_scenario::model_wire` makes the samples from the law's and the plant's values). The HIL recorder and the offline writer (`flexhil sim --out`)
//! both record through here, so one reader serves both.

use crate::recording::{Channel, JsonSchema, Recording, RecordingError};
use flexhil_wire::WireSample;
use flexhil_wire::{EventKind, EventSample, SensorSample, Source, TorqueCommandSample};
use serde::Serialize;

/// A channel of `T` recorded as `R` (`T` with more fields), its schema annotated with what
/// the codes and bits of `T` mean.
pub fn channel_recorded_as<T: WireSample, R: JsonSchema>(
    rec: &mut Recording,
    topic: &str,
) -> Result<Channel, RecordingError> {
    let schema = T::TYPE_NAME;
    rec.channel_with_notes::<R>(topic, schema, &flexhil_wire::meaning::field_notes(schema))
}

/// A channel of `T` on `topic`, its schema annotated with what its codes and bits mean.
pub fn channel<T: JsonSchema + WireSample>(
    rec: &mut Recording,
    topic: &str,
) -> Result<Channel, RecordingError> {
    channel_recorded_as::<T, T>(rec, topic)
}

/// A command as the recording holds it: the sample, and how long after its sensor sample it
/// was sent (a viewer cannot subtract one message's stamp from another's).
#[derive(Serialize, schemars::JsonSchema)]
pub struct RecordedCommand {
    /// The sample.
    #[serde(flatten)]
    pub command: TorqueCommandSample,
    /// `t_send_ns` − the answered sensor sample's `t_mono_ns`, ns (absent: that sample was
    /// not seen).
    pub sensor_to_command_ns: Option<u64>,
}

/// The stamps of the last sensor samples by `seq`, to time the commands that answer them.
pub struct SampleStamps(Vec<(u64, u64)>);

impl Default for SampleStamps {
    fn default() -> Self {
        SampleStamps(vec![(u64::MAX, 0); 4096])
    }
}

impl SampleStamps {
    /// Note a sensor sample.
    pub fn see(&mut self, s: &SensorSample) {
        let n = self.0.len();
        self.0[(s.seq % n as u64) as usize] = (s.seq, s.t_mono_ns);
    }

    /// The command with its latency.
    pub fn command(&self, c: &TorqueCommandSample) -> RecordedCommand {
        let n = self.0.len();
        let (seq, t) = self.0[(c.answers_seq % n as u64) as usize];
        RecordedCommand {
            command: *c,
            sensor_to_command_ns: (seq == c.answers_seq).then(|| c.t_send_ns.saturating_sub(t)),
        }
    }
}

/// An event as the recording holds it: the sample, and the names of its source and kind, so
/// that a viewer (Foxglove, PlotJuggler) shows `SafeAction`, not `4`.
#[derive(Serialize, schemars::JsonSchema)]
pub struct RecordedEvent {
    /// The sample.
    #[serde(flatten)]
    pub event: EventSample,
    /// The name of `source` (`Plant`, `Controller`, …).
    pub source_name: &'static str,
    /// The name of `kind` (`Ready`, `SafeAction`, …).
    pub kind_name: &'static str,
}

impl RecordedEvent {
    /// The event with its names (`Unknown` for a code no process of this version sends).
    pub fn of(event: EventSample) -> Self {
        let name = |rows: &[(u32, &'static str, &'static str)], c: u32| {
            rows.iter()
                .find(|r| r.0 == c)
                .map(|r| r.1)
                .unwrap_or("Unknown")
        };
        RecordedEvent {
            source_name: name(&Source::NAMES, event.source),
            kind_name: name(&EventKind::NAMES, event.kind),
            event,
        }
    }
}
