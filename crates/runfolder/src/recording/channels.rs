//! The channels of a run's recording and the samples they hold, as the contract's channel
//! table (`flexhil_wire::channels::CHANNELS`) says: each wire sample with its schema
//! annotated with what its codes and bits mean; a command with its latency
//! ([`RecordedCommand`]); and an event with its names ([`RecordedEvent`]). The HIL recorder
//! and the offline writer (`flexhil sim --out`) open their channels through [`open`] (ROS 2
//! CDR, its `ros2msg` schema from [`ros2msg_of`]); the live view serves JSON with
//! [`schema_of`]'s JSON Schema. Both schemas come from the same serde derive.

use crate::recording::{ros2msg, Channel, Recording, RecordingError};
use flexhil_wire::channels::{ChannelKind, Recorded};
use flexhil_wire::{
    EventKind, EventSample, GroundTruthSample, ParameterSample, SensorSample, ShadowSample, Source,
    TelemetrySample, TorqueCommandSample,
};
use serde::Serialize;
use std::collections::BTreeMap;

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

/// The `ros2msg` schema of `kind`'s channel as recorded (CDR), each field commented with its
/// description (the sample's doc comment, or what its codes and bits mean).
pub fn ros2msg_of(kind: ChannelKind) -> Result<String, RecordingError> {
    let row = kind.row();
    let name = ros2msg::type_name(row.type_name);
    let notes = flexhil_wire::meaning::field_notes(row.type_name);
    // every Option of an example is Some: a None would not say what it holds
    let command = RecordedCommand {
        command: TorqueCommandSample::default(),
        sensor_to_command_ns: Some(0),
    };
    let event = RecordedEvent::of(EventSample::default());
    match kind {
        ChannelKind::Sensor => described(&SensorSample::default(), &name, &notes),
        ChannelKind::Command => described(&command, &name, &notes),
        ChannelKind::Telemetry => described(&TelemetrySample::default(), &name, &notes),
        ChannelKind::Truth => described(&GroundTruthSample::default(), &name, &notes),
        ChannelKind::Events => described(&event, &name, &notes),
        ChannelKind::Shadow => described(&ShadowSample::default(), &name, &notes),
        ChannelKind::Parameters => described(&ParameterSample::default(), &name, &notes),
    }
}

/// `example`'s `ros2msg` schema, its fields commented with their JSON Schema descriptions
/// (the doc comments) or `notes`.
fn described<T: Serialize + schemars::JsonSchema>(
    example: &T,
    name: &str,
    notes: &[(&str, String)],
) -> Result<String, RecordingError> {
    let schema = serde_json::to_value(schemars::schema_for!(T))?;
    let mut descriptions = BTreeMap::new();
    if let Some(props) = schema.get("properties").and_then(|p| p.as_object()) {
        for (field, p) in props {
            if let Some(d) = p.get("description").and_then(|d| d.as_str()) {
                descriptions.insert(field.clone(), d.to_string());
            }
        }
    }
    for (field, text) in notes {
        descriptions.insert(field.to_string(), text.clone());
    }
    Ok(ros2msg::schema_of(example, name, &descriptions)?)
}

/// Open `kind`'s channel in `rec` as ROS 2 CDR: its row's topic, its type name as a ROS 2
/// name ([`ros2msg::type_name`]) and its recorded schema ([`ros2msg_of`]).
pub fn open(rec: &mut Recording, kind: ChannelKind) -> Result<Channel, RecordingError> {
    let row = kind.row();
    rec.channel_cdr(
        row.topic,
        &ros2msg::type_name(row.type_name),
        &ros2msg_of(kind)?,
    )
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

#[cfg(test)]
mod cdr_tests {
    use super::*;
    use crate::recording::{read, schemas, Decoder};
    use flexhil_wire::channels::CHANNELS;

    /// Every row's schema is generated, names only ROS 2 types, and says what codes mean.
    #[test]
    fn every_row_has_a_ros2msg_schema_with_its_descriptions() {
        for row in CHANNELS {
            let text = ros2msg_of(row.kind).unwrap();
            let parsed = ros2msg::parse(&text).unwrap();
            assert!(parsed.msgs[0].iter().any(|f| f.name == "seq"), "{text}");
            for f in added_fields(row.recorded) {
                assert!(parsed.msgs[0].iter().any(|g| g.name == *f), "{f}: {text}");
            }
        }
        let sensor = ros2msg_of(ChannelKind::Sensor).unwrap();
        assert!(sensor.contains("float64[2] theta_rad"), "{sensor}");
        assert!(sensor.contains("2 = Active"), "{sensor}");
        let command = ros2msg_of(ChannelKind::Command).unwrap();
        assert!(
            command.contains("uint64[<=1] sensor_to_command_ns"),
            "{command}"
        );
        let events = ros2msg_of(ChannelKind::Events).unwrap();
        assert!(events.contains("string kind_name"), "{events}");
    }

    /// A command and an event written as CDR come back field for field, every float bit for
    /// bit (NaN, infinities, a subnormal, -0), the option both ways, the names as strings.
    #[test]
    fn recorded_samples_come_back_bit_for_bit() {
        let dir = std::env::temp_dir().join(format!("flexhil-cdr-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("t.mcap");
        let mut rec = Recording::create(&p).unwrap();
        let cmd = open(&mut rec, ChannelKind::Command).unwrap();
        let ev = open(&mut rec, ChannelKind::Events).unwrap();
        let odd = [f64::NAN, f64::NEG_INFINITY, 1e-310, -0.0];
        let mut sent = Vec::new();
        for (i, x) in odd.iter().enumerate() {
            let c = TorqueCommandSample {
                seq: i as u64,
                answers_seq: u64::MAX - i as u64,
                tau_n_m: [*x, f64::INFINITY],
                ..TorqueCommandSample::default()
            };
            let latency = (i % 2 == 0).then_some(1234 + i as u64);
            rec.write(
                cmd,
                10 + i as u64,
                &RecordedCommand {
                    command: c,
                    sensor_to_command_ns: latency,
                },
            )
            .unwrap();
            sent.push((c, latency));
        }
        let e = EventSample {
            seq: 7,
            kind: 4,
            source: 1,
            ..EventSample::default()
        };
        rec.write(ev, 20, &RecordedEvent::of(e)).unwrap();
        rec.finish().unwrap();
        let back: Vec<(u64, TorqueCommandSample)> = read(&p, "flexhil/command").unwrap();
        for ((_, got), (want, _)) in back.iter().zip(&sent) {
            assert_eq!(got.seq, want.seq);
            assert_eq!(got.answers_seq, want.answers_seq);
            for k in 0..2 {
                assert_eq!(got.tau_n_m[k].to_bits(), want.tau_n_m[k].to_bits());
            }
        }
        let shown = crate::recording::messages(&p, "flexhil/command").unwrap();
        // as a viewer shows it: the bounded sequence of none or one
        assert_eq!(shown[0]["sensor_to_command_ns"], serde_json::json!([1234]));
        assert_eq!(shown[1]["sensor_to_command_ns"], serde_json::json!([]));
        assert_eq!(shown[1]["tau_n_m"][0], "-Infinity");
        let events = crate::recording::messages(&p, "flexhil/events").unwrap();
        assert_eq!(events[0]["kind_name"], "SafeAction");
        let evs: Vec<(u64, EventSample)> = read(&p, "flexhil/events").unwrap();
        assert_eq!(evs[0].1, e);
        let s = schemas(&p).unwrap();
        assert_eq!(
            s["flexhil/command"].0,
            ros2msg::type_name(ChannelKind::Command.row().type_name)
        );
        assert!(s["flexhil/command"]
            .1
            .as_str()
            .unwrap()
            .contains("float64[2] tau_n_m"));
        let _ = Decoder::default();
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

#[cfg(test)]
mod old_recordings {
    use super::*;
    use crate::recording::{messages, read};

    /// A recording made before CDR (JSON channels with JSON Schemas) reads as it did; a
    /// channel in an encoding no reader here knows is refused, named, with what is read.
    #[test]
    fn a_json_recording_still_reads_and_an_unknown_encoding_is_named() {
        let dir = std::env::temp_dir().join(format!("flexhil-old-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("old.mcap");
        let mut rec = Recording::create(&p).unwrap();
        let row = ChannelKind::Command.row();
        let ch = rec
            .channel_with_schema(row.topic, row.type_name, &schema_of(row.kind).unwrap())
            .unwrap();
        let c = TorqueCommandSample {
            seq: 3,
            tau_n_m: [0.1 + 0.2, f64::NAN],
            ..TorqueCommandSample::default()
        };
        let r = RecordedCommand {
            command: c,
            sensor_to_command_ns: Some(5),
        };
        rec.write(ch, 1, &r).unwrap();
        rec.finish().unwrap();
        let back: Vec<(u64, TorqueCommandSample)> = read(&p, row.topic).unwrap();
        assert_eq!(back[0].1.seq, 3);
        assert_eq!(back[0].1.tau_n_m[0].to_bits(), (0.1f64 + 0.2).to_bits());
        assert!(back[0].1.tau_n_m[1].is_nan());
        assert_eq!(
            messages(&p, row.topic).unwrap()[0]["sensor_to_command_ns"],
            5
        );

        let q = dir.join("proto.mcap");
        let mut w =
            mcap::Writer::new(std::io::BufWriter::new(std::fs::File::create(&q).unwrap())).unwrap();
        let sid = w.add_schema("x.Sample", "protobuf", b"").unwrap();
        let cid = w
            .add_channel(sid, "flexhil/sensor", "protobuf", &Default::default())
            .unwrap();
        let header = mcap::records::MessageHeader {
            channel_id: cid,
            sequence: 1,
            log_time: 1,
            publish_time: 1,
        };
        w.write_to_known_channel(&header, b"\x08\x01").unwrap();
        w.finish().unwrap();
        drop(w);
        let e = read::<SensorSample>(&q, "flexhil/sensor")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("flexhil/sensor") && e.contains("`protobuf`") && e.contains("`cdr`"),
            "{e}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
