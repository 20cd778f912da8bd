//! The certificate no drive can fool: `flexhil check-driver --probe` against the Python
//! driver with one deliberate defect of each class (a broken fault path both ways, a fault
//! that ends by itself after 0.5 s and 1.5 s, a clock 1 % slow, publishing half a period
//! late), each failing its named row with its reason, while the honest driver passes; and
//! the emulator answering every injection while inactive by faulting at once.

use crate::common::*;
use std::process::{Child, Command, Stdio};

/// The Python driver by hand in `d` with `--test-faults` and the defect `fault`.
fn start_python(py: &str, d: &str, fault: &str) -> Child {
    Command::new(py)
        .arg(python_driver())
        .args(["--domain", d, "--duration", "30", "--no-rt", "--standalone"])
        .args(["--test-faults", "--fault", fault])
        .current_dir(root())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap()
}

/// `check-driver --probe` of the Python driver with `fault`: (exit code, table).
fn probe_python(py: &str, fault: &str) -> (i32, String) {
    let d = domain(&format!("cert{}", fault.replace(['-', '.'], "")));
    let mut c = start_python(py, &d, fault);
    let o = probe(&d);
    let _ = c.kill();
    let _ = c.wait();
    flexhil_wire::remove_domain_files(&d).unwrap();
    let table = String::from_utf8_lossy(&o.stdout).into_owned();
    eprintln!("--fault {fault}:\n{table}");
    (o.status.code().unwrap_or(-1), table)
}

fn row<'a>(table: &'a str, name: &str) -> &'a str {
    table
        .lines()
        .find(|l| l.contains(name))
        .unwrap_or_else(|| panic!("no row {name} in\n{table}"))
}

#[test]
fn a_broken_fault_path_fails_both_ways() {
    let Some(py) = python() else { return };
    // it says DriveFault but stays active and applies the torque
    let (code, t) = probe_python(&py, "fault-event-only");
    assert_eq!(code, 1, "{t}");
    let r = row(&t, "injected fault");
    // active, and applied or (a command late under load) held: never in fault
    assert!(
        r.starts_with("FAIL") && r.contains("DriveFault evented, but the samples say active,"),
        "{t}"
    );
    // it takes the torque off but reports inactive, fault code 0
    let (code, t) = probe_python(&py, "fault-inactive-code0");
    assert_eq!(code, 1, "{t}");
    let r = row(&t, "injected fault");
    assert!(
        r.starts_with("FAIL") && r.contains("inactive") && r.contains("fault code 0"),
        "{t}"
    );
}

#[test]
fn a_fault_that_ends_by_itself_after_half_a_second_or_one_and_a_half_fails() {
    let Some(py) = python() else { return };
    for (fault, after) in [("self-reset-0.5", 0.5), ("self-reset-1.5", 1.5)] {
        let (code, t) = probe_python(&py, fault);
        assert_eq!(code, 1, "{t}");
        let r = row(&t, "stays in fault");
        assert!(
            r.starts_with("FAIL") && r.contains("left it by itself after"),
            "{t}"
        );
        let s: f64 = r
            .split("after ")
            .nth(1)
            .and_then(|x| x.split(' ').next())
            .and_then(|x| x.parse().ok())
            .unwrap_or_else(|| panic!("{r}"));
        assert!((s - after).abs() < 0.1, "{fault}: left after {s} s\n{t}");
    }
}

#[test]
fn a_clock_one_percent_slow_and_a_publisher_half_a_period_late_fail() {
    let Some(py) = python() else { return };
    let (code, t) = probe_python(&py, "clock-1pct");
    assert_eq!(code, 1, "{t}");
    let r = row(&t, "period mean (arrivals");
    let pct: f64 = r
        .rsplit('(')
        .next()
        .and_then(|x| x.split(' ').next())
        .and_then(|x| x.parse().ok())
        .unwrap_or_else(|| panic!("{r}"));
    assert!(r.starts_with("FAIL") && (0.8..1.2).contains(&pct), "{t}");
    let (code, t) = probe_python(&py, "late-publish");
    assert_eq!(code, 1, "{t}");
    assert!(row(&t, "publish latency").starts_with("FAIL"), "{t}");
    // the honest driver: every row but its torque (its plant is not the scenario's: said so)
    let (code, t) = probe_python(&py, "none");
    assert_certified(code, &t, 25);
    assert!(
        row(&t, "small torque").contains("not judged: plant unknown"),
        "{t}"
    );
    assert!(t.contains("does not say that the torque it applies"), "{t}");
}

/// The emulator, inactive, answers every injection `flexhil fault` accepts by faulting at
/// once (nothing latched for a later activation), and a reset request by leaving the fault;
/// without `--test-faults` it refuses the injection, saying why.
#[test]
fn the_inactive_emulator_answers_every_injection_at_once() {
    let d = domain("certemu");
    let mut c = Command::new(bin("plant-emulator"))
        .args([
            "--domain",
            &d,
            "--duration",
            "30",
            "--no-rt",
            "--standalone",
        ])
        .arg("--test-faults")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(500));
    let faults = [
        "overcurrent",
        "overvoltage",
        "undervoltage",
        "over-temperature",
        "encoder",
        "following-error",
        "bus-lost",
        "safe-torque-off",
        "numerical",
        "other",
    ];
    for f in faults {
        // one request process at a time, the last one's node gone (its clean-up done)
        std::thread::sleep(std::time::Duration::from_millis(200));
        let o = flexhil(&["fault", "--domain", &d, "inject", f]);
        let out = String::from_utf8_lossy(&o.stdout);
        assert_eq!(
            o.status.code(),
            Some(0),
            "{f}: {out}{}",
            String::from_utf8_lossy(&o.stderr)
        );
        assert!(out.contains("the drive faulted"), "{f}: {out}");
        std::thread::sleep(std::time::Duration::from_millis(200));
        let o = flexhil(&["fault", "--domain", &d, "reset"]);
        assert_eq!(o.status.code(), Some(0), "reset after {f}");
    }
    let o = flexhil(&["fault", "--domain", &d, "reset"]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("refused the request: not in fault"), "{out}");
    let _ = c.kill();
    let _ = c.wait();
    flexhil_wire::remove_domain_files(&d).unwrap();

    let d = domain("certemunf");
    let mut c = Command::new(bin("plant-emulator"))
        .args([
            "--domain",
            &d,
            "--duration",
            "30",
            "--no-rt",
            "--standalone",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(500));
    let o = flexhil(&["fault", "--domain", &d, "inject", "encoder"]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("not started with --test-faults"), "{out}");
    let _ = c.kill();
    let _ = c.wait();
    flexhil_wire::remove_domain_files(&d).unwrap();
}

/// The misuse driver (`tests/e2e/misuse_drive.c`) run alone with `FLEXHIL_MISUSE=misuse`
/// and `extra` arguments: (exit code, its stderr).
fn misuse(exe: &std::path::Path, what: &str, extra: &[&str]) -> (i32, String) {
    let d = domain(&format!("mis{what}"));
    let o = Command::new(exe)
        .env("FLEXHIL_MISUSE", what)
        .args(["--domain", &d, "--no-rt", "--standalone", "--duration", "1"])
        .args(extra)
        .output()
        .unwrap();
    let _ = flexhil_wire::remove_domain_files(&d);
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    eprintln!("FLEXHIL_MISUSE={what}:\n{err}");
    (o.status.code().unwrap_or(-1), err)
}

/// Each misuse of the C library is refused or named with its reason; none goes out as good.
#[test]
fn the_c_library_refuses_or_names_every_misuse() {
    let dir = tempfile::tempdir().unwrap();
    let exe = dir.path().join("misuse-drive");
    crate::c_drivers::build("cc", "-std=c11", "tests/e2e/misuse_drive.c", &exe);
    for (what, words) in [
        ("nullargv", "argv NULL"),
        ("twice", "called a second time"),
        ("flags", "flags are 0x4: reserved"),
    ] {
        let (code, err) = misuse(&exe, what, &[]);
        assert_eq!(code, 2, "{what}: {err}");
        assert!(err.contains(words), "{what}: {err}");
    }
    for (what, words) in [
        ("nan", "outside the contract's bounds (first on sample"),
        ("huge", "outside the contract's bounds"),
        ("status", "bits a drive may not set"),
        ("wait0", "wait_next_cycle returned a wake that is not one"),
        ("waitnow", "wait_next_cycle returned a wake that is not one"),
        ("slow", "overran the cycle"),
        (
            "badcode",
            "fault code outside the table 1 times (first 0xdeadbeef",
        ),
    ] {
        let (_, err) = misuse(&exe, what, &[]);
        assert!(err.contains(words), "{what}: {err}");
    }
    // a drive that returns at once from wait_next_cycle still cycles at the period
    let (_, err) = misuse(&exe, "waitnow", &[]);
    let cycles: u64 = err
        .lines()
        .find_map(|l| {
            l.strip_prefix("misuse-drive: ")?
                .split(" cycles")
                .next()?
                .parse()
                .ok()
        })
        .unwrap_or_else(|| panic!("{err}"));
    assert!(cycles <= 1100, "{cycles} cycles in 1 s\n{err}");
    // the driver's own options after --
    let (code, err) = misuse(&exe, "args", &["--", "--bus", "can0"]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("2 own arguments: --bus can0"), "{err}");
}

/// An injection the drive promised (inject_fault returned 1) and never did: the library
/// faults it anyway (the probe sees the fault) and names the broken promise.
#[test]
fn an_injection_promise_not_kept_is_named_and_faults_the_drive_anyway() {
    let dir = tempfile::tempdir().unwrap();
    let exe = dir.path().join("misuse-drive");
    crate::c_drivers::build("cc", "-std=c11", "tests/e2e/misuse_drive.c", &exe);
    let d = domain("mispromise");
    let c = Command::new(&exe)
        .env("FLEXHIL_MISUSE", "promise")
        .args([
            "--domain",
            &d,
            "--no-rt",
            "--standalone",
            "--duration",
            "20",
            "--test-faults",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let o = probe(&d);
    let table = String::from_utf8_lossy(&o.stdout).into_owned();
    signal(c.id() as i32, libc::SIGINT);
    let out = c.wait_with_output().unwrap();
    let _ = flexhil_wire::remove_domain_files(&d);
    let err = String::from_utf8_lossy(&out.stderr);
    eprintln!("{table}\n{err}");
    assert!(row(&table, "injected fault").starts_with("PASS"), "{table}");
    assert!(
        err.contains("accepted 1 fault injections on which neither"),
        "{err}"
    );
}
