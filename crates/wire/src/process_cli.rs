//! The flags every process of a run takes, a driver and the rig's own processes alike, and
//! the start-up they share (the `--out` folder, Ctrl-C, the real-time options): part of the
//! contract, since `flexhil run` starts a driver with the same flags as its own processes
//! (`docs/driver-contract.md`).

use flexhil_rt::RtOptions;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// The flags every process of a run takes, a driver and the rig's own processes alike
/// (`controller`, `recorder`, `shadow`, `monitor` flatten it with `#[command(flatten)]`):
/// `--domain D [--config F] [--out DIR] [--duration S] [--no-rt] [--rt-priority P]
/// [--strict-rt] [--launcher-pid P | --standalone]`.
#[derive(Debug, Clone, clap::Args)]
pub struct ProcessCli {
    /// The run's domain: every service lives under the iceoryx2 prefix `flexhil_<domain>_`.
    #[arg(long)]
    pub domain: String,
    /// Scenario file (default: config/default.toml of the working directory if there is one,
    /// else the built-in defaults, the same values; a line on stderr says which was used).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Folder for the process's reports (timing, and the recorder's recording).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Stop by itself after this long, s (default: run until SIGINT/SIGTERM).
    #[arg(long, allow_hyphen_values = true)]
    pub duration: Option<f64>,
    /// Ignore the scenario's real-time options (no SCHED_FIFO, mlockall, pinning, DMA latency).
    #[arg(long)]
    pub no_rt: bool,
    /// Override the SCHED_FIFO priority (1 to 99).
    #[arg(long)]
    pub rt_priority: Option<i32>,
    /// Fail when a real-time setting is refused, instead of warning.
    #[arg(long)]
    pub strict_rt: bool,
    /// Hear only processes this launcher started (`flexhil run` passes its pid).
    #[arg(long)]
    pub launcher_pid: Option<u32>,
    /// Started by hand, with no launcher: hear every process of the domain (a driver: the
    /// first controller that activates it, as `flexhil check-driver --probe`).
    #[arg(long)]
    pub standalone: bool,
}

/// What every process has once [`ProcessCli::start`] has set it up.
pub struct Started {
    /// Whom the process hears.
    pub hearing: crate::peers::Hearing,
    /// Set by the Ctrl-C/SIGTERM handler.
    pub stop: Arc<AtomicBool>,
    /// The real-time options applied; keep it alive for the process's life.
    pub guard: flexhil_rt::RtGuard,
}

impl ProcessCli {
    /// The flags' own checks: the domain's name, `--duration`, whom to hear.
    pub fn check(&self) -> Result<crate::peers::Hearing, StartError> {
        crate::domain_prefix(&self.domain)?;
        if let Some(d) = self.duration {
            flexhil_rt::check_run_s("--duration", d)?;
        }
        Ok(crate::peers::Hearing::from_args(
            self.launcher_pid,
            self.standalone,
        )?)
    }

    /// The start-up every process shares once its scenario is read: `--out` made
    /// (owner-only), the Ctrl-C/SIGTERM handler installed, the real-time options `rt` (the
    /// scenario's for this process, with `--rt-priority`, `--strict-rt`, `--no-rt` applied).
    pub fn start(
        &self,
        hearing: crate::peers::Hearing,
        rt: &RtOptions,
    ) -> Result<Started, StartError> {
        if let Some(dir) = &self.out {
            flexhil_rt::make_private_dir(dir).map_err(|source| StartError::Out {
                path: dir.clone(),
                source,
            })?;
        }
        let rt = rt
            .clone()
            .with_overrides(self.rt_priority, self.strict_rt, self.no_rt)?;
        let stop = Arc::new(AtomicBool::new(false));
        let s2 = stop.clone();
        ctrlc::set_handler(move || s2.store(true, Ordering::Relaxed))?;
        let guard = flexhil_rt::apply(&rt)?;
        Ok(Started {
            hearing,
            stop,
            guard,
        })
    }
}

/// Why a process of a run (a driver, the controller, the recorder, …) could not start.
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
        /// What is allowed (the words of the scenario's table of limits).
        allowed: String,
    },
    /// A key a driver honours is out of its range (the contract's row, `crate::keys`).
    #[error(transparent)]
    Key(#[from] crate::keys::KeyRefused),
    /// The control period is out of the rig's range.
    #[error(transparent)]
    Period(#[from] flexhil_rt::limits::BadPeriod),
    /// `--duration` is not a run length.
    #[error(transparent)]
    Duration(#[from] flexhil_rt::BadRunLength),
    /// `--rt-priority` is not a SCHED_FIFO priority.
    #[error(transparent)]
    Priority(#[from] flexhil_rt::BadPriority),
    /// The whole scenario was refused (the rig's processes read all of it, validated).
    #[error(transparent)]
    Scenario(Box<dyn std::error::Error + Send + Sync>),
    /// The `--out` folder could not be made.
    #[error("--out {path}: {source}")]
    Out {
        /// The folder.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The domain name was refused.
    #[error(transparent)]
    Domain(#[from] crate::DomainError),
    /// Whom to hear was not said (or said twice).
    #[error(transparent)]
    Hearing(#[from] crate::peers::HearingError),
    /// A real-time setting was refused in strict mode.
    #[error(transparent)]
    Rt(#[from] flexhil_rt::RtRefused),
    /// The Ctrl-C handler could not be installed.
    #[error("installing the Ctrl-C handler: {0}")]
    Signal(#[from] ctrlc::Error),
}

impl StartError {
    /// 2 for bad input (a flag, the scenario, the `--out` folder), 1 otherwise (a refused
    /// real-time setting, the signal handler).
    pub fn exit_code(&self) -> u8 {
        match self {
            StartError::Rt(_) | StartError::Signal(_) => 1,
            _ => 2,
        }
    }
}
