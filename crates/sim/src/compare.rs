//! `flexhil compare`: each scenario run offline with the `pid` and the `rnn` law, the paper's
//! figures of merit as the rows of one Markdown table.

use crate::{Figures, SimError};
use flexhil_scenario::config::{ConfigError, ControllerKind, Scenario};
use std::path::{Path, PathBuf};

/// The laws compared, in the table's order.
pub const LAWS: [ControllerKind; 2] = [ControllerKind::Pid, ControllerKind::Rnn];

/// Why a comparison stopped.
#[derive(Debug, thiserror::Error)]
pub enum CompareError {
    /// `--duration` is not a run length (exit code 2).
    #[error(transparent)]
    Duration(#[from] flexhil_rt::BadRunLength),
    /// A scenario was refused (exit code 2).
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// A simulation could not be built (exit code 1).
    #[error("building the simulation: {0}")]
    Sim(#[from] SimError),
}

impl CompareError {
    /// 2 for bad input, 1 otherwise.
    pub fn exit_code(&self) -> u8 {
        match self {
            CompareError::Duration(_) | CompareError::Config(_) => 2,
            CompareError::Sim(_) => 1,
        }
    }
}

/// What a comparison ran: how many runs, how many of them faulted (their rows name the fault).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Compared {
    /// Runs made.
    pub runs: usize,
    /// Runs that diverged or faulted numerically.
    pub faulted: usize,
}

impl flexhil_rt::Outcome for Compared {
    /// 3 if a run faulted (completed with faults, as `flexhil sim`), else 0.
    fn exit_code(&self) -> u8 {
        if self.faulted > 0 {
            3
        } else {
            0
        }
    }

    /// Nothing more on stdout (the table is printed as it comes); how many runs faulted on
    /// stderr.
    fn print(
        &self,
        _stdout: &mut dyn std::io::Write,
        stderr: &mut dyn std::io::Write,
    ) -> std::io::Result<()> {
        match self.faulted {
            0 => Ok(()),
            _ => writeln!(stderr, "error: {self}"),
        }
    }
}

impl std::fmt::Display for Compared {
    /// Nothing when every run held (the table is the result); else how many faulted.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.faulted {
            0 => Ok(()),
            n => write!(f, "{n} of {} runs faulted (their rows say how)", self.runs),
        }
    }
}

/// Run every scenario of `configs` with each of [`LAWS`] for `duration_s`; `line` gets the
/// table's header, then each row as soon as its run is done (a run that diverged or faulted
/// numerically: its fault in words in place of its figures); `progress(done, total)` counts
/// the runs.
pub fn compare(
    configs: &[PathBuf],
    duration_s: f64,
    mut line: impl FnMut(&str),
    mut progress: impl FnMut(u64, u64),
) -> Result<Compared, CompareError> {
    flexhil_rt::check_run_s("--duration", duration_s)?;
    let total = (configs.len() * LAWS.len()) as u64;
    let mut done = Compared {
        runs: 0,
        faulted: 0,
    };
    progress(0, total);
    line(&Figures::table_header());
    for path in configs {
        let base = Scenario::load_or_default(Some(path))?;
        for kind in LAWS {
            let mut s = base.clone();
            s.controller.kind = kind;
            let (text, faulted) = row(&s, path, duration_s)?;
            done.runs += 1;
            done.faulted += usize::from(faulted);
            progress(done.runs as u64, total);
            line(&text);
        }
    }
    Ok(done)
}

/// The table's row of one scenario and law, and whether the run faulted: its figures, or,
/// for a run that diverged or left its model's range, the fault in words (what reached
/// which bound when) in their place.
fn row(s: &Scenario, path: &Path, duration_s: f64) -> Result<(String, bool), SimError> {
    let crate::Measured { summary, figures } = crate::measure(s, duration_s)?;
    let name = path.file_stem().unwrap_or_default().to_string_lossy();
    let case = format!("{name} / {}", s.controller.kind.name());
    Ok(match crate::offline::verdict(&summary, &figures) {
        Ok(()) => (figures.table_row(&case), false),
        Err(fault) => (Figures::table_row_of_fault(&case, &fault), true),
    })
}
