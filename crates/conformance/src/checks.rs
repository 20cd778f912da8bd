//! The checks: one function per line of the table, each judging a trace the run recorded.
//! `evaluate` puts them in the table's order; the probe's checks run only as far as the
//! drive's state at the probe's start lets them say something of the driver.

use super::{
    start_of, Action, Check, CheckOptions, Probe, Report, Script, Start, Timing, Trace, Verdict,
};
use flexhil_signals::{plausible, status, CommandOutcome, DriveState, FaultCode, Measurement};
use flexhil_wire::{EventKind, SensorSample, Source, WIRE_VERSION};

#[cfg(test)]
mod tests;

pub(super) const PROBE_CHECKS: [&str; 11] = [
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
    if !o.probe {
        for name in PROBE_CHECKS {
            r.add(name, Verdict::Skip, "—".into(), "needs --probe");
        }
        return r;
    }
    r.checks.push(publishes_through(t));
    let before = &t.s[..script.inactive.min(t.s.len())];
    match start_of(before) {
        Start::Fresh => {
            r.checks.push(stays_inactive(t));
            r.checks.push(activates(o, t));
            after_start(o, t, script, &mut r);
        }
        Start::LeftActive => left_active(o, t, script, &mut r),
        Start::Driven => driven(&mut r),
        Start::InFault(code) => in_fault(o, code, &mut r),
    }
    r
}

/// The probe's checks after the start-up's: the deadline, the bad commands, the faults.
fn after_start(o: &CheckOptions, t: &Trace, script: &Script, r: &mut Report) {
    let hold = o.settings.hil.deadline.hold_ticks as usize;
    r.checks.push(held_then_safe(t, hold));
    r.checks.push(recovers(t));
    r.checks.push(non_finite_refused(t, script));
    r.checks.push(huge_torque(t, script));
    r.checks.extend(fault_probes(o, t, script));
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
    // a late last answer before the gap is one more miss: the safe action one sample sooner
    let last_late = first_w.is_some_and(|w| w > 0 && t.timing(w - 1) != Some(Timing::OnTime));
    let earliest_safe = if last_late {
        hold.saturating_sub(1)
    } else {
        hold
    };
    let flagged = withheld
        .iter()
        .filter(|x| is_safe(x))
        .all(|x| x.status & status::SAFE_ACTION != 0);
    line(
        PROBE_CHECKS[3],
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
        PROBE_CHECKS[5],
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
        PROBE_CHECKS[6],
        v,
        m,
        "on time: applied + TORQUE_SATURATED, or refused + COMMAND_REFUSED; stays active",
    )
}

/// The sample index at which the `n`th request of kind `k` was sent.
fn request_at(t: &Trace, k: EventKind, n: usize) -> Option<usize> {
    t.requests
        .iter()
        .filter(|(q, _)| *q == k)
        .nth(n)
        .map(|(_, i)| *i)
}

/// The fault probes' four checks: skipped without requests (or without `--test-faults`),
/// inconclusive when the probe did not reach them.
fn fault_probes(o: &CheckOptions, t: &Trace, script: &Script) -> Vec<Check> {
    let names = &PROBE_CHECKS[7..];
    let (Some(idle), Some(inject)) = (
        request_at(t, EventKind::ResetRequest, 0),
        request_at(t, EventKind::InjectFault, 0),
    ) else {
        let (v, m) = if script.fault_at.is_some() {
            (
                Verdict::Skip,
                "no requests: every flexhil/events publisher slot is taken",
            )
        } else {
            (Verdict::Inconclusive, "not reached")
        };
        return names
            .iter()
            .map(|n| line(n, v, m.into(), "the fault probes"))
            .collect();
    };
    let mut out = vec![reset_while_active(&t.s, idle, inject)];
    let (fault, k) = injected_fault(t, inject);
    out.push(fault);
    let Some(k) = k else {
        out.extend(names[2..].iter().map(|n| {
            line(
                n,
                Verdict::Skip,
                "—".into(),
                "needs a driver started with --test-faults",
            )
        }));
        return out;
    };
    let reset = request_at(t, EventKind::ResetRequest, 1).unwrap_or(t.s.len());
    out.push(stays_in_fault(&t.s, inject + 1 + k, reset));
    let act = o.settings.hil.activation_ticks as usize;
    out.push(reset_then_activation(t, reset.min(t.s.len()), act));
    out
}

/// A reset request while active (sent at sample `idle`) changes nothing up to `inject`.
fn reset_while_active(s: &[SensorSample], idle: usize, inject: usize) -> Check {
    let ok = s[idle..inject.min(s.len())].iter().all(active);
    line(
        PROBE_CHECKS[7],
        verdict(ok),
        if ok {
            "still active".to_string()
        } else {
            "left the active state".to_string()
        },
        "a reset request while active changes nothing",
    )
}

/// The fault injected at sample `inject`: fault state, the code, command 0, by `inject + 3`
/// (the request is read at the next cycle or the one under way); with the cycles it took.
/// `None` when the drive never faulted (a driver without `--test-faults`: skip) or faulted
/// too late (FAIL).
fn injected_fault(t: &Trace, inject: usize) -> (Check, Option<usize>) {
    let s = &t.s;
    let window = &s[inject + 1..(inject + 4).min(s.len())];
    let is_fault = |x: &SensorSample| x.drive_state == DriveState::Fault as u32;
    let expected = "fault, encoder code (5), command 0, DriveFault evented";
    let Some(k) = window.iter().position(is_fault) else {
        let (v, m) = if s[inject..].iter().any(is_fault) {
            (Verdict::Fail, "fault, but later than the next cycle")
        } else {
            (
                Verdict::Skip,
                "no fault on request: start the driver with --test-faults",
            )
        };
        let expected = "fault state, the code, command 0, on the next cycle";
        return (line(PROBE_CHECKS[8], v, m.into(), expected), None);
    };
    let f = &window[k];
    let ok = f.command == 0
        && f.fault_code == FaultCode::Encoder as u32
        && ev(t, EventKind::DriveFault) >= 1;
    let m = format!(
        "fault code {}, command {} after {} cycles",
        f.fault_code,
        f.command,
        k + 1
    );
    (line(PROBE_CHECKS[8], verdict(ok), m, expected), Some(k))
}

/// In fault, torque off, the code kept from sample `from` until the reset request at
/// `reset`, for more than 100 samples.
fn stays_in_fault(s: &[SensorSample], from: usize, reset: usize) -> Check {
    let stayed = &s[from..reset.min(s.len())];
    let ok = stayed
        .iter()
        .all(|x| x.drive_state == DriveState::Fault as u32 && x.command == 0 && x.fault_code != 0);
    line(
        PROBE_CHECKS[9],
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
    )
}

/// After the reset request at sample `reset`: inactive within 3 cycles, FaultReset evented,
/// then active after `act` on-time answers in a row (the reset cycle's command the 1st).
fn reset_then_activation(t: &Trace, reset: usize, act: usize) -> Check {
    let s = &t.s;
    let cleared = s[reset..]
        .iter()
        .take(4)
        .position(|x| x.drive_state == DriveState::Inactive as u32)
        .map(|c| reset + c);
    let reactivated = cleared.and_then(|c| s[c..].iter().position(active).map(|n| c + n));
    let (v, m) = match (cleared, reactivated) {
        (None, _) => (
            Verdict::Fail,
            "not inactive within 3 cycles of the reset".to_string(),
        ),
        (Some(_), None) => (Verdict::Fail, "inactive, never active again".to_string()),
        (Some(c), Some(a)) => reactivation(t, c, a, act),
    };
    line(
        PROBE_CHECKS[10],
        v,
        m,
        &format!(
            "inactive (code 0) on the reset's cycle, FaultReset evented; active on the {act}th \
             on-time command in a row, the reset cycle's the 1st"
        ),
    )
}

/// A drive inactive again at sample `c` and active at `a`: was that the `act`th on-time
/// answer in a row? The reset's cycle takes its command (the answer to the sample before
/// it) as the first of the new activation's.
fn reactivation(t: &Trace, c: usize, a: usize, act: usize) -> (Verdict, String) {
    let from = c - 1;
    let (earliest, must_by) = activation_window(t, from, act);
    let early = earliest.is_some_and(|e| a < e) || a < from + act;
    let late = must_by.is_some_and(|b| a > b);
    let evented = ev(t, EventKind::FaultReset) >= 1;
    let took = if early {
        format!("before {act} on-time answers")
    } else if late {
        format!(
            "although {act} on-time answers had come by {}",
            must_by.unwrap_or(a)
        )
    } else {
        answers_words(a, from, act)
    };
    (
        verdict(!early && !late && evented),
        format!(
            "inactive on the reset's cycle, active {} later: {took}{}",
            a - c,
            if evented { "" } else { "; no FaultReset event" }
        ),
    )
}
