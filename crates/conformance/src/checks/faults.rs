//! The fault probes' four rows. Nothing is assumed of a drive: the injection is judged by
//! what the drive declared (its capability word), what its samples say and what its events
//! say — a `DriveFault` the samples contradict fails, a refusal with its reason is heard, and
//! a silence from a drive that declared nothing is inconclusive, never a pass.

use super::{activation_window, active, answers_words, ev, line, outcome_words, verdict};
use super::{capabilities, PROBE_CHECKS};
use crate::{Check, CheckOptions, Script, Trace, Verdict};
use flexhil_core::signals::{DriveState, FaultCode};
use flexhil_wire::{capability, refusal, EventKind, EventSample, SensorSample, Source};

/// The sample index at which the `n`th request of kind `k` was sent.
fn request_at(t: &Trace, k: EventKind, n: usize) -> Option<usize> {
    t.requests
        .iter()
        .filter(|(q, _)| *q == k)
        .nth(n)
        .map(|(_, i)| *i)
}

/// The driver's events of kind `k` stamped at or after `from_ns`.
fn driver_events(t: &Trace, k: EventKind, from_ns: u64) -> impl Iterator<Item = &EventSample> {
    t.evs.iter().filter(move |e| {
        e.source == Source::Plant as u32 && e.kind == k as u32 && e.t_mono_ns >= from_ns
    })
}

/// The reason of the driver's refusal of a request of kind `k` since `from_ns`, if any.
fn refusal_of(t: &Trace, k: EventKind, from_ns: u64) -> Option<u32> {
    driver_events(t, EventKind::RequestRefused, from_ns)
        .find(|e| e.code == k as u32)
        .map(|e| e.value as u32)
}

/// The fault probes' four checks: inconclusive when the probe did not reach them or could
/// not send its requests.
pub(super) fn fault_probes(o: &CheckOptions, t: &Trace, script: &Script) -> Vec<Check> {
    let names = &PROBE_CHECKS[8..];
    let (Some(idle), Some(inject)) = (
        request_at(t, EventKind::ResetRequest, 0),
        request_at(t, EventKind::InjectFault, 0),
    ) else {
        let m = if script.fault_at.is_some() {
            "no requests: every flexhil/events publisher slot is taken"
        } else {
            "not reached"
        };
        return names
            .iter()
            .map(|n| line(n, Verdict::Inconclusive, m.into(), "the fault probes"))
            .collect();
    };
    let mut out = vec![reset_while_active(t, idle, inject)];
    let (fault, k) = injected_fault(t, inject);
    out.push(fault);
    let Some(k) = k else {
        let (v, why) = match out[1].verdict {
            Verdict::Skip => (Verdict::Skip, "the drive refused the injection"),
            _ => (
                Verdict::Inconclusive,
                "not judged: the injection did not fault the drive",
            ),
        };
        out.extend(
            names[2..]
                .iter()
                .map(|n| line(n, v, why.into(), "the fault probes")),
        );
        return out;
    };
    let reset = request_at(t, EventKind::ResetRequest, 1).unwrap_or(t.s.len());
    let period_s = o.settings.timing.control_period_s;
    let watch_s = (script.reset - script.inject) as f64 * period_s;
    out.push(stays_in_fault(&t.s, inject + 1 + k, reset, watch_s));
    let act = o.settings.hil.activation_ticks as usize;
    out.push(reset_then_activation(t, reset.min(t.s.len()), act));
    out
}

/// A reset request while active (sent at sample `idle`) changes nothing up to `inject`, and
/// is answered (`RequestRefused`: not in fault).
pub(super) fn reset_while_active(t: &Trace, idle: usize, inject: usize) -> Check {
    let s = &t.s;
    let stayed = s[idle..inject.min(s.len())].iter().all(active);
    let from_ns = s.get(idle).map_or(0, |x| x.t_mono_ns);
    let answered = refusal_of(t, EventKind::ResetRequest, from_ns);
    let (v, m) = match (stayed, answered) {
        (false, _) => (Verdict::Fail, "left the active state".to_string()),
        (true, Some(r)) if r == refusal::NOT_IN_FAULT => {
            (Verdict::Pass, "still active; refused: not in fault".into())
        }
        (true, Some(r)) => (
            Verdict::Fail,
            format!(
                "still active; refused for another reason: {}",
                refusal::words(r)
            ),
        ),
        (true, None) => (
            Verdict::Fail,
            "still active, but no answer (RequestRefused) to the request".into(),
        ),
    };
    line(
        PROBE_CHECKS[8],
        v,
        m,
        "no change, answered RequestRefused (not in fault)",
    )
}

/// The fault injected at sample `inject`: fault state, the code, command 0, by `inject + 3`
/// (the request is read at the next cycle or the one under way), `DriveFault` evented; with
/// the cycles it took. Without a fault: refused with a reason (skip, unless the drive
/// declared injection), declared and not done (FAIL), evented but not in the samples (FAIL),
/// or silent from a drive that declared nothing (inconclusive).
pub(super) fn injected_fault(t: &Trace, inject: usize) -> (Check, Option<usize>) {
    let s = &t.s;
    let expected = "fault, encoder code (5), command 0, DriveFault evented, on the next cycle";
    let from_ns = s.get(inject).map_or(0, |x| x.t_mono_ns);
    let evented = driver_events(t, EventKind::DriveFault, from_ns).count();
    // the cycle that reads the request: the first stamped after it was sent (a checker
    // that was late sending it is not the drive's lateness), or the one after it
    let sent_ns = t.recv_ns.get(inject).copied().unwrap_or(0);
    let reads = (inject + 1..s.len())
        .find(|&j| s[j].t_mono_ns > sent_ns)
        .unwrap_or(inject + 1);
    let window = &s[(inject + 1).min(s.len())..(reads + 3).min(s.len())];
    let is_fault = |x: &SensorSample| x.drive_state == DriveState::Fault as u32;
    if let Some(k) = window.iter().position(is_fault) {
        let f = &window[k];
        let ok = f.command == 0 && f.fault_code == FaultCode::Encoder as u32 && evented >= 1;
        let mut m = format!(
            "fault code {}, command {} after {} cycles",
            f.fault_code,
            f.command,
            k + 1
        );
        if f.fault_code == 0 {
            m = format!("a fault state with fault code 0, command {}", f.command);
        } else if evented == 0 {
            m.push_str("; no DriveFault event");
        }
        return (line(PROBE_CHECKS[9], verdict(ok), m, expected), Some(k));
    }
    let (v, m) = no_fault_on_request(t, inject, from_ns, evented);
    (line(PROBE_CHECKS[9], v, m, expected), None)
}

/// Why no fault came in the window after the request at sample `inject`: late, evented but
/// not in the samples, refused (a skip unless the drive declared injection), or silent.
fn no_fault_on_request(
    t: &Trace,
    inject: usize,
    from_ns: u64,
    evented: usize,
) -> (Verdict, String) {
    let s = &t.s;
    let is_fault = |x: &SensorSample| x.drive_state == DriveState::Fault as u32;
    let declared = capabilities(t);
    let injects = declared.is_some_and(|c| c & capability::FAULT_INJECTION != 0);
    if s[inject.min(s.len())..].iter().any(is_fault) {
        (
            Verdict::Fail,
            "fault, but later than the next cycle".to_string(),
        )
    } else if evented > 0 {
        let now = s
            .get(inject + 3)
            .or(s.last())
            .map_or("—".into(), outcome_words);
        let code0 = s.get(inject + 3).is_some_and(|x| x.fault_code == 0);
        (
            Verdict::Fail,
            format!(
                "DriveFault evented, but the samples say {now}{}",
                if code0 { ", fault code 0" } else { "" }
            ),
        )
    } else if let Some(r) = refusal_of(t, EventKind::InjectFault, from_ns) {
        let v = if injects {
            Verdict::Fail
        } else {
            Verdict::Skip
        };
        let declared = if injects {
            "declares fault injection, but "
        } else {
            ""
        };
        (v, format!("{declared}refused: {}", refusal::words(r)))
    } else if injects {
        (
            Verdict::Fail,
            "declares fault injection; no fault on request".into(),
        )
    } else if declared.is_some() {
        (
            Verdict::Fail,
            "no fault and no answer (RequestRefused) to the request".into(),
        )
    } else {
        (
            Verdict::Inconclusive,
            "no fault on request, no answer, nothing declared: start the driver with \
             --test-faults"
                .into(),
        )
    }
}

/// In fault, torque off, the code kept from sample `from` until the reset request at
/// `reset`, watched for at least `watch_s` (by the drive's stamps).
pub(super) fn stays_in_fault(s: &[SensorSample], from: usize, reset: usize, watch_s: f64) -> Check {
    let stayed = &s[from.min(s.len())..reset.min(s.len())];
    let left = stayed.iter().position(|x| {
        x.drive_state != DriveState::Fault as u32 || x.command != 0 || x.fault_code == 0
    });
    let span = |n: usize| match (stayed.first(), stayed.get(n)) {
        (Some(a), Some(b)) => b.t_mono_ns.saturating_sub(a.t_mono_ns) as f64 * 1e-9,
        _ => 0.0,
    };
    let watched_s = span(stayed.len().saturating_sub(1));
    // the stamps span one period less than the samples
    let long_enough = watched_s >= 0.95 * watch_s;
    let (v, m) = match left {
        Some(n) => (
            Verdict::Fail,
            format!(
                "left it by itself after {:.2} s ({}): {}",
                span(n),
                n,
                outcome_words(&stayed[n])
            ),
        ),
        None if !long_enough => (
            Verdict::Inconclusive,
            format!("watched only {watched_s:.2} s"),
        ),
        None => (
            Verdict::Pass,
            format!(
                "{} samples ({watched_s:.2} s) in fault, torque off",
                stayed.len()
            ),
        ),
    };
    line(
        PROBE_CHECKS[10],
        v,
        m,
        &format!("fault, command 0, the code, until the reset request ({watch_s:.1} s)"),
    )
}

/// After the reset request at sample `reset`: inactive within 3 cycles, FaultReset evented,
/// then active after `act` on-time answers in a row (the reset cycle's command the 1st).
pub(super) fn reset_then_activation(t: &Trace, reset: usize, act: usize) -> Check {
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
        PROBE_CHECKS[11],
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
