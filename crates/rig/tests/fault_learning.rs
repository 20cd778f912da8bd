//! The controller on a drive fault: it neither learns nor integrates from a sample of a drive
//! in fault — even one whose `command` (wrongly) says applied — and goes on learning once the
//! drive is active again.

use flexhil_control::AnyController;
use flexhil_rig::controller::answer;
use flexhil_scenario::config::Scenario;
use flexhil_wire::{CommandOutcome, DriveState, FaultCode, SensorSample, WIRE_VERSION};

fn weights(c: &AnyController) -> String {
    match c {
        AnyController::Hybrid(h) => format!("{:?}", h.weights().expect("the rnn law")),
        _ => panic!("the default controller is the rnn law"),
    }
}

#[test]
fn no_learning_from_a_faulted_drive_even_if_its_sample_says_applied() {
    let s = Scenario::default();
    let (arm, hold) = flexhil_scenario::arm::build_arm(&s).unwrap();
    let mut c = flexhil_assembly::controller(&s, Some(arm.truth().theta_rad), hold);
    let theta = arm.truth().theta_rad;
    let mut seq = 0u64;
    let mut feed = |c: &mut AnyController, state: DriveState, fault: FaultCode, n: u64| {
        for _ in 0..n {
            let x = SensorSample {
                version: WIRE_VERSION,
                drive_state: state as u32,
                command: CommandOutcome::Applied as u32,
                fault_code: fault as u32,
                seq,
                tick: seq,
                t_mono_ns: seq * 1_000_000,
                t_s: seq as f64 * 1e-3,
                // off the reference: a tracking error the networks learn from
                theta_rad: [theta[0] + 0.05, theta[1]],
                ..SensorSample::default()
            };
            answer(c, &x, seq, x.t_mono_ns);
            seq += 1;
        }
    };
    let w0 = weights(&c);
    feed(&mut c, DriveState::Active, FaultCode::None, 200);
    let w1 = weights(&c);
    assert_ne!(
        w0, w1,
        "an active drive's applied samples teach the networks"
    );
    feed(&mut c, DriveState::Fault, FaultCode::Encoder, 500);
    assert_eq!(
        weights(&c),
        w1,
        "nothing learnt while the drive is in fault"
    );
    feed(&mut c, DriveState::Active, FaultCode::None, 50);
    assert_ne!(weights(&c), w1, "learning again once active");
}
