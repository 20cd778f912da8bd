//! `flexhil reproduce`: the study run, written, and its table and files said.

use crate::reproduction::{run, table, write, ReproduceError, Study, CASES};
use std::path::{Path, PathBuf};

/// The runs of the study (each case, both force models, both laws), for a progress bar.
pub const RUNS: usize = CASES.len() * 4;

/// Why the study was not written.
#[derive(Debug, thiserror::Error)]
pub enum ReproduceCommandError {
    /// `--duration` is not a run length (exit code 2).
    #[error(transparent)]
    Duration(#[from] flexhil_rt::BadRunLength),
    /// The study failed, or a scenario was refused.
    #[error(transparent)]
    Study(#[from] ReproduceError),
}

impl ReproduceCommandError {
    /// 2 for bad input (`--duration`, a scenario), 1 otherwise.
    pub fn exit_code(&self) -> u8 {
        match self {
            ReproduceCommandError::Duration(_)
            | ReproduceCommandError::Study(ReproduceError::Config(_)) => 2,
            ReproduceCommandError::Study(_) => 1,
        }
    }
}

/// The study written.
pub struct Reproduced {
    /// The study.
    pub study: Study,
    /// The files written.
    pub files: Vec<PathBuf>,
    /// Their folder.
    pub out: PathBuf,
}

/// Its `Display` on stdout, exit code 0.
impl flexhil_rt::Outcome for Reproduced {}

impl std::fmt::Display for Reproduced {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}\n{} files in {}",
            table(&self.study),
            self.files.len(),
            self.out.display()
        )
    }
}

/// Run the study for `duration_s` per run (scenarios from `config_dir`, else built in;
/// `progress(done, total)` after each run) and write it into `out`.
pub fn reproduce(
    out: &Path,
    config_dir: Option<&Path>,
    duration_s: f64,
    progress: impl FnMut(usize, usize),
) -> Result<Reproduced, ReproduceCommandError> {
    flexhil_rt::check_run_s("--duration", duration_s)?;
    let study = run(config_dir, duration_s, progress)?;
    let files = write(&study, out)?;
    Ok(Reproduced {
        study,
        files,
        out: out.to_path_buf(),
    })
}
