//! `flexhil reproduce`: the paper's study regenerated; the committed table under
//! `docs/reproduction/` is what the command gives now.

use crate::common::*;

fn table(md: &str) -> &str {
    let a = md.find("<!-- table -->").expect("the table's start marker");
    let b = md.find("<!-- /table -->").expect("the table's end marker");
    &md[a..b]
}

#[test]
fn the_committed_reproduction_is_what_the_command_gives_now() {
    // from a folder with no config/ in it: the scenarios are built in
    let dir = tempfile::tempdir().unwrap();
    let o = std::process::Command::new(bin("flexhil"))
        .args(["reproduce", "--out", "here"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let dir = dir.path().join("here");
    let now = std::fs::read_to_string(dir.join("reproduction.md")).unwrap();
    let committed =
        std::fs::read_to_string(root().join("docs/reproduction/reproduction.md")).unwrap();
    assert_eq!(
        table(&now),
        table(&committed),
        "docs/reproduction/ is stale: run `flexhil reproduce --out docs/reproduction` and commit it"
    );
    assert_eq!(now, committed, "reproduction.md differs outside the table");
    // the panels of every case and force model, and every row of the paper's text
    for case in [
        "baseline",
        "tip_mass",
        "inertia",
        "fast",
        "initial_error",
        "at_rest",
    ] {
        for model in ["paper", "physical"] {
            let png = std::fs::read(dir.join(format!("{case}_{model}.png"))).unwrap();
            assert!(
                png.starts_with(b"\x89PNG") && png.len() > 10_000,
                "{case}_{model}.png"
            );
        }
    }
    // the verdict comes first; each reason is stated once, and every key a row cites is listed
    let verdict = now.find("## Verdict").expect("a verdict");
    assert!(
        verdict < now.find("## The cases").unwrap(),
        "the verdict up front"
    );
    let t = table(&now);
    for k in 'A'..='Z' {
        let listed = t.matches(&format!("- **[{k}]**")).count();
        let cited = t.matches(&format!("| [{k}] |")).count();
        assert!(listed <= 1, "reason {k} listed {listed} times");
        assert_eq!(
            listed == 1,
            cited > 0,
            "reason {k}: listed {listed}, cited {cited}"
        );
    }
    // units in our columns: a row of radians says rad in both of ours
    let e1 = t
        .lines()
        .find(|l| l.contains("RNN: joint-1 error within ± |"))
        .unwrap();
    assert_eq!(e1.matches(" rad |").count(), 3, "{e1}");
    let rows = table(&now)
        .lines()
        .filter(|l| l.starts_with("| Fig"))
        .count();
    assert!(rows >= 25, "{rows} rows");
    for stated in [
        "0.020 rad",
        "1.00e-4 rad",
        "6.00e-4 rad",
        "0.400 N",
        "\"one third\"",
        "0.500 %",
        "0.450 %",
        "0.850 %",
        "\"tripled\"",
    ] {
        assert!(now.contains(stated), "the table lacks the paper's {stated}");
    }
}
