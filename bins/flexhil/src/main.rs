//! `flexhil`: the rig's command line.
//!
//! - `flexhil sim [--config FILE] [--duration S] [--csv OUT]`: plant and controller in
//!   lockstep, offline, deterministic.
//! - `flexhil bench [--config FILE] [--duration S] [--repeat N]`: simulated seconds per wall
//!   second of the offline simulator, single-threaded.
//!
//! Exit codes: 0 success, 2 bad configuration or usage, 1 any other failure.

use anyhow::Context;
use clap::{Parser, Subcommand};
use flexhil_config::{ConfigError, Scenario};
use flexhil_sim::{CsvTrace, Simulation};
use std::path::PathBuf;
use std::process::ExitCode;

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
    /// Run plant and controller offline in one process, as fast as possible.
    Sim {
        /// Scenario file (default: config/default.toml).
        #[arg(long)]
        config: Option<PathBuf>,
        /// Simulated duration, s (default: the scenario's run.duration_s).
        #[arg(long, allow_hyphen_values = true)]
        duration: Option<f64>,
        /// Write one CSV row per control tick here.
        #[arg(long)]
        csv: Option<PathBuf>,
    },
    /// Measure the offline simulator's speed (simulated s per wall s).
    Bench {
        /// Scenario file (default: config/default.toml).
        #[arg(long)]
        config: Option<PathBuf>,
        /// Simulated seconds per repetition.
        #[arg(long, default_value_t = 60.0)]
        duration: f64,
        /// Repetitions; best and median are reported.
        #[arg(long, default_value_t = 5)]
        repeat: usize,
    },
}

fn load(path: Option<&std::path::Path>) -> Result<Scenario, ExitCode> {
    Scenario::load_or_default(path).map_err(|e: ConfigError| {
        eprintln!("error: {e}");
        ExitCode::from(2)
    })
}

fn duration(d: Option<f64>, s: &Scenario) -> Result<f64, ExitCode> {
    match d {
        Some(d) if !(d.is_finite() && d > 0.0) => {
            eprintln!("error: --duration {d}: allowed: a finite number of seconds > 0");
            Err(ExitCode::from(2))
        }
        Some(d) => Ok(d),
        None => Ok(s.run.duration_s),
    }
}

fn sim(
    config: Option<PathBuf>,
    dur: Option<f64>,
    csv: Option<PathBuf>,
) -> anyhow::Result<ExitCode> {
    let s = match load(config.as_deref()) {
        Ok(s) => s,
        Err(code) => return Ok(code),
    };
    let d = match duration(dur, &s) {
        Ok(d) => d,
        Err(code) => return Ok(code),
    };
    let mut sim = Simulation::new(&s).context("building the simulation")?;
    let n_modes = s.plant.modes;
    let summary = match csv {
        Some(path) => {
            let file = std::fs::File::create(&path)
                .with_context(|| format!("creating {}", path.display()))?;
            let mut trace = CsvTrace::new(std::io::BufWriter::new(file), n_modes)?;
            let mut err = None;
            let summary = sim.run(d, |r| {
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
        None => sim.run(d, |_| {}),
    };
    println!("{summary}");
    Ok(ExitCode::SUCCESS)
}

fn bench(config: Option<PathBuf>, dur: f64, repeat: usize) -> anyhow::Result<ExitCode> {
    let s = match load(config.as_deref()) {
        Ok(s) => s,
        Err(code) => return Ok(code),
    };
    let mut factors: Vec<f64> = (0..repeat.max(1))
        .map(|_| {
            let mut sim = Simulation::new(&s)?;
            Ok(sim.run(dur, |_| {}).real_time_factor())
        })
        .collect::<anyhow::Result<_>>()?;
    factors.sort_by(f64::total_cmp);
    println!(
        "offline simulator, {} s simulated x {} runs, single thread: real-time factor best {:.0}, median {:.0}, worst {:.0}",
        dur,
        factors.len(),
        factors[factors.len() - 1],
        factors[factors.len() / 2],
        factors[0]
    );
    Ok(ExitCode::SUCCESS)
}

fn main() -> anyhow::Result<ExitCode> {
    match Cli::parse().command {
        Command::Sim {
            config,
            duration,
            csv,
        } => sim(config, duration, csv),
        Command::Bench {
            config,
            duration,
            repeat,
        } => bench(config, duration, repeat),
    }
}
