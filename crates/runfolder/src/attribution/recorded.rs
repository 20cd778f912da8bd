//! The stamps of a run folder: the sensor samples and commands of its recording, the driver's
//! smallest wake lateness from `timing-driver.json`, and a sentinel's gaps from
//! [`SENTINEL`] when a benchmark ran one beside the run.

use crate::attribution::{attribute, Attribution, Command, Gap, Sample, Stamps};
use flexhil_core::signals::{CommandOutcome, DriveState};
use flexhil_rt::timing::TimingReport;
use flexhil_wire::{service, SensorSample, TorqueCommandSample};
use std::path::Path;

/// The file of a run folder that holds a sentinel's gaps (`[Gap]` as JSON), written by
/// `flexhil bench jitter` beside each run it measures.
pub use flexhil_rt::run_files::SENTINEL;

/// Why a run folder's stamps could not be read.
#[derive(Debug, thiserror::Error)]
pub enum StampsError {
    /// The recording could not be read.
    #[error("{path}: {source}")]
    Recording {
        /// The recording.
        path: std::path::PathBuf,
        /// The cause.
        source: crate::recording::RecordingError,
    },
    /// There is no recording, or it holds no sensor sample (nothing was recorded).
    #[error("{0}: no sensor samples were recorded")]
    Empty(std::path::PathBuf),
}

/// A sensor sample's stamps.
pub fn sample(s: &SensorSample) -> Sample {
    Sample {
        seq: s.seq,
        tick: s.tick,
        t_mono_ns: s.t_mono_ns,
        missed: s.drive_state == DriveState::Active as u32
            && (s.command == CommandOutcome::Held as u32
                || s.command == CommandOutcome::SafeAction as u32),
    }
}

/// A command's stamps.
pub fn command(c: &TorqueCommandSample) -> Command {
    Command {
        answers_seq: c.answers_seq,
        t_recv_ns: c.t_recv_ns,
        t_send_ns: c.t_send_ns,
    }
}

fn json<T: serde::de::DeserializeOwned>(path: &Path) -> Option<T> {
    serde_json::from_str(&std::fs::read_to_string(path).ok()?).ok()
}

/// The recording a run folder holds: the recovered copy when the recorder died.
fn recording(dir: &Path) -> std::path::PathBuf {
    let recovered = dir.join(flexhil_rt::run_files::RECOVERED);
    if recovered.is_file() {
        recovered
    } else {
        dir.join(flexhil_rt::run_files::RECORDING)
    }
}

/// The stamps of a run read already: its sensor samples and commands, the driver's timing
/// report, and the sentinel's gaps from `dir` if a benchmark left them there.
pub fn from_samples(
    sensor: &[SensorSample],
    commands: &[TorqueCommandSample],
    driver: Option<&TimingReport>,
    dir: &Path,
    period_ns: u64,
) -> Stamps {
    Stamps {
        period_ns,
        min_wake_lateness_ns: driver
            .and_then(|d| d.series("wake_lateness_ns"))
            .map(|s| s.min_ns),
        samples: sensor.iter().map(sample).collect(),
        commands: commands.iter().map(command).collect(),
        sentinel: json::<Vec<Gap>>(&dir.join(SENTINEL)),
    }
}

/// What a run folder adds to its recorded stamps: the driver's smallest wake lateness (its
/// timing report) and a sentinel's gaps, where it holds them.
pub fn extras(dir: &Path) -> (Option<u64>, Option<Vec<Gap>>) {
    let driver: Option<TimingReport> = json(&dir.join(flexhil_rt::run_files::TIMING_DRIVER));
    let min = driver.and_then(|d| d.series("wake_lateness_ns").map(|s| s.min_ns));
    (min, json::<Vec<Gap>>(&dir.join(SENTINEL)))
}

/// The stamps of the run in `dir` at the period `period_ns`.
pub fn stamps(dir: &Path, period_ns: u64) -> Result<Stamps, StampsError> {
    let path = recording(dir);
    if !path.is_file() {
        return Err(StampsError::Empty(path));
    }
    let err = |source| StampsError::Recording {
        path: path.clone(),
        source,
    };
    let sensor: Vec<(u64, SensorSample)> = crate::recording::read_readable(&path, service::SENSOR)
        .map_err(err)?
        .0;
    if sensor.is_empty() {
        return Err(StampsError::Empty(path));
    }
    let commands: Vec<(u64, TorqueCommandSample)> =
        crate::recording::read_readable(&path, service::COMMAND)
            .map_err(err)?
            .0;
    let driver: Option<TimingReport> = json(&dir.join(flexhil_rt::run_files::TIMING_DRIVER));
    let sensor: Vec<SensorSample> = sensor.into_iter().map(|(_, s)| s).collect();
    let commands: Vec<TorqueCommandSample> = commands.into_iter().map(|(_, c)| c).collect();
    Ok(from_samples(
        &sensor,
        &commands,
        driver.as_ref(),
        dir,
        period_ns,
    ))
}

/// The attribution of the run in `dir`.
pub fn of_run(dir: &Path, period_ns: u64) -> Result<Attribution, StampsError> {
    Ok(attribute(&stamps(dir, period_ns)?))
}

/// The period a run folder's scenario ran at, ns (`config.toml`; 1 ms, the default, when it
/// cannot be read).
pub fn period_of(dir: &Path) -> u64 {
    let period_s =
        flexhil_scenario::config::Scenario::load(&dir.join(flexhil_rt::run_files::CONFIG))
            .map(|s| s.timing.control_period_s)
            .unwrap_or(1e-3);
    flexhil_rt::period_ns(period_s)
}

/// What `flexhil run`'s summary says of its misses: the breakdown by stage (nothing when
/// the run had no miss and no late wake) and the machine's limit it ran against (the latest
/// `flexhil bench jitter` receipt), each line ending in a newline.
pub fn summary(dir: &Path) -> String {
    let mut lines = match of_run(dir, period_of(dir)) {
        Ok(a) => a.summary_lines(),
        Err(StampsError::Empty(_)) => Vec::new(),
        Err(e) => vec![format!("misses by stage: not known ({e})")],
    };
    lines.push(flexhil_rt::receipt::summary_line());
    lines.iter().map(|l| format!("{l}\n")).collect()
}

/// Where the timing series of the run in `dir` were measured, on CLOCK_MONOTONIC: a driver's
/// series has one value per cycle, its index the sample's `seq`; the controller's one per
/// command, its index the command's place in order. `None`: no readable recording.
#[derive(Debug, Clone, Default)]
pub struct SeriesStamps {
    /// `(seq, t_mono_ns)` of each recorded sensor sample, by `seq`.
    sensor: Vec<(u64, u64)>,
    /// `t_send_ns` of each recorded command, in order.
    commands: Vec<u64>,
}

impl SeriesStamps {
    /// The recording's stamps.
    pub fn of_run(dir: &Path) -> Option<SeriesStamps> {
        let path = recording(dir);
        let sensor: Vec<(u64, SensorSample)> =
            crate::recording::read_readable(&path, service::SENSOR)
                .ok()?
                .0;
        let commands: Vec<(u64, TorqueCommandSample)> =
            crate::recording::read_readable(&path, service::COMMAND)
                .ok()?
                .0;
        let mut sensor: Vec<(u64, u64)> =
            sensor.iter().map(|(_, s)| (s.seq, s.t_mono_ns)).collect();
        sensor.sort_unstable();
        Some(SeriesStamps {
            sensor,
            commands: commands.iter().map(|(_, c)| c.t_send_ns).collect(),
        })
    }

    /// The stamp of value `index` of a series of `process` (`controller`: a command's send;
    /// any other: the driver's sample of that `seq`, its wake).
    pub fn at(&self, process: &str, index: u64) -> Option<u64> {
        if process == "controller" {
            return self.commands.get(index as usize).copied();
        }
        let i = self.sensor.binary_search_by_key(&index, |s| s.0).ok()?;
        Some(self.sensor[i].1)
    }
}
