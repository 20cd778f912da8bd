//! `flexhil identify`: the tip mass of an emulated arm recovered from a recording of a HIL run
//! whose emulator had 0.27 kg where the scenario (and the identification's start) says 0.2.

use crate::common::*;
use crate::shadow::scenario;

/// A 10 s run of `settings` with the emulator's tip mass at 0.27 kg, and `identify` of it.
fn identify_tip_mass(tag: &str, settings: &[&str]) -> (f64, String) {
    let dir = tempfile::tempdir().unwrap();
    let cfg = scenario(dir.path(), "run.toml", settings);
    let run = dir.path().join("run");
    let d = domain(tag);
    let emu = format!("{} --set plant.m2_kg=0.27", bin("plant-emulator").display());
    let o = run_in(
        &[
            "--duration",
            "10",
            "--no-rt",
            "--config",
            &cfg,
            "--driver",
            &emu,
        ],
        &d,
        &run,
    );
    assert_completed(&o);
    let out = dir.path().join("identified.toml");
    let o = flexhil(&[
        "identify",
        run.to_str().unwrap(),
        "--param",
        "m2_kg",
        "--out",
        out.to_str().unwrap(),
    ]);
    let text = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(
        o.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    eprintln!("{text}");
    let s = flexhil_scenario::config::Scenario::load(&out).unwrap();
    assert_eq!(
        flexhil_scenario::config::Scenario::load(&run.join("config.toml"))
            .unwrap()
            .plant
            .m2_kg,
        0.2,
        "the run's scenario (the start) keeps the default"
    );
    (s.plant.m2_kg, text)
}

#[test]
fn the_tip_mass_is_recovered_within_2_percent_from_a_10_s_recording() {
    let (m2, text) = identify_tip_mass("idclean", &[]);
    assert!((m2 / 0.27 - 1.0).abs() < 0.02, "{m2}\n{text}");
    assert!(
        text.contains("plant.m2_kg (kg)") && text.contains("± "),
        "{text}"
    );
    assert!(text.contains("before → after"), "{text}");
}

#[test]
fn the_tip_mass_is_recovered_within_2_percent_through_sensor_noise() {
    let (m2, text) = identify_tip_mass(
        "idnoisy",
        &[
            "reference.frequency_hz=0.5",
            "reference.amplitude_rad=0.2",
            "sensors.seed=7",
            "sensors.angle_rad.noise_std=1e-5",
            "sensors.velocity_rad_per_s.noise_std=1e-3",
            "sensors.deflection_m.noise_std=1e-5",
            "sensors.force_n.noise_std=0.02",
        ],
    );
    assert!((m2 / 0.27 - 1.0).abs() < 0.02, "{m2}\n{text}");
}

#[test]
fn identify_refuses_bad_input_by_name() {
    let o = flexhil(&["identify", "/nonexistent", "--param", "m2_kg"]);
    assert_eq!(o.status.code(), Some(2));
    let dir = tempfile::tempdir().unwrap();
    let o = flexhil(&[
        "sim",
        "--duration",
        "0.2",
        "--out",
        dir.path().join("r").to_str().unwrap(),
    ]);
    assert!(o.status.success());
    let o = flexhil(&[
        "identify",
        dir.path().join("r").to_str().unwrap(),
        "--param",
        "mass",
    ]);
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("--param mass: allowed: m2_kg"), "{e}");
}
