//! The C and C++ example drivers (`drivers/c`, `drivers/cpp`), built here with the system
//! compilers against the driver-host library (`libflexhil_driver_c.a`, `flexhil_driver.h`):
//! each passes `flexhil check-driver --probe` (fault probes included) and closes the loop under
//! `flexhil run --driver` with the real controller and recorder.

use crate::common::*;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

fn lib() -> PathBuf {
    let deps = bin("flexhil").parent().unwrap().join("deps");
    let p = deps.join("libflexhil_driver_c.a");
    assert!(p.is_file(), "{} not built", p.display());
    p
}

/// Compile `src` with `compiler` into `out`.
fn build(compiler: &str, std: &str, src: &str, out: &Path) {
    let r = root();
    let o = Command::new(compiler)
        .args(["-O2", std, "-Wall", "-Wextra", "-Werror"])
        .arg(format!("-I{}", r.join("crates/wire/include").display()))
        .arg(format!("-I{}", r.join("crates/driver-c/include").display()))
        .arg(format!("-I{}", r.join("drivers/c").display()))
        .arg("-o")
        .arg(out)
        .arg(r.join(src))
        .arg(lib())
        .args(["-lpthread", "-ldl", "-lm", "-lrt"])
        .output()
        .unwrap_or_else(|e| panic!("{compiler}: {e} (.ci/run installs gcc and g++)"));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

fn probe_and_run(exe: &Path, tag: &str, name: &str) {
    let d = domain(&format!("ck{tag}"));
    let mut c = Command::new(exe)
        .args([
            "--domain",
            &d,
            "--duration",
            "40",
            "--no-rt",
            "--standalone",
            "--test-faults",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // a shared 2-core machine stalls for milliseconds: regularity is bounded loosely here
    let o = flexhil(&[
        "check-driver",
        "--domain",
        &d,
        "--probe",
        "--no-rt",
        "--max-p99-periods",
        "50",
    ]);
    let table = String::from_utf8_lossy(&o.stdout).into_owned();
    let _ = c.kill();
    let _ = c.wait();
    flexhil_wire::remove_domain_files(&d).unwrap();
    eprintln!("{table}");
    assert_eq!(o.status.code(), Some(0), "{table}");
    assert_eq!(table.matches("PASS").count(), 20, "{table}");

    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let d = domain(&format!("run{tag}"));
    let o = flexhil_run(&[
        "--duration",
        "4",
        "--domain",
        &d,
        "--out",
        out.to_str().unwrap(),
        "--driver",
        exe.to_str().unwrap(),
    ]);
    eprintln!("{}", String::from_utf8_lossy(&o.stdout));
    assert_completed(&o);
    let t = report(&out, "timing-driver.json");
    assert_eq!(t["process"], name);
    assert!(counter(&t, "activated_at_seq") >= 20);
    let mcap = out.join("run.mcap");
    let sensor = flexhil_recording::messages(&mcap, "flexhil/sensor").unwrap();
    let tel = flexhil_recording::messages(&mcap, "flexhil/telemetry").unwrap();
    let active = sensor.iter().filter(|s| s["drive_state"] == 2).count();
    let applied = sensor.iter().filter(|s| s["command"] == 1).count();
    assert!(
        applied as f64 > 0.95 * active as f64,
        "{applied} of {active}"
    );
    // the paper's law presses the rigid arm on the mock's wall with f_d = 10 N
    let last: Vec<f64> = tel[tel.len() - 500..]
        .iter()
        .map(|t| t["force_estimate_n"].as_f64().unwrap())
        .collect();
    let (lo, hi) = last
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &f| {
            (a.min(f), b.max(f))
        });
    eprintln!("{name}: force over the last 0.5 s: [{lo:.3}, {hi:.3}] N");
    assert!(lo > 9.0 && hi < 11.0, "[{lo}, {hi}] N");
    assert!(shm_files(&d).is_empty());
}

#[test]
fn the_c_driver_passes_check_driver_and_closes_the_loop() {
    let dir = tempfile::tempdir().unwrap();
    let exe = dir.path().join("flexhil_c_drive");
    build("cc", "-std=c11", "drivers/c/flexhil_c_drive.c", &exe);
    probe_and_run(&exe, "c", "c-drive");
}

#[test]
fn the_cpp_driver_passes_check_driver_and_closes_the_loop() {
    let dir = tempfile::tempdir().unwrap();
    let exe = dir.path().join("flexhil_cpp_drive");
    build(
        "c++",
        "-std=c++17",
        "drivers/cpp/flexhil_cpp_drive.cpp",
        &exe,
    );
    probe_and_run(&exe, "cpp", "cpp-drive");
}

#[test]
fn the_contracts_minimal_driver_builds_and_passes_check_driver() {
    // the C block of docs/driver-contract.md, as written there
    let doc = std::fs::read_to_string(root().join("docs/driver-contract.md")).unwrap();
    let code = doc
        .split("```c\n")
        .nth(1)
        .and_then(|s| s.split("```").next())
        .expect("a C block in the contract");
    let dir = tempfile::tempdir().unwrap();
    let src = dir.path().join("min.c");
    std::fs::write(&src, code).unwrap();
    let exe = dir.path().join("min");
    build("cc", "-std=c11", src.to_str().unwrap(), &exe);
    let d = domain("ckmin");
    let mut c = Command::new(&exe)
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
    let o = flexhil(&[
        "check-driver",
        "--domain",
        &d,
        "--probe",
        "--no-rt",
        "--max-p99-periods",
        "50",
    ]);
    let table = String::from_utf8_lossy(&o.stdout).into_owned();
    let _ = c.kill();
    let _ = c.wait();
    flexhil_wire::remove_domain_files(&d).unwrap();
    eprintln!("{table}");
    assert_eq!(o.status.code(), Some(0), "{table}");
    assert_eq!(table.matches("PASS").count(), 17, "{table}");
}
