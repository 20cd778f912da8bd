//! `flexhil compare`: each scenario run offline with the `pid` and the `rnn` law, the paper's
//! figures of merit as the rows of one Markdown table.

use crate::{Figures, SimError};
use flexhil_config::{ConfigError, ControllerKind, Scenario};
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

/// Run every scenario of `configs` with each of [`LAWS`] for `duration_s`; `line` gets the
/// table's header, then each row as soon as its run is done (a diverged run's row says so in
/// its name).
pub fn compare(
    configs: &[PathBuf],
    duration_s: f64,
    mut line: impl FnMut(&str),
) -> Result<(), CompareError> {
    flexhil_rt::check_run_s("--duration", duration_s)?;
    line(&Figures::table_header());
    for path in configs {
        let base = Scenario::load_or_default(Some(path))?;
        for kind in LAWS {
            let mut s = base.clone();
            s.controller.kind = kind;
            line(&row(&s, path, duration_s)?);
        }
    }
    Ok(())
}

/// The table's row of one scenario and law.
fn row(s: &Scenario, path: &Path, duration_s: f64) -> Result<String, SimError> {
    let crate::Measured { summary, figures } = crate::measure(s, duration_s)?;
    let name = path.file_stem().unwrap_or_default().to_string_lossy();
    let verdict = match (summary.numerical_fault_at_s, figures.limit_exceeded) {
        (Some(t), _) => format!(" (NUMERICAL FAULT at {t:.2} s)"),
        (None, Some(x)) => format!(" (DIVERGED at {:.2} s)", x.t_s),
        (None, None) => String::new(),
    };
    Ok(figures.table_row(&format!("{name} / {}{verdict}", s.controller.kind.name())))
}
