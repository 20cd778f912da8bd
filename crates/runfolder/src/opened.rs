//! A run folder opened for a command (`report`, `replay`, `export`): a damaged recording is
//! said on stderr (its readable part is used), and `flexhil export`'s outcome.

use crate::{recording_of, Run, RunFolderError};
use std::path::{Path, PathBuf};

/// Say on stderr what is wrong with a run's recording (its readable part is used).
pub fn warn_damage(path: &Path, damage: Option<&str>) {
    if let Some(d) = damage {
        flexhil_rt::errln!(
            "warning: {}: {d}; its readable messages are used (`flexhil recover` writes them into a complete file)",
            path.display()
        );
    }
}

/// The recording of the run folder `dir` checked, its damage said (see [`recording_of`]).
pub fn check_recording(dir: &Path) -> Result<(), RunFolderError> {
    let (path, damage) = recording_of(dir)?;
    warn_damage(&path, damage.as_deref());
    Ok(())
}

/// [`Run::open`], the recording's damage said.
pub fn open_warned(dir: &Path) -> Result<Run, RunFolderError> {
    let run = Run::open(dir)?;
    warn_damage(&run.recording, run.damage.as_deref());
    Ok(run)
}

/// Why `flexhil export` wrote nothing, or not everything.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// The folder is no readable run (exit code 2).
    #[error(transparent)]
    Open(RunFolderError),
    /// A CSV file could not be written (exit code 1).
    #[error(transparent)]
    Write(RunFolderError),
}

impl ExportError {
    /// 2 for a folder that is no run, 1 for a failed write.
    pub fn exit_code(&self) -> u8 {
        match self {
            ExportError::Open(_) => 2,
            ExportError::Write(_) => 1,
        }
    }
}

/// The CSV files `flexhil export` wrote, one per line.
#[derive(Debug, Clone)]
pub struct Exported(pub Vec<PathBuf>);

/// Its `Display` on stdout, exit code 0.
impl flexhil_rt::Outcome for Exported {}

impl std::fmt::Display for Exported {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let lines: Vec<String> = self.0.iter().map(|p| p.display().to_string()).collect();
        write!(f, "{}", lines.join("\n"))
    }
}

/// `flexhil export RUN_DIR --csv OUT`: every channel of the run as CSV into `out`.
pub fn export(dir: &Path, out: &Path) -> Result<Exported, ExportError> {
    let run = open_warned(dir).map_err(ExportError::Open)?;
    crate::export::export_csv(&run, out)
        .map(Exported)
        .map_err(ExportError::Write)
}
