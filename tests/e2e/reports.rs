//! Run folders turned into reports, CSV and replays: `flexhil sim --out`, `report`, `export`,
//! `replay` on an offline run and on a real short HIL run; the recording checked by the
//! official Python reader against its own schemas.

use crate::common::*;
use std::path::Path;

/// Width and height of a PNG, from its IHDR chunk (the first after the signature).
fn png_size(path: &Path) -> (u32, u32) {
    let b = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert_eq!(
        &b[..8],
        b"\x89PNG\r\n\x1a\n",
        "{} is no PNG",
        path.display()
    );
    assert_eq!(&b[12..16], b"IHDR");
    let be = |i: usize| u32::from_be_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
    assert!(
        b.len() > 10_000,
        "{}: {} bytes, an empty picture",
        path.display(),
        b.len()
    );
    (be(16), be(20))
}

/// Width and height an SVG declares; it must draw lines and text.
fn svg_size(path: &Path) -> (u32, u32) {
    let t = std::fs::read_to_string(path).unwrap();
    assert!(
        t.trim_start().starts_with("<svg"),
        "{} is no SVG",
        path.display()
    );
    assert!(t.trim_end().ends_with("</svg>"));
    assert!(
        t.contains("<polyline") && t.contains("<text"),
        "{}: no lines or text",
        path.display()
    );
    let attr = |name: &str| -> u32 {
        let at = t.find(&format!("{name}=\"")).unwrap() + name.len() + 2;
        t[at..at + t[at..].find('"').unwrap()].parse().unwrap()
    };
    (attr("width"), attr("height"))
}

fn figures_ok(dir: &Path, stems: &[(&str, (u32, u32))]) {
    for (stem, size) in stems {
        assert_eq!(
            png_size(&dir.join(format!("{stem}.png"))),
            *size,
            "{stem}.png"
        );
        assert_eq!(
            svg_size(&dir.join(format!("{stem}.svg"))),
            *size,
            "{stem}.svg"
        );
    }
}

#[test]
fn an_offline_run_folder_is_reported_exported_and_replayed() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("sim");
    let o = flexhil(&["sim", "--duration", "2", "--out", run.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = flexhil(&["report", run.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    figures_ok(&run, &[("panels", flexhil_report::size::PANELS)]);
    assert!(
        !run.join("timing-histograms.png").exists(),
        "no timing pictures offline"
    );
    let md = std::fs::read_to_string(run.join("report.md")).unwrap();
    assert!(
        md.contains("offline (`flexhil sim --out`)")
            && md.contains("![the paper's four panels](panels.png)"),
        "{md}"
    );
    let csv = dir.path().join("csv");
    let o = flexhil(&[
        "export",
        run.to_str().unwrap(),
        "--csv",
        csv.to_str().unwrap(),
    ]);
    assert!(o.status.success());
    let sim_csv = dir.path().join("sim.csv");
    assert!(
        flexhil(&["sim", "--duration", "2", "--csv", sim_csv.to_str().unwrap()])
            .status
            .success()
    );
    let first = |p: &Path| {
        std::fs::read_to_string(p)
            .unwrap()
            .lines()
            .next()
            .unwrap()
            .to_string()
    };
    assert_eq!(
        first(&csv.join("ticks.csv")),
        first(&sim_csv),
        "export columns = sim --csv columns"
    );
    let o = flexhil(&["replay", run.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success() && text.contains("all 2000 commands reproduced bit for bit"),
        "{text}"
    );
    // a folder without a run: exit 2, named
    let o = flexhil(&["report", dir.path().to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("not a run folder"));
}

#[test]
fn a_hil_run_is_reported_checked_by_python_and_replayed_bit_for_bit_and_a_tampered_command_is_found(
) {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("hil");
    let d = domain("report");
    let o = flexhil_run(&[
        "--duration",
        "2",
        "--domain",
        &d,
        "--out",
        run.to_str().unwrap(),
    ]);
    assert_completed(&o);

    let o = flexhil(&["report", run.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    figures_ok(
        &run,
        &[
            ("panels", flexhil_report::size::PANELS),
            ("timing-histograms", flexhil_report::size::HISTOGRAMS),
            ("timing-along-run", flexhil_report::size::ALONG),
        ],
    );
    let md = std::fs::read_to_string(run.join("report.md")).unwrap();
    for needle in [
        "HIL (`flexhil run`)",
        "| offline simulator |",
        "sensor_to_command",
        "wake_lateness",
        "timing-histograms.png",
    ] {
        assert!(md.contains(needle), "report.md lacks {needle}:\n{md}");
    }

    // the recording, read by the official Python reader, valid against its own schemas
    if let Some(py) = python() {
        let o = std::process::Command::new(py)
            .arg(root().join("tests/python/check_recording.py"))
            .arg(run.join("run.mcap"))
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(v["invalid"], 0, "{}", v["reasons"]);
        let rust = flexhil_recording::count_messages(&run.join("run.mcap")).unwrap();
        for (topic, n) in &rust {
            assert_eq!(v["counts"][topic].as_u64(), Some(*n), "{topic}");
        }
        assert_eq!(
            v["schemas"]["flexhil/sensor"]["name"],
            "flexhil.SensorSample.v3"
        );
        assert_eq!(v["metadata"]["flexhil"]["mode"], "hil");
        assert_eq!(v["metadata"]["flexhil"]["domain"], d.as_str());
        assert_eq!(v["attachments"][0], "config.toml");
        // the wall clock: after 2020
        assert!(v["first_log_time_ns"].as_u64().unwrap() > 1_577_836_800_000_000_000);
    }
    // the schemas say what codes and bits mean
    let schemas = flexhil_recording::schemas(&run.join("run.mcap")).unwrap();
    let sensor = &schemas["flexhil/sensor"].1["properties"];
    let status = sensor["status"]["description"].as_str().unwrap();
    for (_, name, _) in flexhil_wire::status::NAMES {
        assert!(status.contains(name), "{status}");
    }
    assert!(sensor["drive_state"]["description"]
        .as_str()
        .unwrap()
        .contains("2 = Active"));
    let kinds = schemas["flexhil/events"].1["properties"]["kind"]["description"]
        .as_str()
        .unwrap()
        .to_string();
    assert!(
        kinds.contains("4 = SafeAction") && kinds.contains("12 = CommandRefused"),
        "{kinds}"
    );

    let o = flexhil(&["replay", run.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        text.contains("reproduced bit for bit") && text.contains("weights.initial.json"),
        "{text}"
    );

    // one command altered by one unit in the last place: found, named
    let bad = dir.path().join("tampered");
    std::fs::create_dir(&bad).unwrap();
    for f in ["config.toml", "weights.initial.json"] {
        std::fs::copy(run.join(f), bad.join(f)).unwrap();
    }
    let mut was = 0.0;
    flexhil_recording::rewrite(
        &run.join("run.mcap"),
        &bad.join("run.mcap"),
        |topic, i, v| {
            if topic == "flexhil/command" && i == 700 {
                was = v["tau_n_m"][1].as_f64().unwrap();
                v["tau_n_m"][1] = serde_json::json!(f64::from_bits(was.to_bits() + 1));
            }
        },
    )
    .unwrap();
    let o = flexhil(&["replay", bad.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(1), "{text}");
    assert!(
        text.contains("diverges at command 700") && text.contains("tau_n_m[1]"),
        "{text}"
    );
    assert!(text.contains(&format!("replayed {was:e}")), "{text}");
    assert!(text.contains("700 commands before it matched"), "{text}");
}
