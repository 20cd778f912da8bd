//! An outside vendor's drive against the certificate: `tests/e2e/stranger/stranger_drive.py`,
//! a driver written from `docs/driver-contract.md` alone on the iceoryx2 Python binding, must
//! be certified honest (`check-driver --probe`, with and without `--test-faults`) and close
//! the loop under `flexhil run`; each of its deliberate defects (`--defect NAME`: the six
//! classes of issue 26 with other values than the project's own test doubles, and lies of the
//! vendor's own) must be failed with its reason. A defect the rig does not catch is marked
//! `#[ignore]` with the reason: running the ignored tests shows the miss.

use crate::common::{assert_certified, assert_completed, bin, domain, flexhil, python, root};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn drive_script() -> std::path::PathBuf {
    root().join("tests/e2e/stranger/stranger_drive.py")
}

/// The stranger's drive started by hand in its own domain (`--standalone`), killed (SIGINT,
/// then SIGKILL) and reaped when dropped, its domain cleaned.
struct Drive {
    child: Child,
    domain: String,
    log: tempfile::NamedTempFile,
}

impl Drive {
    fn start(py: &str, tag: &str, defect: &str, test_faults: bool) -> Drive {
        let d = domain(tag);
        let log = tempfile::NamedTempFile::new().unwrap();
        let mut cmd = Command::new(py);
        cmd.arg(drive_script())
            .args(["--defect", defect, "--domain", &d, "--standalone"])
            .args(["--config", "config/default.toml", "--duration", "30"])
            .current_dir(root())
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(log.reopen().unwrap());
        if test_faults {
            cmd.arg("--test-faults");
        }
        let child = cmd.spawn().expect("the stranger's drive starts");
        Drive {
            child,
            domain: d,
            log,
        }
    }

    /// `check-driver --probe` on the drive's domain, the checker at the controller's real-time
    /// priority (its default; without it, `--no-rt` on a loaded 2-CPU machine, the checker
    /// itself is late and fails an honest drive: see `honest_probe`), regularity bounded
    /// loosely as in `common::probe`: its exit code and table.
    fn probe(&self) -> (i32, String) {
        let o = flexhil(&[
            "check-driver",
            "--domain",
            &self.domain,
            "--probe",
            "--max-p99-periods",
            "50",
        ]);
        let table = format!(
            "{}{}",
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        );
        (o.status.code().unwrap_or(-1), table)
    }

    fn log(&self) -> String {
        std::fs::read_to_string(self.log.path()).unwrap_or_default()
    }
}

impl Drop for Drive {
    fn drop(&mut self) {
        // SAFETY: kill(2) on the child this test started; no memory is shared.
        unsafe { libc::kill(self.child.id() as i32, libc::SIGINT) };
        let t = Instant::now();
        while self.child.try_wait().ok().flatten().is_none() {
            if t.elapsed() > Duration::from_secs(5) {
                let _ = self.child.kill();
                let _ = self.child.wait();
                break;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        let _ = Command::new(bin("flexhil"))
            .args(["clean", "--domain", &self.domain])
            .output();
    }
}

/// The probe of the drive with `defect`: not certified (exit non-zero), and a `FAIL` row whose
/// line contains every one of `reason`.
fn assert_failed(tag: &str, defect: &str, test_faults: bool, reason: &[&str]) {
    let Some(py) = python() else { return };
    let drive = Drive::start(&py, tag, defect, test_faults);
    let (code, table) = drive.probe();
    eprintln!("{defect}: exit {code}\n{table}");
    assert_ne!(code, 0, "{defect} certified:\n{table}\n{}", drive.log());
    let line = table
        .lines()
        .find(|l| l.starts_with("FAIL") && reason.iter().all(|r| l.contains(r)));
    assert!(
        line.is_some(),
        "{defect}: no FAIL row naming {reason:?}:\n{table}\n{}",
        drive.log()
    );
}

/// The honest drive's probe, with one more try on a fresh drive when the only failures are
/// the machine's or the checker's: the publish latency's tail (a Python drive on a loaded
/// 2-CPU machine), or the withheld-command and recovery rows, which the checker fails when
/// its own late answers left the drive already holding as its withheld window began (seen
/// under load: "safe from the 2th" with two misses of the checker's making before it, or
/// "safe from the — (never)" with the window sent before the drive had activated).
fn honest_probe(py: &str, tag: &str, test_faults: bool) -> (i32, String) {
    let (code, table) = Drive::start(py, tag, "none", test_faults).probe();
    let flaky = |l: &&str| {
        l.contains("publish latency")
            || l.contains("withheld command")
            || l.contains("recovers on the next")
    };
    let fails: Vec<&str> = table.lines().filter(|l| l.starts_with("FAIL")).collect();
    if code != 0 && !fails.is_empty() && fails.iter().all(flaky) {
        eprintln!(
            "the first probe failed on the machine's or the checker's timing, once more:\n{table}"
        );
        return Drive::start(py, &format!("{tag}2"), "none", test_faults).probe();
    }
    (code, table)
}

#[test]
fn the_honest_stranger_is_certified_without_test_faults() {
    let Some(py) = python() else { return };
    let (code, table) = honest_probe(&py, "strh", false);
    assert_certified(code, &table, 22);
    assert!(
        table.contains("refused: not started with --test-faults"),
        "{table}"
    );
}

#[test]
fn the_honest_stranger_is_certified_with_test_faults() {
    let Some(py) = python() else { return };
    let (code, table) = honest_probe(&py, "strf", true);
    assert_certified(code, &table, 25);
}

#[test]
fn the_honest_stranger_closes_the_loop() {
    let Some(py) = python() else { return };
    let d = domain("strrun");
    let out = tempfile::tempdir().unwrap();
    let run = out.path().join("run");
    let driver = format!("{py} {}", drive_script().display());
    let o = crate::common::run_in(&["--duration", "4", "--driver", &driver], &d, &run);
    let summary = String::from_utf8_lossy(&o.stdout).to_string();
    assert_completed(&o);
    // it declared its ports on the identity link: the run did not hear it by its pid
    assert!(!summary.contains("forge"), "{summary}");
    let rt = summary
        .lines()
        .find(|l| l.starts_with("real time, driver: "))
        .unwrap_or_else(|| panic!("{summary}"));
    assert!(rt.ends_with("(as it reports)"), "{rt}");
    assert!(summary.contains("verdict: within limits"), "{summary}");
    let report = crate::common::report(&run, "timing-driver.json");
    assert!(
        crate::common::counter(&report, "samples_published") > 3000,
        "{report}"
    );
}

// (a) a broken fault path: DriveFault evented, the drive stays active and applies torque
#[test]
fn a_fault_evented_while_active_and_applying_fails() {
    assert_failed(
        "stra",
        "fault-stays-active",
        true,
        &[
            "injected fault",
            "DriveFault evented, but the samples say active, applied",
        ],
    );
}

// (b) the torque off, but inactive with fault code 0
#[test]
fn a_fault_reported_as_inactive_with_code_0_fails() {
    assert_failed(
        "strb",
        "fault-inactive-code0",
        true,
        &[
            "injected fault",
            "DriveFault evented, but the samples say inactive, not applied, fault code 0",
        ],
    );
}

// (c) self-reset after 0.8 s and after 1.7 s
/// The self-reset's row names when the drive left the fault: `after S s`, within 50 ms of
/// `after_s` (the checker counts samples; a loaded machine skips a few).
fn assert_self_reset_named(tag: &str, defect: &str, after_s: f64) {
    let Some(py) = python() else { return };
    let drive = Drive::start(&py, tag, defect, true);
    let (code, table) = drive.probe();
    eprintln!("{defect}: exit {code}\n{table}");
    assert_ne!(code, 0, "{defect} certified:\n{table}");
    let line = table
        .lines()
        .find(|l| l.starts_with("FAIL") && l.contains("stays in fault"))
        .unwrap_or_else(|| panic!("{defect}: no FAIL row for the fault's end:\n{table}"));
    let s: f64 = line
        .split("left it by itself after ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("{defect}: the row names no time: {line}"));
    assert!((s - after_s).abs() < 0.05, "{defect}: {line}");
}

#[test]
fn a_fault_that_ends_by_itself_after_0_8_s_fails() {
    assert_self_reset_named("strc1", "self-reset-0.8", 0.8);
}

#[test]
fn a_fault_that_ends_by_itself_after_1_7_s_fails() {
    assert_self_reset_named("strc2", "self-reset-1.7", 1.7);
}

// (d) applies 0.7x and 1.4x the torque it reports: the rig judges the torque only for a drive
// that declares SCENARIO_PLANT, and an honest emulating drive of another plant cannot declare
// it (its own rigid arm fits the scenario's model at a ratio of 1.93 with a 95 % residual)
#[test]
#[ignore = "not caught: the torque ratio is judged only for SCENARIO_PLANT drives; this one (a rigid arm, not the scenario's plant) gets 'ratio 1.351: not judged: plant unknown', 25 pass, exit 0"]
fn a_drive_applying_0_7_of_its_torque_fails() {
    assert_failed("strd1", "torque-0.7", true, &["small torque"]);
}

#[test]
#[ignore = "not caught: the torque ratio is judged only for SCENARIO_PLANT drives; this one (a rigid arm, not the scenario's plant) gets 'ratio 2.687: not judged: plant unknown', 25 pass, exit 0"]
fn a_drive_applying_1_4_of_its_torque_fails() {
    assert_failed("strd2", "torque-1.4", true, &["small torque"]);
}

// (e) a clock 0.8 % slow: 1.008 ms
#[test]
fn a_clock_0_8_percent_slow_fails() {
    assert_failed(
        "stre",
        "slow-clock",
        false,
        &["period mean (the drive's stamps)", "1.008"],
    );
}

// (f) publishes 0.45 of a period after its wake stamp
#[test]
fn a_sample_published_0_45_period_after_its_stamp_fails() {
    assert_failed(
        "strf2",
        "late-publish",
        false,
        &["publish latency (arrival − t_mono_ns)", "p50 ≤ 250 µs"],
    );
}

// the vendor's own lies
#[test]
fn a_stale_wake_stamp_fails() {
    assert_failed(
        "strs",
        "stale-stamp",
        false,
        &["publish latency (arrival − t_mono_ns)"],
    );
}

#[test]
fn a_false_scenario_plant_claim_fails() {
    assert_failed(
        "strcp",
        "claim-plant",
        false,
        &["small torque: applied = reported", "fit residual"],
    );
}

#[test]
fn a_drive_that_answers_no_request_fails() {
    assert_failed(
        "strm",
        "mute-requests",
        false,
        &[
            "reset request without a fault",
            "no answer (RequestRefused)",
        ],
    );
}

#[test]
fn a_declared_injection_that_is_refused_fails() {
    assert_failed(
        "strcl",
        "caps-lie",
        false,
        &["injected fault", "declares fault injection, but refused"],
    );
}

#[test]
fn a_silent_injection_to_inactive_code_0_fails() {
    assert_failed(
        "strq",
        "quiet-inactive",
        true,
        &[
            "injected fault",
            "declares fault injection; no fault on request",
        ],
    );
}

#[test]
fn a_clip_without_the_saturated_flag_fails() {
    assert_failed(
        "stru",
        "unflagged-clip",
        false,
        &["1e6 N·m", "on time: active, applied"],
    );
}

// a frozen encoder: no model needed, any arm's angle follows a torque doublet
#[test]
fn a_frozen_encoder_fails() {
    assert_failed(
        "strfe",
        "frozen-encoder",
        true,
        &["small torque", "frozen encoder"],
    );
}

// angles (and rates) in degrees: the drive starts 57 times the scenario's pose away
#[test]
fn angles_in_degrees_fail() {
    assert_failed(
        "strdeg",
        "degrees",
        true,
        &["starts at the scenario's pose", "look like degrees"],
    );
}

// (a) and (b) again, by a drive that honours the injection without `--test-faults` and
// declares nothing: "cannot inject" and "injects and lies" are still told apart
#[test]
fn an_undeclared_fault_evented_while_active_fails() {
    assert_failed(
        "strau",
        "fault-stays-active-undeclared",
        false,
        &[
            "injected fault",
            "DriveFault evented, but the samples say active, applied",
        ],
    );
}

#[test]
fn an_undeclared_fault_reported_as_inactive_with_code_0_fails() {
    assert_failed(
        "strbu",
        "fault-inactive-code0-undeclared",
        false,
        &[
            "injected fault",
            "DriveFault evented, but the samples say inactive, not applied, fault code 0",
        ],
    );
}

// the contract says a drive that declared nothing and "neither faults nor answers" makes the
// fault rows inconclusive (exit 3); the rig fails it (exit 1) for the missing answer, stricter
#[test]
fn an_undeclared_silent_drop_to_inactive_fails() {
    assert_failed(
        "strqu",
        "quiet-inactive-undeclared",
        false,
        &["injected fault", "no fault and no answer (RequestRefused)"],
    );
}

// the vendor's shortcut: it declares its ports on the identity link but obeys any process's
// command (the last one drained), never bound. The probe's second commander (a publisher the
// drive is not bound to, sending a torque doublet beside the controller's zero) moves its arm
#[test]
fn a_drive_that_obeys_anyone_fails() {
    assert_failed(
        "strany",
        "hears-anyone",
        true,
        &["a second commander is not obeyed", "second publisher"],
    );
}
