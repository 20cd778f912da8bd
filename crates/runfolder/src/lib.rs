//! A run folder, HIL or offline. `flexhil run` writes one through its processes (the recorder
//! writes `run.mcap`, the driver and the controller their timing, the controller its weights);
//! `flexhil sim --out DIR` writes the same shape from the offline simulator
//! (`flexhil_sim::run_folder::write_offline`), so that `flexhil report`, `flexhil export` and `flexhil replay` take
//! either. [`Run::open`] reads one back as typed samples. The names: [`files`].
//!
//! | file | HIL | offline | what |
//! |---|---|---|---|
//! | `config.toml` | yes | yes | the scenario as run |
//! | `run.mcap` | yes | yes | every sample: the channels of the contract's table (sensor, command, telemetry, truth; HIL: events, and the shadow's with `[shadow]`) |
//! | `run.recovered.mcap` | after a dead recorder, `flexhil recover` | `flexhil recover` | what was readable of a cut recording, as a complete one |
//! | `figures.json` | yes | yes | the paper's figures of merit and the verdict, from the ground truth, or from the sensor samples when the driver published none (a real drive: `"measured": true`) |
//! | `weights.initial.json` | RNN law | RNN law | the weights at the start |
//! | `weights.json` | RNN law | RNN law | the weights at the end |
//! | `weights.checkpoint.json` | RNN law | – | the controller's last checkpoint of the weights, every few seconds (a restarted controller goes on from it) |
//! | `timing-driver.json` | yes | – | the driver's per-tick timing histograms |
//! | `timing-controller.json` | yes | – | the controller's per-tick timing histograms |
//! | `recorder.json` | yes | – | the recorder's report: what it recorded, what it lost, the drive's state and timing |
//! | `realtime.json` | yes | – | the real-time settings each process asked for and got |
//! | `sim.json` | – | yes | the offline run's summary |
//! | `shadow.json` | with `[shadow]` | – | the shadow plant's residuals and the model-valid verdict |
//! | `monitor.json` | with `--live` | – | the live view's report: where it listened, what it served, the most viewers at once, whom it refused, the samples it lost, its peak memory, who could connect |
//! | `live.port` | with `--live` | – | the port the live view bound, written as soon as it listens |
//! | `driver.log` | yes | – | the driver's stderr (a line starting `warning:` is listed in the summary) |
//! | `controller.log` | yes | – | the controller's stderr |
//! | `recorder.log` | yes | – | the recorder's stderr |
//! | `shadow.log` | with `[shadow]` | – | the shadow plant's stderr |
//! | `monitor.log` | with `--live` | – | the live view's stderr |
//! | `sentinel.json` | `flexhil bench jitter` | – | the gaps of the sentinel the benchmark ran beside the run |
//! | `run.log` | `flexhil bench jitter` | – | `flexhil run`'s stdout and stderr, as the benchmark saw them |
//! | `point.json` | a sweep's point | a sweep's point | the point's overrides and figures (`flexhil sweep`) |
//! | `report.md` | `flexhil report` | `flexhil report` | the report: verdict, figures, timing, pictures |
//! | `panels.png`, `panels.svg` | `flexhil report` | `flexhil report` | the control panels |
//! | `networks.png`, `networks.svg` | `flexhil report`, the `rnn` law | `flexhil report`, the `rnn` law | the networks' outputs, learning errors and learning rates |
//! | `spectrum.png`, `spectrum.svg` | `flexhil report` | `flexhil report` | the spectra of the force error and the tip deflection, the link's modes marked |
//! | `timing-histograms.png`, `timing-histograms.svg` | `flexhil report` | – | the timing histograms |
//! | `timing-along-run.png`, `timing-along-run.svg` | `flexhil report` | – | the timing along the run |
//! | `timing-worst-ticks.png`, `timing-worst-ticks.svg` | `flexhil report`, when a tick missed or woke late | – | the worst ticks, stage by stage |
//! | `shadow.png`, `shadow.svg` | `flexhil report` | – | measured against the shadow's model, and the residual (recorded, or replayed through the model) |
//! | `identified.toml` | `flexhil identify` | `flexhil identify` | the scenario with the plant's estimates |
#![deny(missing_docs)]

pub mod naming;
pub mod opened;
mod read;
pub mod recover;

pub use read::{recording_of, Mode, Run};

use std::path::PathBuf;

/// The files of a run folder: their names, one table every process writing or reading one
/// sees (`flexhil_rt::run_files`).
pub use flexhil_rt::run_files as files;

/// Why a run folder could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum RunFolderError {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The folder holds no run.
    #[error(
        "{dir}: not a run folder ({missing} is missing): a folder written by `flexhil run` or \
         `flexhil sim --out` holds config.toml and run.mcap"
    )]
    NotARun {
        /// The folder.
        dir: PathBuf,
        /// The missing file.
        missing: &'static str,
    },
    /// The folder already holds a run.
    #[error("{dir}: holds an earlier run (config.toml exists): pass another --out or remove it")]
    Used {
        /// The folder.
        dir: PathBuf,
    },
    /// The run's scenario does not load.
    #[error(transparent)]
    Config(#[from] flexhil_scenario::config::ConfigError),
    /// The recording could not be read or written.
    #[error("{path}: {source}")]
    Recording {
        /// The recording.
        path: PathBuf,
        /// The cause.
        source: crate::recording::RecordingError,
    },
    /// A JSON report of the folder does not parse.
    #[error("{path}: {source}")]
    Json {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: serde_json::Error,
    },
    /// A CSV file could not be written.
    #[error("{path}: {source}")]
    Csv {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: csv::Error,
    },
}

/// An I/O error on `path` as a [`RunFolderError`].
pub fn io(path: &std::path::Path) -> impl FnOnce(std::io::Error) -> RunFolderError + '_ {
    move |source| RunFolderError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// A recording error on `path` as a [`RunFolderError`].
pub fn rec_err(
    path: &std::path::Path,
) -> impl FnOnce(crate::recording::RecordingError) -> RunFolderError + '_ {
    move |source| RunFolderError::Recording {
        path: path.to_path_buf(),
        source,
    }
}

/// Write `v` to `path` as pretty JSON (non-finite numbers as the recording writes them).
pub fn write_json<T: serde::Serialize>(
    path: &std::path::Path,
    v: &T,
) -> Result<(), RunFolderError> {
    let text = serde_json::to_string_pretty(&crate::recording::Finite(v)).map_err(|source| {
        RunFolderError::Json {
            path: path.to_path_buf(),
            source,
        }
    })?;
    std::fs::write(path, text).map_err(io(path))
}
pub mod attribution;
pub mod drive_timing;
pub mod monitor_report;
pub mod recorder_report;
pub mod recording;

#[cfg(test)]
mod files_table {
    use flexhil_rt::run_files::ALL;

    /// The rows the module doc's table must have: one per file of `run_files::ALL`.
    fn rows() -> Vec<String> {
        ALL.iter()
            .map(|f| {
                let names: Vec<String> = f.names().iter().map(|n| format!("`{n}`")).collect();
                format!(
                    "//! | {} | {} | {} | {} |",
                    names.join(", "),
                    f.hil,
                    f.offline,
                    f.what
                )
            })
            .collect()
    }

    /// The module doc's table lists exactly the files of `flexhil_rt::run_files`, each with
    /// the runs that write it and what it holds, in the table's order.
    #[test]
    fn the_doc_table_lists_exactly_the_run_files() {
        let doc: Vec<String> = include_str!("lib.rs")
            .lines()
            .skip_while(|l| !l.starts_with("//! | file | HIL | offline | what |"))
            .skip(2)
            .take_while(|l| l.starts_with("//! |"))
            .map(str::to_string)
            .collect();
        let want = rows();
        if doc != want {
            panic!(
                "the run folder's table in lib.rs should read:\n{}",
                want.join("\n")
            );
        }
    }
}
