//! The per-tick paths do no heap allocation: asserted with a counting global allocator.

use flexhil_control::Controller;
use flexhil_scenario::config::{ControllerKind, ForceModelKind, Scenario};
use flexhil_sim::Simulation;
#[global_allocator]
static A: flexhil_testkit::Counting = flexhil_testkit::Counting;

use flexhil_testkit::allocations_during;

#[test]
fn plant_and_controller_ticks_do_not_allocate() {
    for kind in [
        ControllerKind::Rnn,
        ControllerKind::Pid,
        ControllerKind::PdHold,
    ] {
        for fm in [ForceModelKind::Paper, ForceModelKind::Physical] {
            let mut s = Scenario::default();
            s.controller.kind = kind;
            s.contact.force_model = fm;
            s.sensors.force_n.noise_std = 0.01; // the noisy sensor path too
            s.plant.modes = 4;
            // a 16-bit encoder differenced over 4 ticks: the rates from the tracking observer
            s.sensors.angle_rad.quantum = std::f64::consts::TAU / 65536.0;
            s.sensors.velocity_source = flexhil_scenario::config::VelocitySource::AngleDifference;
            s.sensors.velocity_window_ticks = 4;
            let mut sim = Simulation::new(&s).unwrap();
            sim.tick(); // first tick outside: nothing lazy may hide in it either
            let n = allocations_during(|| {
                for _ in 0..2000 {
                    std::hint::black_box(sim.tick());
                }
            });
            assert_eq!(n, 0, "{kind:?}/{fm:?}: {n} allocations in 2000 ticks");
        }
    }
}

#[test]
fn a_stiff_beams_gauss_legendre_ticks_do_not_allocate() {
    // 4 modes, EI = 5 N·m²: the plant runs Gauss–Legendre substeps, on a rigid surface (with
    // its projection) and in free motion
    for contact in [
        flexhil_scenario::config::ContactKind::Rigid,
        flexhil_scenario::config::ContactKind::None,
    ] {
        let mut s = Scenario::default();
        s.plant.modes = 4;
        s.plant.ei_n_m2 = 5.0;
        s.contact.model = contact;
        if contact == flexhil_scenario::config::ContactKind::None {
            s.controller.kind = ControllerKind::PdHold;
        }
        let mut sim = Simulation::new(&s).unwrap();
        assert_eq!(sim.arm.plant.scheme(), flexhil_plant::Scheme::Gauss2);
        sim.tick();
        let n = allocations_during(|| {
            for _ in 0..500 {
                std::hint::black_box(sim.tick());
            }
        });
        assert_eq!(n, 0, "{contact:?}: {n} allocations in 500 ticks");
    }
}

#[test]
fn the_counter_sees_allocations() {
    let n = allocations_during(|| {
        std::hint::black_box(vec![1u8; 10]);
    });
    assert!(n >= 1);
}

#[test]
fn a_controller_step_alone_does_not_allocate() {
    let s = Scenario::default();
    let mut sim = Simulation::new(&s).unwrap();
    let m = sim.arm.measure();
    let c = &mut sim.controller;
    c.step(&m);
    let n = allocations_during(|| {
        for _ in 0..1000 {
            std::hint::black_box(c.step(&m));
        }
    });
    assert_eq!(n, 0);
}
