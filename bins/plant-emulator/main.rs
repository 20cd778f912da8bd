//! `plant-emulator --domain D (--launcher-pid P | --standalone) [--config F] [--out DIR]
//! [--duration S] [--no-rt] [--test-faults] [--set KEY=VALUE]`: the emulated arm behind the
//! hardware interface, on the generic driver host: the clock master of a HIL run. A real
//! motor-driver process takes its place by speaking the same samples (`docs/driver-contract.md`).

use clap::Parser;
use flexhil_driver::cli::DriverCli;
use flexhil_emulator::process::EmulatorRequest;
use flexhil_rt::Outcome;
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
    let request = EmulatorRequest {
        driver: cli.driver,
        bare: cli.bare,
        settings: cli.settings,
    };
    match flexhil_emulator::process::run(&request) {
        Ok(end) => {
            // a closed log loses the words, not the exit code
            let _ = end.print(&mut std::io::stdout(), &mut std::io::stderr());
            ExitCode::from(end.exit_code())
        }
        Err(e) => {
            flexhil_rt::errln!("plant-emulator: error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}
