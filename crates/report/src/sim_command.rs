//! `flexhil sim`: the scenario offline, into a run folder (`--out`, [`flexhil_sim::run_folder::write_offline`])
//! or not (the summary, the figures and `--csv`: [`flexhil_sim::offline`]), and the verdict of
//! either.

use flexhil_runfolder::{files, RunFolderError};
use flexhil_scenario::config::{ConfigError, Scenario};
use flexhil_sim::offline::{OfflineError, OfflineOptions, RunFault};
use flexhil_sim::run_folder::WriteOfflineError;
use std::path::{Path, PathBuf};

/// `flexhil sim`'s flags.
#[derive(Debug, Clone, Default)]
pub struct SimRequest {
    /// `--config` (default: `config/default.toml`).
    pub config: Option<PathBuf>,
    /// `--duration`, s (default: the scenario's `run.duration_s`).
    pub duration_s: Option<f64>,
    /// `--csv`.
    pub csv: Option<PathBuf>,
    /// `--out`: a run folder.
    pub out: Option<PathBuf>,
    /// `--load-weights`.
    pub load_weights: Option<PathBuf>,
    /// `--save-weights`.
    pub save_weights: Option<PathBuf>,
}

/// Why `flexhil sim` could not run.
#[derive(Debug, thiserror::Error)]
pub enum SimCommandError {
    /// The scenario was refused (exit code 2).
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// `--duration` is not a run length (exit code 2).
    #[error(transparent)]
    Duration(#[from] flexhil_rt::BadRunLength),
    /// The run folder could not be written (exit code 2 if it holds a run, else 1).
    #[error(transparent)]
    Folder(#[from] RunFolderError),
    /// The offline run into its folder failed (exit code 2 if the folder holds a run, else 1).
    #[error(transparent)]
    Written(#[from] flexhil_sim::run_folder::WriteOfflineError),
    /// The run without a folder failed (exit code 1).
    #[error(transparent)]
    Offline(#[from] OfflineError),
    /// `--save-weights` could not be written (exit code 1).
    #[error("writing {path}: {source}")]
    SaveWeights {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
}

impl SimCommandError {
    /// 2 for bad input (the scenario, `--duration`, a used `--out`), 1 otherwise.
    pub fn exit_code(&self) -> u8 {
        match self {
            SimCommandError::Config(_)
            | SimCommandError::Duration(_)
            | SimCommandError::Folder(RunFolderError::Used { .. })
            | SimCommandError::Written(WriteOfflineError::Folder(RunFolderError::Used {
                ..
            })) => 2,
            _ => 1,
        }
    }
}

/// What `flexhil sim` ran.
#[derive(Debug, Clone)]
pub enum SimOutcome {
    /// Into the run folder `dir`.
    Folder {
        /// The run.
        run: flexhil_sim::run_folder::OfflineRun,
        /// Its folder.
        dir: PathBuf,
    },
    /// Without a folder.
    Offline(flexhil_sim::offline::OfflineRun),
}

impl std::fmt::Display for SimOutcome {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SimOutcome::Folder { run, dir } => write!(
                f,
                "{}\n{}\nrun folder {}",
                run.summary,
                run.figures,
                dir.display()
            ),
            SimOutcome::Offline(run) => write!(f, "{run}"),
        }
    }
}

impl flexhil_rt::Outcome for SimOutcome {
    /// 0, or the fault's code (3) if the run is no figure of merit.
    fn exit_code(&self) -> u8 {
        self.verdict().map_or_else(|f| f.exit_code(), |()| 0)
    }

    /// The run on stdout; its fault, if any, on stderr.
    fn print(
        &self,
        stdout: &mut dyn std::io::Write,
        stderr: &mut dyn std::io::Write,
    ) -> std::io::Result<()> {
        writeln!(stdout, "{self}")?;
        match self.verdict() {
            Err(fault) => writeln!(stderr, "error: {fault}"),
            Ok(()) => Ok(()),
        }
    }
}

impl SimOutcome {
    /// The run's verdict: a fault (exit code 3) if it is no figure of merit.
    pub fn verdict(&self) -> Result<(), RunFault> {
        match self {
            SimOutcome::Folder { run, .. } => {
                flexhil_sim::offline::verdict(&run.summary, &run.figures)
            }
            SimOutcome::Offline(run) => run.verdict(),
        }
    }
}

/// Run `flexhil sim` as `r` says; `progress(done, total)` (ticks) as the run folder is
/// written.
pub fn sim(r: &SimRequest, progress: impl FnMut(u64, u64)) -> Result<SimOutcome, SimCommandError> {
    let s = Scenario::load_or_default(r.config.as_deref())?;
    let duration_s = match r.duration_s {
        Some(d) => flexhil_rt::check_run_s("--duration", d)?,
        None => s.run.duration_s,
    };
    let Some(dir) = &r.out else {
        let o = OfflineOptions {
            scenario: &s,
            duration_s,
            csv: r.csv.as_deref(),
            load_weights: r.load_weights.as_deref(),
            save_weights: r.save_weights.as_deref(),
        };
        return Ok(SimOutcome::Offline(flexhil_sim::offline::run(&o)?));
    };
    let run = flexhil_sim::run_folder::write_offline(
        &s,
        duration_s,
        dir,
        r.load_weights.as_deref(),
        progress,
    )?;
    if let Some(p) = &r.save_weights {
        copy_weights(&dir.join(files::WEIGHTS), p)?;
    }
    Ok(SimOutcome::Folder {
        run,
        dir: dir.clone(),
    })
}

/// `--save-weights` beside `--out`: the folder's weights copied there.
fn copy_weights(from: &Path, to: &Path) -> Result<(), SimCommandError> {
    std::fs::copy(from, to)
        .map(|_| ())
        .map_err(|source| SimCommandError::SaveWeights {
            path: to.to_path_buf(),
            source,
        })
}
