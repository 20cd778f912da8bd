//! The walls of the workspace, read from cargo's resolved graph: which crate may link which. Each rule is
//! one of `docs/architecture.md`'s ("The house"): a crate is a wall or a deliverable, and these
//! tests keep the walls standing when code moves.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn manifest(dir: &Path) -> toml::Value {
    std::fs::read_to_string(dir.join("Cargo.toml"))
        .unwrap()
        .parse()
        .unwrap()
}

/// The workspace's crates, by package name.
fn workspace() -> BTreeSet<String> {
    std::fs::read_dir(Path::new(ROOT).join("crates"))
        .unwrap()
        .map(|e| {
            let t = manifest(&e.unwrap().path());
            t["package"]["name"].as_str().unwrap().to_string()
        })
        .collect()
}

/// Every package `name` links, as cargo resolves it for `cargo build -p name`: its normal
/// dependencies, transitively, on this host, third-party crates included, with the
/// features that build would turn on (`cargo tree`, not the manifests: a dependency that
/// comes through a third-party crate, a target table or a feature shows too); and whether
/// iceoryx2 is among them.
fn links(name: &str) -> (BTreeSet<String>, bool) {
    static TREES: std::sync::Mutex<BTreeMap<String, BTreeSet<String>>> =
        std::sync::Mutex::new(BTreeMap::new());
    let mut trees = TREES.lock().unwrap_or_else(|e| e.into_inner());
    let all = trees.entry(name.to_string()).or_insert_with(|| {
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        let out = std::process::Command::new(cargo)
            .current_dir(ROOT)
            .args(["tree", "-e", "normal"])
            .args(["--prefix", "none", "-f", "{p}", "-p", name])
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8_lossy(&out.stdout)
            .lines()
            .filter_map(|l| l.split_whitespace().next().map(str::to_string))
            .filter(|p| p != name)
            .collect()
    });
    let ipc = all.contains("iceoryx2");
    let ours = all.iter().filter(|p| p.starts_with("flexhil")).cloned();
    (ours.collect(), ipc)
}

#[test]
fn the_plant_emulator_and_a_rust_driver_do_not_link_the_law() {
    for c in ["flexhil-emulator", "flexhil-driver", "flexhil-driver-c"] {
        let (l, _) = links(c);
        assert!(!l.contains("flexhil-control"), "{c} links the law: {l:?}");
        assert!(
            !l.contains("flexhil-assembly"),
            "{c} links the law's factory: {l:?}"
        );
    }
    // a driver needs the contract and the host, not the scenario's physics
    for c in ["flexhil-driver", "flexhil-driver-c"] {
        let (l, _) = links(c);
        for never in ["flexhil-plant", "flexhil-scenario", "flexhil-runfolder"] {
            assert!(!l.contains(never), "{c} links {never}: {l:?}");
        }
    }
}

#[test]
fn the_offline_commands_link_no_iceoryx2() {
    // the check sees the IPC where it is, through the contract's `ipc` feature
    assert!(links("flexhil-rig").1, "the processes link iceoryx2");
    assert!(
        !links("flexhil-wire").1,
        "the contract alone, without `ipc`"
    );
    for c in [
        "flexhil-report",
        "flexhil-runfolder",
        "flexhil-sim",
        "flexhil-shadow",
        "flexhil-assembly",
        "flexhil-scenario",
        "flexhil-control",
        "flexhil-plant",
        "flexhil-core",
    ] {
        let (l, ipc) = links(c);
        assert!(!ipc, "{c} links the IPC (iceoryx2) through {l:?}");
        assert!(!l.contains("flexhil-rig"), "{c} links the processes: {l:?}");
    }
}

#[test]
fn the_launcher_links_none_of_the_processes_it_starts_nor_the_law() {
    let (l, _) = links("flexhil-launcher");
    for process in [
        "flexhil-rig",
        "flexhil-monitor",
        "flexhil-emulator",
        "flexhil-driver",
        "flexhil-driver-c",
        "flexhil-sim",
        "flexhil-assembly",
        "flexhil-control",
    ] {
        assert!(!l.contains(process), "the launcher links {process}: {l:?}");
    }
}

#[test]
fn the_processes_the_run_folder_the_shadow_and_the_scenario_keep_their_walls() {
    let never = [
        // the processes beside the drive do not link the driver side (arrow 1)
        (
            "flexhil-rig",
            &["flexhil-driver", "flexhil-driver-c", "flexhil-emulator"][..],
        ),
        (
            "flexhil-monitor",
            &["flexhil-driver", "flexhil-driver-c", "flexhil-emulator"],
        ),
        // the run folder's files link no simulator and no law
        (
            "flexhil-runfolder",
            &["flexhil-sim", "flexhil-control", "flexhil-assembly"],
        ),
        // the shadow is the model only
        (
            "flexhil-shadow",
            &["flexhil-control", "flexhil-assembly", "flexhil-rig"],
        ),
        // the scenario names the law's settings without linking the law
        ("flexhil-scenario", &["flexhil-control", "flexhil-assembly"]),
        // the drive side links no run folder
        (
            "flexhil-emulator",
            &["flexhil-runfolder", "flexhil-rig", "flexhil-sim"],
        ),
    ];
    for (c, forbidden) in never {
        let (l, _) = links(c);
        for f in forbidden {
            assert!(!l.contains(*f), "{c} links {f}: {l:?}");
        }
    }
}

#[test]
fn the_contracts_ipc_is_asked_for_never_on_by_default() {
    // `links` counts the IPC where a crate asks for `wire`'s `ipc` feature; a default feature
    // or a feature of another crate forwarding it would bring it in unseen
    for e in std::fs::read_dir(Path::new(ROOT).join("crates")).unwrap() {
        let dir = e.unwrap().path();
        let t = manifest(&dir);
        let Some(features) = t.get("features").and_then(|f| f.as_table()) else {
            continue;
        };
        let name = t["package"]["name"].as_str().unwrap();
        if let Some(default) = features.get("default") {
            let d = default.as_array().unwrap();
            assert!(
                name != "flexhil-wire" || d.is_empty(),
                "flexhil-wire turns features on by default: {d:?}"
            );
        }
        for (f, v) in features {
            let on = v.as_array().unwrap().iter().filter_map(|x| x.as_str());
            for x in on {
                assert!(
                    !x.starts_with("flexhil-wire/"),
                    "{name}'s feature {f} forwards {x}: ask for it in [dependencies]"
                );
            }
        }
    }
}

#[test]
fn physics_control_and_the_contract_know_nothing_above_them() {
    let (core, _) = links("flexhil-core");
    assert!(core.is_empty(), "core links {core:?}");
    for c in ["flexhil-plant", "flexhil-control"] {
        let (l, ipc) = links(c);
        assert_eq!(l, BTreeSet::from(["flexhil-core".to_string()]), "{c}");
        assert!(!ipc);
    }
    let (wire, _) = links("flexhil-wire");
    assert_eq!(
        wire,
        BTreeSet::from(["flexhil-core".to_string(), "flexhil-rt".to_string()]),
        "the contract links only the vocabulary and the clock"
    );
}

#[test]
fn no_crate_links_the_offline_commands() {
    // that plotters is the report's alone: `only_the_plot_module_names_the_drawing_library`
    for name in workspace().iter().filter(|n| *n != "flexhil-report") {
        let (l, _) = links(name);
        assert!(
            !l.contains("flexhil-report"),
            "{name} links the offline commands"
        );
    }
}

/// The modules of one crate that name each other (`crate::a` in `a`'s sibling `b` and
/// `crate::b` in `a`): a circle of two files.
fn circles(src: &Path) -> Vec<(String, String)> {
    let mut uses: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    let mut files = vec![src.to_path_buf()];
    while let Some(p) = files.pop() {
        if p.is_dir() {
            files.extend(std::fs::read_dir(&p).unwrap().map(|e| e.unwrap().path()));
            continue;
        }
        if p.extension().is_none_or(|e| e != "rs") {
            continue;
        }
        let rel = p.strip_prefix(src).unwrap().with_extension("");
        let me = rel.to_string_lossy().replace('/', "::");
        let text = std::fs::read_to_string(&p).unwrap();
        let code = text.split("#[cfg(test)]").next().unwrap();
        for line in code.lines().filter(|l| !l.trim_start().starts_with("//")) {
            for part in line.split("crate::").skip(1) {
                let path: String = part
                    .chars()
                    .take_while(|c| c.is_alphanumeric() || *c == '_' || *c == ':')
                    .collect();
                let segs: Vec<&str> = path.split("::").collect();
                // the longest module path that is a file of this crate
                for n in (1..=segs.len()).rev() {
                    let m = segs[..n].join("::");
                    if m != me && src.join(segs[..n].join("/")).with_extension("rs").exists() {
                        uses.entry(me.clone()).or_default().insert(m);
                        break;
                    }
                }
            }
        }
    }
    let mut out = Vec::new();
    for (a, bs) in &uses {
        for b in bs {
            let back = uses.get(b).is_some_and(|s| s.contains(a));
            let parent = a.starts_with(&format!("{b}::")) || b.starts_with(&format!("{a}::"));
            if back && a < b && !parent {
                out.push((a.clone(), b.clone()));
            }
        }
    }
    out
}

#[test]
fn no_two_files_of_a_crate_name_each_other() {
    let mut found = Vec::new();
    for e in std::fs::read_dir(Path::new(ROOT).join("crates")).unwrap() {
        let dir = e.unwrap().path();
        for (a, b) in circles(&dir.join("src")) {
            found.push(format!("{}: {a} <-> {b}", dir.display()));
        }
    }
    assert!(found.is_empty(), "file circles:\n{}", found.join("\n"));
}

/// Each production function's length in lines (signature to closing brace): every `fn` of
/// `dir`'s sources before their `#[cfg(test)]` part, found by its indentation.
fn function_lengths(dir: &Path, out: &mut Vec<(usize, String)>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        let name = p.file_name().unwrap().to_string_lossy().to_string();
        if p.is_dir() {
            if !["tests", "benches", "examples", "include", "target"].contains(&name.as_str()) {
                function_lengths(&p, out);
            }
            continue;
        }
        if !name.ends_with(".rs") {
            continue;
        }
        let text = std::fs::read_to_string(&p).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        let end = lines
            .iter()
            .position(|l| l.starts_with("#[cfg(test)]"))
            .unwrap_or(lines.len());
        for (i, l) in lines[..end].iter().enumerate() {
            let t = l.trim_start();
            let sig = t
                .trim_start_matches("pub(crate) ")
                .trim_start_matches("pub(super) ")
                .trim_start_matches("pub ")
                .trim_start_matches("const ")
                .trim_start_matches("unsafe ")
                .trim_start_matches("extern \"C\" ");
            if !sig.starts_with("fn ") || l.trim_end().ends_with(';') {
                continue;
            }
            let close = format!("{}}}", &l[..l.len() - t.len()]);
            // a one-line function ends on its own line; one whose brace is not found at its
            // indentation counts as the rest of the file (named, so the test fails loudly)
            let n = if l.trim_end().ends_with('}') {
                1
            } else {
                lines[i..end]
                    .iter()
                    .position(|m| *m == close)
                    .map_or(end - i, |k| k + 1)
            };
            out.push((n, format!("{}:{} {}", p.display(), i + 1, sig)));
        }
    }
}

#[test]
fn no_production_function_is_over_80_lines() {
    let mut all = Vec::new();
    function_lengths(&Path::new(ROOT).join("crates"), &mut all);
    function_lengths(&Path::new(ROOT).join("bins"), &mut all);
    assert!(all.len() > 1000, "found only {} functions", all.len());
    let long: Vec<String> = all
        .iter()
        .filter(|(n, _)| *n > 80)
        .map(|(n, f)| format!("{n} lines: {f}"))
        .collect();
    assert!(
        long.is_empty(),
        "functions over 80 lines:\n{}",
        long.join("\n")
    );
}

/// Where the drawing library may be named: the report's one plotting module.
const PLOT_MODULE: [&str; 2] = ["crates/report/src/plot.rs", "crates/report/src/plot/"];

/// Every Rust file of the workspace below `dir` (built output and hidden folders left out).
fn rust_files(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        let name = p.file_name().unwrap().to_string_lossy();
        if name.starts_with('.') || name == "target" {
            continue;
        }
        if p.is_dir() {
            rust_files(&p, out);
        } else if name.ends_with(".rs") {
            out.push(p);
        }
    }
}

/// Skip a string literal whose opening quote is at `b[i]`, `hashes` the `#`s of a raw one
/// (`None`: a plain string, with escapes); returns the index after its closing quote.
fn skip_string(b: &[char], mut i: usize, hashes: Option<usize>) -> usize {
    i += 1;
    while i < b.len() {
        match (b[i], hashes) {
            ('\\', None) => i += 2,
            ('"', None) => return i + 1,
            ('"', Some(n)) if b[i + 1..].iter().take(n).filter(|c| **c == '#').count() == n => {
                return i + 1 + n
            }
            _ => i += 1,
        }
    }
    i
}

/// Rust source without its comments and its string and character literals: what the code
/// names.
fn code_of(text: &str) -> String {
    let b: Vec<char> = text.chars().collect();
    let (mut out, mut i) = (String::new(), 0);
    let at = |i: usize| b.get(i).copied().unwrap_or(' ');
    while i < b.len() {
        let (c, next) = (b[i], at(i + 1));
        let ident_before = i > 0 && (b[i - 1].is_alphanumeric() || b[i - 1] == '_');
        if c == '/' && next == '/' {
            while i < b.len() && b[i] != '\n' {
                i += 1;
            }
        } else if c == '/' && next == '*' {
            let mut depth = 0;
            loop {
                if i >= b.len() {
                    break;
                }
                if b[i] == '/' && at(i + 1) == '*' {
                    depth += 1;
                    i += 2;
                } else if b[i] == '*' && at(i + 1) == '/' {
                    depth -= 1;
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    i += 1;
                }
            }
            out.push(' ');
        } else if c == 'r' && !ident_before && (next == '"' || next == '#') {
            let n = b[i + 1..].iter().take_while(|c| **c == '#').count();
            if at(i + 1 + n) == '"' {
                i = skip_string(&b, i + 1 + n, Some(n));
                out.push_str("\"\"");
            } else {
                out.push(c);
                i += 1;
            }
        } else if c == '"' {
            i = skip_string(&b, i, None);
            out.push_str("\"\"");
        } else if c == '\'' && next == '\\' {
            // an escaped character: up to its closing quote
            i += 2;
            while i < b.len() && b[i] != '\'' {
                i += 1;
            }
            i += 1;
        } else if c == '\'' && at(i + 2) == '\'' {
            i += 3;
        } else {
            out.push(c);
            i += 1;
        }
    }
    out
}

/// Whether `code` names `word` as a whole identifier.
fn names(code: &str, word: &str) -> bool {
    let ident = |c: Option<char>| c.is_some_and(|c| c.is_alphanumeric() || c == '_');
    code.match_indices(word).any(|(i, _)| {
        !ident(code[..i].chars().next_back()) && !ident(code[i + word.len()..].chars().next())
    })
}

/// Every dependency a manifest's package asks for, of every kind and target, by the name of
/// the package it is (`package = "…"` of a renamed one).
fn dependencies(t: &toml::Value) -> BTreeSet<String> {
    let kinds = ["dependencies", "dev-dependencies", "build-dependencies"];
    let mut tables: Vec<&toml::Value> = kinds.iter().filter_map(|k| t.get(*k)).collect();
    if let Some(targets) = t.get("target").and_then(|x| x.as_table()) {
        for spec in targets.values() {
            tables.extend(kinds.iter().filter_map(|k| spec.get(*k)));
        }
    }
    let mut out = BTreeSet::new();
    for table in tables.iter().filter_map(|x| x.as_table()) {
        for (key, v) in table {
            let package = v.get("package").and_then(|p| p.as_str()).unwrap_or(key);
            out.insert(package.to_string());
        }
    }
    out
}

#[test]
fn only_the_plot_module_names_the_drawing_library() {
    let mut files = Vec::new();
    rust_files(Path::new(ROOT), &mut files);
    assert!(files.len() > 100, "{} Rust files", files.len());
    let mut found = Vec::new();
    for f in &files {
        let rel = f
            .strip_prefix(ROOT)
            .unwrap()
            .to_string_lossy()
            .replace('\\', "/");
        if PLOT_MODULE.iter().any(|p| rel.starts_with(p)) {
            continue;
        }
        if names(&code_of(&std::fs::read_to_string(f).unwrap()), "plotters") {
            found.push(rel);
        }
    }
    assert!(
        found.is_empty(),
        "plotters named outside the report's plot module (hand plot plain data instead): {found:?}"
    );
    let mut dirs = vec![Path::new(ROOT).to_path_buf()];
    for e in std::fs::read_dir(Path::new(ROOT).join("crates")).unwrap() {
        dirs.push(e.unwrap().path());
    }
    for dir in dirs {
        let t = manifest(&dir);
        let name = t["package"]["name"].as_str().unwrap().to_string();
        let deps = dependencies(&t);
        for lib in [
            "plotters",
            "plotters-backend",
            "plotters-bitmap",
            "plotters-svg",
        ] {
            assert!(
                !deps.contains(lib) || name == "flexhil-report",
                "{name} depends on {lib}: the one plotting module is the report's"
            );
        }
    }
}

#[test]
fn the_code_reader_sees_names_not_comments_or_strings() {
    let code = code_of(
        "// plotters\n/* a /* plotters */ */ let s = \"plotters\"; let r = r#\"plotters\"#;\n\
         let c = '\"'; let q = '\\''; fn f<'a>(x: &'a str) {}\nuse plotters::prelude::*;",
    );
    assert_eq!(code.matches("plotters").count(), 1, "{code}");
    assert!(code.contains("fn f<'a>(x: &'a str)"), "{code}");
    assert!(names(&code, "plotters"));
    assert!(!names("my_plotters::x; plotters_x", "plotters"));
}

#[test]
fn the_circle_finder_finds_two_files_that_name_each_other() {
    let dir = tempfile::tempdir().unwrap();
    let src = dir.path();
    std::fs::create_dir_all(src.join("config")).unwrap();
    std::fs::write(src.join("lib.rs"), "pub mod config;\n").unwrap();
    std::fs::write(
        src.join("config.rs"),
        "pub mod limits;\npub mod validate;\n",
    )
    .unwrap();
    let limits = "use crate::config::validate::Violation;\npub fn limit() {}\n";
    std::fs::write(src.join("config/limits.rs"), limits).unwrap();
    let validate = "use crate::config::limits::limit;\npub struct Violation;\n";
    std::fs::write(src.join("config/validate.rs"), validate).unwrap();
    assert_eq!(
        circles(src),
        vec![("config::limits".to_string(), "config::validate".to_string())]
    );
    // one way only is no circle
    std::fs::write(src.join("config/limits.rs"), "pub fn limit() {}\n").unwrap();
    assert!(circles(src).is_empty());
}
