//! `flexhil run --live`: the monitor serves every channel over the Foxglove WebSocket
//! protocol. The protocol's own client (`@foxglove/ws-protocol`, in `tests/node`, installed by
//! `scripts/test`) receives the run and checks every message against its channel's schema; a
//! viewer that stops reading costs the loop and the recorder nothing; the loop's processes do
//! not link the viewer's server.

use crate::common::*;
use std::path::PathBuf;
use std::process::{Command, Stdio};

/// `node` and the test client's packages; `None` (skipped) outside CI when absent, a failure
/// in CI (`scripts/test` installs them).
fn node_client() -> Option<PathBuf> {
    let dir = root().join("tests/node");
    let ok = Command::new("node")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success())
        && dir.join("node_modules/@foxglove/ws-protocol").is_dir();
    if ok {
        Some(dir.join("live_client.mjs"))
    } else if std::env::var_os("CI").is_some() {
        panic!("no node or no tests/node/node_modules: scripts/test runs npm ci in tests/node");
    } else {
        eprintln!("SKIPPED: no node or no tests/node/node_modules (cd tests/node && npm ci)");
        None
    }
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

#[test]
fn the_protocols_own_client_receives_every_channel_and_each_message_fits_its_schema() {
    let Some(client) = node_client() else { return };
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let d = domain("live");
    let port = free_port();
    let listen = format!("127.0.0.1:{port}");
    let run = spawn_run(
        &[
            "--duration",
            "3",
            "--no-rt",
            "--shadow",
            "--live",
            &listen,
            "--live-wait",
            "30",
        ],
        &d,
        &out,
    );
    let viewer = Command::new("node")
        .arg(&client)
        .args([&format!("ws://{listen}"), "90"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let o = run.wait_with_output().unwrap();
    let v = viewer.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_completed(&o);
    assert!(
        stdout.contains(&format!("live view: ws://{listen}")),
        "{stdout}"
    );
    let got: serde_json::Value = serde_json::from_slice(&v.stdout).unwrap_or_else(|e| {
        panic!(
            "{e}: {}{}",
            String::from_utf8_lossy(&v.stdout),
            String::from_utf8_lossy(&v.stderr)
        )
    });
    eprintln!("{got:#}");
    assert_eq!(got["reason"], "server closed", "{got}");
    let rec = report(&out, "recorder.json");
    // events published before the monitor subscribed, or after it stopped serving (the
    // processes stopped after it), never reach it: count those in between
    let mcap = out.join("run.mcap");
    let events: Vec<flexhil_wire::EventSample> = flexhil_recording::read(&mcap, "flexhil/events")
        .unwrap()
        .into_iter()
        .map(|(_, e)| e)
        .collect();
    let monitor_ready = events
        .iter()
        .find(|e| e.source == flexhil_wire::Source::Monitor as u32 && e.kind == 1)
        .expect("the monitor's Ready")
        .t_mono_ns;
    let monitor_stopping = events
        .iter()
        .find(|e| e.source == flexhil_wire::Source::Monitor as u32 && e.kind == 2)
        .expect("the monitor's Stopping")
        .t_mono_ns;
    let events_after = events
        .iter()
        .filter(|e| e.t_mono_ns >= monitor_ready && e.t_mono_ns < monitor_stopping)
        .count() as u64;
    for topic in [
        "flexhil/sensor",
        "flexhil/command",
        "flexhil/telemetry",
        "flexhil/truth",
        "flexhil/shadow",
        "flexhil/events",
    ] {
        let c = &got["channels"][topic];
        let recorded = match topic {
            "flexhil/events" => events_after,
            _ => entry(&rec["streams"], "topic", topic)["received"]
                .as_u64()
                .unwrap(),
        };
        let received = c["received"].as_u64().unwrap_or(0);
        eprintln!("{topic}: the viewer received {received} of {recorded} recorded");
        assert!(recorded > 0, "{topic}");
        assert!(
            received * 100 >= recorded * 95,
            "{topic}: {received} of {recorded}: {c}"
        );
        assert_eq!(c["invalid"], 0, "{topic}: {c}");
        assert!(c["schema"].as_str().unwrap().starts_with("flexhil."), "{c}");
    }
    assert!(shm_files(&d).is_empty());
}

#[test]
fn a_viewer_that_stops_reading_costs_the_loop_and_the_recorder_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let d = domain("lag");
    let port = free_port();
    let url = format!("ws://127.0.0.1:{port}");
    let stalled =
        flexhil_jitter::viewer::Viewer::spawn(&url, true, std::time::Duration::from_secs(30));
    let reading =
        flexhil_jitter::viewer::Viewer::spawn(&url, false, std::time::Duration::from_secs(30));
    let o = run_in(
        &[
            "--duration",
            "4",
            "--no-rt",
            "--live",
            &format!("127.0.0.1:{port}"),
            "--live-wait",
            "30",
        ],
        &d,
        &out,
    );
    let (stalled, reading) = (stalled.finish(), reading.finish());
    assert_completed(&o);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("monitor         exit status: 0"),
        "{stdout}"
    );
    let drv = report(&out, "timing-driver.json");
    let published = counter(&drv, "samples_published");
    let rec = report(&out, "recorder.json");
    let recorded = entry(&rec["streams"], "topic", "flexhil/sensor")["received"]
        .as_u64()
        .unwrap();
    assert_eq!(recorded, published, "the recorder lost nothing");
    assert_eq!(rec["total_gaps"], 0);
    assert!(stalled.subscribed && reading.subscribed);
    let got = reading.messages["flexhil/sensor"];
    eprintln!(
        "reading viewer: {got} of {published} sensor samples; stalled viewer: {} (it read nothing after subscribing)",
        stalled.messages["flexhil/sensor"]
    );
    assert!(got * 100 >= published * 95, "{got} of {published}");
}

#[test]
fn the_loops_processes_do_not_link_the_viewers_server() {
    // the Foxglove SDK's symbols are in the monitor alone
    let has = |b: &str| {
        let bytes = std::fs::read(bin(b)).unwrap();
        bytes.windows(9).any(|w| w == b"8foxglove")
    };
    assert!(has("monitor"));
    for b in [
        "plant-emulator",
        "controller",
        "recorder",
        "shadow",
        "flexhil",
    ] {
        assert!(!has(b), "{b} links the foxglove crate");
    }
}
