//! The walls of the workspace, read from the manifests: which crate may link which. Each rule is
//! one of `docs/architecture.md`'s ("The house"): a crate is a wall or a deliverable, and these
//! tests keep the walls standing when code moves.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// A workspace crate's normal dependencies: the other workspace crates (with the features it
/// asks of each) and whether it names iceoryx2 itself.
struct Crate {
    deps: BTreeMap<String, Vec<String>>,
    iceoryx2: bool,
}

fn manifest(dir: &Path) -> toml::Value {
    std::fs::read_to_string(dir.join("Cargo.toml"))
        .unwrap()
        .parse()
        .unwrap()
}

fn workspace() -> BTreeMap<String, Crate> {
    let mut out = BTreeMap::new();
    for e in std::fs::read_dir(Path::new(ROOT).join("crates")).unwrap() {
        let dir = e.unwrap().path();
        let t = manifest(&dir);
        let name = t["package"]["name"].as_str().unwrap().to_string();
        let table = t.get("dependencies").and_then(|d| d.as_table()).cloned();
        let table = table.unwrap_or_default();
        let deps = table
            .iter()
            .filter(|(k, _)| k.starts_with("flexhil-"))
            .map(|(k, v)| {
                let features = v
                    .get("features")
                    .and_then(|f| f.as_array())
                    .map(|a| a.iter().map(|f| f.as_str().unwrap().to_string()).collect())
                    .unwrap_or_default();
                (k.clone(), features)
            })
            .collect();
        let iceoryx2 = table
            .get("iceoryx2")
            .is_some_and(|v| v.get("optional").and_then(|o| o.as_bool()) != Some(true));
        out.insert(name, Crate { deps, iceoryx2 });
    }
    out
}

/// Every workspace crate `name` links (normal dependencies, transitively), and whether the
/// IPC comes with it: a crate naming iceoryx2, or the contract asked for with its `ipc`
/// feature (what `cargo build -p name` would build).
fn links(ws: &BTreeMap<String, Crate>, name: &str) -> (BTreeSet<String>, bool) {
    let mut seen = BTreeSet::new();
    let mut ipc = false;
    let mut todo = vec![name.to_string()];
    while let Some(c) = todo.pop() {
        let k = &ws[&c];
        ipc |= k.iceoryx2;
        for (d, features) in &k.deps {
            ipc |= d == "flexhil-wire" && features.iter().any(|f| f == "ipc");
            if seen.insert(d.clone()) {
                todo.push(d.clone());
            }
        }
    }
    (seen, ipc)
}

#[test]
fn the_plant_emulator_and_a_rust_driver_do_not_link_the_law() {
    let ws = workspace();
    for c in ["flexhil-emulator", "flexhil-driver", "flexhil-driver-c"] {
        let (l, _) = links(&ws, c);
        assert!(!l.contains("flexhil-control"), "{c} links the law: {l:?}");
        assert!(
            !l.contains("flexhil-assembly"),
            "{c} links the law's factory: {l:?}"
        );
    }
    // a driver needs the contract and the host, not the scenario's physics
    for c in ["flexhil-driver", "flexhil-driver-c"] {
        let (l, _) = links(&ws, c);
        for never in ["flexhil-plant", "flexhil-scenario", "flexhil-runfolder"] {
            assert!(!l.contains(never), "{c} links {never}: {l:?}");
        }
    }
}

#[test]
fn the_offline_commands_link_no_iceoryx2() {
    let ws = workspace();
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
        let (l, ipc) = links(&ws, c);
        assert!(!ipc, "{c} links the IPC (iceoryx2) through {l:?}");
        assert!(!l.contains("flexhil-rig"), "{c} links the processes: {l:?}");
    }
}

#[test]
fn the_launcher_links_none_of_the_processes_it_starts_nor_the_law() {
    let ws = workspace();
    let (l, _) = links(&ws, "flexhil-launcher");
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
fn physics_control_and_the_contract_know_nothing_above_them() {
    let ws = workspace();
    let (core, _) = links(&ws, "flexhil-core");
    assert!(core.is_empty(), "core links {core:?}");
    for c in ["flexhil-plant", "flexhil-control"] {
        let (l, ipc) = links(&ws, c);
        assert_eq!(l, BTreeSet::from(["flexhil-core".to_string()]), "{c}");
        assert!(!ipc);
    }
    let (wire, _) = links(&ws, "flexhil-wire");
    assert_eq!(
        wire,
        BTreeSet::from(["flexhil-core".to_string(), "flexhil-rt".to_string()]),
        "the contract links only the vocabulary and the clock"
    );
}

#[test]
fn the_plotting_is_the_reports_and_no_crate_links_the_offline_commands() {
    let ws = workspace();
    for (name, c) in &ws {
        assert!(
            !c.deps.contains_key("flexhil-report"),
            "{name} links the offline commands"
        );
        let t = manifest(
            &Path::new(ROOT)
                .join("crates")
                .join(&name["flexhil-".len()..]),
        );
        let plots = t
            .get("dependencies")
            .and_then(|d| d.get("plotters"))
            .is_some();
        assert!(
            !plots || name == "flexhil-report",
            "{name} draws plots of its own (plotters): the one plotting module is the report's"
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
            let n = lines[i..end].iter().position(|m| *m == close).unwrap_or(0) + 1;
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
