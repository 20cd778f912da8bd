//! What a finished run produced ([`RunOutcome`]), and what it says of the run: its faults,
//! whether it succeeded, its exit code.

use crate::events::EventCounts;
use crate::outsiders::Outsider;
use flexhil_rt::timing::TimingReport;
use flexhil_runfolder::recorder_report::RecorderReport;
use flexhil_scenario::figures::Figures;
use flexhil_wire::service;
use std::path::PathBuf;
use std::process::ExitStatus;

/// Processes outside the loop: their death loses data or a view, never the loop.
pub(crate) fn outside_loop(name: &str) -> bool {
    matches!(name, "recorder" | "shadow" | "monitor")
}

/// How one child ended.
#[derive(Debug, Clone)]
pub struct ChildEnd {
    /// The process.
    pub name: &'static str,
    /// The process named by what it is (`driver (flexhil_c_drive)`), for messages.
    pub what: String,
    /// Its exit status (`None`: could not be reaped).
    pub status: Option<ExitStatus>,
    /// It had to be killed.
    pub killed: bool,
    /// It ended before it was asked to.
    pub died_early: bool,
    /// Why it failed, from its log (when it failed).
    pub reason: Option<String>,
}

/// What a finished run produced.
#[derive(Debug)]
pub struct RunOutcome {
    /// The domain.
    pub domain: String,
    /// The run folder.
    pub out: PathBuf,
    /// How each child ended.
    pub children: Vec<ChildEnd>,
    /// Timing reports of plant and controller (if written).
    pub timing: Vec<TimingReport>,
    /// The recorder's counts.
    pub recorder: Option<RecorderReport>,
    /// The paper's figures from the ground truth.
    pub figures: Option<Figures>,
    /// Shared-memory files of the domain left after clean-up (should be empty).
    pub leftover_files: Vec<PathBuf>,
    /// The run was interrupted by Ctrl-C, SIGTERM or SIGHUP.
    pub interrupted: bool,
    /// Which signal stopped it (`SIGTERM`, `SIGHUP`; 0: Ctrl-C, or none).
    pub stop_signal: i32,
    /// Restarts of the controller (`[hil.restart]`).
    pub restarts: Vec<Restart>,
    /// The control period, s.
    pub period_s: f64,
    /// Events of the run, counted by the launcher as they arrived.
    pub events: EventCounts,
    /// The live parameter changes in words ([`EventCounts::parameter_lines`]).
    pub parameter_lines: Vec<String>,
    /// Warnings the children wrote to their logs (a refused real-time setting, …).
    pub warnings: Vec<String>,
    /// The recording, read back after the run (`None`: no file).
    pub recording: Option<flexhil_runfolder::recording::Integrity>,
    /// Where a truncated recording's readable part was saved.
    pub recovered: Option<PathBuf>,
    /// The run was recorded (`RunOptions::record`).
    pub recorded: bool,
    /// What each process asked of the OS's real-time settings and got (`realtime.json`).
    pub realtime: Vec<flexhil_rt::RtStatus>,
    /// Processes the launcher did not start that published on the run's services.
    pub outsiders: Vec<Outsider>,
    /// Processes the launcher did not start that only sent operator requests to the driver
    /// (`flexhil fault`: reset, inject; no fault).
    pub operators: Vec<Outsider>,
    /// Processes the launcher did not start that only listened (observers: no fault).
    pub observers: Vec<Outsider>,
    /// What the identity links say: who wrote on a child's link and is not that child,
    /// which child was heard by its pid, and who else mapped the run's memory.
    pub identity: Identity,
    /// Live processes of the domain that kept its files at the end (observers still
    /// attached): the files go when they leave.
    pub left_with: Vec<flexhil_wire::domain::LiveNode>,
    /// Why saving a cut recording's readable part failed (a full disk: readers then use the
    /// readable part of `run.mcap` itself).
    pub recovery_failed: Option<String>,
    /// Reports the run's processes should have written and did not (or not whole).
    pub missing_reports: Vec<&'static str>,
    /// The run folder's file system was full at the end.
    pub disk_full: bool,
    /// The driver's log says something of a fault (a line naming one): the summary points
    /// to it only then.
    pub driver_told_faults: bool,
    /// The shadow plant's residuals (`shadow.json`), if it ran.
    pub shadow: Option<flexhil_shadow::ShadowSummary>,
    /// The live view's address, as the monitor reported it (`ws://ADDR:PORT`).
    pub live_url: Option<String>,
}

/// What the run's identity links said of who is the run (`flexhil_wire::identity`).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Identity {
    /// Processes that wrote on a child's link and are not that child: refused.
    pub strangers: Vec<crate::identity::Stranger>,
    /// Children heard by their pid: they declared no port (forgeable).
    pub by_pid: Vec<(u32, &'static str)>,
    /// Processes that mapped the run's memory, neither the run's nor named by their ports.
    pub hidden: Vec<(u32, String)>,
}

/// The faults of a finished run, from every report it left (the larger of a report's count
/// and the launcher's own count of the events, since a killed process writes no report).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Faults {
    /// Safe-action engagements of the drive.
    pub safe_actions: u64,
    /// Watchdog firings of the controller (the plant fell silent).
    pub watchdog: u64,
    /// Commands refused by the drive (NaN, ±Inf).
    pub commands_refused: u64,
    /// Commands from a publisher other than the bound controller.
    pub commands_foreign: u64,
    /// Samples of another wire version dropped.
    pub version_mismatches: u64,
    /// Samples the recorder lost (gaps, and sensor samples published but not in the file).
    pub lost_samples: u64,
    /// Deadline misses (a command late; held, not a fault by itself).
    pub deadline_misses: u64,
    /// Ticks skipped by a late driver.
    pub skipped_ticks: u64,
    /// The drive went to its fault state (torque off).
    pub drive_faults: u64,
    /// Controller restarts.
    pub controller_restarts: u64,
    /// Processes the launcher did not start that published on the run's services.
    pub outsiders: u64,
    /// iceoryx2 sends that failed (events, telemetry, ground truth, doorbell rings: lost).
    pub send_failures: u64,
    /// iceoryx2 receives that failed.
    pub receive_failures: u64,
    /// Fields whose shadow residual left the scenario's "model valid" bound.
    pub model_invalid: u64,
    /// Processes outside the loop (shadow, monitor) that ended before they were asked to.
    pub observers_lost: u64,
    /// Samples whose reading was not plausible (non-finite, or beyond the contract's
    /// bounds): never a clean run.
    pub implausible_samples: u64,
    /// What the run measured of the drive's timing that is a fault: its period off the
    /// scenario's, its samples published late.
    pub drive_timing: u64,
    /// The drive's measurements left the shadow model's prediction.
    pub drive_unlike_report: u64,
    /// The driver's report whose counters do not read as the verdict's record (a renamed,
    /// misspelt or missing counter): the verdict cannot rest on it.
    pub unreadable_counters: u64,
}

impl Faults {
    /// Safety events or lost data: the run completed but its result needs a look (exit 3).
    pub fn any(&self) -> bool {
        self.safe_actions
            + self.watchdog
            + self.commands_refused
            + self.commands_foreign
            + self.version_mismatches
            + self.lost_samples
            + self.drive_faults
            + self.controller_restarts
            + self.outsiders
            + self.send_failures
            + self.receive_failures
            + self.model_invalid
            + self.observers_lost
            + self.implausible_samples
            + self.drive_timing
            + self.drive_unlike_report
            + self.unreadable_counters
            > 0
    }
}

impl flexhil_rt::Outcome for RunOutcome {
    /// The run's exit code: 0 clean, 1 a process failed (or shared memory was left),
    /// 3 completed with safety events, lost samples or beyond its `[limits]`.
    fn exit_code(&self) -> u8 {
        // files kept by an observer still attached are no failure of the run
        let leaked = !self.leftover_files.is_empty() && self.left_with.is_empty();
        if !self.success() || leaked {
            1
        } else if self.faults().any()
            || self.recovered.is_some()
            || self.recovery_failed.is_some()
            || !self.missing_reports.is_empty()
            || self
                .recorder
                .as_ref()
                .is_some_and(|r| r.stopped_recording.is_some())
            || self.diverged().is_some()
        {
            3
        } else {
            0
        }
    }
}

impl RunOutcome {
    /// Every child exited cleanly by itself after being asked to stop (a dead recorder is
    /// lost data, not a failed loop: see [`RunOutcome::faults`]).
    pub fn success(&self) -> bool {
        self.children.iter().all(|c| {
            (outside_loop(c.name) && c.died_early)
                || (!c.killed && !c.died_early && c.status.is_some_and(|s| s.success()))
        })
    }

    /// The faults of the run.
    pub fn faults(&self) -> Faults {
        // the controller's report, and the driver's (whatever the driver calls itself)
        let t = |p: &str| {
            self.timing
                .iter()
                .find(|r| (r.process == "controller") == (p == "controller"))
        };
        let c = |p: &str, n: &str| t(p).map(|r| r.counter(n)).unwrap_or(0);
        // the driver's by the typed record: a counter it lacks or misnames is an error
        // (below), never a silent 0
        let dc = self.driver_counters();
        let d = dc
            .as_ref()
            .and_then(|r| r.as_ref().ok())
            .copied()
            .unwrap_or_default();
        let sensor_published = d.samples_published;
        let mut lost = self.recorder.as_ref().map(|r| r.total_gaps).unwrap_or(0);
        let recorded_sensor = match (&self.recorder, &self.recording) {
            (Some(r), _) => r.stream(service::SENSOR).map(|s| s.received),
            (None, Some(i)) => i.messages.get(service::SENSOR).copied(),
            (None, None) if self.recorded => Some(0),
            (None, None) => None,
        };
        if let Some(n) = recorded_sensor {
            lost = lost.max(sensor_published.saturating_sub(n));
        }
        Faults {
            safe_actions: d.safe_action_engagements.max(self.events.safe_actions),
            watchdog: c("controller", "watchdog_fired").max(self.events.plant_silent),
            commands_refused: d.commands_refused.max(self.events.commands_refused),
            commands_foreign: d.commands_foreign,
            version_mismatches: (d.version_mismatches + c("controller", "version_mismatches"))
                .max(self.events.version_mismatches),
            lost_samples: lost,
            deadline_misses: t("driver")
                .map(|r| r.deadline_misses)
                .unwrap_or(0)
                .max(self.events.deadline_misses),
            // a driver's own count, or what its samples' ticks say (a driver that reports none)
            skipped_ticks: t("driver")
                .map(|r| r.skipped_ticks)
                .unwrap_or(0)
                .max(self.events.skipped_from_ticks),
            drive_faults: self.events.drive_faults,
            controller_restarts: self.restarts.len() as u64,
            outsiders: (self.outsiders.len()
                + self.identity.strangers.len()
                + self.identity.hidden.len()) as u64,
            send_failures: d.send_failures + c("controller", "send_failures"),
            receive_failures: d.receive_failures
                + c("controller", "receive_failures")
                + self
                    .recorder
                    .as_ref()
                    .map_or(0, |r| r.streams.iter().map(|s| s.receive_failures).sum()),
            model_invalid: self.shadow.as_ref().map_or(0, |s| {
                (s.out_of_bound().len() + usize::from(s.numerical_faults > 0)) as u64
            }),
            observers_lost: self
                .children
                .iter()
                .filter(|c| matches!(c.name, "shadow" | "monitor") && c.died_early)
                .count() as u64,
            implausible_samples: self
                .recorder
                .as_ref()
                .and_then(|r| r.state.as_ref())
                .map_or(0, |s| s.implausible_samples),
            drive_timing: (self.drive_fault_lines().len()
                + usize::from(self.doorbell_line().is_some())) as u64,
            drive_unlike_report: u64::from(self.shadow_drive_line().is_some()),
            unreadable_counters: u64::from(matches!(dc, Some(Err(_)))),
        }
    }

    /// The driver's verdict counters, if it wrote a report: the typed record, or why its
    /// counters do not read as one.
    pub fn driver_counters(
        &self,
    ) -> Option<Result<flexhil_rt::timing::DriverCounters, flexhil_rt::timing::CounterError>> {
        let r = self.timing.iter().find(|r| r.process != "controller")?;
        Some(flexhil_rt::timing::DriverCounters::from_report(r))
    }

    /// The first excursion beyond the scenario's `[limits]` (from the recorder's figures):
    /// the run diverged.
    pub fn diverged(&self) -> Option<flexhil_scenario::figures::LimitExceeded> {
        self.figures.as_ref().and_then(|f| f.limit_exceeded)
    }
}

/// One restart of the controller.
#[derive(Debug, Clone, PartialEq)]
pub struct Restart {
    /// When the launcher saw it dead, s since the run's start.
    pub died_at_s: f64,
    /// When the launcher saw it dead, CLOCK_MONOTONIC ns (said in the run's t).
    pub died_mono_ns: u64,
    /// It resumed from the weights checkpoint (else from the scenario's initial weights).
    pub from_checkpoint: bool,
    /// From its start to its `Ready`, ms.
    pub ready_ms: Option<f64>,
    /// From its start to the drive's take-over (`Activated`, code 1): back in closed loop, ms.
    pub back_in_loop_ms: Option<f64>,
    /// CLOCK_MONOTONIC at its start, ns.
    pub started_ns: u64,
}

impl RunOutcome {
    /// What the run's processes ignored of the processes the launcher did not start.
    pub(crate) fn ignored_from_outsiders(&self) -> Option<String> {
        let counter = |proc_is_controller: bool, name: &str| {
            self.timing
                .iter()
                .find(|r| (r.process == "controller") == proc_is_controller)
                .map(|r| r.counter(name))
                .unwrap_or(0)
        };
        let mut ignored = Vec::new();
        let commands = match self.driver_counters() {
            Some(Ok(d)) => d.commands_outside_run,
            _ => counter(false, "commands_outside_run"),
        };
        if commands > 0 {
            ignored.push(format!("{commands} commands by the drive"));
        }
        let samples = counter(true, "samples_outside_run");
        if samples > 0 {
            ignored.push(format!("{samples} sensor samples by the controller"));
        }
        let parameters = counter(true, "parameters_outside_run");
        if parameters > 0 {
            ignored.push(format!("{parameters} parameter changes by the controller"));
        }
        if let Some(r) = &self.recorder {
            let n: u64 = r.streams.iter().map(|s| s.outside_run).sum();
            if n > 0 {
                ignored.push(format!("{n} samples by the recorder (not recorded)"));
            }
        }
        (!ignored.is_empty()).then(|| format!("what they sent was ignored: {}", ignored.join(", ")))
    }
}
