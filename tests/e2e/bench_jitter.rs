//! `flexhil bench jitter` as a smoke test: it runs and writes its tables, pictures and its
//! receipt, which a later run's summary reads (its numbers are the machine's, not asserted).

use crate::common::*;

#[test]
fn bench_jitter_runs_every_subject_and_writes_its_tables_and_pictures() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("jitter");
    let state = dir.path().join("state");
    let o = std::process::Command::new(bin("flexhil"))
        .args([
            "bench",
            "jitter",
            "--seconds",
            "3",
            "--rounds",
            "1",
            "--out",
            out.to_str().unwrap(),
            "--with",
            "shadow",
            "--with",
            "viewer",
            "--layout",
            "one-each/spin",
        ])
        .env("FLEXHIL_STATE_DIR", &state)
        .current_dir(root())
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    for row in [
        "| 1 | bare loop |",
        "| 1 | rig |",
        "| 1 | rig, no recorder |",
        "| 1 | rig + shadow |",
        "| 1 | rig + viewer |",
        "rig + shadow / rig: s→c p99",
        "rig + viewer / rig: s→c p99",
        "the viewer received",
        "rig / bare: s→c p99",
        "| 1 | two-thread probe |",
        "rig misses / two-thread probe's late ticks (the union)",
        "Every miss of each recorded run by the stage that used the budget",
        "| 1 | rig one each/spin |",
        "| rig one each/spin | ",
        "a thread per process (cyclictest's and the probe's): driver: SCHED_FIFO 80",
    ] {
        assert!(text.contains(row), "no {row} in\n{text}");
    }
    let with_cyclictest = flexhil_report::jitter::cyclictest::find().is_some();
    assert_eq!(
        text.contains("| 1 | cyclictest |"),
        with_cyclictest,
        "{text}"
    );
    if !with_cyclictest {
        assert!(String::from_utf8_lossy(&o.stderr).contains("apt-get install rt-tests"));
    }
    for f in [
        "jitter.md",
        "jitter.json",
        "jitter-1000hz.png",
        "jitter-1000hz.svg",
    ] {
        assert!(out.join(f).is_file(), "{f}");
    }
    // the settings in words, not the options' Debug struct
    let md = std::fs::read_to_string(out.join("jitter.md")).unwrap();
    assert!(md.contains("driver real time"), "{md}");
    assert!(!md.contains("RtOptions") && !md.contains("Some("), "{md}");
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("jitter.json")).unwrap()).unwrap();
    let ms = j["rates"][0]["measurements"].as_array().unwrap();
    assert_eq!(ms.len(), if with_cyclictest { 9 } else { 7 });
    for m in ms {
        assert!(m["ticks"].as_u64().unwrap() > 2000, "{m}");
    }
    receipt_is_kept_and_read_by_a_run(&state, with_cyclictest);
    // bad input: exit 2, named
    let o = flexhil(&["bench", "jitter", "--rate", "0"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--rate 0: allowed"));
    let o = flexhil(&["bench", "jitter", "--layout", "two-cores"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("--layout two-cores: allowed: all, free/event")
    );
}

/// The benchmark's receipt is in the state folder with the machine and the limit, and a
/// run's summary and recording say it.
fn receipt_is_kept_and_read_by_a_run(state: &std::path::Path, with_cyclictest: bool) {
    let r: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(state.join("machine-limit.json")).expect("a receipt"),
    )
    .unwrap();
    let rate = &r["rates"][0];
    assert_eq!(rate["rate_hz"], 1000.0, "{r}");
    assert!(rate["union_late"].is_number(), "{r}");
    assert_eq!(
        rate["per_thread_sum_late"].is_number(),
        with_cyclictest,
        "{r}"
    );
    let kernel = std::fs::read_to_string("/proc/sys/kernel/osrelease").unwrap();
    assert!(r["machine"].to_string().contains(kernel.trim()), "{r}");
    let run = tempfile::tempdir().unwrap();
    let o = std::process::Command::new(bin("flexhil"))
        .args([
            "run",
            "--duration",
            "1",
            "--domain",
            &domain("rcpt"),
            "--out",
        ])
        .arg(run.path().join("r"))
        .env("FLEXHIL_STATE_DIR", state)
        .current_dir(root())
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("machine limit (`flexhil bench jitter`, ") && text.contains("at 1000 Hz "),
        "{text}"
    );
    let meta = flexhil_runfolder::recording::metadata(&run.path().join("r/run.mcap")).unwrap();
    assert!(
        meta["machine_limit"]["receipt"].contains("union_late"),
        "{meta:?}"
    );
}
