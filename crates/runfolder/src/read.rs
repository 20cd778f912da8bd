//! Reading a run folder back.

use crate::{files, io, rec_err, RunFolderError};
use flexhil_rt::timing::TimingReport;
use flexhil_scenario::config::Scenario;
use flexhil_scenario::figures::Figures;
use flexhil_wire::channels::{self, ChannelKind};
use flexhil_wire::{
    EventSample, GroundTruthSample, SensorSample, TelemetrySample, TorqueCommandSample,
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
    /// What is wrong with the recording read, if anything (cut short, corrupt chunks
    /// skipped): its readable messages were read.
    pub damage: Option<String>,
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
    crate::recording::decode(&v).map(Some).map_err(err)
}

fn samples<T: serde::de::DeserializeOwned>(
    path: &Path,
    topic: &str,
) -> Result<Vec<T>, RunFolderError> {
    Ok(crate::recording::read_readable::<T>(path, topic)
        .map_err(rec_err(path))?
        .0
        .into_iter()
        .map(|(_, s)| s)
        .collect())
}

/// The recording of a run folder to read, and what is wrong with it: `run.recovered.mcap`
/// when it is there and intact (the launcher's or `flexhil recover`'s copy of a cut
/// recording), else `run.mcap`, whose readable part is read even when it is damaged.
pub fn recording_of(dir: &Path) -> Result<(PathBuf, Option<String>), RunFolderError> {
    let recovered = dir.join(files::RECOVERED);
    if recovered.is_file()
        && crate::recording::inspect(&recovered).is_ok_and(|i| i.complete && i.total() > 0)
    {
        return Ok((recovered, None));
    }
    let path = dir.join(files::RECORDING);
    if !path.is_file() {
        return Err(RunFolderError::NotARun {
            dir: dir.to_path_buf(),
            missing: files::RECORDING,
        });
    }
    let seen = crate::recording::inspect(&path).map_err(rec_err(&path))?;
    if seen.complete {
        return Ok((path, None));
    }
    let mut what = Vec::new();
    if !seen.corrupt_chunks.is_empty() {
        what.push(format!(
            "{} corrupt chunks skipped ({})",
            seen.corrupt_chunks.len(),
            seen.corrupt_chunks[0]
        ));
    }
    if let Some(s) = &seen.stopped_by {
        what.push(format!("cut short: {s}"));
    }
    if seen
        .messages
        .get(ChannelKind::Sensor.topic())
        .copied()
        .unwrap_or(0)
        == 0
    {
        return Err(RunFolderError::Recording {
            path,
            source: crate::recording::RecordingError::Damaged(format!(
                "no sensor sample is readable ({})",
                what.join("; ")
            )),
        });
    }
    Ok((path, Some(what.join("; "))))
}

/// The scenario attached to a recording (`config.toml`), if it has one.
fn attached_scenario(recording: &Path) -> Result<Option<Scenario>, RunFolderError> {
    let attached = crate::recording::attachments(recording).map_err(rec_err(recording))?;
    let Some((_, _, bytes)) = attached.into_iter().find(|a| a.0 == files::CONFIG) else {
        return Ok(None);
    };
    let text = String::from_utf8_lossy(&bytes);
    let origin = format!("{} attached to {}", files::CONFIG, recording.display());
    Ok(Some(Scenario::from_toml_str(&text, &origin)?))
}

impl Run {
    /// Read the run in `dir` (its scenario from `config.toml`, or, in a folder of processes
    /// started by hand, from the copy attached to the recording).
    pub fn open(dir: &Path) -> Result<Run, RunFolderError> {
        let config = dir.join(files::CONFIG);
        let not_a_run = || RunFolderError::NotARun {
            dir: dir.to_path_buf(),
            missing: files::CONFIG,
        };
        if !config.exists() && !dir.join(files::RECORDING).is_file() {
            return Err(not_a_run());
        }
        let (recording, damage) = recording_of(dir)?;
        let scenario = match config.exists() {
            true => Scenario::load(&config)?,
            // processes started by hand write no config.toml; the recorder attached the
            // scenario it was given to the recording
            false => attached_scenario(&recording)?.ok_or_else(not_a_run)?,
        };
        let metadata = crate::recording::metadata(&recording).map_err(rec_err(&recording))?;
        let mode = match metadata.get("flexhil").and_then(|m| m.get("mode")) {
            Some(m) if m == "offline" => Mode::Offline,
            _ => Mode::Hil,
        };
        let mut run = Run {
            sensor: Vec::new(),
            command: Vec::new(),
            telemetry: Vec::new(),
            truth: Vec::new(),
            events: Vec::new(),
            figures: json(&dir.join(files::FIGURES))?,
            driver_timing: json(&dir.join(files::TIMING_DRIVER))?,
            controller_timing: json(&dir.join(files::TIMING_CONTROLLER))?,
            dir: dir.to_path_buf(),
            mode,
            scenario,
            recording,
            metadata,
            damage,
        };
        run.read_channels()?;
        Ok(run)
    }

    /// Read every channel of the table from the recording.
    fn read_channels(&mut self) -> Result<(), RunFolderError> {
        let r = &self.recording;
        for row in &channels::CHANNELS {
            match row.kind {
                ChannelKind::Sensor => self.sensor = samples(r, row.topic)?,
                ChannelKind::Command => self.command = samples(r, row.topic)?,
                ChannelKind::Telemetry => self.telemetry = samples(r, row.topic)?,
                ChannelKind::Truth => self.truth = samples(r, row.topic)?,
                ChannelKind::Events => self.events = samples(r, row.topic)?,
                // the shadow's predictions are read by its own report (`flexhil report
                // shadow`), which needs them with their log times
                ChannelKind::Shadow => {}
                // the changes the controller applied are its `ParameterSet` events (with the
                // tick they took effect at); these are what the live view asked for
                ChannelKind::Parameters => {}
            }
        }
        Ok(())
    }

    /// The run's time (the driver's `t_s`, 0 at the activation, negative before it) of a
    /// CLOCK_MONOTONIC stamp, s: the first active sensor sample anchors one clock to the other
    /// (a sample before the activation carries `t_s` = 0, which anchors nothing).
    pub fn time_s(&self, t_mono_ns: u64) -> f64 {
        (t_mono_ns as f64 - self.t0_mono_ns() as f64) * 1e-9
    }

    /// CLOCK_MONOTONIC of the run's t = 0, ns: the first active sample's stamp less its
    /// `t_s`; without an active sample (a run that never activated), the first sample's.
    pub fn t0_mono_ns(&self) -> u64 {
        let active = flexhil_wire::DriveState::Active as u32;
        let anchor = self
            .sensor
            .iter()
            .find(|s| s.drive_state == active && s.t_s.is_finite())
            .or(self.sensor.first());
        anchor.map_or(0, |s| {
            let t_ns = if s.drive_state == active {
                s.t_s * 1e9
            } else {
                0.0
            };
            (s.t_mono_ns as f64 - t_ns).max(0.0) as u64
        })
    }

    /// The control period, s.
    pub fn period_s(&self) -> f64 {
        self.scenario.timing.control_period_s
    }
}
