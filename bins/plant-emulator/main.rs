//! `plant-emulator --domain D [--config F] [--out DIR] [--duration S] [--no-rt]`: the emulated
//! arm behind the hardware interface, on the generic driver host: the clock master of a HIL
//! run. A real motor-driver process takes its place by speaking the same samples
//! (`docs/driver-contract.md`).

use clap::Parser;
use flexhil_config::Scenario;
use flexhil_driver::cli::{prepare, DriverCli};
use flexhil_emulator::EmulatedArm;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "plant-emulator",
    version,
    about = "The emulated arm: the clock master of a HIL run"
)]
struct Cli {
    #[command(flatten)]
    driver: DriverCli,
    /// No arm, no physics: the host around a drive that reads zeros (the architecture's
    /// floor, for `flexhil bench jitter`).
    #[arg(long)]
    bare: bool,
    /// Emulate an arm that differs from the scenario: `KEY=VALUE` (repeatable, e.g.
    /// `--set plant.m2_kg=0.27`). Only this process sees it: the run's scenario, the
    /// controller and the shadow keep the file's values (hardware the model does not match).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    settings: Vec<String>,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    // the whole scenario, validated: the emulator needs the arm's parameters
    let scenario = match Scenario::load_or_default(cli.driver.config.as_deref()).and_then(|s| {
        match cli.settings.is_empty() {
            true => Ok(s),
            false => s.with_settings(&cli.settings, "--set"),
        }
    }) {
        Ok(s) => s,
        Err(e) => {
            flexhil_rt::errln!("plant-emulator: error: {e}");
            return ExitCode::from(2);
        }
    };
    let (options, _rt) = match prepare(&cli.driver) {
        Ok(x) => x,
        Err(e) => {
            flexhil_rt::errln!("plant-emulator: error: {e}");
            return e.exit_code();
        }
    };
    if cli.bare {
        return match flexhil_driver::run_driver(&options, &mut flexhil_driver::null::NullDrive) {
            Ok(_) => ExitCode::SUCCESS,
            Err(e) => {
                flexhil_rt::errln!("plant-emulator: error: {e}");
                ExitCode::from(1)
            }
        };
    }
    let mut arm = match EmulatedArm::from_scenario(&scenario) {
        Ok(a) => a,
        Err(e) => {
            flexhil_rt::errln!("plant-emulator: error: building the arm: {e}");
            return ExitCode::from(2);
        }
    };
    match flexhil_driver::run_driver(&options, &mut arm) {
        Ok(r) => {
            flexhil_rt::errln!(
                "plant-emulator: {} ticks, {} deadline misses, {} skipped",
                r.ticks,
                r.deadline_misses,
                r.skipped_ticks
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            flexhil_rt::errln!("plant-emulator: error: {e}");
            ExitCode::from(1)
        }
    }
}
