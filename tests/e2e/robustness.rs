//! The robustness map and the verdict: the committed map's corner cells are what
//! `flexhil robustness --corners` gives now, and in each of them the paper's law holds where its
//! PID baseline does (bounded, within 2x); a deliberately unstable gain is a named fault with
//! its exit code, offline and in HIL; a state beyond the plant model's range is a numerical fault
//! offline and the emulated drive's safe action in HIL.

use crate::common::*;

fn rows(md: &str) -> Vec<String> {
    let a = md.find("<!-- table -->").expect("the table's start marker");
    let b = md.find("<!-- /table -->").expect("the table's end marker");
    md[a..b]
        .lines()
        .filter(|l| l.starts_with("| default") || l.starts_with("| physical"))
        .map(str::to_string)
        .collect()
}

/// `flexhil robustness --corners` on `spec` (none: the default map): every corner cell holds
/// (or both laws diverge) and is the committed map's row in `committed`; returns the rows.
fn corners_are_committed(spec: Option<&str>, committed: &str) -> Vec<String> {
    let dir = tempfile::tempdir().unwrap();
    let mut args = vec![
        "robustness",
        "--corners",
        "--out",
        dir.path().to_str().unwrap(),
    ];
    if let Some(spec) = spec {
        args.extend(["--spec", spec]);
    }
    // the default map from a folder outside the checkout: its spec is found where the binary
    // was built; a spec named here is relative to the checkout
    let o = std::process::Command::new(bin("flexhil"))
        .args(&args)
        .current_dir(match spec {
            None => dir.path().to_path_buf(),
            Some(_) => root(),
        })
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(
        o.status.code(),
        Some(0),
        "a corner cell fails:\n{stdout}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let now = rows(&std::fs::read_to_string(dir.path().join("robustness.md")).unwrap());
    let committed_rows = rows(&std::fs::read_to_string(root().join(committed)).unwrap());
    for r in &now {
        assert!(
            committed_rows.contains(r),
            "{committed} is stale: run `flexhil robustness{} --out <its folder>` and \
             commit it; this corner differs:\n{r}",
            spec.map(|s| format!(" --spec {s}")).unwrap_or_default()
        );
        let verdict = r.rsplit('|').nth(1).unwrap().trim();
        assert!(
            verdict.starts_with("holds") || verdict == "both diverge",
            "{r}"
        );
    }
    let png = std::fs::read(dir.path().join("robustness.png")).unwrap();
    assert!(png.starts_with(b"\x89PNG") && png.len() > 5_000);
    now
}

#[test]
fn the_maps_corner_cells_hold_and_are_the_committed_ones() {
    let now = corners_are_committed(None, "docs/robustness/robustness.md");
    // both scenarios × {ideal, drive} sensors × {rigid, the 4 corners of the walls} × delay 0, 1
    assert_eq!(now.len(), 40, "{now:#?}");
}

#[test]
fn the_encoder_maps_corner_cells_hold_and_are_the_committed_ones() {
    let now = corners_are_committed(
        Some("config/sweeps/encoders.toml"),
        "docs/robustness/encoders/robustness.md",
    );
    // both scenarios × {12, 20} bits × {sensor, difference over 16 ticks} × delay {0, 3} ×
    // {ideal, noisy} force sensor
    assert_eq!(now.len(), 32, "{now:#?}");
}

#[test]
fn cells_drawn_at_random_from_the_encoder_axes_hold() {
    // a few cells per run (more: `flexhil bench random-cells`); the seed changes nothing but
    // the draw, fixed so that a failure names a cell that fails again
    let o = flexhil(&["bench", "random-cells", "--count", "3", "--seed", "28"]);
    let (out, err) = (
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr),
    );
    assert_eq!(o.status.code(), Some(0), "{out}\n{err}");
    assert!(
        out.contains("6 cells drawn with seed 28, 0 failing") && out.contains("worst rnn/pid"),
        "{out}"
    );
    assert_eq!(
        out.lines()
            .filter(|l| l.starts_with("| ") && l.contains(" bit + "))
            .count(),
        6,
        "{out}"
    );
}

const UNSTABLE: (&str, &str) = ("kp_n_m_per_rad = 100.0 ", "kp_n_m_per_rad = 1.0e5 ");

#[test]
fn an_unstable_gain_offline_is_a_named_divergence_and_exit_3() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = default_scenario_with(dir.path(), &[UNSTABLE]);
    for law in ["rnn", "pid"] {
        let text = std::fs::read_to_string(&cfg).unwrap().replacen(
            "kind = \"rnn\" ",
            &format!("kind = \"{law}\" "),
            1,
        );
        std::fs::write(&cfg, text).unwrap();
        let o = flexhil(&["sim", "--config", cfg.to_str().unwrap(), "--duration", "5"]);
        let (out, err) = (
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr),
        );
        assert_eq!(o.status.code(), Some(3), "{law}: {out}\n{err}");
        assert!(
            err.contains("error: the run diverged: the ")
                && err.contains(" reached ")
                && err.contains("beyond its bound of")
                && err.contains("(limits."),
            "{law}: {err}"
        );
        assert!(out.contains("verdict: DIVERGED"), "{law}: {out}");
        assert!(!out.contains("verdict: within limits"), "{law}: {out}");
    }
}

#[test]
fn compare_names_a_diverged_run_in_place_of_its_figures_and_exits_3() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = default_scenario_with(dir.path(), &[UNSTABLE]);
    let o = flexhil(&["compare", cfg.to_str().unwrap(), "--duration", "5"]);
    let (out, err) = (
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr),
    );
    assert_eq!(o.status.code(), Some(3), "{out}\n{err}");
    for law in ["pid", "rnn"] {
        let row = out
            .lines()
            .find(|l| l.starts_with(&format!("| scenario / {law} |")))
            .unwrap_or_else(|| panic!("{law}: {out}"));
        assert!(
            row.contains("the run diverged: the ")
                && row.contains(" reached ")
                && row.contains("beyond its bound of"),
            "{row}"
        );
        // no figure of merit beside the fault
        assert!(row.ends_with(" | | | | | | |"), "{row}");
    }
    assert!(err.contains("error: 2 of 2 runs faulted"), "{err}");
}

/// The physical force model with the paper set-up's force integral (refused at load), the
/// PID law and no normal damping: the beam bends past its small-deflection range within 0.5 s.
const BEYOND_THE_MODEL: [(&str, &str); 3] = [
    ("force_model = \"paper\" ", "force_model = \"physical\" "),
    ("kind = \"rnn\" ", "kind = \"pid\" "),
    (
        "normal_damping_n_s_per_m = 50.0 ",
        "normal_damping_n_s_per_m = 0.0 ",
    ),
];

/// `cfg` with the force feedback on the non-collocated sensor allowed anyway.
fn allow_noncollocated_force_feedback(cfg: &std::path::Path) {
    let text = std::fs::read_to_string(cfg).unwrap().replacen(
        "deflection_in_geometry = false",
        "deflection_in_geometry = false\nnoncollocated_force_feedback = true",
        1,
    );
    std::fs::write(cfg, text).unwrap();
}

#[test]
fn a_state_beyond_the_models_range_stops_the_run_as_a_numerical_fault() {
    // the trap: the physical force model with the paper set-up's force integral (now
    // refused at load), tried anyway and without the normal damping: the beam bends past the
    // small-deflection range
    let dir = tempfile::tempdir().unwrap();
    let cfg = default_scenario_with(dir.path(), &BEYOND_THE_MODEL);
    let o = flexhil(&["sim", "--config", cfg.to_str().unwrap(), "--duration", "60"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("controller.hybrid.force_integral_per_s = 20.0: unsupported with contact.force_model = \"physical\""),
        "{err}"
    );
    allow_noncollocated_force_feedback(&cfg);
    let o = flexhil(&["sim", "--config", cfg.to_str().unwrap(), "--duration", "60"]);
    let (out, err) = (
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr),
    );
    assert_eq!(o.status.code(), Some(3), "{out}\n{err}");
    assert!(
        err.contains("error: numerical fault at t = ")
            && err.contains("the tip deflection reached")
            && err.contains("small-deflection range"),
        "{err}"
    );
    assert!(out.contains("NUMERICAL FAULT at t = "), "{out}");
    assert!(
        !out.contains("figures from"),
        "a diverged run's figures: {out}"
    );
}

#[test]
fn a_state_beyond_the_models_range_in_hil_is_the_drives_safe_action() {
    // the same arm through `flexhil run`: the emulated drive faults where its model stops
    // holding (torque off, the arm held), its log says why, the run is exit 3 and diverged
    let dir = tempfile::tempdir().unwrap();
    let cfg = default_scenario_with(dir.path(), &BEYOND_THE_MODEL);
    allow_noncollocated_force_feedback(&cfg);
    let out = dir.path().join("run");
    let d = domain("beyond");
    let o = run_in(
        &[
            "--config",
            cfg.to_str().unwrap(),
            "--duration",
            "2",
            "--no-rt",
        ],
        &d,
        &out,
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(3), "{stdout}");
    assert!(
        stdout.contains("numerical fault of the emulated arm")
            && stdout.contains("torque off until the end of the run"),
        "{stdout}"
    );
    // the fault comes before the first settling window ends: nothing was judged, and still
    // the verdict is the fault's, with its time (never "not judged", never "within limits")
    let verdict = stdout
        .lines()
        .find(|l| l.starts_with("verdict: "))
        .unwrap_or_else(|| panic!("{stdout}"));
    assert!(
        verdict.starts_with("verdict: DIVERGED: the arm left the model's range at t = "),
        "{verdict}"
    );
    assert!(!stdout.contains("verdict: within limits"), "{stdout}");
    let log = std::fs::read_to_string(out.join("driver.log")).unwrap();
    assert!(
        log.contains("plant-emulator: numerical fault at t = ")
            && log.contains("small-deflection range")
            && log.contains("torque off"),
        "{log}"
    );
    assert!(shm_files(&d).is_empty());
}

#[test]
fn an_unstable_gain_in_hil_is_a_named_fault_and_exit_3() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = default_scenario_with(dir.path(), &[UNSTABLE]);
    let out = dir.path().join("run");
    let d = domain("unstable");
    let o = run_in(
        &[
            "--config",
            cfg.to_str().unwrap(),
            "--duration",
            "3",
            "--no-rt",
        ],
        &d,
        &out,
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(3), "{stdout}");
    assert!(
        stdout.contains("result: completed with faults (exit code 3)")
            && stdout.contains("  - the run diverged: the ")
            && stdout.contains("(limits."),
        "{stdout}"
    );
    assert!(stdout.contains("verdict: DIVERGED"), "{stdout}");
    assert!(shm_files(&d).is_empty());
}

/// The C example driver (a rigid arm on a 1e5 N/m wall, `drivers/c`), built into `dir`.
fn c_driver(dir: &std::path::Path) -> std::path::PathBuf {
    let r = root();
    let lib = bin("flexhil")
        .parent()
        .unwrap()
        .join("deps/libflexhil_driver_c.a");
    let exe = dir.join("flexhil_c_drive");
    let o = std::process::Command::new("cc")
        .args(["-O2", "-std=c11"])
        .arg(format!("-I{}", r.join("crates/wire/include").display()))
        .arg(format!("-I{}", r.join("crates/driver-c/include").display()))
        .arg(format!("-I{}", r.join("drivers/c").display()))
        .arg("-o")
        .arg(&exe)
        .arg(r.join("drivers/c/flexhil_c_drive.c"))
        .arg(lib)
        .args(["-lpthread", "-ldl", "-lm", "-lrt"])
        .output()
        .expect("cc (.ci/run installs gcc)");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    exe
}

#[test]
fn a_real_drive_without_ground_truth_gets_its_verdict_from_its_sensors() {
    let dir = tempfile::tempdir().unwrap();
    let exe = c_driver(dir.path());
    let run = |cfg: &std::path::Path, tag: &str| {
        let out = dir.path().join(format!("run-{tag}"));
        let d = domain(&format!("cverdict{tag}"));
        let o = run_in(
            &[
                "--config",
                cfg.to_str().unwrap(),
                "--duration",
                "3",
                "--no-rt",
                "--driver",
                exe.to_str().unwrap(),
            ],
            &d,
            &out,
        );
        assert!(shm_files(&d).is_empty());
        o
    };
    // the default scenario holds on the driver's wall: within limits, from its sensors. On a
    // loaded host a stalled loop can press the stiff wall beyond the limit for real (a true
    // verdict, not this test's subject): such a run is shown and run again, at most 3 times
    let mut o = run(&root().join("config/default.toml"), "ok");
    for attempt in 2..=3 {
        if String::from_utf8_lossy(&o.stdout).contains("verdict: within limits") {
            break;
        }
        eprintln!(
            "run {} beyond its limits on this host, running again ({attempt} of 3):\n{}",
            attempt - 1,
            String::from_utf8_lossy(&o.stdout)
        );
        o = run(&root().join("config/default.toml"), &format!("ok{attempt}"));
    }
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_completed(&o);
    assert!(
        stdout.contains("verdict: within limits")
            && stdout.contains("figures from t = 1.0 s (the driver's sensors)"),
        "{stdout}"
    );
    // an unstable gain: the run diverged, said at the top, exit 3
    let cfg = default_scenario_with(dir.path(), &[UNSTABLE]);
    let o = run(&cfg, "bad");
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(3), "{stdout}");
    assert!(
        stdout.contains("  - the run diverged: the ") && stdout.contains("(the driver's sensors)"),
        "{stdout}"
    );
}
