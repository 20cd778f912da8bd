//! Builds what a scenario (`crates/config`) describes: the arm — the plant model, its sensors
//! and command delay, placed in its initial state — and the controller. The one factory of
//! each: the offline simulator, the plant emulator, the shadow plant and the controller
//! process all build here, so that one scenario means one arm and one law everywhere.
//!
//! The controller process builds no arm: it learns where the arm starts from the drive's
//! first sensor sample ([`process_controller`]), as it would from a real drive. Only
//! `pd-hold` consults the plant model there, for its feed-forward: the torque that holds the
//! scenario's `[initial]` pose, which a real drive's measured start pose need not match.
#![deny(missing_docs)]

use flexhil_config::VelocitySource;
use flexhil_config::{ContactKind, ControllerKind, ForceModelKind, InitialKind, Scenario};
use flexhil_control::hybrid::{HybridGains, HybridLaw, Networks, Normalisation};
use flexhil_control::rates::RateEstimator;
use flexhil_control::rnn::{DiagonalRnn, LearningRates, Robustness};
use flexhil_control::{open_loop::OpenLoop, pd_hold::PdHold, AnyController};
use flexhil_plant::contact::{ContactModel, ForceModel};
use flexhil_plant::sensors::SensorSpec;
use flexhil_plant::{AnyPlant, Arm, ArmParams, BeamParams, ModelLimits, PlantError, PlantSpec};

/// The plant the scenario describes (validated values assumed).
pub fn plant_spec(s: &Scenario) -> PlantSpec {
    let p = &s.plant;
    let c = &s.contact;
    PlantSpec {
        arm: ArmParams {
            l1_m: p.l1_m,
            j1_kg_m2: p.j1_kg_m2,
            mh_kg: p.mh_kg,
            jh_kg_m2: p.jh_kg_m2,
            beam: BeamParams {
                l2_m: p.l2_m,
                rho_kg_per_m: p.rho_kg_per_m,
                ei_n_m2: p.ei_n_m2,
                m2_kg: p.m2_kg,
            },
            modes: p.modes,
            joint_friction_n_m_s_per_rad: p.joint_friction_n_m_s_per_rad,
            modal_damping_ratio: p.modal_damping_ratio,
            torque_limit_n_m: p.torque_limit_n_m,
        },
        surface: s.surface(),
        contact: match c.model {
            ContactKind::Rigid => ContactModel::Rigid,
            ContactKind::None => ContactModel::None,
            ContactKind::Compliant => ContactModel::Compliant {
                stiffness_n_per_m: c.stiffness_n_per_m,
                damping_n_s_per_m: c.damping_n_s_per_m,
            },
        },
        force_model: match c.force_model {
            ForceModelKind::Paper => ForceModel::Paper,
            ForceModelKind::Physical => ForceModel::Physical,
        },
        max_step_s: s.timing.max_step_s,
        sensors: SensorSpec {
            seed: s.sensors.seed,
            angle: s.sensors.angle_rad,
            velocity: s.sensors.velocity_rad_per_s,
            deflection: s.sensors.deflection_m,
            force: s.sensors.force_n,
            velocity_window: (s.sensors.velocity_source == VelocitySource::AngleDifference)
                .then_some(s.sensors.velocity_window_ticks),
        },
        limits: ModelLimits {
            max_tip_deflection_m: p.max_tip_deflection_ratio * p.l2_m,
            max_constraint_drift_m: c.max_constraint_drift_m,
            max_penetration_m: c.max_penetration_m,
        },
    }
}

/// Place `plant` in the scenario's initial state; returns the joint torques that hold that
/// static equilibrium (zero for a free start).
fn place(s: &Scenario, plant: &mut AnyPlant) -> Result<[f64; 2], PlantError> {
    let i = &s.initial;
    match i.kind {
        InitialKind::OnSurface => plant.place_on_surface(
            i.theta1_rad,
            s.initial_dtheta1_rad_per_s(),
            i.static_force_n,
        ),
        InitialKind::Free => {
            plant.set_state(i.theta_rad, i.dtheta_rad_per_s, &i.q_m, &i.dq_m_per_s)?;
            Ok([0.0; 2])
        }
    }
}

/// The scenario's arm, placed in its initial state; also returns the joint torques that
/// hold the initial static equilibrium (zero for a free start). The one factory of the
/// arm: the offline simulator, the plant emulator and the shadow plant all build it here.
pub fn build_arm(s: &Scenario) -> Result<(Arm, [f64; 2]), PlantError> {
    let mut arm = Arm::new(&plant_spec(s))?;
    let hold = place(s, &mut arm.plant)?;
    arm.set_command_delay(s.timing.command_delay_ticks, hold);
    Ok((arm, hold))
}

/// The joint torques that hold the scenario's initial static balance, from the plant model
/// alone (no sensors, no drive): the feed-forward of `pd-hold`, as a control engineer
/// computes it from the model of the rig.
pub fn hold_torque_n_m(s: &Scenario) -> Result<[f64; 2], PlantError> {
    let (mut plant, _) = AnyPlant::new(&plant_spec(s))?;
    place(s, &mut plant)
}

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
