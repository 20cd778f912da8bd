//! `recorder --domain D (--launcher-pid P | --standalone) [--config F] --out DIR`: records every
//! channel of the domain into `DIR/run.mcap` (Foxglove, PlotJuggler), counts lost samples, writes
//! the run's figures.

use clap::Parser;
use flexhil_rig::process::cli::{ProcessCli, Role};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "recorder",
    version,
    about = "Records a HIL run into an MCAP file"
)]
struct Cli {
    #[command(flatten)]
    process: ProcessCli,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match flexhil_rig::process::run(&cli.process, Role::Recorder, flexhil_rig::recorder::run) {
        Ok((r, _)) => {
            flexhil_rt::errln!("{}", r.end_line());
            ExitCode::SUCCESS
        }
        Err(e) => {
            flexhil_rt::errln!("recorder: error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}
