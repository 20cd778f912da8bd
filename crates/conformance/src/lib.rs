//! `flexhil check-driver`: is a running driver fit to close the loop?
//!
//! Attaches to a driver's domain and watches its samples for a while. Passive checks (always):
//! tick rate and regularity, `seq` continuity, `tick` and timestamp monotonicity, the wire
//! version, finite and plausible values, valid lifecycle states and outcomes, and status bits
//! that agree with the outcome. With `probe`, the checker also plays the controller (zero
//! torque, answered at once, at the controller's real-time priority) and exercises the
//! contract's active clauses: the drive stays inactive without commands, activates on on-time
//! commands, holds and then applies the safe action (flagged) when a command is withheld,
//! recovers, refuses NaN, +∞ and −∞ (flagged), stays active and saturates (flagged) or refuses
//! (flagged) 1e6 N·m, ignores a reset request without a fault, and — for a driver started with
//! `--test-faults` — takes the torque off on an injected fault, stays in fault, and leaves it
//! only on a reset request and a new activation.
//!
//! A probe proves it was delivered on time before it judges: the checker notes when each of
//! its commands was sent (after the send returned) and compares it with the stamp of the
//! driver's next sample (the wake of the cycle that takes it): sent before it, the command was
//! there in time; sent after the checker received that next sample, it was late for sure. A
//! late probe is sent again (up to ten times); a check whose probe was never on time is
//! *inconclusive* (the checker's lateness, not the driver's fault), never a FAIL. Run the probe
//! only against a driver with no controller of its own in the loop.
#![deny(missing_docs)]

use flexhil_core::signals::{CommandOutcome, DriveState, FaultCode};
use flexhil_driver::cli::DriverSettings;
use flexhil_wire::ports::{self, PortError};
use flexhil_wire::{
    service, EventKind, EventSample, SensorSample, Source, TorqueCommandSample, WIRE_VERSION,
};
use std::fmt;
use std::time::{Duration, Instant};

mod checks;
pub mod flags;

/// What to check.
#[derive(Debug, Clone)]
pub struct CheckOptions {
    /// The driver's domain.
    pub domain: String,
    /// The driver's settings (period, hold, activation, the controller's real-time options),
    /// from the run's scenario file.
    pub settings: DriverSettings,
    /// How long to watch (the probe adds the time its sequence needs), s.
    pub seconds: f64,
    /// Play the controller and exercise the active clauses.
    pub probe: bool,
    /// The regularity check's bound on the period's p99, in periods (a shared machine's
    /// stalls reach several; `flexhil bench` measures them, this only bounds them).
    pub max_p99_periods: f64,
    /// Play the controller without its real-time options.
    pub no_rt: bool,
    /// Test only: hold every probe command this long before sending it (a late checker).
    pub delay_probes_ns: u64,
    /// The scenario (its plant model): the torque probe's response is fitted against it
    /// (`None`: not fitted).
    pub scenario: Option<flexhil_scenario::config::Scenario>,
}

/// A check's result.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// The driver did what the contract says.
    Pass,
    /// It did not.
    Fail,
    /// Not run (needs `--probe`, or a driver started with `--test-faults`).
    Skip,
    /// The checker could not deliver its probe on time: nothing is said of the driver.
    Inconclusive,
}

/// One line of the table.
#[derive(Debug, Clone, PartialEq)]
pub struct Check {
    /// What was checked.
    pub name: &'static str,
    /// The verdict.
    pub verdict: Verdict,
    /// What was measured.
    pub measured: String,
    /// What the contract requires.
    pub expected: String,
}

/// The table of a check run.
#[derive(Debug, Clone, Default)]
pub struct Report {
    /// The checks, in order.
    pub checks: Vec<Check>,
    /// Samples seen.
    pub samples: usize,
    /// The real-time setting the checker could not have, if any.
    pub rt_warning: Option<String>,
    /// What the reader should know to read the table (printed before it, `note: …`).
    pub notes: Vec<String>,
}

impl flexhil_rt::Outcome for Report {
    /// 0 all passed, 1 a check failed, 3 none failed but some were inconclusive.
    fn exit_code(&self) -> u8 {
        if self.checks.iter().any(|c| c.verdict == Verdict::Fail) {
            1
        } else if self.passed() {
            0
        } else {
            3
        }
    }
}

impl Report {
    /// Every check that ran passed (none inconclusive), and at least one ran.
    pub fn passed(&self) -> bool {
        self.checks.iter().any(|c| c.verdict == Verdict::Pass)
            && self
                .checks
                .iter()
                .all(|c| matches!(c.verdict, Verdict::Pass | Verdict::Skip))
    }

    /// The check named `name`.
    pub fn get(&self, name: &str) -> Option<&Check> {
        self.checks.iter().find(|c| c.name == name)
    }

    fn add(&mut self, name: &'static str, verdict: Verdict, measured: String, expected: &str) {
        self.checks.push(Check {
            name,
            verdict,
            measured,
            expected: expected.to_string(),
        });
    }
}

impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(w) = &self.rt_warning {
            writeln!(
                f,
                "warning: the checker runs without {w}: its answers may be late"
            )?;
        }
        for n in &self.notes {
            writeln!(f, "note: {n}")?;
        }
        writeln!(
            f,
            "{:<12} {:<44} {:<48} expected",
            "result", "check", "measured"
        )?;
        for c in &self.checks {
            let r = match c.verdict {
                Verdict::Pass => "PASS",
                Verdict::Fail => "FAIL",
                Verdict::Skip => "skip",
                Verdict::Inconclusive => "inconclusive",
            };
            writeln!(
                f,
                "{r:<12} {:<44} {:<48} {}",
                c.name, c.measured, c.expected
            )?;
        }
        let n = |v: Verdict| self.checks.iter().filter(|c| c.verdict == v).count();
        write!(
            f,
            "{} samples; {} checks passed, {} failed, {} inconclusive",
            self.samples,
            n(Verdict::Pass),
            n(Verdict::Fail),
            n(Verdict::Inconclusive)
        )
    }
}

/// Why the checker could not attach.
#[derive(Debug, thiserror::Error)]
pub enum CheckError {
    /// A port of the contract.
    #[error(transparent)]
    Port(#[from] PortError),
    /// No sample arrived at all.
    #[error("no sensor sample arrived in domain {domain} within {seconds} s: is a driver running there?")]
    Silent {
        /// The domain.
        domain: String,
        /// How long it waited.
        seconds: f64,
    },
    /// A real-time setting was refused in strict mode.
    #[error(transparent)]
    Rt(#[from] flexhil_rt::RtRefused),
}

/// What the probe did with a sample.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Action {
    Ignored,
    Answered,
    Withheld,
    /// The torque probe's small excitation, N·m.
    Excite([f64; 2]),
    /// Zero torque answered, and this torque from a second publisher of the checker's (a
    /// commander the drive is not bound to), N·m.
    Rogue([f64; 2]),
    Probe(Probe),
}

/// The probes that must be delivered on time to judge.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Probe {
    Nan,
    PosInf,
    NegInf,
    Huge,
}

const PROBES: [Probe; 4] = [Probe::Nan, Probe::PosInf, Probe::NegInf, Probe::Huge];
const MAX_TRIES: usize = 10;
/// Samples between two probes (the drive settles, a held command recovers).
const PROBE_SPACING: usize = 30;

impl Probe {
    /// Its name in the table's words.
    fn name(self) -> &'static str {
        match self {
            Probe::Nan => "NaN",
            Probe::PosInf => "+∞",
            Probe::NegInf => "−∞",
            Probe::Huge => "1e6",
        }
    }

    fn torque(self) -> [f64; 2] {
        match self {
            Probe::Nan => [f64::NAN, 0.0],
            Probe::PosInf => [0.0, f64::INFINITY],
            Probe::NegInf => [f64::NEG_INFINITY, 0.0],
            Probe::Huge => [1e6, -1e6],
        }
    }
}

/// Whether the command answering a sample was there when the driver took commands for the
/// next one.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Timing {
    /// Sent before the next sample's stamp (the wake of the cycle that takes it).
    OnTime,
    /// Sent after the checker received the next sample: that cycle had taken its commands.
    Late,
    /// In between: the driver may or may not have seen it.
    Unknown,
}

/// Everything the run recorded, sample by sample.
#[derive(Clone)]
struct Trace {
    s: Vec<SensorSample>,
    /// When the checker received each sample, ns.
    recv_ns: Vec<u64>,
    actions: Vec<Action>,
    /// When the answer to each sample was sent (after the send returned), ns.
    sent_ns: Vec<Option<u64>>,
    evs: Vec<EventSample>,
    /// Sample index at which each request was sent: (kind, index).
    requests: Vec<(EventKind, usize)>,
    /// The driver fell silent for 2 s after this many samples, before the probe's end.
    silent_after: Option<usize>,
    /// The checker ran at the controller's real-time priority: its own wake-ups are not in
    /// the arrival times' tail.
    checker_rt: bool,
    /// The checker had its second commander's publisher.
    second_commander: bool,
}

impl Trace {
    /// The timing of the answer to sample `i` (`None`: not answered, or no next sample).
    fn timing(&self, i: usize) -> Option<Timing> {
        let sent = self.sent_ns[i]?;
        let next = self.s.get(i + 1)?;
        Some(if sent < next.t_mono_ns {
            Timing::OnTime
        } else if sent > self.recv_ns[i + 1] {
            Timing::Late
        } else {
            Timing::Unknown
        })
    }
}

/// The phases of the probe, by sample index.
struct Script {
    inactive: usize,
    activate_until: usize,
    withhold_until: usize,
    recover_until: usize,
    /// The torque probe's end (it starts at `recover_until`).
    excite_until: usize,
    /// The second commander's end (it starts at `excite_until`).
    rogue_until: usize,
    /// The fault probes, samples after `fault_at`: the injection, and the reset request
    /// after the fault was watched ([`Script::watch_fault`]).
    inject: usize,
    reset: usize,
    /// The probe under way and its tries: (probe, sample index it answered).
    tries: Vec<(Probe, usize)>,
    probe: usize,
    /// The try sent and not yet judged.
    pending: Option<(Probe, usize)>,
    next_probe_at: usize,
    /// Where the fault probes start (after the last command probe), if reached.
    fault_at: Option<usize>,
}

impl Script {
    fn new(act: usize, hold: usize) -> Self {
        let inactive = 50;
        let activate_until = inactive + act + 200;
        let withhold_until = activate_until + hold + 20;
        let recover_until = withhold_until + 100;
        let excite_until = recover_until + checks::torque::EXCITE_SAMPLES;
        let rogue_until = excite_until + checks::commander::SETTLE + checks::commander::SAMPLES;
        Script {
            inactive,
            activate_until,
            withhold_until,
            recover_until,
            excite_until,
            rogue_until,
            inject: INJECT,
            reset: INJECT + 2000,
            tries: Vec::new(),
            probe: 0,
            pending: None,
            next_probe_at: rogue_until,
            fault_at: None,
        }
    }

    /// Watch an injected fault for `samples` before the reset request.
    fn watch_fault(mut self, samples: usize) -> Self {
        self.reset = self.inject + samples;
        self
    }

    /// The samples of the fault probes, from `fault_at` to the end of the new activation.
    fn fault_samples(&self, act: usize) -> usize {
        self.reset + act + 200
    }

    /// What to do with sample `i`, the trace so far (samples `..=i`) in hand.
    fn action(&mut self, i: usize, t: &Trace) -> Action {
        if i < self.inactive {
            return Action::Ignored;
        }
        if i < self.activate_until {
            return Action::Answered;
        }
        if i < self.withhold_until {
            return Action::Withheld;
        }
        if i < self.recover_until {
            return Action::Answered;
        }
        if i < self.excite_until {
            return Action::Excite(checks::torque::excitation(i - self.recover_until));
        }
        if i < self.excite_until + checks::commander::SETTLE {
            return Action::Answered;
        }
        if i < self.rogue_until {
            let k = i - self.excite_until - checks::commander::SETTLE;
            return Action::Rogue(checks::commander::torque(k));
        }
        // the probe under way: judged once its next sample is in
        if let Some((p, j)) = self.pending {
            if j < i {
                self.pending = None;
                let tries = self.tries.iter().filter(|(q, _)| *q == p).count();
                if t.timing(j) == Some(Timing::OnTime) || tries >= MAX_TRIES {
                    self.probe += 1;
                }
                self.next_probe_at = i + PROBE_SPACING;
            }
        }
        if self.probe >= PROBES.len() {
            self.fault_at.get_or_insert(i + PROBE_SPACING);
            return Action::Answered;
        }
        if self.pending.is_none() && i >= self.next_probe_at {
            let p = PROBES[self.probe];
            self.tries.push((p, i));
            self.pending = Some((p, i));
            return Action::Probe(p);
        }
        Action::Answered
    }
}

/// The fault probes' sequence, from `Script::fault_at`: a reset request without a fault, then
/// an injected encoder fault, a stretch in fault of at least [`FAULT_WATCH_S`] (scaled with
/// `--seconds`), a reset request, a new activation.
const RESET_IDLE: usize = 0;
const INJECT: usize = 60;

/// The shortest watch of an injected fault before the probe's reset request, s: a fault
/// that ends by itself within it fails.
pub const FAULT_WATCH_S: f64 = 2.0;

/// The injected fault's watch for `seconds` of `--seconds`: at least [`FAULT_WATCH_S`], a
/// third of a longer probe.
pub fn fault_watch_s(seconds: f64) -> f64 {
    FAULT_WATCH_S.max(seconds / 3.0)
}

/// The checker's requests to describe itself (`DescribeRequest`), at these judged samples.
const DESCRIBE_AT: [usize; 2] = [1, 30];

/// The driver's first second is not judged: a driver started at the same moment as the
/// checker (`driver & flexhil check-driver …`) is still setting up (page faults, its services,
/// the checker's own start on the same cores), and its skipped ticks there say nothing of its
/// cycles. The checker waits until the driver's `tick · T` has passed this, s.
pub const SETTLE_S: f64 = 1.0;

/// How the drive stood when the probe began (the samples before its first answer).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Start {
    /// Inactive, no fault: a freshly started driver.
    Fresh,
    /// Active in the safe action (held or safe): an earlier probe or controller activated it
    /// and went away.
    LeftActive,
    /// Active and applying commands: another controller is in the loop.
    Driven,
    /// In fault.
    InFault(u32),
}

fn start_of(before: &[SensorSample]) -> Start {
    if let Some(x) = before
        .iter()
        .find(|x| x.drive_state == DriveState::Fault as u32)
    {
        Start::InFault(x.fault_code)
    } else if before
        .iter()
        .any(|x| x.command == CommandOutcome::Applied as u32)
    {
        Start::Driven
    } else if before
        .iter()
        .any(|x| x.drive_state != DriveState::Inactive as u32)
    {
        Start::LeftActive
    } else {
        Start::Fresh
    }
}

/// Watch (and with `probe`, exercise) the driver of `o.domain`. The checker leaves nothing in
/// the domain (with no other process there, it removes what is left of it).
pub fn check(o: &CheckOptions) -> Result<Report, CheckError> {
    let r = check_in_domain(o);
    let _ = flexhil_wire::domain::clean(&o.domain);
    r
}

fn check_in_domain(o: &CheckOptions) -> Result<Report, CheckError> {
    let node = ports::node(&o.domain, "check-driver")?;
    let sensor = ports::subscriber::<SensorSample>(&node, service::SENSOR, ports::qos::MAX_BUFFER)?;
    let events = ports::subscriber::<EventSample>(&node, service::EVENTS, ports::qos::MAX_BUFFER)?;
    let listener = ports::listener(&node, service::SENSOR_READY)?;
    let command = o
        .probe
        .then(|| ports::publisher::<TorqueCommandSample>(&node, service::COMMAND))
        .transpose()?;
    // the second commander: a publisher the drive is not bound to (none when the service's
    // publisher slots are taken: its row says so)
    let rogue = o
        .probe
        .then(|| ports::publisher::<TorqueCommandSample>(&node, service::COMMAND).ok())
        .flatten();
    // the fault probes' requests; a domain with every event publisher slot taken gets none
    // (the fault probes say so)
    let mut requests = o
        .probe
        .then(|| ports::Events::new(&node, Source::Launcher).ok())
        .flatten();
    let (rt, rt_warning) = controller_rt(o)?;
    let mut run = Run::new(o);
    run.t.checker_rt = rt.is_some() && rt_warning.is_none();
    run.t.second_commander = rogue.is_some();
    {
        let mut send = |c, second: bool| {
            let p = if second {
                rogue.as_ref()
            } else {
                command.as_ref()
            };
            p.is_some_and(|p| ports::send(p, c).is_ok())
        };
        let mut emit = |kind, code| requests.as_mut().map(|r| r.emit(kind, code, 0.0)).is_some();
        'outer: while run.keep_watching()? {
            let _ = listener.timed_wait(|_| {}, Duration::from_millis(5));
            while let Ok(Some(x)) = sensor.receive() {
                if run.take(*x, &mut send, &mut emit) {
                    break 'outer;
                }
            }
            while let Ok(Some(e)) = events.receive() {
                run.t.evs.push(*e);
            }
        }
    }
    // the last events (a fault reset's Activated)
    std::thread::sleep(Duration::from_millis(20));
    while let Ok(Some(e)) = events.receive() {
        run.t.evs.push(*e);
    }
    drop((command, rogue, requests));
    Ok(run.report(rt_warning))
}

/// The checker plays the controller: at the controller's priority (with `probe`, unless
/// `no_rt`). The guard, and what was refused, if anything.
fn controller_rt(
    o: &CheckOptions,
) -> Result<(Option<flexhil_rt::RtGuard>, Option<String>), CheckError> {
    if !o.probe || o.no_rt {
        return Ok((None, None));
    }
    let g = flexhil_rt::apply(&o.settings.hil.controller_rt)?;
    let warning = (!g.refused.is_empty()).then(|| {
        let what: Vec<String> = g.refused.iter().map(|e| e.to_string()).collect();
        what.join("; ")
    });
    Ok((Some(g), warning))
}

/// How long the run watches, in samples and seconds.
struct Plan {
    /// The probe's samples after `Script::fault_at`.
    fault_samples: usize,
    /// The bound on the judged time, s.
    bound_s: f64,
    /// Without the probe: the samples to watch.
    watch_samples: usize,
    /// Ticks of the driver's start-up, not judged.
    settle_ticks: u64,
    /// The trace's capacity, samples.
    cap: usize,
}

impl Plan {
    fn new(o: &CheckOptions, script: &Script) -> Self {
        let period_s = o.settings.timing.control_period_s;
        let act = o.settings.hil.activation_ticks as usize;
        // the command probes at the latest after their tries, then the fault probes
        let probe_samples = script.rogue_until + PROBES.len() * MAX_TRIES * (PROBE_SPACING + 2);
        let fault_samples = script.fault_samples(act);
        // the probe ends when its sequence is done and `o.seconds` have passed; this only
        // bounds a driver far slower than its period (three times the sequence's samples)
        let bound_s = if o.probe {
            let n = (probe_samples + fault_samples) as f64;
            o.seconds.max(3.0 * n * period_s + 5.0)
        } else {
            o.seconds
        };
        let watch_samples = (o.seconds / period_s) as usize;
        let cap = if o.probe {
            probe_samples + fault_samples + 100 + (o.seconds / period_s) as usize
        } else {
            watch_samples + 64
        };
        Plan {
            fault_samples,
            bound_s,
            watch_samples,
            settle_ticks: (SETTLE_S / period_s).ceil() as u64,
            cap,
        }
    }
}

/// A check run under way: the trace so far and the probe's state.
struct Run<'a> {
    o: &'a CheckOptions,
    plan: Plan,
    script: Script,
    t: Trace,
    t_start: Instant,
    cmd_seq: u64,
    /// When the driver's start-up had passed (judging began).
    settled_at: Option<Instant>,
    /// Start-up samples drained unjudged.
    unjudged: usize,
    /// When the last sample arrived, ns.
    last_raw_ns: Option<u64>,
    /// When the first sample arrived.
    first_raw: Option<Instant>,
    /// How the drive stood when the probe began.
    start: Option<Start>,
}

impl<'a> Run<'a> {
    fn new(o: &'a CheckOptions) -> Self {
        let hold = o.settings.hil.deadline.hold_ticks as usize;
        let period_s = o.settings.timing.control_period_s;
        let watch = (fault_watch_s(o.seconds) / period_s).ceil() as usize;
        let script = Script::new(o.settings.hil.activation_ticks as usize, hold).watch_fault(watch);
        let plan = Plan::new(o, &script);
        let cap = plan.cap;
        Run {
            o,
            plan,
            script,
            t: Trace {
                s: Vec::with_capacity(cap),
                recv_ns: Vec::with_capacity(cap),
                actions: Vec::with_capacity(cap),
                sent_ns: Vec::with_capacity(cap),
                evs: Vec::new(),
                requests: Vec::new(),
                silent_after: None,
                checker_rt: false,
                second_commander: false,
            },
            t_start: Instant::now(),
            cmd_seq: 0,
            settled_at: None,
            unjudged: 0,
            last_raw_ns: None,
            first_raw: None,
            start: None,
        }
    }

    /// Whether to wait for more samples: not once the bound has passed or the driver fell
    /// silent for 2 s (judge what was seen); an error if no sample came in the first 5 s.
    fn keep_watching(&mut self) -> Result<bool, CheckError> {
        let first_wait = Duration::from_secs(5);
        if self.last_raw_ns.is_none() && self.t_start.elapsed() > first_wait {
            return Err(CheckError::Silent {
                domain: self.o.domain.clone(),
                seconds: first_wait.as_secs_f64(),
            });
        }
        let judged_s = self.settled_at.map_or(0.0, |s| s.elapsed().as_secs_f64());
        if self.settled_at.is_some() && judged_s > self.plan.bound_s {
            return Ok(false);
        }
        let now = flexhil_rt::now_ns();
        if self
            .last_raw_ns
            .is_some_and(|r| now.saturating_sub(r) > 2_000_000_000)
        {
            self.t.silent_after = Some(self.t.s.len());
            return Ok(false);
        }
        Ok(true)
    }

    /// Whether sample `x` is judged: not during the driver's first `SETTLE_S` (by its ticks,
    /// or by the checker's clock for a driver whose tick is wrong).
    fn settled(&mut self, x: &SensorSample) -> bool {
        self.last_raw_ns = Some(flexhil_rt::now_ns());
        let first = *self.first_raw.get_or_insert_with(Instant::now);
        if self.settled_at.is_none() {
            if x.tick < self.plan.settle_ticks && first.elapsed().as_secs_f64() < SETTLE_S {
                self.unjudged += 1;
                return false;
            }
            self.settled_at = Some(Instant::now());
        }
        true
    }

    /// Record sample `x`, then (with the probe) send its requests and its answer. `true`:
    /// the run is done.
    fn take(
        &mut self,
        x: SensorSample,
        send: &mut impl FnMut(TorqueCommandSample, bool) -> bool,
        emit: &mut impl FnMut(EventKind, u32) -> bool,
    ) -> bool {
        if !self.settled(&x) {
            return false;
        }
        let (o, t) = (self.o, &mut self.t);
        t.s.push(x);
        t.recv_ns.push(flexhil_rt::now_ns());
        t.sent_ns.push(None);
        let i = t.s.len() - 1;
        if o.probe && i == self.script.inactive {
            self.start = Some(start_of(&t.s[..i]));
        }
        let a = if o.probe {
            self.script.action(i, t)
        } else {
            Action::Ignored
        };
        t.actions.push(a);
        self.request(i, emit);
        // the sequence done and, if asked for, the probe's --seconds: the end
        let fault_end = self.plan.fault_samples;
        if self.script.fault_at.is_some_and(|f0| i >= f0 + fault_end)
            && self
                .settled_at
                .is_some_and(|s| s.elapsed().as_secs_f64() >= o.seconds)
        {
            return true;
        }
        self.answer(i, &x, a, send);
        !o.probe && self.t.s.len() >= self.plan.watch_samples.max(2)
    }

    /// The fault probes' request due at sample `i`, if any: only to a drive no other
    /// controller drives.
    fn request(&mut self, i: usize, emit: &mut impl FnMut(EventKind, u32) -> bool) {
        if self.o.probe && DESCRIBE_AT.contains(&i) && emit(EventKind::DescribeRequest, 0) {
            self.t.requests.push((EventKind::DescribeRequest, i));
        }
        if !matches!(self.start, Some(Start::Fresh | Start::LeftActive)) {
            return;
        }
        let Some(k) = self.script.fault_at.and_then(|f0| i.checked_sub(f0)) else {
            return;
        };
        let kind = match k {
            RESET_IDLE => (EventKind::ResetRequest, 0),
            k if k == self.script.inject => (EventKind::InjectFault, FaultCode::Encoder as u32),
            k if k == self.script.reset => (EventKind::ResetRequest, 0),
            _ => return,
        };
        if emit(kind.0, kind.1) {
            self.t.requests.push((kind.0, i));
        }
    }

    /// Answer sample `x` (index `i`) as action `a` says; note when the answer was sent.
    fn answer(
        &mut self,
        i: usize,
        x: &SensorSample,
        a: Action,
        send: &mut impl FnMut(TorqueCommandSample, bool) -> bool,
    ) {
        let tau = match a {
            Action::Answered | Action::Rogue(_) => [0.0; 2],
            Action::Excite(tau) => tau,
            Action::Probe(p) => p.torque(),
            Action::Ignored | Action::Withheld => return,
        };
        if let (Action::Probe(_), true) = (a, self.o.delay_probes_ns > 0) {
            flexhil_rt::sleep_until_ns(flexhil_rt::now_ns() + self.o.delay_probes_ns);
        }
        let now = flexhil_rt::now_ns();
        let c = TorqueCommandSample {
            version: WIRE_VERSION,
            status: 0,
            seq: self.cmd_seq,
            answers_seq: x.seq,
            t_recv_ns: now,
            t_send_ns: now,
            tau_n_m: tau,
        };
        self.cmd_seq += 1;
        // the second commander's answer to the same sample, before the controller's on
        // even samples and after it on odd ones: a drive that takes the first or the last
        // command it drains is caught either way
        let rogue = |tau_n_m| TorqueCommandSample {
            seq: self.cmd_seq + (1 << 40),
            tau_n_m,
            ..c
        };
        let second = match a {
            Action::Rogue(r) => Some(rogue(r)),
            _ => None,
        };
        if let Some(r) = second.filter(|_| i.is_multiple_of(2)) {
            send(r, true);
        }
        if send(c, false) {
            self.t.sent_ns[i] = Some(flexhil_rt::now_ns());
        }
        if let Some(r) = second.filter(|_| !i.is_multiple_of(2)) {
            send(r, true);
        }
    }

    /// The table of what was seen.
    fn report(self, rt_warning: Option<String>) -> Report {
        let mut r = checks::evaluate(self.o, &self.t, &self.script);
        r.rt_warning = rt_warning;
        if self.unjudged > 0 {
            r.notes.push(format!(
                "the driver's first {SETTLE_S:.0} s (its start-up: {} samples) was not judged",
                self.unjudged
            ));
        }
        r
    }
}
