//! Live parameters as a control engineer new to the project uses them, from the README alone:
//! `tests/node/live_parameters_client.mjs`, on the Foxglove protocol's own client class
//! (`@foxglove/ws-protocol`'s `FoxgloveClient`, public API only), lists the parameters of
//! `flexhil run --live --live-wait`, follows their updates, sets the force set-point and the
//! position gain in range, then a force set-point out of range, then one request holding an
//! admitted and a refused value. Checked from the run's own outputs: what the server answered,
//! the summary's lines, the `ParameterSet`/`ParameterRefused` events in `run.mcap`, the step of
//! the force set-point in the controller's telemetry at the tick the event names, and
//! `flexhil replay` bit for bit.

use crate::common::*;
use flexhil_wire::{EventKind, EventSample, SensorSample, TelemetrySample};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

fn stranger_client() -> Option<PathBuf> {
    node_script("live_parameters_client.mjs")
}

const FORCE: &str = "reference.force_n";
const KP: &str = "controller.hybrid.kp_n_m_per_rad";
const KD: &str = "controller.hybrid.kd_n_m_s_per_rad";
const REFUSED_5: &str = "refused: reference.force_n = -5.0: allowed: a finite number >= 0";
const REFUSED_1: &str = "refused: reference.force_n = -1.0: allowed: a finite number >= 0";

/// A run of `duration_s` with the live view waiting for the client, and the client's steps
/// (`AFTER_S:NAME=VALUE,...`): the run's output and the client's JSON lines.
fn run_with_client(
    tag: &str,
    out: &Path,
    duration_s: &str,
    steps: &[&str],
) -> (Output, Vec<Value>) {
    let client = stranger_client().expect("checked by the caller");
    let d = domain(tag);
    let listen = format!("127.0.0.1:{}", free_port());
    let run = spawn_run(
        &[
            "--duration",
            duration_s,
            "--no-rt",
            "--live",
            &listen,
            "--live-wait",
            "30",
        ],
        &d,
        out,
    );
    let viewer = Command::new("node")
        .arg(&client)
        .args([&format!("ws://{listen}"), "90"])
        .args(steps)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let o = run.wait_with_output().unwrap();
    let v = viewer.wait_with_output().unwrap();
    let text = String::from_utf8_lossy(&v.stdout);
    eprintln!("client:\n{text}{}", String::from_utf8_lossy(&v.stderr));
    let lines: Vec<Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}: {l}")))
        .collect();
    assert!(shm_files(&d).is_empty(), "domain {d} left shared memory");
    (o, lines)
}

/// The client's lines of `event` whose `id` is `id` (`Value::Null`: updates, statuses).
fn answers<'a>(lines: &'a [Value], event: &str, id: &Value) -> Vec<&'a Value> {
    lines
        .iter()
        .filter(|l| l["event"] == event && &l["id"] == id)
        .collect()
}

/// `name`'s value in a `parameterValues` answer.
fn value_of(answer: &Value, name: &str) -> Option<f64> {
    answer["parameters"]
        .as_array()?
        .iter()
        .find(|p| p["name"] == name)
        .and_then(|p| p["value"].as_f64())
}

/// The run's `t` (s) of the summary line under "live parameters:" that ends with `tail`.
fn summary_time(stdout: &str, tail: &str) -> f64 {
    let line = stdout
        .lines()
        .skip_while(|l| *l != "live parameters:")
        .find(|l| l.ends_with(tail))
        .unwrap_or_else(|| panic!("no summary line ending `{tail}`:\n{stdout}"));
    let t = line.trim().strip_prefix("at ").unwrap().split(" s ").next();
    t.unwrap().parse().unwrap()
}

/// The client's view of the run's clock when it sent request `id`.
fn sent_at(lines: &[Value], id: &str) -> f64 {
    let sent = answers(lines, "sent", &Value::from(id));
    sent[0]["t_s"]
        .as_f64()
        .expect("the client had seen samples")
}

#[test]
fn a_stranger_sets_the_force_set_point_and_a_gain_live_and_an_out_of_range_value_is_refused() {
    if stranger_client().is_none() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let steps = [
        "1:reference.force_n=12,controller.hybrid.kp_n_m_per_rad=150",
        "1.5:reference.force_n=-5",
        "2:controller.hybrid.kd_n_m_s_per_rad=25,reference.force_n=-1",
    ];
    let (o, lines) = run_with_client("pstr", &out, "5", &steps);
    assert_completed(&o);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(
        lines.last().unwrap()["reason"],
        "server closed",
        "{lines:?}"
    );
    assert_server_answers(&lines);
    let times = assert_summary(&stdout, &lines);
    assert_recorded(&out, times);
    let r = flexhil(&["replay", out.to_str().unwrap()]);
    let replay = String::from_utf8_lossy(&r.stdout);
    eprintln!("{replay}");
    assert_eq!(r.status.code(), Some(0), "{replay}");
    assert!(
        replay.contains("commands reproduced bit for bit")
            && replay.contains("3 live parameter changes re-applied at their ticks"),
        "{replay}"
    );
}

/// What the protocol's client heard: the capabilities, the list with the scenario's values,
/// the admitted values echoed and pushed to the subscription, the refusals as error statuses
/// with their reason, the refused parameter still at its last admitted value.
fn assert_server_answers(lines: &[Value]) {
    let info = &answers(lines, "serverInfo", &Value::Null)[0];
    let caps = info["capabilities"].as_array().unwrap();
    assert!(caps.contains(&"parameters".into()), "{info}");
    assert!(caps.contains(&"parametersSubscribe".into()), "{info}");
    // the rnn law of config/default.toml: its values, and no ki1 (pid only)
    let list = answers(lines, "parameterValues", &"list".into());
    let list = list.first().expect("an answer to getParameters([])");
    let expected = [
        (KP, 100.0),
        (KD, 20.0),
        ("controller.hybrid.force_gain", 0.0),
        ("controller.hybrid.force_integral_per_s", 20.0),
        (FORCE, 10.0),
        ("reference.amplitude_rad", 0.3),
    ];
    assert_eq!(
        list["parameters"].as_array().unwrap().len(),
        expected.len(),
        "{list}"
    );
    for (name, v) in expected {
        assert_eq!(value_of(list, name), Some(v), "{name} in {list}");
    }
    let set = answers(lines, "parameterValues", &"step-1".into())[0];
    assert_eq!(value_of(set, FORCE), Some(12.0), "{set}");
    assert_eq!(value_of(set, KP), Some(150.0), "{set}");
    // the subscription's updates (no id): each admitted value, and never a refused one
    let updates = answers(lines, "parameterValues", &Value::Null);
    for (name, v) in [(FORCE, 12.0), (KP, 150.0), (KD, 25.0)] {
        assert!(
            updates.iter().any(|u| value_of(u, name) == Some(v)),
            "no update of {name} to {v}: {updates:?}"
        );
    }
    assert!(
        !updates
            .iter()
            .any(|u| matches!(value_of(u, FORCE), Some(f) if f < 0.0)),
        "{updates:?}"
    );
    let statuses: Vec<&str> = answers(lines, "status", &Value::Null)
        .iter()
        .inspect(|s| assert_eq!(s["level"], 2, "an error status: {s}"))
        .map(|s| s["message"].as_str().unwrap())
        .collect();
    assert_eq!(statuses, [REFUSED_5, REFUSED_1], "{lines:?}");
    for id in ["after-2", "after-3"] {
        let after = answers(lines, "parameterValues", &id.into())[0];
        assert_eq!(
            value_of(after, FORCE),
            Some(12.0),
            "refused: unchanged: {after}"
        );
    }
    // one request, one admitted value and one refused: each parameter is judged on its own
    let mixed = answers(lines, "parameterValues", &"after-3".into())[0];
    assert_eq!(value_of(mixed, KD), Some(25.0), "{mixed}");
}

/// The summary's line for each change, each at or after the moment the client asked for it
/// (the run's clock as its samples showed it) and within a generous 2 s of it (a loaded
/// 2-core machine). Returns the times of (force 12, kp 150, kd 25, refusal -5, refusal -1).
fn assert_summary(stdout: &str, lines: &[Value]) -> [f64; 5] {
    let t = [
        summary_time(stdout, "the force set-point was set to 12 N"),
        summary_time(stdout, "the position gain kp1 was set to 150 N·m/rad"),
        summary_time(stdout, "the rate gain kd1 was set to 25 N·m·s/rad"),
        summary_time(
            stdout,
            &format!("the force set-point of -5 N was {REFUSED_5}"),
        ),
        summary_time(
            stdout,
            &format!("the force set-point of -1 N was {REFUSED_1}"),
        ),
    ];
    let asked = [
        sent_at(lines, "step-1"),
        sent_at(lines, "step-1"),
        sent_at(lines, "step-3"),
        sent_at(lines, "step-2"),
        sent_at(lines, "step-3"),
    ];
    for (t, asked) in t.iter().zip(asked) {
        assert!(
            *t >= asked && *t < asked + 2.0,
            "at {t} s, asked at {asked} s:\n{stdout}"
        );
    }
    // each value of a request is a sample of its own: one tick apart at most (a loaded
    // machine can run the controller's tick between the live view's two sends)
    assert!(
        (t[0] - t[1]).abs() <= 0.0015,
        "one request, one tick or the next:\n{stdout}"
    );
    t
}

/// Every sample of `topic` in `mcap` (a macro: the test crate does not name serde's traits).
macro_rules! read {
    ($mcap:expr, $topic:expr) => {
        flexhil_runfolder::recording::read($mcap, $topic)
            .unwrap()
            .into_iter()
            .map(|(_, s)| s)
            .collect()
    };
}

/// `run.mcap`: one `ParameterSet` per admitted value and one `ParameterRefused` per refused
/// one, each at the summary's time (the run's `t` as the sensor samples' `t_s` count it); the
/// controller's telemetry shows the set-point step from 10 to 12 N first in its answer to the
/// sensor sample the event is stamped with.
fn assert_recorded(out: &Path, times: [f64; 5]) {
    let mcap = out.join("run.mcap");
    let events: Vec<EventSample> = read!(&mcap, "flexhil/events");
    let sensor: Vec<SensorSample> = read!(&mcap, "flexhil/sensor");
    // t = 0 as the samples' t_s say (the Activated event is stamped when it is published)
    let last = sensor.last().expect("sensor samples");
    let t0_ns = last.t_mono_ns as f64 - last.t_s * 1e9;
    let of = |kind: EventKind| -> Vec<(u32, f64, f64)> {
        events
            .iter()
            .filter(|e| e.kind == kind as u32)
            .map(|e| (e.code, e.value, (e.t_mono_ns as f64 - t0_ns) * 1e-9))
            .collect()
    };
    // codes as the events' schema names them: 1 kp1, 2 kd1, 6 the force set-point
    let set = of(EventKind::ParameterSet);
    let refused = of(EventKind::ParameterRefused);
    let codes = |v: &[(u32, f64, f64)]| v.iter().map(|e| (e.0, e.1)).collect::<Vec<_>>();
    assert_eq!(codes(&set), [(6, 12.0), (1, 150.0), (2, 25.0)], "{set:?}");
    assert_eq!(codes(&refused), [(6, -5.0), (6, -1.0)], "{refused:?}");
    let recorded = [set[0].2, set[1].2, set[2].2, refused[0].2, refused[1].2];
    for (summary, event) in times.iter().zip(recorded) {
        // the summary rounds to the ms
        assert!(
            (summary - event).abs() <= 0.000_501,
            "summary {summary} s, event {event} s"
        );
    }
    let stamp = events
        .iter()
        .find(|e| e.kind == EventKind::ParameterSet as u32)
        .unwrap()
        .t_mono_ns;
    let telemetry: Vec<TelemetrySample> = read!(&mcap, "flexhil/telemetry");
    assert_set_point_step(&telemetry, &sensor, stamp);
}

/// The telemetry's `f_d` is 10 N, then 12 N from its answer to the sensor sample stamped
/// `stamp_ns` (the `ParameterSet` event's stamp) to the end.
fn assert_set_point_step(telemetry: &[TelemetrySample], sensor: &[SensorSample], stamp_ns: u64) {
    let first = telemetry
        .iter()
        .position(|s| s.force_desired_n == 12.0)
        .expect("telemetry with f_d = 12 N");
    assert!(first > 0 && telemetry[..first].iter().all(|s| s.force_desired_n == 10.0));
    assert!(telemetry[first..].iter().all(|s| s.force_desired_n == 12.0));
    let answered = sensor
        .iter()
        .find(|s| s.seq == telemetry[first].answers_seq)
        .expect("the sensor sample answered");
    assert_eq!(
        answered.t_mono_ns, stamp_ns,
        "the event names the first tick with 12 N"
    );
}

/// What a stranger also types into the Parameters panel: a name that is no live parameter, a
/// number typed as text, and the protocol's empty value (`null`, "unset"). Each is refused
/// (nothing changes), and the viewer and the summary should each say what was refused and
/// why in plain words. The summary recomputes its reason from the recorded event's code and
/// value, which cannot hold a name or a text value: it says "a change of a parameter the run
/// does not take was refused (live parameters: …)" without the name sent, and "a change of
/// the force set-point was refused: its value was not a number" without the text; `null` is
/// answered in the SDK's parser's words ("data did not match any variant of untagged enum
/// ParameterValue") and not listed.
#[test]
#[ignore = "limit: the recorded event holds no name or text, so the summary does not quote what was sent; null gets the SDK's parser error"]
fn a_refused_name_or_text_value_is_named_with_its_reason_in_the_summary() {
    if stranger_client().is_none() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let steps = [
        "1:no.such.key=1",
        "1.5:reference.force_n=\"12\"",
        "2:reference.force_n=null",
    ];
    let (o, lines) = run_with_client("pstd", &out, "4", &steps);
    assert_completed(&o);
    let stdout = String::from_utf8_lossy(&o.stdout);
    let statuses: Vec<&str> = answers(&lines, "status", &Value::Null)
        .iter()
        .map(|s| s["message"].as_str().unwrap())
        .collect();
    assert_eq!(statuses.len(), 3, "{statuses:?}");
    assert!(statuses[0].starts_with("refused: no.such.key is no live parameter"));
    assert_eq!(
        statuses[1],
        "refused: reference.force_n: allowed: a number, in N"
    );
    assert!(
        statuses[2].starts_with("refused: reference.force_n"),
        "plain words for null: {}",
        statuses[2]
    );
    for id in ["after-2", "after-3"] {
        let after = answers(&lines, "parameterValues", &id.into());
        assert_eq!(
            value_of(after[0], FORCE),
            Some(10.0),
            "unchanged: {after:?}"
        );
    }
    let listed: Vec<&str> = stdout
        .lines()
        .skip_while(|l| *l != "live parameters:")
        .skip(1)
        .take_while(|l| l.starts_with("  at "))
        .collect();
    assert_eq!(listed.len(), 3, "{stdout}");
    assert!(listed[0].contains("no.such.key") && listed[0].contains("is no live parameter"));
    assert!(
        !listed[1].contains("of 0 N") && listed[1].contains("allowed: a number, in N"),
        "{}",
        listed[1]
    );
}

/// The ground-truth column of `report.md`'s row `label` (the third cell).
fn report_figure(report: &str, label: &str) -> f64 {
    let row = report
        .lines()
        .find(|l| l.starts_with(&format!("| {label} |")))
        .unwrap_or_else(|| panic!("no row `{label}`:\n{report}"));
    row.split('|').nth(3).unwrap().trim().parse().unwrap()
}

/// `flexhil report` on a run whose force set-point was raised live from 10 to 12 N judges
/// the ground truth's force against the set-point of the moment, as the run's summary does
/// (against the scenario's 10 N it would read a force error of −2 N and an overshoot of 2 N
/// on an arm that holds 12 N), and says the change.
#[test]
fn the_report_judges_the_force_against_the_live_set_point() {
    if stranger_client().is_none() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let (o, _) = run_with_client("pstrep", &out, "4", &["0.5:reference.force_n=12"]);
    assert_completed(&o);
    let summary = String::from_utf8_lossy(&o.stdout);
    assert!(
        summary.contains("the force set-point was set to 12 N"),
        "{summary}"
    );
    let folder = out.to_str().unwrap();
    let r = flexhil(&["report", folder, "--out", folder]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    for label in [
        "force error f_d − f_n, min (N)",
        "force error f_d − f_n, max (N)",
        "force overshoot max(f_n − f_d) (N)",
    ] {
        let v = report_figure(&report, label);
        assert!(
            v.abs() < 0.5,
            "{label}: {v} N against the set-point of the moment"
        );
    }
    assert!(report.contains("12 N"), "the live change is said: {report}");
}
