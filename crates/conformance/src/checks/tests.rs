//! The judging functions on hand-made traces: each check's PASS, FAIL and (where it has one)
//! inconclusive or skip, as documented on it.

use super::*;
use flexhil_driver::cli::DriverSettings;
use flexhil_rt::Outcome as _;
use flexhil_wire::EventSample;

const P_NS: u64 = 1_000_000;

fn sample(seq: u64, state: DriveState, c: CommandOutcome, st: u32) -> SensorSample {
    SensorSample {
        version: WIRE_VERSION,
        seq,
        tick: seq,
        t_mono_ns: P_NS * (seq + 1),
        drive_state: state as u32,
        command: c as u32,
        status: st,
        ..SensorSample::default()
    }
}

fn active_applied(n: u64) -> Vec<SensorSample> {
    (0..n)
        .map(|k| sample(k, DriveState::Active, CommandOutcome::Applied, 0))
        .collect()
}

/// Each sample received 10 µs after its stamp; nothing answered, no events.
fn trace(s: &[SensorSample]) -> Trace {
    Trace {
        s: s.to_vec(),
        recv_ns: s.iter().map(|x| x.t_mono_ns + 10_000).collect(),
        actions: vec![Action::Ignored; s.len()],
        sent_ns: vec![None; s.len()],
        evs: Vec::new(),
        requests: Vec::new(),
        silent_after: None,
        checker_rt: true,
        second_commander: true,
    }
}

/// Answer sample `i` as `a`: on time (before the next stamp) or late for sure (after the
/// checker received the next sample).
fn answer(t: &mut Trace, i: usize, a: Action, on_time: bool) {
    t.actions[i] = a;
    let stamp = t.s[i].t_mono_ns;
    t.sent_ns[i] = Some(if on_time {
        stamp + P_NS / 10
    } else {
        stamp + P_NS + 50_000
    });
}

fn event(t: &mut Trace, k: EventKind) {
    t.evs.push(EventSample {
        source: Source::Plant as u32,
        kind: k as u32,
        ..EventSample::default()
    });
}

fn options(probe: bool) -> CheckOptions {
    CheckOptions {
        domain: "x".into(),
        settings: DriverSettings::default(),
        seconds: 1.0,
        probe,
        max_p99_periods: 3.0,
        no_rt: true,
        delay_probes_ns: 0,
        scenario: None,
    }
}

#[test]
fn passive_checks_catch_a_gap_and_a_bad_flag() {
    let o = options(false);
    let mut s = active_applied(300);
    let script = Script::new(20, 3);
    let r = evaluate(&o, &trace(&s), &script);
    assert!(r.passed());
    assert_eq!(
        r.checks
            .iter()
            .filter(|c| c.expected == "needs --probe")
            .count(),
        PROBE_CHECKS.len() + 2,
        "every probe row, the start pose's and the second commander's"
    );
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

#[test]
fn tick_rate_and_regularity_judge_the_stamps() {
    let mut s = active_applied(200);
    assert_eq!(tick_rate(&s, 1.0).verdict, Verdict::Pass);
    assert_eq!(tick_rate(&s, 2.0).verdict, Verdict::Fail);
    assert_eq!(tick_regularity(&s, 1.0, 3.0).verdict, Verdict::Pass);
    // 5 stalls of 5 periods in 200 samples: the p99 is 5 ms
    for k in (20..200).step_by(40) {
        for x in &mut s[k..] {
            x.t_mono_ns += 4 * P_NS;
        }
    }
    let c = tick_regularity(&s, 1.0, 3.0);
    assert_eq!(c.verdict, Verdict::Fail, "{c:?}");
    assert_eq!(c.measured, "5.000 ms");
    assert_eq!(tick_rate(&s, 1.0).verdict, Verdict::Pass);
}

#[test]
fn monotonic_version_and_value_checks() {
    let s = active_applied(10);
    for c in [
        seq_continuity(&s),
        tick_monotonic(&s),
        timestamps_monotonic(&s),
        wire_version(&s),
        finite_and_plausible(&s),
        codes_valid(&s),
        status_agrees(&s),
    ] {
        assert_eq!(c.verdict, Verdict::Pass, "{c:?}");
    }
    let mut bad = s.clone();
    bad[4].tick = 3;
    assert_eq!(tick_monotonic(&bad).verdict, Verdict::Fail);
    let mut bad = s.clone();
    bad[4].t_mono_ns = bad[3].t_mono_ns;
    assert_eq!(timestamps_monotonic(&bad).verdict, Verdict::Fail);
    let mut bad = s.clone();
    bad[2].version = WIRE_VERSION + 1;
    assert_eq!(
        wire_version(&bad).measured,
        format!("1 samples not v{WIRE_VERSION}")
    );
    let mut bad = s.clone();
    bad[5].theta_rad[1] = f64::NAN;
    bad[6].tip_force_axial_n = 2e6;
    bad[7].t_s = -1e-3;
    let c = finite_and_plausible(&bad);
    assert_eq!(
        (c.verdict, c.measured.as_str()),
        (Verdict::Fail, "3 samples out of bounds")
    );
    // on the bounds of `signals::plausible`, the controller's own: plausible here too
    let mut edge = s.clone();
    edge[1].theta_rad[0] = -flexhil_core::signals::plausible::ANGLE_RAD;
    edge[2].dtheta_rad_per_s[1] = flexhil_core::signals::plausible::RATE_RAD_PER_S;
    edge[3].tip_deflection_m = flexhil_core::signals::plausible::DEFLECTION_M;
    edge[4].tip_force_transverse_n = -flexhil_core::signals::plausible::FORCE_N;
    assert_eq!(finite_and_plausible(&edge).verdict, Verdict::Pass);
    assert!(edge.iter().all(|x| Measurement::from(x).plausible()));
    assert_eq!(
        finite_and_plausible(&edge).expected,
        "t_s finite, ≥ 0; readings finite, |θ| ≤ 1000 rad, |θ̇| ≤ 1000 rad/s, |w_E| ≤ 10 m, |F| ≤ 1e6 N"
    );
    let mut bad = s.clone();
    bad[7].drive_state = 9;
    assert_eq!(codes_valid(&bad).verdict, Verdict::Fail);
    let mut bad = s;
    bad[8] = sample(8, DriveState::Active, CommandOutcome::SafeAction, 0);
    assert_eq!(status_agrees(&bad).verdict, Verdict::Fail);
}

#[test]
fn publishes_through_fails_a_driver_gone_silent() {
    let mut t = trace(&active_applied(11));
    let c = publishes_through(&t);
    assert_eq!(
        (c.verdict, c.measured.as_str()),
        (Verdict::Pass, "11 samples over 0.01 s")
    );
    t.silent_after = Some(11);
    assert_eq!(publishes_through(&t).verdict, Verdict::Fail);
}

/// `n` samples: `quiet` unanswered and inactive, then answered on time, active from
/// `active_from` on (applied), Activated evented.
fn start_up(n: usize, quiet: usize, active_from: usize) -> Trace {
    let s: Vec<_> = (0..n as u64)
        .map(|k| {
            if (k as usize) < active_from {
                sample(k, DriveState::Inactive, CommandOutcome::NotApplied, 0)
            } else {
                sample(k, DriveState::Active, CommandOutcome::Applied, 0)
            }
        })
        .collect();
    let mut t = trace(&s);
    for i in quiet..n {
        answer(&mut t, i, Action::Answered, true);
    }
    event(&mut t, EventKind::Activated);
    t
}

#[test]
fn stays_inactive_until_commands_come() {
    let t = start_up(100, 10, 40);
    assert_eq!(stays_inactive(&t).verdict, Verdict::Pass);
    assert_eq!(stays_inactive(&t).measured, "10 samples, 10 inactive");
    let t = start_up(100, 10, 5);
    assert_eq!(stays_inactive(&t).verdict, Verdict::Fail);
}

#[test]
fn activates_on_the_act_th_on_time_command_only() {
    let o = options(true);
    let act = o.settings.hil.activation_ticks as usize;
    let (quiet, n) = (10, act + 60);
    // answers to samples 10.. on time: the act-th is taken by sample 10 + act
    let t = start_up(n, quiet, quiet + act);
    let c = activates(&o, &t);
    assert_eq!(c.verdict, Verdict::Pass, "{c:?}");
    assert_eq!(
        activates(&o, &start_up(n, quiet, quiet + act - 1)).verdict,
        Verdict::Fail
    );
    assert_eq!(
        activates(&o, &start_up(n, quiet, quiet + act + 1)).verdict,
        Verdict::Fail
    );
    let mut no_event = start_up(n, quiet, quiet + act);
    no_event.evs.clear();
    assert_eq!(activates(&o, &no_event).verdict, Verdict::Fail);
    // every answer late and the drive never active: nothing said of the driver
    let mut late = start_up(n, quiet, n);
    for i in quiet..n {
        answer(&mut late, i, Action::Answered, false);
    }
    assert_eq!(activates(&o, &late).verdict, Verdict::Inconclusive);
}

/// Active, answered on time, the answers to samples 10..20 withheld; after the gap
/// the samples say `outcome[k]` for the k-th withheld one, then applied.
fn gap(outcome: &[(CommandOutcome, u32)]) -> Trace {
    let mut s = active_applied(60);
    for (k, (c, st)) in outcome.iter().enumerate() {
        s[11 + k] = sample(11 + k as u64, DriveState::Active, *c, *st);
    }
    let mut t = trace(&s);
    for i in 0..59 {
        let withheld = (10..20).contains(&i);
        if withheld {
            t.actions[i] = Action::Withheld;
        } else {
            answer(&mut t, i, Action::Answered, true);
        }
    }
    event(&mut t, EventKind::SafeAction);
    event(&mut t, EventKind::Recovered);
    t
}

fn held_3_then_safe() -> Vec<(CommandOutcome, u32)> {
    let held = (CommandOutcome::Held, status::COMMAND_HELD);
    let safe = (CommandOutcome::SafeAction, status::SAFE_ACTION);
    [vec![held; 3], vec![safe; 7]].concat()
}

#[test]
fn withheld_command_is_held_then_the_safe_action() {
    let c = held_then_safe(&gap(&held_3_then_safe()), 3);
    assert_eq!(c.verdict, Verdict::Pass, "{c:?}");
    // safe one cycle early, or unflagged, or a withheld cycle applied: FAIL
    let mut early = held_3_then_safe();
    early[2] = early[3];
    assert_eq!(held_then_safe(&gap(&early), 3).verdict, Verdict::Fail);
    let mut unflagged = held_3_then_safe();
    unflagged[5].1 = 0;
    assert_eq!(held_then_safe(&gap(&unflagged), 3).verdict, Verdict::Fail);
    let mut applied = held_3_then_safe();
    applied[0] = (CommandOutcome::Applied, 0);
    assert_eq!(held_then_safe(&gap(&applied), 3).verdict, Verdict::Fail);
    // the checker's two answers before the gap late: the drive is at its third miss when
    // the gap begins, safe from the 2nd withheld; that is its policy, not a failure
    let mut sooner = held_3_then_safe();
    sooner.remove(0);
    sooner.remove(0);
    sooner.push(sooner[sooner.len() - 1]);
    sooner.push(sooner[sooner.len() - 1]);
    let mut late = gap(&sooner);
    for i in [8, 9] {
        answer(&mut late, i, Action::Answered, false);
    }
    let c = held_then_safe(&late, 3);
    assert_eq!(c.verdict, Verdict::Pass, "{c:?}");
    assert!(c.measured.contains("after 2 late answers"), "{c:?}");
    // the same drive with the answers before the gap on time: two samples early, FAIL
    assert_eq!(held_then_safe(&gap(&sooner), 3).verdict, Verdict::Fail);
    // a drive not active when the gap began (never activated in time): not judged
    let mut idle = gap(&held_3_then_safe());
    for x in &mut idle.s[..30] {
        x.drive_state = DriveState::Inactive as u32;
        x.command = CommandOutcome::NotApplied as u32;
    }
    assert_eq!(held_then_safe(&idle, 3).verdict, Verdict::Inconclusive);
}

#[test]
fn recovers_at_once_on_an_on_time_command() {
    let c = recovers(&gap(&held_3_then_safe()));
    assert_eq!(
        (c.verdict, c.measured.as_str()),
        (Verdict::Pass, "applied on the next sample")
    );
    // the first answer after the gap on time, applied one sample late: FAIL
    let mut slow = held_3_then_safe();
    slow.push((CommandOutcome::SafeAction, status::SAFE_ACTION));
    let c = recovers(&gap(&slow));
    assert_eq!(c.verdict, Verdict::Fail, "{c:?}");
    let mut no_event = gap(&held_3_then_safe());
    no_event
        .evs
        .retain(|e| e.kind != EventKind::Recovered as u32);
    assert_eq!(recovers(&no_event).verdict, Verdict::Fail);
}

/// Active and applied, every answer on time; the probes `tries` (probe, sample it answered)
/// were sent, on time unless `late`; the sample after each says `after`.
fn probed(tries: &[(Probe, usize)], after: (CommandOutcome, u32), late: bool) -> (Trace, Script) {
    let mut s = active_applied(100);
    for &(_, j) in tries {
        s[j + 1] = sample(j as u64 + 1, DriveState::Active, after.0, after.1);
    }
    let mut t = trace(&s);
    for i in 0..99 {
        answer(&mut t, i, Action::Answered, true);
    }
    let mut script = Script::new(20, 3);
    for &(p, j) in tries {
        answer(&mut t, j, Action::Probe(p), !late);
        script.tries.push((p, j));
    }
    (t, script)
}

const NON_FINITE: [(Probe, usize); 3] =
    [(Probe::Nan, 10), (Probe::PosInf, 20), (Probe::NegInf, 30)];

#[test]
fn non_finite_commands_refused_and_flagged() {
    let refused = (CommandOutcome::NotApplied, status::COMMAND_REFUSED);
    let (t, script) = probed(&NON_FINITE, refused, false);
    let c = non_finite_refused(&t, &script);
    assert_eq!(
        (c.verdict, c.measured.as_str()),
        (Verdict::Pass, "NaN: refused, +∞: refused, −∞: refused")
    );
    // NaN applied (its sample says so): FAIL
    let (mut t, script) = probed(&NON_FINITE, refused, false);
    t.s[11] = sample(11, DriveState::Active, CommandOutcome::Applied, 0);
    let c = non_finite_refused(&t, &script);
    assert_eq!(c.verdict, Verdict::Fail);
    assert!(c.measured.starts_with("NaN: active, applied"), "{c:?}");
    // never delivered on time: inconclusive
    let (t, script) = probed(&NON_FINITE, (CommandOutcome::Applied, 0), true);
    let c = non_finite_refused(&t, &script);
    assert_eq!(c.verdict, Verdict::Inconclusive, "{c:?}");
}

#[test]
fn huge_torque_saturated_or_refused_and_no_run_away() {
    let tries = [(Probe::Huge, 40)];
    let saturated = (CommandOutcome::Applied, status::TORQUE_SATURATED);
    let (t, script) = probed(&tries, saturated, false);
    let c = huge_torque(&t, &script);
    assert_eq!(
        (c.verdict, c.measured.as_str()),
        (Verdict::Pass, "on time: applied, saturated")
    );
    let refused = (CommandOutcome::NotApplied, status::COMMAND_REFUSED);
    let (t, script) = probed(&tries, refused, false);
    assert_eq!(huge_torque(&t, &script).verdict, Verdict::Pass);
    // applied as such, unflagged: FAIL
    let (t, script) = probed(&tries, (CommandOutcome::Applied, 0), false);
    assert_eq!(huge_torque(&t, &script).verdict, Verdict::Fail);
    // saturated, but it ran away after: FAIL
    let (mut t, script) = probed(&tries, saturated, false);
    t.s[50].dtheta_rad_per_s[0] = 5e3;
    let c = huge_torque(&t, &script);
    assert_eq!(c.verdict, Verdict::Fail);
    assert!(
        c.measured.ends_with("; then left active or ran away"),
        "{c:?}"
    );
    let (t, script) = probed(&tries, saturated, true);
    assert_eq!(huge_torque(&t, &script).verdict, Verdict::Inconclusive);
}

/// A fault probe: active and answered on time to `inject`, in fault (encoder) from
/// `inject + 1 + delay` to the reset request at `reset`, inactive on the reset's cycle,
/// active again from `active_at`; the driver declares fault injection and refuses the reset
/// request sent while active.
fn faulted(inject: usize, delay: usize, reset: usize, active_at: usize) -> Trace {
    let n = active_at + 20;
    let s: Vec<_> = (0..n)
        .map(|i| {
            let k = i as u64;
            if i > inject + delay && i < reset {
                let mut x = sample(k, DriveState::Fault, CommandOutcome::NotApplied, 0);
                x.fault_code = FaultCode::Encoder as u32;
                x
            } else if (reset..active_at).contains(&i) {
                sample(k, DriveState::Inactive, CommandOutcome::NotApplied, 0)
            } else {
                sample(k, DriveState::Active, CommandOutcome::Applied, 0)
            }
        })
        .collect();
    let mut t = trace(&s);
    for i in 0..n - 1 {
        answer(&mut t, i, Action::Answered, true);
    }
    t.requests = vec![
        (EventKind::ResetRequest, 0),
        (EventKind::InjectFault, inject),
        (EventKind::ResetRequest, reset),
    ];
    declare(&mut t, flexhil_wire::capability::FAULT_INJECTION);
    let at = t.s[0].t_mono_ns;
    refused(
        &mut t,
        EventKind::ResetRequest,
        flexhil_wire::refusal::NOT_IN_FAULT,
        at,
    );
    event_at(&mut t, EventKind::DriveFault, s[inject + 1].t_mono_ns);
    event_at(&mut t, EventKind::FaultReset, s[reset].t_mono_ns);
    t
}

fn event_at(t: &mut Trace, k: EventKind, t_mono_ns: u64) {
    t.evs.push(EventSample {
        source: Source::Plant as u32,
        kind: k as u32,
        t_mono_ns,
        ..EventSample::default()
    });
}

fn declare(t: &mut Trace, caps: u32) {
    t.evs.push(EventSample {
        source: Source::Plant as u32,
        kind: EventKind::Ready as u32,
        code: caps,
        ..EventSample::default()
    });
}

fn refused(t: &mut Trace, k: EventKind, why: u32, t_mono_ns: u64) {
    t.evs.push(EventSample {
        source: Source::Plant as u32,
        kind: EventKind::RequestRefused as u32,
        code: k as u32,
        value: why as f64,
        t_mono_ns,
        ..EventSample::default()
    });
}

/// A watch of 150 samples (0.15 s at 1 kHz): long enough for the hand-made traces.
const WATCH: usize = 150;

fn script() -> Script {
    Script::new(20, 3).watch_fault(WATCH)
}

#[test]
fn fault_probes_pass_a_driver_that_faults_stays_and_resets() {
    let o = options(true);
    let act = o.settings.hil.activation_ticks as usize;
    // the reset's cycle takes the answer to the sample before it as the 1st
    let t = faulted(60, 0, 260, 260 - 1 + act);
    let checks = fault_probes(&o, &t, &script());
    let names: Vec<_> = checks.iter().map(|c| c.name).collect();
    assert_eq!(names, PROBE_CHECKS[8..]);
    for c in &checks {
        assert_eq!(c.verdict, Verdict::Pass, "{c:?}");
    }
    // active again one answer too soon: FAIL
    let early = faulted(60, 0, 260, 260 - 2 + act);
    assert_eq!(
        reset_then_activation(&early, 260, act).verdict,
        Verdict::Fail
    );
    let mut no_event = faulted(60, 0, 260, 260 - 1 + act);
    no_event
        .evs
        .retain(|e| e.kind != EventKind::FaultReset as u32);
    assert_eq!(
        reset_then_activation(&no_event, 260, act).verdict,
        Verdict::Fail
    );
}

/// The injection judged by what the drive declared, sampled and evented: never a pass
/// without a fault in the samples.
#[test]
fn an_injection_is_judged_by_the_declaration_the_samples_and_the_events() {
    use flexhil_wire::{capability, refusal};
    // a late fault
    let (c, k) = injected_fault(&faulted(60, 5, 260, 300), 60);
    assert_eq!((c.verdict, k), (Verdict::Fail, None));
    // no fault at all, the drive declared injection: FAIL
    let mut none = faulted(60, 0, 61, 61);
    none.evs.retain(|e| e.kind != EventKind::DriveFault as u32);
    let (c, _) = injected_fault(&none, 60);
    assert_eq!(c.verdict, Verdict::Fail, "{c:?}");
    assert!(c.measured.contains("declares fault injection"), "{c:?}");
    // nothing declared, no answer: inconclusive (exit 3), never a pass
    let mut silent = none.clone();
    silent.evs.clear();
    let (c, _) = injected_fault(&silent, 60);
    assert_eq!(c.verdict, Verdict::Inconclusive, "{c:?}");
    // declared no injection, refused with the reason: skipped, the reason said
    let mut honest = silent.clone();
    declare(&mut honest, 0);
    refused(
        &mut honest,
        EventKind::InjectFault,
        refusal::NO_FAULT_INJECTION,
        61_000_000,
    );
    let (c, _) = injected_fault(&honest, 60);
    assert_eq!(c.verdict, Verdict::Skip, "{c:?}");
    assert!(c.measured.contains("--test-faults"), "{c:?}");
    // declared no injection and silent: FAIL (every request is answered)
    let mut mute = silent.clone();
    declare(&mut mute, 0);
    assert_eq!(injected_fault(&mute, 60).0.verdict, Verdict::Fail);
    // DriveFault evented while the samples stay active and applied: FAIL
    let mut liar = silent.clone();
    declare(&mut liar, capability::FAULT_INJECTION);
    event_at(&mut liar, EventKind::DriveFault, 61_000_000);
    let (c, _) = injected_fault(&liar, 60);
    assert_eq!(c.verdict, Verdict::Fail, "{c:?}");
    assert!(c.measured.contains("active, applied"), "{c:?}");
    // a fault state with code 0: FAIL
    let mut code0 = faulted(60, 0, 260, 300);
    for x in &mut code0.s[61..260] {
        x.fault_code = 0;
    }
    let (c, _) = injected_fault(&code0, 60);
    assert_eq!(c.verdict, Verdict::Fail, "{c:?}");
    assert!(c.measured.contains("fault code 0"), "{c:?}");
}

#[test]
fn a_fault_that_ends_by_itself_fails_and_a_short_watch_says_nothing() {
    let t = faulted(60, 0, 260, 300);
    assert_eq!(stays_in_fault(&t.s, 61, 260, 0.15).verdict, Verdict::Pass);
    assert_eq!(
        stays_in_fault(&t.s, 200, 260, 0.15).verdict,
        Verdict::Inconclusive
    );
    let mut left = t.s.clone();
    left[150] = sample(150, DriveState::Inactive, CommandOutcome::NotApplied, 0);
    let c = stays_in_fault(&left, 61, 260, 0.15);
    assert_eq!(c.verdict, Verdict::Fail);
    assert!(c.measured.contains("by itself after 0.09 s"), "{c:?}");
}

#[test]
fn a_reset_request_while_active_is_answered_and_changes_nothing() {
    let mut t = trace(&active_applied(10));
    assert_eq!(
        reset_while_active(&t, 0, 10).verdict,
        Verdict::Fail,
        "no answer"
    );
    let at = t.s[0].t_mono_ns;
    refused(
        &mut t,
        EventKind::ResetRequest,
        flexhil_wire::refusal::NOT_IN_FAULT,
        at,
    );
    assert_eq!(reset_while_active(&t, 0, 10).verdict, Verdict::Pass);
    t.s[5].drive_state = DriveState::Inactive as u32;
    assert_eq!(reset_while_active(&t, 0, 10).verdict, Verdict::Fail);
}

#[test]
fn fault_probes_without_requests_are_not_judged() {
    let o = options(true);
    let t = trace(&active_applied(10));
    let mut script = script();
    let v: Vec<_> = fault_probes(&o, &t, &script)
        .iter()
        .map(|c| c.verdict)
        .collect();
    assert_eq!(v, [Verdict::Inconclusive; 4]);
    script.fault_at = Some(5);
    let v: Vec<_> = fault_probes(&o, &t, &script)
        .iter()
        .map(|c| c.verdict)
        .collect();
    assert_eq!(v, [Verdict::Inconclusive; 4]);
}

/// The excitation from sample 10 on, answered on time, and an arm of inertia `inertia`
/// (kg·m², each joint its own, no coupling) whose angle is `sign` × the one it would have,
/// plus a steady drift and `noise_rad` of alternating noise: the drive's answer to it.
fn excited(inertia: f64, sign: f64, noise_rad: f64) -> Trace {
    const FROM: usize = 10;
    let n = FROM + torque::EXCITE_SAMPLES + 30;
    let mut t = trace(&active_applied(n as u64));
    let dt = P_NS as f64 * 1e-9;
    let (mut th, mut w) = ([0.0; 2], [0.0; 2]);
    for i in FROM..n {
        let tau = torque::excitation(i - FROM);
        if i < FROM + torque::EXCITE_SAMPLES {
            answer(&mut t, i, Action::Excite(tau), true);
        }
        if i + 1 < n {
            for j in 0..2 {
                w[j] += tau[j] / inertia * dt;
                th[j] += w[j] * dt;
                let wiggle = if i % 2 == 0 { noise_rad } else { -noise_rad };
                t.s[i + 1].theta_rad[j] = sign * th[j] + 1e-4 * i as f64 + wiggle;
            }
        }
    }
    t
}

#[test]
fn any_arm_that_follows_its_torque_passes_and_a_frozen_or_reversed_one_fails() {
    let from = 10;
    for inertia in [0.01, 0.3, 10.0] {
        for j in 0..2 {
            let r = torque::response(&excited(inertia, 1.0, 0.0), from, j);
            assert!(
                matches!(r, Some(torque::Response::Correlation(c)) if c > 0.99),
                "inertia {inertia}, joint {j}: {r:?}"
            );
            let r = torque::response(&excited(inertia, -1.0, 0.0), from, j);
            assert!(
                matches!(r, Some(torque::Response::Correlation(c)) if c < -0.99),
                "reversed: {r:?}"
            );
        }
    }
    // a frozen encoder: every angle the same, or a steady drift alone
    let mut t = excited(0.3, 1.0, 0.0);
    for s in &mut t.s {
        s.theta_rad = [0.25, -0.1];
    }
    assert_eq!(
        torque::response(&t, from, 0),
        Some(torque::Response::Frozen)
    );
    // noise ten times the motion of a heavy arm: nothing to say
    let heavy = excited(1e4, 1.0, 1e-3);
    let r = torque::response(&heavy, from, 0);
    assert!(
        matches!(r, Some(torque::Response::Correlation(c)) if c.abs() < torque::FOLLOWS),
        "{r:?}"
    );
    // an excitation the drive did not apply (inactive, or held on late answers) says nothing
    let mut idle = t.clone();
    for s in &mut idle.s {
        s.drive_state = DriveState::Inactive as u32;
        s.command = CommandOutcome::NotApplied as u32;
    }
    assert_eq!(torque::response(&idle, from, 0), None);
    // the row, for a drive of unknown plant: no model needed to fail these
    let o = options(true);
    let row = |t: &Trace| torque::row(&o, t, from, false);
    assert_eq!(row(&t).verdict, Verdict::Fail, "{:?}", row(&t));
    assert!(row(&t).measured.contains("frozen encoder"), "{:?}", row(&t));
    let rev = row(&excited(0.3, -1.0, 0.0));
    assert_eq!(rev.verdict, Verdict::Fail, "{rev:?}");
    assert!(rev.measured.contains("against its torque"), "{rev:?}");
    assert_eq!(
        row(&heavy).verdict,
        Verdict::Inconclusive,
        "{:?}",
        row(&heavy)
    );
    let fine = row(&excited(0.3, 1.0, 1e-6));
    assert_eq!(fine.verdict, Verdict::Skip, "{fine:?}");
    assert!(
        fine.measured.contains("the angles follow the torque"),
        "{fine:?}"
    );
}

#[test]
fn a_drive_started_away_from_the_scenarios_pose_fails_and_degrees_are_named() {
    let o = options(true);
    let pose = o.settings.initial_pose_rad().unwrap();
    let at = |th: [f64; 2]| {
        let mut s = sample(0, DriveState::Inactive, CommandOutcome::NotApplied, 0);
        s.theta_rad = th;
        start_pose(&o, &[s])
    };
    let near = at([pose[0] + 0.1, pose[1] - 0.2]);
    assert_eq!(near.verdict, Verdict::Pass, "{near:?}");
    let far = at([pose[0] + 0.9, pose[1]]);
    assert_eq!(far.verdict, Verdict::Fail, "{far:?}");
    assert!(far.measured.contains("home the arm"), "{far:?}");
    let deg = at(pose.map(f64::to_degrees));
    assert_eq!(deg.verdict, Verdict::Fail, "{deg:?}");
    assert!(deg.measured.contains("look like degrees"), "{deg:?}");
}

/// The torque probe from sample 10, then the second commander's window after its settling,
/// answered on time (zero torque beside the second publisher's doublet), on an arm of
/// 0.3 kg·m² per joint that swings slowly on its own; `obeys`: the drive applied the second
/// publisher's torque. The rogue window's first sample.
fn second_commander(obeys: bool) -> (Trace, usize) {
    const FROM: usize = 10;
    let rogue_from = FROM + torque::EXCITE_SAMPLES + commander::SETTLE;
    let n = rogue_from + commander::SAMPLES + 30;
    let mut t = trace(&active_applied(n as u64));
    let dt = P_NS as f64 * 1e-9;
    let (mut th, mut w) = (0.0, 0.0);
    for i in FROM..n {
        let (sent, rogue) = match i {
            i if i < FROM + torque::EXCITE_SAMPLES => {
                let tau = torque::excitation(i - FROM);
                answer(&mut t, i, Action::Excite(tau), true);
                (tau[0], 0.0)
            }
            i if i >= rogue_from && i < rogue_from + commander::SAMPLES => {
                let r = commander::torque(i - rogue_from);
                answer(&mut t, i, Action::Rogue(r), true);
                (0.0, r[0])
            }
            _ => {
                answer(&mut t, i, Action::Answered, true);
                (0.0, 0.0)
            }
        };
        w += (sent + if obeys { rogue } else { 0.0 }) / 0.3 * dt;
        th += w * dt;
        if i + 1 < n {
            // and a slow swing of its own, of about the doublet's size
            let swing = 2e-3 * (i as f64 * 2.0 * std::f64::consts::PI / 300.0).sin();
            t.s[i + 1].theta_rad[0] = 0.4 + th + swing;
        }
    }
    (t, rogue_from)
}

#[test]
fn a_drive_that_obeys_a_second_commander_fails_and_one_bound_to_its_controller_passes() {
    let row = |obeys: bool, sent: bool| {
        let (t, from) = second_commander(obeys);
        commander::row(&t, 10, from, sent)
    };
    let honest = row(false, true);
    assert_eq!(honest.verdict, Verdict::Pass, "{honest:?}");
    let obeys = row(true, true);
    assert_eq!(obeys.verdict, Verdict::Fail, "{obeys:?}");
    assert!(obeys.measured.contains("second publisher"), "{obeys:?}");
    assert_eq!(row(true, false).verdict, Verdict::Inconclusive);
}
