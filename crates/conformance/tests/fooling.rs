//! `check-driver --probe` against test doubles: a driver written from the contract alone (no
//! driver host), correct or with one of the defects that fooled the checker before:
//!
//! - it refuses ±∞ but applies NaN (the old NaN probe sent +∞ twice);
//! - it applies 1e6 N·m as such, runs away and faults (the old check counted the fault's
//!   "not applied" as a refusal);
//! - it applies out-of-range torque as such, unflagged, and held the first such command as if
//!   it were late (the old check passed when its one huge probe was late).
//!
//! - it dies on a NaN command (its probe never answered: no judgement without the next sample).
//!
//! Each defect now fails its named check while the correct double passes every check; and a
//! checker whose probes are late says "inconclusive", never PASS nor FAIL.

use flexhil_conformance::{check, CheckOptions, Report, Verdict};
use flexhil_core::signals::{status, CommandOutcome, DriveState, FaultCode};
use flexhil_driver::cli::DriverSettings;
use flexhil_rt::Outcome as _;
use flexhil_wire::ports::{self, Events};
use flexhil_wire::{
    refusal, service, EventKind, EventSample, SensorSample, Source, TorqueCommandSample,
    WIRE_VERSION,
};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

#[derive(Debug, Clone, Copy, PartialEq)]
enum Defect {
    None,
    AppliesNan,
    RunsAway,
    HugeUnflaggedFirstHeld,
    DiesOnNan,
}

const PERIOD_NS: u64 = 1_000_000;
const LIMIT_N_M: f64 = 20.0;
const J_KG_M2: f64 = 0.3;

/// A contract driver written from `docs/driver-contract.md`: two free rotors, the lifecycle,
/// the deadline policy (hold 3, then zero torque), the flags and events; with `defect`.
fn driver(domain: String, defect: Defect, stop: Arc<AtomicBool>) {
    let node = ports::node(&domain, "fooling-driver").unwrap();
    let sensor = ports::publisher::<SensorSample>(&node, service::SENSOR).unwrap();
    let commands = ports::subscriber::<TorqueCommandSample>(&node, service::COMMAND, 16).unwrap();
    let bell = ports::notifier(&node, service::SENSOR_READY).unwrap();
    let mut events = Events::new(&node, Source::Plant).unwrap();
    let requests = ports::subscriber::<EventSample>(&node, service::EVENTS, 64).unwrap();
    let (act, hold) = (20u32, 3u32);
    let (mut state, mut consecutive, mut misses, mut safe) = (DriveState::Inactive, 0, 0, false);
    let (mut theta, mut dtheta, mut last_good) = ([0.4, 1.0], [0.0f64; 2], [0.0; 2]);
    let (mut seq, mut k, mut seen_huge) = (0u64, 0u64, false);
    // no capability: no fault injection, not the scenario's plant
    events.emit(EventKind::Ready, 0, 0.0);
    let t0 = flexhil_rt::now_ns() + PERIOD_NS;
    while !stop.load(Ordering::Relaxed) {
        let deadline = t0 + k * PERIOD_NS;
        flexhil_rt::sleep_until_ns(deadline);
        let wake = flexhil_rt::now_ns();
        if wake - deadline >= PERIOD_NS {
            k += (wake - deadline) / PERIOD_NS;
        }
        let mut found = None;
        while let Ok(Some(c)) = commands.receive() {
            if seq > 0 && c.answers_seq == seq - 1 && found.is_none() {
                found = Some(c.tau_n_m);
            }
        }
        answer_requests(&requests, &mut events, state);
        let valid = |t: [f64; 2]| match defect {
            Defect::AppliesNan => t.iter().all(|x| !x.is_infinite()),
            _ => t.iter().all(|x| x.is_finite()),
        };
        if defect == Defect::DiesOnNan && found.is_some_and(|t| t.iter().any(|x| x.is_nan())) {
            return; // crashed: no sample, no Stopping
        }
        let refused = found.is_some_and(|t| !valid(t));
        if refused {
            events.emit(EventKind::CommandRefused, 0, 0.0);
        }
        let mut on_time = found.filter(|t| valid(*t));
        let huge = on_time.is_some_and(|t| t.iter().any(|x| x.abs() > LIMIT_N_M));
        if defect == Defect::HugeUnflaggedFirstHeld && huge && !seen_huge {
            seen_huge = true;
            on_time = None; // as if it had been late
        }
        let mut st = if refused { status::COMMAND_REFUSED } else { 0 };
        let mut outcome = CommandOutcome::NotApplied;
        let mut fault = FaultCode::None;
        if state == DriveState::Inactive {
            consecutive = if on_time.is_some() {
                consecutive + 1
            } else {
                0
            };
            if consecutive >= act {
                state = DriveState::Active;
                events.emit(EventKind::Activated, 0, act as f64);
            }
        }
        if state == DriveState::Active {
            let tau = match on_time {
                Some(t) => {
                    misses = 0;
                    if safe {
                        events.emit(EventKind::Recovered, 0, 0.0);
                    }
                    safe = false;
                    outcome = CommandOutcome::Applied;
                    let saturate = matches!(defect, Defect::None | Defect::AppliesNan);
                    let s = t.map(|x| x.clamp(-LIMIT_N_M, LIMIT_N_M));
                    if saturate && s != t {
                        st |= status::TORQUE_SATURATED;
                    }
                    let t = if saturate { s } else { t };
                    last_good = t;
                    t
                }
                None => {
                    misses += 1;
                    events.emit(EventKind::DeadlineMiss, 0, 1.0);
                    if misses <= hold {
                        outcome = CommandOutcome::Held;
                        st |= status::COMMAND_HELD;
                        last_good
                    } else {
                        outcome = CommandOutcome::SafeAction;
                        st |= status::SAFE_ACTION;
                        if !safe {
                            events.emit(EventKind::SafeAction, 0, 0.0);
                        }
                        safe = true;
                        [0.0; 2]
                    }
                }
            };
            let dt = PERIOD_NS as f64 * 1e-9;
            let mut next = dtheta;
            for i in 0..2 {
                next[i] += if tau[i].is_nan() { 0.0 } else { tau[i] } / J_KG_M2 * dt;
            }
            if next.iter().any(|v| v.abs() > 100.0) {
                // ran away: the drive's following-error monitor trips
                state = DriveState::Fault;
                fault = FaultCode::FollowingError;
                events.emit(EventKind::DriveFault, fault as u32, 0.0);
            } else {
                dtheta = next;
                for i in 0..2 {
                    theta[i] += dtheta[i] * dt;
                }
            }
        }
        if state == DriveState::Fault {
            outcome = CommandOutcome::NotApplied;
            st &= !(status::COMMAND_HELD | status::SAFE_ACTION);
            fault = FaultCode::FollowingError;
        }
        let s = SensorSample {
            version: WIRE_VERSION,
            status: st,
            drive_state: state as u32,
            command: outcome as u32,
            fault_code: fault as u32,
            fault_detail: 0,
            seq,
            tick: k,
            t_mono_ns: wake,
            t_s: 0.0,
            theta_rad: theta,
            dtheta_rad_per_s: dtheta,
            ..SensorSample::default()
        };
        ports::send(&sensor, s).unwrap();
        let _ = bell.notify();
        seq += 1;
        k += 1;
    }
    events.emit(EventKind::Stopping, 0, 0.0);
}

/// Every request answered, as the contract says: it has no fault injection.
fn answer_requests(
    requests: &iceoryx2::port::subscriber::Subscriber<
        iceoryx2::prelude::ipc::Service,
        EventSample,
        (),
    >,
    events: &mut Events,
    state: DriveState,
) {
    while let Ok(Some(e)) = requests.receive() {
        let why = match EventKind::from_code(e.kind) {
            Some(EventKind::DescribeRequest) => {
                events.emit(EventKind::Capabilities, 0, 0.0);
                continue;
            }
            Some(EventKind::ResetRequest) if state != DriveState::Fault => refusal::NOT_IN_FAULT,
            Some(EventKind::InjectFault) => refusal::NO_FAULT_INJECTION,
            _ => continue,
        };
        events.emit(EventKind::RequestRefused, e.kind, why as f64);
    }
}

fn run(tag: &str, defect: Defect, delay_probes_ns: u64) -> Report {
    let domain = format!("fool{tag}{}", std::process::id());
    let stop = Arc::new(AtomicBool::new(false));
    let d = {
        let (domain, stop) = (domain.clone(), stop.clone());
        std::thread::spawn(move || driver(domain, defect, stop))
    };
    std::thread::sleep(std::time::Duration::from_millis(100));
    let r = check(&CheckOptions {
        domain: domain.clone(),
        settings: DriverSettings::default(),
        seconds: 1.0,
        probe: true,
        // a shared 2-core machine under test load: regularity is not what is tested here
        max_p99_periods: 100.0,
        no_rt: true,
        delay_probes_ns,
        scenario: Some(flexhil_scenario::config::Scenario::default()),
    })
    .unwrap();
    stop.store(true, Ordering::Relaxed);
    d.join().unwrap();
    flexhil_wire::domain::clean(&domain).unwrap();
    eprintln!("{defect:?}:\n{r}");
    r
}

fn verdict(r: &Report, name: &str) -> Verdict {
    r.checks
        .iter()
        .find(|c| c.name.starts_with(name))
        .unwrap_or_else(|| panic!("no check {name}"))
        .verdict
}

const LIFECYCLE: [&str; 4] = [
    "stays inactive",
    "activates on on-time",
    "withheld command",
    "recovers on the next",
];

#[test]
fn the_correct_double_passes_every_check_it_can() {
    let r = run("ok", Defect::None, 0);
    for name in LIFECYCLE
        .iter()
        .chain(&["NaN, +∞, −∞", "1e6 N·m", "reset request"])
    {
        assert_eq!(verdict(&r, name), Verdict::Pass, "{name}\n{r}");
    }
    // it declares no fault injection and refuses it: the fault path is skipped, not failed;
    // its plant is not the scenario's: the torque is not judged, and the table says so
    assert_eq!(verdict(&r, "injected fault"), Verdict::Skip);
    assert_eq!(verdict(&r, "small torque"), Verdict::Skip);
    assert!(r.notes.iter().any(|n| n.contains("not judged")), "{r}");
    // the checker runs without real-time priority here: its own late wake-ups on a loaded
    // machine may make the latency's tail inconclusive, never a failure
    let others_inconclusive = r
        .checks
        .iter()
        .filter(|c| c.verdict == Verdict::Inconclusive && !c.name.starts_with("publish latency"))
        .count();
    assert_eq!(others_inconclusive, 0, "{r}");
    assert!(r.exit_code() == 0 || r.exit_code() == 3, "{r}");
}

#[test]
fn a_driver_that_applies_nan_fails() {
    let r = run("nan", Defect::AppliesNan, 0);
    assert_eq!(verdict(&r, "NaN, +∞, −∞"), Verdict::Fail, "{r}");
    assert!(r
        .get("NaN, +∞, −∞ refused, flagged")
        .unwrap()
        .measured
        .contains("NaN: active, applied"));
    assert_eq!(verdict(&r, "1e6 N·m"), Verdict::Pass);
    assert_eq!(r.exit_code(), 1);
}

#[test]
fn a_driver_that_runs_away_on_1e6_n_m_and_faults_fails() {
    let r = run("away", Defect::RunsAway, 0);
    assert_eq!(verdict(&r, "1e6 N·m"), Verdict::Fail, "{r}");
    assert_eq!(verdict(&r, "NaN, +∞, −∞"), Verdict::Pass);
    // the rows after it say why they are not judged, not a wrong reason
    let c = r.get("reset request without a fault: no change").unwrap();
    assert_eq!(c.verdict, Verdict::Inconclusive, "{r}");
    assert_eq!(c.measured, "not judged: the drive faulted at the 1e6 probe");
    assert!(
        r.notes
            .iter()
            .any(|n| n.contains("faulted at the 1e6 probe")),
        "{r}"
    );
    assert_eq!(r.exit_code(), 1);
}

#[test]
fn a_driver_that_applies_1e6_n_m_unflagged_fails_though_it_held_the_first() {
    let r = run("unfl", Defect::HugeUnflaggedFirstHeld, 0);
    assert_eq!(verdict(&r, "1e6 N·m"), Verdict::Fail, "{r}");
    assert!(r
        .get("1e6 N·m: active, saturated or refused")
        .unwrap()
        .measured
        .contains("held"));
    assert_eq!(r.exit_code(), 1);
}

#[test]
fn a_late_checker_is_inconclusive_not_a_failure() {
    // every probe command held back 1.5 periods: none is ever on time
    let r = run("late", Defect::None, 1_500_000);
    for name in ["NaN, +∞, −∞", "1e6 N·m"] {
        assert_eq!(verdict(&r, name), Verdict::Inconclusive, "{name}\n{r}");
    }
    for name in LIFECYCLE {
        assert_eq!(verdict(&r, name), Verdict::Pass, "{name}\n{r}");
    }
    assert_eq!(r.exit_code(), 3, "{r}");
}

#[test]
fn a_driver_that_dies_on_nan_fails() {
    let r = run("dies", Defect::DiesOnNan, 0);
    assert_eq!(verdict(&r, "publishes through"), Verdict::Fail, "{r}");
    assert_eq!(r.exit_code(), 1);
}
