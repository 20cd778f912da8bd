//! Reading a run folder back.

use crate::{files, io, rec_err, RunFolderError};
use flexhil_config::Scenario;
use flexhil_figures::Figures;
use flexhil_timing::TimingReport;
use flexhil_wire::{
    service, EventSample, GroundTruthSample, SensorSample, TelemetrySample, TorqueCommandSample,
};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Where a run came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// `flexhil run`: separate processes on the control tick.
    Hil,
    /// `flexhil sim --out`: the offline simulator.
    Offline,
}

/// A run folder, read.
#[derive(Debug, Clone)]
pub struct Run {
    /// The folder.
    pub dir: PathBuf,
    /// HIL or offline.
    pub mode: Mode,
    /// The scenario as run (`config.toml`).
    pub scenario: Scenario,
    /// The recording read (`run.mcap`, or `run.recovered.mcap` when the recorder died).
    pub recording: PathBuf,
    /// The recording's metadata records, by name.
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
    /// Sensor samples, in recording order.
    pub sensor: Vec<SensorSample>,
    /// Torque commands, in recording order.
    pub command: Vec<TorqueCommandSample>,
    /// Controller telemetry, in recording order.
    pub telemetry: Vec<TelemetrySample>,
    /// The emulator's ground truth (none from a real driver).
    pub truth: Vec<GroundTruthSample>,
    /// Lifecycle and fault events (HIL).
    pub events: Vec<EventSample>,
    /// `figures.json`, if there.
    pub figures: Option<Figures>,
    /// `timing-driver.json`, if there.
    pub driver_timing: Option<TimingReport>,
    /// `timing-controller.json`, if there.
    pub controller_timing: Option<TimingReport>,
}

fn json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<Option<T>, RunFolderError> {
    if !path.exists() {
        return Ok(None);
    }
    let text = std::fs::read_to_string(path).map_err(io(path))?;
    let err = |source| RunFolderError::Json {
        path: path.to_path_buf(),
        source,
    };
    let v: serde_json::Value = serde_json::from_str(&text).map_err(err)?;
    flexhil_recording::decode(&v).map(Some).map_err(err)
}

fn samples<T: serde::de::DeserializeOwned>(
    path: &Path,
    topic: &str,
) -> Result<Vec<T>, RunFolderError> {
    Ok(flexhil_recording::read::<T>(path, topic)
        .map_err(rec_err(path))?
        .into_iter()
        .map(|(_, s)| s)
        .collect())
}

impl Run {
    /// Read the run in `dir`.
    pub fn open(dir: &Path) -> Result<Run, RunFolderError> {
        let config = dir.join(files::CONFIG);
        if !config.exists() {
            return Err(RunFolderError::NotARun {
                dir: dir.to_path_buf(),
                missing: files::CONFIG,
            });
        }
        let scenario = Scenario::load(&config)?;
        let recording = [files::RECORDING, files::RECOVERED]
            .iter()
            .map(|f| dir.join(f))
            .rev()
            .find(|p| p.exists())
            .ok_or(RunFolderError::NotARun {
                dir: dir.to_path_buf(),
                missing: files::RECORDING,
            })?;
        let metadata = flexhil_recording::metadata(&recording).map_err(|e| {
            // a file its recorder did not finish: say how to save what it holds
            match flexhil_recording::inspect(&recording) {
                Ok(i) if !i.complete && i.total() > 0 => RunFolderError::Truncated {
                    path: recording.clone(),
                },
                _ => rec_err(&recording)(e),
            }
        })?;
        let mode = match metadata.get("flexhil").and_then(|m| m.get("mode")) {
            Some(m) if m == "offline" => Mode::Offline,
            _ => Mode::Hil,
        };
        Ok(Run {
            sensor: samples(&recording, service::SENSOR)?,
            command: samples(&recording, service::COMMAND)?,
            telemetry: samples(&recording, service::TELEMETRY)?,
            truth: samples(&recording, service::TRUTH)?,
            events: samples(&recording, service::EVENTS)?,
            figures: json(&dir.join(files::FIGURES))?,
            driver_timing: json(&dir.join(files::TIMING_DRIVER))?,
            controller_timing: json(&dir.join(files::TIMING_CONTROLLER))?,
            dir: dir.to_path_buf(),
            mode,
            scenario,
            recording,
            metadata,
        })
    }

    /// The run's time (the driver's `t_s`) of a CLOCK_MONOTONIC stamp, s: the first sensor
    /// sample anchors one clock to the other.
    pub fn time_s(&self, t_mono_ns: u64) -> f64 {
        match self.sensor.first() {
            Some(s0) => s0.t_s + (t_mono_ns as f64 - s0.t_mono_ns as f64) * 1e-9,
            None => 0.0,
        }
    }

    /// The control period, s.
    pub fn period_s(&self) -> f64 {
        self.scenario.timing.control_period_s
    }
}
