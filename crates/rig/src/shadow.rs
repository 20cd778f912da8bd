//! The `shadow` process: subscribes like the recorder (deep buffers, a poll every few ms: it
//! is never in the real-time path and the loop never waits for it), predicts every sensor
//! sample of the drive, publishes `flexhil/shadow`, and at the end writes `shadow.json`.

use crate::process::ProcessArgs;
use flexhil_shadow::{Shadow, ShadowSummary};
use flexhil_wire::peers::Peers;
use flexhil_wire::ports::{self, qos::MAX_BUFFER, Events, PortError};
use flexhil_wire::{
    service, EventKind, SensorSample, ShadowSample, Source, TorqueCommandSample, WIRE_VERSION,
};
use std::collections::HashMap;
use std::path::PathBuf;
use std::time::Duration;

/// The summary file of a run folder.
pub const FILE: &str = flexhil_rt::run_files::SHADOW;

/// How often the process takes what arrived.
pub const POLL: Duration = Duration::from_millis(10);

/// Why the shadow process stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum ShadowError {
    /// A port of the contract.
    #[error(transparent)]
    Port(#[from] PortError),
    /// The scenario's model could not be built.
    #[error("building the model: {0}")]
    Plant(#[from] flexhil_plant::PlantError),
    /// `shadow.json` could not be written.
    #[error("writing {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
}

/// Predict until `args.stop` (or the duration); returns the summary (also `<out>/shadow.json`).
pub fn run(args: &ProcessArgs) -> Result<ShadowSummary, ShadowError> {
    let mut shadow = Shadow::new(&args.scenario)?;
    let node = ports::node(&args.domain, "shadow")?;
    let sensor = ports::subscriber::<SensorSample>(&node, service::SENSOR, MAX_BUFFER)?;
    let command = ports::subscriber::<TorqueCommandSample>(&node, service::COMMAND, MAX_BUFFER)?;
    let publisher = ports::publisher::<ShadowSample>(&node, service::SHADOW)?;
    let mut events = Events::new(&node, Source::Shadow)?;
    // sensor samples waiting for their answer, and answers waiting for their sample
    let mut pending: Vec<SensorSample> = Vec::with_capacity(MAX_BUFFER);
    let mut answers: HashMap<u64, [f64; 2]> = HashMap::with_capacity(4 * MAX_BUFFER);
    // the first other wire version met, told once at the end (`VersionMismatch`: its value is
    // the peer's version, as the contract says)
    let mut other_version: Option<u32> = None;
    // only the run's own driver and controller are modelled: an outsider's samples would
    // push the residuals wherever it likes
    let mut peers = Peers::new(args.hearing);
    let mut outside = 0u64;
    crate::process::poll_until_stopped(args, &mut events, 0.0, POLL, || {
        // sensor samples first: a command a drive applied arrived before the sample that
        // reports it, so it is in the command queue once that sample has been taken
        while let Ok(Some(s)) = sensor.receive() {
            if !peers.hears(s.origin().value()) {
                outside += 1;
            } else if s.version == WIRE_VERSION {
                pending.push(*s);
            } else {
                other_version.get_or_insert(s.version);
            }
        }
        while let Ok(Some(c)) = command.receive() {
            if !peers.hears(c.origin().value()) {
                outside += 1;
            } else if c.version == WIRE_VERSION {
                answers.entry(c.answers_seq).or_insert(c.tau_n_m);
            } else {
                other_version.get_or_insert(c.version);
            }
        }
        for s in pending.drain(..) {
            let a = s.seq.checked_sub(1).and_then(|k| answers.remove(&k));
            if let Some(x) = shadow.observe(&s, a) {
                let _ = ports::send(&publisher, x);
            }
        }
        // answers to samples long gone (lost, or a second controller's) are dropped
        if answers.len() > 2 * MAX_BUFFER {
            let newest = answers.keys().copied().max().unwrap_or(0);
            answers.retain(|k, _| *k + MAX_BUFFER as u64 > newest);
        }
        Ok::<(), ShadowError>(())
    })?;
    if let Some(v) = other_version {
        events.emit(EventKind::VersionMismatch, 0, f64::from(v));
    }
    events.emit(EventKind::Stopping, 0, 0.0);
    let mut summary = shadow.summary(args.scenario.shadow.horizon_s);
    summary.outside_run = outside;
    if let Some(dir) = &args.out {
        let path = dir.join(FILE);
        let text = serde_json::to_string_pretty(&summary).expect("summaries serialise");
        std::fs::write(&path, text).map_err(|source| ShadowError::Io { path, source })?;
    }
    Ok(summary)
}

impl crate::process::ExitCoded for ShadowError {
    /// 1: the shadow's loop failed (its flags and scenario are checked at start).
    fn exit_code(&self) -> u8 {
        1
    }
}
