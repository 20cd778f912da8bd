//! The time series a report draws, taken from a run folder (and, for a HIL run, from the
//! offline simulator's run of the same scenario).

use flexhil_control::Controller as _;
use flexhil_core::signals::{CommandOutcome, DriveState};
use flexhil_runfolder::Run;
use flexhil_scenario::figures::{Figures, Metrics};
use flexhil_wire::{EventKind, GroundTruthSample, SensorSample, Source};
use std::collections::HashMap;

/// The paper's four panels against time, and the torque the arm received.
#[derive(Debug, Clone, Default)]
pub struct Trace {
    /// Time, s.
    pub t_s: Vec<f64>,
    /// `ν1d − θ1`, rad.
    pub e1_rad: Vec<f64>,
    /// `Ψ(ν1d) − θ2`, rad.
    pub e2_rad: Vec<f64>,
    /// `θ1`, `θ2`, rad.
    pub theta_rad: [Vec<f64>; 2],
    /// The references `ν1d` and `Ψ(ν1d)` of `θ1` and `θ2`, rad.
    pub reference_rad: [Vec<f64>; 2],
    /// `f_n`, N.
    pub f_n: Vec<f64>,
    /// `f_d`, N.
    pub f_d: Vec<f64>,
    /// `w_E`, m.
    pub w_e_m: Vec<f64>,
    /// The torque applied over the interval that ended at this row's time, joints 1 and 2,
    /// N·m (what the plant received: after saturation, the hold or the safe action).
    pub tau_applied_n_m: [Vec<f64>; 2],
}

impl Trace {
    /// Append one tick's ground truth, its errors taken by `m` (which the caller feeds too).
    pub fn push(&mut self, m: &Metrics, t: &flexhil_plant::Truth) {
        let k = m.tracking(t);
        self.t_s.push(t.t_s);
        self.e1_rad.push(k.e1_rad);
        self.e2_rad.push(k.e2_rad);
        self.f_n.push(k.force_n);
        self.f_d.push(k.force_desired_n);
        self.w_e_m.push(t.tip_deflection_m);
        let e = [k.e1_rad, k.e2_rad];
        for j in 0..2 {
            self.tau_applied_n_m[j].push(t.applied_torque_n_m[j]);
            self.theta_rad[j].push(t.theta_rad[j]);
            // e = reference − θ (the paper's eq. (13) errors): the reference back from them
            self.reference_rad[j].push(e[j] + t.theta_rad[j]);
        }
    }

    /// `f_d − f_n`, N.
    pub fn force_error_n(&self) -> Vec<f64> {
        self.f_d.iter().zip(&self.f_n).map(|(d, n)| d - n).collect()
    }
}

/// The ground truth from the run's `t = 0` on: a HIL run's drive publishes the arm held at
/// its pose while inactive, every such sample at `t = 0`; the last of them is the run's start.
pub fn active_truth(run: &Run) -> &[GroundTruthSample] {
    let first_after = run
        .truth
        .iter()
        .position(|g| g.t_s > 0.0)
        .unwrap_or(run.truth.len());
    &run.truth[first_after.saturating_sub(1)..]
}

/// The run's ground truth as panels, with its figures.
pub fn recorded(run: &Run) -> (Trace, Figures) {
    let mut m = Metrics::new(&run.scenario);
    let mut tr = Trace::default();
    let changes = crate::replay::parameter_changes(run);
    let mut taken = 0;
    for g in active_truth(run) {
        // a change applied at sample k judges the interval the command answering k drove,
        // as the recorder's figures do: every change stamped before this sample
        while let Some(&(at_ns, code, value)) = changes.get(taken) {
            if at_ns >= g.t_mono_ns {
                break;
            }
            m.set_parameter(code, value);
            taken += 1;
        }
        let t = flexhil_scenario::model_wire::truth_of(g);
        m.add(&t);
        tr.push(&m, &t);
    }
    (tr, m.figures())
}

/// The offline simulator's run of the same scenario over `ticks` ticks. A HIL run's twin
/// starts as the HIL run starts: the controller first answers the `hil.activation_ticks`
/// samples of the arm held at its pose by an inactive drive (its filters settle on them; it
/// neither integrates nor learns from them), and the last of these answers is the first
/// torque applied, at `t = 0`. Without this the first commands differ (the offline law would
/// integrate its first, undriven interval), and with them every start-up figure.
pub fn offline(run: &Run, ticks: usize) -> Result<(Trace, Figures), flexhil_sim::SimError> {
    let mut sim = flexhil_sim::Simulation::new(&run.scenario)?;
    let mut tr = Trace::default();
    if run.mode != flexhil_runfolder::Mode::Hil {
        let done = sim.run_measured(ticks as f64 * run.period_s(), |r, m| tr.push(m, &r.truth));
        return Ok((tr, done.figures));
    }
    let mut m = Metrics::new(&run.scenario);
    let period = run.period_s();
    let mut tau = [0.0; 2];
    for _ in 0..run.scenario.hil.activation_ticks.max(1) {
        let mut s = sim.arm.measure();
        s.t_s = 0.0;
        s.drive_state = DriveState::Inactive;
        s.command = CommandOutcome::NotApplied;
        tau = sim.controller.step(&s).tau_n_m;
    }
    for k in 0..ticks {
        let truth = sim.arm.truth();
        m.add(&truth);
        tr.push(&m, &truth);
        sim.arm.step(period, tau);
        sim.arm.plant.set_time_s((k + 1) as f64 * period);
        let s = sim.arm.measure();
        tau = sim.controller.step(&s).tau_n_m;
    }
    Ok((tr, m.figures()))
}

/// What the drive reported and the controller saw and sent, against the run's time: the
/// panels of a run without ground truth (a real drive), and beside the truth when there is one.
#[derive(Debug, Clone, Default)]
pub struct Measured {
    /// Time of the sample each row answers, s.
    pub t_s: Vec<f64>,
    /// The controller's `e1 = ν1d − θ1` from the measured angle, rad.
    pub e1_rad: Vec<f64>,
    /// The controller's `e2 = Ψ(ν1d) − θ2`, rad.
    pub e2_rad: Vec<f64>,
    /// `f_n` as the controller estimated it from the tip force sensor, N.
    pub f_n: Vec<f64>,
    /// `f_d`, N.
    pub f_d: Vec<f64>,
    /// `θ1`, `θ2` as the drive measured them, rad.
    pub theta_rad: [Vec<f64>; 2],
    /// The references the controller tracked: `ν1d` (as it recorded it) and `Ψ(ν1d)`, rad.
    pub reference_rad: [Vec<f64>; 2],
    /// The network outputs `N1`, `N2`, N·m (0 for the PID law).
    pub nn_n_m: [Vec<f64>; 2],
    /// The networks' learning errors `ε1`, `ε2`, N·m.
    pub learning_error_n_m: [Vec<f64>; 2],
    /// The learning rates `α1, α2, α3` of joint 1's network, then joint 2's.
    pub learning_rate: [Vec<f64>; 6],
    /// Time of each measured tip deflection, s.
    pub w_t_s: Vec<f64>,
    /// `w_E` from the drive's strain gauges, m (a rigid or unmeasured link reports 0).
    pub w_e_m: Vec<f64>,
    /// Time of each command's sample, s.
    pub cmd_t_s: Vec<f64>,
    /// The torque commanded, N·m (before the drive's saturation).
    pub tau_cmd_n_m: [Vec<f64>; 2],
    /// Time each reconstructed interval ended (a sensor sample's time), s.
    pub applied_t_s: Vec<f64>,
    /// The torque the drive's outcome codes say it applied over the interval that ended at
    /// `applied_t_s`, N·m: the command answering the previous sample (saturated at the
    /// scenario's limit) when applied, the last one applied when held, the safe action's.
    pub tau_applied_n_m: [Vec<f64>; 2],
}

impl Measured {
    /// `f_d − f_n` as the controller saw it, N.
    pub fn force_error_n(&self) -> Vec<f64> {
        self.f_d.iter().zip(&self.f_n).map(|(d, n)| d - n).collect()
    }

    /// The figures of merit as the controller saw them (the same windows as
    /// [`Metrics`]: errors and the force band from `from_s` on, the rest over the whole run).
    pub fn figures(&self, from_s: f64) -> Figures {
        let mut f = Figures {
            from_s,
            force_error_band_n: [f64::INFINITY, f64::NEG_INFINITY],
            min_contact_force_n: f64::INFINITY,
            ..Figures::default()
        };
        for i in 0..self.t_s.len() {
            let t = self.t_s[i];
            let ef = self.f_d[i] - self.f_n[i];
            f.force_overshoot_n = f.force_overshoot_n.max(-ef);
            if t > 0.0 {
                f.min_contact_force_n = f.min_contact_force_n.min(self.f_n[i]);
            }
            if t >= from_s {
                f.max_abs_e1_rad = f.max_abs_e1_rad.max(self.e1_rad[i].abs());
                f.max_abs_e2_rad = f.max_abs_e2_rad.max(self.e2_rad[i].abs());
                f.force_error_band_n = [
                    f.force_error_band_n[0].min(ef),
                    f.force_error_band_n[1].max(ef),
                ];
            }
        }
        for (t, w) in self.w_t_s.iter().zip(&self.w_e_m) {
            f.max_abs_tip_deflection_all_m = f.max_abs_tip_deflection_all_m.max(w.abs());
            if *t >= from_s {
                f.max_abs_tip_deflection_m = f.max_abs_tip_deflection_m.max(w.abs());
            }
        }
        f
    }
}

/// The measured series of a run: the active sensor samples, the controller's telemetry and
/// commands by the sample they answer, and the applied torque rebuilt from the outcome codes.
pub fn measured(run: &Run) -> Measured {
    let mut m = Measured::default();
    let active = |s: &&SensorSample| s.drive_state == DriveState::Active as u32 || s.t_s > 0.0;
    let by_seq: HashMap<u64, &SensorSample> = run.sensor.iter().map(|s| (s.seq, s)).collect();
    // the run's start: the last inactive sample before the first active one
    let start_seq = run
        .sensor
        .iter()
        .find(|s| active(s))
        .map(|s| s.seq.saturating_sub(1))
        .unwrap_or(u64::MAX);
    for t in &run.telemetry {
        let Some(s) = by_seq.get(&t.answers_seq).filter(|s| s.seq >= start_seq) else {
            continue;
        };
        m.t_s.push(s.t_s);
        m.e1_rad.push(t.e_rad[0]);
        m.e2_rad.push(t.e_rad[1]);
        m.f_n.push(t.force_estimate_n);
        m.f_d.push(t.force_desired_n);
        m.reference_rad[0].push(t.nu1d_rad);
        // e2 = Ψ(ν1d) − θ2 on the angle the controller read
        m.reference_rad[1].push(t.e_rad[1] + s.theta_rad[1]);
        for j in 0..2 {
            m.theta_rad[j].push(s.theta_rad[j]);
            m.nn_n_m[j].push(t.network_output_n_m[j]);
            m.learning_error_n_m[j].push(t.learning_error_n_m[j]);
        }
        for (a, v) in m.learning_rate.iter_mut().zip(t.learning_rate) {
            a.push(v);
        }
    }
    let mut cmd_of: HashMap<u64, [f64; 2]> = HashMap::new();
    for c in &run.command {
        if let Some(s) = by_seq.get(&c.answers_seq).filter(|s| s.seq >= start_seq) {
            m.cmd_t_s.push(s.t_s);
            for j in 0..2 {
                m.tau_cmd_n_m[j].push(c.tau_n_m[j]);
            }
            cmd_of.entry(c.answers_seq).or_insert(c.tau_n_m);
        }
    }
    let limit = run.scenario.plant.torque_limit_n_m;
    let safe_zero =
        run.scenario.hil.deadline.safe_action == flexhil_core::deadline::SafeAction::ZeroTorque;
    let mut last = [0.0; 2];
    let mut prev_seq = None;
    for s in run.sensor.iter().filter(|s| s.seq >= start_seq) {
        if s.seq > start_seq || s.t_s > 0.0 {
            m.w_t_s.push(s.t_s);
            m.w_e_m.push(s.tip_deflection_m);
        }
        let outcome = CommandOutcome::from_code(s.command).unwrap_or(CommandOutcome::NotApplied);
        let tau = match outcome {
            CommandOutcome::NotApplied => [0.0; 2],
            CommandOutcome::Applied => match prev_seq.and_then(|p| cmd_of.get(&p)) {
                Some(c) => {
                    let c: [f64; 2] = *c;
                    [0, 1].map(|j| c[j].clamp(-limit[j], limit[j]))
                }
                None => last,
            },
            CommandOutcome::Held => last,
            CommandOutcome::SafeAction if safe_zero => [0.0; 2],
            CommandOutcome::SafeAction => last,
        };
        if outcome != CommandOutcome::SafeAction || !safe_zero {
            last = tau;
        }
        if s.seq > start_seq {
            m.applied_t_s.push(s.t_s);
            for j in 0..2 {
                m.tau_applied_n_m[j].push(tau[j]);
            }
        }
        prev_seq = Some(s.seq);
    }
    m
}

/// A stretch of ticks in which the drive held the last command or applied the safe action.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Episode {
    /// First tick's time, s.
    pub from_s: f64,
    /// Time one period after the last tick, s.
    pub to_s: f64,
    /// Held or safe action.
    pub outcome: CommandOutcome,
    /// Ticks.
    pub ticks: u64,
}

/// The held and safe-action episodes, from the sensor samples' outcome codes.
pub fn episodes(run: &Run) -> Vec<Episode> {
    let period = run.period_s();
    let mut out: Vec<Episode> = Vec::new();
    let mut prev_seq = None;
    for s in &run.sensor {
        let o = CommandOutcome::from_code(s.command).unwrap_or(CommandOutcome::NotApplied);
        if matches!(o, CommandOutcome::Held | CommandOutcome::SafeAction) {
            match out.last_mut() {
                Some(e) if e.outcome == o && prev_seq.is_some_and(|p: u64| p + 1 == s.seq) => {
                    e.to_s = s.t_s + period;
                    e.ticks += 1;
                }
                _ => out.push(Episode {
                    from_s: s.t_s,
                    to_s: s.t_s + period,
                    outcome: o,
                    ticks: 1,
                }),
            }
            prev_seq = Some(s.seq);
        } else {
            prev_seq = None;
        }
    }
    out
}

/// Timing along a HIL run, from the recording.
#[derive(Debug, Clone, Default)]
pub struct Along {
    /// Time of each answered sample, s.
    pub t_s: Vec<f64>,
    /// Sensor sample → its command, µs.
    pub sensor_to_command_us: Vec<f64>,
    /// Time of each sensor sample, s.
    pub sample_t_s: Vec<f64>,
    /// How late the driver woke for each sample against the cycle that was due, µs (the
    /// quantity of its `wake_lateness_ns` histogram).
    pub sample_lateness_us: Vec<f64>,
    /// Times of the driver's deadline misses, s.
    pub misses_s: Vec<f64>,
    /// Times and counts of skipped ticks, s.
    pub skipped: Vec<(f64, u64)>,
    /// Times of the active sensor samples no command answered, s.
    pub unanswered_s: Vec<f64>,
}

impl Along {
    /// Ticks skipped over the run.
    pub fn skipped_ticks(&self) -> u64 {
        self.skipped.iter().map(|s| s.1).sum()
    }
}

/// Latency and lateness per tick, misses and skipped ticks.
pub fn along(run: &Run) -> Along {
    let mut a = Along::default();
    let by_seq: HashMap<u64, &flexhil_wire::SensorSample> =
        run.sensor.iter().map(|s| (s.seq, s)).collect();
    let answered: std::collections::HashSet<u64> =
        run.command.iter().map(|c| c.answers_seq).collect();
    a.unanswered_s = run
        .sensor
        .iter()
        .filter(|s| s.drive_state == DriveState::Active as u32 && !answered.contains(&s.seq))
        .map(|s| s.t_s)
        .collect();
    for c in &run.command {
        if let Some(s) = by_seq.get(&c.answers_seq) {
            a.t_s.push(s.t_s);
            a.sensor_to_command_us
                .push(c.t_send_ns.saturating_sub(s.t_mono_ns) as f64 * 1e-3);
        }
    }
    // the driver's cycle, in whole ns as the driver rounds it (the one conversion); kept as
    // f64 for the lateness arithmetic below (equal bit for bit for any whole-ns period)
    let period_ns = flexhil_rt::period_ns(run.period_s()) as f64;
    a.sample_lateness_us = wake_lateness_us(run, period_ns);
    a.sample_t_s = run.sensor.iter().map(|s| s.t_s).collect();
    for e in &run.events {
        if e.source != Source::Plant as u32 {
            continue;
        }
        if e.kind == EventKind::DeadlineMiss as u32 {
            a.misses_s.push(run.time_s(e.t_mono_ns));
        } else if e.kind == EventKind::TicksSkipped as u32 {
            a.skipped.push((run.time_s(e.t_mono_ns), skipped_ticks(e)));
        }
    }
    a
}

/// Each sample's wake lateness, µs: its wake stamp against the cycle that was due (the one
/// after the previous sample's tick, `t0 + (tick + 1)·T`), as the driver measures it for its
/// histogram — a wake 8 ms late shows at 8 ms, not at the remainder left once the skipped
/// ticks have moved the schedule on. The schedule's origin is the first sample's wake less the
/// least lateness the driver reported (0 without its report).
fn wake_lateness_us(run: &Run, period_ns: f64) -> Vec<f64> {
    let Some(s0) = run.sensor.first() else {
        return Vec::new();
    };
    let due = |prev: Option<&SensorSample>, s: &SensorSample| match prev {
        Some(p) if p.seq + 1 == s.seq => p.tick + 1,
        _ => s.tick,
    };
    let mut prev = None;
    let raw: Vec<f64> = run
        .sensor
        .iter()
        .map(|s| {
            let k = due(prev, s);
            prev = Some(s);
            s.t_mono_ns as f64 - s0.t_mono_ns as f64 - k.saturating_sub(s0.tick) as f64 * period_ns
        })
        .collect();
    let floor = raw.iter().copied().fold(f64::INFINITY, f64::min);
    let least_ns = run
        .driver_timing
        .as_ref()
        .and_then(|r| r.series("wake_lateness_ns"))
        .map_or(0.0, |w| w.min_ns as f64);
    raw.iter().map(|r| (r - floor + least_ns) * 1e-3).collect()
}

/// The ticks a `TicksSkipped` event reports (its value; a driver's garbage counts as none).
pub fn skipped_ticks(e: &flexhil_wire::EventSample) -> u64 {
    if e.value.is_finite() && e.value >= 0.0 {
        e.value.round() as u64
    } else {
        0
    }
}

/// At most about `n` points of `(x, y)` that keep every bucket's minimum and maximum (the
/// peaks stay; a 60 s run at 1 kHz draws in a few thousand points).
pub fn decimate(x: &[f64], y: &[f64], n: usize) -> Vec<(f64, f64)> {
    let len = x.len().min(y.len());
    if len <= n.max(2) {
        return x.iter().copied().zip(y.iter().copied()).collect();
    }
    let per = len.div_ceil(n / 2);
    let mut out = Vec::with_capacity(n + 2);
    for start in (0..len).step_by(per) {
        let end = (start + per).min(len);
        let (mut lo, mut hi) = (start, start);
        for i in start..end {
            if y[i] < y[lo] || y[lo].is_nan() {
                lo = i;
            }
            if y[i] > y[hi] || y[hi].is_nan() {
                hi = i;
            }
        }
        let (a, b) = if lo <= hi { (lo, hi) } else { (hi, lo) };
        out.push((x[a], y[a]));
        if b != a {
            out.push((x[b], y[b]));
        }
    }
    out
}

/// The timing counts of a HIL run, as `flexhil run`'s summary gives them: for each, the larger
/// of the driver's own report (`timing-driver.json`) and what the recording says — the count of
/// its deadline-miss events, the growth of the samples' `tick` beyond their `seq` (a driver
/// that writes no report still sends its events and its samples).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Counts {
    /// Deadline misses (a command late: held, then the safe action).
    pub deadline_misses: u64,
    /// Ticks the driver skipped (it woke more than a period late).
    pub skipped_ticks: u64,
    /// Active sensor samples no command answered.
    pub unanswered: u64,
}

/// Ticks skipped by the driver, from its samples: the growth of `tick` beyond that of `seq`.
pub fn skipped_from_ticks(run: &Run) -> u64 {
    match (run.sensor.first(), run.sensor.last()) {
        (Some(a), Some(b)) => {
            (b.tick.saturating_sub(a.tick)).saturating_sub(b.seq.saturating_sub(a.seq))
        }
        _ => 0,
    }
}

/// The run's [`Counts`].
pub fn counts(run: &Run, along: &Along) -> Counts {
    let report = run.driver_timing.as_ref();
    Counts {
        deadline_misses: report
            .map(|r| r.deadline_misses)
            .unwrap_or(0)
            .max(along.misses_s.len() as u64),
        skipped_ticks: report
            .map(|r| r.skipped_ticks)
            .unwrap_or(0)
            .max(skipped_from_ticks(run)),
        unanswered: along.unanswered_s.len() as u64,
    }
}
