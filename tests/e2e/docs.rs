//! The docs' claims that name the code are the code's: the architecture's picture holds every
//! crate and binary in an order its dependencies respect, the README's line count of the
//! example driver is the file's, the command line's module doc lists every subcommand, and
//! every `flexhil …` command line of the README and docs/ names subcommands and flags the
//! binary has, as does each process binary's usage line.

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

/// The subcommands a `--help` lists (its `Commands:` block, without `help`).
fn subcommands(help: &str) -> Vec<String> {
    help.split("Commands:")
        .nth(1)
        .map(|block| {
            block
                .lines()
                .skip(1)
                .take_while(|l| l.starts_with("  "))
                .filter_map(|l| l.split_whitespace().next())
                .filter(|c| *c != "help")
                .map(str::to_string)
                .collect()
        })
        .unwrap_or_default()
}

fn help_of(args: &[&str]) -> String {
    let o = crate::common::flexhil(args);
    assert!(o.status.success(), "flexhil {args:?}");
    String::from_utf8(o.stdout).unwrap()
}

#[test]
fn the_command_lines_module_doc_lists_every_subcommand_with_flags_it_has() {
    let doc: String = read("bins/flexhil/main.rs")
        .lines()
        .take_while(|l| l.starts_with("//!"))
        .map(|l| l.trim_start_matches("//!").trim())
        .collect::<Vec<_>>()
        .join("\n");
    // one item per subcommand: "- `flexhil NAME ...`: what it does" (continued on the next lines)
    let items: Vec<String> = doc
        .split("\n- ")
        .skip(1)
        .map(|i| i.split("\n\n").next().unwrap().replace('\n', " "))
        .collect();
    let listed: Vec<String> = items
        .iter()
        .map(|i| {
            let usage = i.strip_prefix("`flexhil ").unwrap_or_else(|| panic!("{i}"));
            usage.split([' ', '`']).next().unwrap().to_string()
        })
        .collect();
    let commands = subcommands(&help_of(&["--help"]));
    assert_eq!(
        listed, commands,
        "bins/flexhil/main.rs lists these subcommands, `flexhil --help` those (in its order)"
    );
    for (name, item) in listed.iter().zip(&items) {
        let help = help_of(&[name, "--help"]);
        let usage = item.split("`:").next().unwrap();
        for flag in usage.split([' ', '[', ']']).filter(|w| w.starts_with("--")) {
            assert!(
                help.contains(&format!("{flag} ")) || help.contains(&format!("{flag}\n")),
                "bins/flexhil/main.rs: `flexhil {name}` has no {flag}"
            );
        }
        for sub in item
            .split("`")
            .filter_map(|w| w.strip_prefix(&format!("{name} ")))
        {
            assert!(
                subcommands(&help).iter().any(|s| s == sub),
                "bins/flexhil/main.rs: `flexhil {name} {sub}` is no subcommand"
            );
        }
    }
}

/// The `flexhil …` command lines of a Markdown text: its shell blocks' lines (a line that
/// starts with `[` continues the one above it; `#` starts a comment) and its inline code spans.
fn command_lines(md: &str) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for (i, part) in md.split("```").enumerate() {
        let shell = ["sh", "bash", "shell", "console"];
        if i % 2 == 1 && shell.contains(&part.lines().next().unwrap_or("").trim()) {
            let mut open = false;
            for line in part.lines().skip(1) {
                let code = line.split(" #").next().unwrap();
                if open && code.trim_start().starts_with('[') {
                    out.last_mut().unwrap().push_str(code);
                    continue;
                }
                open = false;
                if let Some(at) = code.find("flexhil ") {
                    let before = code[..at].trim_end();
                    if before.is_empty() || before.ends_with('&') || before.ends_with("release/") {
                        out.push(code[at..].to_string());
                        open = true;
                    }
                }
            }
        } else if i % 2 == 0 {
            for (j, span) in part.split('`').enumerate() {
                if j % 2 == 1 && span.starts_with("flexhil ") {
                    out.push(span.to_string());
                }
            }
        }
    }
    out
}

#[test]
fn every_command_line_of_the_readme_and_the_docs_names_subcommands_and_flags_that_exist() {
    let mut helps: BTreeMap<Vec<String>, String> = BTreeMap::new();
    let mut help = |path: &[String]| {
        helps
            .entry(path.to_vec())
            .or_insert_with(|| {
                let mut args: Vec<&str> = path.iter().map(String::as_str).collect();
                args.push("--help");
                help_of(&args)
            })
            .clone()
    };
    let mut files = vec!["README.md".to_string()];
    for f in std::fs::read_dir(root().join("docs")).unwrap() {
        let name = f.unwrap().file_name().to_string_lossy().into_owned();
        if name.ends_with(".md") {
            files.push(format!("docs/{name}"));
        }
    }
    let mut wrong = Vec::new();
    let mut seen = 0;
    for f in &files {
        for line in command_lines(&read(f)) {
            seen += 1;
            // a quoted driver command's flags are the driver's
            let own = line.split('"').step_by(2).collect::<Vec<_>>().join(" ");
            let mut path: Vec<String> = Vec::new();
            for w in own.split_whitespace().skip(1) {
                if subcommands(&help(&path)).iter().any(|s| s == w) {
                    path.push(w.to_string());
                } else {
                    break;
                }
            }
            let first = own.split_whitespace().nth(1).unwrap_or("");
            if path.is_empty() && first.chars().next().is_some_and(|c| c.is_ascii_lowercase()) {
                wrong.push(format!("{f}: `{line}`: no subcommand {first}"));
                continue;
            }
            let h = help(&path);
            for flag in own
                .split(|c: char| c.is_whitespace() || "[]|()=,".contains(c))
                .filter(|w| w.starts_with("--") && w.len() > 2)
            {
                let flag = flag.trim_end_matches(['.', ':', ';']);
                if !(h.contains(&format!("{flag} ")) || h.contains(&format!("{flag}\n"))) {
                    wrong.push(format!(
                        "{f}: `{line}`: flexhil {} has no {flag}",
                        path.join(" ")
                    ));
                }
            }
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
    assert!(
        seen > 100,
        "only {seen} command lines found: the reader lost them"
    );
}

#[test]
fn each_process_binarys_module_doc_gives_its_usage_with_flags_it_has() {
    for b in dirs("bins").into_iter().filter(|b| b != "flexhil") {
        let doc: String = read(&format!("bins/{b}/main.rs"))
            .lines()
            .take_while(|l| l.starts_with("//!"))
            .map(|l| l.trim_start_matches("//!").trim())
            .collect::<Vec<_>>()
            .join(" ");
        let usage = doc.split('`').nth(1).unwrap_or("");
        assert!(
            usage.starts_with(&format!("{b} --domain D")),
            "bins/{b}/main.rs: the module doc opens with its usage: {usage}"
        );
        let o = std::process::Command::new(crate::common::bin(&b))
            .arg("--help")
            .output()
            .unwrap();
        let help = String::from_utf8(o.stdout).unwrap();
        for flag in usage
            .split(|c: char| c.is_whitespace() || "[]|()".contains(c))
            .filter(|w| w.starts_with("--"))
        {
            assert!(help.contains(&format!("{flag} ")), "{b} has no {flag}");
        }
        // a process says whom it hears (one of the two, or it refuses to start)
        assert!(
            usage.contains("--launcher-pid P | --standalone"),
            "{b}: {usage}"
        );
    }
}

#[test]
fn every_library_denies_missing_docs_and_the_public_apis_run_their_examples() {
    for c in dirs("crates") {
        let lib = read(&format!("crates/{c}/src/lib.rs"));
        assert!(
            lib.contains("#![deny(missing_docs)]"),
            "crates/{c}/src/lib.rs: #![deny(missing_docs)]"
        );
    }
    // the driver SDK, the contract and the law: their examples are doctests that run
    for c in ["driver", "wire", "control"] {
        let t: toml::Value = read(&format!("crates/{c}/Cargo.toml")).parse().unwrap();
        let off = t.get("lib").and_then(|l| l.get("doctest")) == Some(&toml::Value::Boolean(false));
        assert!(!off, "crates/{c}/Cargo.toml turns its doctests off");
        let examples = std::fs::read_dir(root().join(format!("crates/{c}/src")))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "rs"))
            .map(|p| std::fs::read_to_string(p).unwrap())
            .map(|s| {
                s.lines()
                    .filter(|l| l.trim() == "/// ```" || l.trim() == "//! ```")
                    .count()
                    / 2
            })
            .sum::<usize>();
        assert!(examples >= 5, "crates/{c}: {examples} examples");
    }
}
