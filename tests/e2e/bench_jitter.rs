//! `flexhil bench jitter` as a smoke test: it runs and writes its tables and pictures (its
//! numbers are the machine's, not asserted).

use crate::common::*;

#[test]
fn bench_jitter_runs_every_subject_and_writes_its_tables_and_pictures() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("jitter");
    let o = flexhil(&[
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
    ]);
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
    ] {
        assert!(text.contains(row), "no {row} in\n{text}");
    }
    let with_cyclictest = flexhil_jitter::cyclictest::find().is_some();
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
    assert_eq!(ms.len(), if with_cyclictest { 6 } else { 5 });
    for m in ms {
        assert!(m["ticks"].as_u64().unwrap() > 2000, "{m}");
    }
    // bad input: exit 2, named
    let o = flexhil(&["bench", "jitter", "--rate", "0"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--rate 0: allowed"));
}
