//! A test double for the run's verdict (`tests/e2e/verdict.rs`): the emulated arm behind the
//! driver host as a *real* drive would be — no ground truth — with the defects real drives
//! have been seen with, each chosen by a flag. Not a driver to use.
//!
//! ```sh
//! flexhil run --driver "target/release/examples/defect_drive --torque-scale 0.5"
//! ```
//!
//! - `--nan-read FROM_S,FOR_S`: its encoders read NaN from `FROM_S` after the activation
//!   for `FOR_S` (the arm still moves under the torque it is given);
//! - `--glitch AT_S`: one absurd sample (w_E = 1e307 m, rates ±1e300) at `AT_S`;
//! - `--torque-scale X`: it applies X times the torque and reports it applied;
//! - `--clock-scale X`: its cycle lasts X periods while its stamps say one (a bus clock
//!   running slow: its stamps are its own clock's);
//! - `--late-publish-us N`: it publishes each sample N µs after its wake stamp;
//! - `--rename-counter OLD=NEW`: its report spells a counter otherwise.

use clap::Parser;
use flexhil_driver::cli::{prepare, DriverCli};
use flexhil_driver::{CommandOutcome, Drive, Fault, Measurement};
use flexhil_emulator::EmulatedArm;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "defect_drive",
    about = "A defective drive, for the verdict's tests"
)]
struct Cli {
    #[command(flatten)]
    driver: DriverCli,
    /// NaN encoder readings from FROM_S after the activation for FOR_S: `FROM_S,FOR_S`.
    #[arg(long, value_delimiter = ',')]
    nan_read: Vec<f64>,
    /// One absurd sample at this time after the activation, s.
    #[arg(long)]
    glitch: Option<f64>,
    /// The torque applied is this times the torque reported applied.
    #[arg(long, default_value_t = 1.0)]
    torque_scale: f64,
    /// The cycle lasts this many periods while the stamps say one.
    #[arg(long, default_value_t = 1.0)]
    clock_scale: f64,
    /// Publish each sample this long after its wake stamp, µs.
    #[arg(long, default_value_t = 0)]
    late_publish_us: u64,
    /// Rename a counter of its report at the end: `OLD=NEW` (a foreign driver's spelling).
    #[arg(long)]
    rename_counter: Option<String>,
}

struct Defective {
    arm: EmulatedArm,
    cli_nan: Option<(f64, f64)>,
    glitch: Option<f64>,
    torque_scale: f64,
    clock_scale: f64,
    late_publish_ns: u64,
    /// CLOCK_MONOTONIC of the first deadline (the clock's origin) and of the activation.
    origin_ns: Option<u64>,
    activated_ns: Option<u64>,
    wake_ns: u64,
    glitched: bool,
}

impl Defective {
    /// Seconds since the activation, by the real clock.
    fn since_activation_s(&self) -> Option<f64> {
        let now = flexhil_rt::now_ns();
        self.activated_ns
            .map(|a| now.saturating_sub(a) as f64 * 1e-9)
    }
}

impl Drive for Defective {
    type Error = std::convert::Infallible;

    fn name(&self) -> &'static str {
        "defect-drive"
    }

    fn wait_next_cycle(&mut self, deadline_ns: u64) -> u64 {
        let origin = *self.origin_ns.get_or_insert(deadline_ns);
        // its own clock: `clock_scale` real periods for each of its periods
        let real = origin + ((deadline_ns - origin) as f64 * self.clock_scale) as u64;
        flexhil_rt::sleep_until_ns(real);
        let now = flexhil_rt::now_ns();
        self.arm.set_wake_ns(now);
        self.wake_ns = now;
        match self.clock_scale == 1.0 {
            true => now,
            // its own clock says it woke on time
            false => deadline_ns + now.saturating_sub(real),
        }
    }

    fn activate(&mut self) -> Result<(), Self::Error> {
        self.activated_ns.get_or_insert(flexhil_rt::now_ns());
        Ok(())
    }

    fn write(&mut self, tau_n_m: [f64; 2], outcome: CommandOutcome) -> Result<(), Fault> {
        let s = self.torque_scale;
        self.arm.write([tau_n_m[0] * s, tau_n_m[1] * s], outcome)
    }

    fn hold(&mut self) {
        self.arm.hold()
    }

    fn read(&mut self) -> Result<Measurement, Fault> {
        let mut m = self.arm.read()?;
        let t = self.since_activation_s();
        if let (Some(t), Some((from, span))) = (t, self.cli_nan) {
            if t >= from && t < from + span {
                m.theta_rad = [f64::NAN; 2];
            }
        }
        if let (Some(t), Some(at), false) = (t, self.glitch, self.glitched) {
            if t >= at {
                self.glitched = true;
                m.tip_deflection_m = 1e307;
                m.dtheta_rad_per_s = [1e300, -1e300];
            }
        }
        if self.late_publish_ns > 0 {
            // busy: a late bus read, not a sleep the scheduler may stretch
            while flexhil_rt::now_ns() < self.wake_ns + self.late_publish_ns {
                std::hint::spin_loop();
            }
        }
        Ok(m)
    }

    fn safe_stop(&mut self) {
        self.arm.safe_stop()
    }

    fn reset_fault(&mut self) -> Result<(), Fault> {
        self.arm.reset_fault()
    }

    fn inject_fault(&mut self, fault: Fault) -> bool {
        self.arm.inject_fault(fault)
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let run = || -> Result<(), String> {
        let scenario = flexhil_scenario::config::Scenario::load_or_default(
            cli.driver.process.config.as_deref(),
        )
        .map_err(|e| e.to_string())?;
        let (options, _rt) = prepare(&cli.driver).map_err(|e| e.to_string())?;
        let mut drive = Defective {
            arm: EmulatedArm::from_scenario(&scenario).map_err(|e| e.to_string())?,
            cli_nan: (cli.nan_read.len() == 2).then(|| (cli.nan_read[0], cli.nan_read[1])),
            glitch: cli.glitch,
            torque_scale: cli.torque_scale,
            clock_scale: cli.clock_scale,
            late_publish_ns: cli.late_publish_us * 1000,
            origin_ns: None,
            activated_ns: None,
            wake_ns: 0,
            glitched: false,
        };
        flexhil_driver::run_driver(&options, &mut drive).map_err(|e| e.to_string())?;
        if let (Some(rename), Some(out)) = (&cli.rename_counter, &cli.driver.process.out) {
            let (old, new) = rename.split_once('=').ok_or("--rename-counter OLD=NEW")?;
            let path = out.join("timing-driver.json");
            let text = std::fs::read_to_string(&path).map_err(|e| e.to_string())?;
            let text = text.replace(&format!("\"{old}\""), &format!("\"{new}\""));
            std::fs::write(&path, text).map_err(|e| e.to_string())?;
        }
        Ok(())
    };
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("defect_drive: error: {e}");
            ExitCode::from(1)
        }
    }
}
