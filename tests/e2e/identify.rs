//! `flexhil identify`: the tip mass of an emulated arm recovered from a recording of a HIL run
//! whose emulator had 0.27 kg where the scenario (and the identification's start) says 0.2.

use crate::common::*;
use crate::shadow::scenario;
use std::path::PathBuf;

/// A 10 s run of `settings` with the emulator's tip mass at 0.27 kg, and `identify` of it.
fn identify_tip_mass(tag: &str, settings: &[&str]) -> (f64, String) {
    let dir = tempfile::tempdir().unwrap();
    let run = record(dir.path(), tag, settings, "plant.m2_kg=0.27");
    identify_m2(dir.path(), &run, &[])
}

/// A 10 s HIL run of `settings` (the start: the scenario's 0.2 kg) with the emulator's
/// `truth` (`--set` of the emulator); returns the run folder.
fn record(dir: &std::path::Path, tag: &str, settings: &[&str], truth: &str) -> PathBuf {
    let cfg = scenario(dir, "run.toml", settings);
    let run = dir.join("run");
    let d = domain(tag);
    let emu = format!("{} --set {truth}", bin("plant-emulator").display());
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
    run
}

/// `identify RUN --param m2_kg` with `extra` arguments: the estimate and the output.
fn identify_m2(dir: &std::path::Path, run: &std::path::Path, extra: &[&str]) -> (f64, String) {
    let out = dir.join("identified.toml");
    let mut args = vec![
        "identify",
        run.to_str().unwrap(),
        "--param",
        "m2_kg",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let o = flexhil(&args);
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

/// The standard error `identify` prints for `key`.
fn std_error(text: &str, key: &str) -> f64 {
    let line = text.lines().find(|l| l.contains(key)).unwrap();
    let mut words = line.split_whitespace();
    words.find(|w| *w == "±").unwrap();
    words.next().unwrap().parse().unwrap()
}

#[test]
fn the_tip_mass_is_right_and_its_error_honest_on_16_bit_encoders_noise_and_friction() {
    // a harsher case than the one above: 16-bit encoders with 2e-5 rad of noise on top,
    // 1e-3 rad/s on the rates, 0.05 N on the force, joint friction, the default slow
    // reference; truth 0.28 kg, started from 0.2 (the fit was 0.2152 ± 0.0016 after 8 s)
    let dir = tempfile::tempdir().unwrap();
    let run = record(
        dir.path(),
        "idharsh",
        &[
            "plant.joint_friction_n_m_s_per_rad=[0.3,0.1]",
            "sensors.seed=7",
            "sensors.angle_rad.quantum=9.587379924285257e-5",
            "sensors.angle_rad.noise_std=2e-5",
            "sensors.velocity_rad_per_s.noise_std=1e-3",
            "sensors.force_n.noise_std=0.05",
        ],
        "plant.m2_kg=0.28",
    );
    let (m2, text) = identify_m2(dir.path(), &run, &[]);
    let se = std_error(&text, "plant.m2_kg (kg)");
    assert!((m2 / 0.28 - 1.0).abs() < 0.02, "{m2}\n{text}");
    assert!(
        se > 0.0 && (m2 - 0.28).abs() <= 3.0 * se,
        "{m2} ± {se}\n{text}"
    );
    assert!(text.contains("horizons of 0.1 s"), "{text}");
    // 0.5 s horizons: 5 times fewer, so a looser bound (runs gave 0.2700–0.2816, 1–4 σ);
    // the summary names their length
    let (m2, text) = identify_m2(dir.path(), &run, &["--horizon", "0.5"]);
    assert!((m2 / 0.28 - 1.0).abs() < 0.05, "{m2}\n{text}");
    assert!(text.contains("horizons of 0.5 s"), "{text}");
}

/// The issue's sensors again, with the joint friction unknown to the model (the scenario says
/// none, the emulator has `[0.3, 0.1]`) and the 0.5 Hz sweep as the excitation: the tip mass
/// and both frictions fitted together, each within 5 % and 3 standard errors of the truth.
#[test]
fn the_tip_mass_and_the_joint_frictions_are_fitted_together_through_noise() {
    let dir = tempfile::tempdir().unwrap();
    let run = record(
        dir.path(),
        "idfric",
        &[
            "reference.frequency_hz=0.5",
            "reference.amplitude_rad=0.2",
            "sensors.seed=7",
            "sensors.angle_rad.quantum=9.587379924285257e-5",
            "sensors.angle_rad.noise_std=2e-5",
            "sensors.velocity_rad_per_s.noise_std=1e-3",
            "sensors.force_n.noise_std=0.05",
        ],
        "plant.m2_kg=0.28 --set plant.joint_friction_n_m_s_per_rad=[0.3,0.1]",
    );
    let (_, text) = identify_m2(dir.path(), &run, &["--param", "joint_friction"]);
    for (key, truth) in [
        ("plant.m2_kg (kg)", 0.28),
        ("plant.joint_friction_n_m_s_per_rad[0]", 0.3),
        ("plant.joint_friction_n_m_s_per_rad[1]", 0.1),
    ] {
        let line = text.lines().find(|l| l.contains(key)).unwrap();
        let words: Vec<&str> = line.split_whitespace().collect();
        let at = words.iter().position(|w| *w == "±").unwrap();
        let est: f64 = words[at - 1].parse().unwrap();
        let se = std_error(&text, key);
        assert!((est / truth - 1.0).abs() < 0.05, "{key}: {est}\n{text}");
        assert!(
            (est - truth).abs() <= 3.0 * se,
            "{key}: {est} ± {se}\n{text}"
        );
    }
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

#[test]
fn a_parameter_the_run_does_not_move_is_said_not_identifiable() {
    // a wall's stiffness on a rigid surface: no effect on any residual
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("r");
    let o = flexhil(&["sim", "--duration", "2", "--out", run.to_str().unwrap()]);
    assert!(o.status.success());
    let o = flexhil(&[
        "identify",
        run.to_str().unwrap(),
        "--param",
        "m2_kg",
        "--param",
        "wall_stiffness",
        "--out",
        dir.path().join("id.toml").to_str().unwrap(),
    ]);
    let text = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(o.status.success(), "{text}");
    let line = |k: &str| text.lines().find(|l| l.contains(k)).unwrap().to_owned();
    assert!(
        line("contact.stiffness_n_per_m").contains("not identifiable from this run"),
        "{text}"
    );
    assert!(line("plant.m2_kg").contains("± "), "{text}");
}
