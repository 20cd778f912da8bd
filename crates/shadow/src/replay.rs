//! The shadow over a recording: the same predictor fed the recorded sensor samples and the
//! commands that answered them (for `flexhil identify`, and the report of a run recorded
//! without the shadow).

use crate::{Shadow, ShadowOptions};
use flexhil_plant::PlantError;
use flexhil_scenario::config::Scenario;
use flexhil_wire::{SensorSample, ShadowSample, TorqueCommandSample};
use std::collections::HashMap;

/// The torque of the first command that answered each sensor sample, by the sample's `seq`.
pub fn answers(commands: &[TorqueCommandSample]) -> HashMap<u64, [f64; 2]> {
    let mut m = HashMap::with_capacity(commands.len());
    for c in commands {
        m.entry(c.answers_seq).or_insert(c.tau_n_m);
    }
    m
}

/// Predict every sample of `sensor` (in recording order) with the scenario's model: `answers`
/// from [`answers`]. Returns the shadow (its statistics) and the predictions.
pub fn replay(
    s: &Scenario,
    sensor: &[SensorSample],
    answers: &HashMap<u64, [f64; 2]>,
) -> Result<(Shadow, Vec<ShadowSample>), PlantError> {
    replay_with(s, ShadowOptions::of(s), sensor, answers)
}

/// [`replay`] with other options (a different horizon).
pub fn replay_with(
    s: &Scenario,
    opts: ShadowOptions,
    sensor: &[SensorSample],
    answers: &HashMap<u64, [f64; 2]>,
) -> Result<(Shadow, Vec<ShadowSample>), PlantError> {
    replay_shifted(s, opts, sensor, answers, [0.0; 5])
}

/// [`replay_with`] with every anchor shifted ([`Shadow::set_anchor_shift`]).
pub fn replay_shifted(
    s: &Scenario,
    opts: ShadowOptions,
    sensor: &[SensorSample],
    answers: &HashMap<u64, [f64; 2]>,
    shift: [f64; 5],
) -> Result<(Shadow, Vec<ShadowSample>), PlantError> {
    replay_anchored(s, opts, sensor, answers, shift, None).map(|(sh, out, _)| (sh, out))
}

/// The unmeasured modal state to start each horizon from: `track[k]` after the `k`-th
/// anchor at a horizon's end (as [`Shadow::modal_state`] gives it), plus `shift`.
#[derive(Debug, Clone, Copy)]
pub struct ModalTrack<'a> {
    /// One entry per anchor.
    pub track: &'a [[f64; 8]],
    /// Added to every entry.
    pub shift: [f64; 8],
}

/// What [`replay_anchored`] gives: the shadow, its predictions, and the modal state after
/// each anchor at a horizon's end.
pub type Anchored = (Shadow, Vec<ShadowSample>, Vec<[f64; 8]>);

/// [`replay_shifted`], with the modal state after every anchor at a horizon's end taken from
/// `modal` instead of carried from the last prediction; returns the modal state after each
/// such anchor too. For `flexhil identify`: a modal state carried from prediction to
/// prediction makes the residual of one horizon depend on every horizon before it, through
/// the phase of the modes (whose frequencies follow the parameters), a rugged cost with a
/// local minimum every few per cent of a mass.
pub fn replay_anchored(
    s: &Scenario,
    opts: ShadowOptions,
    sensor: &[SensorSample],
    answers: &HashMap<u64, [f64; 2]>,
    shift: [f64; 5],
    modal: Option<ModalTrack>,
) -> Result<Anchored, PlantError> {
    let (arm, _) = flexhil_scenario::arm::build_arm(s)?;
    let mut sh = Shadow::with_plant(arm.plant, opts);
    sh.set_anchor_shift(shift);
    let mut out = Vec::with_capacity(sensor.len());
    let mut track = Vec::new();
    for x in sensor {
        let a = x.seq.checked_sub(1).and_then(|k| answers.get(&k).copied());
        if let Some(p) = sh.observe(x, a) {
            if p.status & flexhil_wire::shadow_status::ANCHORED != 0 {
                if let Some(m) = modal.and_then(|m| m.track.get(track.len()).map(|t| (t, m))) {
                    let (t, m) = m;
                    let mut v = *t;
                    for (v, d) in v.iter_mut().zip(&m.shift) {
                        *v += d;
                    }
                    sh.set_modal_state(&v);
                }
                track.push(sh.modal_state());
            }
            out.push(p);
        }
    }
    Ok((sh, out, track))
}
