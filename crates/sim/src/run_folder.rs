//! `flexhil sim --out DIR`: the offline simulator writing a run folder of the HIL shape. Its
//! recording carries the same channels and samples as the HIL recorder's, stamped with the
//! simulated time (`t_mono_ns = k·T`, `log_time` = the wall clock at the start + `k·T`), so
//! one reader serves both.

use crate::{Row, SimError, Simulation, Summary};
use flexhil_control::AnyController;
use flexhil_runfolder::recording::channels::{self, RecordedCommand};
use flexhil_runfolder::recording::{Channel, Recording, RecordingError};
use flexhil_runfolder::{files, io, rec_err, write_json, RunFolderError};
use flexhil_scenario::config::Scenario;
use flexhil_scenario::figures::Figures;
use flexhil_wire::channels::ChannelKind;
use flexhil_wire::{
    GroundTruthSample, SensorSample, TelemetrySample, TorqueCommandSample, WIRE_VERSION,
};
use std::path::Path;

/// Why `flexhil sim --out` wrote no run folder, or not a whole one.
#[derive(Debug, thiserror::Error)]
pub enum WriteOfflineError {
    /// The folder could not be claimed or written (it holds a run, a file failed).
    #[error(transparent)]
    Folder(#[from] RunFolderError),
    /// The offline simulation could not be built.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// A weights file could not be used.
    #[error(transparent)]
    Weights(#[from] flexhil_control::weights::WeightsFileError),
}

/// What an offline run into a folder gave.
#[derive(Debug, Clone)]
pub struct OfflineRun {
    /// The simulator's summary (also `sim.json`).
    pub summary: Summary,
    /// The figures of merit (also `figures.json`).
    pub figures: Figures,
}

/// The four samples of one offline tick, as the HIL processes would have published them.
fn samples(
    r: &Row,
    k: u64,
    t_ns: u64,
    period_s: f64,
) -> (
    SensorSample,
    TorqueCommandSample,
    TelemetrySample,
    GroundTruthSample,
) {
    let sensor = SensorSample::from_measurement(&r.measurement, k, k, t_ns);
    let command = TorqueCommandSample {
        version: WIRE_VERSION,
        status: 0,
        seq: k,
        answers_seq: k,
        t_recv_ns: t_ns,
        t_send_ns: t_ns,
        tau_n_m: r.tau_n_m,
    };
    let telemetry = flexhil_assembly::telemetry_sample(&r.telemetry, k, k, t_ns, 0);
    let truth = GroundTruthSample {
        seq: k,
        t_mono_ns: t_ns,
        status: r.measurement.status,
        ..flexhil_scenario::model_wire::ground_truth_sample(&r.truth, period_s)
    };
    (sensor, command, telemetry, truth)
}

/// Run the scenario offline for `duration_s` into the new folder `dir` (refused if it holds a
/// run), starting the RNN law from `weights` if given; `progress(done, total)` is called every
/// 1 000 ticks.
pub fn write_offline(
    s: &Scenario,
    duration_s: f64,
    dir: &Path,
    weights: Option<&Path>,
    mut progress: impl FnMut(u64, u64),
) -> Result<OfflineRun, WriteOfflineError> {
    claim(s, dir)?;
    let mut sim = Simulation::new(s)?;
    if let Some(p) = weights {
        flexhil_control::weights::load(&mut sim.controller, p)?;
    }
    let rnn = matches!(&sim.controller, AnyController::Hybrid(h) if h.networks().is_some());
    if rnn {
        flexhil_control::weights::save(&sim.controller, &dir.join(files::WEIGHTS_INITIAL))?;
    }
    let path = dir.join(files::RECORDING);
    let mut rec = OfflineRecording::create(&path, s).map_err(rec_err(&path))?;
    let period_s = s.timing.control_period_s;
    let total = (duration_s / period_s).round().max(0.0) as u64;
    let mut k = 0u64;
    let mut failed = None;
    let run = sim.run_measured(duration_s, |r, _| {
        if failed.is_none() {
            failed = rec.tick(r, k, period_s).err();
        }
        k += 1;
        if k.is_multiple_of(1000) {
            progress(k, total);
        }
    });
    if let Some(e) = failed {
        return Err(rec_err(&path)(e).into());
    }
    rec.rec.finish().map_err(rec_err(&path))?;
    progress(total, total);
    let crate::Measured { summary, figures } = run;
    write_json(&dir.join(files::FIGURES), &figures)?;
    write_json(&dir.join(files::SIM_SUMMARY), &summary)?;
    if rnn {
        flexhil_control::weights::save(&sim.controller, &dir.join(files::WEIGHTS))?;
    }
    Ok(OfflineRun { summary, figures })
}

/// Make `dir` a run folder of this scenario: created owner-only (as a HIL run folder),
/// refused if it already holds a run (its `config.toml`), the scenario written in.
fn claim(s: &Scenario, dir: &Path) -> Result<(), RunFolderError> {
    flexhil_rt::make_private_dir(dir).map_err(io(dir))?;
    let config = dir.join(files::CONFIG);
    if config.exists() {
        return Err(RunFolderError::Used {
            dir: dir.to_path_buf(),
        });
    }
    std::fs::write(&config, s.to_toml()).map_err(io(&config))
}

/// The recording of an offline run: the HIL recorder's channels, stamped on the wall clock
/// from the start (`wall0`) as the HIL recorder's are.
struct OfflineRecording {
    rec: Recording,
    wall0_ns: u64,
    /// The table's channels an offline run carries, in table order.
    channels: Vec<(ChannelKind, Channel)>,
}

impl OfflineRecording {
    /// Create the recording at `path`, describe the run and open the channels an offline run
    /// carries.
    fn create(path: &Path, s: &Scenario) -> Result<Self, RecordingError> {
        let mut rec = Recording::create(path)?;
        // log_time on the wall clock from the start, as the HIL recorder's
        let offset = flexhil_runfolder::recording::about::wall_clock_offset_ns();
        let wall0_ns = flexhil_rt::now_ns().saturating_add(offset);
        flexhil_runfolder::recording::about::describe(
            &mut rec, s, "offline", "offline", offset, true,
        )?;
        // the offline run's channels of the table (the events and the shadow need processes)
        let channels = flexhil_wire::channels::of_run(false, s.shadow.enabled)
            .map(|row| Ok((row.kind, channels::open(&mut rec, row.kind)?)))
            .collect::<Result<_, RecordingError>>()?;
        Ok(OfflineRecording {
            rec,
            wall0_ns,
            channels,
        })
    }

    /// Record tick `k` (its row `r`) as the HIL processes would have published it.
    fn tick(&mut self, r: &Row, k: u64, period_s: f64) -> Result<(), RecordingError> {
        let t_ns = (r.truth.t_s * 1e9).round() as u64;
        let (a, b, c, d) = samples(r, k, t_ns, period_s);
        let log = self.wall0_ns.saturating_add(t_ns);
        let command = RecordedCommand {
            command: b,
            sensor_to_command_ns: Some(0),
        };
        for (kind, ch) in &self.channels {
            match kind {
                ChannelKind::Sensor => self.rec.write(*ch, log, &a)?,
                ChannelKind::Command => self.rec.write(*ch, log, &command)?,
                ChannelKind::Telemetry => self.rec.write(*ch, log, &c)?,
                ChannelKind::Truth => self.rec.write(*ch, log, &d)?,
                // no process publishes them offline: `of_run(false, _)` carries none
                ChannelKind::Events | ChannelKind::Shadow | ChannelKind::Parameters => {}
            }
        }
        Ok(())
    }
}
