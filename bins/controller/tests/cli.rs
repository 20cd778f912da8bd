//! The binary answers `--help` and refuses a bad domain (this test also makes
//! `cargo test` build it for the end-to-end tests in `tests/`).

#[test]
fn help_and_bad_domain() {
    let exe = env!("CARGO_BIN_EXE_controller");
    let out = std::process::Command::new(exe)
        .arg("--help")
        .output()
        .unwrap();
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stdout).contains("--domain"));
    let out = std::process::Command::new(exe)
        .args(["--domain", "a/b", "--no-rt"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("domain"));
}
