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
    // the report is as private as the run folder (0700): other users read neither
    use std::os::unix::fs::PermissionsExt;
    let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
    assert_eq!(mode(&run), 0o700);
    for f in ["report.md", "panels.png", "panels.svg"] {
        assert_eq!(mode(&run.join(f)), 0o600, "{f}");
    }
    assert!(
        !run.join("timing-histograms.png").exists(),
        "no timing pictures offline"
    );
    let md = std::fs::read_to_string(run.join("report.md")).unwrap();
    assert!(
        md.contains("offline (`flexhil sim --out`)")
            && md.contains("![the control panels](panels.png)"),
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
    assert_eq!(mode(&csv.join("ticks.csv")), 0o600);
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
    // a folder of processes started by hand has no config.toml: the scenario attached to
    // the recording is read instead
    let bare = dir.path().join("bare");
    std::fs::create_dir(&bare).unwrap();
    std::fs::copy(run.join("run.mcap"), bare.join("run.mcap")).unwrap();
    let o = flexhil(&["report", bare.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(bare.join("report.md").is_file());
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
    let o = run_in(&["--duration", "2"], &d, &run);
    assert_completed(&o);

    let o = flexhil(&["report", run.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    figures_ok(
        &run,
        &[
            ("panels", flexhil_report::size::PANELS),
            ("networks", flexhil_report::size::NETWORKS),
            ("spectrum", flexhil_report::size::SPECTRUM),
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
        "networks.png",
        "spectrum.png",
        "mode 1 at 2.54 Hz",
    ] {
        assert!(md.contains(needle), "report.md lacks {needle}:\n{md}");
    }
    report_is_private_and_its_trace_is_the_histograms(&run);

    // the recording, read by the official Python reader and decoded by its ROS 2 decoder
    if let Some(py) = python() {
        python_decodes_what_was_recorded(&py, &run, &d);
    }
    // the schemas say what codes and bits mean
    let schemas = flexhil_runfolder::recording::schemas(&run.join("run.mcap")).unwrap();
    let line = |topic: &str, field: &str| {
        let text = schemas[topic].1.as_str().unwrap_or_default().to_string();
        let found = text
            .lines()
            .find(|l| l.split('#').next().unwrap_or("").split_whitespace().nth(1) == Some(field));
        found
            .unwrap_or_else(|| panic!("{topic} has no field {field}:\n{text}"))
            .to_string()
    };
    let status = line("flexhil/sensor", "status");
    for (_, name, _) in flexhil_wire::status::NAMES {
        assert!(status.contains(name), "{status}");
    }
    assert!(line("flexhil/sensor", "drive_state").contains("2 = Active"));
    let kinds = line("flexhil/events", "kind");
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
    flexhil_runfolder::recording::rewrite(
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

/// The run's recording decoded by the third-party Python decoder (mcap-ros2-support, from
/// each channel's own `ros2msg` schema): every message decodes, and its field values are
/// those the Rust reader gets (every float bit for bit: both sides print the shortest text
/// that reads back the same double) and those the run's processes stamped (each command's
/// recorded latency is its send stamp minus its sensor sample's, from the decoded values).
fn python_decodes_what_was_recorded(py: &str, run: &std::path::Path, d: &str) {
    let mcap = run.join("run.mcap");
    let topics = ["flexhil/sensor", "flexhil/command", "flexhil/events"];
    let mut cmd = std::process::Command::new(py);
    cmd.arg(root().join("tests/python/check_recording.py"))
        .arg(&mcap);
    for t in topics {
        cmd.args(["--dump", t]);
    }
    let o = cmd.output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["invalid"], 0, "{}", v["reasons"]);
    let rust = flexhil_runfolder::recording::count_messages(&mcap).unwrap();
    for (topic, n) in &rust {
        assert_eq!(v["counts"][topic].as_u64(), Some(*n), "{topic}");
    }
    for topic in ["flexhil/sensor", "flexhil/command", "flexhil/truth"] {
        assert_eq!(v["schemas"][topic]["message_encoding"], "cdr", "{topic}");
        assert_eq!(v["schemas"][topic]["encoding"], "ros2msg", "{topic}");
    }
    assert_eq!(
        v["schemas"]["flexhil/sensor"]["name"],
        format!("flexhil_v{}/msg/SensorSample", flexhil_wire::WIRE_VERSION)
    );
    for topic in topics {
        // the optional latency is a ROS 2 bounded sequence of at most one, [] or [x], on
        // both sides
        let theirs = v["messages"][topic].as_array().unwrap();
        let ours = flexhil_runfolder::recording::messages(&mcap, topic).unwrap();
        assert!(!ours.is_empty(), "{topic}");
        assert_eq!(theirs.len(), ours.len(), "{topic}");
        for (i, (a, b)) in theirs.iter().zip(&ours).enumerate() {
            assert_eq!(a, b, "{topic} message {i}");
        }
    }
    let sensor = v["messages"]["flexhil/sensor"].as_array().unwrap();
    let stamp: std::collections::HashMap<u64, u64> = sensor
        .iter()
        .map(|s| (s["seq"].as_u64().unwrap(), s["t_mono_ns"].as_u64().unwrap()))
        .collect();
    let mut timed = 0;
    for c in v["messages"]["flexhil/command"].as_array().unwrap() {
        assert_eq!(c["version"], flexhil_wire::WIRE_VERSION);
        let (Some([lat]), Some(t)) = (
            c["sensor_to_command_ns"].as_array().map(Vec::as_slice),
            stamp.get(&c["answers_seq"].as_u64().unwrap()),
        ) else {
            continue;
        };
        assert_eq!(lat.as_u64().unwrap(), c["t_send_ns"].as_u64().unwrap() - t);
        timed += 1;
    }
    assert!(timed > 1000, "{timed} commands timed");
    for e in v["messages"]["flexhil/events"].as_array().unwrap() {
        let kind = e["kind"].as_u64().unwrap() as u32;
        let name = flexhil_wire::EventKind::NAMES.iter().find(|r| r.0 == kind);
        assert_eq!(e["kind_name"], name.map_or("Unknown", |r| r.1), "{e}");
    }
    assert_eq!(v["metadata"]["flexhil"]["mode"], "hil");
    assert_eq!(v["metadata"]["flexhil"]["domain"], d);
    assert_eq!(v["attachments"][0], "config.toml");
    // the wall clock: after 2020
    assert!(v["first_log_time_ns"].as_u64().unwrap() > 1_577_836_800_000_000_000);
}

/// Every file of the report 0600 in the 0700 run folder, like the run's own; the timing trace's
/// worst wake the driver's histogram's worst (the same quantity), and the shadow's zero
/// residuals said, not drawn on an arbitrary axis.
fn report_is_private_and_its_trace_is_the_histograms(run: &Path) {
    use std::os::unix::fs::PermissionsExt as _;
    let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
    assert_eq!(mode(run), 0o700);
    for e in std::fs::read_dir(run).unwrap() {
        let p = e.unwrap().path();
        assert_eq!(mode(&p), 0o600, "{}", p.display());
    }
    let r = flexhil_runfolder::Run::open(run).unwrap();
    let along = flexhil_report::series::along(&r);
    let wake = r
        .driver_timing
        .as_ref()
        .unwrap()
        .series("wake_lateness_ns")
        .unwrap();
    let hist_us = wake.max_ns as f64 * 1e-3;
    // never above the histogram's worst (the same quantity, of the recorded cycles)
    let worst_us = along.sample_lateness_us.iter().copied().fold(0.0, f64::max);
    assert!(
        worst_us <= hist_us * 1.01 + 20.0,
        "the trace's worst wake {worst_us:.1} µs, the histogram's {hist_us:.1} µs"
    );
    // and the histogram's worst cycle (its index is the sample's seq) at its height
    let found = r.sensor.iter().position(|s| s.seq == wake.worst_index);
    if let Some(i) = found.filter(|&i| i > 0 && r.sensor[i - 1].seq + 1 == wake.worst_index) {
        let at = along.sample_lateness_us[i];
        assert!(
            (at - hist_us).abs() <= 0.01 * hist_us + 20.0,
            "the histogram's worst wake {hist_us:.1} µs (sample {}) drawn at {at:.1} µs",
            wake.worst_index
        );
    }
}

/// The words of a Rust `Debug` print, an issue number or a negative zero: never in what a user
/// reads.
fn plain_words(what: &str, text: &str) {
    for bad in [
        "Rnn",
        "Pid ",
        "Rigid",
        "Paper force",
        "RtOptions",
        "Some(",
        "None",
        "-0 ",
        "(-0",
        "issue",
    ] {
        assert!(!text.contains(bad), "{what} says {bad:?}:\n{text}");
    }
}

/// The series a layout file names: Foxglove's `topic.field[i]`, PlotJuggler's `topic/field[i]`.
fn layout_paths() -> Vec<(String, String)> {
    let fox: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(root().join("docs/layouts/flexhil.foxglove.json")).unwrap(),
    )
    .unwrap();
    let mut out = Vec::new();
    for (_, panel) in fox["configById"].as_object().unwrap() {
        for p in panel["paths"].as_array().into_iter().flatten() {
            let v = p["value"].as_str().unwrap();
            let (topic, field) = v.split_once('.').unwrap();
            out.push((topic.to_string(), field.to_string()));
        }
        if let Some(t) = panel["topicPath"].as_str() {
            out.push((t.to_string(), String::new()));
        }
    }
    let pj = std::fs::read_to_string(root().join("docs/layouts/flexhil.plotjuggler.xml")).unwrap();
    for part in pj.split("<curve name=\"").skip(1) {
        let name = &part[..part.find('"').unwrap()];
        let (topic, field) = name.rsplit_once('/').unwrap();
        out.push((topic.to_string(), field.to_string()));
    }
    out
}

/// `field` or `field[i]` of a recorded message is a number.
fn has_number(msg: &serde_json::Value, field: &str) -> bool {
    let (name, index) = match field.split_once('[') {
        Some((n, i)) => (n, Some(i.trim_end_matches(']').parse::<usize>().unwrap())),
        None => (field, None),
    };
    let v = &msg[name];
    let v = match index {
        Some(i) => &v[i],
        None => v,
    };
    v.is_number()
}

#[test]
fn an_emulated_run_reads_right_its_layouts_resolve_and_a_cut_recording_is_recovered_whole() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("hil");
    let d = domain("plain");
    let o = run_in(&["--duration", "2"], &d, &run);
    assert_completed(&o);
    let summary = String::from_utf8_lossy(&o.stdout).to_string();
    plain_words("the summary", &summary);
    // each real-time setting granted or refused, in words, in the summary and realtime.json
    for p in ["driver", "controller", "recorder"] {
        assert!(summary.contains(&format!("real time, {p}: ")), "{summary}");
    }
    assert!(summary.contains("SCHED_FIFO priority 80"), "{summary}");
    // the emulator reports what it has as any driver does
    assert_rt_reported(&summary, &run);
    let rt = report(&run, "realtime.json");
    assert_eq!(rt[0]["process"], "driver");
    assert!(rt[0]["settings"][0]["granted"].is_boolean(), "{rt}");
    let o = flexhil(&["report", run.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let md = std::fs::read_to_string(run.join("report.md")).unwrap();
    plain_words("report.md", &md);
    assert!(
        md.contains("the RNN law (the paper's), rigid contact, the paper's force model"),
        "{md}"
    );
    assert!(
        md.contains("| ground truth | measured | offline simulator |"),
        "{md}"
    );
    assert!(
        md.contains("| force overshoot max(f_n − f_d) (N) | whole run |"),
        "{md}"
    );
    // the offline twin starts as the HIL run does: its overshoot is not the 0.26 N of a start
    // the HIL run never had, and the ratio is no 0.00 (a loaded machine's stalls may raise the
    // HIL run's own overshoot, never lower it below the undisturbed twin's by much)
    let overshoot = md
        .lines()
        .find(|l| l.starts_with("| force overshoot"))
        .unwrap();
    let cells: Vec<f64> = overshoot
        .trim_end_matches(" |")
        .rsplit("| ")
        .take(2)
        .map(|c| c.trim().parse().unwrap_or_else(|_| panic!("{overshoot}")))
        .collect();
    let (ratio, offline) = (cells[0], cells[1]);
    assert!(offline < 0.01, "the offline twin's start: {overshoot}");
    assert!(ratio > 0.2, "HIL/offline overshoot {ratio}: {overshoot}");
    // the summary's skipped ticks are the report's
    let skipped = |text: &str, before: &str| -> u64 {
        let at = text
            .find(before)
            .unwrap_or_else(|| panic!("no {before:?} in {text}"));
        let t = text[..at].trim_end();
        t[t.rfind(' ').map_or(0, |i| i + 1)..].parse().unwrap()
    };
    let counts = md.lines().find(|l| l.contains("skipped ticks, ")).unwrap();
    let in_summary: u64 = summary
        .lines()
        .find(|l| l.starts_with("deadline misses"))
        .and_then(|l| l.split_whitespace().next_back())
        .unwrap()
        .parse()
        .unwrap();
    assert_eq!(
        skipped(counts, " skipped ticks"),
        in_summary,
        "{counts}\n{summary}"
    );

    // unanswered samples are drawn on the timeline, as many as the report counts
    let unanswered = counts
        .split(" skipped ticks, ")
        .nth(1)
        .and_then(|r| r.split_whitespace().next())
        .unwrap();
    let along = std::fs::read_to_string(run.join("timing-along-run.svg")).unwrap();
    assert!(
        along.contains(&format!("samples no command answered ({unanswered})")),
        "{counts}"
    );

    // the recording explains itself: names inside the events, each command's latency
    let mcap = run.join("run.mcap");
    let events = flexhil_runfolder::recording::messages(&mcap, "flexhil/events").unwrap();
    assert!(
        events.iter().any(|e| e["kind_name"] == "Activated"),
        "{events:?}"
    );
    assert!(events.iter().all(|e| e["source_name"].is_string()));
    let meta = flexhil_runfolder::recording::metadata(&mcap).unwrap();
    plain_words("the metadata", &format!("{meta:?}"));
    assert_eq!(meta["scenario"]["controller"], "rnn");
    // every series of both layouts is in this recording
    let mut by_topic = std::collections::BTreeMap::new();
    for (topic, field) in layout_paths() {
        let msgs = by_topic.entry(topic.clone()).or_insert_with(|| {
            flexhil_runfolder::recording::messages(&mcap, &topic).unwrap_or_default()
        });
        assert!(!msgs.is_empty(), "layout topic {topic} is not recorded");
        if !field.is_empty() {
            assert!(
                msgs.iter().take(200).any(|m| has_number(m, &field)),
                "layout series {topic} {field} is not in the recording: {:?}",
                msgs.first()
            );
        }
    }
    assert!(by_topic.contains_key("flexhil/command") && by_topic.contains_key("flexhil/truth"));

    // cut the recording as a killed recorder leaves it: report and replay read what is
    // readable, say so, and point at recover
    let cut = dir.path().join("cut");
    std::fs::create_dir(&cut).unwrap();
    std::fs::copy(run.join("config.toml"), cut.join("config.toml")).unwrap();
    let bytes = std::fs::read(&mcap).unwrap();
    std::fs::write(cut.join("run.mcap"), &bytes[..bytes.len() * 2 / 3]).unwrap();
    for cmd in ["report", "replay"] {
        let o = flexhil(&[cmd, cut.to_str().unwrap()]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains("flexhil recover") && !err.contains("magic"),
            "{cmd}: {err}"
        );
    }
    let damaged = std::fs::read_to_string(cut.join("report.md")).unwrap();
    assert!(
        damaged.contains("the recording is damaged") && damaged.contains("`flexhil recover "),
        "{damaged}"
    );
    let o = flexhil(&["recover", cut.join("run.mcap").to_str().unwrap()]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(!text.contains("CLOCK_MONOTONIC"), "{text}");
    assert!(
        text.contains(" UTC") && text.contains("attachments config.toml"),
        "{text}"
    );
    // the metadata and the scenario attached survive
    let fixed = cut.join("run.recovered.mcap");
    assert_eq!(
        flexhil_runfolder::recording::metadata(&fixed).unwrap(),
        meta
    );
    let att = flexhil_runfolder::recording::attachments(&fixed).unwrap();
    assert_eq!(
        att,
        flexhil_runfolder::recording::attachments(&mcap).unwrap()
    );
    // and the folder reports, as HIL
    let o = flexhil(&["report", cut.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(std::fs::read_to_string(cut.join("report.md"))
        .unwrap()
        .contains("HIL (`flexhil run`)"));
    // a file that is no recording: refused, named
    let junk = dir.path().join("junk.mcap");
    std::fs::write(&junk, "not a recording").unwrap();
    let o = flexhil(&["recover", junk.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("not an MCAP recording"));
}

#[test]
fn a_python_driver_run_gets_its_control_report_from_the_sensors_and_counts_that_agree() {
    let Some(py) = python() else { return };
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("py");
    let d = domain("pyrep");
    let cmd = format!("{py} {}", python_driver().display());
    let o = run_in(&["--duration", "3", "--driver", &cmd], &d, &run);
    assert_completed(&o);
    let summary = String::from_utf8_lossy(&o.stdout).to_string();
    plain_words("the summary", &summary);
    // what the Python driver was granted of real time, in the contract's record
    assert_rt_reported(&summary, &run);
    // no ground truth: the figures are the sensors', marked so, never zeros passed off as truth
    let fig = report(&run, "figures.json");
    assert_eq!(fig["measured"], true, "{fig}");
    assert!(summary.contains("the driver's sensors"), "{summary}");
    let o = flexhil(&["report", run.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    figures_ok(
        &run,
        &[
            ("panels", flexhil_report::size::PANELS),
            ("timing-along-run", flexhil_report::size::ALONG),
        ],
    );
    let md = std::fs::read_to_string(run.join("report.md")).unwrap();
    plain_words("report.md", &md);
    assert!(md.contains("a driver without ground truth"), "{md}");
    assert!(md.contains("| figure | over | measured |"), "{md}");
    // the measured figures are the controller's own, from the recording: its largest |e1|
    // from t = 1 s, its smallest force estimate after the first command
    let row = |name: &str| -> f64 {
        let l = md.lines().find(|l| l.starts_with(name)).unwrap();
        l.trim_end_matches(" |")
            .rsplit("| ")
            .next()
            .unwrap()
            .trim()
            .parse()
            .unwrap()
    };
    let mcap = run.join("run.mcap");
    let sensor = flexhil_runfolder::recording::messages(&mcap, "flexhil/sensor").unwrap();
    let t_of: std::collections::HashMap<u64, f64> = sensor
        .iter()
        .map(|s| (s["seq"].as_u64().unwrap(), s["t_s"].as_f64().unwrap()))
        .collect();
    let (mut e1, mut f_min) = (0.0f64, f64::INFINITY);
    for t in flexhil_runfolder::recording::messages(&mcap, "flexhil/telemetry").unwrap() {
        let Some(&ts) = t_of.get(&t["answers_seq"].as_u64().unwrap()) else {
            continue;
        };
        if ts >= 1.0 {
            e1 = e1.max(t["e_rad"][0].as_f64().unwrap().abs());
        }
        if ts > 0.0 {
            f_min = f_min.min(t["force_estimate_n"].as_f64().unwrap());
        }
    }
    let close = |a: f64, b: f64| (a - b).abs() <= 0.006 * b.abs().max(1e-12);
    assert!(close(row("| max abs e1 (rad)"), e1), "{e1}: {md}");
    assert!(close(row("| min f_n (N)"), f_min), "{f_min}: {md}");
    // the torque panels: the SVG names commanded and applied
    let svg = std::fs::read_to_string(run.join("panels.svg")).unwrap();
    assert!(svg.contains("torque applied (from the drive") && svg.contains("commanded"));
    assert!(svg.contains("Joint 1 torque") && svg.contains("Joint 2 torque"));
    // counts agree: the summary's skipped ticks and misses are the report's
    let last_number = |l: &str, after: &str| -> u64 {
        let at = l.find(after).unwrap();
        l[at + after.len()..]
            .split(|c: char| !c.is_ascii_digit())
            .next()
            .unwrap()
            .parse()
            .unwrap()
    };
    let s = summary
        .lines()
        .find(|l| l.starts_with("deadline misses "))
        .unwrap();
    let r = md.lines().find(|l| l.contains(" skipped ticks, ")).unwrap();
    let first = |l: &str| -> u64 { l.split_whitespace().next().unwrap().parse().unwrap() };
    assert_eq!(last_number(s, "deadline misses "), first(r), "{s}\n{r}");
    assert_eq!(
        last_number(s, "skipped ticks "),
        last_number(r, "deadline misses, "),
        "{s}\n{r}"
    );
}

#[test]
fn run_folders_are_named_by_date_a_failed_start_leaves_the_folder_reusable_and_a_missing_driver_is_named(
) {
    let dir = tempfile::tempdir().unwrap();
    // a missing driver program: named, nothing started, exit 2
    let o = flexhil(&[
        "run",
        "--duration",
        "1",
        "--driver",
        "no-such-driver-xyz --x",
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("\"no-such-driver-xyz\"") && err.contains("not found"),
        "{err}"
    );
    // a driver that dies at once: the run fails, the folder can be used again
    let out = dir.path().join("again");
    let d = domain("failed");
    let o = run_in(&["--duration", "1", "--driver", "false"], &d, &out);
    assert_eq!(
        o.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(!out.join("config.toml").exists() && !out.join("figures.json").exists());
    let o = run_in(&["--duration", "1"], &d, &out);
    assert_completed(&o);
    // by default: runs/<date and time>, under the working folder
    let o = std::process::Command::new(bin("flexhil"))
        .args(["run", "--duration", "1", "--domain", &domain("dated")])
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert_completed(&o);
    let made: Vec<String> = std::fs::read_dir(dir.path().join("runs"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .collect();
    assert_eq!(made.len(), 1, "{made:?}");
    let name = &made[0];
    assert!(
        name.len() == 19 && name.as_bytes()[10] == b'_' && name.starts_with("20"),
        "{name}"
    );
    assert!(String::from_utf8_lossy(&o.stdout).contains(&format!("runs/{name}")));
}

#[test]
fn compare_and_bench_print_small_figures_legibly_and_speak_to_their_user() {
    let o = flexhil(&["compare", "config/default.toml", "--duration", "2"]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{text}");
    assert!(
        !text.contains("[-0.000") && !text.contains("+0.000]"),
        "{text}"
    );
    assert!(
        text.contains("| default / rnn |") && text.contains("e-5, +"),
        "{text}"
    );
    let o = flexhil(&["bench", "--duration", "0.2", "--repeat", "1"]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{text}");
    plain_words("bench", &text);
    assert!(text.contains("scenario (rnn)"), "{text}");
}
