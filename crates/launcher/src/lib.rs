//! `flexhil run`: one command for the whole process set.
//!
//! 1. load the scenario and make the run folder (`config.toml`, the children's logs, reports);
//! 2. start `recorder`, `controller` and the driver (`plant-emulator`, or the scenario's or
//!    `--driver` command) in that order, each in its own process
//!    group with `PR_SET_PDEATHSIG` (they stop if the launcher dies), waiting for each one's
//!    `Ready` event before the next (the plant, the clock, comes last);
//! 3. supervise: a live status line, a failed child ends the run;
//! 4. stop in the reverse order with SIGINT (SIGKILL after a timeout), reap every child;
//! 5. remove the domain's shared memory and print the summary.
#![deny(missing_docs)]

use flexhil_config::Scenario;
use flexhil_figures::Figures;
use flexhil_hil::recorder::RecorderReport;
use flexhil_timing::TimingReport;
use flexhil_wire::{service, EventKind, EventSample, SensorSample, Source, TelemetrySample};
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Options of one run.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Scenario file (`None`: the default).
    pub config: Option<PathBuf>,
    /// Run length, s (`None`: the scenario's).
    pub duration_s: Option<f64>,
    /// Run folder (`None`: `runs/<domain>`).
    pub out: Option<PathBuf>,
    /// Domain (`None`: a fresh one from the pid and the clock).
    pub domain: Option<String>,
    /// Start the children with `--no-rt`.
    pub no_rt: bool,
    /// The driver command in the emulator's place (`None`: the scenario's `hil.driver`, and
    /// when that is empty `plant-emulator`).
    pub driver: Option<Vec<String>>,
    /// Where the sibling binaries are.
    pub bin_dir: PathBuf,
    /// Show the live status line.
    pub status_line: bool,
    /// Set by Ctrl-C.
    pub stop: Arc<AtomicBool>,
}

/// Why a run could not be done.
#[derive(Debug, thiserror::Error)]
pub enum LaunchError {
    /// Bad scenario (exit code 2).
    #[error(transparent)]
    Config(#[from] flexhil_config::ConfigError),
    /// Bad domain (exit code 2).
    #[error(transparent)]
    Domain(#[from] flexhil_wire::DomainError),
    /// A sibling binary is missing.
    #[error("{0} not found beside flexhil: build the whole workspace (`cargo build --release`)")]
    MissingBinary(PathBuf),
    /// A child could not be started.
    #[error("starting {name}: {source}")]
    Spawn {
        /// The process.
        name: &'static str,
        /// The cause.
        source: std::io::Error,
    },
    /// A child did not report ready in time.
    #[error("{name} did not report ready within {seconds} s (see {log})")]
    NotReady {
        /// The process.
        name: &'static str,
        /// The timeout.
        seconds: u64,
        /// Its log file.
        log: String,
    },
    /// iceoryx2 refused.
    #[error(transparent)]
    Port(#[from] flexhil_wire::ports::PortError),
    /// The run folder cannot be made (exit code 2).
    #[error("--out {path}: cannot make the run folder: {source}")]
    OutDir {
        /// The folder.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A file of the run folder.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
}

impl LaunchError {
    /// 2 for bad input, 1 otherwise.
    pub fn exit_code(&self) -> u8 {
        match self {
            LaunchError::Config(_) | LaunchError::Domain(_) | LaunchError::OutDir { .. } => 2,
            _ => 1,
        }
    }
}

/// The processes, in start order: the driver, the clock, comes last.
const CHILDREN: [(&str, Source); 3] = [
    ("recorder", Source::Recorder),
    ("controller", Source::Controller),
    ("driver", Source::Plant),
];

/// The program and leading arguments of a child: the sibling binary, or for the driver the
/// configured command.
fn command_of(
    o: &RunOptions,
    name: &'static str,
    driver: &[String],
) -> Result<(PathBuf, Vec<String>), LaunchError> {
    if name == "driver" && !driver.is_empty() {
        let p = PathBuf::from(&driver[0]);
        return Ok((p, driver[1..].to_vec()));
    }
    let bin = if name == "driver" {
        "plant-emulator"
    } else {
        name
    };
    let exe = o.bin_dir.join(bin);
    if !exe.is_file() {
        return Err(LaunchError::MissingBinary(exe));
    }
    Ok((exe, Vec::new()))
}

/// How one child ended.
#[derive(Debug, Clone)]
pub struct ChildEnd {
    /// The process.
    pub name: &'static str,
    /// Its exit status (`None`: could not be reaped).
    pub status: Option<ExitStatus>,
    /// It had to be killed.
    pub killed: bool,
    /// It ended before it was asked to.
    pub died_early: bool,
}

/// What a finished run produced.
#[derive(Debug)]
pub struct RunOutcome {
    /// The domain.
    pub domain: String,
    /// The run folder.
    pub out: PathBuf,
    /// How each child ended.
    pub children: Vec<ChildEnd>,
    /// Timing reports of plant and controller (if written).
    pub timing: Vec<TimingReport>,
    /// The recorder's counts.
    pub recorder: Option<RecorderReport>,
    /// The paper's figures from the ground truth.
    pub figures: Option<Figures>,
    /// Shared-memory files of the domain left after clean-up (should be empty).
    pub leftover_files: Vec<PathBuf>,
    /// The run was interrupted by Ctrl-C.
    pub interrupted: bool,
}

impl RunOutcome {
    /// Every child exited cleanly by itself after being asked to stop.
    pub fn success(&self) -> bool {
        self.children
            .iter()
            .all(|c| !c.killed && !c.died_early && c.status.is_some_and(|s| s.success()))
    }
}

fn fresh_domain() -> String {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.subsec_nanos())
        .unwrap_or(0);
    format!("run{}x{:x}", std::process::id(), nanos & 0xffffff)
}

#[allow(clippy::too_many_arguments)]
fn spawn(
    o: &RunOptions,
    name: &'static str,
    driver: &[String],
    domain: &str,
    config: &Path,
    out: &Path,
    limit_s: f64,
) -> Result<Child, LaunchError> {
    let (exe, lead) = command_of(o, name, driver)?;
    let log = out.join(format!("{name}.log"));
    let err =
        std::fs::File::create(&log).map_err(|source| LaunchError::Io { path: log, source })?;
    let mut cmd = Command::new(&exe);
    cmd.args(&lead)
        .args(["--domain", domain, "--config"])
        .arg(config)
        .arg("--out")
        .arg(out)
        // a dead-man's limit: a child never outlives a lost launcher by long
        .args(["--duration", &format!("{limit_s}")])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(err)
        .process_group(0);
    if o.no_rt {
        cmd.arg("--no-rt");
    }
    // SAFETY: prctl is async-signal-safe; it only asks for SIGTERM when the launcher dies.
    unsafe {
        cmd.pre_exec(|| {
            libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM);
            Ok(())
        });
    }
    cmd.spawn()
        .map_err(|source| LaunchError::Spawn { name, source })
}

fn stop_child(c: &mut Child, timeout: Duration) -> (Option<ExitStatus>, bool) {
    if let Ok(Some(s)) = c.try_wait() {
        return (Some(s), false);
    }
    // SAFETY: signalling our own child by pid.
    unsafe { libc::kill(c.id() as i32, libc::SIGINT) };
    let t = Instant::now();
    while t.elapsed() < timeout {
        if let Ok(Some(s)) = c.try_wait() {
            return (Some(s), false);
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let _ = c.kill();
    (c.wait().ok(), true)
}

fn read_json<T: serde::de::DeserializeOwned>(p: &Path) -> Option<T> {
    serde_json::from_str(&std::fs::read_to_string(p).ok()?).ok()
}

/// Run the process set.
pub fn run(o: &RunOptions) -> Result<RunOutcome, LaunchError> {
    let scenario = Scenario::load_or_default(o.config.as_deref())?;
    let duration = o.duration_s.unwrap_or(scenario.run.duration_s);
    let domain = o.domain.clone().unwrap_or_else(fresh_domain);
    flexhil_wire::domain_prefix(&domain)?;
    let out = o
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("runs").join(&domain));
    std::fs::create_dir_all(&out).map_err(|source| LaunchError::OutDir {
        path: out.clone(),
        source,
    })?;
    let cfg_path = out.join("config.toml");
    std::fs::write(&cfg_path, scenario.to_toml()).map_err(|source| LaunchError::Io {
        path: cfg_path.clone(),
        source,
    })?;

    let driver = o
        .driver
        .clone()
        .unwrap_or_else(|| scenario.hil.driver.clone());
    let result = supervise(o, &driver, &domain, &cfg_path, &out, duration);
    // whatever happened: no shared memory left behind
    let _ = flexhil_wire::remove_domain_files(&domain);
    let mut outcome = result?;
    outcome.leftover_files = flexhil_wire::domain_files(&domain);
    Ok(outcome)
}

fn supervise(
    o: &RunOptions,
    driver: &[String],
    domain: &str,
    cfg: &Path,
    out: &Path,
    duration: f64,
) -> Result<RunOutcome, LaunchError> {
    let node = flexhil_wire::ports::node(domain, "launcher")?;
    let events = flexhil_wire::ports::subscriber::<EventSample>(&node, service::EVENTS, 4096)?;
    let sensor = flexhil_wire::ports::subscriber::<SensorSample>(&node, service::SENSOR, 64)?;
    let telemetry =
        flexhil_wire::ports::subscriber::<TelemetrySample>(&node, service::TELEMETRY, 64)?;
    let limit = duration + 30.0;
    let mut children: Vec<(&'static str, Child)> = Vec::new();
    let mut misses = 0u64;
    let mut ready_error = None;
    for (name, source) in CHILDREN {
        match spawn(o, name, driver, domain, cfg, out, limit) {
            Ok(c) => children.push((name, c)),
            Err(e) => {
                ready_error = Some(e);
                break;
            }
        }
        let t = Instant::now();
        let mut ready = false;
        while t.elapsed() < Duration::from_secs(15) && !o.stop.load(Ordering::Relaxed) {
            while let Ok(Some(e)) = events.receive() {
                if e.source == source as u32 && e.kind == EventKind::Ready as u32 {
                    ready = true;
                }
            }
            if ready
                || children
                    .last_mut()
                    .is_some_and(|c| c.1.try_wait().ok().flatten().is_some())
            {
                break;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        if !ready {
            ready_error = Some(LaunchError::NotReady {
                name,
                seconds: 15,
                log: out.join(format!("{name}.log")).display().to_string(),
            });
            break;
        }
    }

    let bar = if o.status_line && ready_error.is_none() {
        let b = indicatif::ProgressBar::new_spinner();
        b.enable_steady_tick(Duration::from_millis(250));
        Some(b)
    } else {
        None
    };
    let t0 = Instant::now();
    let mut died_early: Vec<&'static str> = Vec::new();
    let (mut ticks, mut e1, mut force) = (0u64, 0.0f64, 0.0f64);
    while ready_error.is_none()
        && !o.stop.load(Ordering::Relaxed)
        && t0.elapsed().as_secs_f64() < duration
    {
        std::thread::sleep(Duration::from_millis(50));
        while let Ok(Some(e)) = events.receive() {
            if e.kind == EventKind::DeadlineMiss as u32 {
                misses += 1;
            }
        }
        while let Ok(Some(s)) = sensor.receive() {
            ticks = s.seq + 1;
        }
        while let Ok(Some(t)) = telemetry.receive() {
            e1 = t.e_rad[0];
            force = t.force_estimate_n;
        }
        for (name, c) in children.iter_mut() {
            if c.try_wait().ok().flatten().is_some() {
                died_early.push(name);
            }
        }
        if !died_early.is_empty() {
            break;
        }
        if let Some(b) = &bar {
            b.set_message(format!(
                "{:6.1} s / {duration:.0} s   ticks {ticks:>7}   misses {misses:>4}   f_n {force:7.3} N   e1 {e1:+.2e} rad",
                t0.elapsed().as_secs_f64()
            ));
        }
    }
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let interrupted = o.stop.load(Ordering::Relaxed);
    // stop the clock first, then the controller, then the recorder (it drains what is left)
    let mut ends = Vec::new();
    for (name, mut c) in children.into_iter().rev() {
        let (status, killed) = stop_child(&mut c, Duration::from_secs(5));
        ends.push(ChildEnd {
            name,
            status,
            killed,
            died_early: died_early.contains(&name),
        });
    }
    drop((events, sensor, telemetry, node));
    if let Some(e) = ready_error {
        return Err(e);
    }
    let timing = ["driver", "controller"]
        .iter()
        .filter_map(|n| read_json::<TimingReport>(&out.join(format!("timing-{n}.json"))))
        .collect();
    Ok(RunOutcome {
        domain: domain.to_string(),
        out: out.to_path_buf(),
        children: ends,
        timing,
        recorder: read_json(&out.join("recorder.json")),
        figures: read_json(&out.join("figures.json")),
        leftover_files: Vec::new(),
        interrupted,
    })
}

impl std::fmt::Display for RunOutcome {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(f, "run {} in {}", self.domain, self.out.display())?;
        for c in &self.children {
            let how = match (&c.status, c.killed, c.died_early) {
                (_, true, _) => "killed after the stop timeout".to_string(),
                (Some(s), _, true) => format!("ended early: {s}"),
                (Some(s), _, _) => format!("{s}"),
                (None, _, _) => "not reaped".to_string(),
            };
            writeln!(f, "  {:<15} {how}", c.name)?;
        }
        if let Some(fig) = &self.figures {
            writeln!(f, "{fig}")?;
        }
        for t in &self.timing {
            writeln!(
                f,
                "{}: {} ticks, {} deadline misses, {} skipped ticks",
                t.process, t.ticks, t.deadline_misses, t.skipped_ticks
            )?;
            writeln!(
                f,
                "  {:<24} {:>9} {:>9} {:>9} {:>9}  (µs)",
                "", "p50", "p99", "p99.9", "max"
            )?;
            for s in &t.series {
                let us = |ns: u64| ns as f64 / 1e3;
                writeln!(
                    f,
                    "  {:<24} {:>9.1} {:>9.1} {:>9.1} {:>9.1}",
                    s.name,
                    us(s.p50_ns),
                    us(s.p99_ns),
                    us(s.p999_ns),
                    us(s.max_ns)
                )?;
            }
        }
        if let Some(r) = &self.recorder {
            let n = |t: &str| r.stream(t).map(|s| s.received).unwrap_or(0);
            writeln!(
                f,
                "recorder: {} sensor, {} command, {} truth samples, {} lost; {}",
                n(service::SENSOR),
                n(service::COMMAND),
                n(service::TRUTH),
                r.total_gaps,
                self.out.join("run.mcap").display()
            )?;
        }
        if !self.leftover_files.is_empty() {
            writeln!(f, "warning: shared memory left: {:?}", self.leftover_files)?;
        }
        Ok(())
    }
}
