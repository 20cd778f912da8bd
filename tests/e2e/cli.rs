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
