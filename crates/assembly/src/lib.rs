//! Where a scenario meets the law: the controller a scenario describes ([`controller`], and
//! the controller process's [`process_controller`]), and the law's telemetry as a wire sample
//! ([`telemetry_sample`]). A crate of its own because it is a wall: the drive side (the plant
//! emulator, a driver) builds its arm from the scenario (`flexhil_scenario::arm`) and must not
//! link the learning law, and the scenario names the law's settings
//! (`flexhil_core::task`) without linking it either. The offline simulator, the controller
//! process and `flexhil replay` build their law here, so one scenario means one law
//! everywhere.
//!
//! The controller process builds no arm: it learns where the arm starts from the drive's
//! first sensor sample ([`process_controller`]), as it would from a real drive. Only
//! `pd-hold` consults the plant model there, for its feed-forward: the torque that holds the
//! scenario's `[initial]` pose, which a real drive's measured start pose need not match.
#![deny(missing_docs)]

use flexhil_control::hybrid::{HybridGains, HybridLaw, Networks, Normalisation};
use flexhil_control::rates::RateEstimator;
use flexhil_control::rnn::{DiagonalRnn, LearningRates, Robustness};
use flexhil_control::Telemetry;
use flexhil_control::{open_loop::OpenLoop, pd_hold::PdHold, AnyController};
use flexhil_plant::PlantError;
use flexhil_scenario::arm::hold_torque_n_m;
use flexhil_scenario::config::{ControllerKind, Scenario, VelocitySource};
use flexhil_wire::{TelemetrySample, WIRE_VERSION};

/// The controller the scenario describes. `start_pose_rad` is where the arm starts (the
/// default target of `pd-hold`; `None`: the pose of the first measurement the controller
/// gets), `hold_torque_n_m` the static torque of the initial balance (`pd-hold`'s
/// feed-forward).
pub fn controller(
    s: &Scenario,
    start_pose_rad: Option<[f64; 2]>,
    hold_torque_n_m: [f64; 2],
) -> AnyController {
    let c = &s.controller;
    match c.kind {
        ControllerKind::Rnn | ControllerKind::Pid => hybrid(s),
        ControllerKind::OpenLoop => {
            let entries: Vec<(f64, [f64; 2])> = c
                .open_loop
                .schedule
                .iter()
                .map(|e| (e.t_s, e.tau_n_m))
                .collect();
            AnyController::OpenLoop(OpenLoop::new(&entries).expect("validated schedule"))
        }
        ControllerKind::PdHold => AnyController::PdHold(PdHold {
            theta_rad: c.pd_hold.theta_rad.or(start_pose_rad),
            kp_n_m_per_rad: c.pd_hold.kp_n_m_per_rad,
            kd_n_m_s_per_rad: c.pd_hold.kd_n_m_s_per_rad,
            feedforward_n_m: hold_torque_n_m,
        }),
    }
}

/// The paper's hybrid law (`rnn`) or its PID baseline (`pid`: no networks, the position
/// integral on).
fn hybrid(s: &Scenario) -> AnyController {
    let c = &s.controller;
    let h = &c.hybrid;
    let pid = c.kind == ControllerKind::Pid;
    // the position integral belongs to the pid baseline only
    let gains = HybridGains {
        ki_n_m_per_rad_s: if pid { h.ki_n_m_per_rad_s } else { 0.0 },
        rate_estimator: rate_estimator(s),
        rate_observer_bandwidth_rad_per_s: observer_bandwidth_rad_per_s(s),
        ..*h
    };
    AnyController::Hybrid(HybridLaw::new(
        s.task(),
        s.reference,
        gains,
        (!pid).then(|| networks(s)),
        s.timing.control_period_s,
    ))
}

/// The law's rate estimator: `auto` is the tracking observer where the scenario's drive
/// differences its velocities from the (quantised) encoder angles, the reported rates where
/// a velocity sensor reports them.
pub fn rate_estimator(s: &Scenario) -> RateEstimator {
    let differenced = s.sensors.velocity_source == VelocitySource::AngleDifference;
    match s.controller.hybrid.rate_estimator {
        RateEstimator::Auto if differenced => RateEstimator::Observer,
        RateEstimator::Auto => RateEstimator::Measured,
        chosen => chosen,
    }
}

/// The observer's bandwidth: as given, or (0) from the encoder's quantum `q`
/// ([`flexhil_control::rates::bandwidth_for_quantum`]).
pub fn observer_bandwidth_rad_per_s(s: &Scenario) -> f64 {
    match s.controller.hybrid.rate_observer_bandwidth_rad_per_s {
        0.0 => flexhil_control::rates::bandwidth_for_quantum(s.sensors.angle_rad.quantum),
        w => w,
    }
}

/// The two networks of the RNN law with their learning rates, input scaling and
/// normalisation (`[controller.rnn]`), seeded `seed` and `seed + 1`.
fn networks(s: &Scenario) -> Networks {
    let r = &s.controller.rnn;
    let robust = |i: usize| Robustness {
        max_gain: std::array::from_fn(|m| {
            if r.input_scale[m] == 0.0 {
                f64::INFINITY
            } else {
                r.max_gain[i][m] / r.input_scale[m].abs()
            }
        }),
        max_output_n_m: r.max_output_n_m,
    };
    let net = |i: usize| {
        let seed = r.seed.wrapping_add(i as u64);
        let mut n = DiagonalRnn::new(r.hidden_units, seed, r.init_scale);
        n.set_robustness(robust(i));
        n
    };
    Networks {
        nets: [net(0), net(1)],
        rates: LearningRates {
            fraction: r.learning_rate_fraction,
            cap: r.learning_rate_cap,
            frozen: r.frozen,
        },
        input_scale: r.input_scale,
        desired_inputs: r.desired_inputs,
        normalisation: Normalisation {
            torque_n_m: r.normalising_torque_n_m,
            highpass_s: r.normalising_highpass_s,
            window_s: r.normalising_window_s,
            floor: r.normalising_floor,
        },
    }
}

/// Why the controller process's controller could not be built.
#[derive(Debug, thiserror::Error)]
pub enum BuildError {
    /// The scenario's initial balance (`pd-hold`'s feed-forward) could not be computed.
    #[error("building the initial state: {0}")]
    Plant(#[from] PlantError),
    /// The weights file could not be used.
    #[error(transparent)]
    Weights(#[from] flexhil_control::weights::WeightsFileError),
}

/// The controller of a controller process (and of `flexhil replay`, which rebuilds it),
/// optionally resuming saved RNN weights. It starts where the drive's first sensor sample
/// says the arm is, and knows nothing of whether the drive is emulated. Only `pd-hold` uses
/// the plant model: its feed-forward is the torque that holds the scenario's `[initial]`
/// pose in the model ([`hold_torque_n_m`]), which a real drive's measured start pose need
/// not match. The other laws build no model, so a plant the model refuses cannot fail them.
pub fn process_controller(
    s: &Scenario,
    weights: Option<&std::path::Path>,
) -> Result<AnyController, BuildError> {
    let hold = match s.controller.kind {
        ControllerKind::PdHold => hold_torque_n_m(s)?,
        // `controller` reads the hold torque for pd-hold only
        ControllerKind::Rnn | ControllerKind::Pid | ControllerKind::OpenLoop => [0.0; 2],
    };
    let mut c = controller(s, None, hold);
    if let Some(p) = weights {
        flexhil_control::weights::load(&mut c, p)?;
    }
    Ok(c)
}

/// The telemetry sample of a controller step (published by the controller process on its
/// real-time answer path, written by the offline writer). No allocation.
#[inline]
pub fn telemetry_sample(
    t: &Telemetry,
    seq: u64,
    answers: u64,
    t_mono_ns: u64,
    compute_ns: u64,
) -> TelemetrySample {
    let a = t.learning_rate;
    TelemetrySample {
        version: WIRE_VERSION,
        reserved: 0,
        seq,
        answers_seq: answers,
        t_mono_ns,
        compute_ns,
        e_rad: t.e_rad,
        nu1d_rad: t.nu1d_rad,
        force_desired_n: t.force_desired_n,
        force_estimate_n: t.force_estimate_n,
        network_output_n_m: t.network_output_n_m,
        learning_error_n_m: t.learning_error_n_m,
        learning_rate: [a[0][0], a[0][1], a[0][2], a[1][0], a[1][1], a[1][2]],
    }
}
