//! `flexhil replay RUN_DIR`: the controller of a run, rebuilt offline from the run's scenario
//! and its initial weights (`weights.initial.json`), is fed the recorded sensor samples in
//! the order it answered them (each command names the sample it answers), and every command
//! it computes is compared bit for bit with the recorded one. The controller is a pure
//! function of its measurements, so a HIL run replays exactly; the first difference is
//! reported with its tick, field and both values. A live parameter change (a `ParameterSet`
//! event of the controller, stamped with the sensor sample it first answered) is applied
//! again just before that sample.
#![deny(missing_docs)]

pub mod command;

use flexhil_control::{AnyController, Controller};
use flexhil_core::signals::Measurement;
use flexhil_runfolder::{files, Run};
use std::collections::HashMap;

/// Why a replay could not be made.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// The run's controller could not be rebuilt.
    #[error("rebuilding the run's controller: {0}")]
    Build(#[from] flexhil_assembly::BuildError),
    /// The recording holds no command to compare.
    #[error("the recording holds no torque command: nothing to replay")]
    NoCommands,
}

/// The first recorded command the replay does not reproduce.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Divergence {
    /// The command's sequence number (the controller's step).
    pub command_seq: u64,
    /// The sensor sample it answers.
    pub answers_seq: u64,
    /// That sample's time, s.
    pub t_s: f64,
    /// The field, `tau_n_m[0]` or `tau_n_m[1]`.
    pub field: &'static str,
    /// Recorded value, N·m.
    pub recorded: f64,
    /// Replayed value, N·m.
    pub replayed: f64,
}

impl std::fmt::Display for Divergence {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "diverges at command {} (answering sensor sample {}, t = {:.3} s): {} recorded {:e} \
             (0x{:016x}), replayed {:e} (0x{:016x})",
            self.command_seq,
            self.answers_seq,
            self.t_s,
            self.field,
            self.recorded,
            self.recorded.to_bits(),
            self.replayed,
            self.replayed.to_bits()
        )
    }
}

/// What a replay found.
#[derive(Debug, Clone, PartialEq)]
pub struct Replay {
    /// Commands compared (and reproduced, up to a divergence).
    pub compared: u64,
    /// Commands in the recording.
    pub recorded: u64,
    /// The first divergence, if any.
    pub divergence: Option<Divergence>,
    /// Why the replay stopped before the last command without a divergence (a restarted
    /// controller, a sensor sample the recording lost).
    pub stopped: Option<String>,
    /// Where the initial weights came from.
    pub weights: String,
    /// Live parameter changes re-applied at the ticks the run applied them.
    pub changes: u64,
}

impl Replay {
    /// Every recorded command was reproduced bit for bit.
    pub fn matches(&self) -> bool {
        self.divergence.is_none() && self.stopped.is_none() && self.compared == self.recorded
    }
}

impl std::fmt::Display for Replay {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match (&self.divergence, &self.stopped) {
            (Some(d), _) => write!(
                f,
                "replay: {d}; {} commands before it matched",
                self.compared
            ),
            (None, Some(why)) => write!(
                f,
                "replay: {} of {} commands reproduced bit for bit, then stopped: {why}",
                self.compared, self.recorded
            ),
            (None, None) => write!(
                f,
                "replay: all {} commands reproduced bit for bit (weights: {}{})",
                self.compared,
                self.weights,
                match self.changes {
                    0 => String::new(),
                    1 => "; 1 live parameter change re-applied at its tick".to_string(),
                    n => format!("; {n} live parameter changes re-applied at their ticks"),
                }
            ),
        }
    }
}

fn same(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
}

/// The run's controller as it started.
pub fn controller(run: &Run) -> Result<(AnyController, String), ReplayError> {
    let initial = run.dir.join(files::WEIGHTS_INITIAL);
    let rnn = run.scenario.controller.kind == flexhil_scenario::config::ControllerKind::Rnn;
    let (weights, what) = if rnn && initial.exists() {
        (Some(initial.as_path()), initial.display().to_string())
    } else if rnn {
        (
            None,
            "the scenario's seeded initial weights (no weights.initial.json)".to_string(),
        )
    } else {
        (None, "none (not the RNN law)".to_string())
    };
    Ok((
        flexhil_assembly::process_controller(&run.scenario, weights)?,
        what,
    ))
}

/// Replay `run` (see the crate's docs).
pub fn replay(run: &Run) -> Result<Replay, ReplayError> {
    if run.command.is_empty() {
        return Err(ReplayError::NoCommands);
    }
    let (mut c, weights) = controller(run)?;
    let sensor: HashMap<u64, &flexhil_wire::SensorSample> =
        run.sensor.iter().map(|s| (s.seq, s)).collect();
    let mut out = Replay {
        compared: 0,
        recorded: run.command.len() as u64,
        divergence: None,
        stopped: None,
        weights,
        changes: 0,
    };
    let changes = parameter_changes(run);
    let mut expected_seq = run.command[0].seq;
    for cmd in &run.command {
        if cmd.seq != expected_seq {
            out.stopped = Some(format!(
                "command {} follows command {}: a second controller (a restart) from there on",
                cmd.seq,
                expected_seq.wrapping_sub(1)
            ));
            break;
        }
        expected_seq = cmd.seq + 1;
        let Some(s) = sensor.get(&cmd.answers_seq) else {
            out.stopped = Some(format!(
                "sensor sample {} (answered by command {}) is not in the recording",
                cmd.answers_seq, cmd.seq
            ));
            break;
        };
        for (_, code, value) in changes.iter().filter(|(t, _, _)| *t == s.t_mono_ns) {
            c.set_parameter(*code, *value);
            out.changes += 1;
        }
        let tau = c.step(&Measurement::from(*s)).tau_n_m;
        for (i, field) in ["tau_n_m[0]", "tau_n_m[1]"].into_iter().enumerate() {
            if !same(tau[i], cmd.tau_n_m[i]) {
                out.divergence = Some(Divergence {
                    command_seq: cmd.seq,
                    answers_seq: cmd.answers_seq,
                    t_s: s.t_s,
                    field,
                    recorded: cmd.tau_n_m[i],
                    replayed: tau[i],
                });
                return Ok(out);
            }
        }
        out.compared += 1;
    }
    Ok(out)
}

/// The live parameter changes the run's controller applied: `(stamp of the first sensor
/// sample answered with it, parameter, value)`, in the order applied.
pub fn parameter_changes(run: &Run) -> Vec<(u64, u32, f64)> {
    run.events
        .iter()
        .filter(|e| {
            e.source == flexhil_wire::Source::Controller as u32
                && e.kind == flexhil_wire::EventKind::ParameterSet as u32
        })
        .map(|e| (e.t_mono_ns, e.code, e.value))
        .collect()
}
