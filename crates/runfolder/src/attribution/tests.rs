//! The attribution on synthetic loops whose every stamp is known: a quiet loop, and one
//! stage delayed at a time.

use super::*;

const T: u64 = 1_000_000;
const T0: u64 = 5_000_000_000;

/// A loop of `n` cycles: the driver wakes 20 µs after each deadline, the controller holds
/// the sample 15 µs later and answers 3 µs after that; `edit(k, wake, recv, send)` changes
/// cycle `k`'s stamps (a `None` send: no answer).
pub(super) fn lp(n: u64, edit: impl Fn(u64, &mut u64, &mut u64, &mut Option<u64>)) -> Stamps {
    let mut samples = Vec::new();
    let mut commands = Vec::new();
    for k in 0..n {
        let mut wake = T0 + k * T + 20_000;
        let mut recv = wake + 15_000;
        let mut send = Some(recv + 3_000);
        edit(k, &mut wake, &mut recv, &mut send);
        samples.push(Sample {
            seq: k,
            tick: k,
            t_mono_ns: wake,
            missed: false,
        });
        if let Some(send) = send {
            commands.push(Command {
                answers_seq: k,
                t_recv_ns: recv,
                t_send_ns: send,
            });
        }
    }
    // a cycle misses when the answer to the previous sample was not sent before its wake
    for k in 1..n as usize {
        let on_time = commands
            .iter()
            .any(|c| c.answers_seq == k as u64 - 1 && c.t_send_ns < samples[k].t_mono_ns);
        samples[k].missed = !on_time;
    }
    Stamps {
        period_ns: T,
        min_wake_lateness_ns: Some(20_000),
        samples,
        commands,
        sentinel: None,
    }
}

#[test]
fn a_quiet_loop_has_nothing_to_explain_and_its_medians_are_its_stages() {
    let a = attribute(&lp(200, |_, _, _, _| {}));
    assert!(a.misses.is_empty() && a.late_wakes.is_empty());
    assert_eq!(a.median_ns, [20_000, 15_000, 3_000]);
    assert!(a.summary_lines().is_empty());
}

#[test]
fn a_slow_step_is_the_controllers_compute() {
    let a = attribute(&lp(100, |k, _, recv, send| {
        if k == 40 {
            *send = Some(*recv + 1_200_000);
        }
    }));
    assert_eq!(a.misses.len(), 1);
    let m = &a.misses[0];
    assert_eq!((m.seq, m.cause, m.witness), (40, Cause::Compute, None));
    assert_eq!(m.compute_ns, Some(1_200_000));
    assert_eq!(m.wake_ns, 20_000, "t0 recovered from the smallest lateness");
    assert!(m.slack_ns.unwrap() < 0);
    assert_eq!(
        m.budget_ns,
        T + 20_000,
        "from the deadline to the next wake"
    );
}

#[test]
fn a_late_hand_over_is_the_sample_to_controller_stage() {
    let a = attribute(&lp(100, |k, wake, recv, send| {
        if k == 10 {
            *recv = *wake + 1_100_000;
            *send = Some(*recv + 3_000);
        }
    }));
    let m = &a.misses[0];
    assert_eq!(m.cause, Cause::SampleToController);
    assert_eq!(m.to_controller_ns, Some(1_100_000));
}

#[test]
fn a_superseded_sample_is_put_on_the_controllers_late_look() {
    // the controller slept through sample 30 and answered 31 first
    let a = attribute(&lp(100, |k, _, _, send| {
        if k == 30 {
            *send = None;
        }
    }));
    let m = &a.misses[0];
    assert!(m.superseded);
    assert_eq!(m.compute_ns, None);
    assert_eq!(m.to_controller_ns, Some(T + 15_000));
    assert_eq!(m.cause, Cause::SampleToController);
}

#[test]
fn a_stall_both_processes_show_is_the_machines() {
    // the whole machine stops for 3 ms after sample 50 is published: the controller holds it
    // and the driver wakes for the next cycle when it resumes, the driver first
    let resume = T0 + 50 * T + 3_040_000;
    let mut st = lp(100, |k, wake, recv, send| {
        if k == 50 {
            *recv = resume + 8_000;
            *send = Some(*recv + 3_000);
        }
        if k == 51 {
            *wake = resume;
            *recv = resume + 15_000 + 8_000;
            *send = Some(*recv + 3_000);
        }
        if k > 51 {
            // the driver skipped the two ticks it slept through
            *wake += 2 * T;
            *recv += 2 * T;
            *send = send.map(|s| s + 2 * T);
        }
    });
    for s in st.samples.iter_mut().filter(|s| s.seq >= 51) {
        s.tick += 2;
    }
    let a = attribute(&st);
    let m = a
        .misses
        .iter()
        .find(|m| m.seq == 50)
        .expect("the stalled cycle missed");
    assert_eq!(m.cause, Cause::MachineStalled, "{m:?}");
    assert_eq!(m.witness, Some(Witness::DriverStamps));
    let w = a
        .late_wakes
        .iter()
        .find(|w| w.seq == 51)
        .expect("a late wake");
    assert_eq!(
        w.cause,
        Cause::MachineStalled,
        "the controller's stamps saw it: {w:?}"
    );
    assert_eq!(w.witness, Some(Witness::ControllerStamps));
}

#[test]
fn a_late_wake_nobody_else_saw_is_the_drivers_unless_the_sentinel_saw_it() {
    let mut st = lp(100, |k, wake, recv, send| {
        if k == 20 {
            *wake += 1_500_000;
            *recv = *wake + 15_000;
            *send = Some(*recv + 3_000);
        }
    });
    let a = attribute(&st);
    let w = &a.late_wakes[0];
    assert_eq!((w.seq, w.cause), (20, Cause::DriverWake));
    assert_eq!(w.wake_ns, 1_520_000);
    st.sentinel = Some(vec![Gap {
        from_ns: T0 + 20 * T,
        to_ns: T0 + 20 * T + 1_510_000,
    }]);
    let a = attribute(&st);
    assert_eq!(a.late_wakes[0].cause, Cause::MachineStalled);
    assert_eq!(a.late_wakes[0].witness, Some(Witness::Sentinel));
    // a sentinel gap elsewhere says nothing of this one
    st.sentinel = Some(vec![Gap {
        from_ns: T0 + 60 * T,
        to_ns: T0 + 62 * T,
    }]);
    assert_eq!(attribute(&st).late_wakes[0].cause, Cause::DriverWake);
}

#[test]
fn a_command_sent_in_time_but_missed_is_its_arrival() {
    let mut st = lp(100, |_, _, _, _| {});
    st.samples[70].missed = true;
    let m = &attribute(&st).misses[0];
    assert_eq!((m.seq, m.cause), (69, Cause::CommandArrival));
    assert!(m.slack_ns.unwrap() > 0);
}

#[test]
fn every_miss_is_explained_once_and_a_lost_sample_is_said_not_known() {
    let mut st = lp(300, |k, _, recv, send| {
        if k % 37 == 5 {
            *send = Some(*recv + 2 * T);
        }
    });
    let missed = st.samples.iter().filter(|s| s.missed).count();
    let a = attribute(&st);
    assert_eq!(a.misses.len(), missed);
    let counted: usize = a.counts(Kind::Miss).iter().map(|c| c.1).sum();
    assert_eq!(counted, missed);
    // sample 5 lost by the recorder: the miss of cycle 6 cannot be split
    st.samples.retain(|s| s.seq != 5);
    let a = attribute(&st);
    assert_eq!(
        a.misses
            .iter()
            .filter(|m| m.cause == Cause::Unknown)
            .count(),
        1
    );
    assert!(a.summary_lines()[0].starts_with("misses by stage: "));
    assert!(a.counts_markdown().contains("| all | "));
}
