//! `flexhil run --live`: the monitor serves every channel over the Foxglove WebSocket
//! protocol. The client library `@foxglove/ws-protocol` (offering both subprotocol names; in
//! `tests/node`, installed by `scripts/test`) receives the run and checks every message against
//! its channel's schema; a viewer that stops reading costs the loop and the recorder nothing;
//! `--live-wait` with no viewer, a late one or a refused one loses nothing; the loop's processes
//! do not link the viewer's server.

use crate::common::*;
use std::path::PathBuf;
use std::process::{Command, Stdio};

fn node_client() -> Option<PathBuf> {
    node_script("live_client.mjs")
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
    let events: Vec<flexhil_wire::EventSample> =
        flexhil_runfolder::recording::read(&mcap, "flexhil/events")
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
    // every channel of the table a run with the shadow carries, and no other
    let served = report(&out, "monitor.json");
    let table: Vec<&str> = flexhil_wire::channels::of_run(true, true)
        .map(|c| c.topic)
        .collect();
    let listed: Vec<&str> = served["channels"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c[0].as_str().unwrap())
        .collect();
    assert_eq!(listed, table, "{served}");
    for topic in table {
        let c = &got["channels"][topic];
        let recorded = match topic {
            "flexhil/events" => events_after,
            _ => entry(&rec["streams"], "topic", topic)["received"]
                .as_u64()
                .unwrap(),
        };
        let received = c["received"].as_u64().unwrap_or(0);
        eprintln!("{topic}: the viewer received {received} of {recorded} recorded");
        if topic == flexhil_wire::channels::ChannelKind::Parameters.row().topic {
            // no viewer changed a parameter: the channel is advertised and stays empty
            // (`live_parameters` fills it)
            assert_eq!((recorded, received), (0, 0), "{topic}: {c}");
            continue;
        }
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
    let stalled = flexhil_report::jitter::viewer::Viewer::spawn(
        &url,
        true,
        std::time::Duration::from_secs(30),
    );
    let reading = flexhil_report::jitter::viewer::Viewer::spawn(
        &url,
        false,
        std::time::Duration::from_secs(30),
    );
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

/// Start `flexhil run --live 127.0.0.1:0 --live-wait WAIT --duration 2` and read its stdout up
/// to the live view's address: the run, the address, how long it took to be printed, and the
/// rest of stdout (read on a thread to the end).
fn run_waiting_for_a_viewer(
    tag: &str,
    wait_s: &str,
    out: &std::path::Path,
) -> (
    std::process::Child,
    String,
    std::time::Duration,
    std::thread::JoinHandle<String>,
    String,
) {
    use std::io::BufRead;
    let d = domain(tag);
    let t0 = std::time::Instant::now();
    let mut run = spawn_run(
        &[
            "--duration",
            "2",
            "--no-rt",
            "--live",
            "127.0.0.1:0",
            "--live-wait",
            wait_s,
        ],
        &d,
        out,
    );
    let mut lines = std::io::BufReader::new(run.stdout.take().unwrap()).lines();
    let mut head = String::new();
    let url = loop {
        let l = lines
            .next()
            .unwrap_or_else(|| panic!("no live view line: {head}"))
            .unwrap();
        head.push_str(&l);
        head.push('\n');
        if let Some(rest) = l.strip_prefix("live view: ") {
            break rest.split_whitespace().next().unwrap().to_string();
        }
    };
    let printed_after = t0.elapsed();
    let rest = std::thread::spawn(move || {
        let mut s = head;
        for l in lines.map_while(Result::ok) {
            s.push_str(&l);
            s.push('\n');
        }
        s
    });
    (run, url, printed_after, rest, d)
}

/// Wait for a run of [`run_waiting_for_a_viewer`] to end: it completed, recorded every sample
/// and left nothing of its domain. Its whole stdout.
fn finish_waited_run(
    run: std::process::Child,
    rest: std::thread::JoinHandle<String>,
    out: &std::path::Path,
    d: &str,
) -> String {
    let o = run.wait_with_output().unwrap();
    let stdout = rest.join().unwrap();
    let o = std::process::Output {
        stdout: stdout.clone().into_bytes(),
        ..o
    };
    assert_completed(&o);
    assert_recorded_whole(out, &stdout);
    assert!(shm_files(d).is_empty());
    stdout
}

/// The recorder recorded every sensor sample the driver published, and its report agrees.
fn assert_recorded_whole(out: &std::path::Path, stdout: &str) {
    let published = counter(&report(out, "timing-driver.json"), "samples_published");
    let rec = report(out, "recorder.json");
    let recorded = entry(&rec["streams"], "topic", "flexhil/sensor")["received"]
        .as_u64()
        .unwrap();
    assert!(published > 1000, "{published}: {stdout}");
    assert_eq!(recorded, published, "the recorder lost samples: {stdout}");
    assert_eq!(rec["total_gaps"], 0, "{stdout}");
    assert!(!stdout.contains("recorder ended before"), "{stdout}");
}

#[test]
fn live_wait_with_no_viewer_prints_the_address_at_once_and_loses_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    // the README's own value: the wait is longer than the run and than the old dead-man limit
    let (run, url, printed_after, rest, d) = run_waiting_for_a_viewer("lwnone", "35", &out);
    assert!(
        url.starts_with("ws://127.0.0.1:") && !url.ends_with(":0"),
        "{url}"
    );
    assert!(
        printed_after.as_secs_f64() < 25.0,
        "the address came {printed_after:?} after the start, after the wait"
    );
    let stdout = finish_waited_run(run, rest, &out, &d);
    assert!(
        stdout.contains("no viewer subscribed within the 35 s of --live-wait"),
        "{stdout}"
    );
}

#[test]
fn live_wait_starts_the_loop_when_a_late_viewer_subscribes() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let (run, url, _, rest, d) = run_waiting_for_a_viewer("lwlate", "60", &out);
    // the viewer comes late, but within the wait: it learned the port from the printed line
    std::thread::sleep(std::time::Duration::from_secs(2));
    let viewer = flexhil_report::jitter::viewer::Viewer::spawn(
        &url,
        false,
        std::time::Duration::from_secs(20),
    );
    let o = run.wait_with_output().unwrap();
    let got = viewer.finish();
    let stdout = rest.join().unwrap();
    let o = std::process::Output {
        stdout: stdout.clone().into_bytes(),
        ..o
    };
    assert_completed(&o);
    assert!(got.subscribed, "{stdout}");
    assert!(!stdout.contains("no viewer subscribed"), "{stdout}");
    let published = counter(&report(&out, "timing-driver.json"), "samples_published");
    let seen = got.messages.get("flexhil/sensor").copied().unwrap_or(0);
    assert!(seen * 100 >= published * 95, "{seen} of {published}");
    assert_recorded_whole(&out, &stdout);
    assert!(shm_files(&d).is_empty());
}

#[test]
fn live_wait_with_a_refused_viewer_starts_after_the_wait_and_loses_nothing() {
    use std::io::{Read, Write};
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let (run, url, _, rest, d) = run_waiting_for_a_viewer("lwrefused", "4", &out);
    // a client that offers only the older subprotocol: the server refuses the upgrade
    let addr = url.trim_start_matches("ws://");
    let mut s = std::net::TcpStream::connect(addr).unwrap();
    write!(
        s,
        "GET / HTTP/1.1\r\nHost: {addr}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n\
         Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\
         Sec-WebSocket-Protocol: foxglove.websocket.v1\r\n\r\n"
    )
    .unwrap();
    s.set_read_timeout(Some(std::time::Duration::from_secs(10)))
        .unwrap();
    let mut answer = [0u8; 64];
    let n = s.read(&mut answer).unwrap();
    let status = String::from_utf8_lossy(&answer[..n]).to_string();
    assert!(status.starts_with("HTTP/1.1 400"), "{status}");
    let stdout = finish_waited_run(run, rest, &out, &d);
    assert!(
        stdout.contains("no viewer subscribed within the 4 s of --live-wait"),
        "{stdout}"
    );
}
