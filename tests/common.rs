//! Helpers for the end-to-end tests: find the workspace's binaries and run them.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// `target/<profile>/<name>`: the binaries `cargo test --workspace` built beside this test.
pub fn bin(name: &str) -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    let dir = exe
        .parent()
        .and_then(Path::parent)
        .expect("target/<profile>");
    let p = dir.join(name);
    assert!(
        p.is_file(),
        "{} not built: run the tests with `cargo test --workspace`",
        p.display()
    );
    p
}

/// The repository root (where `config/` lives).
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Run `flexhil` with `args` from the repository root.
pub fn flexhil(args: &[&str]) -> Output {
    Command::new(bin("flexhil"))
        .args(args)
        .current_dir(root())
        .output()
        .expect("flexhil runs")
}
