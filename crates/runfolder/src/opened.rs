//! A run folder opened for a command (`report`, `replay`, `export`): a damaged recording is
//! said on stderr (its readable part is used).

use crate::{recording_of, Run, RunFolderError};
use std::path::Path;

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
