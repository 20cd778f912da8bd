//! The command line every process of the set shares, and its start-up: scenario, Ctrl-C,
//! real-time set-up.

use crate::ProcessArgs;
use flexhil_config::{ConfigError, Scenario};
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// `--domain D --config F [--out DIR] [--duration S] [--no-rt] [--rt-priority P] [--strict-rt]`
#[derive(Debug, Clone, clap::Args)]
pub struct ProcessCli {
    /// The run's domain: every service lives under the iceoryx2 prefix `flexhil_<domain>_`.
    #[arg(long)]
    pub domain: String,
    /// Scenario file (default: config/default.toml).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Folder for the reports (and the recording).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Stop by itself after this long, s (default: run until SIGINT/SIGTERM).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Ignore the scenario's real-time options (no SCHED_FIFO, mlockall, pinning, DMA latency).
    #[arg(long)]
    pub no_rt: bool,
    /// Override the SCHED_FIFO priority.
    #[arg(long)]
    pub rt_priority: Option<i32>,
    /// Fail when a real-time setting is refused, instead of warning.
    #[arg(long)]
    pub strict_rt: bool,
    /// Hear only processes this launcher started (`flexhil run` passes its pid).
    #[arg(long)]
    pub launcher_pid: Option<u32>,
    /// Started by hand, with no launcher: hear every process of the domain.
    #[arg(long)]
    pub standalone: bool,
}

use flexhil_rt::MAX_RUN_S as MAX_DURATION_S;

/// Which process is starting (selects its real-time options).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// `controller`.
    Controller,
    /// `recorder`.
    Recorder,
}

/// Why a process could not start.
#[derive(Debug, thiserror::Error)]
pub enum StartError {
    /// The scenario was refused (exit code 2).
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The domain name was refused (exit code 2).
    #[error(transparent)]
    Domain(#[from] flexhil_wire::DomainError),
    /// Whom to hear was not said, or said twice (exit code 2).
    #[error(transparent)]
    Hearing(#[from] flexhil_wire::peers::HearingError),
    /// A bad command-line value (exit code 2).
    #[error("{0}")]
    Usage(String),
    /// A real-time setting was refused in strict mode (exit code 1).
    #[error(transparent)]
    Rt(#[from] flexhil_rt::RtRefused),
    /// The Ctrl-C handler could not be installed (exit code 1).
    #[error("installing the Ctrl-C handler: {0}")]
    Signal(#[from] ctrlc::Error),
}

impl StartError {
    /// 2 for bad input, 1 otherwise.
    pub fn exit_code(&self) -> ExitCode {
        match self {
            StartError::Config(_)
            | StartError::Domain(_)
            | StartError::Hearing(_)
            | StartError::Usage(_) => ExitCode::from(2),
            _ => ExitCode::from(1),
        }
    }
}

/// Load the scenario, install the Ctrl-C/SIGTERM handler, apply the real-time options. Keep
/// the returned guard alive for the process's life.
pub fn prepare(
    cli: &ProcessCli,
    role: Role,
) -> Result<(ProcessArgs, flexhil_rt::RtGuard), StartError> {
    flexhil_wire::domain_prefix(&cli.domain)?;
    if let Some(d) = cli.duration {
        if !(d.is_finite() && d > 0.0 && d <= MAX_DURATION_S) {
            return Err(StartError::Usage(format!(
                "--duration {d}: allowed: a number of seconds > 0 and at most {MAX_DURATION_S:e}"
            )));
        }
    }
    let hearing = flexhil_wire::peers::Hearing::from_args(cli.launcher_pid, cli.standalone)?;
    let scenario = Scenario::load_or_default(cli.config.as_deref())?;
    let stop = Arc::new(AtomicBool::new(false));
    let s2 = stop.clone();
    ctrlc::set_handler(move || s2.store(true, Ordering::Relaxed))?;
    if let Some(dir) = &cli.out {
        flexhil_rt::make_private_dir(dir)
            .map_err(|e| StartError::Usage(format!("--out {}: {e}", dir.display())))?;
    }
    let rt = match role {
        Role::Controller => scenario.hil.controller_rt.clone(),
        Role::Recorder => scenario.hil.recorder_rt.clone(),
    }
    .with_overrides(cli.rt_priority, cli.strict_rt, cli.no_rt)
    .map_err(|e| StartError::Usage(e.to_string()))?;
    let guard = flexhil_rt::apply(&rt)?;
    Ok((
        ProcessArgs {
            domain: cli.domain.clone(),
            scenario,
            out: cli.out.clone(),
            duration_s: cli.duration,
            stop,
            no_rt: cli.no_rt,
            hearing,
            rt_refused_errno: guard.refused_errno(),
        },
        guard,
    ))
}
