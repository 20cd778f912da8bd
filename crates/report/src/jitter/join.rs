//! `flexhil bench join`: what a process that joins a live run's domain costs the loop.
//!
//! One `flexhil run` of the scenario; once its drive is active, `--joins` processes the
//! launcher did not start join its domain one after the other, `--every` seconds apart, in
//! turn: a second `controller --standalone` (it subscribes to the sensor samples and the
//! doorbell, publishes commands and events, and leaves after 0.2 s), a `recorder
//! --standalone` (an observer of every channel, 0.2 s) and the operator's `flexhil fault
//! reset` (an events publisher and subscriber, gone at once). Each join's window runs from
//! the joiner's start to 60 ms after it exited. From the recording, per window: the driver's
//! largest gap (the interval between two consecutive sensor samples over the period: the
//! driver's own wake stamps), the controller's largest sensor → command latency, and the
//! samples the drive held or replaced by the safe action; the same in a window as long just
//! before each join (nothing joining: the loop's normal), and the driver's p99 gap over the
//! whole run.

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
}

/// Why the benchmark gave no table.
#[derive(Debug, thiserror::Error)]
pub enum JoinError {
    /// `--joins` out of [`JOINS`].
    #[error("--joins {0}: allowed: {lo} to {hi}", lo = JOINS.start(), hi = JOINS.end())]
    Joins(usize),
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

/// Who joins.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Joiner {
    /// `controller --standalone`: subscribes, publishes commands and events.
    Controller,
    /// `recorder --standalone`: subscribes to every channel.
    Recorder,
    /// `flexhil fault reset`: the operator's request.
    FaultReset,
}

impl Joiner {
    /// The joiner of join `i`, in turn.
    pub fn nth(i: usize) -> Joiner {
        [Joiner::Controller, Joiner::Recorder, Joiner::FaultReset][i % 3]
    }

    /// Its name in the table.
    pub fn name(self) -> &'static str {
        match self {
            Joiner::Controller => "controller --standalone",
            Joiner::Recorder => "recorder --standalone",
            Joiner::FaultReset => "flexhil fault reset",
        }
    }

    fn command(self, o: &JoinOptions, domain: &str, scratch: &Path) -> Command {
        let stay = STAY_S.to_string();
        let mut c = match self {
            Joiner::Controller => Command::new(o.bin_dir.join("controller")),
            Joiner::Recorder => Command::new(o.bin_dir.join("recorder")),
            Joiner::FaultReset => Command::new(o.bin_dir.join("flexhil")),
        };
        match self {
            Joiner::FaultReset => c.args(["fault", "--domain", domain, "reset"]),
            _ => c
                .args(["--domain", domain, "--standalone", "--no-rt"])
                .args(["--duration", &stay])
                .arg("--out")
                .arg(scratch),
        };
        c.stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::null());
        c
    }
}

/// One join: who, and when on CLOCK_MONOTONIC (the clock of the samples' stamps).
#[derive(Debug, Clone, Copy)]
pub struct Join {
    /// Who joined.
    pub joiner: Joiner,
    /// When it was started, ns.
    pub start_ns: u64,
    /// When it had exited, ns.
    pub exit_ns: u64,
}

/// What the loop did in one window.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Window {
    /// The driver's largest gap: consecutive sensor samples' interval over the period, µs.
    pub driver_gap_us: f64,
    /// The controller's largest sensor → command latency (commands sent in the window), µs.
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
    /// One row per join whose window the recording covers.
    pub rows: Vec<Row>,
    /// The driver's p99 gap over the run outside the join windows, µs.
    pub driver_p99_gap_us: f64,
    /// The controller's p99 sensor → command latency over the run, µs.
    pub controller_p99_us: f64,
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
    let run_dir = o.out.join("run");
    let scratch = o.out.join("joiners");
    std::fs::create_dir_all(&scratch)
        .map_err(|e| JoinError::Run(format!("{}: {e}", scratch.display())))?;
    let domain = format!("join{}", std::process::id());
    let seconds = LEAD_S + o.joins as f64 * o.every_s + 1.0;
    let log = o.out.join("run.log");
    let file = |l: &Path| {
        std::fs::File::create(l).map_err(|e| JoinError::Run(format!("{}: {e}", l.display())))
    };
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
    .stdout(file(&log)?)
    .stderr(file(&o.out.join("run.stderr.log"))?);
    if let Some(c) = &o.config {
        run.arg("--config").arg(c);
    }
    if o.no_rt {
        run.arg("--no-rt");
    }
    let mut child = run
        .spawn()
        .map_err(|e| JoinError::Run(format!("starting flexhil run: {e}")))?;
    let joins = join_all(o, &domain, &scratch);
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
    Ok(analyse(&rec, &joins, run_dir))
}

/// Wait for the drive's activation, then join `o.joins` times, `o.every_s` apart.
fn join_all(o: &JoinOptions, domain: &str, scratch: &Path) -> Result<Vec<Join>, JoinError> {
    let t0 = Instant::now();
    let mut joins = Vec::with_capacity(o.joins);
    for i in 0..o.joins {
        let due = Duration::from_secs_f64(LEAD_S + i as f64 * o.every_s);
        std::thread::sleep(due.saturating_sub(t0.elapsed()));
        let joiner = Joiner::nth(i);
        let start_ns = flexhil_rt::now_ns();
        let mut c = joiner
            .command(o, domain, &scratch.join(i.to_string()))
            .spawn()
            .map_err(|e| JoinError::Run(format!("starting {}: {e}", joiner.name())))?;
        // a joiner that hangs is killed when its window would end
        let limit = Instant::now() + Duration::from_secs_f64(o.every_s * 0.5);
        let status = loop {
            match c.try_wait() {
                Ok(Some(s)) => break Some(s),
                Ok(None) if Instant::now() < limit => std::thread::sleep(Duration::from_millis(2)),
                _ => {
                    let _ = c.kill();
                    let _ = c.wait();
                    break None;
                }
            }
        };
        if status.is_none() {
            return Err(JoinError::Run(format!("{} did not exit", joiner.name())));
        }
        let exit_ns = flexhil_rt::now_ns();
        joins.push(Join {
            joiner,
            start_ns,
            exit_ns,
        });
    }
    Ok(joins)
}

/// The loop in `[from_ns, to_ns)`, from the recording.
pub fn window(rec: &Run, from_ns: u64, to_ns: u64) -> Window {
    let period_ns = (rec.period_s() * 1e9) as u64;
    let mut w = Window::default();
    for pair in rec.sensor.windows(2) {
        let (a, b) = (&pair[0], &pair[1]);
        if b.t_mono_ns < from_ns || b.t_mono_ns >= to_ns {
            continue;
        }
        let gap = b
            .t_mono_ns
            .saturating_sub(a.t_mono_ns)
            .saturating_sub(period_ns);
        w.driver_gap_us = w.driver_gap_us.max(gap as f64 * 1e-3);
        if b.status & (status::COMMAND_HELD | status::SAFE_ACTION) != 0 {
            w.held += 1;
        }
        if b.status & status::SAFE_ACTION != 0 {
            w.safe += 1;
        }
    }
    for c in &rec.command {
        if c.t_send_ns >= from_ns && c.t_send_ns < to_ns {
            let lat = c.t_send_ns.saturating_sub(c.t_recv_ns);
            let us = sensor_to_command_us(rec, c).unwrap_or(lat as f64 * 1e-3);
            w.controller_us = w.controller_us.max(us);
        }
    }
    w
}

/// A command's latency from the stamp of the sample it answers, µs (the sample found by its
/// `seq`; the recording holds them in order).
fn sensor_to_command_us(rec: &Run, c: &flexhil_wire::TorqueCommandSample) -> Option<f64> {
    let i = rec
        .sensor
        .binary_search_by_key(&c.answers_seq, |s| s.seq)
        .ok()?;
    Some(c.t_send_ns.saturating_sub(rec.sensor[i].t_mono_ns) as f64 * 1e-3)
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
    let mut gaps: Vec<u64> = rec
        .sensor
        .windows(2)
        .filter(|p| !inside(p[1].t_mono_ns))
        .map(|p| {
            p[1].t_mono_ns
                .saturating_sub(p[0].t_mono_ns)
                .saturating_sub(period_ns)
        })
        .collect();
    let mut lats: Vec<u64> = rec
        .command
        .iter()
        .filter_map(|c| sensor_to_command_us(rec, c).map(|us| (us * 1e3) as u64))
        .collect();
    JoinBench {
        rows,
        driver_p99_gap_us: p99(&mut gaps) as f64 * 1e-3,
        controller_p99_us: p99(&mut lats) as f64 * 1e-3,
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

    /// Safe-action samples in the join windows.
    pub fn safe_in_joins(&self) -> u64 {
        self.rows.iter().map(|r| r.joined.safe).sum()
    }
}

/// Its `Display` on stdout, exit code 0.
impl flexhil_rt::Outcome for JoinBench {}

impl std::fmt::Display for JoinBench {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "{} joins measured (period {:.0} µs; a window: from the joiner's start to {} ms \
             after it exited; quiet: a window as long just before it)",
            self.rows.len(),
            self.period_us,
            AFTER_NS / 1_000_000
        );
        let _ = writeln!(s, "\n| joiner | windows | driver's largest gap, µs (quiet) | controller's largest sensor → command, µs (quiet) | held / safe samples (quiet) |");
        let _ = writeln!(s, "|---|---|---|---|---|");
        for kind in [Joiner::Controller, Joiner::Recorder, Joiner::FaultReset] {
            let rows: Vec<&Row> = self.rows.iter().filter(|r| r.join.joiner == kind).collect();
            if rows.is_empty() {
                continue;
            }
            let max = |q: bool, g: &dyn Fn(&Window) -> f64| {
                rows.iter()
                    .map(|r| g(if q { &r.quiet } else { &r.joined }))
                    .fold(0.0, f64::max)
            };
            let sum = |q: bool, g: &dyn Fn(&Window) -> u64| -> u64 {
                rows.iter()
                    .map(|r| g(if q { &r.quiet } else { &r.joined }))
                    .sum()
            };
            let _ = writeln!(
                s,
                "| {} | {} | {:.0} ({:.0}) | {:.0} ({:.0}) | {} / {} ({} / {}) |",
                kind.name(),
                rows.len(),
                max(false, &|w| w.driver_gap_us),
                max(true, &|w| w.driver_gap_us),
                max(false, &|w| w.controller_us),
                max(true, &|w| w.controller_us),
                sum(false, &|w| w.held),
                sum(false, &|w| w.safe),
                sum(true, &|w| w.held),
                sum(true, &|w| w.safe),
            );
        }
        let _ = writeln!(
            s,
            "\nthe run outside the windows: driver's p99 gap {:.0} µs, controller's p99 \
             sensor → command {:.0} µs",
            self.driver_p99_gap_us, self.controller_p99_us
        );
        let _ = writeln!(
            s,
            "largest gap over all joins: driver {:.0} µs (quiet windows {:.0} µs); safe-action \
             samples in the join windows: {}",
            self.largest(false, |w| w.driver_gap_us),
            self.largest(true, |w| w.driver_gap_us),
            self.safe_in_joins()
        );
        let _ = write!(s, "the run: {}", self.run_dir.display());
        f.write_str(&s)
    }
}
