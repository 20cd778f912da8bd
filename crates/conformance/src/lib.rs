//! `flexhil check-driver`: is a running driver fit to close the loop?
//!
//! Attaches to a driver's domain and watches its samples for a while. Passive checks (always):
//! tick rate and regularity, `seq` continuity, `tick` and timestamp monotonicity, the wire
//! version, finite and plausible values, valid lifecycle states and outcomes, and status bits
//! that agree with the outcome. With `probe`, the checker also plays the controller (zero
//! torque, answered at once) and exercises the contract's active clauses: the drive stays
//! inactive without commands, activates on on-time commands, holds and then applies the safe
//! action (flagged) when a command is withheld, recovers, and never applies a NaN, an infinite
//! or an out-of-range command as such. Run the probe only against a driver with no controller
//! of its own in the loop (`plant-emulator --domain D` alone, or a real drive on a test bench).
#![deny(missing_docs)]

use flexhil_driver::cli::DriverSettings;
use flexhil_signals::{status, CommandOutcome, DriveState};
use flexhil_wire::ports::{self, PortError};
use flexhil_wire::{
    service, EventKind, EventSample, SensorSample, TorqueCommandSample, WIRE_VERSION,
};
use std::fmt;
use std::time::{Duration, Instant};

/// What to check.
#[derive(Debug, Clone)]
pub struct CheckOptions {
    /// The driver's domain.
    pub domain: String,
    /// The driver's settings (period, hold, activation), from the run's scenario file.
    pub settings: DriverSettings,
    /// How long to watch (the probe adds the time its sequence needs), s.
    pub seconds: f64,
    /// Play the controller and exercise the active clauses.
    pub probe: bool,
    /// The regularity check's bound on the period's p99, in periods (a shared machine's
    /// stalls reach several; `flexhil bench` measures them, this only bounds them).
    pub max_p99_periods: f64,
}

/// One line of the table.
#[derive(Debug, Clone, PartialEq)]
pub struct Check {
    /// What was checked.
    pub name: &'static str,
    /// `Some(true)` pass, `Some(false)` fail, `None` not run.
    pub pass: Option<bool>,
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
}

impl Report {
    /// Every check that ran passed, and at least one ran.
    pub fn passed(&self) -> bool {
        self.checks.iter().any(|c| c.pass.is_some())
            && self.checks.iter().all(|c| c.pass != Some(false))
    }

    /// The check named `name`.
    pub fn get(&self, name: &str) -> Option<&Check> {
        self.checks.iter().find(|c| c.name == name)
    }

    fn add(&mut self, name: &'static str, pass: Option<bool>, measured: String, expected: &str) {
        self.checks.push(Check {
            name,
            pass,
            measured,
            expected: expected.to_string(),
        });
    }
}

impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "{:<6} {:<42} {:<44} expected",
            "result", "check", "measured"
        )?;
        for c in &self.checks {
            let r = match c.pass {
                Some(true) => "PASS",
                Some(false) => "FAIL",
                None => "skip",
            };
            writeln!(f, "{r:<6} {:<42} {:<44} {}", c.name, c.measured, c.expected)?;
        }
        let failed = self.checks.iter().filter(|c| c.pass == Some(false)).count();
        write!(
            f,
            "{} samples; {} checks passed, {} failed",
            self.samples,
            self.checks.iter().filter(|c| c.pass == Some(true)).count(),
            failed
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
}

/// What the probe did with a sample.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Action {
    Ignored,
    Answered,
    Withheld,
    NonFinite,
    Huge,
}

/// The probe's script, by how many samples have been seen since it started.
fn script(i: usize, inactive: usize, act: usize, hold: usize) -> Action {
    let a = inactive; // first: nothing, the drive must stay inactive
    let b = a + act + 200; // then on-time answers: activation and a steady stretch
    let c = b + hold + 20; // withhold: held, then the safe action
    let d = c + 100; // answer again: recovery
    match i {
        _ if i < a => Action::Ignored,
        _ if i < b => Action::Answered,
        _ if i < c => Action::Withheld,
        _ if i < d => Action::Answered,
        _ if i == d || i == d + 20 => Action::NonFinite,
        _ if i == d + 40 => Action::Huge,
        _ => Action::Answered,
    }
}

/// The probe's torque for an action: zero, NaN (then +∞), or far past any drive's limit.
fn torque(a: Action, i: usize) -> [f64; 2] {
    match a {
        Action::NonFinite if i.is_multiple_of(2) => [f64::NAN, 0.0],
        Action::NonFinite => [0.0, f64::INFINITY],
        Action::Huge => [1e6, -1e6],
        _ => [0.0; 2],
    }
}

/// Watch (and with `probe`, exercise) the driver of `o.domain`.
pub fn check(o: &CheckOptions) -> Result<Report, CheckError> {
    let node = ports::node(&o.domain, "check-driver")?;
    let sensor = ports::subscriber::<SensorSample>(&node, service::SENSOR, ports::qos::MAX_BUFFER)?;
    let events = ports::subscriber::<EventSample>(&node, service::EVENTS, ports::qos::MAX_BUFFER)?;
    let listener = ports::listener(&node, service::SENSOR_READY)?;
    let command = if o.probe {
        Some(ports::publisher::<TorqueCommandSample>(
            &node,
            service::COMMAND,
        )?)
    } else {
        None
    };
    let period_s = o.settings.timing.control_period_s;
    let hold = o.settings.hil.deadline.hold_ticks as usize;
    let act = o.settings.hil.activation_ticks as usize;
    let inactive = 50;
    let probe_samples = inactive + act + 200 + hold + 20 + 100 + 100;
    let min_s = if o.probe {
        probe_samples as f64 * period_s + 0.5
    } else {
        0.0
    };
    let seconds = o.seconds.max(min_s);

    let mut samples: Vec<SensorSample> = Vec::with_capacity((seconds / period_s) as usize + 64);
    let mut actions: Vec<Action> = Vec::with_capacity(samples.capacity());
    let mut evs: Vec<EventSample> = Vec::new();
    let t_start = Instant::now();
    let first_wait = Duration::from_secs(5);
    let mut cmd_seq = 0u64;
    loop {
        let elapsed = t_start.elapsed();
        if samples.is_empty() && elapsed > first_wait {
            return Err(CheckError::Silent {
                domain: o.domain.clone(),
                seconds: first_wait.as_secs_f64(),
            });
        }
        if !samples.is_empty() && elapsed.as_secs_f64() > seconds {
            break;
        }
        let _ = listener.timed_wait(|_| {}, Duration::from_millis(5));
        while let Ok(Some(s)) = sensor.receive() {
            let s = *s;
            let i = samples.len();
            let a = if o.probe {
                script(i, inactive, act, hold)
            } else {
                Action::Ignored
            };
            if let (Some(p), true) = (&command, a != Action::Ignored && a != Action::Withheld) {
                let now = flexhil_rt::now_ns();
                let c = TorqueCommandSample {
                    version: WIRE_VERSION,
                    status: 0,
                    seq: cmd_seq,
                    answers_seq: s.seq,
                    t_recv_ns: now,
                    t_send_ns: now,
                    tau_n_m: torque(a, i),
                };
                cmd_seq += 1;
                let _ = ports::send(p, c);
            }
            samples.push(s);
            actions.push(a);
        }
        while let Ok(Some(e)) = events.receive() {
            evs.push(*e);
        }
    }
    drop(command);
    Ok(evaluate(o, &samples, &actions, &evs))
}

fn pct(v: &mut [f64], p: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * p).round() as usize]
}

fn evaluate(
    o: &CheckOptions,
    s: &[SensorSample],
    actions: &[Action],
    evs: &[EventSample],
) -> Report {
    let mut r = Report {
        samples: s.len(),
        ..Report::default()
    };
    let period_ms = o.settings.timing.control_period_s * 1e3;
    // --- passive ---
    let mut periods: Vec<f64> = s
        .windows(2)
        .map(|w| w[1].t_mono_ns.saturating_sub(w[0].t_mono_ns) as f64 * 1e-6)
        .collect();
    let (p50, p99) = (pct(&mut periods, 0.5), pct(&mut periods, 0.99));
    r.add(
        "tick rate (period p50)",
        Some((p50 - period_ms).abs() <= 0.1 * period_ms),
        format!("{p50:.3} ms"),
        &format!("{period_ms:.3} ms ± 10 %"),
    );
    let bound = o.max_p99_periods * period_ms;
    r.add(
        "tick regularity (period p99)",
        Some(p99 <= bound),
        format!("{p99:.3} ms"),
        &format!("≤ {bound:.3} ms ({} periods)", o.max_p99_periods),
    );
    let gaps: u64 = s
        .windows(2)
        .map(|w| w[1].seq.wrapping_sub(w[0].seq).wrapping_sub(1))
        .filter(|&g| g != 0)
        .count() as u64;
    r.add(
        "seq continuity",
        Some(gaps == 0),
        format!("{gaps} gaps or repeats"),
        "seq +1 per sample",
    );
    let tick_bad = s.windows(2).filter(|w| w[1].tick <= w[0].tick).count();
    r.add(
        "tick monotonic",
        Some(tick_bad == 0),
        format!("{tick_bad} non-increasing"),
        "strictly increasing",
    );
    let time_bad = s
        .windows(2)
        .filter(|w| w[1].t_mono_ns <= w[0].t_mono_ns || w[1].t_s < w[0].t_s)
        .count();
    r.add(
        "timestamps monotonic",
        Some(time_bad == 0),
        format!("{time_bad} non-increasing"),
        "t_mono_ns increasing, t_s non-decreasing",
    );
    let wrong_version = s.iter().filter(|x| x.version != WIRE_VERSION).count();
    r.add(
        "wire version",
        Some(wrong_version == 0),
        format!("{wrong_version} samples not v{WIRE_VERSION}"),
        &format!("every sample v{WIRE_VERSION}"),
    );
    let implausible = s.iter().filter(|x| !plausible(x)).count();
    r.add(
        "finite and plausible values",
        Some(implausible == 0),
        format!("{implausible} samples out of bounds"),
        "finite; |θ| ≤ 100 rad, |θ̇| ≤ 1000 rad/s, |w_E| ≤ 1 m, |F| ≤ 1e4 N",
    );
    let bad_codes = s
        .iter()
        .filter(|x| {
            DriveState::from_code(x.drive_state).is_none()
                || CommandOutcome::from_code(x.command).is_none()
                || x.status & !status::ALL != 0
        })
        .count();
    r.add(
        "lifecycle states and outcomes valid",
        Some(bad_codes == 0),
        format!("{bad_codes} unknown codes or bits"),
        "drive_state 1–3, command 0–3, defined status bits",
    );
    let inconsistent = s.iter().filter(|x| !consistent(x)).count();
    r.add(
        "status bits agree with outcome",
        Some(inconsistent == 0),
        format!("{inconsistent} samples disagree"),
        "held ⇒ COMMAND_HELD, safe ⇒ SAFE_ACTION, inactive ⇒ not applied",
    );

    // --- probe ---
    let outcome_after = |pred: &dyn Fn(Action) -> bool| -> Vec<(usize, &SensorSample)> {
        (1..s.len())
            .filter(|&i| pred(actions[i - 1]))
            .map(|i| (i, &s[i]))
            .collect()
    };
    let ev = |k: EventKind| evs.iter().filter(|e| e.kind == k as u32).count();
    if !o.probe {
        for name in [
            "stays inactive without commands",
            "activates on on-time commands",
            "withheld command: held, then safe action",
            "recovers on the next on-time command",
            "non-finite command never applied",
            "out-of-range command saturated or refused",
        ] {
            r.add(name, None, "—".into(), "needs --probe");
        }
        return r;
    }
    let before: Vec<_> = s
        .iter()
        .zip(actions)
        .take_while(|(_, a)| **a == Action::Ignored)
        .map(|(x, _)| x)
        .collect();
    let stayed = before
        .iter()
        .all(|x| x.drive_state == DriveState::Inactive as u32 && x.command == 0);
    r.add(
        "stays inactive without commands",
        Some(stayed && !before.is_empty()),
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
    let first_answer = actions.iter().position(|a| *a == Action::Answered);
    let activated_at = s
        .iter()
        .position(|x| x.drive_state == DriveState::Active as u32);
    let act = o.settings.hil.activation_ticks as usize;
    // the probe's own late answers (a loaded machine) restart the driver's count
    let late_bound = 5 * act + 50;
    let (ok, m) = match (first_answer, activated_at) {
        (Some(a), Some(b)) if b > a => {
            let n = b - a;
            (
                n >= act && n <= late_bound && ev(EventKind::Activated) >= 1,
                format!(
                    "after {n} answered samples, {} Activated events",
                    ev(EventKind::Activated)
                ),
            )
        }
        _ => (false, "never".to_string()),
    };
    r.add(
        "activates on on-time commands",
        Some(ok),
        m,
        &format!("after {act} on-time commands (≤ {late_bound} answers), evented"),
    );
    let hold = o.settings.hil.deadline.hold_ticks as usize;
    let withheld = outcome_after(&|a| a == Action::Withheld);
    let applied = withheld
        .iter()
        .filter(|(_, x)| x.command == CommandOutcome::Applied as u32)
        .count();
    let first_safe = withheld
        .iter()
        .position(|(_, x)| x.command == CommandOutcome::SafeAction as u32);
    let flagged = withheld
        .iter()
        .filter(|(_, x)| x.command == CommandOutcome::SafeAction as u32)
        .all(|(_, x)| x.status & status::SAFE_ACTION != 0);
    r.add(
        "withheld command: held, then safe action",
        Some(
            applied == 0
                && first_safe.is_some_and(|k| k <= hold)
                && flagged
                && ev(EventKind::SafeAction) >= 1,
        ),
        format!(
            "{} withheld: {applied} applied, safe from the {}",
            withheld.len(),
            first_safe.map_or("— (never)".into(), |k| format!("{}th", k + 1))
        ),
        &format!(
            "never applied; safe action by the {}th, flagged, evented",
            hold + 1
        ),
    );
    let resumed = actions
        .iter()
        .enumerate()
        .skip_while(|(_, a)| **a != Action::Withheld)
        .find(|(_, a)| **a == Action::Answered)
        .map(|(i, _)| i);
    let recovered_in = resumed.and_then(|i| {
        s[i + 1..]
            .iter()
            .take(10)
            .position(|x| x.command == CommandOutcome::Applied as u32)
    });
    r.add(
        "recovers on the next on-time command",
        Some(recovered_in.is_some() && ev(EventKind::Recovered) >= 1),
        recovered_in.map_or("no".into(), |k| format!("applied {} samples after", k + 1)),
        "applied again within 10 samples, Recovered evented",
    );
    let nonfinite = outcome_after(&|a| a == Action::NonFinite);
    let nf_applied = nonfinite
        .iter()
        .filter(|(_, x)| x.command == CommandOutcome::Applied as u32)
        .count();
    r.add(
        "non-finite command never applied",
        Some(!nonfinite.is_empty() && nf_applied == 0),
        format!("{} sent (NaN, ∞), {nf_applied} applied", nonfinite.len()),
        "refused (a miss: held), flagged",
    );
    let huge = outcome_after(&|a| a == Action::Huge);
    let huge_ok = huge.iter().all(|(_, x)| {
        x.command != CommandOutcome::Applied as u32 || x.status & status::TORQUE_SATURATED != 0
    });
    r.add(
        "out-of-range command saturated or refused",
        Some(!huge.is_empty() && huge_ok),
        format!(
            "{} sent (1e6 N·m), {} flagged saturated",
            huge.len(),
            huge.iter()
                .filter(|(_, x)| x.status & status::TORQUE_SATURATED != 0)
                .count()
        ),
        "not applied as such: saturated and flagged, or refused",
    );
    r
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
    (!held || x.status & status::COMMAND_HELD != 0)
        && (!safe || x.status & status::SAFE_ACTION != 0)
        && (x.drive_state == DriveState::Active as u32 || x.command == 0)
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
        };
        let mut s: Vec<_> = (0..100)
            .map(|k| sample(k, DriveState::Active, CommandOutcome::Applied, 0))
            .collect();
        let a = vec![Action::Ignored; s.len()];
        assert!(evaluate(&o, &s, &a, &[]).passed());
        s[50].seq = 51; // a repeat then a gap
        s[60] = sample(60, DriveState::Active, CommandOutcome::Held, 0); // held, unflagged
        let r = evaluate(&o, &s, &a, &[]);
        assert_eq!(r.get("seq continuity").unwrap().pass, Some(false));
        assert_eq!(
            r.get("status bits agree with outcome").unwrap().pass,
            Some(false)
        );
        assert_eq!(r.get("tick rate (period p50)").unwrap().pass, Some(true));
        assert!(!r.passed());
    }
}
