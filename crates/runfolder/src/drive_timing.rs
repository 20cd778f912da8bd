//! What the drive did with time, measured by the run rather than taken from the drive: its
//! period by its own stamps (`t_mono_ns` per `tick`) and by the controller's receive stamps of
//! the same samples (`t_recv_ns`, CLOCK_MONOTONIC of the host: a drive whose clock runs slow
//! while its stamps say 1 ms shows there), its publish latency (the controller's receive −
//! the sample's wake stamp: the recorder's own 10 ms poll is far too coarse for it), and for
//! each deadline miss and safe action the side that was late.
//!
//! A miss at sample `k` means the command answering `k − 1` was not there at `k`'s wake: no
//! command answered `k − 1` at all (the controller silent: a stall), or it came after the
//! wake — late on the drive's side when the sample reached the controller more than half a
//! period after its stamp, else on the controller's.

use flexhil_core::signals::CommandOutcome;
use flexhil_wire::{SensorSample, TorqueCommandSample};
use serde::{Deserialize, Serialize};

const RING: usize = 8192;
/// Misses are attributed once the commands have caught up this far past them.
const LAG: u64 = 64;

/// Who was late for a deadline miss.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Side {
    /// The sample reached the controller more than half a period after its stamp.
    Drive,
    /// The sample came in time; the controller's answer did not.
    Controller,
    /// No answer at all: the controller (or the host under it) stalled.
    Unanswered,
}

/// Deadline misses by the side that was late.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct MissCauses {
    /// The drive's publish was late.
    pub drive: u64,
    /// The controller's answer was late.
    pub controller: u64,
    /// Nothing answered the sample.
    pub unanswered: u64,
}

/// One safe action and the side whose lateness engaged it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SafeActionCause {
    /// Its first sample, s (the run's t).
    pub t_s: f64,
    /// Most of the misses that led to it.
    pub side: Side,
    /// The longest publish latency among those misses, ns (0: none answered).
    pub worst_publish_ns: u64,
}

/// Percentiles of the publish latency, ns.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Latency {
    /// Samples measured.
    pub count: u64,
    /// Median.
    pub p50_ns: u64,
    /// 99th percentile.
    pub p99_ns: u64,
    /// Largest.
    pub max_ns: u64,
}

/// `recorder.json`'s `drive`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct DriveTimingReport {
    /// The scenario's period, s.
    pub period_s: f64,
    /// The mean period by the samples' stamps, s per tick.
    pub by_stamps_s: Option<f64>,
    /// The mean period by the controller's receive stamps, s per tick.
    pub by_arrival_s: Option<f64>,
    /// The span the periods were measured over, s.
    pub span_s: f64,
    /// The controller's receive − the sample's wake stamp.
    pub publish_latency: Option<Latency>,
    /// The deadline misses, by side.
    pub misses: MissCauses,
    /// Each safe action's cause, in order (the first 64).
    pub safe_actions: Vec<SafeActionCause>,
}

impl DriveTimingReport {
    /// The drift of the drive's period from the scenario's, by its stamps and by arrival
    /// (`+0.05`: 5 % slow).
    pub fn drift(&self) -> [Option<f64>; 2] {
        [self.by_stamps_s, self.by_arrival_s].map(|p| p.map(|p| p / self.period_s - 1.0))
    }
}

#[derive(Debug, Clone, Copy)]
struct Slot {
    seq: u64,
    tick: u64,
    t_mono_ns: u64,
    t_recv_ns: Option<u64>,
    t_send_ns: u64,
}

/// See the module's docs.
pub struct DriveTiming {
    period_ns: u64,
    hold: u64,
    ring: Vec<Slot>,
    first: Option<(u64, u64)>,
    last: Option<(u64, u64)>,
    /// `(tick, publish latency ns)` of every answered sample.
    latency: Vec<(u64, u64)>,
    /// Samples whose outcome was a miss, not yet attributed: `(seq, t_s, first of a safe
    /// action)`.
    pending: Vec<(u64, f64, bool)>,
    last_answered: u64,
    prev_safe: bool,
    /// The current safe action's misses so far: sides and the worst latency.
    episode: Vec<(Side, u64)>,
    report: DriveTimingReport,
}

impl DriveTiming {
    /// For a period of `period_ns` and a hold of `hold_ticks`.
    pub fn new(period_ns: u64, hold_ticks: u32) -> Self {
        DriveTiming {
            period_ns: period_ns.max(1),
            hold: u64::from(hold_ticks),
            ring: vec![
                Slot {
                    seq: u64::MAX,
                    tick: 0,
                    t_mono_ns: 0,
                    t_recv_ns: None,
                    t_send_ns: 0,
                };
                RING
            ],
            first: None,
            last: None,
            latency: Vec::new(),
            pending: Vec::new(),
            last_answered: 0,
            prev_safe: false,
            episode: Vec::new(),
            report: DriveTimingReport {
                period_s: period_ns as f64 * 1e-9,
                ..DriveTimingReport::default()
            },
        }
    }

    /// A sensor sample.
    pub fn sample(&mut self, s: &SensorSample) {
        self.ring[(s.seq % RING as u64) as usize] = Slot {
            seq: s.seq,
            tick: s.tick,
            t_mono_ns: s.t_mono_ns,
            t_recv_ns: None,
            t_send_ns: 0,
        };
        self.first.get_or_insert((s.tick, s.t_mono_ns));
        self.last = Some((s.tick, s.t_mono_ns));
        let safe = s.command == CommandOutcome::SafeAction as u32;
        if s.command == CommandOutcome::Held as u32 || safe {
            self.pending.push((s.seq, s.t_s, safe && !self.prev_safe));
        }
        self.prev_safe = safe;
    }

    /// A command: the controller's receive and send stamps of the sample it answers.
    pub fn command(&mut self, c: &TorqueCommandSample) {
        let slot = &mut self.ring[(c.answers_seq % RING as u64) as usize];
        if slot.seq != c.answers_seq || slot.t_recv_ns.is_some() {
            return;
        }
        slot.t_recv_ns = Some(c.t_recv_ns);
        slot.t_send_ns = c.t_send_ns;
        self.latency
            .push((slot.tick, c.t_recv_ns.saturating_sub(slot.t_mono_ns)));
        self.last_answered = self.last_answered.max(c.answers_seq);
    }

    /// Attribute the misses the commands have caught up with (`all`: every one left).
    pub fn attribute(&mut self, all: bool) {
        let pending = std::mem::take(&mut self.pending);
        for (seq, t_s, starts_safe) in pending {
            if !all && seq + LAG > self.last_answered {
                self.pending.push((seq, t_s, starts_safe));
                continue;
            }
            let (side, lat) = self.side_of(seq.wrapping_sub(1));
            match side {
                Side::Drive => self.report.misses.drive += 1,
                Side::Controller => self.report.misses.controller += 1,
                Side::Unanswered => self.report.misses.unanswered += 1,
            }
            self.episode.push((side, lat));
            if starts_safe {
                self.safe_action(t_s);
            }
            // the misses leading to the next safe action are the last hold + 1 only
            let keep = self.hold as usize + 1;
            if self.episode.len() > keep {
                self.episode.drain(..self.episode.len() - keep);
            }
        }
    }

    /// Why the command answering `seq` was not on time.
    fn side_of(&self, seq: u64) -> (Side, u64) {
        let slot = &self.ring[(seq % RING as u64) as usize];
        match slot.t_recv_ns.filter(|_| slot.seq == seq) {
            None => (Side::Unanswered, 0),
            Some(recv) => {
                let publish = recv.saturating_sub(slot.t_mono_ns);
                match publish > self.period_ns / 2 {
                    true => (Side::Drive, publish),
                    false => (Side::Controller, publish),
                }
            }
        }
    }

    /// The safe action starting at `t_s`: the side of most of the misses that led to it.
    fn safe_action(&mut self, t_s: f64) {
        let n = |side| self.episode.iter().filter(|e| e.0 == side).count();
        let side = [Side::Drive, Side::Controller, Side::Unanswered]
            .into_iter()
            .max_by_key(|&s| n(s))
            .unwrap_or(Side::Unanswered);
        let worst = self.episode.iter().map(|e| e.1).max().unwrap_or(0);
        if self.report.safe_actions.len() < 64 {
            self.report.safe_actions.push(SafeActionCause {
                t_s,
                side,
                worst_publish_ns: worst,
            });
        }
        self.episode.clear();
    }

    /// The report.
    pub fn finish(mut self) -> DriveTimingReport {
        self.attribute(true);
        let per_tick = |a: Option<(u64, u64)>, b: Option<(u64, u64)>| match (a, b) {
            (Some((k0, t0)), Some((k1, t1))) if k1 > k0 => {
                Some(t1.saturating_sub(t0) as f64 * 1e-9 / (k1 - k0) as f64)
            }
            _ => None,
        };
        let r = &mut self.report;
        r.by_stamps_s = per_tick(self.first, self.last);
        r.by_arrival_s = r
            .by_stamps_s
            .zip(latency_slope(&self.latency))
            .map(|(p, slope)| p + slope);
        r.span_s = match (self.first, self.last) {
            (Some((_, a)), Some((_, b))) => b.saturating_sub(a) as f64 * 1e-9,
            _ => 0.0,
        };
        let mut l: Vec<u64> = self.latency.iter().map(|x| x.1).collect();
        if !l.is_empty() {
            l.sort_unstable();
            let at = |q: f64| l[((l.len() - 1) as f64 * q).round() as usize];
            r.publish_latency = Some(Latency {
                count: l.len() as u64,
                p50_ns: at(0.5),
                p99_ns: at(0.99),
                max_ns: at(1.0),
            });
        }
        self.report
    }
}

/// How fast the publish latency grows, s per tick: the median of the last tenth of the run
/// minus that of the first, over the ticks between (medians: a stall at either end moves
/// neither). A drive whose stamps come from a clock slower than the host's shows here.
fn latency_slope(l: &[(u64, u64)]) -> Option<f64> {
    let n = l.len() / 10;
    if n < 10 {
        return None;
    }
    let median = |part: &[(u64, u64)]| {
        let mut v: Vec<(u64, u64)> = part.to_vec();
        let mid = v.len() / 2;
        let lat = *v.select_nth_unstable_by_key(mid, |x| x.1).1;
        let tick = part[part.len() / 2].0;
        (tick, lat.1)
    };
    let (k0, l0) = median(&l[..n]);
    let (k1, l1) = median(&l[l.len() - n..]);
    (k1 > k0).then(|| (l1 as f64 - l0 as f64) * 1e-9 / (k1 - k0) as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(seq: u64, outcome: CommandOutcome, t_mono_ns: u64) -> SensorSample {
        SensorSample {
            seq,
            tick: seq,
            t_mono_ns,
            t_s: seq as f64 * 1e-3,
            command: outcome as u32,
            ..SensorSample::default()
        }
    }

    fn answer(seq: u64, recv: u64, send: u64) -> TorqueCommandSample {
        TorqueCommandSample {
            answers_seq: seq,
            t_recv_ns: recv,
            t_send_ns: send,
            ..TorqueCommandSample::default()
        }
    }

    /// The controller silent for samples 500..510, answering 800 after the next wake; the
    /// drive publishing 0.7 ms after its stamps from sample 1200 on.
    #[test]
    fn each_miss_and_safe_action_has_its_side() {
        let mut d = DriveTiming::new(1_000_000, 3);
        for k in 0..2000u64 {
            let stamp = 1_000_000_000 + k * 1_000_000;
            let outcome = match k {
                501..=503 | 801 | 1201..=1203 => CommandOutcome::Held,
                504..=511 | 1204 => CommandOutcome::SafeAction,
                _ => CommandOutcome::Applied,
            };
            d.sample(&sample(k, outcome, stamp));
            let recv = stamp + 20_000 + if k >= 1200 { 700_000 } else { 0 };
            let send = recv + if k == 800 { 2_000_000 } else { 10_000 };
            if !(500..510).contains(&k) {
                d.command(&answer(k, recv, send));
            }
            d.attribute(false);
        }
        let r = d.finish();
        // the arrival stamps move by the 0.7 ms of the late publishes: 0.035 % over 2 s
        assert!(r.drift()[0].unwrap().abs() < 1e-9 && r.drift()[1].unwrap().abs() < 1e-3);
        let want = MissCauses {
            drive: 4,
            controller: 2,
            unanswered: 10,
        };
        assert_eq!(r.misses, want, "{r:?}");
        assert_eq!(r.safe_actions.len(), 2);
        assert_eq!(r.safe_actions[0].side, Side::Unanswered);
        assert_eq!(r.safe_actions[1].side, Side::Drive);
        assert!((r.safe_actions[1].t_s - 1.204).abs() < 1e-9);
        let l = r.publish_latency.unwrap();
        assert_eq!(l.count, 1990);
        assert_eq!((l.p50_ns, l.max_ns), (20_000, 720_000));
    }

    /// A drive whose clock runs 5 % slow while its stamps say 1 ms: the arrival shows it.
    #[test]
    fn a_slow_clock_shows_by_arrival_and_by_stamps() {
        let (mut own, mut honest) = (
            DriveTiming::new(1_000_000, 3),
            DriveTiming::new(1_000_000, 3),
        );
        for k in 0..5000u64 {
            let real = 1_000_000_000 + k * 1_050_000;
            own.sample(&sample(
                k,
                CommandOutcome::Applied,
                1_000_000_000 + k * 1_000_000,
            ));
            own.command(&answer(k, real + 20_000, real + 30_000));
            honest.sample(&sample(k, CommandOutcome::Applied, real));
            honest.command(&answer(k, real + 20_000, real + 30_000));
        }
        let [s, a] = own.finish().drift();
        assert!(s.unwrap().abs() < 1e-9 && (a.unwrap() - 0.05).abs() < 1e-6);
        let [s, a] = honest.finish().drift();
        assert!((s.unwrap() - 0.05).abs() < 1e-6 && (a.unwrap() - 0.05).abs() < 1e-6);
    }
}
