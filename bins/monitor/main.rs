//! `monitor --domain D (--launcher-pid P | --standalone) [--config F] --out DIR --listen ADDR:PORT
//! [--wait-viewer S]`: the live view. It subscribes to every channel like the recorder and serves
//! them to Foxglove over its WebSocket protocol (Open connection → Foxglove WebSocket →
//! `ws://ADDR:PORT`). Outside the loop: a slow viewer drops messages for itself, never for the loop
//! or the recorder; a guard in front of the server serves its owner's processes only and caps
//! viewers, handshakes and viewer messages (`flexhil_monitor::guard`).

use clap::Parser;
use flexhil_monitor::MonitorOptions;
use flexhil_rig::process::cli::{ProcessCli, Role};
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
    let o = MonitorOptions {
        listen: cli.listen,
        wait_viewer_s: cli.wait_viewer,
    };
    match flexhil_rig::process::run(&cli.process, Role::Recorder, |a| {
        flexhil_monitor::run(a, &o)
    }) {
        Ok(r) => flexhil_rt::errln!("{r}"),
        Err(e) => {
            flexhil_rt::errln!("monitor: error: {e}");
            return ExitCode::from(e.exit_code());
        }
    }
    ExitCode::SUCCESS
}
