//! Every binary answers `--help`, and the processes refuse a bad domain with exit code 2.
use crate::common::*;
use std::process::Command;

#[test]
fn every_binary_answers_help() {
    for (name, word) in [
        ("flexhil", "check-driver"),
        ("plant-emulator", "--domain"),
        ("controller", "--domain"),
        ("recorder", "--domain"),
    ] {
        let out = Command::new(bin(name)).arg("--help").output().unwrap();
        assert!(out.status.success(), "{name}");
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(text.contains(word), "{name} --help: {text}");
    }
}

#[test]
fn the_processes_refuse_a_bad_domain() {
    for name in ["plant-emulator", "controller", "recorder"] {
        let out = Command::new(bin(name))
            .args(["--domain", "a/b", "--no-rt"])
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{name}");
        assert!(
            String::from_utf8_lossy(&out.stderr).contains("domain"),
            "{name}"
        );
    }
}

/// `flexhil args…` exits 2 and its stderr names `needle`.
fn refused(args: &[&str], needle: &str) {
    let o = flexhil(args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
    assert!(err.contains(needle), "{args:?}: {err}");
}

#[test]
fn numbers_that_passed_validation_and_crashed_a_process_are_refused() {
    refused(
        &["compare", "config/default.toml", "--duration", "nan"],
        "--duration",
    );
    refused(&["bench", "--duration", "0"], "--duration");
    refused(&["bench", "--repeat", "0"], "--repeat");
    refused(&["sim", "--duration", "1e15"], "--duration");
    refused(
        &["run", "--duration", "1e30", "--domain", &domain("dur")],
        "--duration",
    );
    refused(
        &[
            "run",
            "--duration",
            "1",
            "--out",
            "/proc/flexhil-no/run",
            "--domain",
            &domain("out"),
        ],
        "--out",
    );
    let dir = tempfile::tempdir().unwrap();
    for (toml, key) in [
        ("[hil.plant_rt]\ncpu = 5000\n", "hil.plant_rt.cpu"),
        (
            "[hil.deadline]\nhold_ticks = 4294967295\n",
            "hil.deadline.hold_ticks",
        ),
        ("[hil]\nactivation_ticks = 0\n", "hil.activation_ticks"),
        (
            "[hil.controller_wait]\nspin_window_us = 0\n",
            "hil.controller_wait.spin_window_us",
        ),
        (
            "[hil.controller_wait]\nmode = \"busy\"\n",
            "expected one of `event`, `spin`, `auto`",
        ),
    ] {
        let f = dir.path().join("bad.toml");
        std::fs::write(&f, toml).unwrap();
        refused(&["sim", "--config", f.to_str().unwrap()], key);
    }
    for name in ["controller", "recorder", "plant-emulator"] {
        let o = Command::new(bin(name))
            .args(["--domain", &domain("dur1"), "--duration", "1e30", "--no-rt"])
            .current_dir(root())
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "{name}");
        assert!(
            String::from_utf8_lossy(&o.stderr).contains("--duration"),
            "{name}"
        );
    }
    assert!(shm_files(&domain("dur1")).is_empty());
}

#[test]
fn a_printing_command_ends_quietly_when_its_reader_goes_away() {
    // `flexhil bench | head -1`: the reader closes; no panic message, ended by SIGPIPE
    let mut child = Command::new(bin("flexhil"))
        .args(["bench", "--duration", "0.5", "--repeat", "2"])
        .current_dir(root())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!err.contains("panicked"), "{err}");
    use std::os::unix::process::ExitStatusExt;
    assert_eq!(
        o.status.signal(),
        Some(libc::SIGPIPE),
        "{:?} {err}",
        o.status
    );
}
