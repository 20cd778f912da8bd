//! One home each (`docs/architecture.md`, "The house"): the channels of a run are the rows of
//! the contract's table (`flexhil_wire::channels::CHANNELS`), which every place that handles
//! them iterates; a place that names a channel itself, or misses one, fails here.

use crate::common::*;
use flexhil_wire::channels::{of_run, CHANNELS};

/// The places that handle every channel: the recorder, the live view, the run folder's
/// reader, the recording's channels (the recorded form of each), the offline writer and the
/// launcher's watch for processes it did not start.
const CHANNEL_PLACES: [&str; 6] = [
    "crates/rig/src/recorder.rs",
    "crates/monitor/src/lib.rs",
    "crates/runfolder/src/read.rs",
    "crates/runfolder/src/recording/channels.rs",
    "crates/sim/src/run_folder.rs",
    "crates/launcher/src/outsiders.rs",
];

/// The code of a source file without its comments and its test modules (an inline one ends
/// the file; a `#[cfg(test)]` item of one line is dropped).
fn code_of(path: &str) -> String {
    let text = std::fs::read_to_string(root().join(path)).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let mut code = Vec::new();
    let mut i = 0;
    while i < lines.len() {
        if lines[i].trim() == "#[cfg(test)]" {
            let next = lines.get(i + 1).map_or("", |l| l.trim());
            if next.starts_with("mod ") && next.ends_with('{') {
                break;
            }
            i += 2;
            continue;
        }
        code.push(lines[i].split("//").next().unwrap_or(""));
        i += 1;
    }
    code.join("\n")
}

#[test]
fn every_place_that_handles_the_channels_iterates_the_table_and_handles_each_row() {
    let service_names = [
        "SENSOR",
        "COMMAND",
        "TELEMETRY",
        "TRUTH",
        "EVENTS",
        "SHADOW",
        "PARAMETERS",
    ];
    for place in CHANNEL_PLACES {
        let code = code_of(place);
        assert!(
            code.contains("channels::CHANNELS")
                || code.contains("channels::of_run")
                || code.contains("schema_of"),
            "{place} does not iterate the channel table"
        );
        for row in &CHANNELS {
            let kind = format!("ChannelKind::{:?}", row.kind);
            assert!(
                code.contains(&kind),
                "{place} does not handle {kind} ({})",
                row.topic
            );
            assert!(
                !code.contains(&format!("\"{}\"", row.topic)),
                "{place} names the topic {} itself: use the table's row",
                row.topic
            );
        }
        for name in service_names {
            let named = format!("service::{name}");
            let lists = code.match_indices(&named).any(|(i, _)| {
                let next = code[i + named.len()..].chars().next().unwrap_or(' ');
                !(next.is_ascii_alphanumeric() || next == '_')
            });
            assert!(
                !lists,
                "{place} lists the channel {named} itself: iterate the table"
            );
        }
        // a topic of the run that is no row of the table
        for (i, _) in code.match_indices("\"flexhil/") {
            let topic: String = code[i + 1..].chars().take_while(|c| *c != '"').collect();
            assert!(
                flexhil_wire::channels::of_topic(&topic).is_some(),
                "{place} names {topic}, which is no channel of the table"
            );
        }
    }
}

#[test]
fn the_offline_writer_records_exactly_the_offline_rows_of_the_table() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let o = flexhil(&["sim", "--duration", "0.2", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let counts = flexhil_runfolder::recording::count_messages(&out.join("run.mcap")).unwrap();
    let got: Vec<&str> = counts.keys().map(String::as_str).collect();
    let mut want: Vec<&str> = of_run(false, false).map(|c| c.topic).collect();
    want.sort();
    assert_eq!(got, want);
    let schemas = flexhil_runfolder::recording::schemas(&out.join("run.mcap")).unwrap();
    for row in of_run(false, false) {
        assert_eq!(
            schemas[row.topic].0,
            flexhil_runfolder::recording::ros2msg::type_name(row.type_name),
            "{}",
            row.topic
        );
    }
}

/// Every `.rs` file under `dir`.
fn rust_files(dir: &std::path::Path, out: &mut Vec<std::path::PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() && !p.ends_with("tests") {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") && !p.ends_with("tests.rs") {
            out.push(p);
        }
    }
}

#[test]
fn every_run_file_name_is_written_once_in_the_table_of_run_files() {
    let names: Vec<String> = flexhil_rt::run_files::ALL
        .iter()
        .flat_map(|f| f.names())
        .collect();
    let mut files = Vec::new();
    for top in ["crates", "bins"] {
        rust_files(&root().join(top), &mut files);
    }
    assert!(files.len() > 100, "{}", files.len());
    let home = root().join("crates/rt/src/run_files.rs");
    let mut found = Vec::new();
    for f in files.iter().filter(|f| **f != home) {
        let rel = f.strip_prefix(root()).unwrap().display().to_string();
        let code = code_of(&rel);
        for n in &names {
            if code.contains(&format!("\"{n}\"")) {
                found.push(format!("{rel}: \"{n}\""));
            }
        }
    }
    assert!(
        found.is_empty(),
        "run-folder file names written outside crates/rt/src/run_files.rs (use its constants):\n{}",
        found.join("\n")
    );
}

/// A Python literal of the example driver's defaults as a TOML value.
fn python_default(text: &str) -> toml::Value {
    let text = text.trim().replace("1e-3", "0.001");
    toml::from_str::<toml::Table>(&format!("v = {text}")).unwrap()["v"].clone()
}

/// The numbers of a TOML value (an integer as a float), for comparing defaults.
fn numbers_of(v: &toml::Value) -> Vec<f64> {
    match v {
        toml::Value::Integer(n) => vec![*n as f64],
        toml::Value::Float(x) => vec![*x],
        toml::Value::Array(a) => a.iter().flat_map(numbers_of).collect(),
        _ => Vec::new(),
    }
}

/// The Python example driver reads the scenario itself: each key of the contract's table it
/// reads defaults to the row's default.
#[test]
fn the_python_drivers_defaults_of_the_driver_keys_are_the_contracts() {
    let text = std::fs::read_to_string(root().join("drivers/python/flexhil_driver.py")).unwrap();
    let tables = [
        ("s.get(\"timing\", {})", "timing"),
        ("hil", "hil"),
        ("dl", "hil.deadline"),
        ("plant", "plant"),
        ("contact", "contact"),
        ("init", "initial"),
    ];
    let mut compared = 0;
    for line in text.lines() {
        for (var, table) in tables {
            let Some(i) = line.find(&format!("{var}.get(\"")) else {
                continue;
            };
            let rest = &line[i + var.len() + 6..];
            let (leaf, rest) = rest.split_once('"').unwrap();
            let key = format!("{table}.{leaf}");
            let Some(row) = flexhil_wire::keys::driver_key(&key) else {
                continue;
            };
            let default = rest.trim_start_matches(',').split(')').next().unwrap();
            let got = python_default(default);
            let want = python_default(row.default);
            match (&got, &want) {
                (toml::Value::String(a), toml::Value::String(b)) => assert_eq!(a, b, "{key}"),
                _ => assert_eq!(numbers_of(&got), numbers_of(&want), "{key}: {line}"),
            }
            compared += 1;
        }
    }
    assert!(compared >= 10, "{compared} keys compared");
}
