//! A motor driver in 85 lines of code: mock hardware behind the [`Drive`] trait, on the generic host.
//!
//! Needs: nothing but this workspace (`cargo build --release --examples`). Run it in the
//! emulator's place with the real controller and recorder:
//!
//! ```sh
//! target/release/flexhil run --driver target/release/examples/mock_drive
//! ```
//!
//! or alone, and check it: `mock_drive --domain D --standalone &` then
//! `flexhil check-driver --domain D --probe`.
//! What a real driver replaces is listed in `crates/driver/examples/README.md`.

use flexhil_driver::cli::{prepare, DriverCli};
use flexhil_driver::{clock, status, CommandOutcome, Drive, Fault, Measurement};
use std::process::ExitCode;

/// The "hardware": two joints, each a rotor of inertia `J` (no arm, no surface): a loopback.
struct MockDrive {
    theta_rad: [f64; 2],
    dtheta_rad_per_s: [f64; 2],
    last_ns: Option<u64>,
    now_ns: u64,
    saturated: bool,
}

const J_KG_M2: f64 = 0.3;
const TORQUE_LIMIT_N_M: f64 = 20.0;

impl Drive for MockDrive {
    type Error = std::convert::Infallible;

    fn name(&self) -> &'static str {
        "mock-drive"
    }

    // a real drive: wait for the bus cycle (EtherCAT DC sync, CAN SYNC) instead of sleeping
    fn wait_next_cycle(&mut self, deadline_ns: u64) -> u64 {
        clock::sleep_until_ns(deadline_ns);
        self.last_ns = Some(self.now_ns).filter(|&t| t != 0);
        self.now_ns = clock::now_ns();
        self.now_ns
    }

    // a real drive: CiA 402 "switch on", "enable operation", release the brakes
    fn activate(&mut self) -> Result<(), Self::Error> {
        Ok(())
    }

    // a real drive: write the target torque into the output PDO
    // (a real drive: its fault bits, e.g. overcurrent, come back as `Err(Fault)`)
    fn write(&mut self, tau_n_m: [f64; 2], _outcome: CommandOutcome) -> Result<(), Fault> {
        let dt = self
            .last_ns
            .map_or(0.0, |t| (self.now_ns - t) as f64 * 1e-9);
        self.saturated = false;
        for i in 0..2 {
            let tau = tau_n_m[i].clamp(-TORQUE_LIMIT_N_M, TORQUE_LIMIT_N_M);
            self.saturated |= tau != tau_n_m[i];
            self.dtheta_rad_per_s[i] += tau / J_KG_M2 * dt;
            self.theta_rad[i] += self.dtheta_rad_per_s[i] * dt;
        }
        Ok(())
    }

    // a real drive: torque off, brakes engaged
    fn hold(&mut self) {
        self.dtheta_rad_per_s = [0.0; 2];
    }

    // a real drive: encoders, strain gauges and the force sensor from the input PDO
    fn read(&mut self) -> Result<Measurement, Fault> {
        Ok(Measurement {
            theta_rad: self.theta_rad,
            dtheta_rad_per_s: self.dtheta_rad_per_s,
            status: if self.saturated {
                status::TORQUE_SATURATED
            } else {
                0
            },
            ..Measurement::default()
        })
    }

    // a real drive: quick stop
    fn safe_stop(&mut self) {}
}

fn main() -> ExitCode {
    let (options, _rt) = match prepare(&DriverCli::from_args()) {
        Ok(x) => x,
        Err(e) => {
            eprintln!("mock_drive: error: {e}");
            return ExitCode::from(e.exit_code());
        }
    };
    let mut drive = MockDrive {
        theta_rad: [0.4, 1.09],
        dtheta_rad_per_s: [0.0; 2],
        last_ns: None,
        now_ns: 0,
        saturated: false,
    };
    match flexhil_driver::run_driver(&options, &mut drive) {
        Ok(r) => {
            eprintln!(
                "mock_drive: {} cycles, {} misses",
                r.ticks, r.deadline_misses
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("mock_drive: error: {e}");
            ExitCode::from(1)
        }
    }
}
