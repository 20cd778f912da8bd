//! The run's verdict against drives that misbehave the way real drives were seen to, through
//! `flexhil run` with the test double `examples/defect_drive.rs` (the emulated arm behind the
//! host as a real drive, no ground truth) and the emulator: a NaN runaway is a named fault, one
//! absurd sample is named and kept out of the figures, a fault with its reset and a settled
//! loop is "completed with faults" and not DIVERGED, a soft wall's static give is no position
//! error while a wall whose force diverges is DIVERGED, and a drive that applies half the
//! torque, runs a slow clock or publishes late is named for what it did. The machine is noisy:
//! a stall may add safe actions to any run, so every assertion is about the defect's own line.

use crate::common::*;
use std::path::Path;
use std::process::Output;
use std::time::Duration;

/// `flexhil run` with `defect_drive FLAGS` as the driver, `secs` long: its output and summary.
fn defective(tag: &str, flags: &str, secs: &str, extra: &[&str], dir: &Path) -> (Output, String) {
    let drive = format!("{} {flags}", example("defect_drive").display());
    let out = dir.join("run");
    let args = [
        &["--duration", secs, "--no-rt", "--driver", &drive][..],
        extra,
    ]
    .concat();
    let o = run_in(&args, &domain(tag), &out);
    let stdout = String::from_utf8_lossy(&o.stdout).into_owned();
    eprintln!("{stdout}");
    (o, stdout)
}

fn fault_lines(summary: &str) -> Vec<&str> {
    summary
        .lines()
        .skip_while(|l| *l != "faults:")
        .skip(1)
        .take_while(|l| l.starts_with("  - "))
        .collect()
}

#[test]
fn a_nan_runaway_is_a_fault_with_its_time_and_channel_never_clean() {
    let dir = tempfile::tempdir().unwrap();
    let (o, s) = defective("vnan", "--nan-read 1.5,3.5", "6", &[], dir.path());
    assert_eq!(assert_completed(&o), 3, "{s}");
    // the Rust host (as the C library) refuses the reading itself: an encoder fault at its
    // time, the reading named in driver.log, never a NaN on the wire; a drive that publishes
    // NaN anyway is judged by the verdict (the unknown state, `flexhil_scenario::figures::state`'s tests)
    let guarded = fault_lines(&s)
        .iter()
        .any(|l| l.contains("drive fault at t = 1.5") && l.contains("encoder fault"));
    let judged = fault_lines(&s)
        .into_iter()
        .find(|l| l.contains("non-finite state from t = 1.5"));
    match judged {
        Some(line) => assert!(
            line.contains("θ1 NaN rad") && line.contains("beyond the hold"),
            "{line}"
        ),
        None => {
            assert!(guarded, "the NaN reading is named with its time: {s}");
            let log = std::fs::read_to_string(dir.path().join("run/driver.log")).unwrap();
            assert!(log.contains("outside the contract's bounds"), "{log}");
        }
    }
    assert!(
        !s.contains("no ground truth"),
        "the wrong reason is not given: {s}"
    );
    // the figures are read back: JSON's nulls made them unreadable before
    assert!(
        s.contains("figures from t = 1.0 s (the driver's sensors)")
            || s.contains("what the run reached"),
        "{s}"
    );
}

#[test]
fn one_absurd_sample_is_named_and_kept_out_of_the_figures() {
    let dir = tempfile::tempdir().unwrap();
    let (o, s) = defective("vgl", "--glitch 3", "5", &[], dir.path());
    assert_eq!(assert_completed(&o), 3, "never clean: {s}");
    // named either by the host, which refuses the reading (an encoder fault at its time, the
    // reading in driver.log), or by the verdict, for a drive that publishes it anyway
    let judged = fault_lines(&s)
        .iter()
        .any(|l| l.contains("1 implausible sample at t = 3.0") && l.ends_with("; not used"));
    let guarded = fault_lines(&s)
        .iter()
        .any(|l| l.contains("drive fault at t = 3.0") && l.contains("encoder fault"));
    assert!(judged || guarded, "{s}");
    let f = report(&dir.path().join("run"), "figures.json");
    let w = f["max_abs_tip_deflection_all_m"].as_f64().unwrap();
    assert!(w < 1e-2, "the 1e307 m sample is no figure: max |w_E| {w}");
    let r = report(&dir.path().join("run"), "recorder.json");
    let seen = r["state"]["implausible_samples"].as_u64();
    assert_eq!(seen, Some(u64::from(judged)), "{r}");
}

#[test]
fn a_fault_reset_and_settled_loop_is_completed_with_faults_not_diverged() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let d = domain("vfault");
    let emulator = format!("{} --test-faults", bin("plant-emulator").display());
    let run = spawn_run(
        &["--duration", "8", "--no-rt", "--driver", &emulator],
        &d,
        &out,
    );
    std::thread::sleep(Duration::from_millis(2500));
    let fault = |a: &[&str]| flexhil(&[&["fault", "--domain", &d][..], a].concat());
    assert!(fault(&["inject", "encoder"]).status.success());
    std::thread::sleep(Duration::from_millis(2200));
    assert!(fault(&["reset"]).status.success());
    let o = run.wait_with_output().unwrap();
    let s = String::from_utf8_lossy(&o.stdout).into_owned();
    eprintln!("{s}");
    assert_eq!(assert_completed(&o), 3, "{s}");
    assert!(
        !s.contains("DIVERGED") && s.contains("verdict: within limits"),
        "{s}"
    );
    let line = fault_lines(&s)
        .into_iter()
        .find(|l| l.contains("drive fault at t = "))
        .unwrap_or_else(|| panic!("{s}"));
    assert!(line.contains("encoder fault (fault code 5)"), "{line}");
    let held: f64 = line
        .split("the arm was held ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|x| x.parse().ok())
        .unwrap_or_else(|| panic!("how long the arm was held: {line}"));
    // generous: under load `flexhil fault` itself takes a second or more to start and join
    assert!((1.9..5.0).contains(&held), "held {held} s: {line}");
    assert!(line.contains("errors judged again from t = "), "{line}");
    // one clock: the fault's time is the run's t, near 2.5 s after the start less the start-up
    let t: f64 = line["drive fault at t = ".len() + 4..]
        .split(' ')
        .next()
        .and_then(|x| x.parse().ok())
        .unwrap_or_else(|| panic!("{line}"));
    assert!((1.0..5.0).contains(&t), "{line}");
    assert!(
        s.lines()
            .nth(2)
            .is_some_and(|l| l.starts_with("times: t in s of the run")),
        "{s}"
    );
    assert_one_clock(&s, line, &out);
}

/// The number after `after` in `text` (up to a space or a closing parenthesis).
fn number_after(text: &str, after: &str) -> f64 {
    text.split(after)
        .nth(1)
        .and_then(|r| r.split([' ', ')', ',']).next())
        .and_then(|x| x.parse().ok())
        .unwrap_or_else(|| panic!("no number after {after:?} in {text}"))
}

/// Every time the summary, the host's lines in driver.log and report.md give is the run's t,
/// the samples' own: the fault's reset and re-activation as the summary and the host say
/// them, the timing table's worst tick and the report's worst ticks against the recorded
/// sample of that seq (t = its stamp less the t = 0 the summary states on CLOCK_MONOTONIC).
fn assert_one_clock(summary: &str, fault_line: &str, out: &Path) {
    let log = std::fs::read_to_string(out.join("driver.log")).unwrap();
    let host = log
        .lines()
        .find(|l| l.contains("drive fault on sample"))
        .unwrap_or_else(|| panic!("{log}"));
    for (said, logged) in [
        ("reset at t = ", "; reset on sample "),
        ("active again at t = ", "active again on sample "),
    ] {
        let a = number_after(fault_line, said);
        let rest = host
            .split(logged)
            .nth(1)
            .unwrap_or_else(|| panic!("{host}"));
        let b = number_after(rest, "(t = ");
        assert!(
            (a - b).abs() < 1.5e-3,
            "{said}{a} in the summary, {b} in driver.log: {host}"
        );
    }
    let t0_s = number_after(summary, "(CLOCK_MONOTONIC ");
    let mcap = out.join("run.mcap");
    let sensor = flexhil_runfolder::recording::messages(&mcap, "flexhil/sensor").unwrap();
    let t_of_seq = |seq: u64| {
        let s = sensor
            .iter()
            .find(|s| u(s, "seq") == seq)
            .unwrap_or_else(|| panic!("no sample {seq}"));
        u(s, "t_mono_ns") as f64 * 1e-9 - t0_s
    };
    let timing = report(out, "timing-driver.json");
    let lateness = timing["series"]
        .as_array()
        .unwrap()
        .iter()
        .find(|x| x["name"] == "wake_lateness_ns")
        .unwrap();
    let row = summary
        .lines()
        .find(|l| l.trim_start().starts_with("wake_lateness "))
        .unwrap_or_else(|| panic!("{summary}"));
    let worst = number_after(row, "worst at t = ");
    let want = t_of_seq(lateness["worst_index"].as_u64().unwrap());
    assert!(
        (worst - want).abs() < 1.5e-3,
        "worst at {worst}, its sample at {want}: {row}"
    );
    // the report's table of the worst ticks: t and seq of the same sample
    let o = flexhil(&["report", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    let rows = md
        .lines()
        .skip_while(|l| !l.starts_with("| t (s) | seq |"))
        .skip(2)
        .take_while(|l| l.starts_with("| "));
    for r in rows {
        let cells: Vec<&str> = r.split('|').map(str::trim).collect();
        let (t, seq): (f64, u64) = (cells[1].parse().unwrap(), cells[2].parse().unwrap());
        let want = t_of_seq(seq);
        assert!(
            (t - want).abs() < 1e-3,
            "report.md's t {t} for sample {seq} at {want}: {r}"
        );
    }
}

/// A compliant wall of `k` N/m and `d` N·s/m, joint errors bounded at `joint` rad.
fn wall(dir: &Path, k: &str, d: &str, joint: &str) -> String {
    default_scenario_with(
        dir,
        &[
            ("model = \"rigid\"", "model = \"compliant\""),
            (
                "stiffness_n_per_m = 20000.0",
                &format!("stiffness_n_per_m = {k}"),
            ),
            (
                "damping_n_s_per_m = 50.0",
                &format!("damping_n_s_per_m = {d}"),
            ),
            (
                "joint_error_rad = 0.05",
                &format!("joint_error_rad = {joint}"),
            ),
        ],
    )
    .display()
    .to_string()
}

#[test]
fn a_soft_walls_static_give_is_no_position_error_and_a_diverging_force_is_diverged() {
    let dir = tempfile::tempdir().unwrap();
    // 1.6e3 N/m and 1500 N·s/m: the force held within a few 0.01 N, e2 ~0.02 rad of give in
    // 10 s (0.05 in 35 s)
    let soft = wall(dir.path(), "1600.0", "1500.0", "0.015");
    let out = dir.path().join("soft");
    let o = run_in(
        &["--config", &soft, "--duration", "10", "--no-rt"],
        &domain("vsoft"),
        &out,
    );
    let s = String::from_utf8_lossy(&o.stdout).into_owned();
    eprintln!("{s}");
    assert_completed(&o);
    assert!(s.contains("verdict: within limits"), "{s}");
    assert!(
        !s.contains("cannot be trusted"),
        "the emulator's counters read: {s}"
    );
    let f = report(&out, "figures.json");
    let e2 = f["max_abs_e2_rad"].as_f64().unwrap();
    assert!(
        e2 > 0.015,
        "e2 holds the give, beyond joint_error_rad: {e2}"
    );
    // 1e7 N/m and 1500 N·s/m: too stiff for the law, the tip bounces off (offline too)
    let dir2 = tempfile::tempdir().unwrap();
    let hard = wall(dir2.path(), "1e7", "1500.0", "0.05");
    let out = dir2.path().join("div");
    let o = run_in(
        &["--config", &hard, "--duration", "4", "--no-rt"],
        &domain("vdiv"),
        &out,
    );
    let s = String::from_utf8_lossy(&o.stdout).into_owned();
    eprintln!("{s}");
    assert_eq!(assert_completed(&o), 3, "{s}");
    assert!(s.contains("verdict: DIVERGED: the force error"), "{s}");
}

#[test]
fn with_every_shadow_bound_nonzero_half_the_torque_is_named_and_an_honest_drive_is_not() {
    // a bound on every field, each well above what the model misses of an honest drive
    // (0.01 rad, 1 rad/s, 1 cm, 2 N: 20 % of f_d): half the torque still leaves the force's
    let dir = tempfile::tempdir().unwrap();
    let sc = default_scenario_with(
        dir.path(),
        &[
            ("tip_force_n = 0.0", "tip_force_n = 2.0"),
            ("theta_rad = 0.0 ", "theta_rad = 0.01 "),
            ("dtheta_rad_per_s = 0.0", "dtheta_rad_per_s = 1.0"),
            ("tip_deflection_m = 0.0", "tip_deflection_m = 0.01"),
        ],
    );
    let text = std::fs::read_to_string(&sc).unwrap();
    assert!(text.contains("theta_rad = 0.01 ") && text.contains("tip_force_n = 2.0"));
    let sc = sc.display().to_string();
    let extra = ["--shadow", "--config", &sc];
    let (o, s) = defective("vhalf2", "--torque-scale 0.5", "5", &extra, dir.path());
    assert_eq!(assert_completed(&o), 3, "{s}");
    let lines = fault_lines(&s);
    assert!(
        lines
            .iter()
            .any(|l| l.contains("torque applied ≠ reported?")),
        "{s}"
    );
    assert!(
        lines
            .iter()
            .any(|l| l.contains("the model left its valid bound: tip force")
                && l.contains("(bound 2.000 N)")),
        "{s}"
    );
    let dir = tempfile::tempdir().unwrap();
    let (_, s) = defective("vhon2", "", "5", &extra, dir.path());
    assert!(
        !s.contains("torque applied ≠ reported?") && !s.contains("left its valid bound"),
        "{s}"
    );
}

#[test]
fn a_drive_applying_half_the_torque_it_reports_is_named_by_the_shadow() {
    let dir = tempfile::tempdir().unwrap();
    let sc = default_scenario_with(dir.path(), &[("tip_force_n = 0.0", "tip_force_n = 1.0")]);
    let sc = sc.display().to_string();
    let (o, s) = defective(
        "vhalf",
        "--torque-scale 0.5",
        "5",
        &["--shadow", "--config", &sc],
        dir.path(),
    );
    assert_eq!(assert_completed(&o), 3, "{s}");
    assert!(
        fault_lines(&s)
            .iter()
            .any(|l| l.contains("torque applied ≠ reported?")),
        "{s}"
    );
}

#[test]
fn a_slow_clock_and_a_late_publish_are_each_named() {
    let dir = tempfile::tempdir().unwrap();
    let (o, s) = defective("vslow", "--clock-scale 1.05", "5", &[], dir.path());
    assert_eq!(assert_completed(&o), 3, "{s}");
    let line = fault_lines(&s)
        .into_iter()
        .find(|l| l.contains("its clock runs slow"))
        .unwrap_or_else(|| panic!("{s}"));
    assert!(
        line.contains("+5.0 %") || line.contains("+4.9 %") || line.contains("+5.1 %"),
        "{line}"
    );
    let dir = tempfile::tempdir().unwrap();
    let (o, s) = defective("vlate", "--late-publish-us 600", "4", &[], dir.path());
    assert_eq!(assert_completed(&o), 3, "{s}");
    assert!(
        fault_lines(&s)
            .iter()
            .any(|l| l.contains("the drive publishes its samples late")),
        "{s}"
    );
}

#[test]
fn an_honest_drive_has_none_of_the_defects_lines() {
    let dir = tempfile::tempdir().unwrap();
    let (o, s) = defective("vhon", "", "4", &[], dir.path());
    assert_completed(&o);
    for defect in [
        "cannot be trusted",
        "implausible",
        "non-finite",
        "clock runs",
        "publishes its samples late",
        "DIVERGED",
    ] {
        assert!(!s.contains(defect), "{defect}: {s}");
    }
    assert!(s.contains("drive, as the run measured it: period "), "{s}");
}

#[test]
fn a_renamed_counter_in_a_drivers_report_refuses_a_clean_verdict() {
    let dir = tempfile::tempdir().unwrap();
    let flags = "--rename-counter safe_action_engagements=safe_actions_engaged";
    let (o, s) = defective("vcnt", flags, "3", &[], dir.path());
    assert_eq!(assert_completed(&o), 3, "never clean: {s}");
    let line = fault_lines(&s)
        .into_iter()
        .find(|l| l.contains("cannot be trusted for the verdict"))
        .unwrap_or_else(|| panic!("{s}"));
    assert!(
        line.contains("unknown counters safe_actions_engaged")
            && line.contains("missing counters safe_action_engagements"),
        "{line}"
    );
}

#[test]
fn a_python_driver_publishing_nan_is_a_fault_with_its_time_and_channel_never_clean() {
    // the Python driver's `nan-read`: NaN joint angles from t = 1.5 s for 3.5 s, published
    // (its guard broken on purpose): the controller answers blind, the arm runs away
    let Some(py) = python() else { return };
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let drive = format!("{py} {} --fault nan-read", python_driver().display());
    let o = run_in(
        &["--duration", "6", "--no-rt", "--driver", &drive],
        &domain("vpynan"),
        &out,
    );
    let s = String::from_utf8_lossy(&o.stdout).into_owned();
    eprintln!("{s}");
    assert_eq!(assert_completed(&o), 3, "never clean: {s}");
    let line = fault_lines(&s)
        .into_iter()
        .find(|l| l.contains("the drive published a non-finite state from t = 1.5"))
        .unwrap_or_else(|| panic!("{s}"));
    assert!(
        line.contains("first: θ1 NaN rad") && line.contains("beyond the hold"),
        "{line}"
    );
    let verdict = s.lines().find(|l| l.starts_with("verdict: ")).unwrap();
    assert!(
        verdict.starts_with("verdict: FAULT: the arm's state was unknown from t = 1.5")
            && verdict.contains("θ1 NaN rad"),
        "{verdict}"
    );
    assert!(!s.contains("no ground truth"), "{s}");
    // the NaN samples are counted, and no figure holds a NaN
    let r = report(&out, "recorder.json");
    assert!(
        r["state"]["implausible_samples"].as_u64().unwrap() > 1000,
        "{r}"
    );
    let f = report(&out, "figures.json");
    for k in ["max_abs_e1_rad", "max_abs_e2_rad", "min_contact_force_n"] {
        assert!(f[k].as_f64().is_some_and(f64::is_finite), "{k}: {f}");
    }
}
