//! `flexhil replay RUN_DIR`: the run folder opened (a damaged recording said), its controller
//! replayed, the verdict's exit code.

use crate::replay::{replay, Replay, ReplayError};
use std::path::Path;

/// Why nothing was replayed (exit code 2: the folder is no run, or holds nothing to replay).
#[derive(Debug, thiserror::Error)]
pub enum ReplayCommandError {
    /// The folder is no readable run.
    #[error(transparent)]
    Open(#[from] flexhil_runfolder::RunFolderError),
    /// The run's controller could not be rebuilt, or no command was recorded.
    #[error(transparent)]
    Replay(#[from] ReplayError),
}

impl ReplayCommandError {
    /// 2.
    pub fn exit_code(&self) -> u8 {
        2
    }
}

impl flexhil_rt::Outcome for Replay {
    /// 0 when the replay reproduces every recorded command bit for bit, 1 when it diverges.
    fn exit_code(&self) -> u8 {
        u8::from(!self.matches())
    }
}

/// Replay the run in `dir`.
pub fn replay_dir(dir: &Path) -> Result<Replay, ReplayCommandError> {
    let run = flexhil_runfolder::opened::open_warned(dir)?;
    Ok(replay(&run)?)
}
