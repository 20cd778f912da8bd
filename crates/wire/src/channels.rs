//! The channels of a run, one row each: the one table the recorder, the live-view monitor,
//! the run folder's reader and the offline writer iterate (each with a `match` on
//! [`ChannelKind`], so a new row is a compile error at every place that must handle it).
//! Needs no iceoryx2: the offline reader and writer use it too.
//!
//! `flexhil/sensor/ready` is not a channel: an iceoryx2 event service that wakes the
//! controller, it carries no sample and is not recorded.

use crate::{
    service, EventSample, GroundTruthSample, ParameterSample, SensorSample, ShadowSample,
    TelemetrySample, TorqueCommandSample, WireSample,
};

/// Which channel, one per sample type: the key each place matches on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ChannelKind {
    /// [`SensorSample`].
    Sensor,
    /// [`TorqueCommandSample`].
    Command,
    /// [`TelemetrySample`].
    Telemetry,
    /// [`GroundTruthSample`].
    Truth,
    /// [`EventSample`].
    Events,
    /// [`ShadowSample`].
    Shadow,
    /// [`ParameterSample`].
    Parameters,
}

/// How a channel's samples are written to the recording (and served to a live viewer).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Recorded {
    /// The sample as sent.
    AsSent,
    /// The sample with its sensor → command latency (`sensor_to_command_ns`): a viewer cannot
    /// subtract one message's stamp from another's.
    WithLatency,
    /// The sample with the names of its source and kind (`source_name`, `kind_name`), so a
    /// viewer shows `SafeAction`, not `4`.
    WithNames,
}

/// When a run carries the channel.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Carried {
    /// Every run, HIL and offline.
    Always,
    /// Every HIL run (the offline simulator has no processes to hear).
    Hil,
    /// A HIL run whose scenario starts the shadow plant (`[shadow] enabled`).
    HilWithShadow,
}

/// One channel of the contract.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Channel {
    /// The key.
    pub kind: ChannelKind,
    /// The iceoryx2 service name and the recording's topic.
    pub topic: &'static str,
    /// The sample's type name ([`WireSample::TYPE_NAME`]): the live view's schema name, and
    /// the recording's in its ROS 2 form (`flexhil_v3/msg/SensorSample`).
    pub type_name: &'static str,
    /// What it carries, in plain words.
    pub what: &'static str,
    /// Who publishes it.
    pub publisher: &'static str,
    /// How it is recorded.
    pub recorded: Recorded,
    /// Which runs carry it.
    pub carried: Carried,
}

impl Channel {
    /// Whether a run carries this channel: `hil` (a HIL run, not the offline simulator) and
    /// `shadow` (its scenario starts the shadow plant).
    pub fn in_run(&self, hil: bool, shadow: bool) -> bool {
        match self.carried {
            Carried::Always => true,
            Carried::Hil => hil,
            Carried::HilWithShadow => hil && shadow,
        }
    }
}

/// Every channel, in [`ChannelKind`] order (the recorder's report lists them in this order).
pub const CHANNELS: [Channel; 7] = [
    Channel {
        kind: ChannelKind::Sensor,
        topic: service::SENSOR,
        type_name: SensorSample::TYPE_NAME,
        what: "what the drive measured each tick, its state and what it did with the last command",
        publisher: "the driver (the plant emulator or a real drive)",
        recorded: Recorded::AsSent,
        carried: Carried::Always,
    },
    Channel {
        kind: ChannelKind::Command,
        topic: service::COMMAND,
        type_name: TorqueCommandSample::TYPE_NAME,
        what: "the joint torques answering a sensor sample",
        publisher: "the controller",
        recorded: Recorded::WithLatency,
        carried: Carried::Always,
    },
    Channel {
        kind: ChannelKind::Telemetry,
        topic: service::TELEMETRY,
        type_name: TelemetrySample::TYPE_NAME,
        what: "the law's internals at each step (errors, networks, learning rates)",
        publisher: "the controller",
        recorded: Recorded::AsSent,
        carried: Carried::Always,
    },
    Channel {
        kind: ChannelKind::Truth,
        topic: service::TRUTH,
        type_name: GroundTruthSample::TYPE_NAME,
        what: "the emulated plant's ground truth (modes, contact force, energy)",
        publisher: "the plant emulator (a real drive publishes none)",
        recorded: Recorded::AsSent,
        carried: Carried::Always,
    },
    Channel {
        kind: ChannelKind::Events,
        topic: service::EVENTS,
        type_name: EventSample::TYPE_NAME,
        what: "lifecycle and fault events, and an operator's requests",
        publisher: "every process of the run, and `flexhil fault`",
        recorded: Recorded::WithNames,
        carried: Carried::Hil,
    },
    Channel {
        kind: ChannelKind::Shadow,
        topic: service::SHADOW,
        type_name: ShadowSample::TYPE_NAME,
        what: "the shadow plant's prediction of each sensor sample and its residuals",
        publisher: "the shadow plant",
        recorded: Recorded::AsSent,
        carried: Carried::HilWithShadow,
    },
    Channel {
        kind: ChannelKind::Parameters,
        topic: service::PARAMETERS,
        type_name: ParameterSample::TYPE_NAME,
        what: "the live parameter changes a viewer asked for and the live view admitted",
        publisher: "the live view (`flexhil run --live`)",
        recorded: Recorded::AsSent,
        carried: Carried::Hil,
    },
];

impl ChannelKind {
    /// Every kind, in table order.
    pub const ALL: [ChannelKind; 7] = [
        ChannelKind::Sensor,
        ChannelKind::Command,
        ChannelKind::Telemetry,
        ChannelKind::Truth,
        ChannelKind::Events,
        ChannelKind::Shadow,
        ChannelKind::Parameters,
    ];

    /// This kind's row of [`CHANNELS`].
    pub const fn row(self) -> &'static Channel {
        &CHANNELS[self as usize]
    }

    /// This kind's topic.
    pub const fn topic(self) -> &'static str {
        self.row().topic
    }
}

/// The row of a topic, `None` for a topic that is no channel of the contract.
pub fn of_topic(topic: &str) -> Option<&'static Channel> {
    CHANNELS.iter().find(|c| c.topic == topic)
}

/// The channels a run carries, in table order.
pub fn of_run(hil: bool, shadow: bool) -> impl Iterator<Item = &'static Channel> {
    CHANNELS.iter().filter(move |c| c.in_run(hil, shadow))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_is_in_kind_order_with_one_row_per_topic_and_type() {
        for (i, k) in ChannelKind::ALL.iter().enumerate() {
            assert_eq!(CHANNELS[i].kind, *k, "row {i}");
            assert_eq!(k.row().kind, *k);
        }
        for (i, a) in CHANNELS.iter().enumerate() {
            for b in &CHANNELS[i + 1..] {
                assert_ne!(a.topic, b.topic);
                assert_ne!(a.type_name, b.type_name);
            }
            assert_eq!(of_topic(a.topic), Some(a));
        }
        assert_eq!(of_topic(service::SENSOR_READY), None);
    }

    #[test]
    fn which_runs_carry_which_channels() {
        let topics = |hil, shadow| of_run(hil, shadow).map(|c| c.topic).collect::<Vec<_>>();
        assert_eq!(
            topics(false, true),
            [
                service::SENSOR,
                service::COMMAND,
                service::TELEMETRY,
                service::TRUTH
            ]
        );
        assert_eq!(topics(true, false).len(), 6);
        assert_eq!(topics(true, true).len(), 7);
        assert_eq!(topics(true, true)[5], service::SHADOW);
        assert_eq!(topics(true, false).last(), Some(&service::PARAMETERS));
    }
}
