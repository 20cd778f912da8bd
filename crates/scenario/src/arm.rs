//! Builds the arm a scenario describes: the plant model, its sensors and command delay, placed
//! in its initial state. The one factory of the arm: the offline simulator, the plant emulator
//! and the shadow plant all build here, so that one scenario means one arm everywhere. The
//! law a scenario describes is built by `flexhil_assembly`, above the law: the drive side
//! (the emulator) links the arm and never the law.
use crate::config::{ContactKind, ForceModelKind, InitialKind, Scenario, VelocitySource};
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
