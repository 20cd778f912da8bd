//! `flexhil run --shadow`: the model beside the drive, through the real processes. The
//! emulator with the run's own scenario is predicted exactly (every residual 0, bit for bit,
//! and the same as the offline replay of the recording); the emulator made to differ
//! (`plant-emulator --set`) shows the difference and where it comes from; the Python driver's
//! own physics (rigid links on a compliant wall) leaves a nonzero residual within a bound.

use crate::common::*;
use flexhil_shadow::{Field, ShadowSummary};
use flexhil_wire::{service, SensorSample, ShadowSample, TorqueCommandSample};
use std::path::Path;

/// A scenario file in `dir`: the default with `settings` (KEY=VALUE).
pub fn scenario(dir: &Path, name: &str, settings: &[&str]) -> String {
    let s: Vec<String> = settings.iter().map(|x| x.to_string()).collect();
    let sc = flexhil_scenario::config::Scenario::default()
        .with_settings(&s, "test")
        .unwrap();
    let p = dir.join(name);
    std::fs::write(&p, sc.to_toml()).unwrap();
    p.display().to_string()
}

/// The paper's sweep at 0.5 Hz: a mass shows only in accelerations.
const LIVELY: [&str; 2] = ["reference.frequency_hz=0.5", "reference.amplitude_rad=0.2"];

fn shadow_run(
    tag: &str,
    config: &str,
    driver: Option<&str>,
) -> (std::process::Output, tempfile::TempDir) {
    let dir = tempfile::tempdir().unwrap();
    let d = domain(tag);
    let out = dir.path().join("run");
    let mut args = vec![
        "--duration",
        "3",
        "--no-rt",
        "--shadow",
        "--config",
        config,
        "--domain",
        &d,
        "--out",
        out.to_str().unwrap(),
    ];
    if let Some(dr) = driver {
        args.extend(["--driver", dr]);
    }
    let o = flexhil_run(&args);
    eprintln!("{}", String::from_utf8_lossy(&o.stdout));
    assert!(shm_files(&d).is_empty(), "{:?}", shm_files(&d));
    (o, dir)
}

fn summary(run: &Path) -> ShadowSummary {
    serde_json::from_str(&std::fs::read_to_string(run.join("shadow.json")).unwrap()).unwrap()
}

#[test]
fn the_emulator_as_the_hardware_is_predicted_exactly() {
    let cfg_dir = tempfile::tempdir().unwrap();
    let cfg = scenario(cfg_dir.path(), "same.toml", &[]);
    let (o, dir) = shadow_run("shsame", &cfg, None);
    assert_completed(&o);
    let run = dir.path().join("run");
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("shadow model:"), "{stdout}");
    let s = summary(&run);
    // most of the 3 s (a stalled machine skips ticks: generous)
    assert!(s.predicted > 1500, "{s:?}");
    for f in &s.fields {
        assert_eq!((f.rms, f.max_abs), (0.0, 0.0), "{f:?}");
    }
    // every recorded prediction, field by field, is the measurement bit for bit
    let mcap = run.join("run.mcap");
    let shadow: Vec<ShadowSample> = flexhil_runfolder::recording::read(&mcap, service::SHADOW)
        .unwrap()
        .into_iter()
        .map(|(_, x)| x)
        .collect();
    assert_eq!(shadow.len() as u64, s.predicted);
    for x in &shadow {
        for f in Field::ALL {
            assert_eq!(f.residual(x), 0.0, "{f:?} at {}", x.predicts_seq);
        }
    }
    let schemas = flexhil_runfolder::recording::schemas(&mcap).unwrap();
    let (name, schema) = &schemas[service::SHADOW];
    assert_eq!(
        *name,
        format!("flexhil_v{}/msg/ShadowSample", flexhil_wire::WIRE_VERSION)
    );
    assert!(
        schema
            .as_str()
            .is_some_and(|t| t.contains("float64[2] residual_theta_rad")),
        "{schema}"
    );
    // the live shadow is the offline replay of the recording (what identify minimises)
    let sensor: Vec<SensorSample> = flexhil_runfolder::recording::read(&mcap, service::SENSOR)
        .unwrap()
        .into_iter()
        .map(|(_, x)| x)
        .collect();
    let cmds: Vec<TorqueCommandSample> =
        flexhil_runfolder::recording::read(&mcap, service::COMMAND)
            .unwrap()
            .into_iter()
            .map(|(_, x)| x)
            .collect();
    let sc = flexhil_scenario::config::Scenario::load(&run.join("config.toml")).unwrap();
    assert!(sc.shadow.enabled, "--shadow is in the run's scenario");
    let (_, again) =
        flexhil_shadow::replay::replay(&sc, &sensor, &flexhil_shadow::replay::answers(&cmds))
            .unwrap();
    assert_eq!(again.len(), shadow.len());
    for (a, b) in again.iter().zip(&shadow) {
        assert_eq!(
            (
                a.predicts_seq,
                a.predicted_theta_rad,
                a.predicted_tip_force_axial_n
            ),
            (
                b.predicts_seq,
                b.predicted_theta_rad,
                b.predicted_tip_force_axial_n
            )
        );
    }
}

#[test]
fn a_heavier_tip_mass_or_a_joint_friction_in_the_hardware_shows_and_where() {
    let cfg_dir = tempfile::tempdir().unwrap();
    // a bound on the tip force the heavier tip exceeds: a named fault, exit 3
    let mut settings = LIVELY.to_vec();
    settings.push("shadow.valid.tip_force_n=0.05");
    let cfg = scenario(cfg_dir.path(), "lively.toml", &settings);
    let emu = bin("plant-emulator").display().to_string();
    let (o, dir) = shadow_run(
        "shmass",
        &cfg,
        Some(&format!("{emu} --set plant.m2_kg=0.27")),
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(3), "{stdout}");
    assert!(
        stdout.contains("the model left its valid bound: tip force"),
        "{stdout}"
    );
    let s = summary(&dir.path().join("run"));
    for f in &s.fields {
        assert!(f.rms > 0.0, "{f:?}");
    }
    let j1 = &s.signature[0];
    assert!(j1.with_rate_change.unwrap() < -0.8, "{j1:?}");
    assert!(j1.reading().starts_with("inertia-like"), "{j1:?}");
    // the report draws measured against predicted and the residuals, with the bound
    let run = dir.path().join("run");
    let o = flexhil(&["report", run.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let md = std::fs::read_to_string(run.join("report.md")).unwrap();
    assert!(md.contains("## The model beside the drive"), "{md}");
    assert!(md.contains("the shadow plant of the run"), "{md}");
    assert!(
        md.contains("**Fault:** the model left its valid bound: tip force"),
        "{md}"
    );
    assert!(md.contains("inertia-like"), "{md}");
    for f in ["shadow.png", "shadow.svg"] {
        assert!(run.join(f).is_file(), "{f}");
    }
    // its axes read as the control panels' do: plain tick labels (no 1.00e1, no -6.62e-24),
    // the measurement in the controller's colour, the model in the offline simulator's
    let svg = std::fs::read_to_string(run.join("shadow.svg")).unwrap();
    let texts: Vec<&str> = svg
        .split("</text>")
        .filter_map(|t| t.rsplit_once('>').map(|(_, x)| x.trim()))
        .collect();
    let numbers: Vec<&&str> = texts
        .iter()
        .filter(|t| !t.is_empty() && t.parse::<f64>().is_ok())
        .collect();
    assert!(numbers.len() > 50, "{texts:?}");
    for n in &numbers {
        assert!(
            !n.contains('e') && !n.contains('E') && **n != "-0",
            "tick label {n}"
        );
    }
    use flexhil_report::plot::colour;
    for c in [colour::CONTROLLER, colour::OTHER] {
        let hex = format!("#{:02X}{:02X}{:02X}", c.0, c.1, c.2);
        assert!(svg.contains(&format!("stroke=\"{hex}\"")), "{hex}");
    }

    let cfg = scenario(cfg_dir.path(), "lively-free.toml", &LIVELY);
    let (o, dir) = shadow_run(
        "shfric",
        &cfg,
        Some(&format!(
            "{emu} --set plant.joint_friction_n_m_s_per_rad=[0.5,0.0]"
        )),
    );
    assert_completed(&o);
    let s = summary(&dir.path().join("run"));
    assert!(s.field("dtheta1_rad_per_s").unwrap().rms > 0.0);
    let j1 = &s.signature[0];
    assert!(j1.with_angle_change.unwrap() < -0.95, "{j1:?}");
    assert!(j1.reading().starts_with("friction-like"), "{j1:?}");
}

#[test]
fn the_python_drivers_own_physics_leaves_a_nonzero_bounded_residual() {
    let Some(py) = python() else { return };
    let cfg_dir = tempfile::tempdir().unwrap();
    // its links are rigid: it reports w_E = 0, which the shadow compares as a measurement
    let cfg = scenario(
        cfg_dir.path(),
        "py.toml",
        &[
            "shadow.valid.theta_rad=0.01",
            "shadow.valid.dtheta_rad_per_s=1.0",
            "shadow.valid.tip_force_n=20.0",
            "shadow.valid.tip_deflection_m=0.01",
        ],
    );
    let driver = format!("{py} {}", python_driver().display());
    // bounded while the drive runs on its clock under the controller's torque: under a safe
    // action (zero torque, after a stall of this shared machine) its arm may leave its
    // compliant wall, which the model's rigid surface does not let go, and after a stall its
    // own explicit integration rings; then the bound goes (a named fault). A run with fewer
    // than 500 regular predictions before a safe action is run again, at most 3 times.
    let mut clean = None;
    for attempt in 0..3 {
        let (o, dir) = shadow_run(&format!("shpy{attempt}"), &cfg, Some(&driver));
        assert_ne!(
            o.status.code(),
            Some(1),
            "{}",
            String::from_utf8_lossy(&o.stdout)
        );
        let run = dir.path().join("run");
        let s = summary(&run);
        assert!(s.predicted > 1500, "{s:?}");
        for f in &s.fields {
            if f.field != "tip_deflection_m" {
                assert!(f.rms > 0.0, "{f:?}");
            }
        }
        let mcap = run.join("run.mcap");
        let sensor: Vec<SensorSample> = flexhil_runfolder::recording::read(&mcap, service::SENSOR)
            .unwrap()
            .into_iter()
            .map(|(_, x)| x)
            .collect();
        let first_safe = sensor
            .iter()
            .find(|x| x.command == flexhil_wire::CommandOutcome::SafeAction as u32)
            .map_or(u64::MAX, |x| x.seq);
        // the horizons the driver ran on its clock (every interval under 1.5 periods: after a
        // stall its explicit integrator takes one long step, and its stiff wall rings) and
        // under the controller's commands
        let by_seq: std::collections::HashMap<u64, &SensorSample> =
            sensor.iter().map(|x| (x.seq, x)).collect();
        let all: Vec<ShadowSample> = flexhil_runfolder::recording::read(&mcap, service::SHADOW)
            .unwrap()
            .into_iter()
            .map(|(_, x): (u64, ShadowSample)| x)
            .collect();
        let regular = |x: &ShadowSample| {
            let (Some(s), Some(p)) = (
                by_seq.get(&x.predicts_seq),
                x.predicts_seq.checked_sub(1).and_then(|k| by_seq.get(&k)),
            ) else {
                return false;
            };
            s.command == flexhil_wire::CommandOutcome::Applied as u32
                && s.t_mono_ns.saturating_sub(p.t_mono_ns) < 1_500_000
        };
        let mut bad = std::collections::HashSet::new();
        for x in all.iter().filter(|x| !regular(x)) {
            bad.insert(x.horizon);
        }
        let shadow: Vec<ShadowSample> = all
            .into_iter()
            .filter(|x| !bad.contains(&x.horizon) && x.predicts_seq < first_safe)
            .collect();
        if first_safe == u64::MAX && bad.is_empty() {
            assert_completed(&o);
            assert!(!String::from_utf8_lossy(&o.stdout).contains("valid bound"));
        }
        if shadow.len() >= 500 {
            clean = Some((shadow, run, dir));
            break;
        }
        eprintln!(
            "{} predictions in regular horizons before a safe action: once more",
            shadow.len()
        );
    }
    let (shadow, run, _dir) =
        clean.expect("a run with 500 regular predictions before any safe action");
    let sc = flexhil_scenario::config::Scenario::load(&run.join("config.toml")).unwrap();
    for f in Field::ALL {
        let max = shadow
            .iter()
            .map(|x| f.residual(x).abs())
            .fold(0.0, f64::max);
        let bound = f.bound(&sc.shadow.valid);
        eprintln!(
            "{f:?}: max |residual| {max:.3e} (bound {bound}) over {} samples",
            shadow.len()
        );
        assert!(max <= bound, "{f:?}: {max} > {bound}");
    }
}

#[test]
fn an_outsiders_sensor_samples_and_commands_are_never_modelled() {
    // a rogue copying every sensor sample 0.05 rad and 5 N off, and one answering every
    // sample with 5, −5 N·m: the shadow models only the run's driver and controller, so the
    // emulator as the hardware is still predicted exactly
    let cfg_dir = tempfile::tempdir().unwrap();
    let cfg = scenario(cfg_dir.path(), "same.toml", &[]);
    let dir = tempfile::tempdir().unwrap();
    let d = domain("shrogue");
    let out = dir.path().join("run");
    let args = ["--duration", "3", "--no-rt", "--shadow", "--config", &cfg];
    let run = spawn_run(&args, &d, &out);
    child_pid(&d, "plant-emulator");
    std::thread::sleep(std::time::Duration::from_millis(600));
    let rogues: Vec<std::process::Child> =
        [&["--sensor", "plausible"][..], &["--commands", "5,-5"]]
            .iter()
            .map(|a| {
                std::process::Command::new(example("rogue"))
                    .args(["--domain", &d, "--seconds", "10"])
                    .args(*a)
                    .stdout(std::process::Stdio::null())
                    .stderr(std::process::Stdio::null())
                    .spawn()
                    .unwrap()
            })
            .collect();
    let o = run.wait_with_output().unwrap();
    for mut r in rogues {
        let _ = r.kill();
        let _ = r.wait();
    }
    let stdout = String::from_utf8_lossy(&o.stdout);
    eprintln!("{stdout}");
    assert_eq!(
        assert_completed(&o),
        3,
        "the outsiders are faults: {stdout}"
    );
    let s = summary(&out);
    eprintln!(
        "shadow: {} predicted, {} outside the run",
        s.predicted, s.outside_run
    );
    assert!(s.outside_run > 100, "{s:?}");
    assert!(s.predicted > 1500, "{s:?}");
    for f in &s.fields {
        assert_eq!((f.rms, f.max_abs), (0.0, 0.0), "{f:?}");
    }
    assert!(
        stdout.contains("of processes the run did not start were not modelled"),
        "{stdout}"
    );
    let _ = flexhil_wire::domain::clean(&d);
}

#[test]
fn a_stopped_shadow_says_how_many_samples_it_never_predicted() {
    let dir = tempfile::tempdir().unwrap();
    let d = domain("shstop");
    let out = dir.path().join("run");
    let run = spawn_run(&["--duration", "5", "--no-rt", "--shadow"], &d, &out);
    let shadow = child_pid(&d, "shadow");
    std::thread::sleep(std::time::Duration::from_millis(1500));
    // stopped for 1.5 s: its buffer of 1024 samples overflows, the oldest are overwritten
    signal(shadow, libc::SIGSTOP);
    std::thread::sleep(std::time::Duration::from_millis(1500));
    signal(shadow, libc::SIGCONT);
    let o = run.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    let s = summary(&out);
    // 1.5 s at 1 kHz less the buffer of 1024: some 300-480 samples lost (generous)
    assert!(s.missed > 100, "{s:?}\n{stdout}");
    assert!(
        stdout.contains(&format!(
            "{} samples of the drive never received, not predicted",
            s.missed
        )),
        "{stdout}"
    );
    assert!(
        stdout.contains("the shadow model never received"),
        "a fault of the run: {stdout}"
    );
    assert!(shm_files(&d).is_empty(), "{:?}", shm_files(&d));
}
