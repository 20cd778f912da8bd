//! `flexhil bench join`: what a process that joins a live run's domain costs the loop.
//!
//! One `flexhil run` of the scenario; once its drive is active, `--joins` processes the
//! launcher did not start join its domain one after the other, `--every` seconds apart, in
//! turn: a second `controller --standalone` (it subscribes to the sensor samples and the
//! doorbell, publishes commands and events, and leaves after 0.2 s), a `recorder
//! --standalone` (an observer of every channel, 0.2 s) and the operator's `flexhil fault
//! reset` (an events publisher and subscriber, gone at once). Each join's window runs from
//! the joiner's start to 60 ms after it exited. From the recording, per window: the driver's
//! largest gap (the interval between two consecutive sensor samples' arrivals at the
//! controller, over the period: a stall anywhere in the driver's cycle shows, in its wake or
//! in the receive and publish before the sample goes out), the same between the driver's own
//! wake stamps, the controller's largest cycle (a sample's receipt to its command's send),
//! and the samples the drive held or replaced by the safe action; the same in a window as
//! long just before each join (nothing joining: the loop's normal), and the p99s of the run
//! outside the windows.

use flexhil_core::signals::status;
use flexhil_runfolder::Run;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// How long after a joiner exits its window lasts, ns.
pub const AFTER_NS: u64 = 60_000_000;
/// How long a joining controller or recorder stays, s.
pub const STAY_S: f64 = 0.2;
/// The joins `--joins` allows.
pub const JOINS: std::ops::RangeInclusive<usize> = 1..=1000;
/// The spacing `--every` allows, s (a window and the quiet one before it must fit).
pub const EVERY_S: std::ops::RangeInclusive<f64> = 0.8..=60.0;
/// The share of `--every` a joiner may live (a `controller --standalone` takes about 0.3 s
/// to start here); one still there then is killed.
pub const LIFE_SHARE: f64 = 0.45;
/// The run's time before the first join (start-up and activation), s.
const LEAD_S: f64 = 3.0;

/// What to measure.
#[derive(Debug, Clone)]
pub struct JoinOptions {
    /// Joins in the run.
    pub joins: usize,
    /// Seconds from one join's start to the next.
    pub every_s: f64,
    /// The scenario (`None`: the default).
    pub config: Option<PathBuf>,
    /// Without the real-time options.
    pub no_rt: bool,
    /// Output folder (the run's folder goes into it as `run/`).
    pub out: PathBuf,
    /// Where `flexhil`, `controller` and `recorder` are.
    pub bin_dir: PathBuf,
    /// The run's domain (`None`: `join<pid>`).
    pub domain: Option<String>,
    /// More joiners, `"PROGRAM ARGS"` each, taking turns with the built-in ones.
    pub extra: Vec<String>,
}

/// Why the benchmark gave no table.
#[derive(Debug, thiserror::Error)]
pub enum JoinError {
    /// `--joins` out of [`JOINS`].
    #[error("--joins {0}: allowed: {lo} to {hi}", lo = JOINS.start(), hi = JOINS.end())]
    Joins(usize),
    /// A `--joiner` with no program.
    #[error("--joiner {0:?}: allowed: a program and its arguments")]
    Joiner(String),
    /// `--every` out of [`EVERY_S`].
    #[error("--every {0}: allowed: {lo} to {hi} s", lo = EVERY_S.start(), hi = EVERY_S.end())]
    Every(f64),
    /// The run or a joiner failed, or the recording could not be read.
    #[error("{0}")]
    Run(String),
}

impl JoinError {
    /// 2 for a refused option, 1 otherwise.
    pub fn exit_code(&self) -> u8 {
        match self {
            JoinError::Run(_) => 1,
            _ => 2,
        }
    }
}

/// Who joins: a name for the table and a command line (`--domain D` is added to it).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Joiner {
    /// As the table names it.
    pub name: String,
    /// The program and its arguments.
    pub argv: Vec<String>,
}

impl Joiner {
    /// The built-in joiners, in turn: `controller --standalone` (subscribes, publishes
    /// commands and events), `recorder --standalone` (subscribes to every channel), the
    /// operator's `flexhil fault reset`; then `extra` (`"PROGRAM ARGS"`, split at spaces).
    pub fn all(o: &JoinOptions, scratch: &Path) -> Vec<Joiner> {
        let bin = |n: &str| o.bin_dir.join(n).display().to_string();
        let stay = STAY_S.to_string();
        let by_hand = |n: &str, out: &str| Joiner {
            name: format!("{n} --standalone"),
            argv: [
                &bin(n),
                "--standalone",
                "--no-rt",
                "--duration",
                &stay,
                "--out",
            ]
            .iter()
            .map(|a| a.to_string())
            // one folder per join: `{join}` is the join's number
            .chain([scratch.join(out).join("{join}").display().to_string()])
            .collect(),
        };
        let mut v = vec![
            by_hand("controller", "controller"),
            by_hand("recorder", "recorder"),
            Joiner {
                name: "flexhil fault reset".into(),
                argv: vec![bin("flexhil"), "fault".into(), "reset".into()],
            },
        ];
        v.extend(o.extra.iter().map(|line| Joiner {
            name: line.clone(),
            argv: line.split_whitespace().map(String::from).collect(),
        }));
        v
    }

    fn command(&self, domain: &str, join: usize) -> Command {
        let mut c = Command::new(&self.argv[0]);
        c.args(
            self.argv[1..]
                .iter()
                .map(|a| a.replace("{join}", &join.to_string())),
        )
        .args(["--domain", domain])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null());
        c
    }
}

/// One join: who, and when on CLOCK_MONOTONIC (the clock of the samples' stamps).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Join {
    /// Who joined: its index in [`JoinBench::joiners`].
    pub joiner: usize,
    /// When it was started, ns.
    pub start_ns: u64,
    /// When it had exited, ns.
    pub exit_ns: u64,
    /// It had not exited by [`LIFE_SHARE`] of `--every` and was killed then.
    pub killed: bool,
}

/// What the loop did in one window.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Window {
    /// The driver's largest gap: the interval between two consecutive sensor samples'
    /// arrivals at the controller (its receive stamps) over the period, µs. A stall of the
    /// driver's cycle shows here wherever it happens, before its wake stamp or after it (in
    /// the receive or the publish that precede the sample's delivery).
    pub driver_gap_us: f64,
    /// The driver's largest gap between its own wake stamps over the period, µs.
    pub wake_gap_us: f64,
    /// The controller's largest cycle: a sample's receipt to its command's send, µs.
    pub controller_us: f64,
    /// Samples the drive held the last command for, or replaced it by the safe action.
    pub held: u64,
    /// Samples in the safe action.
    pub safe: u64,
}

/// A join's window and the quiet window before it.
#[derive(Debug, Clone, Copy)]
pub struct Row {
    /// The join.
    pub join: Join,
    /// Its window.
    pub joined: Window,
    /// A window as long just before it.
    pub quiet: Window,
}

/// The benchmark's result.
#[derive(Debug, Clone)]
pub struct JoinBench {
    /// The joiners, as the rows' [`Join::joiner`] index them.
    pub joiners: Vec<String>,
    /// One row per join whose window the recording covers.
    pub rows: Vec<Row>,
    /// The driver's p99 gap over the run outside the join windows, µs.
    pub driver_p99_gap_us: f64,
    /// The controller's p99 cycle (receipt to send) over the run outside the windows, µs.
    pub controller_p99_us: f64,
    /// The driver's compute (its cycle after the command's receipt: the requests' receive,
    /// the drive, the publish) over the whole run, p99.9 and largest, µs (its timing report).
    pub driver_compute_us: Option<(f64, f64)>,
    /// The control period, µs.
    pub period_us: f64,
    /// The run's folder.
    pub run_dir: PathBuf,
}

/// Run the benchmark: the options checked, the run started, the joins made, the recording
/// read.
pub fn bench(o: &JoinOptions) -> Result<JoinBench, JoinError> {
    if !JOINS.contains(&o.joins) {
        return Err(JoinError::Joins(o.joins));
    }
    if !(o.every_s.is_finite() && EVERY_S.contains(&o.every_s)) {
        return Err(JoinError::Every(o.every_s));
    }
    if let Some(e) = o.extra.iter().find(|e| e.trim().is_empty()) {
        return Err(JoinError::Joiner(e.clone()));
    }
    let run_dir = o.out.join("run");
    let scratch = o.out.join("joiners");
    std::fs::create_dir_all(&scratch)
        .map_err(|e| JoinError::Run(format!("{}: {e}", scratch.display())))?;
    let domain = o
        .domain
        .clone()
        .unwrap_or_else(|| format!("join{}", std::process::id()));
    let joiners = Joiner::all(o, &scratch);
    let seconds = LEAD_S + o.joins as f64 * o.every_s + 1.0;
    let log = o.out.join(flexhil_rt::run_files::RUN_LOG);
    let opened = std::fs::File::create(&log).and_then(|f| Ok((f.try_clone()?, f)));
    let (out, err) = opened.map_err(|e| JoinError::Run(format!("{}: {e}", log.display())))?;
    let mut run = Command::new(o.bin_dir.join("flexhil"));
    run.args([
        "run",
        "--domain",
        &domain,
        "--duration",
        &seconds.to_string(),
    ])
    .arg("--out")
    .arg(&run_dir)
    .stdin(Stdio::null())
    .stdout(out)
    .stderr(err);
    if let Some(c) = &o.config {
        run.arg("--config").arg(c);
    }
    if o.no_rt {
        run.arg("--no-rt");
    }
    let mut child = run
        .spawn()
        .map_err(|e| JoinError::Run(format!("starting flexhil run: {e}")))?;
    let joins = join_all(o, &domain, &joiners);
    let status = child
        .wait()
        .map_err(|e| JoinError::Run(format!("flexhil run: {e}")))?;
    if !matches!(status.code(), Some(0) | Some(3)) {
        return Err(JoinError::Run(format!(
            "flexhil run exited with {status}: see {}",
            log.display()
        )));
    }
    let joins = joins?;
    let rec = Run::open(&run_dir).map_err(|e| JoinError::Run(e.to_string()))?;
    let mut b = analyse(&rec, &joins, run_dir);
    b.joiners = joiners.into_iter().map(|j| j.name).collect();
    let md = o.out.join("join.md");
    std::fs::write(&md, format!("{b}\n\n{}", b.detail()))
        .map_err(|e| JoinError::Run(format!("{}: {e}", md.display())))?;
    Ok(b)
}

/// Wait for the drive's activation, then join `o.joins` times, `o.every_s` apart.
fn join_all(o: &JoinOptions, domain: &str, joiners: &[Joiner]) -> Result<Vec<Join>, JoinError> {
    let t0 = Instant::now();
    let mut joins = Vec::with_capacity(o.joins);
    for i in 0..o.joins {
        let due = Duration::from_secs_f64(LEAD_S + i as f64 * o.every_s);
        std::thread::sleep(due.saturating_sub(t0.elapsed()));
        let joiner = i % joiners.len();
        let name = &joiners[joiner].name;
        let start_ns = flexhil_rt::now_ns();
        let mut c = joiners[joiner]
            .command(domain, i)
            .spawn()
            .map_err(|e| JoinError::Run(format!("starting {name}: {e}")))?;
        // a joiner slower than that (a loaded machine) is killed, and its window ends there
        let limit = Instant::now() + Duration::from_secs_f64(o.every_s * LIFE_SHARE);
        let killed = loop {
            match c.try_wait() {
                Ok(Some(_)) => break false,
                Ok(None) if Instant::now() < limit => std::thread::sleep(Duration::from_millis(2)),
                _ => {
                    let _ = c.kill();
                    let _ = c.wait();
                    break true;
                }
            }
        };
        let exit_ns = flexhil_rt::now_ns();
        joins.push(Join {
            joiner,
            start_ns,
            exit_ns,
            killed,
        });
    }
    Ok(joins)
}

/// The loop in `[from_ns, to_ns)`, from the recording.
pub fn window(rec: &Run, from_ns: u64, to_ns: u64) -> Window {
    let period_ns = (rec.period_s() * 1e9) as u64;
    let inside = |t: u64| t >= from_ns && t < to_ns;
    let mut w = Window::default();
    for pair in rec.sensor.windows(2) {
        let (a, b) = (&pair[0], &pair[1]);
        if !inside(b.t_mono_ns) {
            continue;
        }
        let gap = b.t_mono_ns.saturating_sub(a.t_mono_ns);
        w.wake_gap_us = w
            .wake_gap_us
            .max(gap.saturating_sub(period_ns) as f64 * 1e-3);
        if b.status & (status::COMMAND_HELD | status::SAFE_ACTION) != 0 {
            w.held += 1;
        }
        if b.status & status::SAFE_ACTION != 0 {
            w.safe += 1;
        }
    }
    for pair in rec.command.windows(2) {
        let (a, b) = (&pair[0], &pair[1]);
        if !inside(b.t_recv_ns) {
            continue;
        }
        w.controller_us = w
            .controller_us
            .max(b.t_send_ns.saturating_sub(b.t_recv_ns) as f64 * 1e-3);
        if let Some(gap) = arrival_gap_ns(a, b, period_ns) {
            w.driver_gap_us = w.driver_gap_us.max(gap as f64 * 1e-3);
        }
    }
    w
}

/// Two consecutive commands that answer consecutive samples: the interval between the
/// samples' arrivals at the controller over the period, ns.
fn arrival_gap_ns(
    a: &flexhil_wire::TorqueCommandSample,
    b: &flexhil_wire::TorqueCommandSample,
    period_ns: u64,
) -> Option<u64> {
    (b.answers_seq == a.answers_seq + 1).then(|| {
        b.t_recv_ns
            .saturating_sub(a.t_recv_ns)
            .saturating_sub(period_ns)
    })
}

/// The rows of the joins the recording covers, and the run's normal p99s.
pub fn analyse(rec: &Run, joins: &[Join], run_dir: PathBuf) -> JoinBench {
    let last = rec.sensor.last().map_or(0, |s| s.t_mono_ns);
    let rows: Vec<Row> = joins
        .iter()
        .filter(|j| j.exit_ns + AFTER_NS <= last)
        .map(|j| {
            let (a, b) = (j.start_ns, j.exit_ns + AFTER_NS);
            let len = b - a;
            Row {
                join: *j,
                joined: window(rec, a, b),
                quiet: window(
                    rec,
                    a.saturating_sub(len + 50_000_000),
                    a.saturating_sub(50_000_000),
                ),
            }
        })
        .collect();
    let period_ns = (rec.period_s() * 1e9) as u64;
    let inside = |t: u64| {
        joins
            .iter()
            .any(|j| t >= j.start_ns && t < j.exit_ns + AFTER_NS)
    };
    let outside: Vec<_> = rec
        .command
        .windows(2)
        .filter(|p| !inside(p[1].t_recv_ns))
        .collect();
    let mut gaps: Vec<u64> = outside
        .iter()
        .filter_map(|p| arrival_gap_ns(&p[0], &p[1], period_ns))
        .collect();
    let mut cycles: Vec<u64> = outside
        .iter()
        .map(|p| p[1].t_send_ns.saturating_sub(p[1].t_recv_ns))
        .collect();
    JoinBench {
        joiners: Vec::new(),
        rows,
        driver_p99_gap_us: p99(&mut gaps) as f64 * 1e-3,
        controller_p99_us: p99(&mut cycles) as f64 * 1e-3,
        driver_compute_us: rec
            .driver_timing
            .as_ref()
            .and_then(|t| t.series("compute_ns"))
            .map(|c| (c.p999_ns as f64 * 1e-3, c.max_ns as f64 * 1e-3)),
        period_us: rec.period_s() * 1e6,
        run_dir,
    }
}

fn p99(v: &mut [u64]) -> u64 {
    v.sort_unstable();
    match v.len() {
        0 => 0,
        n => v[((n - 1) as f64 * 0.99).round() as usize],
    }
}

impl JoinBench {
    /// The largest of a field over the rows' join windows, or their quiet windows.
    pub fn largest(&self, quiet: bool, f: impl Fn(&Window) -> f64) -> f64 {
        self.rows
            .iter()
            .map(|r| f(if quiet { &r.quiet } else { &r.joined }))
            .fold(0.0, f64::max)
    }

    /// The median over the joins of each join window's largest driver gap, µs.
    pub fn median_gap_us(&self) -> f64 {
        let mut v: Vec<f64> = self.rows.iter().map(|r| r.joined.driver_gap_us).collect();
        v.sort_by(f64::total_cmp);
        v.get(v.len() / 2).copied().unwrap_or(0.0)
    }

    /// Every join on a line: when (s after the first), who, its window's length and figures.
    pub fn detail(&self) -> String {
        let mut s = String::from(
            "| join | at, s | joiner | window, ms | driver's largest gap, µs (quiet) | wake \
             stamps', µs | controller's cycle, µs (quiet) | held / safe |\n\
             |---|---|---|---|---|---|---|---|\n",
        );
        let t0 = self.rows.first().map_or(0, |r| r.join.start_ns);
        for (i, r) in self.rows.iter().enumerate() {
            let len_ms = (r.join.exit_ns + AFTER_NS - r.join.start_ns) as f64 * 1e-6;
            let _ = writeln!(
                s,
                "| {i} | {:.2} | {} | {len_ms:.0} | {:.0} ({:.0}) | {:.0} | {:.0} ({:.0}) | {} / {} |",
                r.join.start_ns.saturating_sub(t0) as f64 * 1e-9,
                self.joiners.get(r.join.joiner).map_or("?", |n| n.as_str()),
                r.joined.driver_gap_us,
                r.quiet.driver_gap_us,
                r.joined.wake_gap_us,
                r.joined.controller_us,
                r.quiet.controller_us,
                r.joined.held,
                r.joined.safe,
            );
        }
        s
    }

    /// Safe-action samples in the join windows.
    pub fn safe_in_joins(&self) -> u64 {
        self.rows.iter().map(|r| r.joined.safe).sum()
    }
}

/// Its `Display` on stdout, exit code 0.
impl flexhil_rt::Outcome for JoinBench {}

impl JoinBench {
    /// One line per joiner: its windows' largest figures, the quiet windows' in brackets.
    fn by_joiner(&self) -> String {
        let mut s = String::from(
            "| joiner | joins | driver's largest gap, µs | its wake stamps' largest gap, µs | \
             controller's largest cycle, µs | held / safe samples |\n|---|---|---|---|---|---|\n",
        );
        for (kind, name) in self.joiners.iter().enumerate() {
            let rows: Vec<&Row> = self.rows.iter().filter(|r| r.join.joiner == kind).collect();
            if rows.is_empty() {
                continue;
            }
            let of = |r: &&Row, q: bool| if q { r.quiet } else { r.joined };
            let max = |g: fn(&Window) -> f64| {
                let m = |q| rows.iter().map(|r| g(&of(r, q))).fold(0.0, f64::max);
                format!("{:.0} ({:.0})", m(false), m(true))
            };
            let sum = |g: fn(&Window) -> u64, q| rows.iter().map(|r| g(&of(r, q))).sum::<u64>();
            let _ = writeln!(
                s,
                "| {name} | {} | {} | {} | {} | {} / {} ({} / {}) |",
                rows.len(),
                max(|w| w.driver_gap_us),
                max(|w| w.wake_gap_us),
                max(|w| w.controller_us),
                sum(|w| w.held, false),
                sum(|w| w.safe, false),
                sum(|w| w.held, true),
                sum(|w| w.safe, true),
            );
        }
        s
    }
}

impl std::fmt::Display for JoinBench {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "{} joins measured (period {:.0} µs; a join's window: from the joiner's start to {} \
             ms after it exited; in brackets the quiet windows, as long, just before each join)\n",
            self.rows.len(),
            self.period_us,
            AFTER_NS / 1_000_000
        );
        s.push_str(&self.by_joiner());
        let _ = writeln!(
            s,
            "\nthe run outside the windows: driver's p99 gap {:.0} µs, controller's p99 cycle \
             {:.0} µs",
            self.driver_p99_gap_us, self.controller_p99_us
        );
        let _ = writeln!(
            s,
            "driver's largest gap over all joins {:.0} µs (quiet windows {:.0} µs), the joins' \
             median {:.0} µs; safe-action samples in the join windows: {}",
            self.largest(false, |w| w.driver_gap_us),
            self.largest(true, |w| w.driver_gap_us),
            self.median_gap_us(),
            self.safe_in_joins()
        );
        if let Some((p999, max)) = self.driver_compute_us {
            let _ = writeln!(
                s,
                "driver's compute over the whole run (its timing report): p99.9 {p999:.0} µs, \
                 largest {max:.0} µs"
            );
        }
        let killed = self.rows.iter().filter(|r| r.join.killed).count();
        if killed > 0 {
            let _ = writeln!(
                s,
                "{killed} joiners had not exited by {:.0} % of the spacing and were killed there",
                LIFE_SHARE * 100.0
            );
        }
        let _ = write!(s, "the run: {}", self.run_dir.display());
        f.write_str(&s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use flexhil_wire::{SensorSample, TorqueCommandSample};

    const MS: u64 = 1_000_000;

    /// 200 samples 1 ms apart from 1 s on, each answered 50 µs after its stamp; the wake of
    /// sample 30 is 4 ms late, and sample 60 reaches the controller 2 ms late (a stall after
    /// the driver's wake stamp, before its publish), the safe action on sample 70.
    fn run() -> Run {
        let mut sensor = Vec::new();
        let mut command = Vec::new();
        let mut t = 1_000 * MS;
        for k in 0..200u64 {
            t += MS + if k == 30 { 4 * MS } else { 0 };
            let recv = t + 50_000 + if k == 60 { 2 * MS } else { 0 };
            sensor.push(SensorSample {
                seq: k,
                t_mono_ns: t,
                status: if k == 70 { status::SAFE_ACTION } else { 0 },
                ..SensorSample::default()
            });
            command.push(TorqueCommandSample {
                seq: k,
                answers_seq: k,
                t_recv_ns: recv,
                t_send_ns: recv + 10_000,
                ..TorqueCommandSample::default()
            });
        }
        Run {
            dir: PathBuf::new(),
            mode: flexhil_runfolder::Mode::Hil,
            scenario: flexhil_scenario::config::Scenario::default(),
            recording: PathBuf::new(),
            metadata: Default::default(),
            sensor,
            command,
            telemetry: Vec::new(),
            truth: Vec::new(),
            events: Vec::new(),
            figures: None,
            driver_timing: None,
            controller_timing: None,
            damage: None,
        }
    }

    #[test]
    fn a_windows_gaps_are_the_driver_stalls_before_and_after_its_wake_stamp() {
        let rec = run();
        let at = |k: u64| rec.sensor[k as usize].t_mono_ns;
        // around the late wake: both gaps 4 ms
        let w = window(&rec, at(25), at(35));
        assert!((w.driver_gap_us - 4000.0).abs() < 1.0, "{w:?}");
        assert!((w.wake_gap_us - 4000.0).abs() < 1.0, "{w:?}");
        assert_eq!((w.held, w.safe), (0, 0));
        // around the late delivery: the wake stamps see nothing, the arrival 2 ms
        let w = window(&rec, at(55), at(65));
        assert!((w.driver_gap_us - 2000.0).abs() < 1.0, "{w:?}");
        assert_eq!(w.wake_gap_us, 0.0, "{w:?}");
        assert!((w.controller_us - 10.0).abs() < 0.1, "{w:?}");
        let w = window(&rec, at(68), at(72));
        assert_eq!((w.held, w.safe), (1, 1), "{w:?}");
        // a quiet stretch
        assert_eq!(window(&rec, at(80), at(95)).driver_gap_us, 0.0);
    }

    #[test]
    fn the_joins_rows_hold_their_window_and_the_quiet_one_before_it() {
        let rec = run();
        let at = |k: u64| rec.sensor[k as usize].t_mono_ns;
        let join = |start: u64, exit: u64| Join {
            joiner: 0,
            start_ns: start,
            exit_ns: exit,
            killed: false,
        };
        // joined at sample 58 and gone 1 ms later: the window to 60 ms after holds the stall;
        // a join whose window the recording does not cover is left out
        let joins = [join(at(58), at(59)), join(at(190), at(195))];
        let b = analyse(&rec, &joins, PathBuf::from("r"));
        assert_eq!(b.rows.len(), 1, "{b:?}");
        assert!(
            (b.rows[0].joined.driver_gap_us - 2000.0).abs() < 1.0,
            "{b:?}"
        );
        assert!(b.rows[0].quiet.driver_gap_us < 1.0, "{b:?}");
        assert_eq!(b.period_us, 1000.0);
    }

    #[test]
    fn options_out_of_range_are_refused_before_anything_runs() {
        let o = JoinOptions {
            joins: 0,
            every_s: 1.5,
            config: None,
            no_rt: true,
            out: PathBuf::from("/nonexistent/never-written"),
            bin_dir: PathBuf::new(),
            domain: None,
            extra: Vec::new(),
        };
        let e = bench(&o).unwrap_err();
        assert_eq!(e.to_string(), "--joins 0: allowed: 1 to 1000");
        assert_eq!(e.exit_code(), 2);
        let e = bench(&JoinOptions {
            joins: 3,
            every_s: 0.1,
            ..o.clone()
        })
        .unwrap_err();
        assert_eq!(e.to_string(), "--every 0.1: allowed: 0.8 to 60 s");
        let e = bench(&JoinOptions {
            joins: 3,
            extra: vec![" ".into()],
            ..o
        })
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "--joiner \" \": allowed: a program and its arguments"
        );
        assert_eq!(e.exit_code(), 2);
    }
}
