//! What the run's own measurements say of the drive, before any figure: the state it
//! published (implausible readings, unknown state, its phases), what it did with time (its
//! period, its publish latency, the side of each safe action), and whether its measurements
//! follow the torque it reports (the shadow). Every time here is the run's `t` (0 at the
//! activation), as the samples' `t_s`.

use crate::outcome::RunOutcome;
use flexhil_runfolder::drive_timing::{DriveTimingReport, Side};
use flexhil_scenario::figures::state::{Episode, EpisodeKind};
use flexhil_wire::{Fault, FaultCode};

/// Episodes listed one by one.
const SHOWN: usize = 5;
/// A drift of the drive's period from the scenario's named as a fault, fraction.
pub const PERIOD_DRIFT: f64 = 0.005;
/// A median publish latency named as a fault, in periods: past it the controller has less
/// than 60 % of the period left.
pub const LATE_PUBLISH_PERIODS: f64 = 0.4;
/// Answers the controller found on its doorbell's deadline rather than after a ring, named
/// as a fault past this fraction of its answers (and past 10): a driver that does not ring
/// for every sample. A handful per run are wake-ups iceoryx2 lost, each at most two periods
/// late.
pub const LOST_DOORBELLS: f64 = 0.01;

impl RunOutcome {
    /// The state's faults: the drive's unknown state (non-finite or implausible for longer
    /// than the hold), and each shorter run of implausible samples.
    pub(crate) fn state_fault_lines(&self) -> Vec<String> {
        let Some(st) = self.recorder.as_ref().and_then(|r| r.state.as_ref()) else {
            return Vec::new();
        };
        let mut lines: Vec<String> = st.implausible.iter().map(|i| i.to_string()).collect();
        let shown: u64 = st.implausible.iter().map(|i| i.samples).sum();
        if st.implausible_samples > shown {
            lines.push(format!(
                "{} more implausible samples (not used)",
                st.implausible_samples - shown
            ));
        }
        lines
    }

    /// The drive's faults and safe actions in the run's t, from its samples: when, which
    /// fault, when reset, active again, how long the arm was held, and when the errors were
    /// judged again; each safe action with the side that was late.
    pub(crate) fn episode_lines(&self) -> Option<Vec<String>> {
        let rec = self.recorder.as_ref()?;
        let st = rec.state.as_ref()?;
        let causes = rec.drive.as_ref().map(|d| d.safe_actions.as_slice());
        let mut safe = 0;
        let mut lines = Vec::new();
        // every fault; the safe actions (a noisy machine has many) only the first few
        for e in &st.episodes {
            match e.kind {
                EpisodeKind::Fault => lines.push(fault_line(e, st.last_t_s, st.settle_s)),
                EpisodeKind::SafeAction => {
                    let cause = causes.and_then(|c| c.get(safe));
                    safe += 1;
                    if safe <= SHOWN {
                        let c = cause.map(|c| (c.side, c.worst_publish_ns));
                        lines.push(safe_line(e, st.last_t_s, st.settle_s, c));
                    }
                }
            }
        }
        if safe > SHOWN {
            lines.push(format!(
                "{} more safe-action episodes (run.mcap's sensor samples have them all)",
                safe - SHOWN
            ));
        }
        Some(lines)
    }

    /// The drive's doorbell, if it woke the controller for too few of its samples.
    pub(crate) fn doorbell_line(&self) -> Option<String> {
        let c = self.timing.iter().find(|r| r.process == "controller")?;
        let lost = c.counter("answered_after_lost_doorbell");
        let answered = c.ticks;
        (lost > 10 && lost as f64 > LOST_DOORBELLS * answered as f64).then(|| {
            format!(
                "the drive's doorbell woke the controller for only {} of its {answered} answers: \
                 it found the other {lost} samples on the doorbell's deadline, up to two periods \
                 late (the driver must notify flexhil/sensor/ready after every sample)",
                answered - lost
            )
        })
    }

    /// The drive's timing faults: its period off the scenario's, its samples published late.
    pub(crate) fn drive_fault_lines(&self) -> Vec<String> {
        let Some(d) = self.recorder.as_ref().and_then(|r| r.drive.as_ref()) else {
            return Vec::new();
        };
        let mut lines = Vec::new();
        let ms = |s: f64| format!("{:.4} ms", s * 1e3);
        match (d.drift(), d.by_stamps_s, d.by_arrival_s) {
            ([Some(ds), _], Some(p), _) if ds.abs() >= PERIOD_DRIFT => lines.push(format!(
                "the drive's period is {} by its own stamps, {:+.1} % off the scenario's {} \
                 (timing.control_period_s): its clock runs {}",
                ms(p),
                ds * 100.0,
                ms(d.period_s),
                if ds > 0.0 { "slow" } else { "fast" }
            )),
            ([_, Some(da)], _, Some(p)) if da.abs() >= PERIOD_DRIFT => lines.push(format!(
                "the drive's samples arrived every {} while its stamps say {}: {:+.1} % off the \
                 scenario's {} (timing.control_period_s); its clock runs {} and its stamps hide it",
                ms(p),
                ms(d.by_stamps_s.unwrap_or(d.period_s)),
                da * 100.0,
                ms(d.period_s),
                if da > 0.0 { "slow" } else { "fast" }
            )),
            _ => {}
        }
        // a clock whose stamps hide its drift makes every latency grow: that is said above
        let hidden_clock = matches!(d.drift(), [Some(s), Some(a)] if s.abs() < PERIOD_DRIFT && a.abs() >= PERIOD_DRIFT);
        if let Some(l) = d.publish_latency.filter(|_| !hidden_clock) {
            // a stall now and then makes a few late ones on any machine: the median says it
            if l.p50_ns as f64 * 1e-9 > LATE_PUBLISH_PERIODS * d.period_s {
                lines.push(format!(
                    "the drive publishes its samples late: they reached the controller {} after \
                     their wake stamps (p50; p99 {}, max {}) of the period's {}, leaving the \
                     controller the rest{}",
                    us(l.p50_ns),
                    us(l.p99_ns),
                    us(l.max_ns),
                    ms(d.period_s),
                    match d.misses.drive {
                        0 => String::new(),
                        n => format!(
                            "; {n} deadline misses were the drive's lateness, not the controller's"
                        ),
                    }
                ));
            }
        }
        lines
    }

    /// The shadow's verdict on the drive: its measurements left what the model predicts from
    /// the torque the drive reports applied.
    pub(crate) fn shadow_drive_line(&self) -> Option<String> {
        let s = self.shadow.as_ref()?;
        (!s.out_of_bound().is_empty()).then(|| {
            "the drive does not move as it reports: its measurements left the model's \
             prediction from the torque it says it applied (torque applied ≠ reported? or the \
             model is wrong: flexhil identify RUN_DIR)"
                .to_string()
        })
    }

    /// The drive as the run measured it: its period by its stamps and by arrival, its
    /// publish latency, the misses by side.
    pub(crate) fn drive_measured_line(&self) -> Option<String> {
        let d: &DriveTimingReport = self.recorder.as_ref()?.drive.as_ref()?;
        let ms = |p: Option<f64>| p.map_or("–".into(), |p| format!("{:.4} ms", p * 1e3));
        let latency = d.publish_latency.map_or("none measured".into(), |l| {
            format!(
                "p50 {}, p99 {}, max {}",
                us(l.p50_ns),
                us(l.p99_ns),
                us(l.max_ns)
            )
        });
        let m = d.misses;
        Some(format!(
            "drive, as the run measured it: period {} by its stamps, {} by arrival (scenario \
             {}); publish latency (controller's receive − wake stamp) {latency}; deadline misses \
             by side: drive {}, controller {}, unanswered {}",
            ms(d.by_stamps_s),
            ms(d.by_arrival_s),
            ms(Some(d.period_s)),
            m.drive,
            m.controller,
            m.unanswered
        ))
    }

    /// The run's clock, said once: the run's t, and where it is on CLOCK_MONOTONIC.
    pub(crate) fn clock_line(&self) -> Option<String> {
        let t0 = self.t0_mono_ns()?;
        Some(format!(
            "times: t in s of the run, t = 0 at the drive's activation (CLOCK_MONOTONIC {:.6} s), \
             as the samples' t_s",
            t0 as f64 * 1e-9
        ))
    }

    /// A CLOCK_MONOTONIC stamp in the run's t: `t = 1.234 s` (`None`: no t = 0 yet).
    pub(crate) fn run_t(&self, mono_ns: u64) -> Option<String> {
        let t0 = self.t0_mono_ns()?;
        Some(format!(
            "t = {:.3} s",
            (mono_ns as i128 - t0 as i128) as f64 * 1e-9
        ))
    }

    /// CLOCK_MONOTONIC of the run's t = 0, ns.
    pub(crate) fn t0_mono_ns(&self) -> Option<u64> {
        self.recorder
            .as_ref()
            .and_then(|r| r.state.as_ref())
            .and_then(|s| s.t0_mono_ns)
            .or(self.events.t0_mono_ns)
    }
}

fn us(ns: u64) -> String {
    match ns >= 10_000_000 {
        true => format!("{:.1} ms", ns as f64 * 1e-6),
        false => format!("{:.0} µs", ns as f64 * 1e-3),
    }
}

fn fault_line(e: &Episode, end_s: f64, settle_s: f64) -> String {
    let fault = Fault {
        code: FaultCode::from_code(e.fault_code).unwrap_or(FaultCode::Other),
        detail: e.fault_detail,
    };
    let mut l = format!(
        "drive fault at t = {:.3} s: {fault}; torque off",
        e.from_t_s
    );
    match (e.to_t_s, e.active_again_t_s) {
        (Some(r), Some(a)) => l.push_str(&format!(
            "; reset at t = {r:.3} s, active again at t = {a:.3} s: the arm was held {:.3} s; \
             errors judged again from t = {:.3} s (limits.settle_s = {settle_s} s)",
            e.held_s(end_s),
            a + settle_s
        )),
        (Some(r), None) => l.push_str(&format!(
            "; reset at t = {r:.3} s, never active again (held {:.3} s to the end)",
            e.held_s(end_s)
        )),
        _ => l.push_str(" until the end of the run (never reset)"),
    }
    l
}

fn safe_line(e: &Episode, end_s: f64, settle_s: f64, cause: Option<(Side, u64)>) -> String {
    let why = match cause {
        Some((Side::Unanswered, _)) => {
            "the controller answered no sample (a stall of the controller or of the host)"
                .to_string()
        }
        Some((Side::Controller, _)) => {
            "the controller's commands came after the drive's next wake".to_string()
        }
        Some((Side::Drive, ns)) => format!(
            "the drive's samples reached the controller late (up to {} after their stamps)",
            us(ns)
        ),
        None => "commands late past the hold".to_string(),
    };
    match e.to_t_s {
        Some(to) => format!(
            "safe action at t = {:.3} s for {:.3} s: {why}; on time again at t = {to:.3} s, \
             errors judged again from t = {:.3} s (limits.settle_s)",
            e.from_t_s,
            e.held_s(end_s),
            to + settle_s
        ),
        None => format!(
            "safe action at t = {:.3} s to the end of the run: {why}",
            e.from_t_s
        ),
    }
}
