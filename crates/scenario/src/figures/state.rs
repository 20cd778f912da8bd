//! The state of a run judged before its figures, from the drive's own samples: which samples
//! may be judged at all (the drive active, its reading plausible, the loop settled after each
//! activation, re-activation and recovery from the safe action), the readings that are not
//! plausible (counted, timed, named by channel, kept out of every figure), and the run's
//! phases (starting, active, safe action, fault, re-activated) in the run's `t_s`.
//!
//! A comparison with NaN is false, so a bound alone never catches a non-finite reading: the
//! readings are checked against the contract's plausible bounds (`flexhil_core::signals::plausible`)
//! before any figure sees them.

use flexhil_core::signals::{plausible, CommandOutcome, DriveState, FaultCode};
use serde::{Deserialize, Serialize};

/// One sensor sample as the judge reads it (the wire's `SensorSample`, field by field).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Reading {
    /// `seq`.
    pub seq: u64,
    /// `t_mono_ns`, CLOCK_MONOTONIC.
    pub t_mono_ns: u64,
    /// `t_s`, the run's time (0 at activation), s.
    pub t_s: f64,
    /// `drive_state` (1 inactive, 2 active, 3 fault).
    pub drive_state: u32,
    /// `command`: the outcome of the last command (0 not applied … 3 safe action).
    pub outcome: u32,
    /// `fault_code`.
    pub fault_code: u32,
    /// `fault_detail` (the drive's own error code).
    pub fault_detail: u32,
    /// θ, rad.
    pub theta_rad: [f64; 2],
    /// θ̇, rad/s.
    pub dtheta_rad_per_s: [f64; 2],
    /// `w_E`, m.
    pub tip_deflection_m: f64,
    /// Tip force, axial and transverse, N.
    pub tip_force_n: [f64; 2],
}

impl Reading {
    /// The first reading outside the contract's plausible bounds (non-finite included): its
    /// channel, value and unit.
    pub fn implausible(&self) -> Option<(&'static str, f64, &'static str)> {
        let [t1, t2] = self.theta_rad;
        let [d1, d2] = self.dtheta_rad_per_s;
        let [fa, ft] = self.tip_force_n;
        [
            ("θ1", t1, "rad", plausible::ANGLE_RAD),
            ("θ2", t2, "rad", plausible::ANGLE_RAD),
            ("θ̇1", d1, "rad/s", plausible::RATE_RAD_PER_S),
            ("θ̇2", d2, "rad/s", plausible::RATE_RAD_PER_S),
            ("w_E", self.tip_deflection_m, "m", plausible::DEFLECTION_M),
            ("tip force (axial)", fa, "N", plausible::FORCE_N),
            ("tip force (transverse)", ft, "N", plausible::FORCE_N),
        ]
        .into_iter()
        // NaN compares false with any bound: it is caught by name, infinities by the bound
        .find(|&(_, x, _, b)| x.is_nan() || x.abs() > b)
        .map(|(c, x, u, _)| (c, x, u))
    }
}

/// Whether a sample's errors count.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Gate {
    /// Not used at all: the drive was not active (starting, fault, waiting for a new
    /// activation), the safe action held, or the reading was not plausible.
    #[default]
    Unused,
    /// Active, but within the settling window: the whole run's figures only.
    Settling,
    /// Judged against the limits; `window` says that this is the first sample after a
    /// settling window that followed a re-activation, a recovery or readings coming back.
    Judged {
        /// The window this sample ends.
        window: Option<WindowStart>,
    },
}

/// What a settling window followed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum WindowKind {
    /// A re-activation after a fault reset.
    Reactivation,
    /// Commands on time again after the safe action.
    Recovery,
    /// Plausible readings again after more than the hold without.
    ReadingsBack,
}

/// The start of a settling window.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WindowStart {
    /// What it followed.
    pub kind: WindowKind,
    /// When, s (the run's t).
    pub t_s: f64,
    /// Its length, s (`limits.settle_s`).
    pub window_s: f64,
}

impl std::fmt::Display for WindowStart {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let what = match self.kind {
            WindowKind::Reactivation => "the re-activation",
            WindowKind::Recovery => "the recovery from the safe action",
            WindowKind::ReadingsBack => "the drive's readings came back",
        };
        write!(f, "{what} at t = {:.3} s", self.t_s)
    }
}

/// A run of consecutive implausible readings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Implausible {
    /// The first one, s (the run's t).
    pub from_t_s: f64,
    /// The last one, s.
    pub to_t_s: f64,
    /// How many samples.
    pub samples: u64,
    /// The first one's offending channel (`θ1`, `w_E`, …).
    pub channel: String,
    /// Its value, as read (`NaN`, `inf`, `1e307`: JSON has no NaN).
    pub value: String,
    /// Its unit.
    pub unit: String,
    /// Longer than the hold (`hil.deadline.hold_ticks`): the arm's state was unknown, a
    /// fault of the run.
    pub beyond_hold: bool,
}

impl std::fmt::Display for Implausible {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let what = if self.value.parse::<f64>().is_ok_and(f64::is_finite) {
            "an implausible"
        } else {
            "a non-finite"
        };
        if self.beyond_hold {
            write!(
                f,
                "the drive published {what} state from t = {:.3} s for {:.3} s ({} samples, \
                 beyond the hold; first: {} {} {}): the arm's state was unknown, not used",
                self.from_t_s,
                self.to_t_s - self.from_t_s,
                self.samples,
                self.channel,
                self.value,
                self.unit
            )
        } else {
            let s = if self.samples == 1 { "" } else { "s" };
            write!(
                f,
                "{} implausible sample{s} at t = {:.3} s: {} {} {}; not used",
                self.samples, self.from_t_s, self.channel, self.value, self.unit
            )
        }
    }
}

/// What a phase of the run was.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EpisodeKind {
    /// The drive in fault (torque off).
    Fault,
    /// The safe action (commands late past the hold).
    SafeAction,
}

/// A fault or safe-action episode, from the samples.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Episode {
    /// What.
    pub kind: EpisodeKind,
    /// Its first sample, s (the run's t).
    pub from_t_s: f64,
    /// A fault: reset (inactive again); a safe action: commands on time again. `None`: it
    /// lasted to the end.
    pub to_t_s: Option<f64>,
    /// A fault: active again (a new activation). `None`: never.
    pub active_again_t_s: Option<f64>,
    /// A fault's code (0 for the safe action).
    pub fault_code: u32,
    /// A fault's detail (the drive's own error code).
    pub fault_detail: u32,
}

impl Episode {
    /// How long the arm went without the controller's torque, s (to the end: `end_t_s`).
    pub fn held_s(&self, end_t_s: f64) -> f64 {
        let back = match self.kind {
            EpisodeKind::Fault => self.active_again_t_s,
            EpisodeKind::SafeAction => self.to_t_s,
        };
        back.unwrap_or(end_t_s) - self.from_t_s
    }
}

/// What the judge found (`recorder.json`'s `state`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct StateReport {
    /// Samples whose reading was not plausible.
    pub implausible_samples: u64,
    /// The runs of implausible samples, in order (the first 16).
    pub implausible: Vec<Implausible>,
    /// Faults and safe actions, in order (the first 64).
    pub episodes: Vec<Episode>,
    /// `limits.settle_s`.
    pub settle_s: f64,
    /// The first window, s (the settling time or the force ramp's end, the later).
    pub first_window_s: f64,
    /// CLOCK_MONOTONIC of the run's t = 0 (the activation), ns.
    pub t0_mono_ns: Option<u64>,

    /// The last sample's t, s.
    pub last_t_s: f64,
}

impl StateReport {
    /// The implausible runs that are faults of the run (longer than the hold).
    pub fn unknown_state(&self) -> impl Iterator<Item = &Implausible> {
        self.implausible.iter().filter(|i| i.beyond_hold)
    }

    /// What the state says of the run before any limit: the first time the arm left the
    /// model's range (a numerical fault) or its state was unknown (non-finite or implausible
    /// beyond the hold). Whatever the limits say, such a run is no figure of merit.
    pub fn verdict_fault(&self) -> Option<StateFault> {
        let numerical = self
            .episodes
            .iter()
            .find(|e| e.kind == EpisodeKind::Fault && e.fault_code == FaultCode::Numerical as u32)
            .map(|e| StateFault {
                t_s: e.from_t_s,
                diverged: true,
                what: format!(
                    "the arm left the model's range at t = {:.3} s (a numerical fault of the \
                     drive; torque off)",
                    e.from_t_s
                ),
            });
        let unknown = self.unknown_state().next().map(|i| StateFault {
            t_s: i.from_t_s,
            diverged: false,
            what: format!(
                "the arm's state was unknown from t = {:.3} s for {:.3} s (the drive published \
                 {} {} {}, beyond the hold)",
                i.from_t_s,
                i.to_t_s - i.from_t_s,
                i.channel,
                i.value,
                i.unit
            ),
        });
        [numerical, unknown]
            .into_iter()
            .flatten()
            .min_by(|a, b| a.t_s.total_cmp(&b.t_s))
    }

    /// The first drive fault that began before the first settling window ended: why a run
    /// with no judged sample was not judged.
    pub fn early_fault(&self) -> Option<&Episode> {
        self.episodes
            .iter()
            .find(|e| e.kind == EpisodeKind::Fault && e.from_t_s < self.first_window_s)
    }
}

/// The state's word on a run, before its figures ([`StateReport::verdict_fault`]).
#[derive(Debug, Clone, PartialEq)]
pub struct StateFault {
    /// When, s (the run's t).
    pub t_s: f64,
    /// The arm left the model's range (DIVERGED); else its state was unknown (a fault).
    pub diverged: bool,
    /// What, with its time and channel, in plain words.
    pub what: String,
}

const KEPT: usize = 16;
const EPISODES_KEPT: usize = 64;
const RING: usize = 8192;

/// Judges the samples one by one; [`StateJudge::gate_of`] answers for a sample already seen
/// (the ground truth of the same `seq` comes after it).
#[derive(Debug, Clone)]
pub struct StateJudge {
    hold: u64,
    settle_s: f64,
    judged_from_s: f64,
    window: Option<WindowStart>,
    prev: Option<Reading>,
    run: Option<Implausible>,
    report: StateReport,
    gates: Vec<(u64, Gate)>,
    last_seq: Option<u64>,
    /// The current run's first stamp (CLOCK_MONOTONIC, ns) and channel.
    run_start: (u64, &'static str),
    /// Runs ended and not yet taken: (first stamp, channel code, samples).
    ended: Vec<(u64, u32, u64)>,
}

impl StateJudge {
    /// A judge with the hold of `hold_ticks` samples, windows of `settle_s`, the first one
    /// ending at `first_window_s`.
    pub fn new(hold_ticks: u32, settle_s: f64, first_window_s: f64) -> Self {
        StateJudge {
            hold: u64::from(hold_ticks),
            settle_s,
            judged_from_s: first_window_s,
            window: None,
            prev: None,
            run: None,
            report: StateReport {
                settle_s,
                first_window_s,
                ..StateReport::default()
            },
            gates: vec![(u64::MAX, Gate::Unused); RING],
            last_seq: None,
            run_start: (0, ""),
            ended: Vec::new(),
        }
    }

    /// The judge of a scenario: its hold and `limits.settle_s`, the first window the
    /// figures' own.
    pub fn of(s: &crate::config::Scenario) -> Self {
        Self::new(
            s.hil.deadline.hold_ticks,
            s.limits.settle_s,
            crate::figures::first_window_s(s),
        )
    }

    /// Take one sample: its gate for the figures of the drive's own readings.
    pub fn see(&mut self, r: &Reading) -> Gate {
        self.report.last_t_s = r.t_s;

        if r.drive_state == DriveState::Active as u32 && self.report.t0_mono_ns.is_none() {
            self.report.t0_mono_ns = Some(r.t_mono_ns.saturating_sub((r.t_s * 1e9) as u64));
        }
        self.phases(r);
        let bad = r.implausible();
        self.plausibility(r, bad);
        let phase = self.phase_gate(r);
        self.gates[(r.seq % RING as u64) as usize] = (r.seq, phase);
        self.last_seq = Some(r.seq);
        self.prev = Some(*r);
        if bad.is_some() {
            Gate::Unused
        } else {
            phase
        }
    }

    /// The phase gate of sample `seq` (plausible or not: the ground truth is read apart),
    /// `None` when it has not been seen (yet) or is too old.
    pub fn gate_of(&self, seq: u64) -> Option<Gate> {
        let (s, g) = self.gates[(seq % RING as u64) as usize];
        (s == seq).then_some(g)
    }

    /// Each run of implausible samples that ended since the last call, for an event:
    /// `(the first one's CLOCK_MONOTONIC stamp, ns; its channel, 1-based in
    /// flexhil_wire::IMPLAUSIBLE_CHANNELS; samples)`. `at_end`: the run under way too.
    pub fn take_ended(&mut self, at_end: bool) -> Vec<(u64, u32, u64)> {
        if let Some(n) = self.run.as_ref().filter(|_| at_end).map(|r| r.samples) {
            self.note_ended(n);
        }
        std::mem::take(&mut self.ended)
    }

    fn note_ended(&mut self, samples: u64) {
        let (t, channel) = self.run_start;
        let code = flexhil_wire::IMPLAUSIBLE_CHANNELS
            .iter()
            .position(|c| *c == channel)
            .map_or(0, |i| i as u32 + 1);
        self.ended.push((t, code, samples));
    }

    /// The last `seq` seen.
    pub fn last_seq(&self) -> Option<u64> {
        self.last_seq
    }

    /// What it found.
    pub fn report(&self) -> StateReport {
        let mut r = self.report.clone();
        if let Some(run) = &self.run {
            push_run(&mut r, run.clone(), self.hold);
        }
        r
    }

    /// The run's phases: faults, resets, re-activations, safe actions, each re-activation
    /// and recovery opening a settling window.
    fn phases(&mut self, r: &Reading) {
        let (state, was) = (r.drive_state, self.prev.map(|p| (p.drive_state, p.outcome)));
        let fault = DriveState::Fault as u32;
        let active = DriveState::Active as u32;
        let safe = CommandOutcome::SafeAction as u32;
        let was_state = was.map(|w| w.0);
        let was_safe = was.is_some_and(|(s, o)| s == active && o == safe);
        let eps = &mut self.report.episodes;
        if state == fault && was_state != Some(fault) {
            push_episode(eps, EpisodeKind::Fault, r);
        }
        if was_state == Some(fault) && state != fault {
            if let Some(e) = last_fault(eps) {
                e.to_t_s = Some(r.t_s);
            }
        }
        let mut window = None;
        if state == active && was_state.is_some_and(|s| s != active) {
            if let Some(e) = last_fault(eps).filter(|e| e.active_again_t_s.is_none()) {
                e.active_again_t_s = Some(r.t_s);
                window = Some(WindowKind::Reactivation);
            }
        }
        if state == active && r.outcome == safe && !was_safe {
            push_episode(eps, EpisodeKind::SafeAction, r);
        }
        if was_safe && r.outcome != safe {
            let open = eps
                .iter_mut()
                .rev()
                .find(|e| e.kind == EpisodeKind::SafeAction && e.to_t_s.is_none());
            if let Some(e) = open {
                e.to_t_s = Some(r.t_s);
            }
            if state == active {
                window = Some(WindowKind::Recovery);
            }
        }
        if let Some(kind) = window {
            self.open_window(kind, r.t_s);
        }
    }

    /// Count and time the implausible readings; a run of them longer than the hold opens a
    /// settling window once they are plausible again.
    fn plausibility(&mut self, r: &Reading, bad: Option<(&'static str, f64, &'static str)>) {
        match (bad, self.run.as_mut()) {
            (Some(_), Some(run)) => {
                run.samples += 1;
                run.to_t_s = r.t_s;
                run.beyond_hold = run.samples > self.hold;
            }
            (Some((channel, value, unit)), None) => {
                self.run_start = (r.t_mono_ns, channel);
                self.run = Some(Implausible {
                    from_t_s: r.t_s,
                    to_t_s: r.t_s,
                    samples: 1,
                    channel: channel.to_string(),
                    value: format!("{value:e}"),
                    unit: unit.to_string(),
                    beyond_hold: 1 > self.hold,
                })
            }
            (None, Some(_)) => {
                let run = self.run.take().unwrap_or_else(|| unreachable!());
                self.note_ended(run.samples);
                if run.beyond_hold {
                    self.open_window(WindowKind::ReadingsBack, r.t_s);
                }
                push_run(&mut self.report, run, self.hold);
            }
            (None, None) => {}
        }
        if bad.is_some() {
            self.report.implausible_samples += 1;
        }
    }

    fn open_window(&mut self, kind: WindowKind, t_s: f64) {
        self.judged_from_s = self.judged_from_s.max(t_s + self.settle_s);
        self.window = Some(WindowStart {
            kind,
            t_s,
            window_s: self.settle_s,
        });
    }

    /// Judged: active, the command applied or held (not the safe action), past the window.
    fn phase_gate(&mut self, r: &Reading) -> Gate {
        let active = r.drive_state == DriveState::Active as u32;
        let driven =
            r.outcome == CommandOutcome::Applied as u32 || r.outcome == CommandOutcome::Held as u32;
        if !active || !driven || self.run.is_some() {
            return Gate::Unused;
        }
        if r.t_s < self.judged_from_s {
            return Gate::Settling;
        }
        Gate::Judged {
            window: self.window.take(),
        }
    }
}

fn last_fault(eps: &mut [Episode]) -> Option<&mut Episode> {
    eps.iter_mut().rev().find(|e| e.kind == EpisodeKind::Fault)
}

fn push_episode(eps: &mut Vec<Episode>, kind: EpisodeKind, r: &Reading) {
    if eps.len() < EPISODES_KEPT {
        let fault = kind == EpisodeKind::Fault;
        eps.push(Episode {
            kind,
            from_t_s: r.t_s,
            to_t_s: None,
            active_again_t_s: None,
            fault_code: if fault { r.fault_code } else { 0 },
            fault_detail: if fault { r.fault_detail } else { 0 },
        });
    }
}

fn push_run(r: &mut StateReport, mut run: Implausible, hold: u64) {
    run.beyond_hold = run.samples > hold;
    if r.implausible.len() < KEPT {
        r.implausible.push(run);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn active(seq: u64, outcome: CommandOutcome) -> Reading {
        Reading {
            seq,
            t_mono_ns: 1_000_000_000 + seq * 1_000_000,
            t_s: seq as f64 * 1e-3,
            drive_state: DriveState::Active as u32,
            outcome: outcome as u32,
            theta_rad: [0.4, 1.0],
            ..Reading::default()
        }
    }

    #[test]
    fn nan_and_absurd_readings_are_named_by_channel() {
        let mut r = active(1, CommandOutcome::Applied);
        assert_eq!(r.implausible(), None);
        r.theta_rad[0] = f64::NAN;
        assert_eq!(r.implausible().map(|x| x.0), Some("θ1"));
        r.theta_rad[0] = 0.4;
        r.tip_deflection_m = 1e307;
        assert_eq!(r.implausible(), Some(("w_E", 1e307, "m")));
        r.tip_deflection_m = 10.0;
        assert_eq!(r.implausible(), None, "the bound itself is plausible");
    }

    #[test]
    fn one_glitch_is_named_and_unused_a_long_run_is_a_fault_and_reopens_the_window() {
        let mut j = StateJudge::new(3, 1.0, 1.0);
        let mut gates = Vec::new();
        for k in 0..6000u64 {
            let mut r = active(k, CommandOutcome::Applied);
            if k == 3000 {
                r.tip_deflection_m = 1e307;
            }
            if (4000..4500).contains(&k) {
                r.theta_rad[0] = f64::NAN;
            }
            gates.push(j.see(&r));
        }
        let rep = j.report();
        assert_eq!(rep.implausible_samples, 501);
        assert_eq!(rep.implausible.len(), 2);
        let glitch = &rep.implausible[0];
        assert!(!glitch.beyond_hold);
        assert_eq!(
            glitch.to_string(),
            "1 implausible sample at t = 3.000 s: w_E 1e307 m; not used"
        );
        let long = &rep.implausible[1];
        assert!(long.beyond_hold && long.samples == 500, "{long:?}");
        assert!(long
            .to_string()
            .contains("non-finite state from t = 4.000 s for 0.499 s"));
        assert_eq!(gates[999], Gate::Settling);
        assert_eq!(gates[1000], Gate::Judged { window: None });
        assert_eq!(gates[3000], Gate::Unused, "the glitch is not used");
        assert_eq!(
            gates[3001],
            Gate::Judged { window: None },
            "no window after a glitch"
        );
        assert_eq!(gates[4200], Gate::Unused);
        assert_eq!(
            gates[4600],
            Gate::Settling,
            "settling after the readings came back"
        );
        match gates[5500] {
            Gate::Judged { window: Some(w) } => {
                assert_eq!(w.kind, WindowKind::ReadingsBack);
                assert!((w.t_s - 4.5).abs() < 1e-9);
            }
            g => panic!("{g:?}"),
        }
        assert_eq!(rep.t0_mono_ns, Some(1_000_000_000));
    }

    #[test]
    fn a_fault_its_reset_and_reactivation_make_one_episode_and_a_window() {
        let mut j = StateJudge::new(3, 1.0, 1.0);
        let mut gate_at = Vec::new();
        for k in 0..8000u64 {
            let mut r = active(k, CommandOutcome::Applied);
            if (2000..4400).contains(&k) {
                r.drive_state = DriveState::Fault as u32;
                r.outcome = 0;
                r.fault_code = 5;
                r.fault_detail = 0x7305;
            } else if (4400..4420).contains(&k) {
                r.drive_state = DriveState::Inactive as u32;
                r.outcome = 0;
            }
            if (6000..6100).contains(&k) {
                r.outcome = if k < 6003 {
                    CommandOutcome::Held as u32
                } else {
                    CommandOutcome::SafeAction as u32
                };
            }
            gate_at.push(j.see(&r));
        }
        let rep = j.report();
        assert_eq!(rep.episodes.len(), 2, "{:?}", rep.episodes);
        let f = rep.episodes[0];
        assert_eq!(
            (f.kind, f.fault_code, f.fault_detail),
            (EpisodeKind::Fault, 5, 0x7305)
        );
        assert_eq!(
            (f.from_t_s, f.to_t_s, f.active_again_t_s),
            (2.0, Some(4.4), Some(4.42))
        );
        assert!((f.held_s(8.0) - 2.42).abs() < 1e-9);
        let s = rep.episodes[1];
        assert_eq!((s.kind, s.from_t_s), (EpisodeKind::SafeAction, 6.003));
        assert!((s.to_t_s.unwrap() - 6.1).abs() < 1e-9);
        assert_eq!(gate_at[3000], Gate::Unused, "in fault");
        assert_eq!(
            gate_at[5000],
            Gate::Settling,
            "settling after the re-activation"
        );
        assert!(matches!(
            gate_at[5420],
            Gate::Judged {
                window: Some(WindowStart {
                    kind: WindowKind::Reactivation,
                    ..
                })
            }
        ));
        assert_eq!(gate_at[6001], Gate::Judged { window: None }, "held: judged");
        assert_eq!(gate_at[6050], Gate::Unused, "the safe action: not judged");
        assert_eq!(gate_at[6500], Gate::Settling);
        assert!(matches!(
            gate_at[7100],
            Gate::Judged {
                window: Some(WindowStart {
                    kind: WindowKind::Recovery,
                    ..
                })
            }
        ));
        assert_eq!(j.gate_of(7999), Some(gate_at[7999]));
        assert_eq!(j.gate_of(9000), None, "not seen yet");
    }
}

#[cfg(test)]
mod verdict_tests {
    use super::*;
    use crate::figures::Figures;

    fn state(episodes: Vec<Episode>, implausible: Vec<Implausible>) -> StateReport {
        StateReport {
            episodes,
            implausible,
            settle_s: 0.5,
            first_window_s: 1.0,
            last_t_s: 2.0,
            ..StateReport::default()
        }
    }

    fn fault(code: FaultCode, at: f64) -> Episode {
        Episode {
            kind: EpisodeKind::Fault,
            from_t_s: at,
            to_t_s: None,
            active_again_t_s: None,
            fault_code: code as u32,
            fault_detail: 0,
        }
    }

    fn verdict(fig: &Figures, st: &StateReport) -> String {
        fig.judged(Some(st))
            .to_string()
            .lines()
            .next()
            .unwrap()
            .to_string()
    }

    #[test]
    fn a_numerical_fault_before_the_first_window_is_diverged_with_its_time_not_unjudged() {
        let fig = Figures::default(); // nothing judged: the fault came first
        let st = state(vec![fault(FaultCode::Numerical, 0.431)], Vec::new());
        assert_eq!(
            verdict(&fig, &st),
            "verdict: DIVERGED: the arm left the model's range at t = 0.431 s (a numerical \
             fault of the drive; torque off)"
        );
        // and after a judged stretch within the limits, too: never "within limits"
        let judged = Figures {
            judged_samples: 500,
            ..Figures::default()
        };
        let st = state(vec![fault(FaultCode::Numerical, 1.7)], Vec::new());
        assert!(verdict(&judged, &st).starts_with("verdict: DIVERGED: the arm left"));
    }

    #[test]
    fn an_unknown_state_is_a_fault_with_its_time_and_channel() {
        let nan = Implausible {
            from_t_s: 0.2,
            to_t_s: 3.7,
            samples: 3500,
            channel: "θ1".into(),
            value: "NaN".into(),
            unit: "rad".into(),
            beyond_hold: true,
        };
        let st = state(Vec::new(), vec![nan]);
        assert_eq!(
            verdict(&Figures::default(), &st),
            "verdict: FAULT: the arm's state was unknown from t = 0.200 s for 3.500 s (the \
             drive published θ1 NaN rad, beyond the hold)"
        );
    }

    #[test]
    fn a_limit_exceeded_first_keeps_its_divergence_and_another_early_fault_is_named() {
        let fig = Figures {
            limit_exceeded: Some(crate::figures::LimitExceeded {
                limit: crate::figures::Limit::ForceError,
                t_s: 1.2,
                value: 3.0,
                bound: 2.0,
                after: None,
            }),
            ..Figures::default()
        };
        let st = state(vec![fault(FaultCode::Numerical, 1.5)], Vec::new());
        assert!(verdict(&fig, &st).starts_with("verdict: DIVERGED: the force error"));
        let st = state(vec![fault(FaultCode::Encoder, 0.3)], Vec::new());
        assert_eq!(
            verdict(&Figures::default(), &st),
            "verdict: not judged: the drive's encoder fault (fault code 5) at t = 0.300 s \
             came before its first settling window ended (t = 1.0 s)"
        );
        assert_eq!(
            verdict(&Figures::default(), &state(Vec::new(), Vec::new())),
            "verdict: not judged: no sample of an active drive past its settling window"
        );
    }
}
