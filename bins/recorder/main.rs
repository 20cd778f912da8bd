//! `recorder --domain D [--config F] --out DIR`: records every channel of the domain into
//! `DIR/run.mcap` (Foxglove, PlotJuggler), counts lost samples, writes the run's figures.

use clap::Parser;
use flexhil_hil::cli::{prepare, ProcessCli, Role};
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
    let (args, _rt) = match prepare(&cli.process, Role::Recorder) {
        Ok(x) => x,
        Err(e) => {
            flexhil_rt::errln!("recorder: error: {e}");
            return e.exit_code();
        }
    };
    let result = flexhil_hil::recorder::run(&args);
    // the last process of a domain to leave removes what is left of it
    let _ = flexhil_wire::domain::clean(&args.domain);
    match result {
        Ok((r, _)) => {
            flexhil_rt::errln!("recorder: {} samples lost", r.total_gaps);
            ExitCode::SUCCESS
        }
        Err(e) => {
            flexhil_rt::errln!("recorder: error: {e}");
            ExitCode::from(1)
        }
    }
}
