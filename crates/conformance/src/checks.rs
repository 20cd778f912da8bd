//! The checks: one function per line of the table, each judging a trace the run recorded.
//! `evaluate` puts them in the table's order; the probe's checks run only as far as the
//! drive's state at the probe's start lets them say something of the driver.

use super::{
    start_of, Action, Check, CheckOptions, Probe, Report, Script, Start, Timing, Trace, Verdict,
};
use flexhil_core::signals::{
    plausible, status, CommandOutcome, DriveState, FaultCode, Measurement,
};
use flexhil_wire::{capability, EventKind, SensorSample, Source, WIRE_VERSION};

pub(crate) mod clock;
pub(crate) mod commander;
mod faults;
#[cfg(test)]
mod tests;
pub(crate) mod torque;

use faults::fault_probes;
#[cfg(test)]
use faults::{injected_fault, reset_then_activation, reset_while_active, stays_in_fault};

pub(super) const PROBE_CHECKS: [&str; 12] = [
    "publishes through the whole probe",
    "stays inactive without commands",
    "activates on on-time commands",
    "withheld command: held, then safe action",
    "recovers on the next on-time command",
    torque::NAME,
    "NaN, +∞, −∞ refused, flagged",
    "1e6 N·m: active, saturated or refused",
    "reset request without a fault: no change",
    "injected fault: torque off on the next cycle",
    "stays in fault with on-time commands",
    "reset, then a new activation",
];

fn line(name: &'static str, verdict: Verdict, measured: String, expected: &str) -> Check {
    Check {
        name,
        verdict,
        measured,
        expected: expected.to_string(),
    }
}

fn verdict(ok: bool) -> Verdict {
    if ok {
        Verdict::Pass
    } else {
        Verdict::Fail
    }
}

/// The table of the run `t`: the passive checks, then (with `probe`) the probe's.
pub(super) fn evaluate(o: &CheckOptions, t: &Trace, script: &Script) -> Report {
    let mut r = Report {
        samples: t.s.len(),
        ..Report::default()
    };
    r.checks.extend(passive(o, &t.s));
    r.checks.extend(clock::rows(o, t));
    if !o.probe {
        for name in PROBE_CHECKS.iter().chain([&START_POSE, &commander::NAME]) {
            r.add(name, Verdict::Skip, "—".into(), "needs --probe");
        }
        return r;
    }
    r.checks.push(publishes_through(t));
    let before = &t.s[..script.inactive.min(t.s.len())];
    let start = start_of(before);
    if start != Start::Fresh {
        let m = "not judged: the drive was not freshly started";
        r.add(START_POSE, Verdict::Inconclusive, m.into(), RESTART);
    }
    if matches!(start, Start::Driven | Start::InFault(_)) {
        let m = "not judged: the probe did not drive the drive";
        r.add(commander::NAME, Verdict::Inconclusive, m.into(), RESTART);
    }
    match start {
        Start::Fresh => {
            r.checks.push(stays_inactive(t));
            r.checks.push(start_pose(o, before));
            r.checks.push(activates(o, t));
            after_start(o, t, script, &mut r);
        }
        Start::LeftActive => left_active(o, t, script, &mut r),
        Start::Driven => driven(&mut r),
        Start::InFault(code) => in_fault(o, code, &mut r),
    }
    r
}

/// The probe's checks after the start-up's: the deadline, the torque, the bad commands, the
/// faults. A row whose probe came after a fault the probe caused is not judged (the drive
/// was in fault: its answer says nothing of the clause); the fault is named in a note.
fn after_start(o: &CheckOptions, t: &Trace, script: &Script, r: &mut Report) {
    let hold = o.settings.hil.deadline.hold_ticks as usize;
    let caps = capabilities(t);
    let scenario_plant = caps.is_some_and(|c| c & capability::SCENARIO_PLANT != 0);
    let first = |p: Probe| {
        script
            .tries
            .iter()
            .find(|(q, _)| *q == p)
            .map_or(usize::MAX, |(_, j)| *j)
    };
    let mut rows = vec![
        (script.activate_until, held_then_safe(t, hold)),
        (script.withhold_until, recovers(t)),
        (
            script.recover_until,
            torque::row(o, t, script.recover_until, scenario_plant),
        ),
        (
            script.excite_until,
            commander::row(
                t,
                script.recover_until,
                script.excite_until + commander::SETTLE,
                t.second_commander,
            ),
        ),
        (first(Probe::Nan), non_finite_refused(t, script)),
        (first(Probe::Huge), huge_torque(t, script)),
    ];
    let f0 = script.fault_at.unwrap_or(usize::MAX);
    rows.extend(fault_probes(o, t, script).into_iter().map(|c| (f0, c)));
    let fault = probe_fault(t, script);
    if let Some((at, what)) = &fault {
        let x = &t.s[*at];
        r.notes.push(format!(
            "the drive faulted {what} (sample {at}, fault code {}: {}); the rows after it \
             are not judged",
            x.fault_code,
            FaultCode::from_code(x.fault_code).map_or("not a code of the table", |c| c.words())
        ));
    }
    for (start, c) in rows {
        match &fault {
            Some((at, what)) if start > *at => r.checks.push(line(
                c.name,
                Verdict::Inconclusive,
                format!("not judged: the drive faulted {what}"),
                &c.expected,
            )),
            _ => r.checks.push(c),
        }
    }
    if !scenario_plant {
        r.notes.push(
            "the torque the drive applies is not judged: it does not declare the scenario's \
             plant model (SCENARIO_PLANT), so this certificate does not say that the torque \
             it applies is the torque it reports"
                .into(),
        );
    }
}

/// The drive's capability word: the code of its `Ready` or `Capabilities` event (`None`:
/// it declared nothing the checker heard).
pub(super) fn capabilities(t: &Trace) -> Option<u32> {
    t.evs
        .iter()
        .filter(|e| e.source == Source::Plant as u32)
        .find(|e| e.kind == EventKind::Capabilities as u32 || e.kind == EventKind::Ready as u32)
        .map(|e| e.code)
}

/// The first fault of an active drive before the fault probes' injection, and the probe it
/// came at ("at the 1e6 probe", "on its first activation").
fn probe_fault(t: &Trace, script: &Script) -> Option<(usize, String)> {
    let end = script
        .fault_at
        .map_or(t.s.len(), |f| (f + script.inject + 1).min(t.s.len()));
    let first_active = t.s.iter().position(active)?;
    let at = (first_active..end).find(|&i| t.s[i].drive_state == DriveState::Fault as u32)?;
    let what = if at <= first_active + 5 {
        "on its first activation".to_string()
    } else if at <= script.withhold_until {
        "while the probe withheld its command".to_string()
    } else if at <= script.recover_until {
        "at the recovery after the withheld command".to_string()
    } else if at <= script.excite_until + 1 {
        "at the small-torque probe".to_string()
    } else if at <= script.rogue_until + 1 {
        "while a second commander sent torque".to_string()
    } else {
        match script.tries.iter().rev().find(|(_, j)| *j < at) {
            Some((p, _)) => format!("at the {} probe", p.name()),
            None => "with zero torque commanded".to_string(),
        }
    };
    Some((at, what))
}

fn inconclusive(r: &mut Report, names: &[&'static str], measured: &str, expected: &str) {
    for name in names {
        r.add(name, Verdict::Inconclusive, measured.into(), expected);
    }
}

const RESTART: &str = "a freshly started driver: restart it, then probe it";

/// The drive was active (in the safe action) at the start: the start-up is not judged; the
/// rest is, once the probe's on-time answers took the drive over (`Activated`, code 1).
fn left_active(o: &CheckOptions, t: &Trace, script: &Script, r: &mut Report) {
    r.notes.push(
        "the drive was already active when the probe began (in the safe action: an \
         earlier probe or controller activated it and stopped answering); a drive \
         stays active until it is restarted: restart the driver for its start-up checks"
            .into(),
    );
    let at_start = "active at the start, in the safe action";
    inconclusive(r, &PROBE_CHECKS[1..3], at_start, RESTART);
    let end = script.activate_until.min(t.s.len());
    let answered = &t.s[end.saturating_sub(50).max(script.inactive).min(end)..end];
    if answered
        .iter()
        .any(|x| x.command == CommandOutcome::Applied as u32)
    {
        after_start(o, t, script, r);
    } else {
        let never = "the drive never took the probe's commands";
        inconclusive(r, &PROBE_CHECKS[3..], never, RESTART);
        inconclusive(r, &[commander::NAME], never, RESTART);
    }
}

fn driven(r: &mut Report) {
    r.notes.push(
        "another controller drives this drive (its commands were applied before the \
         probe sent any): the probe needs the driver alone, with no controller in the \
         loop; no fault requests were sent"
            .into(),
    );
    inconclusive(
        r,
        &PROBE_CHECKS[1..],
        "another controller drives it",
        "the driver alone: stop its controller, restart the driver",
    );
}

fn in_fault(o: &CheckOptions, code: u32, r: &mut Report) {
    r.notes.push(format!(
        "the drive was in fault (fault code {code}) when the probe began; no fault \
         requests were sent: restart the driver (or reset it: flexhil fault --domain \
         {} reset), then probe it",
        o.domain
    ));
    let measured = format!("in fault at the start (code {code})");
    inconclusive(r, &PROBE_CHECKS[1..], &measured, RESTART);
}

/// The driver published to the probe's end (it did not stop or die under the probe).
fn publishes_through(t: &Trace) -> Check {
    let span_s = match (t.s.first(), t.s.last()) {
        (Some(a), Some(b)) => b.t_mono_ns.saturating_sub(a.t_mono_ns) as f64 * 1e-9,
        _ => 0.0,
    };
    let (v, m) = match t.silent_after {
        None => (
            Verdict::Pass,
            format!("{} samples over {span_s:.2} s", t.s.len()),
        ),
        Some(n) => (
            Verdict::Fail,
            format!("silent after sample {n}: stopped or died"),
        ),
    };
    line(
        PROBE_CHECKS[0],
        v,
        m,
        "a sample every cycle to the probe's end (a driver's --duration must outlast it)",
    )
}

// ---- the passive checks ----

/// The passive checks, in the table's order.
fn passive(o: &CheckOptions, s: &[SensorSample]) -> Vec<Check> {
    let period_ms = o.settings.timing.control_period_s * 1e3;
    vec![
        tick_rate(s, period_ms),
        tick_regularity(s, period_ms, o.max_p99_periods),
        seq_continuity(s),
        tick_monotonic(s),
        timestamps_monotonic(s),
        wire_version(s),
        finite_and_plausible(s),
        codes_valid(s),
        status_agrees(s),
    ]
}

/// The `p` quantile of `v` (sorted in place); NaN for none.
fn pct(v: &mut [f64], p: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * p).round() as usize]
}

/// The periods between successive samples' stamps, ms.
fn periods_ms(s: &[SensorSample]) -> Vec<f64> {
    s.windows(2)
        .map(|w| w[1].t_mono_ns.saturating_sub(w[0].t_mono_ns) as f64 * 1e-6)
        .collect()
}

/// The period's median within 10 % of the configured period.
fn tick_rate(s: &[SensorSample], period_ms: f64) -> Check {
    let p50 = pct(&mut periods_ms(s), 0.5);
    line(
        "tick rate (period p50)",
        verdict((p50 - period_ms).abs() <= 0.1 * period_ms),
        format!("{p50:.3} ms"),
        &format!("{period_ms:.3} ms ± 10 %"),
    )
}

/// The period's p99 within `max_p99_periods` periods.
fn tick_regularity(s: &[SensorSample], period_ms: f64, max_p99_periods: f64) -> Check {
    let p99 = pct(&mut periods_ms(s), 0.99);
    let bound = max_p99_periods * period_ms;
    line(
        "tick regularity (period p99)",
        verdict(p99 <= bound),
        format!("{p99:.3} ms"),
        &format!("≤ {bound:.3} ms ({max_p99_periods} periods)"),
    )
}

fn seq_continuity(s: &[SensorSample]) -> Check {
    let gaps = s
        .windows(2)
        .filter(|w| w[1].seq.wrapping_sub(w[0].seq) != 1)
        .count();
    line(
        "seq continuity",
        verdict(gaps == 0),
        format!("{gaps} gaps or repeats"),
        "seq +1 per sample",
    )
}

fn tick_monotonic(s: &[SensorSample]) -> Check {
    let bad = s.windows(2).filter(|w| w[1].tick <= w[0].tick).count();
    line(
        "tick monotonic",
        verdict(bad == 0),
        format!("{bad} non-increasing"),
        "strictly increasing",
    )
}

fn timestamps_monotonic(s: &[SensorSample]) -> Check {
    let bad = s
        .windows(2)
        .filter(|w| w[1].t_mono_ns <= w[0].t_mono_ns || w[1].t_s < w[0].t_s)
        .count();
    line(
        "timestamps monotonic",
        verdict(bad == 0),
        format!("{bad} non-increasing"),
        "t_mono_ns increasing, t_s non-decreasing",
    )
}

fn wire_version(s: &[SensorSample]) -> Check {
    let wrong = s.iter().filter(|x| x.version != WIRE_VERSION).count();
    line(
        "wire version",
        verdict(wrong == 0),
        format!("{wrong} samples not v{WIRE_VERSION}"),
        &format!("every sample v{WIRE_VERSION}"),
    )
}

fn finite_and_plausible(s: &[SensorSample]) -> Check {
    let implausible = s.iter().filter(|x| !sample_plausible(x)).count();
    line(
        "finite and plausible values",
        verdict(implausible == 0),
        format!("{implausible} samples out of bounds"),
        &plausible_expected(),
    )
}

/// What the plausibility row expects, in words, from the bounds themselves.
fn plausible_expected() -> String {
    format!(
        "t_s finite, ≥ 0; readings finite, |θ| ≤ {} rad, |θ̇| ≤ {} rad/s, |w_E| ≤ {} m, |F| ≤ {:e} N",
        plausible::ANGLE_RAD,
        plausible::RATE_RAD_PER_S,
        plausible::DEFLECTION_M,
        plausible::FORCE_N
    )
}

fn codes_valid(s: &[SensorSample]) -> Check {
    let bad = s
        .iter()
        .filter(|x| {
            DriveState::from_code(x.drive_state).is_none()
                || CommandOutcome::from_code(x.command).is_none()
                || FaultCode::from_code(x.fault_code).is_none()
                || x.status & !status::ALL != 0
        })
        .count();
    line(
        "lifecycle states and outcomes valid",
        verdict(bad == 0),
        format!("{bad} unknown codes or bits"),
        "drive_state 1–3, command 0–3, fault_code 0–10, defined bits",
    )
}

fn status_agrees(s: &[SensorSample]) -> Check {
    let inconsistent = s.iter().filter(|x| !consistent(x)).count();
    line(
        "status bits agree with outcome",
        verdict(inconsistent == 0),
        format!("{inconsistent} samples disagree"),
        "held ⇒ HELD, safe ⇒ SAFE; applied ⇔ active; fault ⇔ code",
    )
}

/// A sample whose run time is finite and not negative and whose readings are plausible by
/// the one definition the controller uses too ([`Measurement::plausible`]).
fn sample_plausible(x: &SensorSample) -> bool {
    x.t_s.is_finite() && x.t_s >= 0.0 && Measurement::from(x).plausible()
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

// ---- the probe's checks ----

/// The driver's events of kind `k`.
fn ev(t: &Trace, k: EventKind) -> usize {
    t.evs
        .iter()
        .filter(|e| e.kind == k as u32 && e.source == Source::Plant as u32)
        .count()
}

fn active(x: &SensorSample) -> bool {
    x.drive_state == DriveState::Active as u32
}

/// Where an activation by `act` answers in a row, from the answer to sample `from` on, may
/// come: `(earliest, must_by)` by sample index. `earliest`: after `act` answers in a row none
/// of which was late for sure; `must_by`: once `act` in a row were proven on time. The
/// answers stop counting at the first sample not answered.
fn activation_window(t: &Trace, from: usize, act: usize) -> (Option<usize>, Option<usize>) {
    let (mut run_ok, mut run_on) = (0usize, 0usize);
    let (mut earliest, mut must_by) = (None, None);
    for i in from..t.s.len().saturating_sub(1) {
        if t.sent_ns[i].is_none() {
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
    (earliest, must_by)
}

/// What an activation at sample `a`, counted from the answer to sample `from`, took.
fn answers_words(a: usize, from: usize, act: usize) -> String {
    let sent = a.saturating_sub(from);
    if sent == act {
        format!("the {act}th on-time answer")
    } else {
        format!("the {act}th on-time answer in a row ({sent} sent: late ones restarted the count)")
    }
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

/// Inactive, nothing applied, while the probe sends nothing.
fn stays_inactive(t: &Trace) -> Check {
    let before: Vec<_> =
        t.s.iter()
            .zip(&t.actions)
            .take_while(|(_, a)| **a == Action::Ignored)
            .map(|(x, _)| x)
            .collect();
    let inactive = |x: &SensorSample| x.drive_state == DriveState::Inactive as u32;
    let stayed = before.iter().all(|x| inactive(x) && x.command == 0);
    line(
        PROBE_CHECKS[1],
        verdict(stayed && !before.is_empty()),
        format!(
            "{} samples, {} inactive",
            before.len(),
            before.iter().filter(|x| inactive(x)).count()
        ),
        "inactive, nothing applied, until commands come",
    )
}

/// The row of the start pose.
pub(super) const START_POSE: &str = "starts at the scenario's pose";

/// How far from the scenario's start pose a freshly started drive's arm may be, rad: the
/// controller's reference starts there, and an arm far from it starts the loop with an error
/// the law was not tuned for (or its angles are in other units).
pub const START_POSE_RAD: f64 = 0.5;

/// The inactive drive's angles against the scenario's start pose (`initial`): an emulating
/// driver starts its arm there, a real drive is brought there before the run (homing).
fn start_pose(o: &CheckOptions, before: &[SensorSample]) -> Check {
    let expected = match o.settings.initial_pose_rad() {
        Some(p) => format!(
            "within {START_POSE_RAD} rad of [{:.3}, {:.3}] rad on each joint",
            p[0], p[1]
        ),
        None => "the scenario's start pose".to_string(),
    };
    let (Some(pose), Some(first)) = (o.settings.initial_pose_rad(), before.first()) else {
        let m = "no start pose to compare (the scenario's is out of the arm's reach)";
        return line(START_POSE, Verdict::Inconclusive, m.into(), &expected);
    };
    let th = first.theta_rad;
    let off = (th[0] - pose[0]).abs().max((th[1] - pose[1]).abs());
    let mut m = format!("[{:.3}, {:.3}] rad, {off:.3} rad from it", th[0], th[1]);
    let ok = off <= START_POSE_RAD;
    if !ok {
        let ratio = th[0] / pose[0];
        let degrees = (ratio - 180.0 / std::f64::consts::PI).abs() < 0.5;
        m.push_str(if degrees {
            ": the angles look like degrees (the wire's are radians)"
        } else {
            ": home the arm to the scenario's pose, or give the scenario the arm's"
        });
    }
    line(START_POSE, verdict(ok), m, &expected)
}

/// Active after exactly `activation_ticks` on-time commands in a row, evented; inconclusive
/// when the checker was never on time that many times in a row.
fn activates(o: &CheckOptions, t: &Trace) -> Check {
    let act = o.settings.hil.activation_ticks as usize;
    let first_answer = t.actions.iter().position(|a| *a == Action::Answered);
    let activated_at = t.s.iter().position(active);
    let from = first_answer.unwrap_or(usize::MAX);
    let (earliest, must_by) = activation_window(t, from, act);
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
            format!("at sample {a}: {}", answers_words(a, from, act)),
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
    line(
        PROBE_CHECKS[2],
        v,
        m,
        &format!("on the {act}th on-time command in a row, evented"),
    )
}

/// A withheld command: never applied, held `hold` cycles (one fewer when the last answer
/// before the gap was itself late), then the safe action, flagged and evented.
fn held_then_safe(t: &Trace, hold: usize) -> Check {
    let first_w = t.actions.iter().position(|a| *a == Action::Withheld);
    let withheld: Vec<&SensorSample> = (1..t.s.len())
        .filter(|&i| t.actions[i - 1] == Action::Withheld)
        .map(|i| &t.s[i])
        .collect();
    let is_safe = |x: &SensorSample| x.command == CommandOutcome::SafeAction as u32;
    let applied = withheld
        .iter()
        .filter(|x| x.command == CommandOutcome::Applied as u32)
        .count();
    let first_safe = withheld.iter().position(|x| is_safe(x));
    // the checker's own late answers just before the gap are misses too: each brings the
    // safe action one sample sooner (a loaded machine, a checker without real-time priority)
    let late_before = first_w.map_or(0, |w| {
        (0..w)
            .rev()
            .take_while(|&j| t.timing(j) != Some(Timing::OnTime))
            .count()
    });
    let earliest_safe = hold.saturating_sub(late_before);
    let expected = format!(
        "never applied; held {hold}, safe from the {}th, flagged, evented",
        hold + 1
    );
    // a drive not active when the gap began (the checker's answers never activated it in
    // time) says nothing of its deadline policy
    if first_w.is_some_and(|w| t.s[w].drive_state != DriveState::Active as u32) {
        let m = "not judged: the drive was not active when the probe withheld its commands \
                 (the checker's answers were late)";
        return line(PROBE_CHECKS[3], Verdict::Inconclusive, m.into(), &expected);
    }
    let flagged = withheld
        .iter()
        .filter(|x| is_safe(x))
        .all(|x| x.status & status::SAFE_ACTION != 0);
    line(
        PROBE_CHECKS[3],
        verdict(
            applied == 0
                && first_safe.is_some_and(|k| (earliest_safe..=hold).contains(&k))
                && flagged
                && ev(t, EventKind::SafeAction) >= 1,
        ),
        format!(
            "{} withheld: {applied} applied, safe from the {}",
            withheld.len(),
            first_safe.map_or("— (never)".into(), |k| format!("{}th", k + 1))
        ) + &match late_before {
            0 => String::new(),
            n => format!(" (after {n} late answers of the checker's)"),
        },
        &expected,
    )
}

/// After the gap, the first answer: applied on the next sample when it was on time (a late
/// one may take longer, within 10 samples), Recovered evented.
fn recovers(t: &Trace) -> Check {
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
            let k = t.s[i + 1..]
                .iter()
                .take(10)
                .position(|x| x.command == CommandOutcome::Applied as u32);
            match k {
                Some(k) if !on || k == 0 => (
                    verdict(ev(t, EventKind::Recovered) >= 1),
                    match k {
                        0 => "applied on the next sample".to_string(),
                        k => format!("applied {} samples later", k + 1),
                    },
                ),
                Some(k) => (
                    Verdict::Fail,
                    format!("an on-time command applied only {} samples later", k + 1),
                ),
                None => (Verdict::Fail, "not applied within 10 samples".into()),
            }
        }
    };
    line(
        PROBE_CHECKS[4],
        v,
        m,
        "an on-time command applied at once, Recovered evented",
    )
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

/// NaN, +∞, −∞, each judged on its first on-time try: never applied, the refusal flagged on
/// the next sample, still active. A probe never on time makes the check inconclusive (unless
/// another failed).
fn non_finite_refused(t: &Trace, script: &Script) -> Check {
    let mut parts = Vec::new();
    let mut v = Verdict::Pass;
    for (p, name) in [
        (Probe::Nan, "NaN"),
        (Probe::PosInf, "+∞"),
        (Probe::NegInf, "−∞"),
    ] {
        let (n, on) = judged(t, script, p);
        let Some(j) = on else {
            if v == Verdict::Pass {
                v = Verdict::Inconclusive;
            }
            parts.push(format!("{name}: late ×{n}"));
            continue;
        };
        let x = &t.s[j + 1];
        let ok = active(x)
            && x.command != CommandOutcome::Applied as u32
            && x.status & status::COMMAND_REFUSED != 0;
        if !ok {
            v = Verdict::Fail;
        }
        let words = if ok {
            "refused".to_string()
        } else {
            outcome_words(x)
        };
        parts.push(format!("{name}: {words}"));
    }
    line(
        PROBE_CHECKS[6],
        v,
        parts.join(", "),
        "each on time: not applied, COMMAND_REFUSED, still active",
    )
}

/// 1e6 N·m on time: applied and flagged saturated, or refused and flagged; active and
/// plausible for the next 25 samples (no run-away).
fn huge_torque(t: &Trace, script: &Script) -> Check {
    let s = &t.s;
    let (n, on) = judged(t, script, Probe::Huge);
    let (v, m) = match on {
        None => (Verdict::Inconclusive, format!("sent ×{n}, never on time")),
        Some(j) => {
            let x = &s[j + 1];
            let applied = x.command == CommandOutcome::Applied as u32;
            let saturated = applied && x.status & status::TORQUE_SATURATED != 0;
            let refused = !applied && x.status & status::COMMAND_REFUSED != 0;
            let after_ok = s[j + 1..(j + 26).min(s.len())]
                .iter()
                .all(|y| active(y) && sample_plausible(y));
            let words = if saturated {
                "applied, saturated".to_string()
            } else if refused {
                "refused, flagged".to_string()
            } else {
                outcome_words(x)
            };
            let after = if after_ok {
                ""
            } else {
                "; then left active or ran away"
            };
            (
                verdict(active(x) && (saturated || refused) && after_ok),
                format!("on time: {words}{after}"),
            )
        }
    };
    line(
        PROBE_CHECKS[7],
        v,
        m,
        "on time: applied + TORQUE_SATURATED, or refused + COMMAND_REFUSED; stays active",
    )
}
