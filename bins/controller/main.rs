//! `controller --domain D [--config F] [--out DIR]`: the scenario's controller (the paper's
//! RNN law by default), answering every sensor sample of the domain with a torque command.
//! Runs until SIGINT; `--load-weights` resumes a saved network.

use clap::Parser;
use flexhil_hil::cli::{prepare, ProcessCli, Role};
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
    let (args, _rt) = match prepare(&cli.process, Role::Controller) {
        Ok(x) => x,
        Err(e) => {
            flexhil_rt::errln!("controller: error: {e}");
            return e.exit_code();
        }
    };
    let controller =
        match flexhil_hil::controller::build(&args.scenario, cli.load_weights.as_deref()) {
            Ok(c) => c,
            Err(e) => {
                flexhil_rt::errln!("controller: error: {e}");
                return ExitCode::from(2);
            }
        };
    let result = flexhil_hil::controller::run(&args, controller);
    // the last process of a domain to leave removes what is left of it
    let _ = flexhil_wire::domain::clean(&args.domain);
    match result {
        Ok(r) => {
            flexhil_rt::errln!("controller: {} steps", r.ticks);
            ExitCode::SUCCESS
        }
        Err(e) => {
            flexhil_rt::errln!("controller: error: {e}");
            ExitCode::from(1)
        }
    }
}
