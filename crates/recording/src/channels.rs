//! The channels of a run's recording and the samples they hold: each wire sample (from
//! `crates/wire`) with its schema annotated with what its codes and bits mean; a command
//! with its latency ([`RecordedCommand`]); an event with its names ([`RecordedEvent`]); and
//! the in-process values a sample is made from or read back as (the controller's telemetry,
//! the plant's ground truth). The HIL recorder and the offline writer (`flexhil sim --out`)
//! both record through here, so one reader serves both.

use crate::{Channel, JsonSchema, Recording, RecordingError};
use flexhil_wire::{
    EventKind, EventSample, GroundTruthSample, SensorSample, Source, TelemetrySample,
    TorqueCommandSample, WIRE_VERSION,
};
use iceoryx2::prelude::ZeroCopySend;
use serde::Serialize;

/// A channel of `T` recorded as `R` (`T` with more fields), its schema annotated with what
/// the codes and bits of `T` mean.
pub fn channel_recorded_as<T: ZeroCopySend, R: JsonSchema>(
    rec: &mut Recording,
    topic: &str,
) -> Result<Channel, RecordingError> {
    // SAFETY: `type_name` returns the literal of the sample's `type_name` attribute.
    let schema = unsafe { <T as ZeroCopySend>::type_name() };
    rec.channel_with_notes::<R>(topic, schema, &flexhil_wire::meaning::field_notes(schema))
}

/// A channel of `T` on `topic`, its schema annotated with what its codes and bits mean.
pub fn channel<T: JsonSchema + ZeroCopySend>(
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

/// The telemetry sample of a controller step (published by the controller process, written
/// by the offline writer). No allocation.
#[inline]
pub fn telemetry_sample(
    t: &flexhil_control::Telemetry,
    seq: u64,
    answers: u64,
    t_mono_ns: u64,
    compute_ns: u64,
) -> TelemetrySample {
    let a = t.learning_rate;
    TelemetrySample {
        version: WIRE_VERSION,
        reserved: 0,
        seq,
        answers_seq: answers,
        t_mono_ns,
        compute_ns,
        e_rad: t.e_rad,
        nu1d_rad: t.nu1d_rad,
        force_desired_n: t.force_desired_n,
        force_estimate_n: t.force_estimate_n,
        network_output_n_m: t.network_output_n_m,
        learning_error_n_m: t.learning_error_n_m,
        learning_rate: [a[0][0], a[0][1], a[0][2], a[1][0], a[1][1], a[1][2]],
    }
}

/// The ground truth a sample of the truth channel carries, whoever published it (the tip
/// force is not on the wire: 0). The recorder's figures and the readers of a recording take
/// the truth from here, never from the emulator.
pub fn truth_of(s: &GroundTruthSample) -> flexhil_plant::Truth {
    flexhil_plant::Truth {
        t_s: s.t_s,
        n_modes: s.n_modes as usize,
        theta_rad: s.theta_rad,
        dtheta_rad_per_s: s.dtheta_rad_per_s,
        q_m: s.q_m,
        dq_m_per_s: s.dq_m_per_s,
        tip_deflection_m: s.tip_deflection_m,
        tip_xy_m: s.tip_xy_m,
        contact_force_n: s.contact_force_n,
        tip_force_axial_n: 0.0,
        tip_force_transverse_n: 0.0,
        constraint_m: s.constraint_m,
        applied_torque_n_m: s.applied_torque_n_m,
        energy_j: s.energy_j,
    }
}
