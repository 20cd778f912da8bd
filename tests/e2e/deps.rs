//! Every dependency a manifest declares is one its code uses: a normal dependency is named by the
//! package's own code (not only by its tests), a dev-dependency by its tests, benches, examples
//! or doc examples, and none is declared twice. Read from the manifests and the sources, so an
//! unused dependency fails `scripts/test` (and so CI) instead of slowing every clean build.

use crate::common::root;
use std::path::{Path, PathBuf};

/// Dependencies the Rust code does not name, each for a reason the manifest's comment gives:
/// (package directory, dependency key).
const NOT_NAMED_BY_CODE: &[(&str, &str)] = &[
    // feature unification: the test build and the release build resolve the same features
    // (crates/rt/Cargo.toml says which)
    ("crates/rt", "bitflags"),
    ("crates/rt", "zerocopy"),
    // a build step, not an import: the C and C++ drivers' tests link libflexhil_driver_c.a
    (".", "flexhil-driver-c"),
];

/// The package directories: the root package (`bins/`, `tests/e2e/`) and every crate.
fn packages() -> Vec<PathBuf> {
    let mut v = vec![root()];
    for e in std::fs::read_dir(root().join("crates")).unwrap() {
        let p = e.unwrap().path();
        if p.join("Cargo.toml").exists() {
            v.push(p);
        }
    }
    v.sort();
    v
}

/// Every `.rs` file under `dir`.
fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries {
        let p = e.unwrap().path();
        if p.is_dir() {
            sources(&p, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push(p);
        }
    }
}

/// `text` without its `#[cfg(test)]` items (the unit tests' modules, matched by braces) and
/// without its comments, doc examples included: what the package's library or binaries build.
fn production_code(text: &str) -> String {
    let mut out = String::new();
    let mut rest = text;
    while let Some(i) = rest.find("#[cfg(test)]") {
        out.push_str(&rest[..i]);
        let after = &rest[i..];
        // the item ends at its `;` (a `mod tests;`) or at the brace that closes its body
        let end = match (after.find('{'), after.find(';')) {
            (Some(b), Some(s)) if s < b => s + 1,
            (Some(b), _) => {
                let mut depth = 0usize;
                let mut end = after.len();
                for (j, c) in after[b..].char_indices() {
                    match c {
                        '{' => depth += 1,
                        '}' => {
                            depth -= 1;
                            if depth == 0 {
                                end = b + j + 1;
                                break;
                            }
                        }
                        _ => {}
                    }
                }
                end
            }
            _ => after.len(),
        };
        rest = &after[end..];
    }
    out.push_str(rest);
    out.lines()
        .filter(|l| !l.trim_start().starts_with("//"))
        .collect::<Vec<_>>()
        .join("\n")
}

/// Whether `code` names the crate `ident` (`ident::…`, `use ident`, `extern crate ident`).
fn names(code: &str, ident: &str) -> bool {
    let word = |i: usize| {
        code[..i]
            .chars()
            .next_back()
            .is_none_or(|c| !(c.is_alphanumeric() || c == '_'))
    };
    code.match_indices(ident).any(|(i, _)| {
        let after = &code[i + ident.len()..];
        word(i)
            && (after.starts_with("::")
                || after.starts_with(';')
                || after.starts_with(" as ")
                || code[..i].ends_with("use ")
                || code[..i].ends_with("extern crate "))
    })
}

/// The files of the modules `file` declares as `#[cfg(test)] mod name;` (unit tests kept in
/// a file of their own: `a.rs` declares `a/name.rs`, `lib.rs` and `main.rs` `name.rs`).
fn test_module_files(file: &Path) -> Vec<PathBuf> {
    let text = std::fs::read_to_string(file).unwrap();
    let stem = file.file_stem().unwrap().to_string_lossy();
    let dir = match stem.as_ref() {
        "lib" | "main" | "mod" => file.parent().unwrap().to_path_buf(),
        s => file.parent().unwrap().join(s),
    };
    let lines: Vec<&str> = text.lines().map(str::trim).collect();
    lines
        .windows(2)
        .filter(|w| w[0] == "#[cfg(test)]" && w[1].starts_with("mod ") && w[1].ends_with(';'))
        .map(|w| dir.join(format!("{}.rs", &w[1][4..w[1].len() - 1])))
        .collect()
}

/// The files a package's normal dependencies serve, and those its dev-dependencies serve.
fn package_sources(dir: &Path) -> (Vec<PathBuf>, Vec<PathBuf>) {
    let (mut lib, mut dev) = (Vec::new(), Vec::new());
    let own = if dir == root() { "bins" } else { "src" };
    sources(&dir.join(own), &mut lib);
    let tests: Vec<PathBuf> = lib.iter().flat_map(|f| test_module_files(f)).collect();
    for d in ["tests", "benches", "examples"] {
        sources(&dir.join(d), &mut dev);
    }
    dev.extend(lib.iter().cloned());
    lib.retain(|f| !tests.contains(f));
    (lib, dev)
}

fn read(files: &[PathBuf], f: impl Fn(&str) -> String) -> String {
    files
        .iter()
        .map(|p| f(&std::fs::read_to_string(p).unwrap()))
        .collect::<Vec<_>>()
        .join("\n")
}

/// The unused or doubly declared dependencies of the package in `dir`, in plain words. The code
/// names a dependency by its key, `-` read as `_` (a `package = "…"` rename is named by its key:
/// `nalgebra-lm = { package = "nalgebra" }` is `nalgebra_lm`).
fn unused(dir: &Path) -> Vec<String> {
    let rel = match dir.strip_prefix(root()).unwrap().to_string_lossy() {
        s if s.is_empty() => ".".to_string(),
        s => s.into_owned(),
    };
    let t: toml::Value = std::fs::read_to_string(dir.join("Cargo.toml"))
        .unwrap()
        .parse()
        .unwrap();
    let (lib, dev) = package_sources(dir);
    let lib_code = read(&lib, production_code);
    let dev_code = read(&dev, |s| s.to_string());
    let keys = |table: &str| -> Vec<String> {
        t.get(table)
            .and_then(|d| d.as_table())
            .map(|d| d.keys().cloned().collect())
            .unwrap_or_default()
    };
    let normal = keys("dependencies");
    let mut found = Vec::new();
    let allowed = |k: &str| NOT_NAMED_BY_CODE.contains(&(rel.as_str(), k));
    for k in &normal {
        let ident = k.replace('-', "_");
        if !allowed(k) && !names(&lib_code, &ident) {
            let used_by_tests = names(&dev_code, &ident);
            found.push(match used_by_tests {
                true => format!("{rel}: `{k}` is used only by tests: make it a dev-dependency"),
                false => format!("{rel}: `{k}` is not used"),
            });
        }
    }
    for k in keys("dev-dependencies") {
        let ident = k.replace('-', "_");
        if normal.contains(&k) {
            let same = t["dependencies"][&k] == t["dev-dependencies"][&k];
            if same {
                found.push(format!(
                    "{rel}: `{k}` is both a dependency and a dev-dependency"
                ));
            }
        } else if !allowed(&k) && !names(&dev_code, &ident) {
            found.push(format!("{rel}: dev-dependency `{k}` is not used"));
        }
    }
    if t.get("build-dependencies").is_some() || t.get("target").is_some() {
        found.push(format!(
            "{rel}: build or target dependencies: teach tests/e2e/deps.rs to read them"
        ));
    }
    found
}

#[test]
fn every_declared_dependency_is_used_where_it_is_declared() {
    let found: Vec<String> = packages().iter().flat_map(|d| unused(d)).collect();
    assert!(
        found.is_empty(),
        "dependencies the code does not use (remove them, or move them; a dependency kept \
         for another reason goes in NOT_NAMED_BY_CODE with the reason):\n{}",
        found.join("\n")
    );
}

#[test]
fn every_shared_dependency_version_is_used_by_a_package() {
    let t: toml::Value = std::fs::read_to_string(root().join("Cargo.toml"))
        .unwrap()
        .parse()
        .unwrap();
    let shared = t["workspace"]["dependencies"].as_table().unwrap();
    let manifests: Vec<toml::Value> = packages()
        .iter()
        .map(|d| {
            let text = std::fs::read_to_string(d.join("Cargo.toml")).unwrap();
            text.parse().unwrap()
        })
        .collect();
    let inherits = |m: &toml::Value, k: &str| {
        ["dependencies", "dev-dependencies", "build-dependencies"]
            .iter()
            .filter_map(|table| m.get(table)?.get(k)?.get("workspace")?.as_bool())
            .any(|w| w)
    };
    let orphans: Vec<&String> = shared
        .keys()
        .filter(|k| !manifests.iter().any(|m| inherits(m, k)))
        .collect();
    assert!(
        orphans.is_empty(),
        "[workspace.dependencies] no package asks for: {orphans:?}"
    );
}

#[test]
fn the_check_sees_a_crate_named_only_in_a_comment_or_a_test_module_as_unused() {
    let text = "// uses serde::Serialize\nfn f() {}\n#[cfg(test)]\nmod tests {\n    use rand::Rng;\n    fn g() { if true { let _ = 1; } }\n}\nfn h() -> thiserror::Error {}\n";
    let code = production_code(text);
    assert!(!names(&code, "serde"), "a comment is not a use");
    assert!(!names(&code, "rand"), "a test module is not the library");
    assert!(
        names(&code, "thiserror"),
        "code after the test module is read"
    );
    assert!(names("use toml;", "toml") && names("extern crate libc;", "libc"));
    assert!(
        !names("my_toml::x()", "toml"),
        "a longer name is another crate"
    );
    // a unit-test module in a file of its own is a test, not the library
    let launcher = root().join("crates/launcher/src/lib.rs");
    assert_eq!(
        test_module_files(&launcher),
        [root().join("crates/launcher/src/tests.rs")]
    );
    let (lib, dev) = package_sources(&root().join("crates/launcher"));
    assert!(!lib.iter().any(|f| f.ends_with("src/tests.rs")));
    assert!(dev.iter().any(|f| f.ends_with("src/tests.rs")));
}
