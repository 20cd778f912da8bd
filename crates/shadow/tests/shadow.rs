//! The shadow against the emulator as the "hardware", in one process: the emulator's drive
//! (the plant behind the `Drive` trait), the drive's lifecycle and deadline gate, and the
//! scenario's controller, cycle by cycle on an uneven clock, with late commands; the shadow
//! fed what a subscriber sees (the sensor samples and the commands).

use flexhil_driver::lifecycle::Lifecycle;
use flexhil_driver::{CommandOutcome, Drive, DriveState};
use flexhil_emulator::EmulatedArm;
use flexhil_scenario::config::Scenario;
use flexhil_shadow::{replay, Field, ShadowSummary};
use flexhil_wire::{shadow_status, SensorSample, ShadowSample, TorqueCommandSample};

/// `ticks` cycles of the emulator built from `hardware`, driven by `hardware`'s controller;
/// every 997th command is withheld for 5 cycles (held, then the safe action).
fn emulate(hardware: &Scenario, ticks: u64) -> (Vec<SensorSample>, Vec<TorqueCommandSample>) {
    let (arm, hold) = flexhil_scenario::arm::build_arm(hardware).unwrap();
    let pose = arm.truth().theta_rad;
    let mut controller = flexhil_assembly::controller(hardware, Some(pose), hold);
    let mut drive = EmulatedArm::new(arm);
    let mut life = Lifecycle::new(hardware.hil.deadline, hardware.hil.activation_ticks);
    let (mut sensor, mut command) = (Vec::new(), Vec::new());
    let mut wake = 1_000_000_000u64;
    let mut last: Option<TorqueCommandSample> = None;
    let mut t_zero = None;
    let mut rng = 0x2545_f491_4f6c_dd1du64;
    for k in 0..ticks {
        // an uneven clock: 1 ms ± 150 µs
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        wake += 850_000 + rng % 300_000;
        drive.set_wake_ns(wake);
        let withheld = k % 997 < 5 && k > 100;
        let on_time = last.filter(|_| !withheld).map(|c| c.tau_n_m);
        let plan = life.tick(on_time);
        if plan.activated {
            t_zero = sensor.last().map(|s: &SensorSample| s.t_mono_ns);
        }
        match plan.state {
            DriveState::Active => drive.write(plan.tau_n_m, plan.outcome).unwrap(),
            _ => drive.hold(),
        }
        let mut m = drive.read().unwrap();
        m.t_s = t_zero.map_or(0.0, |z| (wake - z) as f64 * 1e-9);
        m.drive_state = plan.state;
        m.command = plan.outcome;
        let s = SensorSample::from_measurement(&m, k, k, wake);
        sensor.push(s);
        let tau = flexhil_control::Controller::step(&mut controller, &m).tau_n_m;
        let c = TorqueCommandSample {
            version: flexhil_wire::WIRE_VERSION,
            seq: k,
            answers_seq: k,
            tau_n_m: tau,
            ..Default::default()
        };
        command.push(c);
        last = Some(c);
    }
    (sensor, command)
}

fn shadow_of(
    model: &Scenario,
    hardware: &Scenario,
    ticks: u64,
) -> (ShadowSummary, Vec<ShadowSample>, Vec<SensorSample>) {
    let (sensor, command) = emulate(hardware, ticks);
    let (sh, out) = replay::replay(model, &sensor, &replay::answers(&command)).unwrap();
    (sh.summary(model.shadow.horizon_s), out, sensor)
}

#[test]
fn the_emulator_with_the_same_scenario_leaves_residuals_of_exactly_zero() {
    let s = Scenario::default();
    let (summary, out, sensor) = shadow_of(&s, &s, 3000);
    println!("{summary}");
    let active = sensor
        .iter()
        .filter(|x| x.drive_state == DriveState::Active as u32)
        .count();
    assert_eq!(out.len(), active, "every active sample predicted");
    assert_eq!(summary.restarts, 0);
    // held and safe-action intervals were in the run and predicted too
    let outcome = |o: CommandOutcome| sensor.iter().filter(|x| x.command == o as u32).count();
    assert!(outcome(CommandOutcome::Held) > 0 && outcome(CommandOutcome::SafeAction) > 0);
    for x in &out {
        for f in Field::ALL {
            assert_eq!(f.residual(x), 0.0, "{f:?} at seq {}", x.predicts_seq);
        }
    }
    for f in &summary.fields {
        assert_eq!((f.rms, f.max_abs), (0.0, 0.0), "{f:?}");
    }
    assert!(summary.horizons >= 29, "{summary:?}");
    assert!(out.iter().any(|x| x.status & shadow_status::ANCHORED != 0));
}

/// The default scenario with a livelier reference (0.5 Hz instead of 0.02 Hz): the paper's
/// slow sweep barely accelerates the arm, and a mass shows only in accelerations.
fn lively() -> Scenario {
    let mut s = Scenario::default();
    s.reference.frequency_hz = 0.5;
    s.reference.amplitude_rad = 0.2;
    s
}

#[test]
fn a_heavier_tip_mass_shows_in_the_residuals_and_where() {
    let model = lively();
    let mut hw = model.clone();
    hw.plant.m2_kg = 0.27;
    let (summary, _, _) = shadow_of(&model, &hw, 3000);
    println!("{summary}");
    let f = |k: &str| summary.field(k).unwrap().clone();
    for k in [
        "theta1_rad",
        "dtheta1_rad_per_s",
        "tip_force_axial_n",
        "tip_deflection_m",
    ] {
        assert!(f(k).rms > 0.0, "{k}: {:?}", f(k));
    }
    // the tip mass loads the beam: its deflection and the tip force carry the residual, far
    // above the angles' rounding
    assert!(
        f("tip_deflection_m").max_abs > 1e-5,
        "{:?}",
        f("tip_deflection_m")
    );
    assert!(
        f("tip_force_axial_n").max_abs > 1e-3,
        "{:?}",
        f("tip_force_axial_n")
    );
}

#[test]
fn joint_friction_shows_in_that_joints_rate() {
    let model = lively();
    let mut hw = model.clone();
    hw.plant.joint_friction_n_m_s_per_rad = [0.5, 0.0];
    let (summary, _, _) = shadow_of(&model, &hw, 3000);
    println!("{summary}");
    let f = |k: &str| summary.field(k).unwrap().clone();
    assert!(f("dtheta1_rad_per_s").rms > 0.0);
    // where: joint 1's rate residual follows the angle it travelled, against the motion
    let g = &summary.signature[0];
    assert!(g.with_angle_change.unwrap() < -0.95, "{g:?}");
    assert!(g.with_rate_change.unwrap().abs() < 0.5, "{g:?}");
    assert!(g.reading().starts_with("friction-like"), "{g:?}");
}

#[test]
fn an_exceeded_bound_is_named() {
    let mut model = Scenario::default();
    model.shadow.valid.tip_force_n = 1e-6;
    let mut hw = model.clone();
    hw.plant.m2_kg = 0.27;
    let (summary, out, _) = shadow_of(&model, &hw, 1500);
    let faults = summary.faults();
    assert!(!faults.is_empty(), "{summary}");
    assert!(faults[0].contains("tip force"), "{faults:?}");
    assert!(out
        .iter()
        .any(|x| x.status & shadow_status::OUT_OF_BOUND != 0));
    // the same bound is met by the matching model
    let (summary, _, _) = shadow_of(&model, &model, 1500);
    assert!(summary.faults().is_empty());
}

#[test]
fn samples_the_shadow_never_received_are_counted_and_said_not_only_a_restart() {
    let s = Scenario::default();
    let (sensor, command) = emulate(&s, 3000);
    assert!(sensor[1500].drive_state == DriveState::Active as u32);
    // a shadow stopped for a second: 1 008 samples overwritten in its buffer, never seen
    let seen: Vec<SensorSample> = sensor
        .iter()
        .filter(|x| !(1200..1200 + 1008).contains(&x.seq))
        .copied()
        .collect();
    let (sh, _) = replay::replay(&s, &seen, &replay::answers(&command)).unwrap();
    let summary = sh.summary(s.shadow.horizon_s);
    assert_eq!(summary.missed, 1008, "{summary:?}");
    assert_eq!(summary.restarts, 1, "{summary:?}");
    let text = summary.to_string();
    assert!(
        text.contains("(1 restarted after a lost sample or command; 1008 samples of the drive never received, not predicted)"),
        "{text}"
    );
    assert!(
        summary.end_line().contains("1008 samples never received"),
        "{}",
        summary.end_line()
    );
    assert!(
        summary
            .faults()
            .iter()
            .any(|f| f.contains("never received 1008 of the drive's samples")),
        "{:?}",
        summary.faults()
    );
    // and a shadow that saw everything says nothing of it
    let (sh, _) = replay::replay(&s, &sensor, &replay::answers(&command)).unwrap();
    let all = sh.summary(s.shadow.horizon_s);
    assert_eq!(all.missed, 0);
    assert!(
        !all.to_string().contains("never received") && all.faults().is_empty(),
        "{all}"
    );
}
