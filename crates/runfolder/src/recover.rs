//! `flexhil recover`: a recording cut short (the recorder killed) read as far as it goes and
//! every message it still holds written into a complete one, and what was found said in
//! plain words.

use crate::recording::{Integrity, RecordingError};
use std::path::{Path, PathBuf};

/// Why nothing was recovered.
#[derive(Debug, thiserror::Error)]
pub enum RecoverError {
    /// `--out` names the input itself (exit code 2).
    #[error("--out {0}: must differ from the input")]
    SameFile(PathBuf),
    /// The file is no MCAP recording (exit code 2).
    #[error("{0}: not an MCAP recording (it does not start with MCAP's magic bytes)")]
    NotMcap(PathBuf),
    /// The file could not be read (exit code 2).
    #[error("{path}: {source}")]
    Read {
        /// The recording.
        path: PathBuf,
        /// The cause.
        source: RecordingError,
    },
    /// The recovered file could not be written (exit code 1).
    #[error("{} (nothing was left there)", written(out, source))]
    Write {
        /// The file being written.
        out: PathBuf,
        /// The cause.
        source: RecordingError,
    },
    /// No message of the recording is readable (exit code 1).
    #[error("{path}: nothing is readable ({why}); nothing written")]
    NothingReadable {
        /// The recording.
        path: PathBuf,
        /// Why reading stopped.
        why: String,
    },
}

/// The words of a write error (a full file system names itself).
fn written(out: &Path, e: &RecordingError) -> String {
    match e {
        RecordingError::Full(_) => e.to_string(),
        e => format!("writing {}: {e}", out.display()),
    }
}

impl RecoverError {
    /// 2 for bad input, 1 when the recovery itself failed.
    pub fn exit_code(&self) -> u8 {
        match self {
            RecoverError::SameFile(_) | RecoverError::NotMcap(_) | RecoverError::Read { .. } => 2,
            RecoverError::Write { .. } | RecoverError::NothingReadable { .. } => 1,
        }
    }
}

/// What `flexhil recover` found.
#[derive(Debug, Clone)]
pub enum Recovery {
    /// The recording was complete: nothing written.
    Complete {
        /// The recording.
        path: PathBuf,
        /// Its messages.
        messages: u64,
    },
    /// The readable part of a damaged recording was written to `out`.
    Recovered {
        /// The recording.
        path: PathBuf,
        /// The complete file written.
        out: PathBuf,
        /// What was read.
        got: Integrity,
    },
}

/// Recover `mcap` into `out` (default: beside it, `.recovered.mcap`) if it is damaged.
pub fn recover(mcap: &Path, out: Option<&Path>) -> Result<Recovery, RecoverError> {
    let out = out.map_or_else(|| mcap.with_extension("recovered.mcap"), Path::to_path_buf);
    if out == mcap {
        return Err(RecoverError::SameFile(out));
    }
    let read = |source| RecoverError::Read {
        path: mcap.to_path_buf(),
        source,
    };
    if !crate::recording::is_mcap(mcap).map_err(read)? {
        return Err(RecoverError::NotMcap(mcap.to_path_buf()));
    }
    let seen = crate::recording::inspect(mcap).map_err(read)?;
    if seen.complete {
        return Ok(Recovery::Complete {
            path: mcap.to_path_buf(),
            messages: seen.total(),
        });
    }
    let got = crate::recording::recover(mcap, &out).map_err(|source| RecoverError::Write {
        out: out.clone(),
        source,
    })?;
    if got.total() == 0 {
        let _ = std::fs::remove_file(&out);
        return Err(RecoverError::NothingReadable {
            path: mcap.to_path_buf(),
            why: got.stopped_by.unwrap_or_else(|| "no message".into()),
        });
    }
    Ok(Recovery::Recovered {
        path: mcap.to_path_buf(),
        out,
        got,
    })
}

/// What was wrong with a damaged recording, in a few words.
fn damage(got: &Integrity) -> String {
    let mut what = Vec::new();
    if !got.corrupt_chunks.is_empty() {
        what.push(format!(
            "{} corrupt chunks skipped: {}",
            got.corrupt_chunks.len(),
            got.corrupt_chunks.join("; ")
        ));
    }
    if let Some(s) = &got.stopped_by {
        what.push(format!("cut short: {s}"));
    }
    if what.is_empty() {
        "the file has no summary".to_string()
    } else {
        what.join("; ")
    }
}

/// Names, or `none`.
fn listed(v: &[String]) -> String {
    if v.is_empty() {
        "none".to_string()
    } else {
        v.join(", ")
    }
}

/// Its `Display` on stdout, exit code 0.
impl flexhil_rt::Outcome for Recovery {}

impl std::fmt::Display for Recovery {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let (path, out, got) = match self {
            Recovery::Complete { path, messages } => {
                return write!(
                    f,
                    "{}: complete ({messages} messages); nothing to recover",
                    path.display()
                )
            }
            Recovery::Recovered { path, out, got } => (path, out, got),
        };
        write!(
            f,
            "{}: damaged ({}); {} messages recovered into {}",
            path.display(),
            damage(got),
            got.total(),
            out.display()
        )?;
        for (topic, n) in &got.messages {
            write!(f, "\n  {topic:<20} {n}")?;
        }
        if let Some(t) = got.last_log_time_ns {
            write!(
                f,
                "\n  the last message was logged at {}",
                crate::naming::utc_label(t)
            )?;
        }
        write!(
            f,
            "\n  kept: metadata {}; attachments {}",
            listed(&got.metadata),
            listed(&got.attachments)
        )
    }
}
