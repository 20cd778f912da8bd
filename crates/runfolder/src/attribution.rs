//! Why each late tick was late. A HIL run's processes stamp every cycle: the driver its wake
//! (`SensorSample::t_mono_ns`, on the tick grid `t0 + k·T`), the controller when it took the
//! sample and when it sent the answer (`TorqueCommandSample::t_recv_ns`, `t_send_ns`). From
//! those stamps alone (no IPC: a recording, or a benchmark's files) every deadline miss and
//! every wake later than a period is split into the stages of its cycle:
//!
//! | stage | from | to |
//! |---|---|---|
//! | driver wake | the tick's deadline `t0 + k·T` | the driver's wake (its sample's stamp) |
//! | sample to controller | the driver's wake | the controller holding the sample: the driver's cycle (plant step, publish, doorbell) and the controller's wake |
//! | controller compute | the controller holding the sample | its command sent (receive and step) |
//! | command arrival | the command sent | the driver's next wake, which judges it (slack; negative: sent too late) |
//!
//! Each is put on the stage that used the budget (the one furthest over its own median), or on
//! **the machine** when that stage's delay is seen by another witness over the same interval:
//! the other process's stamps show a gap there too, or a sentinel thread (a low-priority
//! real-time thread per CPU that wakes on a short period, `flexhil bench jitter` runs one) did
//! not run either.
#![deny(missing_docs)]

pub mod channel;
pub mod recorded;
mod tables;

use serde::{Deserialize, Serialize};

/// One sensor sample's stamps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Sample {
    /// Sample number (+1 per published sample).
    pub seq: u64,
    /// Clock tick `k` (its deadline `t0 + k·T`; gaps on skipped ticks).
    pub tick: u64,
    /// The driver's wake for this cycle, CLOCK_MONOTONIC ns.
    pub t_mono_ns: u64,
    /// This cycle missed its deadline: the drive was active and the command answering the
    /// previous sample was not there (held, or the safe action).
    pub missed: bool,
}

/// One command's stamps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Command {
    /// The sample it answers.
    pub answers_seq: u64,
    /// When the controller held that sample (after its wake), CLOCK_MONOTONIC ns.
    pub t_recv_ns: u64,
    /// When the command was sent, CLOCK_MONOTONIC ns.
    pub t_send_ns: u64,
}

/// An interval in which a sentinel thread did not run although it was due, CLOCK_MONOTONIC ns.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Gap {
    /// Start (the sentinel's due wake), ns.
    pub from_ns: u64,
    /// End (its actual wake), ns.
    pub to_ns: u64,
}

/// Everything the attribution reads.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct Stamps {
    /// The control period, ns.
    pub period_ns: u64,
    /// The driver's smallest wake lateness (its timing report), ns: fixes `t0`, which the
    /// samples give only up to that; `None`: taken as 0.
    pub min_wake_lateness_ns: Option<u64>,
    /// The sensor samples, in any order.
    pub samples: Vec<Sample>,
    /// The commands, in any order.
    pub commands: Vec<Command>,
    /// A sentinel's gaps (`None`: no sentinel ran).
    pub sentinel: Option<Vec<Gap>>,
}

/// The stage a miss or a late wake is put on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum Cause {
    /// The machine stalled: another process's stamps or the sentinel saw the same gap.
    MachineStalled,
    /// The driver woke late (and nothing else saw a gap then).
    DriverWake,
    /// The sample reached the controller late: the driver's cycle, the publish, the doorbell
    /// or the controller's wake.
    SampleToController,
    /// The controller's receive and step.
    Compute,
    /// The command was sent before the driver's next wake but had not arrived.
    CommandArrival,
    /// A sample or command lost: the cycle cannot be split.
    Unknown,
}

impl Cause {
    /// Every cause, in the tables' order.
    pub const ALL: [Cause; 6] = [
        Cause::MachineStalled,
        Cause::DriverWake,
        Cause::SampleToController,
        Cause::Compute,
        Cause::CommandArrival,
        Cause::Unknown,
    ];

    /// In words.
    pub fn words(self) -> &'static str {
        match self {
            Cause::MachineStalled => "the machine stalled",
            Cause::DriverWake => "driver wake",
            Cause::SampleToController => "sample to controller",
            Cause::Compute => "controller compute",
            Cause::CommandArrival => "command arrival",
            Cause::Unknown => "not known (a sample or command lost)",
        }
    }
}

/// Who else saw the stall, when the cause is the machine.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Witness {
    /// The sentinel did not run over the same interval.
    Sentinel,
    /// The driver's stamps show a gap over the same interval (a late wake).
    DriverStamps,
    /// The controller's stamps show a gap over the same interval (a late hold or send).
    ControllerStamps,
}

/// What is explained: a deadline miss, or a wake later than a period.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Kind {
    /// The cycle's command was not there.
    Miss,
    /// The driver woke more than a period late (and skipped ticks).
    LateWake,
}

/// One miss or late wake, its stages and its cause.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Explained {
    /// A miss or a late wake.
    pub kind: Kind,
    /// The sample whose cycle is split (a miss: the one whose answer was missing).
    pub seq: u64,
    /// Its tick.
    pub tick: u64,
    /// Its wake, CLOCK_MONOTONIC ns.
    pub t_mono_ns: u64,
    /// Driver wake lateness, ns.
    pub wake_ns: u64,
    /// Sample to controller, ns (`None`: not known).
    pub to_controller_ns: Option<u64>,
    /// Controller compute, ns (`None`: the sample was never answered).
    pub compute_ns: Option<u64>,
    /// The command's slack before the driver's next wake, ns (negative: sent after it).
    pub slack_ns: Option<i64>,
    /// From the tick's deadline to the driver's next wake: the time the cycle had, ns.
    pub budget_ns: u64,
    /// The controller answered a newer sample instead (this one was superseded).
    pub superseded: bool,
    /// The stage that used the budget.
    pub cause: Cause,
    /// Who else saw it, when the cause is the machine.
    pub witness: Option<Witness>,
}

impl Explained {
    /// The stages that used time, ns: wake, to controller, compute (0 where not known).
    pub fn used_ns(&self) -> [u64; 3] {
        [
            self.wake_ns,
            self.to_controller_ns.unwrap_or(0),
            self.compute_ns.unwrap_or(0),
        ]
    }
}

/// The attribution of a run.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Attribution {
    /// The control period, ns.
    pub period_ns: u64,
    /// Samples read.
    pub ticks: u64,
    /// Medians of the on-time cycles' stages (wake, to controller, compute), ns.
    pub median_ns: [u64; 3],
    /// Every deadline miss, in order.
    pub misses: Vec<Explained>,
    /// Every wake later than a period, in order.
    pub late_wakes: Vec<Explained>,
    /// A sentinel ran beside the loop.
    pub sentinel: bool,
}

impl Attribution {
    /// How many of `kind` each cause explains, in [`Cause::ALL`]'s order.
    pub fn counts(&self, kind: Kind) -> [(Cause, usize); 6] {
        let list = match kind {
            Kind::Miss => &self.misses,
            Kind::LateWake => &self.late_wakes,
        };
        Cause::ALL.map(|c| (c, list.iter().filter(|e| e.cause == c).count()))
    }

    /// The `n` misses and late wakes whose stages used the most time, the worst first.
    pub fn worst(&self, n: usize) -> Vec<&Explained> {
        let mut all: Vec<&Explained> = self.misses.iter().chain(&self.late_wakes).collect();
        all.sort_by_key(|e| std::cmp::Reverse(e.used_ns().iter().sum::<u64>()));
        all.dedup_by_key(|e| e.seq);
        all.truncate(n);
        all
    }
}

/// Intervals, sorted by start, with the longest length seen (for the overlap search).
#[derive(Debug, Default)]
struct Intervals {
    v: Vec<(u64, u64)>,
    longest: u64,
}

impl Intervals {
    fn new(mut v: Vec<(u64, u64)>) -> Self {
        v.retain(|(a, b)| b > a);
        v.sort_unstable();
        let longest = v.iter().map(|(a, b)| b - a).max().unwrap_or(0);
        Intervals { v, longest }
    }

    /// Some interval overlaps `[a, b)` by at least half of the shorter of the two.
    fn overlaps(&self, a: u64, b: u64) -> bool {
        if b <= a {
            return false;
        }
        let lo = a.saturating_sub(self.longest);
        let start = self.v.partition_point(|&(s, _)| s < lo);
        self.v[start..]
            .iter()
            .take_while(|&&(s, _)| s < b)
            .any(|&(s, e)| {
                let common = e.min(b).saturating_sub(s.max(a));
                common > 0 && 2 * common >= (e - s).min(b - a)
            })
    }
}

fn median(mut v: Vec<u64>) -> u64 {
    if v.is_empty() {
        return 0;
    }
    let mid = v.len() / 2;
    *v.select_nth_unstable(mid).1
}

/// The run's stamps put in order, with what every cycle is judged by.
struct Loop<'a> {
    period: u64,
    t0: u64,
    samples: Vec<Sample>,
    commands: Vec<Command>,
    median: [u64; 3],
    /// Where the driver shows a gap: its late wakes past the gap threshold.
    driver_gaps: Intervals,
    /// Where the controller shows a gap: its stages past their medians by the threshold.
    controller_gaps: Intervals,
    sentinel: Option<Intervals>,
    stamps: &'a Stamps,
}

impl<'a> Loop<'a> {
    fn new(st: &'a Stamps) -> Self {
        let period = st.period_ns.max(1);
        let mut samples = st.samples.clone();
        samples.sort_unstable_by_key(|s| s.seq);
        samples.dedup_by_key(|s| s.seq);
        let mut commands = st.commands.clone();
        commands.sort_by_key(|c| c.answers_seq);
        let t0 = samples
            .iter()
            .map(|s| s.t_mono_ns.saturating_sub(s.tick.saturating_mul(period)))
            .min()
            .unwrap_or(0)
            .saturating_sub(st.min_wake_lateness_ns.unwrap_or(0));
        let mut l = Loop {
            period,
            t0,
            samples,
            commands,
            median: [0; 3],
            driver_gaps: Intervals::default(),
            controller_gaps: Intervals::default(),
            sentinel: st
                .sentinel
                .as_ref()
                .map(|g| Intervals::new(g.iter().map(|g| (g.from_ns, g.to_ns)).collect())),
            stamps: st,
        };
        l.median = l.medians();
        l.driver_gaps = l.driver_gaps();
        l.controller_gaps = l.controller_gaps();
        l
    }

    /// A delay this long is a gap another witness should see too: a quarter period.
    fn gap_min(&self) -> u64 {
        self.period / 4
    }

    fn sample(&self, seq: u64) -> Option<&Sample> {
        self.samples
            .binary_search_by_key(&seq, |s| s.seq)
            .ok()
            .map(|i| &self.samples[i])
    }

    /// The deadline of the cycle sample `s` was published in: the tick after the previous
    /// sample's (a late wake skips ticks after it was late for that one).
    fn deadline(&self, s: &Sample) -> u64 {
        let due = match s.seq.checked_sub(1).and_then(|p| self.sample(p)) {
            Some(p) => p.tick + 1,
            None => s.tick,
        };
        self.t0.saturating_add(due.saturating_mul(self.period))
    }

    fn lateness(&self, s: &Sample) -> u64 {
        s.t_mono_ns.saturating_sub(self.deadline(s))
    }

    /// The first command answering `seq` or a later sample.
    fn command_from(&self, seq: u64) -> Option<&Command> {
        let i = self.commands.partition_point(|c| c.answers_seq < seq);
        self.commands.get(i)
    }

    fn medians(&self) -> [u64; 3] {
        let wake = median(self.samples.iter().map(|s| self.lateness(s)).collect());
        let (mut to, mut compute) = (Vec::new(), Vec::new());
        for c in &self.commands {
            if let Some(s) = self.sample(c.answers_seq) {
                to.push(c.t_recv_ns.saturating_sub(s.t_mono_ns));
                compute.push(c.t_send_ns.saturating_sub(c.t_recv_ns));
            }
        }
        [wake, median(to), median(compute)]
    }

    fn driver_gaps(&self) -> Intervals {
        let min = self.gap_min();
        Intervals::new(
            self.samples
                .iter()
                .filter(|s| self.lateness(s) >= min)
                .map(|s| (self.deadline(s) + self.median[0], s.t_mono_ns))
                .collect(),
        )
    }

    fn controller_gaps(&self) -> Intervals {
        let (min, [_, to, compute]) = (self.gap_min(), self.median);
        let mut v = Vec::new();
        for c in &self.commands {
            if let Some(s) = self.sample(c.answers_seq) {
                if c.t_recv_ns.saturating_sub(s.t_mono_ns) >= to + min {
                    v.push((s.t_mono_ns + to, c.t_recv_ns));
                }
            }
            if c.t_send_ns.saturating_sub(c.t_recv_ns) >= compute + min {
                v.push((c.t_recv_ns + compute, c.t_send_ns));
            }
        }
        Intervals::new(v)
    }

    /// Whether the delay `[a, b)` of `cause` was the machine's, and who saw it.
    fn witness(&self, cause: Cause, a: u64, b: u64) -> Option<Witness> {
        if b.saturating_sub(a) < self.gap_min() {
            return None;
        }
        if self.sentinel.as_ref().is_some_and(|g| g.overlaps(a, b)) {
            return Some(Witness::Sentinel);
        }
        let (other, who) = match cause {
            Cause::DriverWake => (&self.controller_gaps, Witness::ControllerStamps),
            _ => (&self.driver_gaps, Witness::DriverStamps),
        };
        other.overlaps(a, b).then_some(who)
    }
}

/// The controller's stages of sample `i`'s cycle judged at `j`'s wake: to controller,
/// compute, slack, superseded (`None`s where the sample was never answered).
type ControllerStages = (Option<u64>, Option<u64>, Option<i64>, bool);

fn controller_stages(i: &Sample, j: &Sample, answer: Option<&Command>) -> ControllerStages {
    match answer {
        Some(c) if c.answers_seq == i.seq => (
            Some(c.t_recv_ns.saturating_sub(i.t_mono_ns)),
            Some(c.t_send_ns.saturating_sub(c.t_recv_ns)),
            Some(j.t_mono_ns as i64 - c.t_send_ns as i64),
            false,
        ),
        // answered a newer sample: the controller did not hold one until then
        Some(c) => (
            Some(c.t_recv_ns.saturating_sub(i.t_mono_ns)),
            None,
            None,
            true,
        ),
        None => (
            Some(j.t_mono_ns.saturating_sub(i.t_mono_ns)),
            None,
            None,
            true,
        ),
    }
}

/// The stage furthest over its median, and the interval of its delay.
fn furthest_over(
    l: &Loop,
    i: &Sample,
    answer: Option<&Command>,
    to: Option<u64>,
    compute: Option<u64>,
) -> (Cause, (u64, u64)) {
    let [m_wake, m_to, m_compute] = l.median;
    let d_i = l.deadline(i);
    let wake_ns = i.t_mono_ns.saturating_sub(d_i);
    let to = to.unwrap_or(0);
    let excess = [
        (
            Cause::DriverWake,
            wake_ns.saturating_sub(m_wake),
            (d_i + m_wake, i.t_mono_ns),
        ),
        (
            Cause::SampleToController,
            to.saturating_sub(m_to),
            (i.t_mono_ns + m_to, i.t_mono_ns + to),
        ),
        (
            Cause::Compute,
            compute.unwrap_or(0).saturating_sub(m_compute),
            answer.map_or((0, 0), |c| (c.t_recv_ns + m_compute, c.t_send_ns)),
        ),
    ];
    excess
        .iter()
        .max_by_key(|e| e.1)
        .map_or((Cause::Unknown, (0, 0)), |e| (e.0, e.2))
}

/// A miss judged at the wake of `j`: the answer to `i` (its predecessor) was not there.
fn explain_miss(l: &Loop, i: &Sample, j: &Sample) -> Explained {
    let d_i = l.deadline(i);
    let answer = l.command_from(i.seq);
    let (to, compute, slack, superseded) = controller_stages(i, j, answer);
    let (mut cause, mut span) = furthest_over(l, i, answer, to, compute);
    if let (Some(s), Some(c)) = (slack, answer) {
        // sent before the driver's wake, and still not taken: its arrival
        if s >= 0 {
            (cause, span) = (Cause::CommandArrival, (c.t_send_ns, j.t_mono_ns));
        }
    }
    let witness = l.witness(cause, span.0, span.1);
    Explained {
        kind: Kind::Miss,
        seq: i.seq,
        tick: i.tick,
        t_mono_ns: i.t_mono_ns,
        wake_ns: i.t_mono_ns.saturating_sub(d_i),
        to_controller_ns: to,
        compute_ns: compute,
        slack_ns: slack,
        budget_ns: j.t_mono_ns.saturating_sub(d_i),
        superseded,
        cause: if witness.is_some() {
            Cause::MachineStalled
        } else {
            cause
        },
        witness,
    }
}

/// A miss whose predecessor sample was lost: nothing to split.
fn unknown_miss(l: &Loop, j: &Sample) -> Explained {
    Explained {
        kind: Kind::Miss,
        seq: j.seq.saturating_sub(1),
        tick: j.tick.saturating_sub(1),
        t_mono_ns: j.t_mono_ns,
        wake_ns: l.lateness(j),
        to_controller_ns: None,
        compute_ns: None,
        slack_ns: None,
        budget_ns: l.period,
        superseded: false,
        cause: Cause::Unknown,
        witness: None,
    }
}

/// A wake more than a period late: the driver's, unless a witness saw the same gap.
fn explain_late(l: &Loop, s: &Sample) -> Explained {
    let d = l.deadline(s);
    let witness = l.witness(Cause::DriverWake, d + l.median[0], s.t_mono_ns);
    Explained {
        kind: Kind::LateWake,
        seq: s.seq,
        tick: s.tick,
        t_mono_ns: s.t_mono_ns,
        wake_ns: s.t_mono_ns.saturating_sub(d),
        to_controller_ns: None,
        compute_ns: None,
        slack_ns: None,
        budget_ns: l.period,
        superseded: false,
        cause: if witness.is_some() {
            Cause::MachineStalled
        } else {
            Cause::DriverWake
        },
        witness,
    }
}

/// Every deadline miss and every wake later than a period of the run, each split into its
/// stages and put on the stage that used the budget (or the machine).
pub fn attribute(stamps: &Stamps) -> Attribution {
    let l = Loop::new(stamps);
    let mut misses = Vec::new();
    let mut late_wakes = Vec::new();
    for (n, j) in l.samples.iter().enumerate() {
        if j.missed {
            let prev = n.checked_sub(1).map(|p| &l.samples[p]);
            misses.push(match prev.filter(|p| p.seq + 1 == j.seq) {
                Some(i) => explain_miss(&l, i, j),
                None => unknown_miss(&l, j),
            });
        }
        if l.lateness(j) > l.period {
            late_wakes.push(explain_late(&l, j));
        }
    }
    Attribution {
        period_ns: l.period,
        ticks: l.samples.len() as u64,
        median_ns: l.median,
        misses,
        late_wakes,
        sentinel: l.stamps.sentinel.is_some(),
    }
}

#[cfg(test)]
mod tests;
