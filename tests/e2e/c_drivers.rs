//! The C and C++ example drivers (`drivers/c`, `drivers/cpp`), built here with the system
//! compilers against the driver-host library (`libflexhil_driver_c.a`, `flexhil_driver.h`):
//! each passes `flexhil check-driver --probe` (fault probes included) and closes the loop under
//! `flexhil run --driver` with the real controller and recorder.

use crate::common::*;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

pub(crate) fn lib() -> PathBuf {
    let deps = bin("flexhil").parent().unwrap().join("deps");
    let p = deps.join("libflexhil_driver_c.a");
    assert!(p.is_file(), "{} not built", p.display());
    p
}

/// Start `exe` by hand in `d` (`--standalone --no-rt` and `extra`), run `check-driver --probe`
/// on it, stop it, clean its domain; the table must certify it with `passes` checks.
fn assert_probe_passes(exe: &Path, d: &str, extra: &[&str], passes: usize) {
    let mut c = Command::new(exe)
        .args(["--domain", d, "--no-rt", "--standalone"])
        .args(extra)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let o = probe(d);
    let table = String::from_utf8_lossy(&o.stdout).into_owned();
    let _ = c.kill();
    let _ = c.wait();
    flexhil_wire::remove_domain_files(d).unwrap();
    assert_certified(o.status.code().unwrap_or(-1), &table, passes);
}

/// Compile `src` with `compiler` into `out`.
pub(crate) fn build(compiler: &str, std: &str, src: &str, out: &Path) {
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
    assert_probe_passes(exe, &d, &["--duration", "40", "--test-faults"], 25);

    close_the_loop(exe, tag, name, &[]);
}

/// `flexhil run --driver exe` for 4 s (with `env` set for the driver): the controller holds
/// 10 N on the driver's wall, the arm where the controller's geometry expects it (`e2` small:
/// the driver started it at the pose of the settings), no figures of merit without ground
/// truth.
fn close_the_loop(exe: &Path, tag: &str, name: &str, env: &[(&str, &str)]) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let d = domain(&format!("run{tag}"));
    let o = Command::new(bin("flexhil"))
        .args(["run", "--duration", "4", "--domain", &d, "--out"])
        .arg(&out)
        .arg("--driver")
        .arg(exe)
        .envs(env.iter().copied())
        .current_dir(root())
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    eprintln!("{stdout}");
    assert_completed(&o);
    // what the library was granted of real time, in the contract's record
    assert_rt_reported(&stdout, &out);
    // no ground truth: the figures (and the verdict) are the driver's sensors', said so
    let fig = report(&out, "figures.json");
    assert_eq!(fig["measured"], true, "{fig}");
    assert!(stdout.contains("the driver's sensors"), "{stdout}");
    let t = report(&out, "timing-driver.json");
    let safe = counter(&t, "safe_action_engagements");
    let band = &fig["force_error_band_n"];
    if safe == 0 {
        assert!(
            (0..2).all(|i| band[i].as_f64().unwrap().abs() < 0.5),
            "the force held, as its sensor says: {fig}"
        );
        assert!(stdout.contains("verdict: within limits"), "{stdout}");
    } else {
        // a stall of this shared machine long enough for the safe action (zero torque) lifts
        // the tip off the wall: the band and the verdict say so, truly; the loop must still
        // close again (the force back on the wall at the end, below)
        eprintln!("{safe} safe-action engagements: the force band {band} is the stall's");
    }
    assert_eq!(t["process"], name);
    assert!(counter(&t, "activated_at_seq") >= 20);
    let mcap = out.join("run.mcap");
    let sensor = flexhil_runfolder::recording::messages(&mcap, "flexhil/sensor").unwrap();
    let tel = flexhil_runfolder::recording::messages(&mcap, "flexhil/telemetry").unwrap();
    // the paper's law presses the rigid arm on the mock's wall with f_d = 10 N
    assert_pressed_on_the_wall(&sensor, &tel, name);
    // θ2 where the controller's Ψ puts it (a driver with its own geometry was 0.36 rad off)
    let e2 = tel[tel.len() - 2000..]
        .iter()
        .map(|t| t["e_rad"][1].as_f64().unwrap().abs())
        .fold(0.0, f64::max);
    eprintln!("{name}: max |e2| over the last 2 s: {e2:.2e} rad");
    assert!(e2 < 0.02, "max |e2| {e2} rad");
    if let Some((_, timing)) = env.iter().find(|(k, _)| *k == "FLEXHIL_C_DRIVE_TIMING") {
        let log = std::fs::read_to_string(out.join("driver.log")).unwrap();
        assert!(log.contains("a real drive's timing"), "{timing}: {log}");
    }
    assert!(shm_files(&d).is_empty());
}

#[test]
fn the_c_driver_passes_check_driver_and_closes_the_loop() {
    let dir = tempfile::tempdir().unwrap();
    let exe = dir.path().join("flexhil_c_drive");
    build("cc", "-std=c11", "drivers/c/flexhil_c_drive.c", &exe);
    probe_and_run(&exe, "c", "c-drive");
}

/// The C mock with a real drive's timing (`FLEXHIL_C_DRIVE_TIMING=drive`: the torque acts from
/// its cycle to the next, its effect one sample later than the emulator's): the example wall
/// (1e5 N/m, 1500 N·s/m) is inside the stable range with it too.
#[test]
fn the_c_driver_with_a_real_drives_timing_holds_the_force_too() {
    let dir = tempfile::tempdir().unwrap();
    let exe = dir.path().join("flexhil_c_drive");
    build("cc", "-std=c11", "drivers/c/flexhil_c_drive.c", &exe);
    close_the_loop(
        &exe,
        "cdt",
        "c-drive",
        &[("FLEXHIL_C_DRIVE_TIMING", "drive")],
    );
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
    // its build line as the contract gives it, run from the repository's root (only min.c,
    // min and the library's folder are this test's: cargo test keeps the library in deps/)
    let line = doc
        .split("then `cc ")
        .nth(1)
        .and_then(|s| s.split('`').next())
        .expect("the contract's cc line");
    let words: Vec<&str> = line.split_whitespace().collect();
    assert!(
        words.contains(&"min.c") && words.contains(&"target/release/libflexhil_driver_c.a"),
        "{line}"
    );
    let o = Command::new("cc")
        .args(words.iter().map(|w| match *w {
            "min.c" => src.clone().into_os_string(),
            "min" => exe.clone().into_os_string(),
            "target/release/libflexhil_driver_c.a" => lib().into_os_string(),
            w => w.into(),
        }))
        .current_dir(root())
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "cc {line}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    // and it builds clean with the examples' warnings as errors
    build("cc", "-std=c11", src.to_str().unwrap(), &exe);
    let d = domain("ckmin");
    assert_probe_passes(&exe, &d, &["--duration", "30"], 22);
}
