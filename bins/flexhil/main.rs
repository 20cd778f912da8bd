//! `flexhil`: the rig's command line. Each subcommand's flags are parsed here and handed to
//! one function of the crate that owns the idea; its outcome is printed (plain words, its
//! `Display`) and its error's `exit_code()` is the process's. The subcommands (`flexhil
//! help SUBCOMMAND` has each one's flags; tests/e2e/docs.rs holds this list to `--help`):
//!
//! - `flexhil run [--config FILE] [--duration S] [--out DIR] [--driver CMD] [--shadow]
//!   [--live]`: launch the HIL processes over iceoryx2, supervise, stop and summarise them.
//! - `flexhil check-driver --domain D [--probe]`: check that the driver running in a domain
//!   honours the wire contract.
//! - `flexhil fault --domain D reset | inject FAULT`: ask a domain's driver to reset its
//!   fault, or (a test bench) to fault now.
//! - `flexhil sim [--config FILE] [--duration S] [--csv OUT] [--out DIR]`: plant and
//!   controller in lockstep, offline, deterministic.
//! - `flexhil compare CONFIG...`: each scenario with the `pid` and the `rnn` law, the paper's
//!   figures as a table.
//! - `flexhil report RUN_DIR`: a run folder's report.md and its pictures.
//! - `flexhil reproduce [--out DIR]`: the paper's simulation study and reproduction.md.
//! - `flexhil robustness [--spec FILE] [--corners]`: the robustness map.
//! - `flexhil sweep SPEC [--index I] [--count]`: a grid of scenario overrides, one run folder
//!   per point.
//! - `flexhil collect --out DIR [SOURCES...]`: merge a sweep run in parts.
//! - `flexhil replay RUN_DIR`: the recorded samples fed to the controller again, checked bit
//!   for bit against the recorded commands.
//! - `flexhil identify --param NAME RUN_DIR`: plant parameters estimated from a recording.
//! - `flexhil export RUN_DIR --csv OUT`: a run's recorded channels as CSV.
//! - `flexhil recover MCAP [--out FILE]`: what a recording cut short still holds, as a
//!   complete recording.
//! - `flexhil clean --domain D`: what dead processes left in a domain.
//! - `flexhil bench [--config FILE] [--duration S] [--repeat N]`: simulated seconds per wall
//!   second of the offline simulator; `bench jitter`, `bench sweep`, `bench random-cells`, `bench join`.
//!
//! Exit codes: 0 success, 1 a failure (a process of the run failed), 2 bad input (configuration,
//! usage, a domain in use, a used run folder), 3 completed with faults: (`run`) safety events or
//! lost samples (safe actions, watchdog firings, refused or outside commands, a drive fault, a
//! truncated recording), (`run`, `sim`, `compare`) a run diverged beyond its `[limits]`, (`sim`,
//! `compare`) a numerical fault of the plant (its state non-finite or out of its model's range).

use anyhow::Context;
use clap::{Args, Parser, Subcommand};
use flexhil_report::progress::with_bar;
use flexhil_rt::{errln, Outcome};
use std::fmt::Display;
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
    Run(RunArgs),
    /// Check, one by one, that the driver running in a domain honours the wire contract
    /// (`docs/driver-contract.md`); `--probe` also plays the controller to test activation,
    /// withheld, NaN and out-of-range commands and the fault path (a freshly started driver,
    /// with no other controller in the loop). The driver's first second (its start-up) is
    /// not judged: the checker waits for it to pass.
    CheckDriver(CheckDriverArgs),
    /// Ask the driver of a domain to reset its fault (`reset`), or, if it was started with
    /// `--test-faults`, to fault now (`inject FAULT`, one of overcurrent, overvoltage,
    /// undervoltage, over-temperature, encoder, following, bus, safe, numerical, other).
    Fault(FaultArgs),
    /// Run plant and controller offline in one process, as fast as possible.
    Sim(SimArgs),
    /// Run each scenario with the `pid` and the `rnn` law and print the paper's figures as a
    /// Markdown table. A run that diverged beyond its `[limits]` or faulted numerically has
    /// its fault in words in place of its figures (what reached which bound when), and the
    /// command exits 3.
    Compare(CompareArgs),
    /// Turn a run folder (HIL or offline) into report.md with the control panels (the angles
    /// against their references, the paper's panels, the torques), the networks' outputs and
    /// learning, the spectra of the force error and the tip deflection and, for a HIL run, the
    /// timing pictures (PNG and SVG).
    Report(ReportArgs),
    /// Run the paper's simulation study (section VI, Figs. 4-9) offline with both laws and
    /// both force models, and write reproduction.md: each figure the paper states beside ours,
    /// and the panels of every case.
    Reproduce(ReproduceArgs),
    /// The robustness map: both laws under sensor noise, on rigid and compliant surfaces, with
    /// and without loop delay (the sweep config/sweeps/robustness.toml), as robustness.md (a
    /// table) and robustness.png; exits 3 if a cell fails (rnn diverged or beyond 2x pid).
    Robustness(RobustnessArgs),
    /// Run a grid of scenario overrides offline, in parallel, one run folder per point, and
    /// its summary table; `--index I` runs point I alone (an array job's task).
    Sweep(SweepArgs),
    /// Merge the point folders of sweeps run in parts (array jobs, several machines) into one
    /// folder and write its summary; says which points are missing.
    Collect(CollectArgs),
    /// Feed a run's recorded sensor samples to its controller offline, from the run's initial
    /// weights, and check that it reproduces the recorded commands bit for bit (exit 0), or
    /// name the first divergence: tick, field, both values (exit 1).
    Replay(ReplayArgs),
    /// Estimate plant parameters from a run's recording: the shadow plant replayed over the
    /// recorded samples and commands, its residual over every horizon minimised
    /// (Levenberg–Marquardt); prints the estimates with their uncertainty and the residual
    /// before and after, and writes the scenario with the estimates.
    Identify(IdentifyArgs),
    /// Write a run's recorded channels as CSV files: one per channel, and `ticks.csv` with the
    /// columns of `flexhil sim --csv`.
    Export(ExportArgs),
    /// Read a recording that was cut short (the recorder killed) and write every message it
    /// still holds into a complete one; says how much was readable.
    Recover(RecoverArgs),
    /// Remove what dead processes left in a domain (shared memory, sockets, tags), and once no
    /// process of it is alive, every file of it. Refuses nothing alive.
    Clean(CleanArgs),
    /// Measure the offline simulator's speed (simulated s per wall s) beside the same scenario
    /// with a trivial controller (pd-hold); `bench jitter`: the loop's timing beside the
    /// machine's timer and the bare loop.
    #[command(args_conflicts_with_subcommands = true)]
    Bench(BenchArgs),
}

/// `flexhil run`'s flags.
#[derive(Args)]
struct RunArgs {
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
    /// `--driver "target/py-venv/bin/python drivers/python/flexhil_driver.py"`: a Python with the
    /// official iceoryx2 binding, which `scripts/py-venv` makes); the launcher appends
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
    /// 127.0.0.1:8765; 0.0.0.0:PORT for another host, said in the summary), printed at start;
    /// another user's process is refused.
    #[arg(long, value_name = "ADDR:PORT", num_args = 0..=1, default_missing_value = flexhil_launcher::DEFAULT_LIVE)]
    live: Option<String>,
    /// With --live: wait up to this long for a viewer to subscribe before the loop
    /// starts, so that it sees the run from its first sample, s.
    #[arg(long, value_name = "S", requires = "live")]
    live_wait: Option<f64>,
}

/// `flexhil check-driver`'s flags.
#[derive(Args)]
struct CheckDriverArgs {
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
}

/// `flexhil fault`'s flags.
#[derive(Args)]
struct FaultArgs {
    /// The driver's domain.
    #[arg(long)]
    domain: String,
    /// `reset`, or `inject`.
    action: String,
    /// The fault to inject (`inject` only).
    fault: Option<String>,
}

/// `flexhil sim`'s flags.
#[derive(Args)]
struct SimArgs {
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
    /// Change a live parameter at T s, as a viewer of `flexhil run --live` would:
    /// T:KEY=VALUE, e.g. 2:reference.force_n=12 (repeatable; not with --out).
    #[arg(long, value_name = "T:KEY=VALUE", conflicts_with = "out")]
    set_at: Vec<String>,
}

/// `flexhil compare`'s flags.
#[derive(Args)]
struct CompareArgs {
    /// Scenario files.
    #[arg(required = true)]
    configs: Vec<PathBuf>,
    /// Simulated duration of each run, s.
    #[arg(long, default_value_t = 60.0)]
    duration: f64,
}

/// `flexhil report`'s flags.
#[derive(Args)]
struct ReportArgs {
    /// The run folder (of `flexhil run` or `flexhil sim --out`).
    run_dir: PathBuf,
    /// Where to write (default: the run folder).
    #[arg(long)]
    out: Option<PathBuf>,
}

/// `flexhil reproduce`'s flags.
#[derive(Args)]
struct ReproduceArgs {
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
}

/// `flexhil robustness`'s flags.
#[derive(Args)]
struct RobustnessArgs {
    /// The map's sweep spec (its last axis: controller.kind = rnn, pid).
    #[arg(long, default_value = flexhil_report::robustness::command::DEFAULT_SPEC)]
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
}

/// `flexhil sweep`'s flags.
#[derive(Args)]
struct SweepArgs {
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
}

/// `flexhil collect`'s flags.
#[derive(Args)]
struct CollectArgs {
    /// The merged folder.
    #[arg(long)]
    out: PathBuf,
    /// Folders holding point-NNNN/ folders (default: --out itself).
    sources: Vec<PathBuf>,
}

/// `flexhil replay`'s flags.
#[derive(Args)]
struct ReplayArgs {
    /// The run folder (of `flexhil run` or `flexhil sim --out`).
    run_dir: PathBuf,
}

/// `flexhil identify`'s flags.
#[derive(Args)]
struct IdentifyArgs {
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
}

/// `flexhil export`'s flags.
#[derive(Args)]
struct ExportArgs {
    /// The run folder (of `flexhil run` or `flexhil sim --out`).
    run_dir: PathBuf,
    /// The folder to write the CSV files into.
    #[arg(long)]
    csv: PathBuf,
}

/// `flexhil recover`'s flags.
#[derive(Args)]
struct RecoverArgs {
    /// The recording (`RUN_DIR/run.mcap`).
    mcap: PathBuf,
    /// Where to write (default: beside it, `.recovered.mcap`).
    #[arg(long)]
    out: Option<PathBuf>,
}

/// `flexhil clean`'s flags.
#[derive(Args)]
struct CleanArgs {
    /// The domain.
    #[arg(long)]
    domain: String,
}

/// `flexhil bench`'s flags.
#[derive(Args)]
struct BenchArgs {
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
}

#[derive(Subcommand)]
enum BenchWhat {
    /// Alternating, in one invocation: cyclictest, the bare two-process loop and the rig
    /// (recording on, then off) at each rate; tables, ratios against the targets, histograms.
    Jitter(JitterArgs),
    /// A sweep's throughput on one thread and on `--jobs` threads, alternating: points per
    /// wall second and their ratio (target ≥ 0.9 × jobs).
    Sweep(SweepBenchArgs),
    /// Cells drawn at random from the encoder map's axes' ranges (fixed seed), both scenarios,
    /// both laws, 30 s each: the table, the worst rnn/pid ratio, exit 3 if a cell fails.
    RandomCells(RandomCellsArgs),
    /// Processes the run did not start join a live run's domain one after another (a
    /// `controller --standalone`, a `recorder --standalone`, `flexhil fault reset`): the
    /// driver's largest gap and the controller's largest latency in each join's window,
    /// against a quiet window before it.
    Join(JoinBenchArgs),
}

/// `flexhil bench join`'s flags.
#[derive(Args)]
struct JoinBenchArgs {
    /// Joins in the run (in turn: controller, recorder, fault reset).
    #[arg(long, default_value_t = 21)]
    joins: usize,
    /// Seconds from one join to the next.
    #[arg(long, default_value_t = 1.5, allow_hyphen_values = true)]
    every: f64,
    /// Scenario file (default: config/default.toml).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Without the real-time options.
    #[arg(long)]
    no_rt: bool,
    /// Output folder (default: runs/bench-join-<pid>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// The run's domain (default: join<pid>).
    #[arg(long)]
    domain: Option<String>,
    /// Another joiner, "PROGRAM ARGS" (given `--domain D`), taking turns with the built-in
    /// ones (repeatable).
    #[arg(long = "joiner", value_name = "PROGRAM ARGS")]
    joiners: Vec<String>,
}

/// `flexhil bench sweep`'s flags.
#[derive(Args)]
struct SweepBenchArgs {
    /// Scenario of every point (default: config/default.toml).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Threads of the parallel sweep (default: every core).
    #[arg(long)]
    jobs: Option<usize>,
    /// Points of the grid.
    #[arg(long, default_value_t = 8)]
    points: usize,
    /// Simulated seconds per point.
    #[arg(long, default_value_t = 10.0, allow_hyphen_values = true)]
    duration: f64,
    /// Rounds of one thread, then `--jobs`.
    #[arg(long, default_value_t = 3)]
    rounds: usize,
}

/// `flexhil bench random-cells`'s flags.
#[derive(Args)]
struct RandomCellsArgs {
    /// How many cells to draw (each runs in both scenarios with both laws).
    #[arg(long, default_value_t = 40)]
    count: usize,
    /// The draw's seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// The folder of the scenarios default.toml and physical.toml.
    #[arg(long, default_value = "config")]
    config_dir: PathBuf,
    /// Worker threads (default: every core).
    #[arg(long)]
    jobs: Option<usize>,
}

/// `flexhil bench jitter`'s flags.
#[derive(Args)]
struct JitterArgs {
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
    /// Also measure the rig in a layout, CPU placement / controller wait (repeat for several):
    /// `free`, `one-core` (driver and controller on one CPU, the recorder on the other) or
    /// `one-each`, then `event` or `spin`, e.g. `one-each/spin`; `all` for all six.
    #[arg(long = "layout", value_name = "PLACEMENT/WAIT")]
    layouts: Vec<String>,
}

/// What `bench jitter --with` puts beside the rig.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum BenchBeside {
    /// The shadow plant (`flexhil run --shadow`).
    Shadow,
    /// The live view with a subscribed viewer (`flexhil run --live`).
    Viewer,
}

/// A command's result: its outcome printed as it says (its [`Outcome::print`]) with its exit
/// code, or its error on stderr with the code `err` gives it.
fn finish<T: Outcome, E: Display>(r: Result<T, E>, err: impl FnOnce(&E) -> u8) -> ExitCode {
    match r {
        Ok(t) => {
            // a closed stream loses the words, not the exit code
            let _ = t.print(&mut std::io::stdout(), &mut std::io::stderr());
            ExitCode::from(t.exit_code())
        }
        Err(e) => {
            errln!("error: {e}");
            ExitCode::from(err(&e))
        }
    }
}

/// A flag set by Ctrl-C (and SIGTERM), for the commands that stop cleanly.
fn stop_on_ctrl_c() -> anyhow::Result<Arc<AtomicBool>> {
    let stop = Arc::new(AtomicBool::new(false));
    let s2 = stop.clone();
    ctrlc::set_handler(move || s2.store(true, Ordering::Relaxed)).context("installing Ctrl-C")?;
    Ok(stop)
}

/// The folder of this executable, where the rig's other processes are.
fn bin_dir() -> anyhow::Result<PathBuf> {
    let exe = std::env::current_exe().context("locating flexhil")?;
    Ok(exe.parent().map(PathBuf::from).unwrap_or_default())
}

fn run(a: RunArgs) -> anyhow::Result<ExitCode> {
    let flags = flexhil_launcher::request::RunFlags {
        config: a.config,
        duration_s: a.duration,
        out: a.out,
        domain: a.domain,
        no_rt: a.no_rt,
        driver: a.driver,
        no_record: a.no_record,
        shadow: a.shadow,
        live: a.live,
        live_wait_s: a.live_wait,
    };
    let r = flexhil_launcher::request::run(flags, bin_dir()?, stop_on_ctrl_c()?);
    Ok(finish(r, |e| e.exit_code()))
}

fn check_driver(a: CheckDriverArgs) -> ExitCode {
    let flags = flexhil_conformance::flags::CheckFlags {
        domain: a.domain,
        seconds: a.seconds,
        probe: a.probe,
        config: a.config,
        max_p99_periods: a.max_p99_periods,
        no_rt: a.no_rt,
    };
    let r = flexhil_conformance::flags::check_driver(flags);
    finish(r, |e| e.exit_code())
}

fn sim(a: SimArgs) -> ExitCode {
    let request = flexhil_report::sim_command::SimRequest {
        config: a.config,
        duration_s: a.duration,
        csv: a.csv,
        out: a.out,
        load_weights: a.load_weights,
        save_weights: a.save_weights,
        set_at: a.set_at,
    };
    let r = with_bar("sim", "ticks", |p| {
        flexhil_report::sim_command::sim(&request, p)
    });
    finish(r, |e| e.exit_code())
}

fn bench(a: BenchArgs) -> ExitCode {
    let r = with_bar("bench", "runs", |p| {
        flexhil_sim::speed::bench(a.config.as_deref(), a.duration, a.repeat, p)
    });
    finish(r, |e| e.exit_code())
}

fn bench_sweep(a: SweepBenchArgs) -> ExitCode {
    let o = flexhil_report::sweep::scaling::ScalingOptions {
        config: a.config,
        jobs: flexhil_report::sweep::command::jobs_or_cores(a.jobs),
        points: a.points,
        duration_s: a.duration,
        rounds: a.rounds,
    };
    let r = with_bar("bench sweep", "sweeps", |p| {
        flexhil_report::sweep::scaling::bench(&o, p)
    });
    finish(r, |e| e.exit_code())
}

fn random_cells(a: RandomCellsArgs) -> ExitCode {
    let jobs = flexhil_report::sweep::command::jobs_or_cores(a.jobs);
    let r = with_bar("random cells", "runs", |p| {
        flexhil_report::robustness::random::run_drawn(&a.config_dir, a.seed, a.count, jobs, p)
            .map(|map| flexhil_report::robustness::random::Drawn { map, seed: a.seed })
    });
    finish(r, |_| 2)
}

fn jitter(a: JitterArgs) -> anyhow::Result<ExitCode> {
    let o = flexhil_report::jitter::JitterOptions {
        rates_hz: a.rates,
        seconds: a.seconds,
        rounds: a.rounds,
        out: a.out,
        no_rt: a.no_rt,
        config: a.config,
        bin_dir: bin_dir()?,
        stop: stop_on_ctrl_c()?,
        with_shadow: a.with.contains(&BenchBeside::Shadow),
        with_viewer: a.with.contains(&BenchBeside::Viewer),
        layouts: a.layouts,
    };
    let r = flexhil_report::progress::with_labelled_bar("", "", |p, _| {
        flexhil_report::jitter::bench::bench(&o, p)
    });
    Ok(finish(r, |e| e.exit_code()))
}

fn bench_join(a: JoinBenchArgs) -> anyhow::Result<ExitCode> {
    let o = flexhil_report::jitter::join::JoinOptions {
        joins: a.joins,
        every_s: a.every,
        config: a.config,
        no_rt: a.no_rt,
        out: a
            .out
            .unwrap_or_else(|| PathBuf::from(format!("runs/bench-join-{}", std::process::id()))),
        bin_dir: bin_dir()?,
        domain: a.domain,
        extra: a.joiners,
    };
    let r = flexhil_report::jitter::join::bench(&o);
    Ok(finish(r, |e| e.exit_code()))
}

fn compare(a: CompareArgs) -> ExitCode {
    let r = flexhil_report::progress::with_labelled_bar("compare", "runs", |p, line| {
        flexhil_sim::compare::compare(&a.configs, a.duration, line, |k, n| p(k, n, ""))
    });
    finish(r, |e| e.exit_code())
}

fn report(a: ReportArgs) -> ExitCode {
    let spinner = flexhil_report::progress::spinner("reading the run, drawing");
    let r = flexhil_report::command::report_run(&a.run_dir, a.out.as_deref(), || {
        flexhil_report::progress::spin(&spinner)
    });
    spinner.finish_and_clear();
    finish(r, |e| e.exit_code())
}

fn reproduce(a: ReproduceArgs) -> ExitCode {
    use flexhil_report::reproduction::command;
    let r = with_bar("reproduce", "runs", |p| {
        command::reproduce(&a.out, a.config_dir.as_deref(), a.duration, p)
    });
    finish(r, |e| e.exit_code())
}

fn robustness(a: RobustnessArgs) -> ExitCode {
    let request = flexhil_report::robustness::command::MapRequest {
        spec: a.spec,
        out: a.out,
        jobs: a.jobs,
        corners: a.corners,
    };
    let r = with_bar("robustness", "runs", |p| {
        flexhil_report::robustness::command::robustness(&request, p)
    });
    finish(r, |e| e.exit_code())
}

fn sweep(a: SweepArgs) -> ExitCode {
    let request = flexhil_report::sweep::command::SweepRequest {
        spec: a.spec,
        out: a.out,
        index: a.index,
        jobs: a.jobs,
        count: a.count,
    };
    let r = with_bar("sweep", "points", |p| {
        flexhil_report::sweep::command::sweep(&request, p)
    });
    finish(r, |e| e.exit_code())
}

fn collect(a: CollectArgs) -> ExitCode {
    let r = flexhil_report::sweep::command::collect_into(&a.out, &a.sources);
    finish(r, |e| e.exit_code())
}

fn identify(a: IdentifyArgs) -> ExitCode {
    let o = flexhil_report::identify::IdentifyOptions {
        run_dir: a.run_dir,
        params: a.params,
        horizon_s: a.horizon,
        out: a.out,
    };
    finish(flexhil_report::identify::identify(&o), |e| e.exit_code())
}

fn clean(a: CleanArgs) -> ExitCode {
    finish(flexhil_wire::domain::clean(&a.domain), |e| e.exit_code())
}

fn drive_fault(a: FaultArgs) -> ExitCode {
    let r = flexhil_driver::fault_command::fault(&a.domain, &a.action, a.fault.as_deref());
    finish(r, |e| e.exit_code())
}

/// The commands that start processes keep Rust's ignored SIGPIPE (a closed pipe must not
/// kill a supervisor); the others end quietly when their reader goes away.
fn supervises(c: &Command) -> bool {
    matches!(
        c,
        Command::Run(_)
            | Command::CheckDriver(_)
            | Command::Bench(BenchArgs {
                what: Some(BenchWhat::Jitter(_)),
                ..
            })
    )
}

fn main() -> anyhow::Result<ExitCode> {
    let command = Cli::parse().command;
    if !supervises(&command) {
        flexhil_rt::default_sigpipe();
    }
    Ok(match command {
        Command::Run(a) => run(a)?,
        Command::CheckDriver(a) => check_driver(a),
        Command::Fault(a) => drive_fault(a),
        Command::Sim(a) => sim(a),
        Command::Compare(a) => compare(a),
        Command::Report(a) => report(a),
        Command::Reproduce(a) => reproduce(a),
        Command::Robustness(a) => robustness(a),
        Command::Sweep(a) => sweep(a),
        Command::Collect(a) => collect(a),
        Command::Replay(a) => {
            let r = flexhil_report::replay::command::replay_dir(&a.run_dir);
            finish(r, |e| e.exit_code())
        }
        Command::Identify(a) => identify(a),
        Command::Export(a) => {
            let r = flexhil_report::export::export(&a.run_dir, &a.csv);
            finish(r, |e| e.exit_code())
        }
        Command::Recover(a) => {
            let r = flexhil_runfolder::recover::recover(&a.mcap, a.out.as_deref());
            finish(r, |e| e.exit_code())
        }
        Command::Clean(a) => clean(a),
        Command::Bench(BenchArgs {
            what: Some(BenchWhat::Jitter(a)),
            ..
        }) => jitter(a)?,
        Command::Bench(BenchArgs {
            what: Some(BenchWhat::Sweep(a)),
            ..
        }) => bench_sweep(a),
        Command::Bench(BenchArgs {
            what: Some(BenchWhat::RandomCells(a)),
            ..
        }) => random_cells(a),
        Command::Bench(BenchArgs {
            what: Some(BenchWhat::Join(a)),
            ..
        }) => bench_join(a)?,
        Command::Bench(a) => bench(a),
    })
}
