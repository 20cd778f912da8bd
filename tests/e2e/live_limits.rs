//! What a viewer can cost a run with `--live`: the guard in front of the monitor's server
//! refuses viewer messages over its cap (close status 1009) and viewers over its cap (HTTP
//! 503), survives a burst of half-open connections past its fd limit, serves its owner's
//! processes only (HTTP 403 to another user's); the monitor's memory stays bounded and the
//! loop keeps its safe-action count; a bad `--live` address makes nothing (exit 2); a killed
//! monitor's view is not said to be served. The clients here speak the protocol's bytes
//! (RFC 6455 frames), as a hostile client would.

use crate::common::*;
use std::io::{Read, Write};
use std::net::TcpStream;
use std::time::{Duration, Instant};

/// A generous bound on the monitor's peak memory under load, KiB: it stays near 15 MiB; the
/// SDK's server without the guard took 494 MiB under ten 48 MiB messages and 456–915 MiB
/// under 200 viewers (docs/performance.md).
const PEAK_RSS_BOUND_KIB: u64 = 100 * 1024;

/// A generous bound on the loop's safe actions in a loaded run of a few seconds with the
/// scenario's real-time settings on a shared 2-core machine: 0–2 in 15 s there (docs/performance.md;
/// with `--no-rt` the counts follow the machine's other load, 0–27 in 8 s with and without
/// the guard, and would test that load instead).
const SAFE_ACTIONS_BOUND: u64 = 5;

/// Connect to `addr`, retrying until it listens (20 s).
fn connect(addr: &str) -> TcpStream {
    let t = Instant::now();
    loop {
        match TcpStream::connect(addr) {
            Ok(s) => return s,
            Err(e) if t.elapsed() > Duration::from_secs(20) => panic!("{addr}: {e}"),
            Err(_) => std::thread::sleep(Duration::from_millis(20)),
        }
    }
}

/// Wait for the monitor of the run in `out` to be serving: its port file, written once its
/// ports and its server are up (60 s), and a moment for its `Ready`.
fn wait_serving(run: &mut std::process::Child, out: &std::path::Path) {
    let t = Instant::now();
    while !out.join("live.port").exists() {
        if t.elapsed() > Duration::from_secs(60) || run.try_wait().unwrap().is_some() {
            let _ = run.kill();
            let mut text = String::new();
            let _ = run.stdout.take().unwrap().read_to_string(&mut text);
            let _ = run.stderr.take().unwrap().read_to_string(&mut text);
            panic!("the monitor never listened: {text}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(500));
}

/// The WebSocket upgrade with the SDK's subprotocol: the connection, the answer's status line
/// and the bytes after its head.
fn upgrade(addr: &str) -> (TcpStream, String, Vec<u8>) {
    let mut s = connect(addr);
    s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    write!(
        s,
        "GET / HTTP/1.1\r\nHost: {addr}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n\
         Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\
         Sec-WebSocket-Protocol: foxglove.sdk.v1\r\n\r\n"
    )
    .unwrap();
    let mut head = Vec::new();
    let mut b = [0u8; 4096];
    while !head.windows(4).any(|w| w == b"\r\n\r\n") {
        match s.read(&mut b) {
            Ok(0) | Err(_) => break,
            Ok(n) => head.extend_from_slice(&b[..n]),
        }
    }
    let end = head
        .windows(4)
        .position(|w| w == b"\r\n\r\n")
        .map_or(head.len(), |p| p + 4);
    let rest = head.split_off(end);
    let status = String::from_utf8_lossy(&head)
        .lines()
        .next()
        .unwrap_or("")
        .to_string();
    (s, status, rest)
}

/// A client frame header (masked, a zero mask: the payload goes as is).
fn frame_header(fin: bool, opcode: u8, len: u64) -> Vec<u8> {
    let mut h = vec![(if fin { 0x80 } else { 0 }) | opcode];
    match len {
        0..=125 => h.push(0x80 | len as u8),
        126..=0xFFFF => {
            h.push(0x80 | 126);
            h.extend_from_slice(&(len as u16).to_be_bytes());
        }
        _ => {
            h.push(0x80 | 127);
            h.extend_from_slice(&len.to_be_bytes());
        }
    }
    h.extend_from_slice(&[0; 4]);
    h
}

/// Read the server's frames (after `rest`) until `want(opcode, payload)` says so or the
/// connection ends; whether it did.
fn read_frames(s: &mut TcpStream, rest: Vec<u8>, mut want: impl FnMut(u8, &[u8]) -> bool) -> bool {
    let mut buf = rest;
    let mut b = vec![0u8; 1 << 16];
    loop {
        while buf.len() >= 2 {
            let (len, off) = match buf[1] & 0x7F {
                126 if buf.len() >= 4 => (u16::from_be_bytes([buf[2], buf[3]]) as usize, 4),
                127 if buf.len() >= 10 => (
                    u64::from_be_bytes(buf[2..10].try_into().unwrap()) as usize,
                    10,
                ),
                126 | 127 => break,
                n => (n as usize, 2),
            };
            if buf.len() < off + len {
                break;
            }
            let op = buf[0] & 0x0F;
            let payload: Vec<u8> = buf[off..off + len].to_vec();
            buf.drain(..off + len);
            if want(op, &payload) {
                return true;
            }
        }
        match s.read(&mut b) {
            Ok(0) | Err(_) => return false,
            Ok(n) => buf.extend_from_slice(&b[..n]),
        }
    }
}

/// Upgrade, take the advertisement and subscribe to every channel; the connection, or the
/// refusal's status line.
fn subscribe_all(addr: &str) -> Result<TcpStream, String> {
    let (mut s, status, rest) = upgrade(addr);
    if !status.contains(" 101 ") {
        return Err(status);
    }
    let mut ids = Vec::new();
    read_frames(&mut s, rest, |op, p| {
        let m: serde_json::Value = match (op, serde_json::from_slice(p)) {
            (1, Ok(m)) => m,
            _ => return false,
        };
        if m["op"] != "advertise" {
            return false;
        }
        ids.extend(
            m["channels"]
                .as_array()
                .unwrap()
                .iter()
                .map(|c| c["id"].clone()),
        );
        true
    });
    let subs: Vec<serde_json::Value> = ids
        .iter()
        .enumerate()
        .map(|(i, c)| serde_json::json!({"id": i, "channelId": c}))
        .collect();
    let msg = serde_json::json!({"op": "subscribe", "subscriptions": subs}).to_string();
    let mut f = frame_header(true, 1, msg.len() as u64);
    f.extend_from_slice(msg.as_bytes());
    s.write_all(&f).map_err(|e| e.to_string())?;
    Ok(s)
}

/// Send one text message of `total` bytes in frames of `frame` bytes, its last byte held
/// back; then how it was refused: the close status the server sent, or the HTTP status of a
/// refused upgrade (the viewer cap).
fn send_big_message(addr: &str, total: u64, frame: u64) -> Option<u16> {
    let (mut s, status, rest) = upgrade(addr);
    if !status.contains(" 101 ") {
        return status
            .split_whitespace()
            .nth(1)
            .and_then(|c| c.parse().ok());
    }
    let chunk = vec![b'x'; 1 << 20];
    let mut sent = 0;
    'send: while sent < total {
        let m = frame.min(total - sent);
        let last = sent + m == total;
        if s.write_all(&frame_header(last, if sent == 0 { 1 } else { 0 }, m))
            .is_err()
        {
            break;
        }
        let mut left = if last { m - 1 } else { m };
        while left > 0 {
            let k = left.min(chunk.len() as u64) as usize;
            if s.write_all(&chunk[..k]).is_err() {
                break 'send;
            }
            left -= k as u64;
        }
        sent += m;
    }
    let mut code = None;
    read_frames(&mut s, rest, |op, p| {
        if op == 8 && p.len() >= 2 {
            code = Some(u16::from_be_bytes([p[0], p[1]]));
        }
        op == 8
    });
    code
}

/// Stop the run as Ctrl-C does once the load is done (its `--duration` is long enough for a
/// loaded machine's slowest load): its output, which completed (0, or 3 with its faults).
fn stop_run(run: std::process::Child) -> std::process::Output {
    signal(run.id() as i32, libc::SIGINT);
    let o = run.wait_with_output().unwrap();
    assert!(
        matches!(o.status.code(), Some(0 | 3)),
        "{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

/// The monitor's report and the driver's safe actions of the run in `out`.
fn monitor_and_safe_actions(out: &std::path::Path) -> (serde_json::Value, u64) {
    let m = report(out, "monitor.json");
    let safe = counter(
        &report(out, "timing-driver.json"),
        "safe_action_engagements",
    );
    (m, safe)
}

#[test]
fn ten_48_mib_viewer_messages_are_refused_and_leave_the_monitor_and_the_loop_alone() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let d = domain("lbig");
    let addr = format!("127.0.0.1:{}", free_port());
    let mut run = spawn_run(&["--duration", "60", "--live", &addr], &d, &out);
    wait_serving(&mut run, &out);
    let senders: Vec<_> = (0..10)
        .map(|_| {
            let a = addr.clone();
            std::thread::spawn(move || send_big_message(&a, 48 << 20, 8 << 20))
        })
        .collect();
    let codes: Vec<Option<u16>> = senders.into_iter().map(|t| t.join().unwrap()).collect();
    std::thread::sleep(Duration::from_secs(2));
    let o = stop_run(run);
    let stdout = String::from_utf8_lossy(&o.stdout);
    // each told: its message too big, or (more than 8 at once) the viewer cap reached
    let too_big = codes.iter().filter(|c| **c == Some(1009)).count();
    let full = codes.iter().filter(|c| **c == Some(503)).count();
    assert_eq!(too_big + full, 10, "{codes:?}");
    assert!(too_big >= 8, "{codes:?}");
    let (m, safe) = monitor_and_safe_actions(&out);
    let peak = m["peak_rss_kib"].as_u64().unwrap();
    eprintln!("ten 48 MiB messages: monitor peak {peak} KiB, {safe} safe actions, {codes:?}");
    assert_eq!(m["refused"]["message_too_big"], too_big as u64, "{m}");
    assert!(peak < PEAK_RSS_BOUND_KIB, "{m}");
    assert!(safe <= SAFE_ACTIONS_BOUND, "{safe} safe actions: {stdout}");
    assert!(
        stdout.contains(&format!(
            "{too_big} closed for a message over the cap (1009)"
        )),
        "{stdout}"
    );
    assert!(shm_files(&d).is_empty());
}

#[test]
fn two_hundred_viewers_are_capped_and_the_monitor_stays_small_and_loses_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let d = domain("lmany");
    let addr = format!("127.0.0.1:{}", free_port());
    let mut run = spawn_run(&["--duration", "60", "--live", &addr], &d, &out);
    wait_serving(&mut run, &out);
    // subscribed and then reading nothing: the server's queue for each fills to its cap
    let mut held = Vec::new();
    let mut refused = Vec::new();
    for _ in 0..200 {
        match subscribe_all(&addr) {
            Ok(s) => held.push(s),
            Err(status) => refused.push(status),
        }
    }
    // held, their queues full, for a while
    std::thread::sleep(Duration::from_secs(2));
    let o = stop_run(run);
    drop(held);
    let stdout = String::from_utf8_lossy(&o.stdout);
    let (m, safe) = monitor_and_safe_actions(&out);
    let peak = m["peak_rss_kib"].as_u64().unwrap();
    eprintln!(
        "200 viewers: {} served, {} refused, monitor peak {peak} KiB, {safe} safe actions, \
         {} samples lost",
        200 - refused.len(),
        refused.len(),
        m["samples_lost"]
    );
    assert_eq!(refused.len(), 192, "{refused:?}");
    assert!(refused.iter().all(|s| s.contains(" 503 ")), "{refused:?}");
    assert_eq!(m["viewers_max"], 8, "{m}");
    assert_eq!(m["refused"]["viewers_full"], 192, "{m}");
    assert!(peak < PEAK_RSS_BOUND_KIB, "{m}");
    assert!(safe <= SAFE_ACTIONS_BOUND, "{safe} safe actions: {stdout}");
    // the monitor took in what the run sent it (its 10 ms poll, buffers of 1024)
    let taken = entry_u64(&m["channels"], "flexhil/sensor");
    assert!(m["samples_lost"].as_u64().unwrap() * 100 <= taken, "{m}");
    assert!(
        stdout.contains("192 over the viewer cap (HTTP 503)"),
        "{stdout}"
    );
    assert!(stdout.contains("the monitor lost"), "{stdout}");
    assert!(shm_files(&d).is_empty());
}

/// The samples of `topic` in the report's `channels` list.
fn entry_u64(channels: &serde_json::Value, topic: &str) -> u64 {
    channels
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c[0] == topic)
        .and_then(|c| c[1].as_u64())
        .unwrap()
}

/// The system's Python, which another user can run (a user's pyenv is its own).
const PYTHON: &str = "/usr/bin/python3";

#[test]
fn another_local_user_is_refused_and_the_owner_served() {
    // SAFETY: geteuid has no preconditions.
    if unsafe { libc::geteuid() } != 0 {
        eprintln!("SKIPPED: not root: a process of another user cannot be started here");
        return;
    }
    let as_nobody = |args: &[&str]| {
        std::process::Command::new("setpriv")
            .args(["--reuid=65534", "--regid=65534", "--clear-groups"])
            .args(args)
            .output()
    };
    if !as_nobody(&[PYTHON, "-c", "pass"]).is_ok_and(|o| o.status.success()) {
        eprintln!("SKIPPED: setpriv cannot run {PYTHON} as uid 65534 here");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let d = domain("lowner");
    let addr = format!("127.0.0.1:{}", free_port());
    let mut run = spawn_run(&["--duration", "3", "--no-rt", "--live", &addr], &d, &out);
    wait_serving(&mut run, &out);
    // another user's client: the upgrade request, and the status line it is answered
    let script = format!(
        "import socket; s = socket.create_connection(('127.0.0.1', {})); \
         s.sendall(b'GET / HTTP/1.1\\r\\nHost: x\\r\\nUpgrade: websocket\\r\\nConnection: Upgrade\\r\\n\
         Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\\r\\nSec-WebSocket-Version: 13\\r\\n\
         Sec-WebSocket-Protocol: foxglove.sdk.v1\\r\\n\\r\\n'); \
         print(s.makefile('rb').read().decode(errors='replace'))",
        addr.rsplit_once(':').unwrap().1
    );
    let other = as_nobody(&[PYTHON, "-c", &script]).unwrap();
    let answer = String::from_utf8_lossy(&other.stdout).to_string();
    let owner = subscribe_all(&addr);
    let o = run.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_completed(&o);
    eprintln!("another user was answered: {answer}");
    assert!(
        answer.starts_with("HTTP/1.1 403"),
        "{answer}{}",
        String::from_utf8_lossy(&other.stderr)
    );
    assert!(answer.contains("yours is 65534"), "{answer}");
    assert!(owner.is_ok(), "{owner:?}");
    let m = report(&out, "monitor.json");
    assert_eq!(m["refused"]["not_owner"], 1, "{m}");
    // as root the server behind the guard is in a network of the monitor's own
    assert_eq!(m["access"]["server_private"], true, "{m}");
    assert!(
        stdout.contains("live view: only processes of user id 0 on this host could connect"),
        "{stdout}"
    );
    assert!(stdout.contains("1 of another user (HTTP 403)"), "{stdout}");
}

#[test]
fn a_burst_of_half_open_connections_past_the_fd_limit_leaves_the_listener_serving() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let d = domain("lhalf");
    let addr = format!("127.0.0.1:{}", free_port());
    let mut run = spawn_run(&["--duration", "14", "--no-rt", "--live", &addr], &d, &out);
    wait_serving(&mut run, &out);
    // the monitor's fd limit a few above what it holds: the burst runs it out
    let pid = child_pid(&d, "monitor");
    let open = std::fs::read_dir(format!("/proc/{pid}/fd"))
        .unwrap()
        .count() as u64;
    let lim = libc::rlimit {
        rlim_cur: open + 6,
        rlim_max: open + 6,
    };
    // SAFETY: prlimit on a child of the run, with a valid rlimit.
    let rc = unsafe { libc::prlimit(pid, libc::RLIMIT_NOFILE, &lim, std::ptr::null_mut()) };
    assert_eq!(rc, 0, "{}", std::io::Error::last_os_error());
    let burst: Vec<TcpStream> = (0..300)
        .filter_map(|_| TcpStream::connect(&addr).ok())
        .collect();
    std::thread::sleep(Duration::from_millis(500));
    drop(burst);
    // a viewer after the burst is served: it receives sensor samples
    let t = Instant::now();
    let served = loop {
        if let Ok(mut s) = subscribe_all(&addr) {
            let mut n = 0;
            read_frames(&mut s, Vec::new(), |op, _| {
                n += (op == 2) as u32;
                n >= 10
            });
            if n >= 10 {
                break true;
            }
        }
        // generous: the loaded 2-core CI machine serves a nice-10 monitor late
        if t.elapsed() > Duration::from_secs(8) || run.try_wait().unwrap().is_some() {
            break false;
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    let o = run.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_completed(&o);
    let m = report(&out, "monitor.json");
    eprintln!("after the burst: served {served}; {m}");
    assert!(served, "no viewer served after the burst: {m}");
    assert!(
        m["fd_exhausted"].as_u64().unwrap() >= 1,
        "the burst did not reach the limit: {m}"
    );
    assert!(m["stopped_serving"].is_null(), "{m}");
    assert!(stdout.contains("to the end"), "{stdout}");
}

#[test]
fn a_killed_monitors_view_is_not_said_to_be_served() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let d = domain("lkill");
    let addr = format!("127.0.0.1:{}", free_port());
    let mut run = spawn_run(&["--duration", "3", "--no-rt", "--live", &addr], &d, &out);
    wait_serving(&mut run, &out);
    signal(child_pid(&d, "monitor"), libc::SIGKILL);
    let o = run.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(3), "{stdout}");
    assert!(!stdout.contains("was served"), "{stdout}");
    assert!(
        stdout.contains("not served to the end: the monitor was killed by signal 9 (SIGKILL)"),
        "{stdout}"
    );
    assert!(shm_files(&d).is_empty());
}

#[test]
fn a_bad_live_address_is_refused_before_anything_is_made() {
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let in_use = format!("127.0.0.1:{}", taken.local_addr().unwrap().port());
    for (bad, why) in [
        ("nonsense", "no port"),
        ("127.0.0.1:99999", "the port is not a number"),
        ("not-a-host:8765", "not an IP address"),
        ("192.0.2.7:8765", "not one of this host's"),
        (in_use.as_str(), "in use"),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("run");
        let d = domain("lbad");
        let o = run_in(&["--duration", "1", "--no-rt", "--live", bad], &d, &out);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{bad}: {stderr}");
        assert!(stderr.contains(&format!("--live {bad}: ")), "{stderr}");
        assert!(stderr.contains(why), "{bad}: {stderr}");
        assert!(stderr.contains("allowed: ADDR:PORT"), "{stderr}");
        assert!(!out.exists(), "{bad}: the run folder was made");
        assert!(shm_files(&d).is_empty(), "{bad}");
    }
}

#[test]
fn the_monitor_serves_at_nice_10_on_the_cpus_the_loop_is_not_pinned_to() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let d = domain("lpin");
    // the loop pinned to CPU 1 (its other real-time settings left at their defaults: none)
    let cfg = dir.path().join("pinned.toml");
    std::fs::write(
        &cfg,
        "[hil.plant_rt]\ncpu = 1\n\n[hil.controller_rt]\ncpu = 1\n",
    )
    .unwrap();
    let cfg = cfg.to_str().unwrap();
    let o = run_in(
        &["--config", cfg, "--duration", "2", "--live", "127.0.0.1:0"],
        &d,
        &out,
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_completed(&o);
    let m = report(&out, "monitor.json");
    let posture: Vec<&str> = m["posture"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p.as_str().unwrap())
        .collect();
    eprintln!("{posture:?}; refused: {}", m["posture_refused"]);
    assert!(
        posture.contains(&"nice 10 for the threads that serve viewers"),
        "{m}"
    );
    assert!(
        posture.contains(&"the default scheduler (SCHED_OTHER)"),
        "{m}"
    );
    if std::thread::available_parallelism().map_or(1, |n| n.get()) >= 2 {
        assert!(posture.contains(&"CPUs [0], beside the loop's [1]"), "{m}");
        assert!(
            stdout.contains("CPUs [0], beside the loop's [1]"),
            "{stdout}"
        );
    }
    assert!(shm_files(&d).is_empty());
}
