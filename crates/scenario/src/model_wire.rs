//! Between the wire samples (`crates/wire`, which knows no physics) and the model's values:
//! the plant's ground truth ([`ground_truth_sample`], read back by [`truth_of`]; the law's
//! telemetry is `flexhil_assembly::telemetry_sample`, above the law). The only place a field is copied
//! from one to the other, so the controller process, the emulator, the recorder, the offline
//! writer and every reader of a recording agree; below all of them, and above neither
//! iceoryx2 ports nor MCAP.
#![deny(missing_docs)]

use flexhil_plant::Truth;
use flexhil_wire::{GroundTruthSample, WIRE_VERSION};

/// The wire sample of the emulated arm's ground truth (`seq`, `t_mono_ns`, `status` left 0
/// for the host to fill); `dt_s` is the interval the last cycle integrated.
#[inline]
pub fn ground_truth_sample(t: &Truth, dt_s: f64) -> GroundTruthSample {
    GroundTruthSample {
        version: WIRE_VERSION,
        marker: GroundTruthSample::EMULATED_GROUND_TRUTH,
        seq: 0,
        t_mono_ns: 0,
        n_modes: t.n_modes as u32,
        status: 0,
        t_s: t.t_s,
        theta_rad: t.theta_rad,
        dtheta_rad_per_s: t.dtheta_rad_per_s,
        q_m: t.q_m,
        dq_m_per_s: t.dq_m_per_s,
        tip_deflection_m: t.tip_deflection_m,
        tip_xy_m: t.tip_xy_m,
        contact_force_n: t.contact_force_n,
        constraint_m: t.constraint_m,
        energy_j: t.energy_j,
        applied_torque_n_m: t.applied_torque_n_m,
        dt_s,
    }
}

/// The ground truth a sample of the truth channel carries, whoever published it (the tip
/// force is not on the wire: 0). The recorder's figures and the readers of a recording take
/// the truth from here, never from the emulator.
pub fn truth_of(s: &GroundTruthSample) -> Truth {
    Truth {
        t_s: s.t_s,
        n_modes: s.n_modes as usize,
        theta_rad: s.theta_rad,
        dtheta_rad_per_s: s.dtheta_rad_per_s,
        q_m: s.q_m,
        dq_m_per_s: s.dq_m_per_s,
        tip_deflection_m: s.tip_deflection_m,
        tip_xy_m: s.tip_xy_m,
        contact_force_n: s.contact_force_n,
        tip_force_axial_n: 0.0,
        tip_force_transverse_n: 0.0,
        constraint_m: s.constraint_m,
        applied_torque_n_m: s.applied_torque_n_m,
        energy_j: s.energy_j,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ground_truth_survives_the_wire() {
        let (mut arm, _) = crate::arm::build_arm(&crate::config::Scenario::default()).unwrap();
        arm.step(0.01, [0.5, -0.2]);
        let t = arm.truth();
        // what the recorder and every reader of a recording take it back as
        let back = truth_of(&ground_truth_sample(&t, 0.01));
        assert_eq!(
            back,
            Truth {
                tip_force_axial_n: 0.0,
                tip_force_transverse_n: 0.0,
                ..t
            }
        );
    }
}
