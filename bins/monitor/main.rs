//! `monitor --domain D [--config F] --out DIR --listen ADDR:PORT [--wait-viewer S]`: the live
//! view. It subscribes to every channel like the recorder and serves them to Foxglove over its
//! WebSocket protocol (Open connection → Foxglove WebSocket → `ws://ADDR:PORT`). Outside the
//! loop: a slow viewer drops messages for itself, never for the loop or the recorder.

use clap::Parser;
use flexhil_hil::cli::{prepare, ProcessCli, Role};
use flexhil_monitor::MonitorOptions;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "monitor",
    version,
    about = "The live view of a HIL run, for Foxglove"
)]
struct Cli {
    #[command(flatten)]
    process: ProcessCli,
    /// Where to listen: ADDR:PORT (0.0.0.0 for other hosts; port 0: any free one).
    #[arg(long, default_value = "127.0.0.1:8765")]
    listen: String,
    /// Wait up to this long for a viewer to subscribe to every channel before reporting ready
    /// (the launcher starts the loop after that), s.
    #[arg(long)]
    wait_viewer: Option<f64>,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let (args, _rt) = match prepare(&cli.process, Role::Recorder) {
        Ok(x) => x,
        Err(e) => {
            eprintln!("monitor: error: {e}");
            return e.exit_code();
        }
    };
    let o = MonitorOptions {
        listen: cli.listen,
        wait_viewer_s: cli.wait_viewer,
    };
    let result = flexhil_monitor::run(&args, &o);
    // the last process of a domain to leave removes what is left of it
    let _ = flexhil_wire::domain::clean(&args.domain);
    match result {
        Ok(r) => {
            let n: u64 = r.channels.iter().map(|c| c.1).sum();
            eprintln!(
                "monitor: {n} samples served on {}, {} viewers at most",
                r.listen, r.viewers_max
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("monitor: error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}
