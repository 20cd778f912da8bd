//! `flexhil sweep` and `flexhil collect`: a point alone equals the same point in the sweep,
//! bit for bit; points run in parts and collected give the sweep's own summary.

use crate::common::*;
use std::path::Path;

const SPEC: &str = r#"
base = "default.toml"
duration_s = 1.5

[[axis]]
key = "controller.rnn.learning_rate_fraction"
values = [0.05, 0.2]

[[axis]]
key = "controller.kind"
values = ["rnn", "pid"]

[[axis]]
key = "file"
values = ["default.toml", "cases/paper_tip_mass.toml"]
"#;

fn spec(dir: &Path) -> std::path::PathBuf {
    // the spec beside copies of the scenarios it names
    let cfg = dir.join("cfg");
    std::fs::create_dir_all(cfg.join("cases")).unwrap();
    for f in ["default.toml", "cases/paper_tip_mass.toml"] {
        std::fs::copy(root().join("config").join(f), cfg.join(f)).unwrap();
    }
    let p = cfg.join("grid.toml");
    std::fs::write(&p, SPEC).unwrap();
    p
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn a_point_alone_equals_the_same_point_in_the_sweep_and_collect_merges_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let spec = spec(dir.path());
    let o = flexhil(&["sweep", s(&spec), "--count"]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.starts_with("8 points"), "{text}");
    // point 5: fraction 0.2 (first axis slowest), rnn, the tip-mass case
    assert!(text.contains("   5  controller.rnn.learning_rate_fraction = 0.2, controller.kind = rnn, file = cases/paper_tip_mass.toml"), "{text}");

    let all = dir.path().join("all");
    let o = flexhil(&["sweep", s(&spec), "--out", s(&all), "--jobs", "2"]);
    assert!(
        o.status.success(),
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    let summary = std::fs::read_to_string(all.join("summary.csv")).unwrap();
    assert_eq!(summary.lines().count(), 9, "{summary}");
    assert!(summary.starts_with(
        "index,controller.rnn.learning_rate_fraction,controller.kind,file,max_abs_e1_rad"
    ));
    // the table for reading: words and units, fixed-point numbers
    let md = std::fs::read_to_string(all.join("summary.md")).unwrap();
    assert!(
        md.contains("| max abs e1 (µrad) |") && md.contains("| min f_n, whole run (N) |"),
        "{md}"
    );
    let rows: Vec<&str> = md.lines().filter(|l| l.starts_with("| 0 |")).collect();
    assert_eq!(rows.len(), 1, "{md}");
    assert!(
        !rows[0].contains("e-") && !rows[0].contains("e0") && !rows[0].contains("inf"),
        "{}",
        rows[0]
    );
    // run again into the same folder: refused before anything runs, the next step said
    let before = std::fs::read(all.join("point-0003/figures.json")).unwrap();
    let o = flexhil(&["sweep", s(&spec), "--out", s(&all), "--jobs", "2"]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(
        e.contains("holds an earlier sweep") && e.contains("give another --out"),
        "{e}"
    );
    assert_eq!(
        std::fs::read(all.join("point-0003/figures.json")).unwrap(),
        before
    );

    // each point alone, in two parts (as two array tasks on two machines would)
    let (a, b) = (dir.path().join("part-a"), dir.path().join("part-b"));
    for i in 0..8 {
        let part = if i % 2 == 0 { &a } else { &b };
        let o = flexhil(&[
            "sweep",
            s(&spec),
            "--index",
            &i.to_string(),
            "--out",
            s(part),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    for i in 0..8 {
        let name = format!("point-{i:04}");
        let part = if i % 2 == 0 { &a } else { &b };
        for f in ["figures.json", "config.toml"] {
            assert_eq!(
                std::fs::read(all.join(&name).join(f)).unwrap(),
                std::fs::read(part.join(&name).join(f)).unwrap(),
                "{name}/{f}: alone differs from in the sweep"
            );
        }
    }
    // the RNN's learning rate changes its run, not PID's
    let fig =
        |i: usize| std::fs::read_to_string(all.join(format!("point-{i:04}/figures.json"))).unwrap();
    assert_ne!(fig(0), fig(4), "learning-rate fraction 0.05 vs 0.2, rnn");
    assert_eq!(fig(2), fig(6), "learning-rate fraction 0.05 vs 0.2, pid");

    let merged = dir.path().join("merged");
    let o = flexhil(&["collect", "--out", s(&merged), s(&a), s(&b)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        std::fs::read_to_string(merged.join("summary.csv")).unwrap(),
        summary
    );

    // a part alone: the missing points named, exit 1
    let half = dir.path().join("half");
    let o = flexhil(&["collect", "--out", s(&half), s(&a)]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("points missing: [1, 3, 5, 7]"));
    let md = std::fs::read_to_string(half.join("summary.md")).unwrap();
    assert!(
        md.contains("4 of 8 points; missing: points 1, 3, 5, 7."),
        "{md}"
    );

    // bad input
    let o = flexhil(&["sweep", s(&spec), "--index", "8", "--out", s(&half)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--index 8: allowed: 0 to 7"));
    let bad = dir.path().join("cfg/bad.toml");
    std::fs::write(&bad, SPEC.replace("\"pid\"]", "\"fast\"]")).unwrap();
    let o = flexhil(&["sweep", s(&bad), "--out", s(&dir.path().join("bad"))]);
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("controller.kind = fast"), "{e}");
}

#[test]
fn bench_sweep_prints_its_scaling_table_and_refuses_bad_options() {
    let o = flexhil(&[
        "bench",
        "sweep",
        "--jobs",
        "2",
        "--points",
        "2",
        "--duration",
        "0.2",
        "--rounds",
        "1",
    ]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        text.contains("| round | 1 job (points/s) | 2 jobs (points/s) | ratio |"),
        "{text}"
    );
    let row = text
        .lines()
        .find(|l| l.starts_with("| 1 | "))
        .expect("a round");
    let cells: Vec<f64> = row
        .split('|')
        .filter_map(|c| c.trim().parse().ok())
        .collect();
    assert!(
        cells.len() == 4 && cells[1] > 0.0 && cells[2] > 0.0,
        "{row}"
    );
    assert!(text.contains("(target ≥ 1.8 = 0.9 × 2 jobs: "), "{text}");
    let o = flexhil(&["bench", "sweep", "--points", "0"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--points 0: allowed: 1 to 10000"));
}
