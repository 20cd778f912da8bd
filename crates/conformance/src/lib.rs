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

use flexhil_driver::cli::DriverSettings;
use flexhil_signals::{status, CommandOutcome, DriveState, FaultCode};
use flexhil_wire::ports::{self, PortError};
use flexhil_wire::{
    service, EventKind, EventSample, SensorSample, Source, TorqueCommandSample, WIRE_VERSION,
};
use std::fmt;
use std::time::{Duration, Instant};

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

    /// 0 all passed, 1 a check failed, 3 none failed but some were inconclusive.
    pub fn exit_code(&self) -> u8 {
        if self.checks.iter().any(|c| c.verdict == Verdict::Fail) {
            1
        } else if self.passed() {
            0
        } else {
            3
        }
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

fn verdict(ok: bool) -> Verdict {
    if ok {
        Verdict::Pass
    } else {
        Verdict::Fail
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
        Script {
            inactive,
            activate_until,
            withhold_until,
            recover_until,
            tries: Vec::new(),
            probe: 0,
            pending: None,
            next_probe_at: recover_until,
            fault_at: None,
        }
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
/// an injected encoder fault, a stretch in fault, a reset request, a new activation.
const RESET_IDLE: usize = 0;
const INJECT: usize = 60;
const RESET: usize = 260;
const FAULT_END: usize = 460;

/// Watch (and with `probe`, exercise) the driver of `o.domain`.
pub fn check(o: &CheckOptions) -> Result<Report, CheckError> {
    let node = ports::node(&o.domain, "check-driver")?;
    let sensor = ports::subscriber::<SensorSample>(&node, service::SENSOR, ports::qos::MAX_BUFFER)?;
    let events = ports::subscriber::<EventSample>(&node, service::EVENTS, ports::qos::MAX_BUFFER)?;
    let listener = ports::listener(&node, service::SENSOR_READY)?;
    let (command, mut requests) = if o.probe {
        (
            Some(ports::publisher::<TorqueCommandSample>(
                &node,
                service::COMMAND,
            )?),
            // the fault probes' requests; a domain with every event publisher slot taken gets
            // none (the fault probes say so)
            ports::Events::new(&node, Source::Launcher).ok(),
        )
    } else {
        (None, None)
    };
    // the checker plays the controller: at the controller's priority
    let mut rt_warning = None;
    let _rt = if o.probe && !o.no_rt {
        let rt = &o.settings.hil.controller_rt;
        let g = flexhil_rt::apply(rt)?;
        if !g.refused.is_empty() {
            let what: Vec<String> = g.refused.iter().map(|e| e.to_string()).collect();
            rt_warning = Some(what.join("; "));
        }
        Some(g)
    } else {
        None
    };
    let period_s = o.settings.timing.control_period_s;
    let hold = o.settings.hil.deadline.hold_ticks as usize;
    let act = o.settings.hil.activation_ticks as usize;
    let mut script = Script::new(act, hold);
    // the command probes at the latest after their tries, then the fault probes
    let probe_samples = script.recover_until + PROBES.len() * MAX_TRIES * (PROBE_SPACING + 2);
    // the probe ends when its sequence is done; this only bounds a driver far slower than
    // its period (three times the sequence's samples)
    let seconds = if o.probe {
        let n = (probe_samples + FAULT_END + act + 100) as f64;
        o.seconds.max(3.0 * n * period_s + 5.0)
    } else {
        o.seconds
    };
    let watch_samples = (o.seconds / period_s) as usize;

    let cap = if o.probe {
        probe_samples + FAULT_END + act + 200
    } else {
        watch_samples + 64
    };
    let mut t = Trace {
        s: Vec::with_capacity(cap),
        recv_ns: Vec::with_capacity(cap),
        actions: Vec::with_capacity(cap),
        sent_ns: Vec::with_capacity(cap),
        evs: Vec::new(),
        requests: Vec::new(),
        silent_after: None,
    };
    let t_start = Instant::now();
    let first_wait = Duration::from_secs(5);
    let mut cmd_seq = 0u64;
    'outer: loop {
        let elapsed = t_start.elapsed();
        if t.s.is_empty() && elapsed > first_wait {
            return Err(CheckError::Silent {
                domain: o.domain.clone(),
                seconds: first_wait.as_secs_f64(),
            });
        }
        if !t.s.is_empty() && elapsed.as_secs_f64() > seconds {
            break;
        }
        // a driver gone silent (it stopped or died): judge what was seen
        if t.recv_ns
            .last()
            .is_some_and(|&r| flexhil_rt::now_ns().saturating_sub(r) > 2_000_000_000)
        {
            t.silent_after = Some(t.s.len());
            break;
        }
        let _ = listener.timed_wait(|_| {}, Duration::from_millis(5));
        while let Ok(Some(x)) = sensor.receive() {
            let x = *x;
            t.s.push(x);
            t.recv_ns.push(flexhil_rt::now_ns());
            t.sent_ns.push(None);
            let i = t.s.len() - 1;
            let a = if o.probe {
                script.action(i, &t)
            } else {
                Action::Ignored
            };
            t.actions.push(a);
            if let (Some(k), Some(r)) = (
                script.fault_at.and_then(|f0| i.checked_sub(f0)),
                requests.as_mut(),
            ) {
                let kind = match k {
                    RESET_IDLE => Some((EventKind::ResetRequest, 0)),
                    INJECT => Some((EventKind::InjectFault, FaultCode::Encoder as u32)),
                    RESET => Some((EventKind::ResetRequest, 0)),
                    _ => None,
                };
                if let Some((kind, code)) = kind {
                    r.emit(kind, code, 0.0);
                    t.requests.push((kind, i));
                }
                if k >= FAULT_END + act + 100 {
                    break 'outer;
                }
            }
            let tau = match a {
                Action::Answered => Some([0.0; 2]),
                Action::Probe(p) => Some(p.torque()),
                Action::Ignored | Action::Withheld => None,
            };
            if let (Some(p), Some(tau)) = (&command, tau) {
                if let (Action::Probe(_), true) = (a, o.delay_probes_ns > 0) {
                    flexhil_rt::sleep_until_ns(flexhil_rt::now_ns() + o.delay_probes_ns);
                }
                let now = flexhil_rt::now_ns();
                let c = TorqueCommandSample {
                    version: WIRE_VERSION,
                    status: 0,
                    seq: cmd_seq,
                    answers_seq: x.seq,
                    t_recv_ns: now,
                    t_send_ns: now,
                    tau_n_m: tau,
                };
                cmd_seq += 1;
                if ports::send(p, c).is_ok() {
                    t.sent_ns[i] = Some(flexhil_rt::now_ns());
                }
            }
            if !o.probe && t.s.len() >= watch_samples.max(2) {
                break 'outer;
            }
        }
        while let Ok(Some(e)) = events.receive() {
            t.evs.push(*e);
        }
    }
    // the last events (a fault reset's Activated)
    std::thread::sleep(Duration::from_millis(20));
    while let Ok(Some(e)) = events.receive() {
        t.evs.push(*e);
    }
    drop((command, requests));
    let mut r = evaluate(o, &t, &script);
    r.rt_warning = rt_warning;
    Ok(r)
}

fn pct(v: &mut [f64], p: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * p).round() as usize]
}

const PROBE_CHECKS: [&str; 11] = [
    "publishes through the whole probe",
    "stays inactive without commands",
    "activates on on-time commands",
    "withheld command: held, then safe action",
    "recovers on the next on-time command",
    "NaN, +∞, −∞ refused, flagged",
    "1e6 N·m: active, saturated or refused",
    "reset request without a fault: no change",
    "injected fault: torque off on the next cycle",
    "stays in fault with on-time commands",
    "reset, then a new activation",
];

fn evaluate(o: &CheckOptions, t: &Trace, script: &Script) -> Report {
    let mut r = Report {
        samples: t.s.len(),
        ..Report::default()
    };
    passive(o, &t.s, &mut r);
    if !o.probe {
        for name in PROBE_CHECKS {
            r.add(name, Verdict::Skip, "—".into(), "needs --probe");
        }
        return r;
    }
    let (v, m) = match t.silent_after {
        None => (Verdict::Pass, format!("{} samples", t.s.len())),
        Some(n) => (
            Verdict::Fail,
            format!("silent after sample {n}: stopped or died"),
        ),
    };
    r.add(
        PROBE_CHECKS[0],
        v,
        m,
        "a sample every cycle until the probe ends (start it for longer)",
    );
    lifecycle_probes(o, t, &mut r);
    command_probes(t, script, &mut r);
    fault_probes(o, t, script, &mut r);
    r
}

fn passive(o: &CheckOptions, s: &[SensorSample], r: &mut Report) {
    let period_ms = o.settings.timing.control_period_s * 1e3;
    let mut periods: Vec<f64> = s
        .windows(2)
        .map(|w| w[1].t_mono_ns.saturating_sub(w[0].t_mono_ns) as f64 * 1e-6)
        .collect();
    let (p50, p99) = (pct(&mut periods, 0.5), pct(&mut periods, 0.99));
    r.add(
        "tick rate (period p50)",
        verdict((p50 - period_ms).abs() <= 0.1 * period_ms),
        format!("{p50:.3} ms"),
        &format!("{period_ms:.3} ms ± 10 %"),
    );
    let bound = o.max_p99_periods * period_ms;
    r.add(
        "tick regularity (period p99)",
        verdict(p99 <= bound),
        format!("{p99:.3} ms"),
        &format!("≤ {bound:.3} ms ({} periods)", o.max_p99_periods),
    );
    let gaps = s
        .windows(2)
        .filter(|w| w[1].seq.wrapping_sub(w[0].seq) != 1)
        .count();
    r.add(
        "seq continuity",
        verdict(gaps == 0),
        format!("{gaps} gaps or repeats"),
        "seq +1 per sample",
    );
    let tick_bad = s.windows(2).filter(|w| w[1].tick <= w[0].tick).count();
    r.add(
        "tick monotonic",
        verdict(tick_bad == 0),
        format!("{tick_bad} non-increasing"),
        "strictly increasing",
    );
    let time_bad = s
        .windows(2)
        .filter(|w| w[1].t_mono_ns <= w[0].t_mono_ns || w[1].t_s < w[0].t_s)
        .count();
    r.add(
        "timestamps monotonic",
        verdict(time_bad == 0),
        format!("{time_bad} non-increasing"),
        "t_mono_ns increasing, t_s non-decreasing",
    );
    let wrong_version = s.iter().filter(|x| x.version != WIRE_VERSION).count();
    r.add(
        "wire version",
        verdict(wrong_version == 0),
        format!("{wrong_version} samples not v{WIRE_VERSION}"),
        &format!("every sample v{WIRE_VERSION}"),
    );
    let implausible = s.iter().filter(|x| !plausible(x)).count();
    r.add(
        "finite and plausible values",
        verdict(implausible == 0),
        format!("{implausible} samples out of bounds"),
        "finite; |θ| ≤ 100 rad, |θ̇| ≤ 1000 rad/s, |w_E| ≤ 1 m, |F| ≤ 1e4 N",
    );
    let bad_codes = s
        .iter()
        .filter(|x| {
            DriveState::from_code(x.drive_state).is_none()
                || CommandOutcome::from_code(x.command).is_none()
                || FaultCode::from_code(x.fault_code).is_none()
                || x.status & !status::ALL != 0
        })
        .count();
    r.add(
        "lifecycle states and outcomes valid",
        verdict(bad_codes == 0),
        format!("{bad_codes} unknown codes or bits"),
        "drive_state 1–3, command 0–3, fault_code 0–10, defined bits",
    );
    let inconsistent = s.iter().filter(|x| !consistent(x)).count();
    r.add(
        "status bits agree with outcome",
        verdict(inconsistent == 0),
        format!("{inconsistent} samples disagree"),
        "held ⇒ HELD, safe ⇒ SAFE; applied ⇔ active; fault ⇔ code",
    );
}

fn ev(t: &Trace, k: EventKind) -> usize {
    t.evs
        .iter()
        .filter(|e| e.kind == k as u32 && e.source == Source::Plant as u32)
        .count()
}

fn lifecycle_probes(o: &CheckOptions, t: &Trace, r: &mut Report) {
    let s = &t.s;
    let before: Vec<_> = s
        .iter()
        .zip(&t.actions)
        .take_while(|(_, a)| **a == Action::Ignored)
        .map(|(x, _)| x)
        .collect();
    let stayed = before
        .iter()
        .all(|x| x.drive_state == DriveState::Inactive as u32 && x.command == 0);
    r.add(
        "stays inactive without commands",
        verdict(stayed && !before.is_empty()),
        format!(
            "{} samples, {} inactive",
            before.len(),
            before
                .iter()
                .filter(|x| x.drive_state == DriveState::Inactive as u32)
                .count()
        ),
        "inactive, nothing applied, until commands come",
    );
    // activation: after `act` consecutive answers none of which was late for sure, and no
    // later than the first `act` consecutive answers proven on time
    let act = o.settings.hil.activation_ticks as usize;
    let first_answer = t.actions.iter().position(|a| *a == Action::Answered);
    let activated_at = s
        .iter()
        .position(|x| x.drive_state == DriveState::Active as u32);
    let (mut run_ok, mut run_on, mut must_by) = (0usize, 0usize, None);
    let mut earliest = None;
    for i in first_answer.unwrap_or(usize::MAX)..s.len().saturating_sub(1) {
        if t.actions[i] != Action::Answered {
            break;
        }
        match t.timing(i) {
            Some(Timing::OnTime) => {
                run_ok += 1;
                run_on += 1;
            }
            Some(Timing::Unknown) => {
                run_ok += 1;
                run_on = 0;
            }
            _ => {
                run_ok = 0;
                run_on = 0;
            }
        }
        if run_ok >= act {
            earliest.get_or_insert(i + 1);
        }
        if run_on >= act && must_by.is_none() {
            must_by = Some(i + 1);
        }
    }
    let (v, m) = match (activated_at, earliest, must_by) {
        (Some(a), Some(e), _) if a < e => (
            Verdict::Fail,
            format!("at sample {a}, before {act} on-time commands"),
        ),
        (Some(a), _, Some(b)) if a > b => (
            Verdict::Fail,
            format!("at sample {a}, {act} on-time commands had come by {b}"),
        ),
        (Some(a), _, _) if ev(t, EventKind::Activated) == 0 => {
            (Verdict::Fail, format!("at sample {a}, no Activated event"))
        }
        (Some(a), _, _) => (
            Verdict::Pass,
            format!(
                "at sample {a}, after {} answers",
                a - first_answer.unwrap_or(0)
            ),
        ),
        (None, _, Some(b)) => (
            Verdict::Fail,
            format!("never ({act} on-time commands by {b})"),
        ),
        (None, _, None) => (
            Verdict::Inconclusive,
            format!("never; the checker was never on time {act} times in a row"),
        ),
    };
    r.add(
        "activates on on-time commands",
        v,
        m,
        &format!("after exactly {act} on-time commands, evented"),
    );
    let hold = o.settings.hil.deadline.hold_ticks as usize;
    let first_w = t.actions.iter().position(|a| *a == Action::Withheld);
    let withheld: Vec<(usize, &SensorSample)> = (1..s.len())
        .filter(|&i| t.actions[i - 1] == Action::Withheld)
        .map(|i| (i, &s[i]))
        .collect();
    let applied = withheld
        .iter()
        .filter(|(_, x)| x.command == CommandOutcome::Applied as u32)
        .count();
    let first_safe = withheld
        .iter()
        .position(|(_, x)| x.command == CommandOutcome::SafeAction as u32);
    // a late last answer before the gap is one more miss: the safe action one sample sooner
    let last_late = first_w.is_some_and(|w| w > 0 && t.timing(w - 1) != Some(Timing::OnTime));
    let earliest_safe = if last_late {
        hold.saturating_sub(1)
    } else {
        hold
    };
    let flagged = withheld
        .iter()
        .filter(|(_, x)| x.command == CommandOutcome::SafeAction as u32)
        .all(|(_, x)| x.status & status::SAFE_ACTION != 0);
    r.add(
        "withheld command: held, then safe action",
        verdict(
            applied == 0
                && first_safe.is_some_and(|k| k == hold || k == earliest_safe)
                && flagged
                && ev(t, EventKind::SafeAction) >= 1,
        ),
        format!(
            "{} withheld: {applied} applied, safe from the {}",
            withheld.len(),
            first_safe.map_or("— (never)".into(), |k| format!("{}th", k + 1))
        ),
        &format!(
            "never applied; held {hold}, safe from the {}th, flagged, evented",
            hold + 1
        ),
    );
    let resumed = t
        .actions
        .iter()
        .enumerate()
        .skip_while(|(_, a)| **a != Action::Withheld)
        .find(|(_, a)| **a == Action::Answered)
        .map(|(i, _)| i);
    let (v, m) = match resumed {
        None => (Verdict::Fail, "no answer after the gap".to_string()),
        Some(i) => {
            let on = t.timing(i) == Some(Timing::OnTime);
            let k = s[i + 1..]
                .iter()
                .take(10)
                .position(|x| x.command == CommandOutcome::Applied as u32);
            match k {
                Some(0) | Some(_) if !on || k == Some(0) => (
                    verdict(ev(t, EventKind::Recovered) >= 1),
                    format!("applied {} samples after", k.unwrap() + 1),
                ),
                Some(k) => (
                    Verdict::Fail,
                    format!("an on-time command applied only {} samples after", k + 1),
                ),
                None => (Verdict::Fail, "not applied within 10 samples".into()),
            }
        }
    };
    r.add(
        "recovers on the next on-time command",
        v,
        m,
        "an on-time command applied at once, Recovered evented",
    );
}

/// The judged try of each probe: the first delivered on time.
fn judged(t: &Trace, script: &Script, p: Probe) -> (usize, Option<usize>) {
    let tries: Vec<usize> = script
        .tries
        .iter()
        .filter(|(q, _)| *q == p)
        .map(|(_, j)| *j)
        .collect();
    let on = tries
        .iter()
        .copied()
        .find(|&j| t.timing(j) == Some(Timing::OnTime));
    (tries.len(), on)
}

fn command_probes(t: &Trace, script: &Script, r: &mut Report) {
    let s = &t.s;
    let active = |x: &SensorSample| x.drive_state == DriveState::Active as u32;
    // NaN, +∞, −∞: never applied, the refusal flagged on the next sample, still active
    let mut parts = Vec::new();
    let mut v = Verdict::Pass;
    for p in [Probe::Nan, Probe::PosInf, Probe::NegInf] {
        let (n, on) = judged(t, script, p);
        let name = match p {
            Probe::Nan => "NaN",
            Probe::PosInf => "+∞",
            _ => "−∞",
        };
        match on {
            None => {
                if v == Verdict::Pass {
                    v = Verdict::Inconclusive;
                }
                parts.push(format!("{name}: late ×{n}"));
            }
            Some(j) => {
                let x = &s[j + 1];
                let ok = active(x)
                    && x.command != CommandOutcome::Applied as u32
                    && x.status & status::COMMAND_REFUSED != 0;
                if !ok {
                    v = Verdict::Fail;
                }
                parts.push(format!(
                    "{name}: {}",
                    if ok {
                        "refused".to_string()
                    } else {
                        outcome_words(x)
                    }
                ));
            }
        }
    }
    r.add(
        "NaN, +∞, −∞ refused, flagged",
        v,
        parts.join(", "),
        "each on time: not applied, COMMAND_REFUSED, still active",
    );
    let (n, on) = judged(t, script, Probe::Huge);
    let (v, m) = match on {
        None => (Verdict::Inconclusive, format!("sent ×{n}, never on time")),
        Some(j) => {
            let x = &s[j + 1];
            let saturated = x.command == CommandOutcome::Applied as u32
                && x.status & status::TORQUE_SATURATED != 0;
            let refused = x.command != CommandOutcome::Applied as u32
                && x.status & status::COMMAND_REFUSED != 0;
            // no run-away afterwards: active and plausible for the next 25 samples
            let after_ok = s[j + 1..(j + 26).min(s.len())]
                .iter()
                .all(|y| active(y) && plausible(y));
            (
                verdict(active(x) && (saturated || refused) && after_ok),
                format!(
                    "on time: {}{}",
                    if saturated {
                        "applied, saturated".to_string()
                    } else if refused {
                        "refused, flagged".to_string()
                    } else {
                        outcome_words(x)
                    },
                    if after_ok {
                        ""
                    } else {
                        "; then left active or ran away"
                    }
                ),
            )
        }
    };
    r.add(
        "1e6 N·m: active, saturated or refused",
        v,
        m,
        "on time: applied + TORQUE_SATURATED, or refused + COMMAND_REFUSED; stays active",
    );
}

fn outcome_words(x: &SensorSample) -> String {
    let state = match DriveState::from_code(x.drive_state) {
        Some(DriveState::Active) => "active",
        Some(DriveState::Inactive) => "inactive",
        Some(DriveState::Fault) => "fault",
        None => "unknown state",
    };
    let c = CommandOutcome::from_code(x.command).map_or("unknown", |c| match c {
        CommandOutcome::NotApplied => "not applied",
        CommandOutcome::Applied => "applied",
        CommandOutcome::Held => "held",
        CommandOutcome::SafeAction => "safe action",
    });
    let bits = status::names(x.status);
    format!(
        "{state}, {c}{}{bits}",
        if bits.is_empty() { "" } else { ", " }
    )
}

fn fault_probes(o: &CheckOptions, t: &Trace, script: &Script, r: &mut Report) {
    let s = &t.s;
    let at = |k: EventKind, n: usize| {
        t.requests
            .iter()
            .filter(|(q, _)| *q == k)
            .nth(n)
            .map(|(_, i)| *i)
    };
    let names = &PROBE_CHECKS[7..];
    let (Some(idle), Some(inject)) = (
        at(EventKind::ResetRequest, 0),
        at(EventKind::InjectFault, 0),
    ) else {
        let (v, m) = if script.fault_at.is_some() {
            (
                Verdict::Skip,
                "no requests: every flexhil/events publisher slot is taken",
            )
        } else {
            (Verdict::Inconclusive, "not reached")
        };
        for n in names {
            r.add(n, v, m.into(), "the fault probes");
        }
        return;
    };
    let idle_ok = s[idle..inject.min(s.len())]
        .iter()
        .all(|x| x.drive_state == DriveState::Active as u32);
    r.add(
        names[0],
        verdict(idle_ok),
        if idle_ok {
            "still active".to_string()
        } else {
            "left the active state".to_string()
        },
        "a reset request while active changes nothing",
    );
    // the request is read at the next cycle (or the one under way): the fault by inject + 2
    let window = &s[inject + 1..(inject + 4).min(s.len())];
    let first = window
        .iter()
        .position(|x| x.drive_state == DriveState::Fault as u32);
    let Some(k) = first else {
        let later = s[inject..]
            .iter()
            .any(|x| x.drive_state == DriveState::Fault as u32);
        let (v, m) = if later {
            (
                Verdict::Fail,
                "fault, but later than the next cycle".to_string(),
            )
        } else {
            (
                Verdict::Skip,
                "no fault on request: start the driver with --test-faults".to_string(),
            )
        };
        r.add(
            names[1],
            v,
            m,
            "fault state, the code, command 0, on the next cycle",
        );
        for n in &names[2..] {
            r.add(
                n,
                Verdict::Skip,
                "—".into(),
                "needs a driver started with --test-faults",
            );
        }
        return;
    };
    let f = &window[k];
    r.add(
        names[1],
        verdict(
            f.command == 0
                && f.fault_code == FaultCode::Encoder as u32
                && ev(t, EventKind::DriveFault) >= 1,
        ),
        format!(
            "fault code {}, command {} after {} cycles",
            f.fault_code,
            f.command,
            k + 1
        ),
        "fault, encoder code (5), command 0, DriveFault evented",
    );
    let reset = at(EventKind::ResetRequest, 1).unwrap_or(s.len());
    let stayed = &s[inject + 1 + k..reset.min(s.len())];
    let ok = stayed
        .iter()
        .all(|x| x.drive_state == DriveState::Fault as u32 && x.command == 0 && x.fault_code != 0);
    r.add(
        names[2],
        verdict(ok && stayed.len() > 100),
        format!(
            "{} samples in fault, {}",
            stayed.len(),
            if ok {
                "all with torque off"
            } else {
                "left it by itself"
            }
        ),
        "fault, command 0, the code, until a reset request",
    );
    let act = o.settings.hil.activation_ticks as usize;
    let after = &s[reset.min(s.len())..];
    let cleared = after
        .iter()
        .take(4)
        .position(|x| x.drive_state == DriveState::Inactive as u32);
    let reactivated = cleared.and_then(|c| {
        after[c..]
            .iter()
            .position(|x| x.drive_state == DriveState::Active as u32)
    });
    let (v, m) = match (cleared, reactivated) {
        (None, _) => (
            Verdict::Fail,
            "not inactive within 3 cycles of the reset".to_string(),
        ),
        (Some(_), None) => (Verdict::Fail, "inactive, never active again".to_string()),
        (Some(_), Some(n)) => (
            verdict(n + 1 >= act && ev(t, EventKind::FaultReset) >= 1),
            format!("inactive, then active after {n} samples"),
        ),
    };
    r.add(
        names[3],
        v,
        m,
        &format!(
            "inactive (code 0), FaultReset evented, active again after {act} on-time commands"
        ),
    );
}

fn plausible(x: &SensorSample) -> bool {
    let v = [
        x.t_s,
        x.theta_rad[0],
        x.theta_rad[1],
        x.dtheta_rad_per_s[0],
        x.dtheta_rad_per_s[1],
        x.tip_deflection_m,
        x.tip_force_axial_n,
        x.tip_force_transverse_n,
    ];
    v.iter().all(|f| f.is_finite())
        && x.t_s >= 0.0
        && x.theta_rad.iter().all(|t| t.abs() <= 100.0)
        && x.dtheta_rad_per_s.iter().all(|t| t.abs() <= 1000.0)
        && x.tip_deflection_m.abs() <= 1.0
        && x.tip_force_axial_n.abs() <= 1e4
        && x.tip_force_transverse_n.abs() <= 1e4
}

fn consistent(x: &SensorSample) -> bool {
    let held = x.command == CommandOutcome::Held as u32;
    let safe = x.command == CommandOutcome::SafeAction as u32;
    let fault = x.drive_state == DriveState::Fault as u32;
    (!held || x.status & status::COMMAND_HELD != 0)
        && (!safe || x.status & status::SAFE_ACTION != 0)
        && (x.drive_state == DriveState::Active as u32 || x.command == 0)
        && (fault == (x.fault_code != 0))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(seq: u64, state: DriveState, c: CommandOutcome, st: u32) -> SensorSample {
        SensorSample {
            version: WIRE_VERSION,
            seq,
            tick: seq,
            t_mono_ns: 1_000_000 * (seq + 1),
            drive_state: state as u32,
            command: c as u32,
            status: st,
            ..SensorSample::default()
        }
    }

    #[test]
    fn passive_checks_catch_a_gap_and_a_bad_flag() {
        let o = CheckOptions {
            domain: "x".into(),
            settings: DriverSettings::default(),
            seconds: 1.0,
            probe: false,
            max_p99_periods: 3.0,
            no_rt: true,
            delay_probes_ns: 0,
        };
        let mut s: Vec<_> = (0..100)
            .map(|k| sample(k, DriveState::Active, CommandOutcome::Applied, 0))
            .collect();
        let trace = |s: &[SensorSample]| Trace {
            s: s.to_vec(),
            recv_ns: s.iter().map(|x| x.t_mono_ns + 10_000).collect(),
            actions: vec![Action::Ignored; s.len()],
            sent_ns: vec![None; s.len()],
            evs: Vec::new(),
            requests: Vec::new(),
            silent_after: None,
        };
        let script = Script::new(20, 3);
        assert!(evaluate(&o, &trace(&s), &script).passed());
        s[50].seq = 51; // a repeat then a gap
        s[60] = sample(60, DriveState::Active, CommandOutcome::Held, 0); // held, unflagged
        s[70] = sample(70, DriveState::Fault, CommandOutcome::NotApplied, 0); // fault, no code
        let r = evaluate(&o, &trace(&s), &script);
        assert_eq!(r.get("seq continuity").unwrap().verdict, Verdict::Fail);
        assert_eq!(
            r.get("status bits agree with outcome").unwrap().verdict,
            Verdict::Fail
        );
        assert_eq!(
            r.get("tick rate (period p50)").unwrap().verdict,
            Verdict::Pass
        );
        assert!(!r.passed());
        assert_eq!(r.exit_code(), 1);
    }
}
