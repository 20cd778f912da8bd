//! The binary answers `--help` (this test also makes `cargo test` build it for `tests/`).

#[test]
fn help_lists_the_subcommands() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_flexhil"))
        .arg("--help")
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("sim") && text.contains("bench"), "{text}");
}
