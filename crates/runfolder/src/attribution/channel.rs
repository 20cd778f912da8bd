//! The recording's channel of misses, [`TOPIC`]: one message per deadline miss and per wake
//! later than a period, with its stages and the cause it is put on, so that a viewer shows
//! each late tick on the run's timeline beside the samples. No process publishes it (it is
//! not a channel of the contract): the recorder derives it from the stamps it records, with
//! the attribution the run's summary and `flexhil report` make ([`attribute`]).
//!
//! The recorder keeps the stamps of at most [`MissLog::CHUNK`] ticks (10 minutes at 1 kHz,
//! about 34 MB): a longer run is attributed chunk by chunk, each with the last
//! [`MissLog::CONTEXT`] ticks of the one before, so its memory stays bounded. A run up to a
//! chunk long is attributed once, at its end, exactly as its summary is.

use crate::attribution::{attribute, Cause, Command, Explained, Gap, Kind, Sample, Stamps};
use schemars::JsonSchema;
use serde::Serialize;

/// The channel's topic in `run.mcap`.
pub const TOPIC: &str = "flexhil/misses";
/// Its schema's name.
pub const SCHEMA: &str = "flexhil.Miss";

/// One miss or late wake as recorded.
#[derive(Debug, Clone, PartialEq, Serialize, JsonSchema)]
pub struct RecordedMiss {
    /// `miss` (the cycle's command was not there) or `late wake` (the driver woke more than
    /// a period late).
    pub kind: &'static str,
    /// The sample whose cycle is split (a miss: the one whose answer was missing).
    pub seq: u64,
    /// Its tick.
    pub tick: u64,
    /// Its wake, CLOCK_MONOTONIC ns.
    pub t_mono_ns: u64,
    /// The stage it is put on, in words (`the machine stalled`, `driver wake`, `sample to
    /// controller`, `controller compute`, `command arrival`, or not known).
    pub cause: &'static str,
    /// Who else saw the stall, when it is the machine's (`the sentinel`, `the driver's
    /// stamps`, `the controller's stamps`; `–` otherwise).
    pub witness: &'static str,
    /// The driver's wake lateness, ns.
    pub wake_lateness_ns: u64,
    /// From the driver's wake to the controller holding the sample, ns (none: not known).
    pub to_controller_ns: Option<u64>,
    /// The controller's receive and step, ns (none: the sample was never answered).
    pub compute_ns: Option<u64>,
    /// The command's slack before the driver's next wake, ns (negative: sent after it).
    pub slack_ns: Option<i64>,
    /// From the tick's deadline to the driver's next wake: the time the cycle had, ns.
    pub budget_ns: u64,
    /// The controller answered a newer sample instead.
    pub superseded: bool,
}

impl RecordedMiss {
    /// The recorded form of `e`.
    pub fn of(e: &Explained) -> Self {
        RecordedMiss {
            kind: match e.kind {
                Kind::Miss => "miss",
                Kind::LateWake => "late wake",
            },
            seq: e.seq,
            tick: e.tick,
            t_mono_ns: e.t_mono_ns,
            cause: e.cause.words(),
            witness: e.witness_words(),
            wake_lateness_ns: e.wake_ns,
            to_controller_ns: e.to_controller_ns,
            compute_ns: e.compute_ns,
            slack_ns: e.slack_ns,
            budget_ns: e.budget_ns,
            superseded: e.superseded,
        }
    }

    /// Whether it is put on `cause`.
    pub fn is(&self, cause: Cause) -> bool {
        self.cause == cause.words()
    }
}

/// The stamps a recorder keeps for the channel, and how far it has written it.
#[derive(Debug)]
pub struct MissLog {
    period_ns: u64,
    chunk: usize,
    context: usize,
    samples: Vec<Sample>,
    commands: Vec<Command>,
    /// Everything at or before this sample was written.
    written_to: Option<u64>,
}

impl MissLog {
    /// Ticks attributed at once.
    pub const CHUNK: usize = 600_000;
    /// Ticks of a chunk kept for the next (the cycles just before its first).
    pub const CONTEXT: usize = 2_000;

    /// For a loop of period `period_ns`.
    pub fn new(period_ns: u64) -> Self {
        Self::chunked(period_ns, Self::CHUNK, Self::CONTEXT)
    }

    /// With chunks of `chunk` ticks and `context` kept between them (`context < chunk`).
    pub fn chunked(period_ns: u64, chunk: usize, context: usize) -> Self {
        MissLog {
            period_ns,
            chunk: chunk.max(2),
            context: context.min(chunk.max(2) - 1),
            samples: Vec::new(),
            commands: Vec::new(),
            written_to: None,
        }
    }

    /// A sensor sample of the run.
    pub fn sample(&mut self, s: &flexhil_wire::SensorSample) {
        self.push(super::recorded::sample(s), None);
    }

    /// A command of the run.
    pub fn command(&mut self, c: &flexhil_wire::TorqueCommandSample) {
        self.commands.push(super::recorded::command(c));
    }

    /// A sample's stamps, and a command's.
    fn push(&mut self, s: Sample, c: Option<Command>) {
        self.samples.push(s);
        self.commands.extend(c);
    }

    /// A chunk's worth of ticks is kept: time to [`MissLog::take`] them.
    pub fn due(&self) -> bool {
        self.samples.len() >= self.chunk
    }

    /// The misses and late wakes not written yet, in order of their samples. `end`: every one
    /// to the run's end, with the driver's smallest wake lateness and a sentinel's gaps if the
    /// run folder has them; else those before the last [`MissLog::CONTEXT`] ticks, which are
    /// kept (with their commands) for the next chunk.
    pub fn take(
        &mut self,
        min_wake_lateness_ns: Option<u64>,
        sentinel: Option<Vec<Gap>>,
        end: bool,
    ) -> Vec<RecordedMiss> {
        self.samples.sort_unstable_by_key(|s| s.seq);
        let cut = match end {
            true => u64::MAX,
            false => match self.samples.len().checked_sub(self.context) {
                Some(i) if i > 0 => self.samples[i].seq,
                _ => return Vec::new(),
            },
        };
        let stamps = Stamps {
            period_ns: self.period_ns,
            min_wake_lateness_ns,
            samples: std::mem::take(&mut self.samples),
            commands: std::mem::take(&mut self.commands),
            sentinel,
        };
        let a = attribute(&stamps);
        let after = self.written_to;
        let mut out: Vec<&Explained> = (a.misses.iter().chain(&a.late_wakes))
            .filter(|e| after.is_none_or(|w| e.seq > w) && e.seq < cut)
            .collect();
        out.sort_by_key(|e| (e.seq, e.kind == Kind::LateWake));
        self.written_to = Some(cut.saturating_sub(1).max(after.unwrap_or(0)));
        if !end {
            let Stamps {
                mut samples,
                mut commands,
                ..
            } = stamps;
            samples.retain(|s| s.seq >= cut.saturating_sub(self.context as u64));
            let first = samples.first().map_or(cut, |s| s.seq);
            commands.retain(|c| c.answers_seq >= first);
            self.samples = samples;
            self.commands = commands;
        }
        out.into_iter().map(RecordedMiss::of).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::attribution::tests::lp;

    /// A loop of `n` cycles whose controller misses every 997th answer and stalls for 30 ms
    /// once.
    fn run(n: u64) -> Stamps {
        lp(n, |k, wake, recv, send| {
            if k % 997 == 500 {
                *send = Some(*recv + 1_300_000);
            }
            if k == 4321 {
                *recv += 30_000_000;
                *wake += 30_000_000;
            }
        })
    }

    /// What the attribution of the whole run says, as recorded, in the channel's order.
    fn whole(st: &Stamps) -> Vec<RecordedMiss> {
        let a = attribute(st);
        let mut v: Vec<RecordedMiss> = (a.misses.iter().chain(&a.late_wakes))
            .map(RecordedMiss::of)
            .collect();
        v.sort_by_key(|m| (m.seq, m.kind == "late wake"));
        v
    }

    /// `st` fed sample by sample to `log`, as a recorder would, taking each chunk when due.
    fn fed(log: &mut MissLog, st: &Stamps) -> Vec<RecordedMiss> {
        let mut got = Vec::new();
        for s in &st.samples {
            let c = st.commands.iter().find(|c| c.answers_seq == s.seq).copied();
            log.push(*s, c);
            if log.due() {
                got.extend(log.take(st.min_wake_lateness_ns, None, false));
            }
        }
        got.extend(log.take(st.min_wake_lateness_ns, None, true));
        got
    }

    #[test]
    fn a_run_up_to_a_chunk_is_recorded_as_its_summary_attributes_it() {
        let st = run(12_000);
        let got = fed(&mut MissLog::new(st.period_ns), &st);
        assert!(got.len() >= 12, "{}", got.len());
        assert_eq!(got, whole(&st));
        assert!(got.iter().any(|m| m.is(Cause::Compute)), "{got:?}");
    }

    #[test]
    fn a_long_run_in_chunks_records_every_miss_once_on_the_same_stage() {
        let st = run(12_000);
        let mut log = MissLog::chunked(st.period_ns, 3_000, 500);
        let got = fed(&mut log, &st);
        let key = |v: &[RecordedMiss]| -> Vec<(u64, &str, &str)> {
            v.iter().map(|m| (m.seq, m.kind, m.cause)).collect()
        };
        assert_eq!(key(&got), key(&whole(&st)), "each once, on the same stage");
        let mut log = MissLog::chunked(st.period_ns, 3_000, 500);
        for s in &st.samples {
            log.push(*s, None);
            if log.due() {
                log.take(None, None, false);
            }
            assert!(log.samples.len() <= 3_000, "memory bounded");
        }
    }
}
