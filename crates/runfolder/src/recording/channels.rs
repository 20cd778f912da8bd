//! The channels of a run's recording and the samples they hold, as the contract's channel
//! table (`flexhil_wire::channels::CHANNELS`) says: each wire sample with its schema
//! annotated with what its codes and bits mean; a command with its latency
//! ([`RecordedCommand`]); and an event with its names ([`RecordedEvent`]). The HIL recorder,
//! the live view and the offline writer (`flexhil sim --out`) all open their channels through
//! [`open`] and [`schema_of`], so one reader serves both.

use crate::recording::{Channel, Recording, RecordingError};
use flexhil_wire::channels::{ChannelKind, Recorded};
use flexhil_wire::{
    EventKind, EventSample, GroundTruthSample, ParameterSample, SensorSample, ShadowSample, Source,
    TelemetrySample, TorqueCommandSample,
};
use serde::Serialize;

/// The JSON Schema of `kind`'s channel as recorded (its row's [`Recorded`]: a command with its
/// latency, an event with its names), annotated with what its codes and bits mean: the
/// recording's and the live view's schema.
pub fn schema_of(kind: ChannelKind) -> Result<Vec<u8>, RecordingError> {
    let notes = flexhil_wire::meaning::field_notes(kind.row().type_name);
    match kind {
        ChannelKind::Sensor => crate::recording::json_schema::<SensorSample>(&notes),
        ChannelKind::Command => crate::recording::json_schema::<RecordedCommand>(&notes),
        ChannelKind::Telemetry => crate::recording::json_schema::<TelemetrySample>(&notes),
        ChannelKind::Truth => crate::recording::json_schema::<GroundTruthSample>(&notes),
        ChannelKind::Events => crate::recording::json_schema::<RecordedEvent>(&notes),
        ChannelKind::Shadow => crate::recording::json_schema::<ShadowSample>(&notes),
        ChannelKind::Parameters => crate::recording::json_schema::<ParameterSample>(&notes),
    }
}

/// Open `kind`'s channel in `rec`: its row's topic, type name and recorded schema.
pub fn open(rec: &mut Recording, kind: ChannelKind) -> Result<Channel, RecordingError> {
    let row = kind.row();
    rec.channel_with_schema(row.topic, row.type_name, &schema_of(kind)?)
}

/// The fields a row's [`Recorded`] adds to its sample, for the check that the schema says
/// what the table says.
pub fn added_fields(recorded: Recorded) -> &'static [&'static str] {
    match recorded {
        Recorded::AsSent => &[],
        Recorded::WithLatency => &["sensor_to_command_ns"],
        Recorded::WithNames => &["source_name", "kind_name"],
    }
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

#[cfg(test)]
mod tests {
    use super::*;
    use flexhil_wire::channels::CHANNELS;

    /// Every row's recorded schema holds the fields its `recorded` says it adds, and none of
    /// the others': the table and the recording's form of each sample agree.
    #[test]
    fn each_channel_is_recorded_as_its_row_says() {
        let all = ["sensor_to_command_ns", "source_name", "kind_name"];
        for row in CHANNELS {
            let schema: serde_json::Value =
                serde_json::from_slice(&schema_of(row.kind).unwrap()).unwrap();
            let props = schema["properties"].as_object().unwrap();
            assert!(props.contains_key("seq"), "{}", row.topic);
            for f in all {
                let added = added_fields(row.recorded).contains(&f);
                assert_eq!(props.contains_key(f), added, "{} field {f}", row.topic);
            }
        }
    }
}
