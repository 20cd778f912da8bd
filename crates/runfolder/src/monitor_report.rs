//! The live view's report (`monitor.json`), written by the `monitor` process at its end and
//! read by `flexhil run` for its summary: where it listened, what it served, whom it refused
//! and why, what it lost of its own intake, how it kept off the loop, who could connect.

use serde::{Deserialize, Serialize};

/// What the monitor served (`monitor.json`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct MonitorReport {
    /// The address it listened on, with the port bound.
    pub listen: String,
    /// Per channel: its topic and the samples taken from the run (each served to every
    /// subscribed viewer).
    pub channels: Vec<(String, u64)>,
    /// Samples the monitor's own subscribers lost (sequence gaps of a publisher): the run sent
    /// them and the monitor did not take them in time. The recording is not affected.
    pub samples_lost: u64,
    /// Viewers connected at once, at most.
    pub viewers_max: u64,
    /// Viewers served (their WebSocket opened), in all.
    pub viewers_served: u64,
    /// Connections refused or closed, by why.
    pub refused: Refusals,
    /// Times the listener ran out of file descriptors (it closed the connection it could not
    /// keep and went on listening).
    pub fd_exhausted: u64,
    /// When and why the listener stopped serving before the end (`None`: it served to the end).
    pub stopped_serving: Option<StoppedServing>,
    /// The monitor reached its end and wrote this report (a killed one writes none).
    pub served_to_end: bool,
    /// Who could connect.
    pub access: Access,
    /// The monitor's peak resident memory, KiB (`getrusage`'s `ru_maxrss`).
    pub peak_rss_kib: u64,
    /// The settings that keep it off the loop, granted.
    pub posture: Vec<String>,
    /// Those the OS refused, with why.
    pub posture_refused: Vec<String>,
}

impl std::fmt::Display for MonitorReport {
    /// The process's last line: samples served, where, the most viewers at once, its losses.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let n: u64 = self.channels.iter().map(|c| c.1).sum();
        write!(
            f,
            "monitor: {n} samples served on {}, {} viewers at most, {} refused, {} samples lost, \
             peak memory {:.1} MiB",
            self.listen,
            self.viewers_max,
            self.refused.total(),
            self.samples_lost,
            self.peak_rss_kib as f64 / 1024.0
        )
    }
}

/// Connections the live view refused or closed, by why: each one was told (an HTTP status
/// before the WebSocket opens, a close status after).
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct Refusals {
    /// Another user's process (HTTP 403).
    pub not_owner: u64,
    /// The viewer cap reached (HTTP 503).
    pub viewers_full: u64,
    /// Too many connections still in their handshake (HTTP 503).
    pub handshakes_full: u64,
    /// No whole request within the handshake time (HTTP 408), or a request head too large
    /// (HTTP 431).
    pub handshake_timeouts: u64,
    /// A viewer's message over the message cap (close status 1009).
    pub message_too_big: u64,
}

impl Refusals {
    /// All of them.
    pub fn total(&self) -> u64 {
        self.not_owner
            + self.viewers_full
            + self.handshakes_full
            + self.handshake_timeouts
            + self.message_too_big
    }
}

/// The listener stopped before the end of the run.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct StoppedServing {
    /// When, s after the monitor reported ready.
    pub after_s: f64,
    /// Why, as the OS said it.
    pub reason: String,
}

/// Who could connect to the live view.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct Access {
    /// The owner's user id: a local process of another user is refused.
    pub owner_uid: u32,
    /// The Foxglove server behind the guard listens in a network namespace of the monitor's
    /// own, which no other process can reach.
    pub server_private: bool,
    /// What can reach the run's streams beyond its owner's processes, in plain words
    /// (`None`: nothing).
    pub exposure: Option<String>,
}
