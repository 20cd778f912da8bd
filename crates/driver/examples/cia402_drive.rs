//! A CiA 402 drive on the generic host: two mock CiA 402 axes (the statusword/controlword
//! state machine, cyclic synchronous torque mode, fault injection: `flexhil_driver::cia402`)
//! as the arm's `Drive`. What an EtherCAT or CANopen driver does, with the bus replaced by the
//! mock: configure = shutdown + switch on, activate = enable operation, a fault from the
//! statusword and the error code 0x603F, reset = fault reset + shutdown + switch on.
//!
//! ```sh
//! target/release/flexhil run --driver target/release/examples/cia402_drive
//! target/release/examples/cia402_drive --domain bench --standalone --test-faults &
//! target/release/flexhil check-driver --domain bench --probe
//! ```

use flexhil_driver::cia402::Cia402Drive;
use flexhil_driver::cli::{prepare, DriverCli, DriverSettings};
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = DriverCli::from_args();
    let (options, _rt) = match prepare(&cli) {
        Ok(x) => x,
        Err(e) => {
            eprintln!("cia402_drive: error: {e}");
            return ExitCode::from(e.exit_code());
        }
    };
    let s = DriverSettings::load(cli.process.config.as_deref()).unwrap_or_default();
    let mut drive = Cia402Drive::new([s.initial.theta1_rad, 1.0], s.plant.torque_limit_n_m);
    match flexhil_driver::run_driver(&options, &mut drive) {
        Ok(r) => {
            eprintln!(
                "cia402_drive: {} cycles, {} misses",
                r.ticks, r.deadline_misses
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("cia402_drive: error: {e}");
            ExitCode::from(1)
        }
    }
}
