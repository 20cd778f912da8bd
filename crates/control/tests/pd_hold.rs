//! `pd-hold`: its target when the scenario names none.
use flexhil_control::pd_hold::PdHold;
use flexhil_control::Controller;
use flexhil_control::Measurement;

fn at(theta_rad: [f64; 2]) -> Measurement {
    Measurement {
        theta_rad,
        ..Measurement::default()
    }
}

#[test]
fn without_a_target_it_holds_the_pose_of_its_first_measurement() {
    let mut c = PdHold {
        theta_rad: None,
        kp_n_m_per_rad: [50.0, 40.0],
        kd_n_m_s_per_rad: [5.0, 5.0],
        feedforward_n_m: [0.5, -0.25],
    };
    // where the drive says the arm starts: only the feed-forward acts there
    assert_eq!(c.step(&at([0.4, 1.1])).tau_n_m, [0.5, -0.25]);
    assert_eq!(c.theta_rad, Some([0.4, 1.1]));
    // and it pulls back to it from anywhere after
    let tau = c.step(&at([0.5, 1.0])).tau_n_m;
    assert!((tau[0] - (50.0 * -0.1 + 0.5)).abs() < 1e-12, "{tau:?}");
    assert!((tau[1] - (40.0 * 0.1 - 0.25)).abs() < 1e-12, "{tau:?}");
}
