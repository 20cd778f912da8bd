//! `plant-emulator --domain D [--config F] [--out DIR]`: the emulated arm and its motor
//! drivers, the clock master of a HIL run. Needs nothing but the domain; runs until SIGINT.
//! A real motor-driver process takes its place by speaking the same samples.

use clap::Parser;
use flexhil_hil::cli::{prepare, ProcessCli, Role};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "plant-emulator",
    version,
    about = "The emulated arm: the clock master of a HIL run"
)]
struct Cli {
    #[command(flatten)]
    process: ProcessCli,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let (args, _rt) = match prepare(&cli.process, Role::Plant) {
        Ok(x) => x,
        Err(e) => {
            eprintln!("plant-emulator: error: {e}");
            return e.exit_code();
        }
    };
    match flexhil_hil::plant::run(&args) {
        Ok(r) => {
            eprintln!(
                "plant-emulator: {} ticks, {} deadline misses, {} skipped",
                r.ticks, r.deadline_misses, r.skipped_ticks
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("plant-emulator: error: {e}");
            ExitCode::from(1)
        }
    }
}
