//! Weight files of the RNN law: `[joint 1, joint 2]` as JSON, so that a restarted controller
//! (offline or in the HIL set) resumes as it left.

use crate::rnn::{Weights, WeightsError};
use crate::AnyController;
use std::path::{Path, PathBuf};

/// Why a weights file could not be used.
#[derive(Debug, thiserror::Error)]
pub enum WeightsFileError {
    /// Reading or writing the file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The file is not a weights file.
    #[error("{path}: not a weights file of `flexhil sim --save-weights`: {source}")]
    Format {
        /// The file.
        path: PathBuf,
        /// The parser's message.
        source: serde_json::Error,
    },
    /// The weights do not fit the configured networks.
    #[error("{path}: {source}")]
    Mismatch {
        /// The file.
        path: PathBuf,
        /// What does not fit.
        source: WeightsError,
    },
    /// The controller has no networks.
    #[error("weights need controller.kind = \"rnn\"")]
    NotRnn,
}

/// Load saved weights into the controller's networks.
pub fn load(c: &mut AnyController, path: &Path) -> Result<(), WeightsFileError> {
    let text = std::fs::read_to_string(path).map_err(|source| WeightsFileError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let w: [Weights; 2] =
        serde_json::from_str(&text).map_err(|source| WeightsFileError::Format {
            path: path.to_path_buf(),
            source,
        })?;
    let AnyController::Hybrid(law) = c else {
        return Err(WeightsFileError::NotRnn);
    };
    match law.set_weights(&w) {
        Ok(true) => Ok(()),
        Ok(false) => Err(WeightsFileError::NotRnn),
        Err(source) => Err(WeightsFileError::Mismatch {
            path: path.to_path_buf(),
            source,
        }),
    }
}

/// Save the controller's weights.
pub fn save(c: &AnyController, path: &Path) -> Result<(), WeightsFileError> {
    let AnyController::Hybrid(law) = c else {
        return Err(WeightsFileError::NotRnn);
    };
    let w = law.weights().ok_or(WeightsFileError::NotRnn)?;
    save_weights(&w, path)
}

/// Save both networks' weights atomically (a temporary file renamed over `path`: a reader,
/// or a crash, sees the old file or the new one, never half of one). Weights beyond
/// [`crate::rnn::MAX_ABS_WEIGHT`] are refused.
pub fn save_weights(w: &[Weights; 2], path: &Path) -> Result<(), WeightsFileError> {
    for net in w {
        net.check().map_err(|source| WeightsFileError::Mismatch {
            path: path.to_path_buf(),
            source,
        })?;
    }
    let text = serde_json::to_string_pretty(w).expect("weights serialise");
    let io = |source| WeightsFileError::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    std::fs::write(&tmp, text).map_err(io)?;
    std::fs::rename(&tmp, path).map_err(io)
}
