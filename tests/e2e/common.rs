//! Helpers for the end-to-end tests: find the workspace's binaries and run them.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// `target/<profile>/<name>`: the binaries `cargo test --workspace` built beside this test.
pub fn bin(name: &str) -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    let dir = exe
        .parent()
        .and_then(Path::parent)
        .expect("target/<profile>");
    let p = dir.join(name);
    assert!(
        p.is_file(),
        "{} not built: run the tests with `cargo test --workspace`",
        p.display()
    );
    p
}

/// The repository root (where `config/` lives).
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Run `flexhil` with `args` from the repository root.
pub fn flexhil(args: &[&str]) -> Output {
    Command::new(bin("flexhil"))
        .args(args)
        .current_dir(root())
        .output()
        .expect("flexhil runs")
}

/// A domain name unique to this test process and `tag`.
pub fn domain(tag: &str) -> String {
    format!("t{}{}", std::process::id(), tag)
}

/// Read a JSON report of a run folder.
pub fn report(dir: &Path, name: &str) -> serde_json::Value {
    let p = dir.join(name);
    serde_json::from_str(
        &std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display())),
    )
    .unwrap()
}

/// A named counter of a timing report.
pub fn counter(r: &serde_json::Value, name: &str) -> u64 {
    r["counters"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c[0] == name)
        .map(|c| c[1].as_u64().unwrap())
        .unwrap_or_else(|| panic!("no counter {name} in {r}"))
}

/// The element of the JSON array `list` whose `key` is `value` (a timing series by name, a
/// recorder stream by topic).
pub fn entry<'a>(list: &'a serde_json::Value, key: &str, value: &str) -> &'a serde_json::Value {
    list.as_array()
        .unwrap_or_else(|| panic!("not an array: {list}"))
        .iter()
        .find(|e| e[key] == value)
        .unwrap_or_else(|| panic!("no {key} = {value} in {list}"))
}

/// The files of a domain still anywhere (shared memory, sockets, service and node tags).
pub fn shm_files(domain: &str) -> Vec<String> {
    flexhil_wire::domain::files(domain)
        .into_iter()
        .map(|p| p.display().to_string())
        .collect()
}

/// Processes whose command line mentions `needle`.
pub fn processes_with(needle: &str) -> Vec<u32> {
    let me = std::process::id();
    std::fs::read_dir("/proc")
        .unwrap()
        .flatten()
        .filter_map(|e| e.file_name().to_string_lossy().parse::<u32>().ok())
        .filter(|&pid| pid != me)
        .filter(|pid| {
            std::fs::read(format!("/proc/{pid}/cmdline"))
                .map(|c| String::from_utf8_lossy(&c).contains(needle))
                .unwrap_or(false)
        })
        .collect()
}

/// Run `flexhil run` and return its output.
pub fn flexhil_run(args: &[&str]) -> Output {
    flexhil(&[&["run"], args].concat())
}

/// A Python with the official iceoryx2 binding: `FLEXHIL_PYTHON` (set by `.ci/run` to its
/// venv), else `python3`. `None` (the test says it skipped) when there is none outside CI; in
/// CI (`CI` set) its absence is a failure, so a green CI always ran the Python driver.
pub fn python() -> Option<String> {
    let p = std::env::var("FLEXHIL_PYTHON").unwrap_or_else(|_| "python3".into());
    let ok = Command::new(&p)
        .args(["-c", "import iceoryx2, mcap, mcap_ros2, jsonschema"])
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false);
    if ok {
        Some(p)
    } else if std::env::var_os("CI").is_some() {
        panic!("{p} has no iceoryx2/mcap/mcap_ros2/jsonschema Python package: .ci/run installs them into a venv and sets FLEXHIL_PYTHON");
    } else {
        eprintln!("SKIPPED: no Python with the iceoryx2 binding (pip install iceoryx2==0.10.0 mcap mcap-ros2-support jsonschema; FLEXHIL_PYTHON=...)");
        None
    }
}

/// `target/<profile>/examples/<name>`.
pub fn example(name: &str) -> PathBuf {
    let p = bin("flexhil").parent().unwrap().join("examples").join(name);
    assert!(p.is_file(), "{} not built", p.display());
    p
}

/// The Python driver's script.
pub fn python_driver() -> PathBuf {
    root().join("drivers/python/flexhil_driver.py")
}

/// `flexhil run ARGS --domain D --out OUT` to its end: its output.
pub fn run_in(args: &[&str], d: &str, out: &Path) -> Output {
    spawn_run(args, d, out)
        .wait_with_output()
        .expect("flexhil run ends")
}

/// `flexhil run ARGS --domain D --out OUT` started in the background (stdout, stderr piped).
pub fn spawn_run(args: &[&str], d: &str, out: &Path) -> std::process::Child {
    Command::new(bin("flexhil"))
        .arg("run")
        .args(args)
        .args(["--domain", d, "--out"])
        .arg(out)
        .current_dir(root())
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("flexhil run starts")
}

/// `flexhil run` completed: exit 0, or exit 3 with the faults listed at the top of its summary
/// (a 2-vCPU VM stalls for milliseconds now and then, and a long stall engages the safe
/// action); never 1 (a process failed) or 2. Returns the exit code.
pub fn assert_completed(o: &Output) -> i32 {
    let stdout = String::from_utf8_lossy(&o.stdout);
    let stderr = String::from_utf8_lossy(&o.stderr);
    let code = o.status.code().unwrap_or(-1);
    match code {
        0 => assert!(
            stdout.contains("result: clean (exit code 0)") && !stdout.contains("faults:"),
            "{stdout}\n{stderr}"
        ),
        3 => assert!(
            stdout.contains("result: completed with faults (exit code 3)")
                && stdout.contains("faults:\n  - "),
            "{stdout}\n{stderr}"
        ),
        _ => panic!("exit code {code}:\n{stdout}\n{stderr}"),
    }
    code
}

/// The pid of the run's process (of domain `d`) whose argv[0] ends with `/name`
/// (`recorder`, `controller`, `plant-emulator`); waits up to 20 s for it.
pub fn child_pid(d: &str, name: &str) -> i32 {
    let t = std::time::Instant::now();
    loop {
        let found = processes_with(d).into_iter().find(|p| {
            std::fs::read(format!("/proc/{p}/cmdline"))
                .map(|c| {
                    let argv0 = c.split(|b| *b == 0).next().unwrap_or_default();
                    argv0.ends_with(format!("/{name}").as_bytes())
                })
                .unwrap_or(false)
        });
        if let Some(p) = found {
            return p as i32;
        }
        assert!(
            t.elapsed() < std::time::Duration::from_secs(20),
            "no {name} of {d}"
        );
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
}

/// Send `sig` to `pid`, a process of the run under test.
pub fn signal(pid: i32, sig: i32) {
    // SAFETY: kill(2) with a pid and a signal number; no memory is shared.
    unsafe { libc::kill(pid, sig) };
}

/// A real driver's run of the paper's law on its own wall (`f_d` = 10 N): the drive applied
/// more than 95 % of its active cycles' commands and the force held within ±1 N over the last
/// 0.5 s. `sensor` and `telemetry` are the recording's messages; `who` names the driver.
pub fn assert_pressed_on_the_wall(
    sensor: &[serde_json::Value],
    telemetry: &[serde_json::Value],
    who: &str,
) {
    let active = sensor.iter().filter(|s| s["drive_state"] == 2).count();
    let applied = sensor.iter().filter(|s| s["command"] == 1).count();
    eprintln!(
        "{who}: {} samples, {active} active, {applied} applied",
        sensor.len()
    );
    assert!(
        applied as f64 > 0.95 * active as f64,
        "{who}: {applied} of {active}"
    );
    let (lo, hi) = telemetry[telemetry.len() - 500..]
        .iter()
        .map(|t| t["force_estimate_n"].as_f64().unwrap())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), f| {
            (a.min(f), b.max(f))
        });
    eprintln!("{who}: force over the last 0.5 s: [{lo:.3}, {hi:.3}] N");
    assert!(lo > 9.0 && hi < 11.0, "{who}: [{lo}, {hi}] N");
}

/// The unsigned integer `k` of a JSON object (a report's field), or a panic naming it.
pub fn u(v: &serde_json::Value, k: &str) -> u64 {
    v[k].as_u64().unwrap_or_else(|| panic!("{k} in {v}"))
}

/// `check-driver --probe --no-rt` on domain `d`, its regularity bounded loosely (a p99 of 50
/// periods: a shared 2-core machine stalls for milliseconds).
pub fn probe(d: &str) -> Output {
    flexhil(&[
        "check-driver",
        "--domain",
        d,
        "--probe",
        "--no-rt",
        "--max-p99-periods",
        "50",
    ])
}

/// A scenario file `dir/scenario.toml`: config/default.toml with each `(from, to)` of `edits`
/// applied to its text (each `from` must be in it).
pub fn default_scenario_with(dir: &Path, edits: &[(&str, &str)]) -> PathBuf {
    let mut text = std::fs::read_to_string(root().join("config/default.toml")).unwrap();
    for (from, to) in edits {
        assert!(text.contains(from), "{from} not in the default scenario");
        text = text.replacen(from, to, 1);
    }
    let p = dir.join("scenario.toml");
    std::fs::write(&p, text).unwrap();
    p
}

/// A `check-driver --probe` table that certifies its driver: exit 0, no FAIL, `passes` rows
/// PASS — or, exit 3, one fewer when the one row not passed is the publish latency's tail,
/// inconclusive because the checker ran without real-time priority (`--no-rt`) on a loaded
/// machine (its own late wake-ups may be that tail; its median is still judged).
pub fn assert_certified(code: i32, table: &str, passes: usize) {
    eprintln!("{table}");
    assert!(!table.contains("FAIL"), "{table}");
    let rows = |v: &str| table.lines().filter(|l| l.starts_with(v)).count();
    let latency = table
        .lines()
        .any(|l| l.starts_with("inconclusive") && l.contains("publish latency"));
    if latency && rows("inconclusive") == 1 {
        assert_eq!((code, rows("PASS")), (3, passes - 1), "{table}");
    } else {
        assert_eq!((code, rows("PASS")), (0, passes), "{table}");
    }
}

/// A foreign driver run with the scenario's default real-time options (SCHED_FIFO 80,
/// `mlockall`, `/dev/cpu_dma_latency` at 0, not pinned) said what it was granted through the
/// contract's record: the summary prints it, `realtime.json` holds it, and each asked setting
/// is either in effect or named as refused (root gets all four; an unprivileged CI some).
pub fn assert_rt_reported(summary: &str, run: &Path) {
    let line = summary
        .lines()
        .find(|l| l.starts_with("real time, driver: "))
        .unwrap_or_else(|| panic!("{summary}"));
    assert!(
        line.ends_with("(as it reports)") && !line.contains("not known"),
        "{line}"
    );
    let rt = report(run, "realtime.json");
    let g = &rt[0]["granted"];
    assert_eq!(rt[0]["process"], "driver", "{rt}");
    let refused = g["refused"].as_array().unwrap();
    let was_refused = |what: &str| {
        refused
            .iter()
            .any(|r| r.as_str().unwrap().starts_with(what))
    };
    let fifo = g["scheduler"] == "SCHED_FIFO" && g["priority"] == 80;
    assert!(fifo || was_refused("SCHED_FIFO priority 80"), "{g}");
    assert!(g["mlockall"] == true || was_refused("mlockall"), "{g}");
    let dma = g["dma_latency_us"] == 0;
    assert!(dma || was_refused("/dev/cpu_dma_latency"), "{g}");
    assert!(!g["cpus"].as_array().unwrap().is_empty(), "{g}");
    if fifo {
        assert!(line.contains("SCHED_FIFO priority 80, on CPU"), "{line}");
    }
}

/// A free TCP port on the loopback, for a live view's address.
pub fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// The Node.js script `name` of `tests/node`, when `node` and the Foxglove protocol's client
/// library (installed by `scripts/test`) are here; `None` (skipped) outside CI when absent, a
/// failure in CI.
pub fn node_script(name: &str) -> Option<PathBuf> {
    let dir = root().join("tests/node");
    let ok = Command::new("node")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success())
        && dir.join("node_modules/@foxglove/ws-protocol").is_dir();
    if ok {
        Some(dir.join(name))
    } else if std::env::var_os("CI").is_some() {
        panic!("no node or no tests/node/node_modules: scripts/test runs npm ci in tests/node");
    } else {
        eprintln!("SKIPPED: no node or no tests/node/node_modules (cd tests/node && npm ci)");
        None
    }
}
