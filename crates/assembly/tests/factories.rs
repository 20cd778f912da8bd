//! The factories: the controller process's controller is the offline one, built without an
//! arm, and starts where the drive says the arm is.

use flexhil_assembly::{controller, process_controller};
use flexhil_control::{AnyController, Controller, Measurement};
use flexhil_scenario::arm::{build_arm, hold_torque_n_m};
use flexhil_scenario::config::{ControllerKind, Scenario};

#[test]
fn the_hold_torque_from_the_model_is_the_placed_arms() {
    let mut s = Scenario::default();
    s.initial.static_force_n = 5.0;
    let (_, hold) = build_arm(&s).unwrap();
    assert_eq!(hold_torque_n_m(&s).unwrap(), hold);
    assert_ne!(
        hold, [0.0; 2],
        "a start pressing on the surface needs a torque"
    );
}

#[test]
fn the_processs_law_answers_as_the_offline_one_bit_for_bit() {
    let s = Scenario::default();
    let (mut arm, hold) = build_arm(&s).unwrap();
    let mut offline = controller(&s, Some(arm.truth().theta_rad), hold);
    let mut process = process_controller(&s, None).unwrap();
    let truth = arm.truth();
    let m = arm.measure_truth(&truth);
    for k in 0..50 {
        let m = Measurement {
            t_s: k as f64 * s.timing.control_period_s,
            ..m
        };
        assert_eq!(offline.step(&m), process.step(&m), "step {k}");
    }
}

#[test]
fn the_processs_pd_hold_starts_at_the_first_measurement_unless_the_scenario_names_a_pose() {
    let mut s = Scenario::default();
    s.controller.kind = ControllerKind::PdHold;
    let hold = hold_torque_n_m(&s).unwrap();
    match process_controller(&s, None).unwrap() {
        AnyController::PdHold(p) => {
            assert_eq!(p.theta_rad, None, "no arm is built to learn the start");
            assert_eq!(p.feedforward_n_m, hold);
        }
        c => panic!("not pd-hold: {c:?}"),
    }
    s.controller.pd_hold.theta_rad = Some([0.4, 1.0]);
    match process_controller(&s, None).unwrap() {
        AnyController::PdHold(p) => assert_eq!(p.theta_rad, Some([0.4, 1.0])),
        c => panic!("not pd-hold: {c:?}"),
    }
}

#[test]
fn only_pd_hold_builds_the_plant_model_in_the_controller_process() {
    let mut s = Scenario::default();
    // a plant the model refuses: only pd-hold's feed-forward needs the model
    s.plant.modes = 7;
    for kind in [
        ControllerKind::Rnn,
        ControllerKind::Pid,
        ControllerKind::OpenLoop,
    ] {
        s.controller.kind = kind;
        assert!(process_controller(&s, None).is_ok(), "{kind:?}");
    }
    s.controller.kind = ControllerKind::PdHold;
    assert!(process_controller(&s, None).is_err());
}
