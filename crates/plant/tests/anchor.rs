//! `Plant::anchor`: the measured coordinates set, the unmeasured modal state kept; an anchor on
//! the plant's own values changes nothing, bit for bit, the carried trigonometry included.

use crate::common::*;
use flexhil_plant::contact::{ContactModel, ForceModel};
use flexhil_plant::Arm;

#[test]
fn anchoring_on_its_own_state_changes_nothing_and_on_another_moves_only_the_measured() {
    let spec = spec(2, ContactModel::Rigid, ForceModel::Physical);
    let mut a = Arm::new(&spec).unwrap();
    a.plant.place_on_surface(0.4, 0.1, 0.0).unwrap();
    let mut b = a.clone();
    for k in 0..300 {
        let tau = [0.2 * (k as f64 * 0.02).sin(), 0.1];
        a.step(1e-3, tau);
        b.step(1e-3, tau);
        let t = b.truth();
        // every 7 steps: anchored on its own measurement
        if k % 7 == 0 {
            b.plant
                .anchor(t.theta_rad, t.dtheta_rad_per_s, Some(t.tip_deflection_m));
        }
    }
    let (ta, tb) = (a.truth(), b.truth());
    assert_eq!(ta, tb, "bit for bit");
    // another state: θ, θ̇, w_E moved; the modal rates kept; the split of w_E moves mode 1
    let before = b.truth();
    b.plant.anchor(
        [before.theta_rad[0] + 1e-3, before.theta_rad[1]],
        [0.3, -0.2],
        Some(before.tip_deflection_m + 1e-4),
    );
    let after = b.truth();
    // on the rigid surface the measured joints are put back on it by their smallest change
    // (Euclidean): the anchored θ is the measured one less a step along ∂Ω/∂θ, no farther
    // than the measurement was off
    assert!(
        after.constraint_m.abs() < 1e-12,
        "Ω = {:e}",
        after.constraint_m
    );
    let d = [
        after.theta_rad[0] - before.theta_rad[0] - 1e-3,
        after.theta_rad[1] - before.theta_rad[1],
    ];
    assert!(d[0].hypot(d[1]) <= 1e-3, "{d:?}");
    let dv = [
        after.dtheta_rad_per_s[0] - 0.3,
        after.dtheta_rad_per_s[1] + 0.2,
    ];
    // the rate correction is along the same normal as the angle's
    assert!((d[0] * dv[1] - d[1] * dv[0]).abs() < 1e-3 * d[0].hypot(d[1]) * dv[0].hypot(dv[1]));
    assert!((after.tip_deflection_m - before.tip_deflection_m - 1e-4).abs() < 1e-15);
    assert_eq!(after.q_m[1], before.q_m[1]);
    assert_eq!(after.dq_m_per_s, before.dq_m_per_s);
}
