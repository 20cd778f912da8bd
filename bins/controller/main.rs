//! `controller --domain D (--launcher-pid P | --standalone) [--config F] [--out DIR]`: the
//! scenario's controller (the paper's RNN law by default), answering every sensor sample of the
//! domain with a torque command. Runs until SIGINT; `--load-weights` resumes a saved network.
//! `flexhil run` passes `--launcher-pid`; a process started by hand says `--standalone`.

use clap::Parser;
use flexhil_rig::process::cli::ProcessCli;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "controller",
    version,
    about = "The arm's controller in a HIL run"
)]
struct Cli {
    #[command(flatten)]
    process: ProcessCli,
    /// Start the RNN from weights saved by a previous run (`<out>/weights.json`).
    #[arg(long)]
    load_weights: Option<PathBuf>,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match flexhil_rig::controller::process(&cli.process, cli.load_weights.as_deref()) {
        Ok(ticks) => {
            flexhil_rt::errln!("controller: {ticks} steps");
            ExitCode::SUCCESS
        }
        Err(e) => {
            flexhil_rt::errln!("controller: error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}
