//! Live parameters: a viewer speaking the Foxglove protocol (`setParameters`) to `flexhil run
//! --live` changes a gain and the force set-point while the loop runs. The telemetry shows each
//! change from the tick the controller applied it, the change is a `ParameterSet` event in
//! `run.mcap` and a line of the summary, a value outside the scenario's limits is refused (the
//! viewer is told why, the run's summary says it, nothing changes), and `flexhil replay`
//! reproduces the run bit for bit. On the ideal arm and on a compliant wall with noisy,
//! quantised sensors: the set-point's step settles.

use crate::common::*;
use flexhil_wire::{parameter, EventKind, EventSample, GroundTruthSample, Source};
use flexhil_wire::{SensorSample, TelemetrySample};
use std::collections::HashMap;
use std::net::TcpStream;
use std::path::Path;
use std::time::{Duration, Instant};
use tungstenite::client::IntoClientRequest;
use tungstenite::stream::MaybeTlsStream;
use tungstenite::{Message, WebSocket};

type Socket = WebSocket<MaybeTlsStream<TcpStream>>;

/// Connect to `url` within 30 s, offering the SDK's subprotocol.
fn connect(url: &str) -> Socket {
    let t0 = Instant::now();
    loop {
        let mut req = url.into_client_request().unwrap();
        req.headers_mut()
            .insert("sec-websocket-protocol", "foxglove.sdk.v1".parse().unwrap());
        if let Ok((ws, _)) = tungstenite::connect(req) {
            if let MaybeTlsStream::Plain(s) = ws.get_ref() {
                s.set_read_timeout(Some(Duration::from_millis(50))).unwrap();
            }
            return ws;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(30),
            "no live view at {url}"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// The server's text messages a viewer read, in order.
struct Viewer {
    ws: Socket,
    texts: Vec<serde_json::Value>,
}

impl Viewer {
    /// Read for `d`, subscribing to every channel advertised (so that `--live-wait` starts the
    /// loop); keep the control messages other than advertisements.
    fn read_for(&mut self, d: Duration) {
        let t0 = Instant::now();
        while t0.elapsed() < d {
            match self.ws.read() {
                Ok(Message::Text(t)) => {
                    let v: serde_json::Value = serde_json::from_str(t.as_str()).unwrap();
                    if v["op"] == "advertise" {
                        let subs: Vec<serde_json::Value> = v["channels"]
                            .as_array()
                            .unwrap()
                            .iter()
                            .map(|c| serde_json::json!({"id": c["id"], "channelId": c["id"]}))
                            .collect();
                        let msg = serde_json::json!({"op": "subscribe", "subscriptions": subs});
                        self.ws.send(Message::text(msg.to_string())).unwrap();
                    } else {
                        self.texts.push(v);
                    }
                }
                Ok(_) => {}
                Err(tungstenite::Error::Io(e))
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                    ) => {}
                Err(_) => return,
            }
        }
    }

    /// `setParameters` of `(name, value)`, with the request id `id`.
    fn set(&mut self, id: &str, changes: &[(&str, f64)]) {
        let parameters: Vec<serde_json::Value> = changes
            .iter()
            .map(|(n, v)| serde_json::json!({"name": n, "value": v, "type": "float64"}))
            .collect();
        let msg = serde_json::json!({"op": "setParameters", "parameters": parameters, "id": id});
        self.ws.send(Message::text(msg.to_string())).unwrap();
    }

    /// The answer to request `id`: each parameter's value.
    fn answer(&self, id: &str) -> HashMap<String, f64> {
        let a = self
            .texts
            .iter()
            .find(|v| v["op"] == "parameterValues" && v["id"] == id)
            .unwrap_or_else(|| panic!("no answer to {id}: {:?}", self.texts));
        a["parameters"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| {
                (
                    p["name"].as_str().unwrap().to_string(),
                    p["value"].as_f64().unwrap(),
                )
            })
            .collect()
    }
}

/// What a run with live changes left: its summary, the viewer's messages, the recording.
struct Changed {
    stdout: String,
    viewer_texts: Vec<serde_json::Value>,
    set_answer: HashMap<String, f64>,
    refused_answer: HashMap<String, f64>,
    all_answer: HashMap<String, f64>,
}

/// `flexhil run --live` of `config` (the default scenario if `None`) for 6 s: 2 s after the
/// viewer subscribed it sets kp1 = 150 and f_d = 12 N, 1 s later asks for f_d = −5 N (refused).
fn run_with_changes(config: Option<&Path>, out: &Path, tag: &str) -> Changed {
    let d = domain(tag);
    let listen = format!("127.0.0.1:{}", free_port());
    let mut args = vec![
        "--duration",
        "6",
        "--no-rt",
        "--live",
        &listen,
        "--live-wait",
        "30",
    ];
    let config = config.map(|c| c.display().to_string());
    if let Some(c) = &config {
        args.extend(["--config", c]);
    }
    let run = spawn_run(&args, &d, out);
    let mut v = Viewer {
        ws: connect(&format!("ws://{listen}")),
        texts: Vec::new(),
    };
    // told of every change admitted (any viewer's), as the Parameters panel subscribes
    let updates = serde_json::json!({"op": "subscribeParameterUpdates", "parameterNames": ["reference.force_n"]});
    v.ws.send(Message::text(updates.to_string())).unwrap();
    v.read_for(Duration::from_secs(2));
    v.set(
        "set",
        &[
            ("reference.force_n", 12.0),
            ("controller.hybrid.kp_n_m_per_rad", 150.0),
        ],
    );
    v.read_for(Duration::from_secs(1));
    v.set("refused", &[("reference.force_n", -5.0)]);
    v.ws.send(Message::text(
        serde_json::json!({"op": "getParameters", "parameterNames": [], "id": "all"}).to_string(),
    ))
    .unwrap();
    v.read_for(Duration::from_secs(1));
    let o = run.wait_with_output().unwrap();
    v.read_for(Duration::from_millis(200));
    assert_completed(&o);
    Changed {
        stdout: String::from_utf8_lossy(&o.stdout).into_owned(),
        set_answer: v.answer("set"),
        refused_answer: v.answer("refused"),
        all_answer: v.answer("all"),
        viewer_texts: v.texts,
    }
}

/// The run's live-parameter events, and the telemetry with each answered sample's stamp.
fn recorded(
    out: &Path,
) -> (
    Vec<EventSample>,
    Vec<(u64, TelemetrySample)>,
    Vec<GroundTruthSample>,
) {
    let mcap = out.join("run.mcap");
    macro_rules! read {
        ($mcap:expr, $topic:expr) => {
            flexhil_runfolder::recording::read($mcap, $topic).unwrap()
        };
    }
    let events: Vec<EventSample> = read!(&mcap, "flexhil/events")
        .into_iter()
        .map(|(_, e)| e)
        .collect();
    let sensor: Vec<(u64, SensorSample)> = read!(&mcap, "flexhil/sensor");
    let stamp: HashMap<u64, u64> = sensor.iter().map(|(_, s)| (s.seq, s.t_mono_ns)).collect();
    let tel: Vec<(u64, TelemetrySample)> = read!(&mcap, "flexhil/telemetry")
        .into_iter()
        .map(|(_, t): (u64, TelemetrySample)| (stamp[&t.answers_seq], t))
        .collect();
    let truth = read!(&mcap, "flexhil/truth")
        .into_iter()
        .map(|(_, t): (u64, GroundTruthSample)| t)
        .collect();
    let params = events
        .into_iter()
        .filter(|e| {
            e.kind == EventKind::ParameterSet as u32 || e.kind == EventKind::ParameterRefused as u32
        })
        .collect();
    (params, tel, truth)
}

/// Everything the issue asks of a live change, on the run in `out`; the mean contact force
/// over the last second, N.
fn assert_changed_live(c: &Changed, out: &Path) -> f64 {
    let s = &c.stdout;
    eprintln!("{s}");
    // the viewer: the admitted changes echoed, the refused one unchanged with its reason
    assert_eq!(
        c.set_answer["reference.force_n"], 12.0,
        "{:?}",
        c.viewer_texts
    );
    assert_eq!(c.set_answer["controller.hybrid.kp_n_m_per_rad"], 150.0);
    assert_eq!(
        c.refused_answer["reference.force_n"], 12.0,
        "refused: unchanged"
    );
    assert_eq!(
        c.all_answer.len(),
        6,
        "the rnn law's live parameters: {:?}",
        c.all_answer
    );
    let update = c
        .viewer_texts
        .iter()
        .find(|v| v["op"] == "parameterValues" && v.get("id").is_none());
    let update = update.unwrap_or_else(|| panic!("no update: {:?}", c.viewer_texts));
    assert_eq!(
        update["parameters"][0]["name"], "reference.force_n",
        "{update}"
    );
    assert_eq!(update["parameters"][0]["value"], 12.0, "{update}");
    let reason = "reference.force_n = -5.0: allowed: a finite number >= 0";
    assert!(
        c.viewer_texts.iter().any(|v| v["op"] == "status"
            && v["level"] == 2
            && v["message"].as_str().is_some_and(|m| m.contains(reason))),
        "{:?}",
        c.viewer_texts
    );
    // the recording: two changes applied by the controller, one refusal by the live view
    let (events, tel, truth) = recorded(out);
    let set: Vec<&EventSample> = events
        .iter()
        .filter(|e| e.kind == EventKind::ParameterSet as u32)
        .collect();
    assert_eq!(set.len(), 2, "{events:?}");
    assert!(set.iter().all(|e| e.source == Source::Controller as u32));
    let f_set = set
        .iter()
        .find(|e| e.code == parameter::FORCE_SETPOINT)
        .unwrap();
    assert_eq!(f_set.value, 12.0);
    let kp_set = set.iter().find(|e| e.code == parameter::KP).unwrap();
    // one request, two samples: the same tick, or the next on a loaded machine
    assert_eq!(kp_set.value, 150.0);
    assert!(
        kp_set.t_mono_ns.abs_diff(f_set.t_mono_ns) <= 1_500_000,
        "one tick or the next: {kp_set:?} {f_set:?}"
    );
    let refused: Vec<&EventSample> = events
        .iter()
        .filter(|e| e.kind == EventKind::ParameterRefused as u32)
        .collect();
    assert_eq!(refused.len(), 1, "{events:?}");
    assert_eq!(
        (refused[0].source, refused[0].code, refused[0].value),
        (Source::Monitor as u32, parameter::FORCE_SETPOINT, -5.0)
    );
    // the telemetry: f_d 10 N up to the applied tick, 12 N from it on, never −5
    let at = tel
        .iter()
        .position(|(stamp, _)| *stamp == f_set.t_mono_ns)
        .expect("the telemetry of the applied tick");
    assert!(at > 0 && tel[..at].iter().all(|(_, t)| t.force_desired_n == 10.0));
    assert!(tel[at..].iter().all(|(_, t)| t.force_desired_n == 12.0));
    // the summary says each, in the run's time
    let run = flexhil_runfolder::Run::open(out).unwrap();
    let (f_t, kp_t) = (run.time_s(f_set.t_mono_ns), run.time_s(kp_set.t_mono_ns));
    for line in [
        format!("at {f_t:.3} s the force set-point was set to 12 N"),
        format!("at {kp_t:.3} s the position gain kp1 was set to 150 N·m/rad"),
        format!("the force set-point of -5 N was refused: {reason}"),
    ] {
        assert!(s.contains(&line), "{line} not in:\n{s}");
    }
    let ctl = report(out, "timing-controller.json");
    assert_eq!(counter(&ctl, "parameters_applied"), 2);
    assert_eq!(counter(&ctl, "parameters_outside_run"), 0);
    // replay: bit for bit, the changes re-applied at their tick
    let r = flexhil(&["replay", out.to_str().unwrap()]);
    let said = String::from_utf8_lossy(&r.stdout);
    eprintln!("{said}");
    assert!(
        r.status.success(),
        "{said}{}",
        String::from_utf8_lossy(&r.stderr)
    );
    assert!(
        said.contains("commands reproduced bit for bit")
            && said.contains("2 live parameter changes re-applied at their ticks"),
        "{said}"
    );
    let last = truth.last().unwrap().t_s;
    let tail: Vec<f64> = truth
        .iter()
        .filter(|t| t.t_s > last - 1.0)
        .map(|t| t.contact_force_n)
        .collect();
    tail.iter().sum::<f64>() / tail.len() as f64
}

#[test]
fn a_viewer_changes_a_gain_and_the_set_point_live_recorded_summarised_and_replayed() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let c = run_with_changes(None, &out, "params");
    let f = assert_changed_live(&c, &out);
    eprintln!("mean contact force over the last second: {f:.4} N");
    assert!((f - 12.0).abs() < 0.1, "the set-point step settles: {f}");
    // the figures judge the force against the set-point of the moment: 12 N after the change
    // (against the scenario's 10 N the band would reach −2 N)
    let band = report(&out, "figures.json")["force_error_band_n"].clone();
    let band: Vec<f64> = band
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert!(band[0] > -0.2 && band[1] < 0.2, "force error band {band:?}");
    // the report lists each change, applied or refused, in the run's time
    let r = flexhil(&["report", out.to_str().unwrap()]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    let section = md
        .split("## Live parameter changes")
        .nth(1)
        .and_then(|r| r.split("\n## ").next())
        .unwrap_or_else(|| panic!("no section of the changes: {md}"));
    eprintln!("{section}");
    assert!(
        section.contains("the force set-point was set to 12 N"),
        "{section}"
    );
    assert!(section.contains("was refused: "), "{section}");
}

#[test]
fn the_set_point_step_settles_on_a_compliant_wall_with_noisy_quantised_sensors() {
    let dir = tempfile::tempdir().unwrap();
    let config = default_scenario_with(
        dir.path(),
        &[
            ("model = \"rigid\"", "model = \"compliant\""),
            (
                "angle_rad = { noise_std = 0.0, bias = 0.0, quantum = 0.0 }",
                "angle_rad = { noise_std = 0.0, bias = 0.0, quantum = 9.587e-5 }",
            ),
            (
                "velocity_rad_per_s = { noise_std = 0.0,",
                "velocity_rad_per_s = { noise_std = 1e-3,",
            ),
            (
                "force_n = { noise_std = 0.0,",
                "force_n = { noise_std = 0.05,",
            ),
        ],
    );
    let out = dir.path().join("run");
    let c = run_with_changes(Some(&config), &out, "paramsw");
    let f = assert_changed_live(&c, &out);
    eprintln!("compliant wall, noisy sensors: mean contact force over the last second {f:.4} N");
    assert!((f - 12.0).abs() < 0.5, "the set-point step settles: {f}");
}

/// A controller restarted after a change (`[hil.restart]`) is sent every value admitted so
/// far: the new one applies them too, and the run keeps the viewer's set-point.
#[test]
fn a_restarted_controller_gets_the_changes_made_before_it() {
    let dir = tempfile::tempdir().unwrap();
    let config = default_scenario_with(
        dir.path(),
        &[("\ncontroller = false", "\ncontroller = true")],
    );
    let out = dir.path().join("run");
    let d = domain("paramsr");
    let listen = format!("127.0.0.1:{}", free_port());
    let c = config.display().to_string();
    let args = [
        "--duration",
        "6",
        "--no-rt",
        "--live",
        &listen,
        "--live-wait",
        "30",
        "--config",
        &c,
    ];
    let run = spawn_run(&args, &d, &out);
    let mut v = Viewer {
        ws: connect(&format!("ws://{listen}")),
        texts: Vec::new(),
    };
    v.read_for(Duration::from_secs(2));
    v.set("set", &[("reference.force_n", 12.0)]);
    v.read_for(Duration::from_secs(1));
    signal(child_pid(&d, "controller"), libc::SIGKILL);
    v.read_for(Duration::from_secs(1));
    let o = run.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    eprintln!("{stdout}");
    assert_completed(&o);
    assert!(stdout.contains("was restarted"), "{stdout}");
    let (events, tel, truth) = recorded(&out);
    let set: Vec<&EventSample> = events
        .iter()
        .filter(|e| e.kind == EventKind::ParameterSet as u32)
        .collect();
    assert_eq!(set.len(), 2, "one per controller: {events:?}");
    assert!(set
        .iter()
        .all(|e| e.code == parameter::FORCE_SETPOINT && e.value == 12.0));
    assert!(tel.last().is_some_and(|(_, t)| t.force_desired_n == 12.0));
    let last = truth.last().unwrap();
    assert!(
        (last.contact_force_n - 12.0).abs() < 0.5,
        "{}",
        last.contact_force_n
    );
}

/// `flexhil sim --set-at`: the same change offline, at its tick; a refused one exits 2 with
/// the live view's reason.
#[test]
fn the_offline_run_takes_the_same_changes_at_their_tick() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("ticks.csv");
    let config = default_scenario_with(
        dir.path(),
        &[
            ("model = \"rigid\"", "model = \"compliant\""),
            (
                "force_n = { noise_std = 0.0,",
                "force_n = { noise_std = 0.05,",
            ),
        ],
    );
    let o = flexhil(&[
        "sim",
        "--config",
        config.to_str().unwrap(),
        "--duration",
        "3",
        "--set-at",
        "1:reference.force_n=12",
        "--csv",
        csv.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        stdout.contains("live parameters:\n  at 1.000 s the force set-point was set to 12 N"),
        "{stdout}"
    );
    let mut r = csv::Reader::from_path(&csv).unwrap();
    let col = r
        .headers()
        .unwrap()
        .iter()
        .position(|h| h == "contact_force")
        .unwrap();
    let rows: Vec<(f64, f64)> = r
        .records()
        .map(|x| {
            let x = x.unwrap();
            (x[0].parse().unwrap(), x[col].parse().unwrap())
        })
        .collect();
    let band = |from: f64, to: f64| {
        rows.iter()
            .filter(|(t, _)| *t >= from && *t < to)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), (_, f)| {
                (a.min(*f), b.max(*f))
            })
    };
    let (lo, hi) = band(0.5, 1.0);
    assert!(lo > 9.8 && hi < 10.2, "before the change: [{lo}, {hi}]");
    let (lo, hi) = band(1.5, 3.0);
    assert!(
        lo > 11.8 && hi < 12.2,
        "after it, on the compliant wall: [{lo}, {hi}]"
    );
    let bad = flexhil(&[
        "sim",
        "--duration",
        "2",
        "--set-at",
        "1:reference.force_n=-5",
    ]);
    assert_eq!(bad.status.code(), Some(2));
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(
        err.contains("--set-at 1:reference.force_n=-5: reference.force_n = -5.0: allowed: a finite number >= 0"),
        "{err}"
    );
}
