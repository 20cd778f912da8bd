//! The shipped scenario files parse, validate and say what the docs say they say.

use flexhil_scenario::config::{ContactKind, ForceModelKind, Scenario, DEFAULT_TOML};
use std::path::Path;

fn root() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
}

#[test]
fn default_toml_is_the_built_in_default() {
    let s = Scenario::from_toml_str(DEFAULT_TOML, "default.toml").unwrap();
    assert_eq!(
        s,
        Scenario::default(),
        "config/default.toml and the code defaults disagree"
    );
    assert_eq!(s.contact.model, ContactKind::Rigid);
    assert_eq!(s.contact.force_model, ForceModelKind::Paper);
}

#[test]
fn physical_toml_differs_only_in_the_force_model_and_its_force_loop() {
    let s = Scenario::load(&root().join("config/physical.toml")).unwrap();
    let mut d = Scenario::default();
    d.contact.force_model = ForceModelKind::Physical;
    d.reference.force_ramp_s = 4.0;
    d.reference.force_initial_n = 1.0;
    d.initial.static_force_n = 1.0;
    d.controller.hybrid.force_integral_per_s = 0.0;
    d.controller.hybrid.deflection_in_geometry = true;
    d.controller.hybrid.normal_damping_n_s_per_m = 0.0;
    assert_eq!(s, d);
}

#[test]
fn a_scenario_round_trips_through_toml() {
    let s = Scenario::default();
    let back = Scenario::from_toml_str(&s.to_toml(), "round trip").unwrap();
    assert_eq!(s, back);
}

#[test]
fn an_empty_file_is_the_default() {
    assert_eq!(
        Scenario::from_toml_str("", "empty").unwrap(),
        Scenario::default()
    );
}

#[test]
fn settings_apply_dotted_keys_and_bad_ones_are_named() {
    let s = Scenario::default();
    let t = s
        .with_settings(
            &[
                "plant.m2_kg=0.27".into(),
                "plant.joint_friction_n_m_s_per_rad=[0.5, 0.0]".into(),
                "shadow.valid.tip_force_n=2".into(),
            ],
            "--set",
        )
        .unwrap();
    assert_eq!(t.plant.m2_kg, 0.27);
    assert_eq!(t.plant.joint_friction_n_m_s_per_rad, [0.5, 0.0]);
    assert_eq!(t.shadow.valid.tip_force_n, 2.0);
    let e = s
        .with_settings(&["plant.m2_kg".into()], "--set")
        .unwrap_err();
    assert!(e.to_string().contains("KEY=VALUE"), "{e}");
    let e = s
        .with_settings(&["plant.m2_kg=-1".into()], "--set")
        .unwrap_err();
    assert!(e.to_string().contains("plant.m2_kg"), "{e}");
    let e = s
        .with_settings(&["plant.mass=1".into()], "--set")
        .unwrap_err();
    assert!(e.to_string().contains("mass"), "{e}");
    // the shadow's horizon is at least one control period
    let e = s
        .with_settings(&["shadow.horizon_s=0.0001".into()], "--set")
        .unwrap_err();
    assert!(e.to_string().contains("shadow.horizon_s"), "{e}");
}
