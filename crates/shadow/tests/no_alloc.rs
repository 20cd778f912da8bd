//! The shadow's prediction of a sample does no heap allocation (it runs on every sample of a
//! run, beside the loop): counted with a counting global allocator over 3000 samples.

use flexhil_driver::{CommandOutcome, Drive, DriveState};
use flexhil_emulator::EmulatedArm;
use flexhil_scenario::config::Scenario;
use flexhil_shadow::Shadow;
use flexhil_wire::SensorSample;

#[global_allocator]
static A: flexhil_testkit::Counting = flexhil_testkit::Counting;

#[test]
fn observing_a_sample_does_not_allocate() {
    let s = Scenario::default();
    let (arm, _) = flexhil_scenario::arm::build_arm(&s).unwrap();
    let mut drive = EmulatedArm::new(arm);
    let mut samples = Vec::with_capacity(3000);
    for k in 0..3000u64 {
        let wake = 1_000_000_000 + k * 1_000_000;
        drive.set_wake_ns(wake);
        let tau = [0.1 * (k as f64 * 0.01).sin(), 0.05];
        let active = k >= 20;
        if active {
            drive.write(tau, CommandOutcome::Applied).unwrap();
        } else {
            drive.hold();
        }
        let mut m = drive.read().unwrap();
        m.drive_state = if active {
            DriveState::Active
        } else {
            DriveState::Inactive
        };
        m.command = if active {
            CommandOutcome::Applied
        } else {
            CommandOutcome::NotApplied
        };
        samples.push((SensorSample::from_measurement(&m, k, k, wake), tau));
    }
    let mut sh = Shadow::new(&s).unwrap();
    let mut predicted = 0;
    let n = flexhil_testkit::allocations_during(|| {
        for (x, tau) in &samples {
            if let Some(p) = sh.observe(x, Some(*tau)) {
                predicted += 1;
                assert_eq!(p.residual_theta_rad, [0.0; 2]);
            }
        }
    });
    assert_eq!(predicted, 2980);
    assert_eq!(n, 0, "{n} allocations over {predicted} predictions");
}
