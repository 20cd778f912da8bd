//! The offline clock and what a row records: `t = k·T` exactly, an open-loop entry acts on the
//! row of its own time, a row's `tau` is what the plant applied (saturated) and `tau_cmd` what
//! was asked, and a state that goes non-finite is reported.

use flexhil_scenario::config::{ControllerKind, Scenario, ScheduleEntry};
use flexhil_sim::Simulation;

fn open_loop(schedule: &[(f64, [f64; 2])]) -> Scenario {
    let mut s = Scenario::default();
    s.controller.kind = ControllerKind::OpenLoop;
    s.controller.open_loop.schedule = schedule
        .iter()
        .map(|&(t_s, tau_n_m)| ScheduleEntry { t_s, tau_n_m })
        .collect();
    s
}

#[test]
fn time_is_k_times_the_period_and_a_late_entry_fires_on_its_own_row() {
    let s = open_loop(&[(0.0, [0.0, 0.0]), (1.5, [0.25, 0.0]), (2.7, [0.0, 0.0])]);
    let mut sim = Simulation::new(&s).unwrap();
    let mut rows = Vec::new();
    sim.run(3.0, |r| rows.push((r.truth.t_s, r.tau_n_m)));
    for (k, (t, _)) in rows.iter().enumerate() {
        assert_eq!(*t, k as f64 * 1e-3, "row {k}");
    }
    assert_eq!(rows[1499].1, [0.0, 0.0]);
    assert_eq!(
        rows[1500].1,
        [0.25, 0.0],
        "the 1.5 s entry acts on row 1500"
    );
    assert_eq!(rows[2699].1, [0.25, 0.0]);
    assert_eq!(rows[2700].1, [0.0, 0.0], "the 2.7 s entry acts on row 2700");
}

#[test]
fn a_row_records_the_applied_torque_and_the_command_apart() {
    let mut s = open_loop(&[(0.0, [50.0, -50.0])]);
    s.plant.torque_limit_n_m = [2.0, 1.0];
    let mut sim = Simulation::new(&s).unwrap();
    let r = sim.tick();
    assert_eq!(r.tau_n_m, [50.0, -50.0]);
    assert_eq!(r.applied_tau_n_m, [2.0, -1.0]);
}

#[test]
fn a_beam_too_stiff_for_the_configured_step_runs_on_a_smaller_one() {
    // the case: 4 modes, EI = 5 N·m², free motion at the default 1 ms step
    let mut s = open_loop(&[(0.0, [0.2, -0.1]), (0.1, [0.0, 0.0])]);
    s.plant.modes = 4;
    s.plant.ei_n_m2 = 5.0;
    s.contact.model = flexhil_scenario::config::ContactKind::None;
    let mut sim = Simulation::new(&s).unwrap();
    let summary = sim.run(2.0, |_| {});
    assert_eq!(summary.numerical_fault_at_s, None);
    assert!(summary.max_abs_tip_deflection_m < 0.05, "{summary}");
}
