//! [`Host::cycle`] against the contract's table of cycles (`crates/driver/tests/cycle_table.json`,
//! which the Python driver's test reads too): each row brings a host on its own iceoryx2
//! domain into a state by the cycles its state names, runs one more cycle with the row's
//! commands, drive and request, and compares what that cycle published, called and sent with
//! the row. Every row is checked and every disagreement named before the test fails.

use super::*;
use serde_json::Value;
use std::collections::BTreeMap;

const TABLE: &str = include_str!("../../tests/cycle_table.json");

/// `DeadlineMiss` → `DEADLINE_MISS`: the contract's (the C header's) spelling of a name.
fn snake(debug: impl std::fmt::Debug) -> String {
    let mut out = String::new();
    for (i, c) in format!("{debug:?}").chars().enumerate() {
        if c.is_ascii_uppercase() && i > 0 {
            out.push('_');
        }
        out.push(c.to_ascii_uppercase());
    }
    out
}

const BITS: [(&str, u32); 7] = [
    ("NON_FINITE_TORQUE", status::NON_FINITE_TORQUE),
    ("TORQUE_SATURATED", status::TORQUE_SATURATED),
    ("CONTACT_PULLING", status::CONTACT_PULLING),
    ("NUMERICAL_FAULT", status::NUMERICAL_FAULT),
    ("SAFE_ACTION", status::SAFE_ACTION),
    ("COMMAND_HELD", status::COMMAND_HELD),
    ("COMMAND_REFUSED", status::COMMAND_REFUSED),
];

fn bits_of(names: &[Value]) -> u32 {
    names
        .iter()
        .map(|n| {
            let n = n.as_str().unwrap();
            BITS.iter()
                .find(|b| b.0 == n)
                .unwrap_or_else(|| panic!("bit {n}"))
                .1
        })
        .fold(0, |a, b| a | b)
}

/// A drive that does what the row's `drive` says, and writes down each call.
struct Fake {
    behaviour: String,
    reads: u64,
    /// The `n` of the last reading that was good (plausible, no fault).
    last_good: u64,
    injected: Option<Fault>,
    calls: Vec<String>,
}

const ENCODER: Fault = Fault {
    code: FaultCode::Encoder,
    detail: 0x7305,
};

impl Drive for Fake {
    type Error = std::io::Error;
    fn name(&self) -> &'static str {
        "table"
    }
    fn activate(&mut self) -> Result<(), Self::Error> {
        self.calls.push("activate".into());
        match self.behaviour.as_str() {
            "refuses_activation" => Err(std::io::Error::other("refused")),
            _ => Ok(()),
        }
    }
    fn write(&mut self, tau: [f64; 2], outcome: CommandOutcome) -> Result<(), Fault> {
        let o = snake(outcome);
        self.calls.push(format!("write {} {} {o}", tau[0], tau[1]));
        match self.behaviour.as_str() {
            "write_fault" => Err(Fault {
                code: FaultCode::Overcurrent,
                detail: 0x2310,
            }),
            _ => Ok(()),
        }
    }
    fn hold(&mut self) {
        self.calls.push("hold".into());
    }
    fn read(&mut self) -> Result<Measurement, Fault> {
        self.calls.push("read".into());
        self.reads += 1;
        let n = self.reads as f64;
        let mut m = Measurement {
            theta_rad: [n, -n],
            ..Measurement::default()
        };
        match self.behaviour.as_str() {
            "read_fault" => return Err(ENCODER),
            "non_finite" => m.theta_rad[0] = f64::NAN,
            "implausible" => m.theta_rad[0] = 1e4,
            "saturating" | "write_fault" => m.status = status::TORQUE_SATURATED,
            "rogue_bits" => m.status = status::TORQUE_SATURATED | status::SAFE_ACTION | 1 << 9,
            "numerical_bit" => m.status = status::NUMERICAL_FAULT,
            _ => {}
        }
        if let Some(f) = self.injected.take() {
            return Err(Fault {
                code: f.code,
                detail: 0x7305,
            });
        }
        if m.plausible() {
            self.last_good = self.reads;
        }
        Ok(m)
    }
    fn safe_stop(&mut self) {
        self.calls.push("safe_stop".into());
    }
    fn reset_fault(&mut self) -> Result<(), Fault> {
        self.calls.push("reset_fault".into());
        match self.behaviour.as_str() {
            "reset_fails" => Err(ENCODER),
            _ => Ok(()),
        }
    }
    fn inject_fault(&mut self, f: Fault) -> bool {
        // a drive that cannot inject has no such call (the trait's default, a C driver's NULL)
        match self.behaviour.as_str() {
            "injects" | "breaks_promise" => {
                self.calls.push(format!("inject {}", snake(f.code)));
                if self.behaviour == "injects" {
                    self.injected = Some(f);
                }
                true
            }
            _ => false,
        }
    }
}

/// One host on its own domain with a test's controller, a second publisher, an operator and
/// an ear on the events.
struct Bench {
    domain: String,
    host: Host,
    ports: HostPorts,
    drive: Fake,
    controller: Publisher<Ipc, TorqueCommandSample, ()>,
    other: Publisher<Ipc, TorqueCommandSample, ()>,
    operator: Events,
    ear: Subscriber<Ipc, EventSample, ()>,
    _node: Node<Ipc>,
    period_ns: u64,
    torque: BTreeMap<String, [f64; 2]>,
    /// A process this test does not descend from: the launcher of "a run it is not part of".
    stranger: u32,
}

/// What one cycle did.
struct Seen {
    sample: Option<SensorSample>,
    calls: Vec<String>,
    events: Vec<(String, u32, f64)>,
    counters: BTreeMap<String, u64>,
}

fn counters(host: &Host, names: &[Value]) -> BTreeMap<String, u64> {
    let r = host.report("table");
    names
        .iter()
        .map(|n| {
            let n = n.as_str().unwrap();
            let v = match n {
                "deadline_misses" => r.deadline_misses,
                "skipped_ticks" => r.skipped_ticks,
                _ => r.counter(n),
            };
            (n.to_string(), v)
        })
        .collect()
}

fn options(table: &Value, row: &Value) -> DriverOptions {
    let mut o = table["options"].as_object().unwrap().clone();
    if let Some(own) = row.get("options").and_then(Value::as_object) {
        o.extend(own.clone());
    }
    DriverOptions {
        domain: String::new(),
        period_ns: o["period_ns"].as_u64().unwrap(),
        policy: DeadlinePolicy {
            hold_ticks: o["hold_ticks"].as_u64().unwrap() as u32,
            safe_action: serde_json::from_value(o["safe_action"].clone()).unwrap(),
        },
        activation_ticks: o["activation_ticks"].as_u64().unwrap() as u32,
        duration_s: None,
        out: None,
        stop: Arc::new(AtomicBool::new(false)),
        test_faults: o["test_faults"].as_bool().unwrap(),
        hearing: Hearing::Anyone,
        rt_refused_errno: Vec::new(),
        rt_granted: None,
    }
}

/// The commands of the kind `kind` answering `exp` (the table's "commands"), each with
/// whether the second publisher sends it.
fn commands(
    kind: &str,
    exp: Option<u64>,
    tau: [f64; 2],
    rogue: [f64; 2],
) -> Vec<(bool, TorqueCommandSample)> {
    let cmd = |answers: i64, tau_n_m: [f64; 2]| {
        let e = exp.expect("a command answers a published sample") as i64;
        TorqueCommandSample {
            version: WIRE_VERSION,
            answers_seq: (e + answers) as u64,
            tau_n_m,
            ..Default::default()
        }
    };
    match kind {
        "absent" => vec![],
        "on_time" | "outside" => vec![(false, cmd(0, tau))],
        "stale" => vec![(false, cmd(-1, tau))],
        "future" => vec![(false, cmd(1, tau))],
        "duplicate" => vec![(false, cmd(0, tau)), (false, cmd(0, rogue))],
        "nan" => vec![(false, cmd(0, [f64::NAN, 0.0]))],
        "inf" => vec![(false, cmd(0, [0.0, f64::INFINITY]))],
        "version" => vec![(
            false,
            TorqueCommandSample {
                version: 2,
                ..cmd(0, tau)
            },
        )],
        "foreign" => vec![(true, cmd(0, tau))],
        "foreign_nan" => vec![(true, cmd(0, [f64::NAN, 0.0]))],
        "foreign_first" => vec![(true, cmd(0, rogue)), (false, cmd(0, tau))],
        k => panic!("command {k}"),
    }
}

/// The event a step's `request` sends: kind and code.
fn request(name: Option<&str>) -> Option<(EventKind, u32)> {
    Some(match name? {
        "reset" => (EventKind::ResetRequest, 0),
        "reset_encoder" => (EventKind::ResetRequest, FaultCode::Encoder as u32),
        "reset_other" => (EventKind::ResetRequest, FaultCode::Overcurrent as u32),
        "inject_encoder" => (EventKind::InjectFault, FaultCode::Encoder as u32),
        "inject_bad" => (EventKind::InjectFault, 11),
        "describe" => (EventKind::DescribeRequest, 0),
        r => panic!("request {r}"),
    })
}

impl Bench {
    fn new(table: &Value, row: &Value, domain: String, stranger: u32) -> Bench {
        let mut o = options(table, row);
        o.domain = domain.clone();
        let node = ports::node(&domain, "table-test").unwrap();
        let torque = table["torque"]
            .as_object()
            .unwrap()
            .iter()
            .map(|(k, v)| (k.clone(), serde_json::from_value(v.clone()).unwrap()))
            .collect();
        Bench {
            host: Host::new(&o),
            ports: HostPorts::open(&domain, "table", false).unwrap(),
            drive: Fake {
                behaviour: "normal".into(),
                reads: 0,
                last_good: 0,
                injected: None,
                calls: Vec::new(),
            },
            controller: ports::publisher(&node, service::COMMAND).unwrap(),
            other: ports::publisher(&node, service::COMMAND).unwrap(),
            operator: Events::new(&node, Source::Launcher).unwrap(),
            ear: ports::subscriber(&node, service::EVENTS, 256).unwrap(),
            _node: node,
            period_ns: o.period_ns,
            torque,
            stranger,
            domain,
        }
    }

    /// Send the step's commands (answering the last sample) and request.
    fn send(&mut self, step: &Value, tau: [f64; 2]) {
        let kind = step
            .get("command")
            .and_then(Value::as_str)
            .unwrap_or("absent");
        let (exp, rogue) = (self.host.expected, self.torque["rogue"]);
        for (other, c) in commands(kind, exp, tau, rogue) {
            let p = if other { &self.other } else { &self.controller };
            ports::send(p, c).unwrap();
        }
        if let Some((kind, code)) = request(step.get("request").and_then(Value::as_str)) {
            self.operator.emit(kind, code, 0.0);
        }
        // "outside": this cycle's commands come from a process the run did not start
        self.host.st.peers = Peers::new(if kind == "outside" {
            Hearing::Run {
                launcher_pid: self.stranger,
            }
        } else {
            Hearing::Anyone
        });
    }

    /// One cycle of `step`: what it published, called, sent and counted.
    fn cycle(&mut self, step: &Value, tau: [f64; 2], names: &[Value]) -> Seen {
        self.send(step, tau);
        self.drive.behaviour = step
            .get("drive")
            .and_then(Value::as_str)
            .unwrap_or("normal")
            .into();
        let late = step
            .get("wake_late_periods")
            .and_then(Value::as_f64)
            .unwrap_or(0.0);
        let before = counters(&self.host, names);
        while let Ok(Some(_)) = self.ear.receive() {}
        self.drive.calls.clear();
        let deadline = (self.host.next_cycle() + 1) * self.period_ns;
        let wake = deadline + (late * self.period_ns as f64) as u64;
        let sample = self
            .host
            .cycle(&mut self.drive, &mut self.ports, deadline, wake)
            .ok();
        let mut events = Vec::new();
        while let Ok(Some(e)) = self.ear.receive() {
            if e.source == Source::Plant as u32 {
                let kind = EventKind::from_code(e.kind).map_or(e.kind.to_string(), snake);
                events.push((kind, e.code, e.value));
            }
        }
        let after = counters(&self.host, names);
        Seen {
            sample,
            calls: std::mem::take(&mut self.drive.calls),
            events,
            counters: after
                .iter()
                .map(|(k, v)| (k.clone(), v - before[k]))
                .collect(),
        }
    }
}

/// What the row's cycle is judged against: the sample before it, the `seq` its commands
/// answer, and the `n` of the drive's last good reading and of its read in the row's cycle.
struct Context {
    before: SensorSample,
    answered: f64,
    good_before: f64,
    this_read: f64,
}

/// The row's disagreements with what its cycle did (empty: it holds).
fn check(table: &Value, row: &Value, stranger: u32, i: usize) -> Vec<String> {
    let domain = format!("ct{}r{i}", std::process::id());
    let mut b = Bench::new(table, row, domain, stranger);
    let names = table["counters"].as_array().unwrap();
    let state = &table["states"][row["state"].as_str().unwrap()];
    let mut last = None;
    for step in state["steps"].as_array().unwrap() {
        last = b.cycle(step, b.torque["before"], names).sample;
    }
    let before = last.expect("a state's last cycle publishes");
    let mut bad = Vec::new();
    let is = [
        DriveState::from_code(before.drive_state).map_or("?".into(), snake),
        CommandOutcome::from_code(before.command).map_or("?".into(), snake),
    ];
    if state["is"] != serde_json::json!(is) {
        bad.push(format!(
            "its state is {is:?}, the table says {}",
            state["is"]
        ));
    }
    let (answered, good_before) = (b.host.expected.unwrap_or(0), b.drive.last_good);
    let seen = b.cycle(row, b.torque["now"], names);
    let ctx = Context {
        before,
        answered: answered as f64,
        good_before: good_before as f64,
        this_read: b.drive.reads as f64,
    };
    let domain = b.domain.clone();
    drop(b);
    flexhil_wire::domain::clean(&domain).unwrap();
    let want = &row["expect"];
    match (&seen.sample, want["sample"].as_object()) {
        (None, None) => {}
        (Some(s), Some(w)) => sample_differs(s, w, &ctx, &mut bad),
        (got, _) => bad.push(format!("sample: got {got:?}, want {}", want["sample"])),
    }
    rest_differs(want, &seen, &ctx, &mut bad);
    bad
}

fn differs(bad: &mut Vec<String>, what: &str, got: impl ToString, want: impl ToString) {
    let (got, want) = (got.to_string(), want.to_string());
    if got != want {
        bad.push(format!("{what}: got {got}, want {want}"));
    }
}

/// The published sample against the row's.
fn sample_differs(
    s: &SensorSample,
    w: &serde_json::Map<String, Value>,
    ctx: &Context,
    bad: &mut Vec<String>,
) {
    let name = |key: &str| w[key].as_str().unwrap().to_string();
    let state = DriveState::from_code(s.drive_state).map_or("?".into(), snake);
    differs(bad, "drive_state", state, name("drive_state"));
    let outcome = CommandOutcome::from_code(s.command).map_or("?".into(), snake);
    differs(bad, "command", outcome, name("command"));
    let bits = bits_of(w["status"].as_array().unwrap());
    differs(
        bad,
        "status",
        format!("{:#x}", s.status),
        format!("{bits:#x}"),
    );
    let code = FaultCode::from_code(s.fault_code).map_or("?".into(), snake);
    differs(bad, "fault_code", code, name("fault_code"));
    differs(bad, "fault_detail", s.fault_detail, &w["fault_detail"]);
    let theta = match w["reading"].as_str().unwrap() {
        "this" => ctx.this_read,
        _ => ctx.good_before,
    };
    differs(bad, "theta_rad[0]", s.theta_rad[0], theta);
    let ticks = w.get("ticks").and_then(Value::as_u64).unwrap_or(1);
    differs(bad, "ticks", s.tick - ctx.before.tick, ticks);
    differs(bad, "seq", s.seq - ctx.before.seq, 1);
    if let Some(t_s) = w.get("t_s").and_then(Value::as_f64) {
        if (s.t_s - t_s).abs() > 1e-12 {
            differs(bad, "t_s", s.t_s, t_s);
        }
    }
}

/// The drive's calls, the events and the counters' growth against the row's.
fn rest_differs(want: &Value, seen: &Seen, ctx: &Context, bad: &mut Vec<String>) {
    let calls: Vec<&str> = want["calls"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c.as_str().unwrap())
        .collect();
    differs(
        bad,
        "calls",
        format!("{:?}", seen.calls),
        format!("{calls:?}"),
    );
    let events: Vec<(String, u32, f64)> = want["events"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| {
            let value = match &e[2] {
                Value::String(s) if s == "answered" => ctx.answered,
                v => v.as_f64().unwrap(),
            };
            let kind = e[0].as_str().unwrap().to_string();
            (kind, e[1].as_u64().unwrap() as u32, value)
        })
        .collect();
    differs(
        bad,
        "events",
        format!("{:?}", seen.events),
        format!("{events:?}"),
    );
    let mut grew: BTreeMap<String, u64> = seen.counters.keys().map(|k| (k.clone(), 0)).collect();
    for (k, v) in want["counters"].as_object().unwrap() {
        assert!(
            grew.contains_key(k),
            "counter {k} is not in the table's list"
        );
        grew.insert(k.clone(), v.as_u64().unwrap());
    }
    grew.insert("samples_published".into(), u64::from(seen.sample.is_some()));
    differs(
        bad,
        "counters",
        format!("{:?}", seen.counters),
        format!("{grew:?}"),
    );
}

/// Every row of the contract's table of cycles holds for the Rust host.
#[test]
fn every_cycle_of_the_contracts_table_holds_for_the_host() {
    let table: Value = serde_json::from_str(TABLE).unwrap();
    let rows = table["rows"].as_array().unwrap();
    assert!(rows.len() >= 30, "{} rows", rows.len());
    // a process this test does not descend from: "outside" commands are heard under it as
    // from a process its run did not start
    let mut stranger = std::process::Command::new("sleep")
        .arg("60")
        .spawn()
        .unwrap();
    let mut failures = Vec::new();
    for (i, row) in rows.iter().enumerate() {
        for why in check(&table, row, stranger.id(), i) {
            failures.push(format!(
                "row {i} ({}): {why}",
                row["name"].as_str().unwrap()
            ));
        }
    }
    stranger.kill().unwrap();
    stranger.wait().unwrap();
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
