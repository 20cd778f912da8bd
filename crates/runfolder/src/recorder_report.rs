//! The recorder's report (`recorder.json`): what it recorded of each stream, what it lost,
//! and its judgement of the drive's samples and timing. Written by the recorder process
//! (`flexhil_rig::recorder`), read by the launcher's summary and the offline commands: the
//! file's shape lives with the run folder's files, not with the process that writes it.

use crate::drive_timing::DriveTimingReport;
use flexhil_scenario::figures::StateReport;
use serde::{Deserialize, Serialize};

/// Counts of one stream.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct StreamCount {
    /// The topic.
    pub topic: String,
    /// Samples recorded.
    pub received: u64,
    /// Samples missing between the first and last sequence number seen.
    pub gaps: u64,
    /// First sequence number seen.
    pub first_seq: Option<u64>,
    /// Last sequence number seen.
    pub last_seq: Option<u64>,
    /// Publishers seen on the stream (each numbers its own samples; more than one on the
    /// sensor or command stream means a second driver or controller was in the domain).
    #[serde(default)]
    pub publishers: u64,
    /// Samples of processes the run did not start: not recorded.
    #[serde(default)]
    pub outside_run: u64,
    /// Receives that failed (an iceoryx2 error).
    #[serde(default)]
    pub receive_failures: u64,
    /// Samples received after the recording stopped (the disk nearly full): not recorded.
    #[serde(default)]
    pub not_recorded: u64,
}

impl RecorderReport {
    /// The recorder's last line in its log: how many samples it recorded, how many were
    /// missing between the first and the last it received, and every sample it received and
    /// did not record, by why (a process the run did not start; the recording stopped on a
    /// nearly full disk; a receive that failed). What was published after it stopped is not
    /// known here: the launcher counts that against the driver's count.
    pub fn end_line(&self) -> String {
        let sum = |f: fn(&StreamCount) -> u64| -> u64 { self.streams.iter().map(f).sum() };
        let mut line = format!(
            "recorder: {} samples recorded, {} missing between the first and the last \
             received",
            sum(|s| s.received),
            self.total_gaps
        );
        let unrecorded = [
            (
                sum(|s| s.outside_run),
                "of processes the run did not start, not recorded",
            ),
            (
                sum(|s| s.not_recorded),
                "received after the recording stopped (the disk nearly full), not recorded",
            ),
            (sum(|s| s.receive_failures), "receives failed"),
        ];
        for (n, why) in unrecorded.iter().filter(|(n, _)| *n > 0) {
            line.push_str(&format!("; {n} {why}"));
        }
        line
    }
}

/// The recorder's report (`recorder.json`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RecorderReport {
    /// One entry per stream.
    pub streams: Vec<StreamCount>,
    /// Lost samples over all streams (0 in a normal run).
    pub total_gaps: u64,
    /// Flushes of the file.
    pub flushes: u64,
    /// Why the recording stopped before the run did (the run folder's file system nearly
    /// full: the file was finished, and the rest of the run was counted, not recorded).
    #[serde(default)]
    pub stopped_recording: Option<String>,
    /// The drive's samples judged before the figures: implausible readings, phases.
    #[serde(default)]
    pub state: Option<StateReport>,
    /// What the drive did with time: its period, publish latency, the sides of the misses.
    #[serde(default)]
    pub drive: Option<DriveTimingReport>,
}

impl RecorderReport {
    /// The stream of that topic.
    pub fn stream(&self, topic: &str) -> Option<&StreamCount> {
        self.streams.iter().find(|s| s.topic == topic)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stream(topic: &str, received: u64, outside: u64, not_recorded: u64) -> StreamCount {
        StreamCount {
            topic: topic.into(),
            received,
            outside_run: outside,
            not_recorded,
            ..StreamCount::default()
        }
    }

    #[test]
    fn the_end_line_says_every_sample_it_did_not_record_and_why() {
        let clean = RecorderReport {
            streams: vec![stream("flexhil/sensor", 8000, 0, 0)],
            ..RecorderReport::default()
        };
        assert_eq!(
            clean.end_line(),
            "recorder: 8000 samples recorded, 0 missing between the first and the last received"
        );
        let r = RecorderReport {
            streams: vec![
                stream("flexhil/sensor", 8000, 3000, 700),
                stream("flexhil/command", 7990, 2145, 0),
            ],
            total_gaps: 2,
            ..RecorderReport::default()
        };
        assert_eq!(
            r.end_line(),
            "recorder: 15990 samples recorded, 2 missing between the first and the last \
             received; 5145 of processes the run did not start, not recorded; 700 received \
             after the recording stopped (the disk nearly full), not recorded"
        );
    }
}
