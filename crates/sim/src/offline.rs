//! `flexhil sim` without a run folder: the scenario offline, its summary and figures of merit,
//! optionally one CSV row per tick (`--csv`) and the RNN's weights loaded and saved; and the
//! verdict every offline run ends with (also `flexhil sim --out`'s).

use crate::{CsvTrace, Figures, Measured, Simulation, Summary};
use flexhil_scenario::config::Scenario;
use std::path::{Path, PathBuf};

/// What to run.
#[derive(Debug, Clone, Copy)]
pub struct OfflineOptions<'a> {
    /// The scenario.
    pub scenario: &'a Scenario,
    /// Simulated time, s.
    pub duration_s: f64,
    /// Write one CSV row per control tick here.
    pub csv: Option<&'a Path>,
    /// Start the RNN law from these weights.
    pub load_weights: Option<&'a Path>,
    /// Save the RNN law's weights here at the end of a run without fault.
    pub save_weights: Option<&'a Path>,
    /// Live parameter changes to make as the run goes (`--set-at`).
    pub changes: &'a [crate::LiveChange],
}

/// Why an offline run could not be made (exit code 1).
#[derive(Debug, thiserror::Error)]
pub enum OfflineError {
    /// The simulation could not be built.
    #[error("building the simulation: {0}")]
    Build(#[from] crate::SimError),
    /// The weights could not be loaded or saved.
    #[error(transparent)]
    Weights(#[from] flexhil_control::weights::WeightsFileError),
    /// The CSV trace could not be written.
    #[error("writing {path}: {message}")]
    Csv {
        /// The file.
        path: PathBuf,
        /// The cause.
        message: String,
    },
}

impl OfflineError {
    /// 1: the run failed (the scenario itself was checked before).
    pub fn exit_code(&self) -> u8 {
        1
    }
}

/// A finished offline run: its summary and, where they mean something, its figures.
#[derive(Debug, Clone)]
pub struct OfflineRun {
    /// The simulator's summary.
    pub summary: Summary,
    /// The figures of merit.
    pub figures: Figures,
    /// The run lasted past the figures' start and had no numerical fault: the figures are
    /// printed.
    pub figures_valid: bool,
}

impl std::fmt::Display for OfflineRun {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.summary)?;
        if self.figures_valid {
            write!(f, "\n{}", self.figures)?;
        }
        Ok(())
    }
}

impl OfflineRun {
    /// The run's verdict (see [`verdict`]).
    pub fn verdict(&self) -> Result<(), RunFault> {
        verdict(&self.summary, &self.figures)
    }
}

/// Run the scenario offline as `o` says.
pub fn run(o: &OfflineOptions) -> Result<OfflineRun, OfflineError> {
    let s = o.scenario;
    let mut sim = Simulation::new(s)?;
    sim.schedule(o.changes.to_vec());
    if let Some(p) = o.load_weights {
        flexhil_control::weights::load(&mut sim.controller, p)?;
    }
    let Measured { summary, figures } = match o.csv {
        Some(path) => run_traced(&mut sim, o.duration_s, path, s.plant.modes)?,
        None => sim.run_measured(o.duration_s, |_, _| {}),
    };
    let run = OfflineRun {
        figures_valid: o.duration_s > figures.from_s && summary.numerical_fault_at_s.is_none(),
        summary,
        figures,
    };
    if let (Some(p), Ok(())) = (o.save_weights, run.verdict()) {
        flexhil_control::weights::save(&sim.controller, p)?;
    }
    Ok(run)
}

/// The run with every tick's row written to the CSV file `path` (the first write error
/// stops the writing, not the run, and is returned).
fn run_traced(
    sim: &mut Simulation,
    duration_s: f64,
    path: &Path,
    n_modes: usize,
) -> Result<Measured, OfflineError> {
    let csv_err = |e: &dyn std::fmt::Display| OfflineError::Csv {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let file = std::fs::File::create(path).map_err(|e| OfflineError::Csv {
        path: path.to_path_buf(),
        message: format!("creating it: {e}"),
    })?;
    let mut trace =
        CsvTrace::new(std::io::BufWriter::new(file), n_modes).map_err(|e| csv_err(&e))?;
    let mut err = None;
    let measured = sim.run_measured(duration_s, |r, _| {
        if err.is_none() {
            err = trace.write(r).err();
        }
    });
    if let Some(e) = err {
        return Err(csv_err(&e));
    }
    trace.flush().map_err(|e| csv_err(&e))?;
    Ok(measured)
}

/// A completed offline run that is no figure of merit (exit code 3, as `flexhil run`'s
/// faults).
#[derive(Debug, Clone, thiserror::Error)]
pub enum RunFault {
    /// The plant's state went non-finite or left its model's range.
    #[error(
        "numerical fault at t = {t_s:.4} s: {why}. The run stopped there; its figures are not \
         figures of merit (the law diverged, or the plant needs a smaller timing.max_step_s)"
    )]
    Numerical {
        /// When, s.
        t_s: f64,
        /// What went wrong.
        why: String,
    },
    /// The run went beyond its `[limits]`.
    #[error("the run diverged: {0}")]
    Diverged(crate::LimitExceeded),
}

impl RunFault {
    /// 3: completed with faults.
    pub fn exit_code(&self) -> u8 {
        3
    }
}

/// A run's verdict: a fault if the plant's state went non-finite or left its model's range,
/// or if the run went beyond its `[limits]`.
pub fn verdict(summary: &Summary, figures: &Figures) -> Result<(), RunFault> {
    if let Some(t_s) = summary.numerical_fault_at_s {
        let why = summary
            .numerical_fault
            .clone()
            .unwrap_or_else(|| "the plant's state went non-finite".into());
        return Err(RunFault::Numerical { t_s, why });
    }
    match &figures.limit_exceeded {
        Some(x) => Err(RunFault::Diverged(*x)),
        None => Ok(()),
    }
}
