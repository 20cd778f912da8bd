//! `flexhil run`: one command for the whole process set.
//!
//! 1. load the scenario and make the run folder (`config.toml`, the children's logs, reports);
//! 2. start `recorder` (unless `--no-record`), `shadow` (with `--shadow`), `monitor` (with
//!    `--live`), `controller` and the driver (`plant-emulator`, or the scenario's or
//!    `--driver` command) in that order, each in its own process
//!    group with `PR_SET_PDEATHSIG` (they stop if the launcher dies), waiting for each one's
//!    `Ready` event before the next (the plant, the clock, comes last);
//! 3. supervise: a live status line, a failed child ends the run;
//! 4. stop in the reverse order with SIGINT (SIGKILL after a timeout), reap every child;
//! 5. remove the domain's shared memory and print the summary.
//!
//! The modules, in that order: `plan` (step 1: the options checked, the folder, the domain
//! claimed; the `Run` every later step reads), `spawn` (a child's command line,
//! its start and stop), `supervise` (steps 2–4), `events` (what the launcher hears while the
//! run goes), `outsiders` (processes it did not start), `logs` (what the children's logs
//! say), `outcome` ([`RunOutcome`]: faults, exit code), `summary` (its printing),
//! `stop_signals` (SIGTERM and SIGHUP); `request` (`flexhil run`'s options checked into
//! [`RunOptions`]) and `driver_command` (a `--driver` command line split into its words).
#![deny(missing_docs)]

pub mod driver_command;
mod events;
mod identity;
mod live;
mod logs;
mod outcome;
mod outsiders;
mod plan;
pub mod request;
mod spawn;
mod stop_signals;
mod summary;
mod supervise;
#[cfg(test)]
mod tests;
mod verdict;

pub use events::{EventCounts, FaultNote, FaultStep};
pub use outcome::{ChildEnd, Faults, Restart, RunOutcome};
pub use outsiders::Outsider;
pub use spawn::DEFAULT_LIVE;
pub use stop_signals::note_stop_signals;

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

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
    Config(#[from] flexhil_scenario::config::ConfigError),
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

/// Run the process set: check the options and prepare the run folder and the domain, start
/// and supervise the children, then clean the domain up.
pub fn run(o: &RunOptions) -> Result<RunOutcome, LaunchError> {
    let (run, node) = plan::prepare(o)?;
    let result = supervise::supervise(&run, node);
    clean_up(&run, result)
}

/// Whatever happened: remove what dead nodes left, and once none is alive the domain's own
/// files; note what is left and who keeps it. A run whose loop never ran leaves no run in
/// its folder (the logs stay, for the error's reason), so the folder can be used again.
fn clean_up(
    run: &plan::Run,
    result: Result<RunOutcome, LaunchError>,
) -> Result<RunOutcome, LaunchError> {
    let cleaned = flexhil_wire::domain::clean(&run.domain);
    if result.is_err() {
        use flexhil_rt::run_files::{CONFIG, FIGURES, REALTIME, RECORDER};
        for f in [CONFIG, FIGURES, RECORDER, REALTIME] {
            let _ = std::fs::remove_file(run.out.join(f));
        }
    }
    let mut outcome = result?;
    outcome.leftover_files = flexhil_wire::domain::files(&run.domain);
    outcome.left_with = cleaned.map(|c| c.live).unwrap_or_default();
    Ok(outcome)
}
