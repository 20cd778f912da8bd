//! What every process of the rig's set shares, whichever it is (`controller`, `recorder`,
//! `shadow`, `monitor`): its start from the command line ([`cli`]), its life from start to end
//! ([`run()`]: the flags, its loop, the domain cleaned after the last one; the polling loop of
//! those outside the real-time path, [`poll_until_stopped`]), what it is given
//! ([`ProcessArgs`]), its ports ([`ports`], opened by [`flexhil_wire::ports`]), the errors of its
//! loop ([`LoopError`]) and its reports ([`write_json`]). The processes themselves are the
//! modules `controller`, `recorder` and `shadow` of this crate, and
//! `crates/monitor`; the driver side (the clock master) is `crates/driver`'s host.
//! Timing model and fault policy: `docs/architecture.md`.
#![deny(missing_docs)]

pub mod cli;
mod run;

pub use flexhil_wire::ports;
pub use run::{poll_until_stopped, poll_until_stopped_with, run, ExitCoded, ProcessError};

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

/// What every process gets from its command line.
#[derive(Debug, Clone)]
pub struct ProcessArgs {
    /// The run's domain (iceoryx2 prefix `flexhil_<domain>_`).
    pub domain: String,
    /// The scenario.
    pub scenario: flexhil_scenario::config::Scenario,
    /// Where the process writes its reports (timing JSON, the recording).
    pub out: Option<PathBuf>,
    /// Stop after this long (s); `None`: until `stop` is set.
    pub duration_s: Option<f64>,
    /// Set by the Ctrl-C handler: finish the tick, clean up, return.
    pub stop: Arc<AtomicBool>,
    /// Started with `--no-rt`: the scenario's real-time options were not asked for (the
    /// launcher starts every process of a run so, or none).
    pub no_rt: bool,
    /// Whom the process hears: the run's processes (`--launcher-pid`), or anyone
    /// (`--standalone`); samples of any other process are counted and dropped.
    pub hearing: flexhil_wire::peers::Hearing,
    /// The error number of each real-time setting the OS refused at start: each is told as an
    /// `RtRefused` event before `Ready`.
    pub rt_refused_errno: Vec<u32>,
}

/// Errors of a process's loop: one variant per failing operation, each naming it.
#[derive(Debug, thiserror::Error)]
pub enum LoopError {
    /// The domain name is not allowed.
    #[error(transparent)]
    Domain(#[from] flexhil_wire::DomainError),
    /// A port of the contract could not be opened or used.
    #[error(transparent)]
    Port(#[from] flexhil_wire::ports::PortError),
    /// iceoryx2 refused an operation.
    #[error("{what}: {source}")]
    Ipc {
        /// What was being done, e.g. `opening service flexhil/sensor`.
        what: String,
        /// iceoryx2's error.
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// Writing a report or the recording failed.
    #[error("writing {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The recording failed.
    #[error("recording: {0}")]
    Recording(#[from] flexhil_runfolder::recording::RecordingError),
}

/// Wrap an iceoryx2 error with what was being done. Lazy: nothing is allocated unless the
/// error happens (the publish path calls it every tick).
pub fn ipc_err<E: std::error::Error + Send + Sync + 'static, W: Into<String>>(
    what: W,
) -> impl FnOnce(E) -> LoopError {
    move |e| LoopError::Ipc {
        what: what.into(),
        source: Box::new(e),
    }
}
/// Write a report as pretty JSON into `out` (if given).
pub fn write_json<T: serde::Serialize>(
    out: &Option<PathBuf>,
    name: &str,
    v: &T,
) -> Result<(), LoopError> {
    let Some(dir) = out else { return Ok(()) };
    let path = dir.join(name);
    let text = serde_json::to_string_pretty(v).expect("reports serialise");
    // whole or not at all: a full disk leaves no truncated report for a reader to trip on
    flexhil_rt::write_atomic(&path, text.as_bytes())
        .map_err(|source| LoopError::Io { path, source })
}
