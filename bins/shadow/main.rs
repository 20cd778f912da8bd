//! `shadow --domain D (--launcher-pid P | --standalone) [--config F] --out DIR`: the emulator's
//! model beside the drive. It predicts every sensor sample from the torque the drive applied,
//! publishes `flexhil/shadow` (prediction and residual per field) and writes `DIR/shadow.json`. It
//! is outside the loop (the recorder's non-real-time options): the loop never waits for it.

use clap::Parser;
use flexhil_rig::process::cli::{ProcessCli, Role};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "shadow",
    version,
    about = "The model beside the drive: predictions and residuals of a HIL run"
)]
struct Cli {
    #[command(flatten)]
    process: ProcessCli,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match flexhil_rig::process::run(&cli.process, Role::Recorder, flexhil_rig::shadow::run) {
        Ok(s) => {
            flexhil_rt::errln!("{}", s.end_line());
            ExitCode::SUCCESS
        }
        Err(e) => {
            flexhil_rt::errln!("shadow: error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}
