//! The docs' claims that name the code are the code's: the architecture's picture holds every
//! crate and binary in an order its dependencies respect, and the README's line count of the
//! example driver is the file's.

use crate::common::root;
use std::collections::BTreeMap;

fn read(rel: &str) -> String {
    std::fs::read_to_string(root().join(rel)).unwrap_or_else(|e| panic!("{rel}: {e}"))
}

/// The names of the directories under `rel`.
fn dirs(rel: &str) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(root().join(rel))
        .unwrap()
        .map(|e| e.unwrap())
        .filter(|e| e.path().is_dir())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// Each crate's workspace dependencies (`[dependencies]`, by directory name).
fn workspace_deps() -> BTreeMap<String, Vec<String>> {
    let by_package: BTreeMap<String, String> = dirs("crates")
        .into_iter()
        .map(|d| {
            let t: toml::Value = read(&format!("crates/{d}/Cargo.toml")).parse().unwrap();
            (t["package"]["name"].as_str().unwrap().to_string(), d)
        })
        .collect();
    by_package
        .values()
        .map(|d| {
            let t: toml::Value = read(&format!("crates/{d}/Cargo.toml")).parse().unwrap();
            let deps = t
                .get("dependencies")
                .and_then(|v| v.as_table())
                .map(|t| {
                    t.keys()
                        .filter_map(|k| by_package.get(k).cloned())
                        .collect()
                })
                .unwrap_or_default();
            (d.clone(), deps)
        })
        .collect()
}

#[test]
fn the_architectures_picture_holds_every_crate_and_binary_and_its_arrows_point_down() {
    let doc = read("docs/architecture.md");
    let house = doc
        .split("## The house")
        .nth(1)
        .and_then(|s| s.split("```").nth(1))
        .expect("docs/architecture.md has the house's picture");
    // each crate's first place in the picture, as a rank from the top
    let rank = |name: &str| -> Option<usize> {
        house
            .lines()
            .position(|l| l.split_whitespace().any(|w| w == format!("crates/{name}")))
    };
    let bins_line = house.lines().find(|l| !l.trim().is_empty()).unwrap();
    for b in dirs("bins") {
        assert!(
            bins_line.contains(&format!(" {b},")) || bins_line.contains(&format!(" {b}:")),
            "bins/{b} missing from the picture's first line: {bins_line}"
        );
    }
    let deps = workspace_deps();
    for (c, ds) in &deps {
        let rc = rank(c).unwrap_or_else(|| panic!("crates/{c} is not in the picture"));
        for d in ds {
            let rd = rank(d).unwrap_or_else(|| panic!("crates/{d} is not in the picture"));
            assert!(rd > rc, "crates/{c} depends on crates/{d}, drawn above it");
        }
    }
}

#[test]
fn the_readmes_size_of_the_example_driver_is_the_files() {
    let readme = read("README.md");
    let claim = readme
        .split("`crates/driver/examples/mock_drive.rs`, ")
        .nth(1)
        .and_then(|s| s.split(" lines of code").next())
        .expect("the README gives the example's size");
    let n: usize = claim.parse().unwrap_or_else(|_| panic!("{claim}"));
    let code = read("crates/driver/examples/mock_drive.rs")
        .lines()
        .filter(|l| {
            let t = l.trim();
            !t.is_empty() && !t.starts_with("//")
        })
        .count();
    assert_eq!(
        n, code,
        "README says {n} lines of code, the file has {code}"
    );
    let head = read("crates/driver/examples/mock_drive.rs");
    assert!(head.starts_with(&format!("//! A motor driver in {code} lines of code")));
}
