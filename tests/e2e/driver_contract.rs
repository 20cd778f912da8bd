//! The driver side through the real binaries: `flexhil check-driver` passes the emulator, the
//! Rust example driver and the Python driver, and fails deliberately broken drivers on the
//! named checks; `flexhil run --driver` closes the loop through a Python driver and the Rust
//! example with the real controller and recorder.

use crate::common::*;
use std::process::{Child, Command, Stdio};

/// A driver started alone (by hand: `--standalone`) in domain `d` for `secs`.
fn start(program: &str, args: &[&str], d: &str, secs: &str) -> Child {
    Command::new(program)
        .args(args)
        .args(["--domain", d, "--duration", secs, "--no-rt", "--standalone"])
        .current_dir(root())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// `check-driver --probe` on domain `d`: (exit code, table).
fn check(d: &str) -> (i32, String) {
    let o = probe(d);
    (
        o.status.code().unwrap(),
        String::from_utf8_lossy(&o.stdout).into_owned(),
    )
}

fn line<'a>(table: &'a str, check: &str) -> &'a str {
    table
        .lines()
        .find(|l| l.contains(check))
        .unwrap_or_else(|| panic!("no {check} in\n{table}"))
}

fn finish(mut c: Child, d: &str) {
    let _ = c.kill();
    let _ = c.wait();
    flexhil_wire::remove_domain_files(d).unwrap();
}

/// Certified with `n` PASS (26 for the emulator with the fault probes and its torque judged
/// against the scenario's plant; 25 for another driver started with `--test-faults`, its
/// torque not judged; 22 without `--test-faults`, the fault probes refused and skipped).
fn assert_all_pass(code: i32, table: &str, n: usize) {
    assert_certified(code, table, n);
}

#[test]
fn the_emulator_passes_check_driver() {
    let d = domain("ckemu");
    let c = start(
        bin("plant-emulator").to_str().unwrap(),
        &["--test-faults"],
        &d,
        "20",
    );
    let (code, table) = check(&d);
    finish(c, &d);
    assert_all_pass(code, &table, 26);
}

#[test]
fn the_rust_example_driver_passes_check_driver_and_closes_the_loop() {
    let exe = example("mock_drive");
    let d = domain("ckmock");
    let c = start(exe.to_str().unwrap(), &[], &d, "20");
    let (code, table) = check(&d);
    finish(c, &d);
    assert_all_pass(code, &table, 22);

    let dir = tempfile::tempdir().unwrap();
    let d = domain("runmock");
    let o = flexhil_run(&[
        "--duration",
        "2",
        "--no-rt",
        "--domain",
        &d,
        "--out",
        dir.path().to_str().unwrap(),
        "--driver",
        exe.to_str().unwrap(),
    ]);
    assert_completed(&o);
    let t = report(dir.path(), "timing-driver.json");
    assert_eq!(t["process"], "mock-drive");
    assert!(counter(&t, "activated_at_seq") >= 20);
}

#[test]
fn check_driver_without_a_driver_says_so_and_leaves_nothing() {
    let d = domain("nobody");
    // run where there is no config/default.toml: the checker says what it used
    let dir = tempfile::tempdir().unwrap();
    let o = Command::new(bin("flexhil"))
        .args(["check-driver", "--domain", &d, "--seconds", "1"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1));
    assert!(err.contains("is a driver running there?"), "{err}");
    assert!(
        err.contains("warning: no --config given and no config/default.toml in")
            && err.contains("the built-in defaults"),
        "{err}"
    );
    assert!(shm_files(&d).is_empty(), "{:?}", shm_files(&d));
    let o = flexhil(&["check-driver", "--domain", "a/b"]);
    assert_eq!(o.status.code(), Some(2));
}

/// A driver probed twice: the first probe (`--seconds 3`: longer than its sequence, answered
/// all along) leaves the drive active, in the safe action once it stops answering; the second
/// says so and to restart the driver, its start-up checks inconclusive (exit 3, no FAIL), and
/// the rest judged after its answers took the drive over. The first probe, started with the
/// driver, did not judge the driver's first second.
#[test]
fn a_second_probe_of_a_driver_left_active_says_restart_it_not_fail() {
    let d = domain("cktwice");
    let c = start(
        bin("plant-emulator").to_str().unwrap(),
        &["--test-faults"],
        &d,
        "30",
    );
    let o = flexhil(&[
        "check-driver",
        "--domain",
        &d,
        "--probe",
        "--no-rt",
        "--max-p99-periods",
        "50",
        "--seconds",
        "3",
    ]);
    let (code, first) = (
        o.status.code().unwrap(),
        String::from_utf8_lossy(&o.stdout).into_owned(),
    );
    let (code2, second) = check(&d);
    finish(c, &d);
    assert_all_pass(code, &first, 26);
    assert!(first.contains("note: the driver's first 1 s"), "{first}");
    let span: f64 = line(&first, "publishes through the whole probe")
        .split(" over ")
        .nth(1)
        .and_then(|t| t.split(' ').next())
        .and_then(|t| t.parse().ok())
        .unwrap_or_else(|| panic!("{first}"));
    assert!(span >= 2.95, "--seconds 3: a probe of {span} s\n{first}");
    eprintln!("{second}");
    assert_eq!(code2, 3, "{second}");
    assert!(!second.contains("FAIL"), "{second}");
    assert!(
        second.contains("restart the driver"),
        "the second probe says why: {second}"
    );
    for c in ["stays inactive without commands", "activates on on-time"] {
        assert!(line(&second, c).starts_with("inconclusive"), "{second}");
    }
    let passed = second.lines().filter(|l| l.starts_with("PASS")).count();
    assert!((22..=23).contains(&passed), "{second}");
}

#[test]
fn the_python_driver_passes_and_broken_ones_fail_the_named_checks() {
    let Some(py) = python() else { return };
    let script = python_driver();
    let script = script.to_str().unwrap();
    let d = domain("ckpy");
    let c = start(&py, &[script, "--test-faults"], &d, "20");
    let (code, table) = check(&d);
    finish(c, &d);
    assert_all_pass(code, &table, 25);

    let d = domain("ckpyseq");
    let c = start(&py, &[script, "--fault", "skip-seq"], &d, "20");
    let (code, table) = check(&d);
    finish(c, &d);
    eprintln!("{table}");
    assert_eq!(code, 1);
    assert!(
        line(&table, "seq continuity").starts_with("FAIL"),
        "{table}"
    );
    assert!(line(&table, "tick rate").starts_with("PASS"), "{table}");

    let d = domain("ckpywh");
    let c = start(&py, &[script, "--fault", "ignore-withheld"], &d, "20");
    let (code, table) = check(&d);
    finish(c, &d);
    eprintln!("{table}");
    assert_eq!(code, 1);
    assert!(
        line(&table, "withheld command").starts_with("FAIL"),
        "{table}"
    );
    assert!(line(&table, "NaN, +∞, −∞").starts_with("FAIL"), "{table}");
    assert!(
        line(&table, "seq continuity").starts_with("PASS"),
        "{table}"
    );
}

#[test]
fn flexhil_run_closes_the_loop_through_the_python_driver() {
    let Some(py) = python() else { return };
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let d = domain("runpy");
    let cmd = format!("{py} {}", python_driver().display());
    let o = run_in(&["--duration", "4", "--driver", &cmd], &d, &out);
    assert_completed(&o);
    let rec = report(&out, "recorder.json");
    assert_eq!(rec["total_gaps"], 0, "{rec}");
    let mcap = out.join("run.mcap");
    let sensor = flexhil_runfolder::recording::messages(&mcap, "flexhil/sensor").unwrap();
    let tel = flexhil_runfolder::recording::messages(&mcap, "flexhil/telemetry").unwrap();
    // 4000 due; a Python driver at normal priority on the loaded 2-core CI machine skips
    // ticks now and then (counted below): half of them is still a closed loop
    assert!(sensor.len() >= 2000, "{} samples in 4 s", sensor.len());
    // the Python driver writes no report: the launcher counts its skipped ticks from the
    // samples' tick gaps (at most those of the whole recording, none if it has none)
    let stdout = String::from_utf8_lossy(&o.stdout);
    let said: u64 = stdout
        .split("skipped ticks ")
        .nth(1)
        .and_then(|t| t.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("skipped ticks in {stdout}"));
    let (a, b) = (&sensor[0], &sensor[sensor.len() - 1]);
    let u = |v: &serde_json::Value, k: &str| v[k].as_u64().unwrap();
    let gaps = (u(b, "tick") - u(a, "tick")) - (u(b, "seq") - u(a, "seq"));
    eprintln!("skipped ticks: {said} in the summary, {gaps} in the recording");
    assert!(
        said <= gaps && (gaps == 0) == (said == 0),
        "{said} vs {gaps}"
    );
    assert_eq!(sensor[0]["drive_state"], 1, "inactive first");
    // the paper's law presses the rigid arm on the Python driver's wall with f_d = 10 N
    assert_pressed_on_the_wall(&sensor, &tel, "the Python driver");
    // a real driver publishes no ground truth
    let counts = flexhil_runfolder::recording::count_messages(&mcap).unwrap();
    assert_eq!(counts.get("flexhil/truth").copied().unwrap_or(0), 0);
    assert!(shm_files(&d).is_empty());
    assert!(processes_with(&d).is_empty());
}

#[test]
fn a_second_commander_is_ignored_once_the_drive_is_bound_to_its_controller() {
    // check-driver's probe (NaN, ∞, 1e6 N·m, zero torque) publishes beside the real controller
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let d = domain("rogue");
    // the run outlasts the probe's sequence (its fault watch included)
    let run = spawn_run(&["--duration", "9", "--no-rt"], &d, &out);
    std::thread::sleep(std::time::Duration::from_millis(1000));
    let (code, table) = check(&d);
    eprintln!("{table}");
    // the probe cannot drive a bound drive, and says it was not alone in the loop
    assert_eq!(code, 3, "{table}");
    assert!(
        table.contains("note: another controller drives this drive"),
        "{table}"
    );
    assert!(!table.contains("FAIL"), "{table}");
    let o = run.wait_with_output().unwrap();
    // contained, and said: the foreign commands are a fault of the run (exit 3)
    assert_eq!(assert_completed(&o), 3);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("a process the run did not start published on flexhil/command"),
        "{stdout}"
    );
    // the probe's commands are not the run's: not recorded, counted; no "lost" samples
    let rec = report(&out, "recorder.json");
    assert_eq!(rec["total_gaps"], 0, "{rec}");
    let commands = entry(&rec["streams"], "topic", "flexhil/command");
    assert_eq!(commands["publishers"], 1, "{commands}");
    assert!(
        commands["outside_run"].as_u64().unwrap() > 100,
        "{commands}"
    );
    let t = report(&out, "timing-driver.json");
    let foreign = counter(&t, "commands_outside_run");
    eprintln!("foreign commands ignored: {foreign}");
    assert!(foreign > 100, "{foreign}");
    assert_eq!(
        counter(&t, "commands_refused"),
        0,
        "the probe's NaN never reached the gate"
    );
    let sensor =
        flexhil_runfolder::recording::messages(&out.join("run.mcap"), "flexhil/sensor").unwrap();
    let flagged = sensor
        .iter()
        .filter(|s| s["status"].as_u64().unwrap() & ((1 << 1) | (1 << 6)) != 0)
        .count();
    assert_eq!(flagged, 0, "no saturated or refused command was applied");
}

#[test]
fn the_cia402_example_drive_passes_check_driver_with_its_fault_path() {
    let exe = example("cia402_drive");
    let d = domain("ckcia");
    let c = start(exe.to_str().unwrap(), &["--test-faults"], &d, "20");
    let (code, table) = check(&d);
    finish(c, &d);
    assert_all_pass(code, &table, 25);
    assert!(
        line(&table, "injected fault").contains("fault code 5"),
        "{table}"
    );
}

#[test]
fn a_driver_that_rings_the_doorbell_for_one_sample_in_ten_is_answered_and_named() {
    // the controller waits on the doorbell but reads the subscriber on the doorbell's deadline
    // too (two periods): a lost wake-up, iceoryx2's or a driver's, costs at most two ticks and
    // is never taken for a silent driver; a driver that rings for too few samples is named
    let Some(py) = python() else { return };
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let d = domain("runpybell");
    let cmd = format!(
        "{py} {} --fault doorbell-1-in-10",
        python_driver().display()
    );
    let o = run_in(&["--duration", "4", "--driver", &cmd], &d, &out);
    let stdout = String::from_utf8_lossy(&o.stdout).into_owned();
    eprintln!("{stdout}");
    assert!(!stdout.contains("DIVERGED"), "{stdout}");
    let ctl = report(&out, "timing-controller.json");
    let (rung, lost) = (
        counter(&ctl, "answered_after_doorbell"),
        counter(&ctl, "answered_after_lost_doorbell"),
    );
    eprintln!("answered after the doorbell {rung}, on its deadline {lost}");
    assert!(lost > 500, "{ctl}");
    assert!(rung > 100, "{ctl}");
    assert_eq!(counter(&ctl, "watchdog_fired"), 0, "{ctl}");
    // the run says what the drive did wrong, and the loop never took it for a silent driver
    assert_eq!(assert_completed(&o), 3, "{stdout}");
    assert!(
        stdout.contains("the drive's doorbell woke the controller for only"),
        "{stdout}"
    );
    assert!(!stdout.contains("watchdog"), "{stdout}");
    assert!(shm_files(&d).is_empty());
    assert!(processes_with(&d).is_empty());
}
