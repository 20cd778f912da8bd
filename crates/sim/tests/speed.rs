//! `flexhil bench`'s measurement: the scenario and its trivial-controller twin, alternating.

use flexhil_scenario::config::{ControllerKind, Scenario};
use flexhil_sim::speed::measure;

#[test]
fn the_scenario_is_measured_beside_the_same_with_pd_hold() {
    let s = Scenario::default();
    assert_eq!(s.controller.kind, ControllerKind::Rnn);
    let mut runs = 0;
    let r = measure(&s, 0.2, 3, || runs += 1).unwrap();
    assert_eq!(runs, 6, "3 rounds of 2 runs");
    let t = r.trivial.as_ref().expect("a trivial twin for the rnn law");
    assert_eq!((r.scenario.0.len(), t.0.len(), r.ratios.len()), (3, 3, 3));
    for x in r.scenario.0.iter().chain(&t.0).chain(&r.ratios) {
        assert!(x.is_finite() && *x > 0.0, "{r:?}");
    }
    assert!(r.scenario.worst() <= r.scenario.median() && r.scenario.median() <= r.scenario.best());
    let text = r.to_string();
    assert!(
        text.contains("same with pd-hold")
            && text.contains("the aim: ≥ 0.85")
            && !text.contains("issue"),
        "{text}"
    );
}

#[test]
fn a_trivial_scenario_is_measured_alone() {
    let mut s = Scenario::default();
    s.controller.kind = ControllerKind::PdHold;
    let r = measure(&s, 0.1, 2, || {}).unwrap();
    assert!(r.trivial.is_none() && r.ratios.is_empty(), "{r:?}");
    assert!(!r.to_string().contains("ratio"));
}

#[test]
fn repeat_and_duration_out_of_range_are_refused_with_what_is_allowed() {
    let s = Scenario::default();
    let e = measure(&s, 1.0, 0, || panic!("nothing runs")).unwrap_err();
    assert_eq!(e.to_string(), "--repeat 0: allowed: 1 to 1000");
    assert_eq!(e.exit_code(), 2);
    let e = measure(&s, -1.0, 3, || panic!("nothing runs")).unwrap_err();
    assert!(e.to_string().starts_with("--duration -1: allowed"), "{e}");
    assert_eq!(flexhil_sim::speed::runs(&s, 3), 6);
}
