//! `flexhil run`: one command for the whole process set.
//!
//! 1. load the scenario and make the run folder (`config.toml`, the children's logs, reports);
//! 2. start `recorder`, `controller` and the driver (`plant-emulator`, or the scenario's or
//!    `--driver` command) in that order, each in its own process
//!    group with `PR_SET_PDEATHSIG` (they stop if the launcher dies), waiting for each one's
//!    `Ready` event before the next (the plant, the clock, comes last);
//! 3. supervise: a live status line, a failed child ends the run;
//! 4. stop in the reverse order with SIGINT (SIGKILL after a timeout), reap every child;
//! 5. remove the domain's shared memory and print the summary.
#![deny(missing_docs)]

pub mod driver_command;
mod outsiders;
pub mod request;
pub use outsiders::Outsider;

use flexhil_config::Scenario;
use flexhil_figures::Figures;
use flexhil_hil::recorder::RecorderReport;
use flexhil_timing::TimingReport;
use flexhil_wire::peers::{Hearing, Peers};
use flexhil_wire::{service, EventKind, EventSample, SensorSample, Source, TelemetrySample};
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Options of one run.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Scenario file (`None`: the default).
    pub config: Option<PathBuf>,
    /// Run length, s (`None`: the scenario's).
    pub duration_s: Option<f64>,
    /// Run folder (`None`: a new folder under `runs/` named by the date and time).
    pub out: Option<PathBuf>,
    /// Domain (`None`: a fresh one from the pid and the clock).
    pub domain: Option<String>,
    /// Start the children with `--no-rt`.
    pub no_rt: bool,
    /// The driver command in the emulator's place (`None`: the scenario's `hil.driver`, and
    /// when that is empty `plant-emulator`).
    pub driver: Option<Vec<String>>,
    /// Where the sibling binaries are.
    pub bin_dir: PathBuf,
    /// Show the live status line.
    pub status_line: bool,
    /// Start the recorder (`false`: no `run.mcap`, for timing the loop without it).
    pub record: bool,
    /// Run the shadow plant beside the drive (`flexhil run --shadow`; also the scenario's
    /// `shadow.enabled`).
    pub shadow: bool,
    /// Serve the live view on this `ADDR:PORT` (`flexhil run --live`).
    pub live: Option<String>,
    /// With the live view: wait up to this long for a viewer to subscribe before the loop
    /// starts (`--live-wait S`), so that it sees the run from its first sample.
    pub live_wait_s: Option<f64>,
    /// Set by Ctrl-C.
    pub stop: Arc<AtomicBool>,
}

/// Why a run could not be done.
#[derive(Debug, thiserror::Error)]
pub enum LaunchError {
    /// Bad scenario (exit code 2).
    #[error(transparent)]
    Config(#[from] flexhil_config::ConfigError),
    /// Bad domain (exit code 2).
    #[error(transparent)]
    Domain(#[from] flexhil_wire::DomainError),
    /// The driver command's program is neither a file nor on the PATH (exit code 2).
    #[error(
        "--driver: the program `{0}` was not found (neither a file nor a command on the PATH)"
    )]
    DriverNotFound(String),
    /// A sibling binary is missing.
    #[error("{0} not found beside flexhil: build the whole workspace (`cargo build --release`)")]
    MissingBinary(PathBuf),
    /// The driver program cannot be started (exit code 2, nothing started).
    #[error(
        "{key} = {program:?}: {why}; allowed: a program on PATH or a path to an executable file"
    )]
    DriverProgram {
        /// `--driver` or `hil.driver`.
        key: &'static str,
        /// The program.
        program: String,
        /// `not found`, `not executable`.
        why: &'static str,
    },
    /// A child could not be started.
    #[error("starting {name}: {source}")]
    Spawn {
        /// The process, named by what it is (`driver (flexhil_c_drive)`).
        name: String,
        /// The cause.
        source: std::io::Error,
    },
    /// A child did not report ready: it exited first, or the timeout passed.
    #[error("{name} did not report ready {how} ({said})")]
    NotReady {
        /// The process, named by what it is (`driver (flexhil_c_drive)`).
        name: String,
        /// `within 15 s`, or `(it exited first, exit status: 2)`.
        how: String,
        /// What its log says: `last line of LOG: "…"`, or that it is empty.
        said: String,
    },
    /// The domain has live processes: another run uses it (exit code 2, nothing touched).
    #[error(
        "domain {domain} is in use by {}: pick another --domain, or stop that run first",
        nodes.iter().map(|n| n.to_string()).collect::<Vec<_>>().join(", ")
    )]
    DomainInUse {
        /// The domain.
        domain: String,
        /// Its live nodes.
        nodes: Vec<flexhil_wire::domain::LiveNode>,
    },
    /// The run folder holds an earlier run (exit code 2).
    #[error("{0}: holds an earlier run (config.toml exists): pass another --out or remove it")]
    RunFolderUsed(PathBuf),
    /// iceoryx2 refused.
    #[error(transparent)]
    Port(#[from] flexhil_wire::ports::PortError),
    /// The run folder cannot be made (exit code 2).
    #[error("--out {path}: cannot make the run folder: {source}")]
    OutDir {
        /// The folder.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A file of the run folder.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
}

impl LaunchError {
    /// 2 for bad input, 1 otherwise.
    pub fn exit_code(&self) -> u8 {
        match self {
            LaunchError::Config(_)
            | LaunchError::Domain(_)
            | LaunchError::OutDir { .. }
            | LaunchError::DriverProgram { .. }
            | LaunchError::DomainInUse { .. }
            | LaunchError::RunFolderUsed(_) => 2,
            _ => 1,
        }
    }
}

/// The processes, in start order: the driver, the clock, comes last. The shadow and the
/// monitor run only when asked for; like the recorder they are outside the loop.
const CHILDREN: [(&str, Source); 5] = [
    ("recorder", Source::Recorder),
    ("shadow", Source::Shadow),
    ("monitor", Source::Monitor),
    ("controller", Source::Controller),
    ("driver", Source::Plant),
];

/// Refuse a driver program that cannot be started: not found (on `PATH`, for a bare name),
/// or not an executable file.
fn check_program(key: &'static str, program: &str) -> Result<(), LaunchError> {
    use std::os::unix::fs::PermissionsExt;
    let candidates: Vec<PathBuf> = if program.contains('/') {
        vec![PathBuf::from(program)]
    } else {
        std::env::var_os("PATH")
            .map(|p| std::env::split_paths(&p).map(|d| d.join(program)).collect())
            .unwrap_or_default()
    };
    let err = |why| LaunchError::DriverProgram {
        key,
        program: program.to_string(),
        why,
    };
    let found = candidates
        .iter()
        .find(|p| p.is_file())
        .ok_or(err("not found"))?;
    let mode = std::fs::metadata(found)
        .map(|m| m.permissions().mode())
        .unwrap_or(0);
    if mode & 0o111 == 0 {
        return Err(err("not executable"));
    }
    Ok(())
}

/// The program and leading arguments of a child: the sibling binary, or for the driver the
/// configured command.
fn command_of(
    o: &RunOptions,
    name: &'static str,
    driver: &[String],
) -> Result<(PathBuf, Vec<String>), LaunchError> {
    if name == "driver" && !driver.is_empty() {
        let p = PathBuf::from(&driver[0]);
        return Ok((p, driver[1..].to_vec()));
    }
    let bin = if name == "driver" {
        "plant-emulator"
    } else {
        name
    };
    let exe = o.bin_dir.join(bin);
    if !exe.is_file() {
        return Err(LaunchError::MissingBinary(exe));
    }
    let mut lead = Vec::new();
    if name == "monitor" {
        lead.push("--listen".to_string());
        lead.push(o.live.clone().unwrap_or_else(|| DEFAULT_LIVE.to_string()));
        if let Some(w) = o.live_wait_s {
            lead.push("--wait-viewer".to_string());
            lead.push(w.to_string());
        }
    }
    Ok((exe, lead))
}

/// Where the live view listens unless told otherwise.
pub const DEFAULT_LIVE: &str = "127.0.0.1:8765";

/// The live view's URL: the address asked for, with the port the monitor reported (its
/// `Ready` event's value: the port it bound, which differs when port 0 was asked for).
fn live_address(asked: Option<&str>, port: f64) -> String {
    let asked = asked.unwrap_or(DEFAULT_LIVE);
    let host = asked.rsplit_once(':').map_or(asked, |(h, _)| h);
    if port >= 1.0 && port <= u16::MAX as f64 {
        format!("ws://{host}:{}", port as u16)
    } else {
        format!("ws://{asked}")
    }
}

/// Processes outside the loop: their death loses data or a view, never the loop.
fn outside_loop(name: &str) -> bool {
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
    /// Warnings the children wrote to their logs (a refused real-time setting, …).
    pub warnings: Vec<String>,
    /// The recording, read back after the run (`None`: no file).
    pub recording: Option<flexhil_recording::Integrity>,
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

/// Events of a run, by kind.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct EventCounts {
    /// `SafeAction` events.
    pub safe_actions: u64,
    /// `PlantSilent` events (the controller's watchdog).
    pub plant_silent: u64,
    /// `CommandRefused` events (non-finite commands).
    pub commands_refused: u64,
    /// `VersionMismatch` events.
    pub version_mismatches: u64,
    /// `DeadlineMiss` events.
    pub deadline_misses: u64,
    /// `Deactivated` events into the fault state (the drive's own fault, e.g. a numerical
    /// fault of the emulator).
    pub drive_faults: u64,
    /// CLOCK_MONOTONIC of every controller `Ready`, ns.
    pub controller_ready_ns: Vec<u64>,
    /// CLOCK_MONOTONIC of every take-over by a new controller (`Activated`, code 1), ns.
    pub takeover_ns: Vec<u64>,
    /// CLOCK_MONOTONIC of the driver's `Ready`, ns (the origin of the fault log's times).
    pub driver_ready_ns: Option<u64>,
    /// The drive's faults, resets and re-activations, in order.
    pub fault_log: Vec<FaultNote>,
    /// Ticks the driver skipped, from its samples: the growth of `tick` beyond that of `seq`
    /// between the first and the last sample the launcher saw (whatever the driver reports).
    pub skipped_from_ticks: u64,
}

/// One step of a drive's fault episode, as the launcher heard it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FaultNote {
    /// CLOCK_MONOTONIC, ns.
    pub t_ns: u64,
    /// What happened.
    pub what: FaultStep,
}

/// See [`FaultNote`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FaultStep {
    /// The drive faulted (torque off).
    Fault(flexhil_wire::Fault),
    /// A reset request cleared it (the drive inactive).
    Reset,
    /// The drive activated again after the reset.
    Reactivated,
}

impl EventCounts {
    fn see(&mut self, e: &EventSample) {
        match EventKind::from_code(e.kind) {
            Some(EventKind::SafeAction) => self.safe_actions += 1,
            Some(EventKind::PlantSilent) => self.plant_silent += 1,
            Some(EventKind::CommandRefused) => self.commands_refused += 1,
            Some(EventKind::VersionMismatch) => self.version_mismatches += 1,
            Some(EventKind::DeadlineMiss) => self.deadline_misses += 1,
            Some(EventKind::Deactivated) if e.code == flexhil_wire::DriveState::Fault as u32 => {
                self.drive_faults += 1
            }
            Some(EventKind::Ready) if e.source == Source::Controller as u32 => {
                self.controller_ready_ns.push(e.t_mono_ns)
            }
            Some(EventKind::Activated) if e.code == 1 => self.takeover_ns.push(e.t_mono_ns),
            Some(EventKind::Ready) if e.source == Source::Plant as u32 => {
                self.driver_ready_ns.get_or_insert(e.t_mono_ns);
            }
            Some(EventKind::DriveFault) if e.source == Source::Plant as u32 => {
                let code = flexhil_wire::FaultCode::from_code(e.code);
                self.note(
                    e.t_mono_ns,
                    FaultStep::Fault(flexhil_wire::Fault {
                        code: code.unwrap_or(flexhil_wire::FaultCode::Other),
                        detail: e.value as u32,
                    }),
                )
            }
            Some(EventKind::FaultReset) => self.note(e.t_mono_ns, FaultStep::Reset),
            Some(EventKind::Activated) if e.code == 2 => {
                self.note(e.t_mono_ns, FaultStep::Reactivated)
            }
            _ => {}
        }
    }

    fn note(&mut self, t_ns: u64, what: FaultStep) {
        self.fault_log.push(FaultNote { t_ns, what });
    }

    /// The fault log in plain words, one line per fault episode.
    pub fn fault_lines(&self) -> Vec<String> {
        let t0 = self.driver_ready_ns.unwrap_or(0);
        let at = |t: u64| format!("{:.3} s", t.saturating_sub(t0) as f64 * 1e-9);
        let mut lines: Vec<String> = Vec::new();
        for n in &self.fault_log {
            match n.what {
                FaultStep::Fault(f) => {
                    lines.push(format!("drive fault at {}: {f}; torque off", at(n.t_ns)))
                }
                FaultStep::Reset => match lines.last_mut() {
                    Some(l) => l.push_str(&format!("; reset at {}", at(n.t_ns))),
                    None => lines.push(format!("fault reset at {}", at(n.t_ns))),
                },
                FaultStep::Reactivated => {
                    if let Some(l) = lines.last_mut() {
                        l.push_str(&format!(", active again at {}", at(n.t_ns)));
                    }
                }
            }
        }
        if let (Some(l), Some(FaultStep::Fault(_))) =
            (lines.last_mut(), self.fault_log.last().map(|n| n.what))
        {
            l.push_str(" until the end of the run (never reset)");
        }
        lines
    }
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
            > 0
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
        let sensor_published = c("driver", "samples_published");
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
            safe_actions: c("driver", "safe_action_engagements").max(self.events.safe_actions),
            watchdog: c("controller", "watchdog_fired").max(self.events.plant_silent),
            commands_refused: c("driver", "commands_refused").max(self.events.commands_refused),
            commands_foreign: c("driver", "commands_foreign"),
            version_mismatches: (c("driver", "version_mismatches")
                + c("controller", "version_mismatches"))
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
            outsiders: self.outsiders.len() as u64,
            send_failures: c("driver", "send_failures") + c("controller", "send_failures"),
            receive_failures: c("driver", "receive_failures")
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
        }
    }

    /// The first excursion beyond the scenario's `[limits]` (from the recorder's figures):
    /// the run diverged.
    pub fn diverged(&self) -> Option<flexhil_figures::LimitExceeded> {
        self.figures.as_ref().and_then(|f| f.limit_exceeded)
    }

    /// The run's exit code: 0 clean, 1 a process failed (or shared memory was left),
    /// 3 completed with safety events, lost samples or beyond its `[limits]`.
    pub fn exit_code(&self) -> u8 {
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

fn fresh_domain() -> String {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.subsec_nanos())
        .unwrap_or(0);
    format!("run{}x{:x}", std::process::id(), nanos & 0xffffff)
}

#[allow(clippy::too_many_arguments)]
fn spawn(
    o: &RunOptions,
    name: &'static str,
    driver: &[String],
    domain: &str,
    config: &Path,
    out: &Path,
    limit_s: f64,
    restart: Option<&[String]>,
) -> Result<Child, LaunchError> {
    let (exe, lead) = command_of(o, name, driver)?;
    let log = out.join(format!("{name}.log"));
    // a restarted process appends to its predecessor's log
    let err = std::fs::OpenOptions::new()
        .create(true)
        .append(restart.is_some())
        .write(true)
        .truncate(restart.is_none())
        .open(&log)
        .map_err(|source| LaunchError::Io { path: log, source })?;
    let mut cmd = Command::new(&exe);
    cmd.args(&lead)
        .args(restart.unwrap_or_default())
        .args(["--domain", domain, "--config"])
        .arg(config)
        .arg("--out")
        .arg(out)
        // a dead-man's limit: a child never outlives a lost launcher by long
        .args(["--duration", &format!("{limit_s}")])
        // hear only the processes this launcher started
        .args(
            Hearing::Run {
                launcher_pid: std::process::id(),
            }
            .args(),
        )
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(err)
        .process_group(0);
    if o.no_rt {
        cmd.arg("--no-rt");
    }
    // SAFETY: prctl is async-signal-safe; it only asks for SIGTERM when the launcher dies.
    unsafe {
        cmd.pre_exec(|| {
            libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM);
            Ok(())
        });
    }
    cmd.spawn().map_err(|source| LaunchError::Spawn {
        name: what_is(name, driver),
        source,
    })
}

fn stop_child(c: &mut Child, timeout: Duration) -> (Option<ExitStatus>, bool) {
    if let Ok(Some(s)) = c.try_wait() {
        return (Some(s), false);
    }
    // SAFETY: signalling our own child by pid.
    unsafe { libc::kill(c.id() as i32, libc::SIGINT) };
    let t = Instant::now();
    while t.elapsed() < timeout {
        if let Ok(Some(s)) = c.try_wait() {
            return (Some(s), false);
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let _ = c.kill();
    (c.wait().ok(), true)
}

fn read_json<T: serde::de::DeserializeOwned>(p: &Path) -> Option<T> {
    serde_json::from_str(&std::fs::read_to_string(p).ok()?).ok()
}

impl RunOutcome {
    /// What the run's processes ignored of the processes the launcher did not start.
    fn ignored_from_outsiders(&self) -> Option<String> {
        let counter = |proc_is_controller: bool, name: &str| {
            self.timing
                .iter()
                .find(|r| (r.process == "controller") == proc_is_controller)
                .map(|r| r.counter(name))
                .unwrap_or(0)
        };
        let mut ignored = Vec::new();
        let commands = counter(false, "commands_outside_run");
        if commands > 0 {
            ignored.push(format!("{commands} commands by the drive"));
        }
        let samples = counter(true, "samples_outside_run");
        if samples > 0 {
            ignored.push(format!("{samples} sensor samples by the controller"));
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

/// The signal that asked the launcher to stop, when not Ctrl-C (set by [`note_stop_signals`]).
static STOP_SIGNAL: std::sync::atomic::AtomicI32 = std::sync::atomic::AtomicI32::new(0);
/// The run's stop flag, for the signal handler.
static STOP_FLAG: std::sync::OnceLock<Arc<AtomicBool>> = std::sync::OnceLock::new();

extern "C" fn on_stop_signal(sig: libc::c_int) {
    // async-signal-safe: two atomic stores
    STOP_SIGNAL.store(sig, Ordering::Relaxed);
    if let Some(s) = STOP_FLAG.get() {
        s.store(true, Ordering::Relaxed);
    }
}

/// SIGTERM and SIGHUP stop the run like Ctrl-C, and the summary names them: call after the
/// Ctrl-C handler is installed (`ctrlc` then keeps SIGINT).
pub fn note_stop_signals(stop: Arc<AtomicBool>) {
    let _ = STOP_FLAG.set(stop);
    for sig in [libc::SIGTERM, libc::SIGHUP] {
        // SAFETY: installing a handler that only stores to atomics.
        unsafe {
            let mut a: libc::sigaction = std::mem::zeroed();
            a.sa_sigaction = on_stop_signal as extern "C" fn(libc::c_int) as *const () as usize;
            libc::sigemptyset(&mut a.sa_mask);
            libc::sigaction(sig, &a, std::ptr::null_mut());
        }
    }
}

/// Run the process set.
pub fn run(o: &RunOptions) -> Result<RunOutcome, LaunchError> {
    let scenario = Scenario::load_or_default(o.config.as_deref())?;
    let duration = o.duration_s.unwrap_or(scenario.run.duration_s);
    let domain = o.domain.clone().unwrap_or_else(fresh_domain);
    flexhil_wire::domain_prefix(&domain)?;
    if let Some(out) = &o.out {
        if out.join("config.toml").exists() {
            return Err(LaunchError::RunFolderUsed(out.clone()));
        }
    }
    let driver = o
        .driver
        .clone()
        .unwrap_or_else(|| scenario.hil.driver.clone());
    if let Some(program) = driver.first() {
        let key = if o.driver.is_some() {
            "--driver"
        } else {
            "hil.driver"
        };
        check_program(key, program)?;
    }
    // by default a new folder named by the date and time (runs never collide); the folder
    // first (a bad --out creates nothing, not even the domain's files), owner-only
    let made = match &o.out {
        Some(out) => flexhil_rt::make_private_dir(out).map(|c| (out.clone(), c)),
        None => flexhil_runfolder::naming::new_dated_dir(Path::new("runs"))
            .map(|d| (d.clone(), Some(d))),
    };
    let (out, created) = made.map_err(|source| LaunchError::OutDir {
        path: o.out.clone().unwrap_or_else(|| PathBuf::from("runs")),
        source,
    })?;
    let node = match claim_domain(&domain) {
        Ok(n) => n,
        Err(e) => {
            // a refused run leaves nothing: the folder it made, what its own node left
            if let Some(top) = created {
                let _ = std::fs::remove_dir_all(top);
            }
            let _ = flexhil_wire::domain::clean(&domain);
            return Err(e);
        }
    };
    let cfg_path = out.join("config.toml");
    // --shadow is the scenario's key: every process of the run (and the run folder) sees it
    let mut scenario = scenario;
    scenario.shadow.enabled |= o.shadow;
    let shadow_on = scenario.shadow.enabled;
    std::fs::write(&cfg_path, scenario.to_toml()).map_err(|source| LaunchError::Io {
        path: cfg_path.clone(),
        source,
    })?;

    let rt = |r: &flexhil_rt::RtOptions| {
        if o.no_rt {
            flexhil_rt::RtOptions::default()
        } else {
            r.clone()
        }
    };
    let policy = Policy {
        shadow: shadow_on,
        period_s: scenario.timing.control_period_s,
        watchdog: Duration::from_millis(scenario.hil.watchdog_ms),
        restart: scenario.hil.restart.clone(),
        rt: vec![
            (
                "driver",
                driver.is_empty().then(|| rt(&scenario.hil.plant_rt)),
            ),
            ("controller", Some(rt(&scenario.hil.controller_rt))),
            ("recorder", Some(rt(&scenario.hil.recorder_rt))),
            // the model and the live view run on the default scheduler, asking for nothing
            ("shadow", Some(flexhil_rt::RtOptions::default())),
            ("monitor", Some(flexhil_rt::RtOptions::default())),
        ],
        expected_reports: [
            ("timing-controller.json", true),
            ("timing-driver.json", driver.is_empty()),
            (
                "weights.json",
                scenario.controller.kind == flexhil_config::ControllerKind::Rnn,
            ),
            ("recorder.json", o.record),
        ]
        .into_iter()
        .filter_map(|(f, expected)| expected.then_some(f))
        .collect(),
    };
    let result = supervise(
        o, node, &driver, &domain, &cfg_path, &out, duration, &policy,
    );
    // whatever happened: what dead nodes left, and once none is alive the domain's own files
    let cleaned = flexhil_wire::domain::clean(&domain);
    if result.is_err() {
        // the loop never ran: nothing here is a run (the logs stay, for the error's reason);
        // the folder can be used again
        for f in [
            "config.toml",
            "figures.json",
            "recorder.json",
            "realtime.json",
        ] {
            let _ = std::fs::remove_file(out.join(f));
        }
    }
    let mut outcome = result?;
    outcome.leftover_files = flexhil_wire::domain::files(&domain);
    outcome.left_with = cleaned.map(|c| c.live).unwrap_or_default();
    Ok(outcome)
}

/// Refuse a domain with live processes (before anything of the run is created); remove what
/// dead ones left; then hold the domain with the launcher's own node and look again, so that
/// of two launchers starting together on one domain neither proceeds unseen.
fn claim_domain(
    domain: &str,
) -> Result<iceoryx2::node::Node<iceoryx2::prelude::ipc::Service>, LaunchError> {
    let in_use = |nodes: Vec<flexhil_wire::domain::LiveNode>| LaunchError::DomainInUse {
        domain: domain.to_string(),
        nodes,
    };
    // another user's shared memory or iceoryx2 folder: refused before anything is touched
    flexhil_wire::domain::check_owner(domain)?;
    let live = flexhil_wire::domain::live_nodes(domain)?;
    if !live.is_empty() {
        return Err(in_use(live));
    }
    flexhil_wire::domain::clean(domain)?;
    let node = flexhil_wire::ports::node(domain, "launcher")?;
    let live = flexhil_wire::domain::live_nodes(domain)?;
    if !live.is_empty() {
        return Err(in_use(live));
    }
    Ok(node)
}

/// What the supervisor does about faults.
struct Policy {
    /// The shadow plant runs.
    shadow: bool,
    /// The control period, s.
    period_s: f64,
    /// The controller's watchdog period.
    watchdog: Duration,
    /// `[hil.restart]`.
    restart: flexhil_config::RestartSection,
    /// The real-time options each child was started with (`None`: a driver of its own
    /// making, which reads them or not).
    rt: Vec<(&'static str, Option<flexhil_rt::RtOptions>)>,
    /// The reports the run's processes write at the end (a missing one is said).
    expected_reports: Vec<&'static str>,
}

/// One restart of the controller.
#[derive(Debug, Clone, PartialEq)]
pub struct Restart {
    /// When the launcher saw it dead, s since the run's start.
    pub died_at_s: f64,
    /// It resumed from the weights checkpoint (else from the scenario's initial weights).
    pub from_checkpoint: bool,
    /// From its start to its `Ready`, ms.
    pub ready_ms: Option<f64>,
    /// From its start to the drive's take-over (`Activated`, code 1): back in closed loop, ms.
    pub back_in_loop_ms: Option<f64>,
    /// CLOCK_MONOTONIC at its start, ns.
    pub started_ns: u64,
}

/// Why a failed child failed: the last line of its log that says `error` (else its last
/// line), at most 300 characters; `None` for an empty log (then the run folder's file system
/// being full is said, when it is).
fn reason_of(log: &Path) -> Option<String> {
    let text = std::fs::read_to_string(log).unwrap_or_default();
    let line = text
        .lines()
        .rev()
        .find(|l| l.contains("error"))
        .or_else(|| text.lines().rev().find(|l| !l.trim().is_empty()))
        .map(|l| l.trim().chars().take(300).collect::<String>());
    match line {
        Some(l) => Some(l),
        None if log.parent().is_some_and(disk_full) => Some(format!(
            "its log {} is empty: the run folder's file system is full",
            log.display()
        )),
        None => None,
    }
}

/// The file system holding `dir` has no space left for an unprivileged writer.
fn disk_full(dir: &Path) -> bool {
    flexhil_rt::free_bytes(dir) == Some(0)
}

/// What a log says, for a message: its last non-empty line, or that it is empty.
fn log_said(log: &Path) -> String {
    let last = std::fs::read_to_string(log).ok().and_then(|t| {
        t.lines()
            .rev()
            .find(|l| !l.trim().is_empty())
            .map(String::from)
    });
    match last {
        Some(l) => format!("last line of {}: {l:?}", log.display()),
        None => format!("its log {} is empty: it wrote nothing", log.display()),
    }
}

/// A child named by what it is: the driver with its program (the emulator's or the user's
/// command), the others by name.
fn what_is(name: &str, driver: &[String]) -> String {
    match (name, driver.first()) {
        ("driver", Some(_)) => format!("driver ({})", driver.join(" ")),
        ("driver", None) => "driver (plant-emulator)".to_string(),
        _ => name.to_string(),
    }
}

/// The warnings in a child's log, prefixed with its name.
fn warnings_of(name: &str, log: &Path) -> Vec<String> {
    std::fs::read_to_string(log)
        .map(|t| {
            t.lines()
                .filter(|l| l.contains("warning"))
                .map(|l| {
                    let l = l.trim();
                    let l = l.strip_prefix(&format!("{name}: ")).unwrap_or(l);
                    format!("{name}: {}", l.strip_prefix("warning: ").unwrap_or(l))
                })
                .collect()
        })
        .unwrap_or_default()
}

#[allow(clippy::too_many_arguments)]
fn supervise(
    o: &RunOptions,
    node: iceoryx2::node::Node<iceoryx2::prelude::ipc::Service>,
    driver: &[String],
    domain: &str,
    cfg: &Path,
    out: &Path,
    duration: f64,
    policy: &Policy,
) -> Result<RunOutcome, LaunchError> {
    let watchdog = policy.watchdog;
    let mut restarts: Vec<Restart> = Vec::new();
    let events = flexhil_wire::ports::subscriber::<EventSample>(&node, service::EVENTS, 4096)?;
    let sensor = flexhil_wire::ports::subscriber::<SensorSample>(&node, service::SENSOR, 64)?;
    let telemetry =
        flexhil_wire::ports::subscriber::<TelemetrySample>(&node, service::TELEMETRY, 64)?;
    // who else is in the domain; only the run's own processes' events count
    let mut watch = outsiders::Watch::new(&node)?;
    let mut requesters: Vec<u32> = Vec::new();
    let mut peers = Peers::new(Hearing::Run {
        launcher_pid: std::process::id(),
    });
    let limit = duration + 30.0;
    if o.status_line {
        flexhil_rt::errln!("run {domain}: {duration} s, folder {}", out.display());
    }
    let mut children: Vec<(&'static str, Child)> = Vec::new();
    let mut counts = EventCounts::default();
    let mut ready_error = None;
    let mut live_url = None;
    for (name, source) in CHILDREN {
        if (name == "recorder" && !o.record)
            || (name == "shadow" && !policy.shadow)
            || (name == "monitor" && o.live.is_none())
        {
            continue;
        }
        match spawn(o, name, driver, domain, cfg, out, limit, None) {
            Ok(c) => children.push((name, c)),
            Err(e) => {
                ready_error = Some(e);
                break;
            }
        }
        let t = Instant::now();
        let mut ready = false;
        // a monitor told to wait for a viewer reports ready once one has subscribed
        let wait = Duration::from_secs(15)
            + match name {
                "monitor" => Duration::from_secs_f64(o.live_wait_s.unwrap_or(0.0)),
                _ => Duration::ZERO,
            };
        while t.elapsed() < wait && !o.stop.load(Ordering::Relaxed) {
            watch.scan();
            while let Some(e) = heard(&events, &mut peers, &mut requesters) {
                counts.see(&e);
                if e.source == source as u32 && e.kind == EventKind::Ready as u32 {
                    ready = true;
                    if source == Source::Monitor {
                        let url = live_address(o.live.as_deref(), e.value);
                        // printed at start: the user opens it in Foxglove while the run goes
                        println!(
                            "live view: {url} (Foxglove: Open connection, Foxglove WebSocket)"
                        );
                        live_url = Some(url);
                    }
                }
            }
            if ready
                || children
                    .last_mut()
                    .is_some_and(|c| c.1.try_wait().ok().flatten().is_some())
            {
                break;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        if !ready && !o.stop.load(Ordering::Relaxed) {
            let log = out.join(format!("{name}.log"));
            let exited = children
                .last_mut()
                .and_then(|c| c.1.try_wait().ok().flatten());
            // give a dying child the moment it needs to finish its log
            std::thread::sleep(Duration::from_millis(50));
            ready_error = Some(LaunchError::NotReady {
                name: what_is(name, driver),
                how: match exited {
                    Some(s) => format!("(it exited first, {s})"),
                    None => "within 15 s".to_string(),
                },
                said: log_said(&log),
            });
            break;
        }
    }
    let mut warnings = Vec::new();
    for (name, _) in &children {
        warnings.extend(warnings_of(name, &out.join(format!("{name}.log"))));
    }
    for w in &warnings {
        flexhil_rt::errln!("warning: {w}");
    }

    let bar = if o.status_line && ready_error.is_none() {
        let b = indicatif::ProgressBar::new_spinner();
        b.enable_steady_tick(Duration::from_millis(250));
        Some(b)
    } else {
        None
    };
    let t0 = Instant::now();
    let mut died_early: Vec<&'static str> = Vec::new();
    let mut recorder_lost = false;
    let mut observers_lost: Vec<&'static str> = Vec::new();
    let (mut ticks, mut e1, mut e2, mut force) = (0u64, 0.0f64, 0.0f64, 0.0f64);
    let (mut first_sample, mut last_sample) = (None::<(u64, u64)>, None::<(u64, u64)>);
    while ready_error.is_none()
        && !o.stop.load(Ordering::Relaxed)
        && t0.elapsed().as_secs_f64() < duration
    {
        std::thread::sleep(Duration::from_millis(50));
        watch.scan();
        while let Some(e) = heard(&events, &mut peers, &mut requesters) {
            counts.see(&e);
        }
        while let Ok(Some(s)) = sensor.receive() {
            ticks = s.seq + 1;
            first_sample.get_or_insert((s.seq, s.tick));
            last_sample = Some((s.seq, s.tick));
        }
        while let Ok(Some(t)) = telemetry.receive() {
            e1 = t.e_rad[0];
            e2 = t.e_rad[1];
            force = t.force_estimate_n;
        }
        for (name, c) in children.iter_mut() {
            if !died_early.contains(name) && c.try_wait().ok().flatten().is_some() {
                died_early.push(name);
            }
        }
        // a dead controller, with the restart policy on: start a new one from the checkpoint
        if died_early.contains(&"controller")
            && policy.restart.controller
            && restarts.len() < policy.restart.max_restarts as usize
        {
            let ckpt = out.join(flexhil_hil::checkpoint::FILE);
            let extra: Vec<String> = if ckpt.exists() {
                vec!["--load-weights".into(), ckpt.display().to_string()]
            } else {
                Vec::new()
            };
            let started_ns = flexhil_rt::now_ns();
            if let Ok(c) = spawn(
                o,
                "controller",
                driver,
                domain,
                cfg,
                out,
                limit,
                Some(&extra),
            ) {
                if let Some(slot) = children.iter_mut().find(|c| c.0 == "controller") {
                    slot.1 = c;
                }
                died_early.retain(|n| *n != "controller");
                restarts.push(Restart {
                    died_at_s: t0.elapsed().as_secs_f64(),
                    from_checkpoint: !extra.is_empty(),
                    ready_ms: None,
                    back_in_loop_ms: None,
                    started_ns,
                });
                let msg = format!(
                    "warning: the controller died at {:.1} s: restarted ({} of {}){}",
                    t0.elapsed().as_secs_f64(),
                    restarts.len(),
                    policy.restart.max_restarts,
                    if extra.is_empty() {
                        ""
                    } else {
                        " from its weights checkpoint"
                    }
                );
                match &bar {
                    Some(b) => b.println(&msg),
                    None => flexhil_rt::errln!("{msg}"),
                }
            }
        }
        // the shadow and the monitor are outside the loop too: the run goes on without them
        for n in ["shadow", "monitor"] {
            if died_early.contains(&n) && !observers_lost.contains(&n) {
                observers_lost.push(n);
                let msg = format!(
                    "warning: the {n} died at {:.1} s: the run goes on without it",
                    t0.elapsed().as_secs_f64()
                );
                match &bar {
                    Some(b) => b.println(&msg),
                    None => eprintln!("{msg}"),
                }
            }
        }
        // the recorder is not in the loop: without it the run goes on, its data lost
        if died_early.contains(&"recorder") && !recorder_lost {
            recorder_lost = true;
            let msg = format!(
                "warning: the recorder died at {:.1} s: the run goes on unrecorded",
                t0.elapsed().as_secs_f64()
            );
            match &bar {
                Some(b) => b.println(&msg),
                None => flexhil_rt::errln!("{msg}"),
            }
        }
        if died_early.iter().any(|n| !outside_loop(n)) {
            // let the survivors react as they would without a launcher (the drive's safe
            // action, the controller's watchdog) before they are stopped
            let t = Instant::now();
            while t.elapsed() < watchdog + Duration::from_millis(100) {
                while let Some(e) = heard(&events, &mut peers, &mut requesters) {
                    counts.see(&e);
                }
                std::thread::sleep(Duration::from_millis(10));
            }
            break;
        }
        if let Some(b) = &bar {
            b.set_message(format!(
                "{:6.1} s / {duration:.0} s   ticks {ticks:>7}   misses {:>4}   safe {:>3}   f_n {force:7.3} N   e1 {e1:+.2e} rad   e2 {e2:+.2e} rad",
                t0.elapsed().as_secs_f64(),
                counts.deadline_misses,
                counts.safe_actions
            ));
        }
    }
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let interrupted = o.stop.load(Ordering::Relaxed);
    // stop the clock first, then the controller, then the recorder (it drains what is left)
    let mut ends = Vec::new();
    for (name, mut c) in children.into_iter().rev() {
        let (status, killed) = stop_child(&mut c, Duration::from_secs(5));
        ends.push(ChildEnd {
            name,
            what: what_is(name, driver),
            status,
            killed,
            died_early: died_early.contains(&name),
            reason: None,
        });
    }
    // a child that failed says why in its log: its last error line goes into the summary
    for e in &mut ends {
        if e.killed || e.died_early || !e.status.is_some_and(|s| s.success()) {
            e.reason = reason_of(&out.join(format!("{}.log", e.name)));
        }
    }
    while let Some(e) = heard(&events, &mut peers, &mut requesters) {
        counts.see(&e);
    }
    watch.scan();
    let (outsiders, observers) = (watch.publishers(), watch.observers());
    // an outsider that only sent operator requests on the events service is an operator
    let (operators, outsiders): (Vec<Outsider>, Vec<Outsider>) =
        outsiders.into_iter().partition(|o| {
            requesters.contains(&o.pid) && o.published.iter().all(|s| *s == service::EVENTS)
        });
    drop((events, sensor, telemetry, watch, node));
    if let (Some((s0, k0)), Some((s1, k1))) = (first_sample, last_sample) {
        counts.skipped_from_ticks = k1.saturating_sub(k0).saturating_sub(s1.saturating_sub(s0));
    }
    if let Some(e) = ready_error {
        return Err(e);
    }
    for r in &mut restarts {
        let after = |ts: &[u64]| {
            ts.iter()
                .find(|&&t| t > r.started_ns)
                .map(|t| (t - r.started_ns) as f64 * 1e-6)
        };
        r.ready_ms = after(&counts.controller_ready_ns);
        r.back_in_loop_ms = after(&counts.takeover_ns);
    }
    for e in &ends {
        warnings.extend(
            warnings_of(e.name, &out.join(format!("{}.log", e.name)))
                .into_iter()
                .filter(|w| !warnings.contains(w))
                .collect::<Vec<_>>(),
        );
    }
    // what each process asked for and got, from its log's warnings
    let realtime: Vec<flexhil_rt::RtStatus> = ends
        .iter()
        .map(|e| {
            match policy
                .rt
                .iter()
                .find(|(n, _)| *n == e.name)
                .and_then(|r| r.1.as_ref())
            {
                Some(opts) => {
                    let log = std::fs::read_to_string(out.join(format!("{}.log", e.name)))
                        .unwrap_or_default();
                    flexhil_rt::RtStatus::from_log(e.name, opts, &log)
                }
                None => flexhil_rt::RtStatus::unknown(e.name),
            }
        })
        .collect();
    let rt_path = out.join("realtime.json");
    std::fs::write(
        &rt_path,
        serde_json::to_string_pretty(&realtime).expect("statuses serialise"),
    )
    .map_err(|source| LaunchError::Io {
        path: rt_path,
        source,
    })?;
    // a recording the recorder did not finish: save what is readable
    let mcap = out.join("run.mcap");
    let mut recording = flexhil_recording::inspect(&mcap).ok();
    let mut recovered = None;
    let mut recovery_failed = None;
    if recording.as_ref().is_some_and(|i| !i.complete) {
        let fixed = out.join("run.recovered.mcap");
        match flexhil_recording::recover(&mcap, &fixed) {
            Ok(i) => {
                recording = Some(i);
                recovered = Some(fixed);
            }
            Err(e) => recovery_failed = Some(e.to_string()),
        }
    }
    let missing_reports: Vec<&'static str> = policy
        .expected_reports
        .iter()
        .copied()
        .filter(|f| read_json::<serde_json::Value>(&out.join(f)).is_none())
        .collect();
    let disk_full = disk_full(out);
    // the recording holds every sample: its ticks say what the launcher's own look missed
    // (`flexhil report` counts from the same samples)
    let readable = recovered.clone().unwrap_or_else(|| mcap.clone());
    if let Ok(Some((a, b))) =
        flexhil_recording::first_and_last::<SensorSample>(&readable, service::SENSOR)
    {
        let gaps = (b.tick.saturating_sub(a.tick)).saturating_sub(b.seq.saturating_sub(a.seq));
        counts.skipped_from_ticks = counts.skipped_from_ticks.max(gaps);
    }
    let timing = ["driver", "controller"]
        .iter()
        .filter_map(|n| read_json::<TimingReport>(&out.join(format!("timing-{n}.json"))))
        .collect();
    Ok(RunOutcome {
        domain: domain.to_string(),
        out: out.to_path_buf(),
        children: ends,
        timing,
        recorder: read_json(&out.join("recorder.json")),
        shadow: read_json(&out.join("shadow.json")),
        live_url,
        figures: read_json(&out.join("figures.json")),
        recorded: o.record,
        leftover_files: Vec::new(),
        interrupted,
        stop_signal: STOP_SIGNAL.load(Ordering::Relaxed),
        restarts,
        period_s: policy.period_s,
        events: counts,
        warnings,
        recording,
        recovered,
        realtime,
        outsiders,
        operators,
        observers,
        left_with: Vec::new(),
        recovery_failed,
        missing_reports,
        disk_full,
        driver_told_faults: told_faults(&out.join("driver.log")),
    })
}

/// A log with a line naming a fault.
fn told_faults(log: &Path) -> bool {
    std::fs::read_to_string(log)
        .is_ok_and(|t| t.lines().any(|l| l.to_ascii_lowercase().contains("fault")))
}

/// The next event from a process of the run (others are skipped: a process the launcher did
/// not start cannot fake a child's `Ready` or a fault).
fn heard(
    events: &iceoryx2::port::subscriber::Subscriber<
        iceoryx2::prelude::ipc::Service,
        EventSample,
        (),
    >,
    peers: &mut Peers,
    requesters: &mut Vec<u32>,
) -> Option<EventSample> {
    while let Ok(Some(e)) = events.receive() {
        if peers.hears(e.origin().value()) {
            return Some(*e);
        }
        if e.is_request() {
            let pid = flexhil_wire::peers::pid_of(e.origin().value());
            if !requesters.contains(&pid) {
                requesters.push(pid);
            }
            return Some(*e);
        }
    }
    None
}

impl std::fmt::Display for RunOutcome {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(f, "run {} in {}", self.domain, self.out.display())?;
        let faults = self.faults();
        let code = self.exit_code();
        let verdict = match code {
            0 => "clean",
            1 => "a process failed",
            _ => "completed with faults",
        };
        let early = match (self.interrupted, self.stop_signal) {
            (false, _) => "",
            (true, libc::SIGTERM) => ", stopped early by SIGTERM (a request to terminate)",
            (true, libc::SIGHUP) => ", stopped early by SIGHUP (its terminal went away)",
            (true, _) => ", stopped early by Ctrl-C",
        };
        writeln!(f, "result: {verdict} (exit code {code}){early}")?;
        let mut fault_lines = Vec::new();
        if let Some(x) = self.diverged() {
            fault_lines.push(format!("the run diverged: {x}"));
        }
        for c in &self.children {
            let why = c
                .reason
                .as_deref()
                .map(|r| format!(": {r}"))
                .unwrap_or_default();
            if c.died_early || c.killed {
                fault_lines.push(format!("{} ended before it was asked to stop{why}", c.what));
            } else if let Some(s) = c.status.filter(|s| !s.success()) {
                fault_lines.push(format!("{} failed as it stopped ({s}){why}", c.what));
            }
        }
        for (n, what) in [
            (
                faults.safe_actions,
                "safe-action engagements (commands late past the hold: zero torque or the last command, per hil.deadline.safe_action)",
            ),
            (
                faults.watchdog,
                "controller watchdog firings (the driver fell silent)",
            ),
            (
                faults.commands_refused,
                "commands refused (NaN or infinite torque)",
            ),
            (
                faults.commands_foreign,
                "commands from a second controller of the run, ignored",
            ),
            (
                faults.version_mismatches,
                "samples of another wire version, dropped",
            ),
            (faults.lost_samples, "samples lost by the recorder"),
            (
                faults.send_failures,
                "iceoryx2 sends failed (events, telemetry, ground truth or doorbell rings lost)",
            ),
            (faults.receive_failures, "iceoryx2 receives failed"),
            (
                faults.drive_faults,
                if self.driver_told_faults {
                    "drive faults (torque off; the driver's account is in driver.log)"
                } else {
                    "drive faults (torque off; driver.log says nothing of them: their codes are below and in run.mcap's events)"
                },
            ),
        ] {
            if n > 0 {
                fault_lines.push(format!("{n} {what}"));
            }
        }
        fault_lines.extend(self.events.fault_lines());
        for o in &self.outsiders {
            let on: Vec<&str> = o.published.iter().copied().collect();
            fault_lines.push(format!(
                "a process the run did not start published on {}: {}",
                on.join(", "),
                o.name()
            ));
        }
        if !self.outsiders.is_empty() {
            fault_lines.extend(self.ignored_from_outsiders());
        }
        for r in &self.restarts {
            let ms = |x: Option<f64>| x.map_or("never".to_string(), |v| format!("{v:.0} ms"));
            fault_lines.push(format!(
                "the controller died at {:.1} s and was restarted{}: ready after {}, back in closed loop {} after its start",
                r.died_at_s,
                if r.from_checkpoint { " from its weights checkpoint" } else { "" },
                ms(r.ready_ms),
                ms(r.back_in_loop_ms)
            ));
        }
        if let Some(s) = &self.shadow {
            fault_lines.extend(s.faults());
        }
        if let Some(p) = &self.recovered {
            let i = self.recording.as_ref();
            let last = i
                .and_then(|i| i.last_log_time_ns)
                .map(|t| format!(", the last of {}", flexhil_runfolder::naming::utc_label(t)))
                .unwrap_or_default();
            fault_lines.push(format!(
                "the recording was cut short; its {} readable messages{last} are in {}",
                i.map(|i| i.total()).unwrap_or(0),
                p.display(),
            ));
        }
        if let Some(why) = self
            .recorder
            .as_ref()
            .and_then(|r| r.stopped_recording.as_ref())
        {
            fault_lines.push(format!("recording stopped early: {why}"));
        }
        if let Some(e) = &self.recovery_failed {
            fault_lines.push(format!(
                "the recording was cut short and saving its readable part failed ({e}); \
                 report, replay and export read what is readable of run.mcap"
            ));
        }
        if !self.missing_reports.is_empty() {
            fault_lines.push(format!(
                "reports missing or incomplete: {}{}",
                self.missing_reports.join(", "),
                if self.disk_full {
                    " (the run folder's file system is full)"
                } else {
                    " (see the processes' logs)"
                }
            ));
        }
        if !fault_lines.is_empty() {
            writeln!(f, "faults:")?;
            for l in &fault_lines {
                writeln!(f, "  - {l}")?;
            }
        }
        for w in &self.warnings {
            writeln!(f, "warning: {w}")?;
        }
        for r in &self.realtime {
            writeln!(f, "real time, {r}")?;
        }
        for o in &self.operators {
            writeln!(f, "operator: {} sent requests to the driver", o.name())?;
        }
        for o in &self.observers {
            let on: Vec<&str> = o.subscribed.iter().copied().collect();
            writeln!(
                f,
                "observer: {} listened on {} (no effect on the run)",
                o.name(),
                on.join(", ")
            )?;
        }
        writeln!(
            f,
            "deadline misses {} (held, not faults by themselves), skipped ticks {}",
            faults.deadline_misses, faults.skipped_ticks
        )?;
        for c in &self.children {
            let how = match (&c.status, c.killed, c.died_early) {
                (_, true, _) => "killed after the stop timeout".to_string(),
                (Some(s), _, true) => format!("ended early: {s}"),
                (Some(s), _, _) => format!("{s}"),
                (None, _, _) => "not reaped".to_string(),
            };
            writeln!(f, "  {:<15} {how}", c.what)?;
        }
        match &self.figures {
            Some(fig) => writeln!(f, "{fig}")?,
            // the recorder writes none without ground truth (a real drive)
            None if self.recorder.as_ref().is_some_and(|r| {
                r.streams
                    .iter()
                    .any(|s| s.topic == flexhil_wire::service::TRUTH && s.received == 0)
            }) =>
            {
                writeln!(
                f,
                    "figures of merit: none (the driver published no ground truth, as a real drive does not); its sensor samples are in run.mcap (flexhil report)"
                )?
            }
            None => {}
        }
        for t in &self.timing {
            writeln!(
                f,
                "{}: {} ticks, {} deadline misses, {} skipped ticks",
                t.process, t.ticks, t.deadline_misses, t.skipped_ticks
            )?;
            // one unit per table: every column in µs
            writeln!(
                f,
                "  {:<22} {:>7} {:>7} {:>7} {:>7} {:>7} {:>7} {:>8}   over budget",
                "µs", "min", "mean", "sd", "p50", "p99", "p99.9", "max"
            )?;
            for s in &t.series {
                let over = match s.budget_ns {
                    Some(b) => format!(
                        "{} > {:.0} µs, worst at {:.3} s",
                        s.over_budget,
                        b as f64 * 1e-3,
                        s.worst_index as f64 * self.period_s
                    ),
                    None => String::new(),
                };
                let [min, mean, sd, p50, p99, p999, max] = s.row_us();
                let line = format!(
                    "  {:<22} {min:>7.1} {mean:>7.1} {sd:>7.1} {p50:>7.1} {p99:>7.1} {p999:>7.1} {max:>8.1}   {over}",
                    s.name.trim_end_matches("_ns"),
                );
                writeln!(f, "{}", line.trim_end())?;
            }
        }
        if let Some(r) = &self.recorder {
            let n = |t: &str| r.stream(t).map(|s| s.received).unwrap_or(0);
            writeln!(
                f,
                "recorder: {} sensor, {} command, {} truth samples, {} lost; {}",
                n(service::SENSOR),
                n(service::COMMAND),
                n(service::TRUTH),
                r.total_gaps,
                self.out.join("run.mcap").display()
            )?;
        }
        if let Some(s) = &self.shadow {
            write!(f, "{s}")?;
        }
        if let Some(u) = &self.live_url {
            writeln!(f, "live view was served on {u}")?;
        }
        if !self.leftover_files.is_empty() && !self.left_with.is_empty() {
            let who: Vec<String> = self.left_with.iter().map(|n| n.to_string()).collect();
            writeln!(
                f,
                "note: {} files of domain {} stay while {} {}; they go when {} (or \
                 `flexhil clean --domain {}` after)",
                self.leftover_files.len(),
                self.domain,
                who.join(", "),
                if who.len() == 1 {
                    "keeps it open"
                } else {
                    "keep it open"
                },
                if who.len() == 1 {
                    "it leaves"
                } else {
                    "they leave"
                },
                self.domain
            )?;
        } else if !self.leftover_files.is_empty() {
            writeln!(f, "warning: shared memory left: {:?}", self.leftover_files)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn outcome(timing: Vec<TimingReport>) -> RunOutcome {
        RunOutcome {
            domain: "d".into(),
            out: PathBuf::from("/tmp/x"),
            children: Vec::new(),
            timing,
            recorder: None,
            figures: None,
            leftover_files: Vec::new(),
            interrupted: false,
            stop_signal: 0,
            restarts: Vec::new(),
            period_s: 1e-3,
            events: EventCounts::default(),
            warnings: Vec::new(),
            recording: None,
            recovered: None,
            recorded: false,
            outsiders: Vec::new(),
            operators: Vec::new(),
            observers: Vec::new(),
            left_with: Vec::new(),
            recovery_failed: None,
            missing_reports: Vec::new(),
            disk_full: false,
            driver_told_faults: false,
            realtime: Vec::new(),
            shadow: None,
            live_url: None,
        }
    }

    #[test]
    fn failed_sends_and_receives_are_faults_of_the_run_and_said() {
        assert_eq!(outcome(Vec::new()).exit_code(), 0);
        let mut c = TimingReport::new("controller", &[]);
        c.counters = vec![("send_failures".into(), 4), ("receive_failures".into(), 2)];
        let mut d = TimingReport::new("plant-emulator", &[]);
        d.counters = vec![("send_failures".into(), 1)];
        let o = outcome(vec![d, c]);
        let f = o.faults();
        assert_eq!((f.send_failures, f.receive_failures), (5, 2));
        assert_eq!(o.exit_code(), 3);
        let text = o.to_string();
        assert!(text.contains("  - 5 iceoryx2 sends failed"), "{text}");
        assert!(text.contains("  - 2 iceoryx2 receives failed"), "{text}");
    }

    #[test]
    fn a_drive_fault_points_to_driver_log_only_when_the_driver_wrote_of_it() {
        let mut o = outcome(Vec::new());
        o.events.drive_faults = 1;
        let text = o.to_string();
        assert!(
            text.contains("1 drive faults (torque off; driver.log says nothing of them"),
            "{text}"
        );
        assert!(!text.contains("in driver.log"), "{text}");
        o.driver_told_faults = true;
        let text = o.to_string();
        assert!(
            text.contains("1 drive faults (torque off; the driver's account is in driver.log)"),
            "{text}"
        );
    }

    #[test]
    fn a_run_without_ground_truth_says_it_has_no_figures_rather_than_zeros() {
        let mut o = outcome(Vec::new());
        o.recorder = Some(RecorderReport {
            streams: vec![flexhil_hil::recorder::StreamCount {
                topic: service::TRUTH.into(),
                ..Default::default()
            }],
            ..Default::default()
        });
        let text = o.to_string();
        assert!(
            text.contains("figures of merit: none (the driver published no ground truth"),
            "{text}"
        );
        assert!(!text.contains("max |e1|"), "{text}");
    }

    #[test]
    fn files_kept_by_an_observer_are_no_failure_but_a_leak_is() {
        let mut o = outcome(Vec::new());
        o.leftover_files = vec![PathBuf::from("/dev/shm/flexhil_d_x")];
        assert_eq!(o.exit_code(), 1, "a leak");
        o.left_with = vec![flexhil_wire::domain::LiveNode {
            pid: 42,
            name: "watcher".into(),
            executable: "python3".into(),
        }];
        assert_eq!(o.exit_code(), 0);
        assert!(o.to_string().contains("stay while pid 42 (python3"), "{o}");
    }
}
