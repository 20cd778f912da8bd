//! `flexhil`: the rig's command line.
//!
//! - `flexhil sim [--config FILE] [--duration S] [--csv OUT]`: plant and controller in
//!   lockstep, offline, deterministic.
//! - `flexhil bench [--config FILE] [--duration S] [--repeat N]`: simulated seconds per wall
//!   second of the offline simulator, single-threaded.
//! - `flexhil sim --out DIR`, `flexhil export DIR --csv OUT`: run folders and their CSV.
//!
//! Exit codes: 0 success, 1 a failure (a process of the run failed), 2 bad input (configuration,
//! usage, a domain in use, a used run folder), 3 completed with faults: (`run`) safety events or
//! lost samples (safe actions, watchdog firings, refused or outside commands, a drive fault, a
//! truncated recording), (`run`, `sim`) the run diverged beyond its `[limits]`, (`sim`) a
//! numerical fault of the plant (its state non-finite or out of its model's range).

use anyhow::Context;
use clap::{Parser, Subcommand};
use flexhil_config::{ConfigError, ControllerKind, Scenario};
use flexhil_launcher::RunOptions;
use flexhil_sim::{CsvTrace, Figures, Metrics, Simulation};
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

#[derive(Parser)]
#[command(
    name = "flexhil",
    version,
    about = "Hardware-in-the-loop rig for a flexible two-link arm"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Launch the HIL process set (plant-emulator, controller, recorder) over iceoryx2 on the
    /// control tick, supervise it, stop it, summarise it.
    Run {
        /// Scenario file (default: config/default.toml).
        #[arg(long)]
        config: Option<PathBuf>,
        /// Run length, s (default: the scenario's run.duration_s).
        #[arg(long, allow_hyphen_values = true)]
        duration: Option<f64>,
        /// Run folder (default: a new folder under runs/ named by the date and time).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Domain (default: a fresh one per run).
        #[arg(long)]
        domain: Option<String>,
        /// Start the processes without their real-time options.
        #[arg(long)]
        no_rt: bool,
        /// Driver command in the emulator's place, split on whitespace (e.g.
        /// `--driver "python3 drivers/python/flexhil_driver.py"`); the launcher appends
        /// `--domain D --config F --out DIR --duration S --launcher-pid P [--no-rt]`. Default: the scenario's
        /// `hil.driver`, else `plant-emulator`.
        #[arg(long)]
        driver: Option<String>,
        /// Do not start the recorder (no run.mcap): the loop timed without it.
        #[arg(long)]
        no_record: bool,
        /// Run the emulator's model beside the drive (the scenario's `shadow.enabled`): it
        /// predicts every sample from the torque the drive applied, re-anchored every
        /// `shadow.horizon_s`; residuals recorded in `flexhil/shadow` and summarised.
        #[arg(long)]
        shadow: bool,
        /// Serve the run live to Foxglove over its WebSocket protocol on ADDR:PORT (default
        /// 127.0.0.1:8765; 0.0.0.0:PORT for another host), printed at start.
        #[arg(long, value_name = "ADDR:PORT", num_args = 0..=1, default_missing_value = flexhil_launcher::DEFAULT_LIVE)]
        live: Option<String>,
        /// With --live: wait up to this long for a viewer to subscribe before the loop
        /// starts, so that it sees the run from its first sample, s.
        #[arg(long, value_name = "S", requires = "live")]
        live_wait: Option<f64>,
    },
    /// Check, one by one, that the driver running in a domain honours the wire contract
    /// (`docs/driver-contract.md`); `--probe` also plays the controller to test activation,
    /// withheld, NaN and out-of-range commands and the fault path (a freshly started driver,
    /// with no other controller in the loop). The driver's first second (its start-up) is
    /// not judged: the checker waits for it to pass.
    CheckDriver {
        /// The driver's domain.
        #[arg(long)]
        domain: String,
        /// How long to watch, s (default 3). With --probe: the probe's sequence takes about
        /// 1.1 s at 1 kHz; a longer S goes on answering with zero torque (the drive active)
        /// until S s have passed, and every check covers it all.
        #[arg(long, allow_hyphen_values = true)]
        seconds: Option<f64>,
        /// Play the controller and exercise the active clauses of the contract.
        #[arg(long)]
        probe: bool,
        /// The scenario file the driver was started with (period, hold, activation; default:
        /// config/default.toml of the working directory if there is one, else the built-in
        /// defaults, said on stderr).
        #[arg(long)]
        config: Option<PathBuf>,
        /// Bound of the regularity check: the period's p99 in periods.
        #[arg(long, default_value_t = 5.0, allow_hyphen_values = true)]
        max_p99_periods: f64,
        /// Play the controller without the scenario's controller real-time options.
        #[arg(long)]
        no_rt: bool,
    },
    /// Ask the driver of a domain to reset its fault (`reset`), or, if it was started with
    /// `--test-faults`, to fault now (`inject CODE`: encoder, overcurrent, bus-lost, …).
    Fault {
        /// The driver's domain.
        #[arg(long)]
        domain: String,
        /// `reset`, or `inject`.
        action: String,
        /// The fault to inject (`inject` only).
        fault: Option<String>,
    },
    /// Run plant and controller offline in one process, as fast as possible.
    Sim {
        /// Scenario file (default: config/default.toml).
        #[arg(long)]
        config: Option<PathBuf>,
        /// Simulated duration, s (default: the scenario's run.duration_s).
        #[arg(long, allow_hyphen_values = true)]
        duration: Option<f64>,
        /// Write one CSV row per control tick here.
        #[arg(long, conflicts_with = "out")]
        csv: Option<PathBuf>,
        /// Write a run folder here, the shape `flexhil run` writes (config.toml, run.mcap,
        /// figures.json, weights): for `flexhil report`, `export`, `replay`.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Start the RNN controller from weights saved by --save-weights.
        #[arg(long)]
        load_weights: Option<PathBuf>,
        /// Save the RNN controller's weights (JSON) at the end of the run.
        #[arg(long)]
        save_weights: Option<PathBuf>,
    },
    /// Run each scenario with the `pid` and the `rnn` law and print the paper's figures as a
    /// Markdown table.
    Compare {
        /// Scenario files.
        #[arg(required = true)]
        configs: Vec<PathBuf>,
        /// Simulated duration of each run, s.
        #[arg(long, default_value_t = 60.0)]
        duration: f64,
    },
    /// Turn a run folder (HIL or offline) into report.md with the paper's panels and, for a HIL
    /// run, the timing pictures (PNG and SVG).
    Report {
        /// The run folder (of `flexhil run` or `flexhil sim --out`).
        run_dir: PathBuf,
        /// Where to write (default: the run folder).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Run the paper's simulation study (section VI, Figs. 4-9) offline with both laws and
    /// both force models, and write reproduction.md: each figure the paper states beside ours,
    /// and the panels of every case.
    Reproduce {
        /// Where to write (the committed copy is docs/reproduction).
        #[arg(long, default_value = "reproduction")]
        out: PathBuf,
        /// The folder of the scenario files (default.toml, physical.toml, cases/); default: the
        /// copies built into this binary (the command works from any folder).
        #[arg(long)]
        config_dir: Option<PathBuf>,
        /// Simulated seconds per run.
        #[arg(long, default_value_t = 60.0)]
        duration: f64,
    },
    /// The robustness map: both laws under sensor noise, on rigid and compliant surfaces, with
    /// and without loop delay (the sweep config/sweeps/robustness.toml), as robustness.md (a
    /// table) and robustness.png; exits 3 if a cell fails (rnn diverged or beyond 2x pid).
    Robustness {
        /// The map's sweep spec (its last axis: controller.kind = rnn, pid).
        #[arg(long, default_value = "config/sweeps/robustness.toml")]
        spec: PathBuf,
        /// Where to write (the committed copy is docs/robustness).
        #[arg(long, default_value = "robustness")]
        out: PathBuf,
        /// Worker threads (default: every core).
        #[arg(long)]
        jobs: Option<usize>,
        /// Only the map's corner cells (each axis's extremes).
        #[arg(long)]
        corners: bool,
    },
    /// Run a grid of scenario overrides offline, in parallel, one run folder per point, and
    /// its summary table; `--index I` runs point I alone (an array job's task).
    Sweep {
        /// The sweep spec (TOML: duration_s, base, [[axis]] key / values; docs/sweeps.md).
        spec: PathBuf,
        /// Output folder (default: runs/sweep-<spec name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Run only this point (0-based; `--count` says how many there are).
        #[arg(long)]
        index: Option<usize>,
        /// Worker threads (default: every core).
        #[arg(long)]
        jobs: Option<usize>,
        /// Print the number of points and each point's overrides, run nothing.
        #[arg(long)]
        count: bool,
    },
    /// Merge the point folders of sweeps run in parts (array jobs, several machines) into one
    /// folder and write its summary; says which points are missing.
    Collect {
        /// The merged folder.
        #[arg(long)]
        out: PathBuf,
        /// Folders holding point-NNNN/ folders (default: --out itself).
        sources: Vec<PathBuf>,
    },
    /// Feed a run's recorded sensor samples to its controller offline, from the run's initial
    /// weights, and check that it reproduces the recorded commands bit for bit (exit 0), or
    /// name the first divergence: tick, field, both values (exit 1).
    Replay {
        /// The run folder (of `flexhil run` or `flexhil sim --out`).
        run_dir: PathBuf,
    },
    /// Estimate plant parameters from a run's recording: the shadow plant replayed over the
    /// recorded samples and commands, its residual over every horizon minimised
    /// (Levenberg–Marquardt); prints the estimates with their uncertainty and the residual
    /// before and after, and writes the scenario with the estimates.
    Identify {
        /// The run folder (of `flexhil run`; a real drive's or the emulator's).
        run_dir: PathBuf,
        /// A parameter to estimate (repeat for several): m2_kg, j1_kg_m2, mh_kg, jh_kg_m2,
        /// rho_kg_per_m, ei_n_m2, joint_friction (both joints), joint_friction_1,
        /// joint_friction_2, modal_damping_ratio, stiffness_n_per_m, damping_n_s_per_m.
        #[arg(long = "param", value_name = "NAME", required = true)]
        params: Vec<String>,
        /// The horizon, s (default: the run's shadow.horizon_s).
        #[arg(long, allow_hyphen_values = true)]
        horizon: Option<f64>,
        /// Where to write the scenario with the estimates (default: RUN_DIR/identified.toml).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Write a run's recorded channels as CSV files: one per channel, and `ticks.csv` with the
    /// columns of `flexhil sim --csv`.
    Export {
        /// The run folder (of `flexhil run` or `flexhil sim --out`).
        run_dir: PathBuf,
        /// The folder to write the CSV files into.
        #[arg(long)]
        csv: PathBuf,
    },
    /// Read a recording that was cut short (the recorder killed) and write every message it
    /// still holds into a complete one; says how much was readable.
    Recover {
        /// The recording (`RUN_DIR/run.mcap`).
        mcap: PathBuf,
        /// Where to write (default: beside it, `.recovered.mcap`).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Remove what dead processes left in a domain (shared memory, sockets, tags), and once no
    /// process of it is alive, every file of it. Refuses nothing alive.
    Clean {
        /// The domain.
        #[arg(long)]
        domain: String,
    },
    /// Measure the offline simulator's speed (simulated s per wall s) beside the same scenario
    /// with a trivial controller (pd-hold); `bench jitter`: the loop's timing beside the
    /// machine's timer and the bare loop.
    #[command(args_conflicts_with_subcommands = true)]
    Bench {
        #[command(subcommand)]
        what: Option<BenchWhat>,
        /// Scenario file (default: config/default.toml).
        #[arg(long)]
        config: Option<PathBuf>,
        /// Simulated seconds per repetition.
        #[arg(long, default_value_t = 60.0)]
        duration: f64,
        /// Repetitions of each (the scenario, then the same with pd-hold, alternating); best,
        /// median and the per-round ratio are reported.
        #[arg(long, default_value_t = 5)]
        repeat: usize,
    },
}

#[derive(Subcommand)]
enum BenchWhat {
    /// Alternating, in one invocation: cyclictest, the bare two-process loop and the rig
    /// (recording on, then off) at each rate; tables, ratios against the targets, histograms.
    Jitter {
        /// Tick rate, Hz (repeat for several: `--rate 1000 --rate 10000`).
        #[arg(long = "rate", default_values_t = [1000.0])]
        rates: Vec<f64>,
        /// Length of each measurement, s.
        #[arg(long, default_value_t = 10.0, allow_hyphen_values = true)]
        seconds: f64,
        /// Rounds of the alternation.
        #[arg(long, default_value_t = 3)]
        rounds: usize,
        /// Output folder (default: runs/bench-jitter-<pid>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Base scenario (default: config/default.toml).
        #[arg(long)]
        config: Option<PathBuf>,
        /// Without the real-time options (cyclictest then on the default scheduler too).
        #[arg(long)]
        no_rt: bool,
        /// Also measure the rig with this beside it, in the same alternation: `shadow` (the
        /// shadow plant), `viewer` (the live view with a viewer subscribed to every channel).
        #[arg(long = "with", value_name = "WHAT")]
        with: Vec<BenchBeside>,
    },
}

/// What `bench jitter --with` puts beside the rig.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum BenchBeside {
    /// The shadow plant (`flexhil run --shadow`).
    Shadow,
    /// The live view with a subscribed viewer (`flexhil run --live`).
    Viewer,
}

fn load(path: Option<&std::path::Path>) -> Result<Scenario, ExitCode> {
    Scenario::load_or_default(path).map_err(|e: ConfigError| {
        eprintln!("error: {e}");
        ExitCode::from(2)
    })
}

/// The longest duration any command accepts, s (a year: past it a run is a mistake).
const MAX_DURATION_S: f64 = flexhil_driver::cli::MAX_DURATION_S;

/// `--duration d`, or exit code 2 naming what is allowed.
fn checked_duration(d: f64) -> Result<f64, ExitCode> {
    if d.is_finite() && d > 0.0 && d <= MAX_DURATION_S {
        Ok(d)
    } else {
        eprintln!("error: --duration {d}: allowed: a number of seconds > 0 and at most {MAX_DURATION_S:e}");
        Err(ExitCode::from(2))
    }
}

fn duration(d: Option<f64>, s: &Scenario) -> Result<f64, ExitCode> {
    match d {
        Some(d) => checked_duration(d),
        None => Ok(s.run.duration_s),
    }
}

/// A progress bar on stderr (hidden when stderr is no terminal) counting `total` ticks.
fn progress_bar(total: u64, what: &str) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(total);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{msg} [{bar:30}] {pos}/{len} ticks, {elapsed} elapsed, {eta} left",
        )
        .expect("a valid template")
        .progress_chars("=> "),
    );
    bar.set_message(what.to_string());
    bar
}

fn sim(
    config: Option<PathBuf>,
    dur: Option<f64>,
    csv: Option<PathBuf>,
    out: Option<PathBuf>,
    weights_in: Option<PathBuf>,
    weights_out: Option<PathBuf>,
) -> anyhow::Result<ExitCode> {
    let s = match load(config.as_deref()) {
        Ok(s) => s,
        Err(code) => return Ok(code),
    };
    let d = match duration(dur, &s) {
        Ok(d) => d,
        Err(code) => return Ok(code),
    };
    if let Some(dir) = out {
        let total = (d / s.timing.control_period_s).round() as u64;
        let bar = progress_bar(total, "sim");
        let r = flexhil_runfolder::write_offline(&s, d, &dir, weights_in.as_deref(), |k, _| {
            bar.set_position(k)
        });
        bar.finish_and_clear();
        let r = match r {
            Ok(r) => r,
            Err(e @ flexhil_runfolder::RunFolderError::Used { .. }) => {
                eprintln!("error: {e}");
                return Ok(ExitCode::from(2));
            }
            Err(e) => return Err(e.into()),
        };
        println!("{}", r.summary);
        println!("{}", r.figures);
        println!("run folder {}", dir.display());
        if let Some(p) = &weights_out {
            std::fs::copy(dir.join(flexhil_runfolder::files::WEIGHTS), p)
                .with_context(|| format!("writing {}", p.display()))?;
        }
        return Ok(verdict(&r.summary, &r.figures));
    }
    let mut sim = Simulation::new(&s).context("building the simulation")?;
    if let Some(p) = &weights_in {
        flexhil_control::weights::load(&mut sim.controller, p)?;
    }
    let n_modes = s.plant.modes;
    let mut metrics = Metrics::new(&s);
    let summary = match csv {
        Some(path) => {
            let file = std::fs::File::create(&path)
                .with_context(|| format!("creating {}", path.display()))?;
            let mut trace = CsvTrace::new(std::io::BufWriter::new(file), n_modes)?;
            let mut err = None;
            let summary = sim.run(d, |r| {
                metrics.add(&r.truth);
                if err.is_none() {
                    err = trace.write(r).err();
                }
            });
            if let Some(e) = err {
                return Err(e).with_context(|| format!("writing {}", path.display()));
            }
            trace.flush()?;
            summary
        }
        None => sim.run(d, |r| metrics.add(&r.truth)),
    };
    println!("{summary}");
    let figures = metrics.figures();
    if d > metrics.from_s && summary.numerical_fault_at_s.is_none() {
        println!("{figures}");
    }
    let code = verdict(&summary, &figures);
    if code == ExitCode::SUCCESS {
        if let Some(p) = &weights_out {
            flexhil_control::weights::save(&sim.controller, p)?;
        }
    }
    Ok(code)
}

/// A run's exit code, with the reason on stderr: 3 if the plant's state went non-finite or
/// left its model's range (a fault of a completed run, as in `flexhil run`), or if the run went
/// beyond its `[limits]`; else 0.
fn verdict(summary: &flexhil_sim::Summary, figures: &Figures) -> ExitCode {
    if let Some(t) = summary.numerical_fault_at_s {
        let why = summary
            .numerical_fault
            .as_deref()
            .unwrap_or("the plant's state went non-finite");
        eprintln!(
            "error: numerical fault at t = {t:.4} s: {why}. The run stopped there; its figures \
             are not figures of merit (the law diverged, or the plant needs a smaller \
             timing.max_step_s)"
        );
        return ExitCode::from(3);
    }
    if let Some(x) = &figures.limit_exceeded {
        eprintln!("error: the run diverged: {x}");
        return ExitCode::from(3);
    }
    ExitCode::SUCCESS
}

fn bench(config: Option<PathBuf>, dur: f64, repeat: usize) -> anyhow::Result<ExitCode> {
    if let Err(code) = checked_duration(dur) {
        return Ok(code);
    }
    if !(1..=1000).contains(&repeat) {
        eprintln!("error: --repeat {repeat}: allowed: 1 to 1000");
        return Ok(ExitCode::from(2));
    }
    let s = match load(config.as_deref()) {
        Ok(s) => s,
        Err(code) => return Ok(code),
    };
    let runs = if s.controller.kind == ControllerKind::PdHold {
        1
    } else {
        2
    };
    let bar = indicatif::ProgressBar::new((runs * repeat) as u64).with_message("bench");
    let report = flexhil_sim::speed::measure(&s, dur, repeat, || bar.inc(1))?;
    bar.finish_and_clear();
    println!("{report}");
    Ok(ExitCode::SUCCESS)
}

#[allow(clippy::too_many_arguments)]
fn jitter(
    rates: Vec<f64>,
    seconds: f64,
    rounds: usize,
    out: Option<PathBuf>,
    config: Option<PathBuf>,
    no_rt: bool,
    with: Vec<BenchBeside>,
) -> anyhow::Result<ExitCode> {
    if !(seconds.is_finite() && (0.5..=3600.0).contains(&seconds)) {
        flexhil_rt::errln!("error: --seconds {seconds}: allowed: 0.5 to 3600");
        return Ok(ExitCode::from(2));
    }
    if !(1..=100).contains(&rounds) {
        flexhil_rt::errln!("error: --rounds {rounds}: allowed: 1 to 100");
        return Ok(ExitCode::from(2));
    }
    let stop = Arc::new(AtomicBool::new(false));
    let s2 = stop.clone();
    ctrlc::set_handler(move || s2.store(true, Ordering::Relaxed)).context("installing Ctrl-C")?;
    let exe = std::env::current_exe().context("locating flexhil")?;
    let o = flexhil_jitter::JitterOptions {
        rates_hz: rates,
        seconds,
        rounds,
        out: out
            .unwrap_or_else(|| PathBuf::from(format!("runs/bench-jitter-{}", std::process::id()))),
        no_rt,
        config,
        bin_dir: exe.parent().map(PathBuf::from).unwrap_or_default(),
        stop,
        with_shadow: with.contains(&BenchBeside::Shadow),
        with_viewer: with.contains(&BenchBeside::Viewer),
    };
    if flexhil_jitter::cyclictest::find().is_none() {
        flexhil_rt::errln!("warning: {}", flexhil_jitter::cyclictest::INSTALL);
    }
    let bar = indicatif::ProgressBar::new(1);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{msg} [{bar:30}] {pos}/{len}, {elapsed} elapsed, {eta} left",
        )
        .expect("a valid template")
        .progress_chars("=> "),
    );
    let r = flexhil_jitter::run(&o, |done, total, what| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
        bar.set_message(what.to_string());
    });
    bar.finish_and_clear();
    let j = match r {
        Ok(j) => j,
        Err(
            e @ (flexhil_jitter::JitterError::Config(_) | flexhil_jitter::JitterError::Rate(_)),
        ) => {
            flexhil_rt::errln!("error: {e}");
            return Ok(ExitCode::from(2));
        }
        Err(e) => return Err(e.into()),
    };
    flexhil_rt::outln!("{}", j.markdown());
    for f in j.write(&o.out)? {
        flexhil_rt::outln!("{}", f.display());
    }
    Ok(ExitCode::SUCCESS)
}

fn compare(configs: Vec<PathBuf>, dur: f64) -> anyhow::Result<ExitCode> {
    if let Err(code) = checked_duration(dur) {
        return Ok(code);
    }
    println!("{}", Figures::table_header());
    let bar = indicatif::ProgressBar::new(configs.len() as u64 * 2).with_message("compare");
    for path in configs {
        let base = match load(Some(&path)) {
            Ok(s) => s,
            Err(code) => return Ok(code),
        };
        for kind in [ControllerKind::Pid, ControllerKind::Rnn] {
            let mut s = base.clone();
            s.controller.kind = kind;
            let mut sim = Simulation::new(&s).context("building the simulation")?;
            let mut metrics = Metrics::new(&s);
            let summary = sim.run(dur, |r| metrics.add(&r.truth));
            bar.inc(1);
            let name = path.file_stem().unwrap_or_default().to_string_lossy();
            // a diverged run's row says so in its name
            let verdict = match (
                summary.numerical_fault_at_s,
                metrics.figures().limit_exceeded,
            ) {
                (Some(t), _) => format!(" (NUMERICAL FAULT at {t:.2} s)"),
                (None, Some(x)) => format!(" (DIVERGED at {:.2} s)", x.t_s),
                (None, None) => String::new(),
            };
            let row = metrics
                .figures()
                .table_row(&format!("{name} / {}{verdict}", kind.name()));
            bar.suspend(|| println!("{row}"));
        }
    }
    bar.finish_and_clear();
    Ok(ExitCode::SUCCESS)
}

#[allow(clippy::too_many_arguments)]
fn run(
    config: Option<PathBuf>,
    duration: Option<f64>,
    out: Option<PathBuf>,
    domain: Option<String>,
    no_rt: bool,
    driver: Option<String>,
    no_record: bool,
    shadow: bool,
    live: Option<String>,
    live_wait: Option<f64>,
) -> anyhow::Result<ExitCode> {
    if let Some(w) = live_wait.filter(|w| !(w.is_finite() && (0.0..=3600.0).contains(w))) {
        eprintln!("error: --live-wait {w}: allowed: 0 to 3600 s");
        return Ok(ExitCode::from(2));
    }
    let driver: Option<Vec<String>> =
        driver.map(|d| d.split_whitespace().map(String::from).collect());
    if driver.as_ref().is_some_and(|d| d.is_empty()) {
        flexhil_rt::errln!("error: --driver \"\": allowed: a program and its arguments");
        return Ok(ExitCode::from(2));
    }
    if let Some(Err(code)) = duration.map(checked_duration) {
        return Ok(code);
    }
    let stop = Arc::new(AtomicBool::new(false));
    let s2 = stop.clone();
    ctrlc::set_handler(move || s2.store(true, Ordering::Relaxed)).context("installing Ctrl-C")?;
    flexhil_launcher::note_stop_signals(stop.clone());
    let exe = std::env::current_exe().context("locating flexhil")?;
    let opts = RunOptions {
        config,
        duration_s: duration,
        out,
        domain,
        no_rt,
        driver,
        bin_dir: exe.parent().map(PathBuf::from).unwrap_or_default(),
        status_line: true,
        record: !no_record,
        shadow,
        live,
        live_wait_s: live_wait,
        stop,
    };
    match flexhil_launcher::run(&opts) {
        Ok(o) => {
            flexhil_rt::outln!("{o}");
            Ok(ExitCode::from(o.exit_code()))
        }
        Err(e) => {
            flexhil_rt::errln!("error: {e}");
            Ok(ExitCode::from(e.exit_code()))
        }
    }
}

fn check_driver(
    domain: String,
    seconds: Option<f64>,
    probe: bool,
    config: Option<PathBuf>,
    max_p99_periods: f64,
    no_rt: bool,
) -> anyhow::Result<ExitCode> {
    if !(max_p99_periods.is_finite() && (1.0..=1000.0).contains(&max_p99_periods)) {
        flexhil_rt::errln!("error: --max-p99-periods {max_p99_periods}: allowed: 1 to 1000");
        return Ok(ExitCode::from(2));
    }
    if let Some(seconds) = seconds.filter(|s| !(s.is_finite() && *s > 0.0 && *s <= 3600.0)) {
        flexhil_rt::errln!("error: --seconds {seconds}: allowed: more than 0 and at most 3600");
        return Ok(ExitCode::from(2));
    }
    // the probe: its sequence, or longer if asked; a watch: 3 s by default
    let seconds = seconds.unwrap_or(if probe { 0.0 } else { 3.0 });
    if let Err(e) = flexhil_wire::domain_prefix(&domain) {
        flexhil_rt::errln!("error: {e}");
        return Ok(ExitCode::from(2));
    }
    let settings = match flexhil_driver::cli::DriverSettings::load(config.as_deref()) {
        Ok(s) => s,
        Err(e) => {
            flexhil_rt::errln!("error: {e}");
            return Ok(ExitCode::from(2));
        }
    };
    if let Some(note) = flexhil_driver::cli::config_note(config.as_deref()) {
        flexhil_rt::errln!("{note}");
    }
    let o = flexhil_conformance::CheckOptions {
        domain,
        settings,
        seconds,
        probe,
        max_p99_periods,
        no_rt,
        delay_probes_ns: 0,
    };
    match flexhil_conformance::check(&o) {
        Ok(r) => {
            flexhil_rt::outln!("{r}");
            Ok(ExitCode::from(r.exit_code()))
        }
        Err(e) => {
            flexhil_rt::errln!("error: {e}");
            Ok(ExitCode::from(1))
        }
    }
}

/// Say what is wrong with a run's recording (its readable part is used).
fn warn_damage(path: &std::path::Path, damage: &Option<String>) {
    if let Some(d) = damage {
        eprintln!(
            "warning: {}: {d}; its readable messages are used (`flexhil recover` writes them into a complete file)",
            path.display()
        );
    }
}

fn report(run_dir: PathBuf, out: Option<PathBuf>) -> anyhow::Result<ExitCode> {
    match flexhil_runfolder::recording_of(&run_dir) {
        Ok((path, damage)) => warn_damage(&path, &damage),
        Err(e) => {
            eprintln!("error: {e}");
            return Ok(ExitCode::from(2));
        }
    }
    let spinner = indicatif::ProgressBar::new_spinner().with_message("reading the run, drawing");
    spinner.enable_steady_tick(std::time::Duration::from_millis(120));
    let r = flexhil_report::report(&run_dir, out.as_deref());
    spinner.finish_and_clear();
    match r {
        Ok(r) => {
            println!("{}", r.markdown.display());
            for f in &r.figures {
                println!("{}", f.display());
            }
            Ok(ExitCode::SUCCESS)
        }
        Err(e @ flexhil_report::ReportError::Run(_)) => {
            eprintln!("error: {e}");
            Ok(ExitCode::from(2))
        }
        Err(e) => Err(e.into()),
    }
}

fn reproduce(out: PathBuf, config_dir: Option<PathBuf>, dur: f64) -> anyhow::Result<ExitCode> {
    if let Err(code) = checked_duration(dur) {
        return Ok(code);
    }
    let n = flexhil_reproduction::CASES.len() as u64 * 4;
    let bar = indicatif::ProgressBar::new(n).with_message("reproduce");
    bar.set_style(
        indicatif::ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} runs, {elapsed}")
            .expect("a valid template")
            .progress_chars("=> "),
    );
    let study = flexhil_reproduction::run(config_dir.as_deref(), dur, |k, _| {
        bar.set_position(k as u64)
    });
    bar.finish_and_clear();
    let study = match study {
        Ok(s) => s,
        Err(e @ flexhil_reproduction::ReproduceError::Config(_)) => {
            eprintln!("error: {e}");
            return Ok(ExitCode::from(2));
        }
        Err(e) => return Err(e.into()),
    };
    let files = flexhil_reproduction::write(&study, &out)?;
    println!("{}", flexhil_reproduction::table(&study));
    println!("{} files in {}", files.len(), out.display());
    Ok(ExitCode::SUCCESS)
}

fn robustness(
    spec: PathBuf,
    out: PathBuf,
    jobs: Option<usize>,
    corners: bool,
) -> anyhow::Result<ExitCode> {
    let bad = |e: &dyn std::fmt::Display| {
        eprintln!("error: {e}");
        Ok(ExitCode::from(2))
    };
    let select: Box<flexhil_robustness::Select> = if corners {
        match flexhil_robustness::corners(&spec) {
            Ok(f) => Box::new(f),
            Err(e) => return bad(&e),
        }
    } else {
        Box::new(|_: &[String]| true)
    };
    let jobs = jobs.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    let work = tempfile::Builder::new()
        .prefix("flexhil-robustness-")
        .tempdir()
        .context("making a folder for the map's runs")?;
    let bar = indicatif::ProgressBar::new(0).with_message("robustness");
    bar.set_style(
        indicatif::ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} runs, {elapsed}")
            .expect("a valid template")
            .progress_chars("=> "),
    );
    let map = flexhil_robustness::run(&spec, work.path(), jobs, &*select, &|k, n| {
        bar.set_length(n as u64);
        bar.set_position(k as u64)
    });
    bar.finish_and_clear();
    let map = match map {
        Ok(m) => m,
        Err(
            e @ (flexhil_robustness::MapError::Shape(_)
            | flexhil_robustness::MapError::Sweep(
                flexhil_sweep::SweepError::Spec { .. }
                | flexhil_sweep::SweepError::Point { .. }
                | flexhil_sweep::SweepError::Io { .. },
            )),
        ) => return bad(&e),
        Err(e) => return Err(e.into()),
    };
    let mut command = format!("flexhil robustness --out {}", out.display());
    if corners {
        command.push_str(" --corners");
    }
    map.write(&out, &command)?;
    print!("{}", map.table());
    let failing = map.failing();
    println!(
        "{} cells, {} failing; {}",
        map.cells.len(),
        failing.len(),
        out.join("robustness.md").display()
    );
    Ok(if failing.is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(3)
    })
}

fn sweep(
    spec: PathBuf,
    out: Option<PathBuf>,
    index: Option<usize>,
    jobs: Option<usize>,
    count: bool,
) -> anyhow::Result<ExitCode> {
    let sw = match flexhil_sweep::Sweep::load(&spec) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return Ok(ExitCode::from(2));
        }
    };
    if count {
        println!("{} points", sw.count());
        for i in 0..sw.count() {
            let o: Vec<String> = sw
                .overrides(i)
                .iter()
                .map(|(k, v)| format!("{k} = {v}"))
                .collect();
            println!("{i:4}  {}", o.join(", "));
        }
        return Ok(ExitCode::SUCCESS);
    }
    let out = out.unwrap_or_else(|| {
        PathBuf::from(format!(
            "runs/sweep-{}",
            spec.file_stem().unwrap_or_default().to_string_lossy()
        ))
    });
    let bad = |e: &flexhil_sweep::SweepError| {
        matches!(
            e,
            flexhil_sweep::SweepError::Index { .. }
                | flexhil_sweep::SweepError::Point { .. }
                | flexhil_sweep::SweepError::Spec { .. }
        )
    };
    if let Some(i) = index {
        let r = sw.write_spec(&out).and_then(|_| sw.run_point(i, &out));
        return match r {
            Ok(p) => {
                println!(
                    "point {i} of {}: {}",
                    p.count,
                    out.join(flexhil_sweep::point_dir(i)).display()
                );
                Ok(ExitCode::SUCCESS)
            }
            Err(e) => {
                eprintln!("error: {e}");
                Ok(ExitCode::from(if bad(&e) { 2 } else { 1 }))
            }
        };
    }
    let stop = Arc::new(AtomicBool::new(false));
    let s2 = stop.clone();
    ctrlc::set_handler(move || s2.store(true, Ordering::Relaxed)).context("installing Ctrl-C")?;
    let jobs = jobs.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    let bar = indicatif::ProgressBar::new(sw.count() as u64).with_message("sweep");
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{msg} [{bar:30}] {pos}/{len} points, {elapsed} elapsed, {eta} left",
        )
        .expect("a valid template")
        .progress_chars("=> "),
    );
    let t0 = std::time::Instant::now();
    let r = sw.run_all(&out, jobs, &stop, |done, _| bar.set_position(done as u64));
    bar.finish_and_clear();
    match r {
        Ok(c) => {
            print!(
                "{}",
                std::fs::read_to_string(&c.markdown).unwrap_or_default()
            );
            println!(
                "\n{} points on {jobs} threads in {:.1} s: {}, {}",
                c.points.len(),
                t0.elapsed().as_secs_f64(),
                c.csv.display(),
                c.markdown.display()
            );
            Ok(if c.missing.is_empty() {
                ExitCode::SUCCESS
            } else {
                ExitCode::from(1)
            })
        }
        Err(e) => {
            eprintln!("error: {e}");
            Ok(ExitCode::from(if bad(&e) { 2 } else { 1 }))
        }
    }
}

fn collect(out: PathBuf, sources: Vec<PathBuf>) -> anyhow::Result<ExitCode> {
    let sources = if sources.is_empty() {
        vec![out.clone()]
    } else {
        sources
    };
    match flexhil_sweep::collect(&out, &sources) {
        Ok(c) => {
            print!(
                "{}",
                std::fs::read_to_string(&c.markdown).unwrap_or_default()
            );
            if c.missing.is_empty() {
                println!("\n{} points: {}", c.points.len(), c.csv.display());
                Ok(ExitCode::SUCCESS)
            } else {
                eprintln!(
                    "error: points missing: {:?} (run them with --index, then collect again)",
                    c.missing
                );
                Ok(ExitCode::from(1))
            }
        }
        Err(e) => {
            eprintln!("error: {e}");
            Ok(ExitCode::from(2))
        }
    }
}

fn replay(run_dir: PathBuf) -> anyhow::Result<ExitCode> {
    let run = match flexhil_runfolder::Run::open(&run_dir) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {e}");
            return Ok(ExitCode::from(2));
        }
    };
    warn_damage(&run.recording, &run.damage);
    match flexhil_replay::replay(&run) {
        Ok(r) => {
            println!("{r}");
            Ok(if r.matches() {
                ExitCode::SUCCESS
            } else {
                ExitCode::from(1)
            })
        }
        Err(e) => {
            eprintln!("error: {e}");
            Ok(ExitCode::from(2))
        }
    }
}

fn identify(
    run_dir: PathBuf,
    params: Vec<String>,
    horizon: Option<f64>,
    out: Option<PathBuf>,
) -> anyhow::Result<ExitCode> {
    let o = flexhil_identify::IdentifyOptions {
        run_dir,
        params,
        horizon_s: horizon,
        out,
    };
    match flexhil_identify::identify(&o) {
        Ok(r) => {
            println!("{r}");
            Ok(ExitCode::SUCCESS)
        }
        Err(e) => {
            eprintln!("error: {e}");
            Ok(ExitCode::from(e.exit_code()))
        }
    }
}

fn export(run_dir: PathBuf, csv: PathBuf) -> anyhow::Result<ExitCode> {
    let run = match flexhil_runfolder::Run::open(&run_dir) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {e}");
            return Ok(ExitCode::from(2));
        }
    };
    warn_damage(&run.recording, &run.damage);
    for f in flexhil_runfolder::export::export_csv(&run, &csv)? {
        println!("{}", f.display());
    }
    Ok(ExitCode::SUCCESS)
}

fn recover(mcap: PathBuf, out: Option<PathBuf>) -> anyhow::Result<ExitCode> {
    let out = out.unwrap_or_else(|| mcap.with_extension("recovered.mcap"));
    if out == mcap {
        eprintln!("error: --out {}: must differ from the input", out.display());
        return Ok(ExitCode::from(2));
    }
    match flexhil_recording::is_mcap(&mcap) {
        Ok(true) => {}
        Ok(false) => {
            eprintln!(
                "error: {}: not an MCAP recording (it does not start with MCAP's magic bytes)",
                mcap.display()
            );
            return Ok(ExitCode::from(2));
        }
        Err(e) => {
            eprintln!("error: {}: {e}", mcap.display());
            return Ok(ExitCode::from(2));
        }
    }
    let seen = match flexhil_recording::inspect(&mcap) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {}: {e}", mcap.display());
            return Ok(ExitCode::from(2));
        }
    };
    if seen.complete {
        println!(
            "{}: complete ({} messages); nothing to recover",
            mcap.display(),
            seen.total()
        );
        return Ok(ExitCode::SUCCESS);
    }
    let got = match flexhil_recording::recover(&mcap, &out) {
        Ok(g) => g,
        Err(e) => {
            match e {
                flexhil_recording::RecordingError::Full(_) => {
                    eprintln!("error: {e} (nothing was left there)")
                }
                e => eprintln!(
                    "error: writing {}: {e} (nothing was left there)",
                    out.display()
                ),
            }
            return Ok(ExitCode::from(1));
        }
    };
    if got.total() == 0 {
        let _ = std::fs::remove_file(&out);
        eprintln!(
            "error: {}: nothing is readable ({}); nothing written",
            mcap.display(),
            got.stopped_by.as_deref().unwrap_or("no message")
        );
        return Ok(ExitCode::from(1));
    }
    let mut what = Vec::new();
    if !got.corrupt_chunks.is_empty() {
        what.push(format!(
            "{} corrupt chunks skipped: {}",
            got.corrupt_chunks.len(),
            got.corrupt_chunks.join("; ")
        ));
    }
    if let Some(s) = &got.stopped_by {
        what.push(format!("cut short: {s}"));
    }
    println!(
        "{}: damaged ({}); {} messages recovered into {}",
        mcap.display(),
        if what.is_empty() {
            "the file has no summary".to_string()
        } else {
            what.join("; ")
        },
        got.total(),
        out.display()
    );
    for (topic, n) in &got.messages {
        println!("  {topic:<20} {n}");
    }
    if let Some(t) = got.last_log_time_ns {
        println!(
            "  the last message was logged at {}",
            flexhil_runfolder::naming::utc_label(t)
        );
    }
    let kept = |v: &[String]| {
        if v.is_empty() {
            "none".to_string()
        } else {
            v.join(", ")
        }
    };
    println!(
        "  kept: metadata {}; attachments {}",
        kept(&got.metadata),
        kept(&got.attachments)
    );
    Ok(ExitCode::SUCCESS)
}

fn clean(domain: String) -> anyhow::Result<ExitCode> {
    match flexhil_wire::domain::clean(&domain) {
        Ok(c) if c.live.is_empty() => {
            println!(
                "domain {domain}: {} dead nodes and {} files removed; nothing of it is left",
                c.dead_nodes, c.files
            );
            Ok(ExitCode::SUCCESS)
        }
        Ok(c) => {
            let live: Vec<String> = c.live.iter().map(|n| n.to_string()).collect();
            eprintln!(
                "domain {domain} is in use by {}: {} dead nodes removed, its files left alone",
                live.join(", "),
                c.dead_nodes
            );
            Ok(ExitCode::from(1))
        }
        Err(e) => {
            eprintln!("error: {e}");
            Ok(ExitCode::from(2))
        }
    }
}

fn drive_fault(domain: String, action: String, code: Option<String>) -> anyhow::Result<ExitCode> {
    use flexhil_driver::request::{self, Answer};
    if let Err(e) = flexhil_wire::domain_prefix(&domain) {
        eprintln!("error: {e}");
        return Ok(ExitCode::from(2));
    }
    let wait = std::time::Duration::from_secs(1);
    let answer = match (action.as_str(), code.as_deref()) {
        ("reset", None) => request::reset(&domain, wait)?,
        ("inject", Some(c)) => match flexhil_driver::FaultCode::from_words(c) {
            Some(f) if f != flexhil_driver::FaultCode::None => {
                request::inject(&domain, flexhil_driver::Fault::new(f), wait)?
            }
            _ => {
                eprintln!(
                    "error: fault {c:?}: allowed: overcurrent, overvoltage, undervoltage, \
                     over-temperature, encoder, following, bus, safe, numerical, other"
                );
                return Ok(ExitCode::from(2));
            }
        },
        _ => {
            eprintln!("error: allowed: `flexhil fault --domain D reset` or `flexhil fault --domain D inject FAULT`");
            return Ok(ExitCode::from(2));
        }
    };
    match answer {
        Answer::Reset(c) => {
            println!(
                "the drive left the fault ({}): inactive, it activates again once the \
                 controller's commands are on time",
                c.words()
            );
            Ok(ExitCode::SUCCESS)
        }
        Answer::Faulted(f) if action == "inject" => {
            println!(
                "the drive faulted: {f}; torque off until `flexhil fault --domain {domain} reset`"
            );
            Ok(ExitCode::SUCCESS)
        }
        Answer::Faulted(f) => {
            println!("the fault persists: {f}");
            Ok(ExitCode::from(1))
        }
        Answer::Silent => {
            eprintln!(
                "no answer from a driver in domain {domain} within 1 s: {}",
                if action == "reset" {
                    "no driver, or it is not in fault"
                } else {
                    "no driver, it is already in fault, or it was not started with --test-faults"
                }
            );
            Ok(ExitCode::from(1))
        }
    }
}

fn main() -> anyhow::Result<ExitCode> {
    let command = Cli::parse().command;
    // the commands that start processes keep Rust's ignored SIGPIPE (a closed pipe must not
    // kill a supervisor); the others end quietly when their reader goes away
    let supervises = matches!(
        command,
        Command::Run { .. }
            | Command::CheckDriver { .. }
            | Command::Bench {
                what: Some(BenchWhat::Jitter { .. }),
                ..
            }
    );
    if !supervises {
        flexhil_rt::default_sigpipe();
    }
    match command {
        Command::Run {
            config,
            duration,
            out,
            domain,
            no_rt,
            driver,
            no_record,
            shadow,
            live,
            live_wait,
        } => run(
            config, duration, out, domain, no_rt, driver, no_record, shadow, live, live_wait,
        ),
        Command::CheckDriver {
            domain,
            seconds,
            probe,
            config,
            max_p99_periods,
            no_rt,
        } => check_driver(domain, seconds, probe, config, max_p99_periods, no_rt),
        Command::Sim {
            config,
            duration,
            csv,
            out,
            load_weights,
            save_weights,
        } => sim(config, duration, csv, out, load_weights, save_weights),
        Command::Export { run_dir, csv } => export(run_dir, csv),
        Command::Identify {
            run_dir,
            params,
            horizon,
            out,
        } => identify(run_dir, params, horizon, out),
        Command::Report { run_dir, out } => report(run_dir, out),
        Command::Replay { run_dir } => replay(run_dir),
        Command::Sweep {
            spec,
            out,
            index,
            jobs,
            count,
        } => sweep(spec, out, index, jobs, count),
        Command::Collect { out, sources } => collect(out, sources),
        Command::Reproduce {
            out,
            config_dir,
            duration,
        } => reproduce(out, config_dir, duration),
        Command::Compare { configs, duration } => compare(configs, duration),
        Command::Robustness {
            spec,
            out,
            jobs,
            corners,
        } => robustness(spec, out, jobs, corners),
        Command::Recover { mcap, out } => recover(mcap, out),
        Command::Clean { domain } => clean(domain),
        Command::Fault {
            domain,
            action,
            fault,
        } => drive_fault(domain, action, fault),
        Command::Bench {
            what:
                Some(BenchWhat::Jitter {
                    rates,
                    seconds,
                    rounds,
                    out,
                    config,
                    no_rt,
                    with,
                }),
            ..
        } => jitter(rates, seconds, rounds, out, config, no_rt, with),
        Command::Bench {
            what: None,
            config,
            duration,
            repeat,
        } => bench(config, duration, repeat),
    }
}
