//! `flexhil bench jitter`: in one invocation, alternating A B C D A B C D …, the machine's
//! timer (cyclictest, same interval, priority and length), the architecture's floor (a bare
//! loop: the same two processes, services, QoS and priorities, a drive with no physics and
//! an open-loop controller whose step is a table lookup, no recorder) and the rig
//! (`flexhil run`, recording on, then off); per rate one table, then the ratios per round and
//! their medians against the targets, the machine and its settings. Histograms
//! (`jitter.json`) and a picture per rate go to the output folder.
#![deny(missing_docs)]

pub mod bench;
mod breakdown;
pub mod cyclictest;
pub mod join;
pub mod layouts;
mod limit;
pub mod probe;
pub mod viewer;

pub use breakdown::Breakdown;
pub use layouts::{Layout, Placement};

use flexhil_rt::timing::{SeriesSummary, TimingReport};
use flexhil_scenario::config::{ControllerKind, Scenario, ScheduleEntry};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// What to measure.
#[derive(Debug, Clone)]
pub struct JitterOptions {
    /// Tick rates, Hz (e.g. 1000, 10000).
    pub rates_hz: Vec<f64>,
    /// Length of each measurement, s.
    pub seconds: f64,
    /// Rounds of A B C D.
    pub rounds: usize,
    /// Output folder (`None`: [`bench::default_out`]).
    pub out: Option<PathBuf>,
    /// Without SCHED_FIFO, mlockall, DMA latency.
    pub no_rt: bool,
    /// The base scenario (`None`: the default).
    pub config: Option<PathBuf>,
    /// Where `flexhil` and `plant-emulator` are.
    pub bin_dir: PathBuf,
    /// Ctrl-C.
    pub stop: Arc<AtomicBool>,
    /// Also the rig with the shadow plant beside the drive (`--with shadow`).
    pub with_shadow: bool,
    /// Also the rig with the live view and a viewer subscribed to every channel (`--with
    /// viewer`).
    pub with_viewer: bool,
    /// Also the rig (recording on) in each of these layouts, as [`layouts::parse`] reads them
    /// (`one-each/spin`, `all`): CPU placement and the controller's wait (`--layout`).
    pub layouts: Vec<String>,
}

/// Why the benchmark could not run.
#[derive(Debug, thiserror::Error)]
pub enum JitterError {
    /// The base scenario does not load.
    #[error(transparent)]
    Config(#[from] flexhil_scenario::config::ConfigError),
    /// A rate is not allowed.
    #[error("--rate {0}: allowed: 10 to 20000 Hz")]
    Rate(f64),
    /// A layout is not one of [`layouts::ALL`].
    #[error("{0}")]
    Layout(String),
    /// A file could not be written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A measurement failed (the command and why).
    #[error("{0}")]
    Run(String),
}

/// What was measured.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Subject {
    /// cyclictest, one thread.
    Cyclictest,
    /// cyclictest, one thread per real-time process of the loop (its priority and CPU), at
    /// once.
    CyclictestThreads,
    /// The two-thread probe: one thread per real-time process, every tick stamped.
    Probe,
    /// The bare two-process loop.
    Bare,
    /// The rig, recording on.
    Rig,
    /// The rig, recording off.
    RigNoRecord,
    /// The rig, recording on, with the shadow plant.
    RigShadow,
    /// The rig, recording on, with the live view and a subscribed viewer.
    RigViewer,
    /// The rig, recording on, in a layout of [`layouts::ALL`] (its index).
    Layout(usize),
}

impl Subject {
    fn name(self) -> &'static str {
        match self {
            Subject::Cyclictest => "cyclictest",
            Subject::CyclictestThreads => "cyclictest, a thread per process",
            Subject::Probe => "two-thread probe",
            Subject::Bare => "bare loop",
            Subject::Rig => "rig",
            Subject::RigNoRecord => "rig, no recorder",
            Subject::RigShadow => "rig + shadow",
            Subject::RigViewer => "rig + viewer",
            Subject::Layout(i) => layouts::ALL.get(i).map_or("rig, a layout", |l| l.name),
        }
    }
}

/// One measurement.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Measurement {
    /// What.
    pub subject: Subject,
    /// Round, from 1.
    pub round: usize,
    /// Wake-up lateness (cyclictest: its latency; loop and rig: the driver's), budget the period.
    pub wake: SeriesSummary,
    /// Sensor sample → command (loop and rig).
    pub sensor_to_command: Option<SeriesSummary>,
    /// The driver's deadline misses (loop and rig).
    pub misses: Option<u64>,
    /// Ticks.
    pub ticks: u64,
    /// The controller's compute per step (loop and rig): the sample's receive, the law's
    /// step, the command's stamp.
    pub controller_compute: Option<SeriesSummary>,
    /// The law's step alone (the rig).
    #[serde(default)]
    pub controller_step: Option<SeriesSummary>,
    /// The driver's compute per tick: lifecycle, the drive, publishing (loop and rig).
    pub driver_compute: Option<SeriesSummary>,
    /// The drive's own part of it (`drive_ns`): for the rig the plant step (physics and
    /// sensors), for the bare loop the null drive (loop and rig).
    pub plant_step: Option<SeriesSummary>,
    /// With the viewer: the sensor samples it received of those published.
    #[serde(default)]
    pub viewer_sensor: Option<(u64, u64)>,
    /// A thread per process (cyclictest's, the probe's): each thread's wakes later than a
    /// period.
    #[serde(default)]
    pub late_threads: Option<Vec<u64>>,
    /// The probe: the ticks on which any of its threads woke later than a period.
    #[serde(default)]
    pub late_union: Option<u64>,
    /// A recorded rig run: its misses and late wakes by the stage that used the budget.
    #[serde(default)]
    pub breakdown: Option<Breakdown>,
}

impl Measurement {
    /// A measurement of the machine alone (no loop): its wakes.
    fn machine(subject: Subject, round: usize, wake: SeriesSummary) -> Measurement {
        Measurement {
            subject,
            round,
            ticks: wake.count,
            wake,
            sensor_to_command: None,
            misses: None,
            controller_compute: None,
            controller_step: None,
            driver_compute: None,
            plant_step: None,
            viewer_sensor: None,
            late_threads: None,
            late_union: None,
            breakdown: None,
        }
    }

    /// Its wakes later than a period: the union for the probe, the sum of the threads for
    /// cyclictest's threads.
    pub fn late(&self) -> u64 {
        self.late_union
            .or_else(|| self.late_threads.as_ref().map(|v| v.iter().sum()))
            .unwrap_or(self.wake.over_budget)
    }

    /// A count per 100 000 of its ticks.
    fn per_100k(&self, n: u64) -> f64 {
        n as f64 * 1e5 / self.ticks.max(1) as f64
    }
}

/// Everything of one rate.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RateResult {
    /// Hz.
    pub rate_hz: f64,
    /// ns.
    pub period_ns: u64,
    /// In the order measured.
    pub measurements: Vec<Measurement>,
}

/// The benchmark's result.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Jitter {
    /// Per rate.
    pub rates: Vec<RateResult>,
    /// The machine and the settings used.
    pub machine: Vec<(String, String)>,
    /// Notes (cyclictest missing, a failed run).
    pub notes: Vec<String>,
}

/// The scenario at `rate_hz`: the period, and the watchdog scaled with it (deadline and hold
/// are in ticks already).
fn at_rate(base: &Scenario, rate_hz: f64) -> Scenario {
    let mut s = base.clone();
    let period = 1.0 / rate_hz;
    let scale = period / base.timing.control_period_s;
    s.timing.control_period_s = period;
    s.timing.max_step_s = s.timing.max_step_s.min(period);
    s.hil.watchdog_ms = ((base.hil.watchdog_ms as f64 * scale).round() as u64).max(1);
    s
}

fn bare(s: &Scenario) -> Scenario {
    let mut b = s.clone();
    b.controller.kind = ControllerKind::OpenLoop;
    b.controller.open_loop.schedule = vec![ScheduleEntry {
        t_s: 0.0,
        tau_n_m: [0.0, 0.0],
    }];
    b
}

fn write(path: &Path, text: &str) -> Result<(), JitterError> {
    std::fs::write(path, text).map_err(|source| JitterError::Io {
        path: path.to_path_buf(),
        source,
    })
}

fn read_timing(path: &Path) -> Option<TimingReport> {
    serde_json::from_str(&std::fs::read_to_string(path).ok()?).ok()
}

/// One `flexhil run` of `config` into `dir`.
/// The driver's and the controller's timing of a run, and with a viewer the sensor samples it
/// received of those published.
type RigRun = (TimingReport, TimingReport, Option<(u64, u64)>);

/// What runs beside the rig.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Beside {
    Nothing,
    Shadow,
    Viewer,
}

/// One of the rig's runs of a round: which scenario file, recorded or not, the bare driver or
/// the emulator, what runs beside it, and the tag that names its domain and folder.
struct RigSpec<'a> {
    subject: Subject,
    config: &'a Path,
    record: bool,
    bare_driver: bool,
    tag: &'static str,
    beside: Beside,
}

/// The `flexhil run` of `spec` into `dir` (domain `jit<pid><domain_tag>`), and the viewer
/// it serves when one is to watch.
fn rig_command(
    o: &JitterOptions,
    spec: &RigSpec,
    dir: &Path,
    domain_tag: &str,
) -> Result<(Command, Option<viewer::Viewer>), JitterError> {
    let mut cmd = Command::new(o.bin_dir.join("flexhil"));
    cmd.arg("run")
        .arg("--config")
        .arg(spec.config)
        .arg("--out")
        .arg(dir);
    cmd.args([
        "--duration",
        &o.seconds.to_string(),
        "--domain",
        &format!("jit{}{domain_tag}", std::process::id()),
    ]);
    if o.no_rt {
        cmd.arg("--no-rt");
    }
    if !spec.record {
        cmd.arg("--no-record");
    }
    if spec.bare_driver {
        cmd.arg("--driver").arg(format!(
            "{} --bare",
            o.bin_dir.join("plant-emulator").display()
        ));
    }
    let mut watcher = None;
    match spec.beside {
        Beside::Nothing => {}
        Beside::Shadow => {
            cmd.arg("--shadow");
        }
        Beside::Viewer => {
            let port = free_port()?;
            cmd.args(["--live", &format!("127.0.0.1:{port}"), "--live-wait", "15"]);
            watcher = Some(viewer::Viewer::spawn(
                &format!("ws://127.0.0.1:{port}"),
                false,
                std::time::Duration::from_secs(20),
            ));
        }
    }
    Ok((cmd, watcher))
}

/// Run `spec` into `dir`: its log kept as `run.log`, its timing reports read.
fn run_rig(
    o: &JitterOptions,
    spec: &RigSpec,
    dir: &Path,
    domain_tag: &str,
) -> Result<RigRun, JitterError> {
    let (mut cmd, watcher) = rig_command(o, spec, dir, domain_tag)?;
    let out = cmd
        .output()
        .map_err(|e| JitterError::Run(format!("flexhil run: {e}")))?;
    let seen = watcher.map(|w| w.finish());
    let _ = std::fs::write(
        dir.join(flexhil_runfolder::files::RUN_LOG),
        [&out.stdout[..], &out.stderr[..]].concat(),
    );
    if !matches!(out.status.code(), Some(0) | Some(3)) {
        return Err(JitterError::Run(format!(
            "flexhil run for {} exited with {}: see {}",
            dir.display(),
            out.status,
            dir.join(flexhil_runfolder::files::RUN_LOG).display()
        )));
    }
    let d = read_timing(&dir.join(flexhil_rt::run_files::TIMING_DRIVER));
    let c = read_timing(&dir.join(flexhil_rt::run_files::TIMING_CONTROLLER));
    let viewer_sensor = match (&seen, &d) {
        (Some(v), Some(d)) => Some((
            v.messages
                .get(flexhil_wire::service::SENSOR)
                .copied()
                .unwrap_or(0),
            d.ticks,
        )),
        _ => None,
    };
    match (d, c) {
        (Some(d), Some(c)) => Ok((d, c, viewer_sensor)),
        _ => Err(JitterError::Run(format!(
            "{}: no timing reports",
            dir.display()
        ))),
    }
}

/// A TCP port free on the loopback now.
fn free_port() -> Result<u16, JitterError> {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .map_err(|e| JitterError::Run(format!("no free port for the live view: {e}")))
}

fn from_reports(subject: Subject, round: usize, d: TimingReport, c: TimingReport) -> Measurement {
    Measurement {
        subject,
        round,
        wake: d.series("wake_lateness_ns").cloned().unwrap_or_else(empty),
        sensor_to_command: c.series("sensor_to_command_ns").cloned(),
        misses: Some(d.deadline_misses),
        ticks: d.ticks,
        controller_compute: c.series("compute_ns").cloned(),
        controller_step: c.series("step_ns").cloned(),
        driver_compute: d.series("compute_ns").cloned(),
        plant_step: d.series("drive_ns").cloned(),
        viewer_sensor: None,
        late_threads: None,
        late_union: None,
        breakdown: None,
    }
}

fn empty() -> SeriesSummary {
    flexhil_rt::timing::Series::new("empty").summary()
}

/// Run the benchmark; `progress(done, total, what)` before each measurement.
pub fn run(
    o: &JitterOptions,
    mut progress: impl FnMut(usize, usize, &str),
) -> Result<Jitter, JitterError> {
    for &r in &o.rates_hz {
        if !(r.is_finite() && (10.0..=20_000.0).contains(&r)) {
            return Err(JitterError::Rate(r));
        }
    }
    let mut layouts = Vec::new();
    for l in &o.layouts {
        layouts.extend(layouts::parse(l).map_err(JitterError::Layout)?);
    }
    layouts.dedup();
    let base = Scenario::load_or_default(o.config.as_deref())?;
    std::fs::create_dir_all(o.out_dir()).map_err(|source| JitterError::Io {
        path: o.out_dir(),
        source,
    })?;
    let ct = cyclictest::find();
    let mut notes = Vec::new();
    if ct.is_none() {
        notes.push(cyclictest::INSTALL.to_string());
    }
    let prio = base.hil.plant_rt.fifo_priority;
    let per_round = 2 * usize::from(ct.is_some())
        + 4
        + usize::from(o.with_shadow)
        + usize::from(o.with_viewer)
        + layouts.len();
    let total = o.rates_hz.len() * o.rounds * per_round;
    let mut bench = Bench {
        o,
        cyclictest: ct.as_deref(),
        prio,
        done: 0,
        total,
        notes: &mut notes,
        progress: &mut progress,
        layouts,
    };
    let mut rates = Vec::new();
    for &rate in &o.rates_hz {
        rates.push(bench.rate(&base, rate)?);
    }
    let machine = machine(o, &base, ct.is_some(), prio);
    Ok(Jitter {
        rates,
        machine,
        notes,
    })
}

/// The machine and the settings the benchmark ran with, for the report's first table: the
/// machine as [`flexhil_rt::machine`] sees it, each process's real-time settings, the
/// controller's wait, how cyclictest was run (`cyclictest`: it is installed) and how long.
fn machine(
    o: &JitterOptions,
    base: &Scenario,
    cyclictest: bool,
    prio: Option<i32>,
) -> Vec<(String, String)> {
    let mut machine: Vec<(String, String)> = flexhil_rt::machine()
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect();
    machine.extend([
        (
            "driver real time".into(),
            if o.no_rt {
                "off (--no-rt)".into()
            } else {
                base.hil.plant_rt.to_string()
            },
        ),
        (
            "controller real time".into(),
            if o.no_rt {
                "off (--no-rt)".into()
            } else {
                base.hil.controller_rt.to_string()
            },
        ),
        (
            "controller wait".into(),
            base.hil.controller_wait.to_string(),
        ),
        (
            "cyclictest".into(),
            match (cyclictest, o.no_rt) {
                (false, _) => "not installed".into(),
                (true, true) => {
                    "-m -q, default scheduler (cyclictest sets /dev/cpu_dma_latency to 0)".into()
                }
                (true, false) => format!(
                    "-m -q -p{}, /dev/cpu_dma_latency 0 (its default)",
                    prio.unwrap_or(0)
                ),
            },
        ),
        (
            "a thread per process (cyclictest's and the probe's)".into(),
            limit::threads(o, base)
                .iter()
                .zip(["driver", "controller"])
                .map(|((p, c), who)| {
                    format!(
                        "{who}: {}, {}",
                        p.map_or("default scheduler".into(), |p| format!("SCHED_FIFO {p}")),
                        c.map_or("any CPU".into(), |c| format!("CPU {c}"))
                    )
                })
                .collect::<Vec<_>>()
                .join("; "),
        ),
        ("kernel probe".into(), breakdown::kernel_probe()),
        (
            "length".into(),
            format!(
                "{} s per measurement, {} rounds, alternating",
                o.seconds, o.rounds
            ),
        ),
    ]);
    machine
}

/// The benchmark under way: its options, cyclictest if installed, how far it is, its notes.
struct Bench<'a, 'p> {
    o: &'a JitterOptions,
    cyclictest: Option<&'a Path>,
    /// The driver's SCHED_FIFO priority, given to cyclictest.
    prio: Option<i32>,
    done: usize,
    total: usize,
    notes: &'a mut Vec<String>,
    progress: &'p mut dyn FnMut(usize, usize, &str),
    /// The layouts measured besides, indices into [`layouts::ALL`].
    layouts: Vec<usize>,
}

impl Bench<'_, '_> {
    /// Every round at `rate` Hz, into `rate-<rate>/` beside its rig and bare scenarios.
    fn rate(&mut self, base: &Scenario, rate: f64) -> Result<RateResult, JitterError> {
        let period_ns = flexhil_rt::period_ns(1.0 / rate);
        let dir = self.o.out_dir().join(format!("rate-{rate}"));
        std::fs::create_dir_all(&dir).map_err(|source| JitterError::Io {
            path: dir.clone(),
            source,
        })?;
        let rig = at_rate(base, rate);
        let rig_cfg = dir.join("rig.toml");
        write(&rig_cfg, &rig.to_toml())?;
        let bare_cfg = dir.join("bare.toml");
        write(&bare_cfg, &bare(&rig).to_toml())?;
        let layout_cfgs = layouts::write_scenarios(&self.layouts, &rig, &dir)?;
        let mut ms = Vec::new();
        for round in 1..=self.o.rounds {
            if self.o.stop.load(Ordering::Relaxed) {
                break;
            }
            let rd = dir.join(format!("round-{round}"));
            if let Some(exe) = self.cyclictest {
                self.cyclictest_round(exe, rate, round, period_ns, &rd, &mut ms)?;
                self.cyclictest_threads_round(exe, base, rate, round, period_ns, &rd, &mut ms);
            }
            self.probe_round(base, rate, round, period_ns, &mut ms);
            for spec in self.subjects(&rig_cfg, &bare_cfg, &layout_cfgs) {
                if self.o.stop.load(Ordering::Relaxed) {
                    break;
                }
                self.rig_round(&spec, rate, round, &rd, &mut ms);
            }
        }
        Ok(RateResult {
            rate_hz: rate,
            period_ns,
            measurements: ms,
        })
    }

    /// cyclictest at the period for the measurement's length: the machine's timer alone.
    fn cyclictest_round(
        &mut self,
        exe: &Path,
        rate: f64,
        round: usize,
        period_ns: u64,
        rd: &Path,
        ms: &mut Vec<Measurement>,
    ) -> Result<(), JitterError> {
        (self.progress)(
            self.done,
            self.total,
            &format!("{rate} Hz, round {round}: cyclictest"),
        );
        std::fs::create_dir_all(rd).map_err(|source| JitterError::Io {
            path: rd.to_path_buf(),
            source,
        })?;
        let p = if self.o.no_rt { None } else { self.prio };
        match cyclictest::run(
            exe,
            period_ns,
            self.o.seconds,
            p,
            &rd.join("cyclictest.log"),
        ) {
            Ok(m) => ms.push(Measurement::machine(Subject::Cyclictest, round, m.wake)),
            Err(e) => self.notes.push(e),
        }
        self.done += 1;
        Ok(())
    }

    /// The rig's runs of a round, in order: the bare loop, the rig, the rig unrecorded, and
    /// (if asked) with the shadow and with a viewer.
    fn subjects<'c>(
        &self,
        rig_cfg: &'c Path,
        bare_cfg: &'c Path,
        layout_cfgs: &'c [(usize, PathBuf)],
    ) -> Vec<RigSpec<'c>> {
        let spec = |subject, config, record, bare_driver, tag, beside| RigSpec {
            subject,
            config,
            record,
            bare_driver,
            tag,
            beside,
        };
        let mut v = vec![
            spec(
                Subject::Bare,
                bare_cfg,
                false,
                true,
                "bare",
                Beside::Nothing,
            ),
            spec(Subject::Rig, rig_cfg, true, false, "rig", Beside::Nothing),
            spec(
                Subject::RigNoRecord,
                rig_cfg,
                false,
                false,
                "norec",
                Beside::Nothing,
            ),
        ];
        if self.o.with_shadow {
            v.push(spec(
                Subject::RigShadow,
                rig_cfg,
                true,
                false,
                "shadow",
                Beside::Shadow,
            ));
        }
        if self.o.with_viewer {
            v.push(spec(
                Subject::RigViewer,
                rig_cfg,
                true,
                false,
                "viewer",
                Beside::Viewer,
            ));
        }
        for (i, cfg) in layout_cfgs {
            v.push(spec(
                Subject::Layout(*i),
                cfg,
                true,
                false,
                layouts::ALL[*i].tag,
                Beside::Nothing,
            ));
        }
        v
    }

    /// One run of the rig in `rd/<tag>`; a run that failed is a note, not the end of the bench.
    fn rig_round(
        &mut self,
        spec: &RigSpec,
        rate: f64,
        round: usize,
        rd: &Path,
        ms: &mut Vec<Measurement>,
    ) {
        (self.progress)(
            self.done,
            self.total,
            &format!("{rate} Hz, round {round}: {}", spec.subject.name()),
        );
        let sd = rd.join(spec.tag);
        let domain_tag = format!("{}{round}{}", rate as u64, spec.tag);
        let period_ns = flexhil_rt::period_ns(1.0 / rate);
        // the sentinels watch the machine beside every recorded run (their gaps explain it)
        let sentinels = spec
            .record
            .then(|| breakdown::sentinels(period_ns, self.o.seconds));
        let ran = run_rig(self.o, spec, &sd, &domain_tag);
        let gaps = sentinels.map(|s| s.finish());
        match ran {
            Ok((d, c, v)) => ms.push(Measurement {
                viewer_sensor: v,
                breakdown: gaps.and_then(|g| breakdown::of_run(&sd, period_ns, &g, self.notes)),
                ..from_reports(spec.subject, round, d, c)
            }),
            Err(e) => self.notes.push(e.to_string()),
        }
        self.done += 1;
    }
}

fn us(ns: u64) -> String {
    format!("{:.1}", ns as f64 * 1e-3)
}

fn median(mut v: Vec<f64>) -> Option<f64> {
    v.retain(|x| x.is_finite());
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    })
}

fn ratio(a: f64, b: f64) -> f64 {
    if b == 0.0 && a == 0.0 {
        1.0
    } else {
        a / b
    }
}

impl Jitter {
    /// The tables, ratios and targets as Markdown.
    pub fn markdown(&self) -> String {
        let mut t = String::new();
        let _ = writeln!(t, "Machine and settings:\n");
        for (k, v) in &self.machine {
            let _ = writeln!(t, "- {k}: {v}");
        }
        for n in &self.notes {
            let _ = writeln!(t, "- note: {n}");
        }
        for r in &self.rates {
            let _ = writeln!(
                t,
                "\n### {} Hz (period {} µs)\n",
                r.rate_hz,
                us(r.period_ns)
            );
            r.rounds_table(&mut t);
            r.viewer_lines(&mut t);
            r.ratios_table(&mut t);
            r.compute_line(&mut t);
            r.breakdown_table(&mut t);
            r.layouts_table(&mut t);
        }
        t
    }

    /// Write `jitter.md`, `jitter.json` and a picture per rate (PNG and SVG) into `out`.
    pub fn write(&self, out: &Path) -> Result<Vec<PathBuf>, JitterError> {
        let mut files = Vec::new();
        let md = out.join("jitter.md");
        write(
            &md,
            &format!("# flexhil bench jitter\n\n{}", self.markdown()),
        )?;
        files.push(md);
        let js = out.join("jitter.json");
        write(
            &js,
            &serde_json::to_string_pretty(self).expect("serialises"),
        )?;
        files.push(js);
        for r in &self.rates {
            files.extend(r.draw(out)?);
        }
        Ok(files)
    }
}

/// The subjects whose wake-up lateness the picture of a rate overlays, in its legend's order.
const WAKE_SUBJECTS: [Subject; 8] = [
    Subject::Cyclictest,
    Subject::CyclictestThreads,
    Subject::Probe,
    Subject::Bare,
    Subject::Rig,
    Subject::RigNoRecord,
    Subject::RigShadow,
    Subject::RigViewer,
];

/// The subjects whose sensor → command latency it overlays (those with a controller).
const S2C_SUBJECTS: [Subject; 5] = [
    Subject::Bare,
    Subject::Rig,
    Subject::RigNoRecord,
    Subject::RigShadow,
    Subject::RigViewer,
];

impl RateResult {
    /// Each of `subjects` measured at this rate, named, with its histogram of `f` merged over
    /// the rounds.
    fn overlaid(
        &self,
        subjects: &[Subject],
        f: fn(&Measurement) -> Option<&SeriesSummary>,
    ) -> Vec<crate::plot::Series<'static>> {
        let merged = |s: Subject| {
            let mut all: std::collections::BTreeMap<u64, u64> = Default::default();
            for m in self.measurements.iter().filter(|m| m.subject == s) {
                for &(v, n) in f(m).map_or(&[][..], |x| &x.histogram) {
                    *all.entry(v).or_insert(0) += n;
                }
            }
            all.into_iter().collect()
        };
        subjects
            .iter()
            .filter(|s| self.measurements.iter().any(|m| m.subject == **s))
            .map(|s| (s.name(), merged(*s)))
            .collect()
    }

    /// The rate's picture, `jitter-<rate>hz` (PNG and SVG) in `out`: the wake-up lateness of
    /// every subject measured and the sensor → command latency of the rigs, all rounds merged.
    fn draw(&self, out: &Path) -> Result<[PathBuf; 2], JitterError> {
        let stem = format!("jitter-{}hz", self.rate_hz);
        let wake = self.overlaid(&WAKE_SUBJECTS, |m| Some(&m.wake));
        let s2c = self.overlaid(&S2C_SUBJECTS, |m| m.sensor_to_command.as_ref());
        let title = format!("{} Hz: all rounds merged", self.rate_hz);
        let picture = crate::plot::Overlays {
            title: &title,
            panels: [
                ("Wake-up lateness (cyclictest: its latency)", &wake),
                ("Sensor sample → command latency", &s2c),
            ],
            period_us: self.period_ns as f64 * 1e-3,
        };
        crate::plot::both(out, &stem, (1400, 560), &picture)
            .map_err(|e| JitterError::Run(format!("drawing {stem}: {e}")))?;
        Ok([
            out.join(format!("{stem}.png")),
            out.join(format!("{stem}.svg")),
        ])
    }
}

/// A ratio of the benchmark: its words, how it is taken of a measurement of `a` and one of
/// `b` in the same round, and its target (NaN: none, the rounds' spread says).
type Ratio = (
    &'static str,
    fn(&Measurement, &Measurement) -> f64,
    Subject,
    Subject,
    f64,
);

/// A target that depends on the rate: ≤ 1 at 1 kHz, ≤ 1.5 at 10 kHz (from 5 kHz on).
const BY_RATE: f64 = -1.0;

/// Every ratio the benchmark reports, in the order of its table.
const RATIOS: [Ratio; 16] = [
    (
        "rig / cyclictest: wake p99 (target ≤ 1.1)",
        |a, b| ratio(a.wake.p99_ns as f64, b.wake.p99_ns as f64),
        Subject::Rig,
        Subject::Cyclictest,
        1.1,
    ),
    (
        "rig / cyclictest: late > period (target ≤ 1)",
        |a, b| ratio(a.wake.over_budget as f64, b.wake.over_budget as f64),
        Subject::Rig,
        Subject::Cyclictest,
        1.0,
    ),
    (
        "rig misses / cyclictest late > period (10 kHz target ≤ 1.5)",
        |a, b| ratio(a.misses.unwrap_or(0) as f64, b.wake.over_budget as f64),
        Subject::Rig,
        Subject::Cyclictest,
        1.5,
    ),
    (
        "rig misses / two-thread probe's late ticks (the union), per tick (target ≤ 1 at 1 kHz, ≤ 1.5 at 10 kHz)",
        |a, b| ratio(a.per_100k(a.misses.unwrap_or(0)), b.per_100k(b.late())),
        Subject::Rig,
        Subject::Probe,
        BY_RATE,
    ),
    (
        "rig misses / cyclictest's threads' late wakes summed (an upper bound of the union), per tick",
        |a, b| ratio(a.per_100k(a.misses.unwrap_or(0)), b.per_100k(b.late())),
        Subject::Rig,
        Subject::CyclictestThreads,
        f64::NAN,
    ),
    (
        "two-thread probe's union / cyclictest's threads summed, per tick (≤ 1: the sum over-counts shared stalls)",
        |a, b| ratio(a.per_100k(a.late()), b.per_100k(b.late())),
        Subject::Probe,
        Subject::CyclictestThreads,
        f64::NAN,
    ),
    (
        "rig / bare: s→c p50 (target ≤ 1.1)",
        |a, b| ratio(s2c(a, |s| s.p50_ns), s2c(b, |s| s.p50_ns)),
        Subject::Rig,
        Subject::Bare,
        1.1,
    ),
    (
        "rig / bare: s→c p99 (target ≤ 1.2)",
        |a, b| ratio(s2c(a, |s| s.p99_ns), s2c(b, |s| s.p99_ns)),
        Subject::Rig,
        Subject::Bare,
        1.2,
    ),
    (
        "rig / bare: misses (target ≤ 1)",
        |a, b| ratio(a.misses.unwrap_or(0) as f64, b.misses.unwrap_or(0) as f64),
        Subject::Rig,
        Subject::Bare,
        1.0,
    ),
    (
        "rig recording on / off: s→c p99 (within the rounds' spread)",
        |a, b| ratio(s2c(a, |s| s.p99_ns), s2c(b, |s| s.p99_ns)),
        Subject::Rig,
        Subject::RigNoRecord,
        f64::NAN,
    ),
    (
        "rig + shadow / rig: wake p99 (within the rounds' spread)",
        |a, b| ratio(a.wake.p99_ns as f64, b.wake.p99_ns as f64),
        Subject::RigShadow,
        Subject::Rig,
        f64::NAN,
    ),
    (
        "rig + shadow / rig: s→c p99 (within the rounds' spread)",
        |a, b| ratio(s2c(a, |s| s.p99_ns), s2c(b, |s| s.p99_ns)),
        Subject::RigShadow,
        Subject::Rig,
        f64::NAN,
    ),
    (
        "rig + shadow / rig: misses (within the rounds' spread)",
        |a, b| ratio(a.misses.unwrap_or(0) as f64, b.misses.unwrap_or(0) as f64),
        Subject::RigShadow,
        Subject::Rig,
        f64::NAN,
    ),
    (
        "rig + viewer / rig: wake p99 (within the rounds' spread)",
        |a, b| ratio(a.wake.p99_ns as f64, b.wake.p99_ns as f64),
        Subject::RigViewer,
        Subject::Rig,
        f64::NAN,
    ),
    (
        "rig + viewer / rig: s→c p99 (within the rounds' spread)",
        |a, b| ratio(s2c(a, |s| s.p99_ns), s2c(b, |s| s.p99_ns)),
        Subject::RigViewer,
        Subject::Rig,
        f64::NAN,
    ),
    (
        "rig + viewer / rig: misses (within the rounds' spread)",
        |a, b| ratio(a.misses.unwrap_or(0) as f64, b.misses.unwrap_or(0) as f64),
        Subject::RigViewer,
        Subject::Rig,
        f64::NAN,
    ),
];

impl RateResult {
    /// One row per measurement: wake-up lateness, sensor → command latency, misses, compute.
    fn rounds_table(&self, t: &mut String) {
        let _ = writeln!(t, "| round | measured | ticks | wake p50 | p99 | p99.9 | max | late > period | s→c p50 | s→c p99 | s→c p99.9 | s→c max | misses | controller compute p99 | driver compute p99 | plant step p99 |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
        for m in &self.measurements {
            let o = |x: &Option<SeriesSummary>, f: fn(&SeriesSummary) -> u64| {
                x.as_ref().map(|s| us(f(s))).unwrap_or_else(|| "–".into())
            };
            let _ =
                writeln!(
                t,
                "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                m.round,
                m.subject.name(),
                m.ticks,
                us(m.wake.p50_ns),
                us(m.wake.p99_ns),
                us(m.wake.p999_ns),
                us(m.wake.max_ns),
                late_cell(m),
                o(&m.sensor_to_command, |s| s.p50_ns),
                o(&m.sensor_to_command, |s| s.p99_ns),
                o(&m.sensor_to_command, |s| s.p999_ns),
                o(&m.sensor_to_command, |s| s.max_ns),
                m.misses.map(|x| x.to_string()).unwrap_or_else(|| "–".into()),
                o(&m.controller_compute, |s| s.p99_ns),
                o(&m.driver_compute, |s| s.p99_ns),
                o(&m.plant_step, |s| s.p99_ns),
            );
        }
    }

    /// With a viewer: how many of the sensor samples published it received, per round.
    fn viewer_lines(&self, t: &mut String) {
        for m in &self.measurements {
            if let Some((got, published)) = m.viewer_sensor {
                let _ = writeln!(
                    t,
                    "\nRound {}: the viewer received {got} of the {published} sensor samples published.",
                    m.round
                );
            }
        }
    }

    /// The rounds measured, in order.
    fn rounds(&self) -> Vec<usize> {
        let mut v: Vec<usize> = self.measurements.iter().map(|m| m.round).collect();
        v.dedup();
        v
    }

    /// The measurement of `s` in `round`.
    fn get(&self, s: Subject, round: usize) -> Option<&Measurement> {
        self.measurements
            .iter()
            .find(|m| m.subject == s && m.round == round)
    }

    /// Each ratio of [`RATIOS`] whose subject was measured: per round, the median, the verdict.
    fn ratios_table(&self, t: &mut String) {
        let rounds = self.rounds();
        let _ = writeln!(
            t,
            "\n| ratio | {} | median | target |\n|---|{}---|---|",
            rounds
                .iter()
                .map(|k| format!("round {k}"))
                .collect::<Vec<_>>()
                .join(" | "),
            "---|".repeat(rounds.len())
        );
        for (name, f, a, b, target) in RATIOS {
            if !self.measurements.iter().any(|m| m.subject == a) {
                continue;
            }
            let vals: Vec<f64> = rounds
                .iter()
                .map(|&k| match (self.get(a, k), self.get(b, k)) {
                    (Some(x), Some(y)) => f(x, y),
                    _ => f64::NAN,
                })
                .collect();
            let med = median(vals.clone());
            let target = match target {
                BY_RATE if self.rate_hz >= 5000.0 => 1.5,
                BY_RATE => 1.0,
                t => t,
            };
            let verdict = match (med, target.is_nan()) {
                (None, _) => "not measured".to_string(),
                (Some(_), true) => "see the spread".to_string(),
                (Some(m), false) if m <= target => "met".to_string(),
                (Some(_), false) => "missed".to_string(),
            };
            let _ = writeln!(
                t,
                "| {name} | {} | {} | {verdict} |",
                vals.iter()
                    .map(|v| if v.is_finite() {
                        format!("{v:.2}")
                    } else {
                        "–".into()
                    })
                    .collect::<Vec<_>>()
                    .join(" | "),
                med.map(|m| format!("{m:.2}")).unwrap_or_else(|| "–".into())
            );
        }
    }

    /// The rig's compute: the median of the rounds' p99 of the controller step, the plant step
    /// and the driver's whole cycle, against their targets.
    fn compute_line(&self, t: &mut String) {
        let p99 = |s: Subject, f: fn(&Measurement) -> Option<&SeriesSummary>| {
            median(
                self.measurements
                    .iter()
                    .filter(|m| m.subject == s)
                    .filter_map(|m| f(m).map(|x| x.p99_ns as f64 * 1e-3))
                    .collect(),
            )
        };
        let cc = p99(Subject::Rig, |m| m.controller_compute.as_ref());
        let cs = p99(Subject::Rig, |m| m.controller_step.as_ref());
        let dc = p99(Subject::Rig, |m| m.driver_compute.as_ref());
        let ps = p99(Subject::Rig, |m| m.plant_step.as_ref());
        let f = |x: Option<f64>| x.map(|x| format!("{x:.1}")).unwrap_or_else(|| "–".into());
        let _ = writeln!(
            t,
            "\nRig compute, median of the rounds' p99: controller step {} µs (target ≤ 5; with the sample's receive {} µs), plant step {} µs (target ≤ 20), the driver's whole cycle (lifecycle, plant step, publishing) {} µs.",
            f(cs),
            f(cc),
            f(ps),
            f(dc)
        );
    }
}

/// Wakes later than a period: a thread per process as their union or sum and each thread's.
fn late_cell(m: &Measurement) -> String {
    match (&m.late_threads, m.late_union) {
        (Some(each), Some(u)) => format!(
            "{u} (union of {})",
            each.iter()
                .map(u64::to_string)
                .collect::<Vec<_>>()
                .join("+")
        ),
        (Some(each), None) => format!(
            "{} ({})",
            m.late(),
            each.iter()
                .map(u64::to_string)
                .collect::<Vec<_>>()
                .join("+")
        ),
        _ => m.wake.over_budget.to_string(),
    }
}

fn s2c(m: &Measurement, f: fn(&SeriesSummary) -> u64) -> f64 {
    m.sensor_to_command
        .as_ref()
        .map(|s| f(s) as f64)
        .unwrap_or(f64::NAN)
}
