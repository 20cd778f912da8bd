//! The Python driver's cycle against the contract's table of cycles (`cycle_table.json`
//! here, which the Rust host's own test reads too): `drivers/python/test_cycle_table.py`
//! runs its pure step functions on a fake drive and fake ports, so it needs a Python 3 and
//! no iceoryx2 (`FLEXHIL_PYTHON`, set by `scripts/test`, which `.ci/run` runs, to the
//! project's venv; else `python3`). Without one it says it skipped; in CI (`CI` set) that is a failure.

use std::path::Path;
use std::process::Command;

#[test]
fn every_cycle_of_the_contracts_table_holds_for_the_python_driver() {
    let py = std::env::var("FLEXHIL_PYTHON").unwrap_or_else(|_| "python3".into());
    let script =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../drivers/python/test_cycle_table.py");
    let out = match Command::new(&py).arg(&script).output() {
        Ok(o) => o,
        Err(e) if std::env::var_os("CI").is_none() => {
            eprintln!(
                "SKIPPED: no Python to run {} ({py}: {e}; FLEXHIL_PYTHON=...)",
                script.display()
            );
            return;
        }
        Err(e) => panic!("{py}: {e}: CI runs the Python driver's table (FLEXHIL_PYTHON)"),
    };
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    eprintln!("{text}");
    assert!(out.status.success(), "{py} {}:\n{text}", script.display());
    // every row ran, none was left out
    let table: serde_json::Value = serde_json::from_str(include_str!("cycle_table.json")).unwrap();
    let n = table["rows"].as_array().unwrap().len();
    assert!(text.contains(&format!("{n} of {n} rows")), "{text}");
}
