//! The command line `flexhil run` gives a driver process, and its start-up (settings, Ctrl-C,
//! real-time options).
//!
//! `--domain D --config F --out DIR --duration S [--no-rt]` (`docs/driver-contract.md`). The
//! driver reads only what it needs from the scenario file: `timing.control_period_s`,
//! `[hil] activation_ticks`, `[hil.deadline]` and `[hil.plant_rt]`; the other keys belong to
//! the other processes and are ignored here (the launcher has validated the whole file).

use crate::host::DriverOptions;
use flexhil_deadline::DeadlinePolicy;
use flexhil_rt::RtOptions;
use serde::Deserialize;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// The arguments of a driver process.
#[derive(Debug, Clone, clap::Args)]
pub struct DriverCli {
    /// The run's domain: every service lives under the iceoryx2 prefix `flexhil_<domain>_`.
    #[arg(long)]
    pub domain: String,
    /// Scenario file (default: config/default.toml if present, else the built-in defaults).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Folder for the timing report.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Stop by itself after this long, s (default: run until SIGINT/SIGTERM).
    #[arg(long, allow_hyphen_values = true)]
    pub duration: Option<f64>,
    /// Ignore the scenario's real-time options.
    #[arg(long)]
    pub no_rt: bool,
    /// Override the SCHED_FIFO priority (1 to 99).
    #[arg(long)]
    pub rt_priority: Option<i32>,
    /// Fail when a real-time setting is refused, instead of warning.
    #[arg(long)]
    pub strict_rt: bool,
    /// A test bench: honour `InjectFault` requests (`flexhil fault inject`, the fault probes
    /// of `flexhil check-driver`) by faulting the drive as its hardware would.
    #[arg(long)]
    pub test_faults: bool,
    /// Hear only commands of processes this launcher started (`flexhil run` passes its pid).
    #[arg(long)]
    pub launcher_pid: Option<u32>,
    /// Started by hand, with no launcher: hear the first controller that activates the drive
    /// (`flexhil check-driver --probe`), whatever process it is.
    #[arg(long)]
    pub standalone: bool,
}

#[derive(clap::Parser)]
#[command(about = "A flexhil motor driver (docs/driver-contract.md)")]
struct ParseDriverCli {
    #[command(flatten)]
    driver: DriverCli,
}

impl DriverCli {
    /// The driver's arguments from the process's command line (exits with usage on error).
    pub fn from_args() -> Self {
        <ParseDriverCli as clap::Parser>::parse().driver
    }
}

/// What a driver takes from the scenario file.
#[derive(Debug, Clone, PartialEq, Deserialize, Default)]
#[serde(default)]
pub struct DriverSettings {
    /// `[timing]`.
    pub timing: TimingView,
    /// `[hil]`.
    pub hil: HilView,
    /// `[plant]`: the drive's torque limit.
    pub plant: PlantView,
    /// `[initial]`: where an emulating drive starts.
    pub initial: InitialView,
    /// `[contact]`: the surface an emulating drive presses on.
    pub contact: ContactView,
}

/// `[plant]` as a driver sees it.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(default)]
pub struct PlantView {
    /// Saturate each joint's torque at this, N·m (a real drive: at this or its own lower
    /// limit), and flag `TORQUE_SATURATED`.
    pub torque_limit_n_m: [f64; 2],
}

impl Default for PlantView {
    fn default() -> Self {
        PlantView {
            torque_limit_n_m: [20.0, 20.0],
        }
    }
}

/// `[initial]` as a driver sees it.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(default)]
pub struct InitialView {
    /// Joint 1's initial angle, rad (the arm starts on the surface there).
    pub theta1_rad: f64,
}

impl Default for InitialView {
    fn default() -> Self {
        InitialView { theta1_rad: 0.4 }
    }
}

/// `[contact]` as a driver sees it: the surface `a·X + b·Y = c`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(default)]
pub struct ContactView {
    /// `a`.
    pub a: f64,
    /// `b`.
    pub b: f64,
    /// `c`, m.
    pub c_m: f64,
}

impl Default for ContactView {
    fn default() -> Self {
        ContactView {
            a: 1.0,
            b: 1.0,
            c_m: 1.0,
        }
    }
}

impl ContactView {
    /// `(a, b, c)` scaled so that `a² + b² = 1` (`c` then the distance from the origin, m).
    pub fn normalised(&self) -> [f64; 3] {
        let n = self.a.hypot(self.b);
        if n > 0.0 && n.is_finite() {
            [self.a / n, self.b / n, self.c_m / n]
        } else {
            [1.0, 0.0, self.c_m]
        }
    }
}

/// `[timing]` as a driver sees it.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(default)]
pub struct TimingView {
    /// The cycle period, s.
    pub control_period_s: f64,
}

impl Default for TimingView {
    fn default() -> Self {
        TimingView {
            control_period_s: 1e-3,
        }
    }
}

/// `[hil]` as a driver sees it.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(default)]
pub struct HilView {
    /// Consecutive on-time commands before the drive activates.
    pub activation_ticks: u32,
    /// The deadline policy.
    pub deadline: DeadlinePolicy,
    /// The driver's real-time options.
    pub plant_rt: RtOptions,
    /// The controller's (`flexhil check-driver` plays the controller at its priority).
    pub controller_rt: RtOptions,
}

impl Default for HilView {
    fn default() -> Self {
        HilView {
            activation_ticks: DEFAULT_ACTIVATION_TICKS,
            deadline: DeadlinePolicy::default(),
            plant_rt: RtOptions::default(),
            // the scenario's default: SCHED_FIFO 70, mlockall
            controller_rt: RtOptions {
                fifo_priority: Some(70),
                mlockall: true,
                ..RtOptions::default()
            },
        }
    }
}

/// Consecutive on-time commands before a drive activates, by default (20 ms at 1 kHz).
pub const DEFAULT_ACTIVATION_TICKS: u32 = 20;

/// Why a driver could not start.
#[derive(Debug, thiserror::Error)]
pub enum StartError {
    /// The scenario file could not be read.
    #[error("reading {path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The scenario file is not valid TOML of the expected shape.
    #[error("{path}: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// The parser's message (key and line).
        message: String,
    },
    /// A value is out of range.
    #[error("{key} = {value}: allowed: {allowed}")]
    Range {
        /// The key or flag.
        key: &'static str,
        /// The value given.
        value: String,
        /// What is allowed.
        allowed: &'static str,
    },
    /// The domain name was refused.
    #[error(transparent)]
    Domain(#[from] flexhil_wire::DomainError),
    /// Whom to hear was not said (or said twice).
    #[error(transparent)]
    Hearing(#[from] flexhil_wire::peers::HearingError),
    /// A real-time setting was refused in strict mode.
    #[error(transparent)]
    Rt(#[from] flexhil_rt::RtRefused),
    /// The Ctrl-C handler could not be installed.
    #[error("installing the Ctrl-C handler: {0}")]
    Signal(#[from] ctrlc::Error),
}

impl StartError {
    /// 2 for bad input, 1 otherwise.
    pub fn exit_code(&self) -> ExitCode {
        match self {
            StartError::Rt(_) | StartError::Signal(_) => ExitCode::from(1),
            _ => ExitCode::from(2),
        }
    }
}

impl DriverSettings {
    /// The settings of a scenario file (`None`: `config/default.toml` if present, else the
    /// defaults), range-checked.
    pub fn load(path: Option<&Path>) -> Result<Self, StartError> {
        let path = match path {
            Some(p) => Some(p.to_path_buf()),
            None => Some(PathBuf::from("config/default.toml")).filter(|p| p.is_file()),
        };
        let s: DriverSettings = match &path {
            None => DriverSettings::default(),
            Some(p) => {
                let text = std::fs::read_to_string(p).map_err(|source| StartError::Read {
                    path: p.clone(),
                    source,
                })?;
                toml::from_str(&text).map_err(|e| StartError::Parse {
                    path: p.clone(),
                    message: e.to_string(),
                })?
            }
        };
        let period = s.timing.control_period_s;
        if !(period.is_finite() && (1e-5..=1.0).contains(&period)) {
            return Err(StartError::Range {
                key: "timing.control_period_s",
                value: period.to_string(),
                allowed: "10 µs to 1 s",
            });
        }
        if !(1..=100_000).contains(&s.hil.activation_ticks) {
            return Err(StartError::Range {
                key: "hil.activation_ticks",
                value: s.hil.activation_ticks.to_string(),
                allowed: "1 to 100000",
            });
        }
        if s.hil.deadline.hold_ticks > 100_000 {
            return Err(StartError::Range {
                key: "hil.deadline.hold_ticks",
                value: s.hil.deadline.hold_ticks.to_string(),
                allowed: "0 to 100000",
            });
        }
        Ok(s)
    }
}

/// The longest run a driver accepts, s (a year).
pub const MAX_DURATION_S: f64 = flexhil_rt::MAX_RUN_S;

/// Read the settings, install the Ctrl-C/SIGTERM handler, apply the real-time options. Keep
/// the returned guard alive for the process's life.
pub fn prepare(cli: &DriverCli) -> Result<(DriverOptions, flexhil_rt::RtGuard), StartError> {
    flexhil_wire::domain_prefix(&cli.domain)?;
    if let Some(d) = cli.duration {
        if !(d.is_finite() && d > 0.0 && d <= MAX_DURATION_S) {
            return Err(StartError::Range {
                key: "--duration",
                value: d.to_string(),
                allowed: "a number of seconds > 0 and at most 3.2e7",
            });
        }
    }
    let hearing = flexhil_wire::peers::Hearing::from_args(cli.launcher_pid, cli.standalone)?;
    let s = DriverSettings::load(cli.config.as_deref())?;
    if let Some(dir) = &cli.out {
        flexhil_rt::make_private_dir(dir).map_err(|source| StartError::Read {
            path: dir.clone(),
            source,
        })?;
    }
    let rt = s
        .hil
        .plant_rt
        .clone()
        .with_overrides(cli.rt_priority, cli.strict_rt, cli.no_rt)
        .map_err(|e| StartError::Range {
            key: "--rt-priority",
            value: e.0.to_string(),
            allowed: "1 to 99",
        })?;
    let stop = Arc::new(AtomicBool::new(false));
    let s2 = stop.clone();
    ctrlc::set_handler(move || s2.store(true, Ordering::Relaxed))?;
    let guard = flexhil_rt::apply(&rt)?;
    Ok((
        DriverOptions {
            domain: cli.domain.clone(),
            period_ns: (s.timing.control_period_s * 1e9).round() as u64,
            policy: s.hil.deadline,
            activation_ticks: s.hil.activation_ticks,
            duration_s: cli.duration,
            out: cli.out.clone(),
            stop,
            test_faults: cli.test_faults,
            hearing,
        },
        guard,
    ))
}
