//! The `plant-emulator` process: the scenario read (with the emulator's own `--set`
//! departures), the driver host started around the emulated arm (or, `--bare`, around a drive
//! that reads zeros), its end said.

use crate::EmulatedArm;
use flexhil_driver::cli::{prepare, DriverCli, StartError};
use flexhil_driver::host::HostError;
use flexhil_scenario::config::{ConfigError, Scenario};

/// What to start.
#[derive(Debug, Clone)]
pub struct EmulatorRequest {
    /// The driver's flags.
    pub driver: DriverCli,
    /// No arm, no physics: the host around [`flexhil_driver::null::NullDrive`].
    pub bare: bool,
    /// `KEY=VALUE` departures of the emulated arm from the scenario (`--set`).
    pub settings: Vec<String>,
}

/// Why the emulator did not run to its end.
#[derive(Debug, thiserror::Error)]
pub enum EmulatorError {
    /// The scenario or a `--set` was refused (exit code 2).
    #[error(transparent)]
    Scenario(#[from] ConfigError),
    /// The process could not start (its exit code).
    #[error(transparent)]
    Start(#[from] StartError),
    /// The arm could not be built (exit code 2).
    #[error("building the arm: {0}")]
    Arm(#[from] flexhil_plant::PlantError),
    /// The host failed (exit code 1).
    #[error(transparent)]
    Host(#[from] HostError),
}

impl EmulatorError {
    /// 2 for bad input, 1 when the host failed; a start error's own code.
    pub fn exit_code(&self) -> u8 {
        match self {
            EmulatorError::Start(e) => e.exit_code(),
            EmulatorError::Host(_) => 1,
            _ => 2,
        }
    }
}

/// How the emulator ended.
#[derive(Debug, Clone)]
pub struct EmulatorEnd {
    /// The host's end line (cycles, misses), `None` for a bare host.
    pub line: Option<String>,
    /// The plant's numerical fault, if it had one: when (the run's t, s; the plant's own
    /// time, s) and what.
    pub fault: Option<(f64, f64, String)>,
}

impl std::fmt::Display for EmulatorEnd {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if let Some(l) = &self.line {
            write!(f, "{l}")?;
        }
        if let Some((t, plant_t, why)) = &self.fault {
            write!(
                f,
                "\nplant-emulator: numerical fault at t = {t:.3} s (the model had integrated \
                 {plant_t:.4} s of motion): {why}; the drive faulted there (torque off, the arm \
                 held)"
            )?;
        }
        Ok(())
    }
}

/// Said on stderr (the emulator's log) when there is something to say: the host's end line,
/// the plant's fault; exit code 0.
impl flexhil_rt::Outcome for EmulatorEnd {
    fn print(
        &self,
        _stdout: &mut dyn std::io::Write,
        stderr: &mut dyn std::io::Write,
    ) -> std::io::Result<()> {
        match self.line.is_some() || self.fault.is_some() {
            true => writeln!(stderr, "{self}"),
            false => Ok(()),
        }
    }
}

/// Start the emulator as `r` says and run it until its duration or a stop signal.
pub fn run(r: &EmulatorRequest) -> Result<EmulatorEnd, EmulatorError> {
    // the whole scenario, validated: the emulator needs the arm's parameters
    let mut scenario = Scenario::load_or_default(r.driver.process.config.as_deref())?;
    if !r.settings.is_empty() {
        scenario = scenario.with_settings(&r.settings, "--set")?;
    }
    let (options, _rt) = prepare(&r.driver)?;
    if r.bare {
        flexhil_driver::run_driver(&options, &mut flexhil_driver::null::NullDrive)?;
        return Ok(EmulatorEnd {
            line: None,
            fault: None,
        });
    }
    let mut arm = EmulatedArm::from_scenario(&scenario)?;
    let report = flexhil_driver::run_driver(&options, &mut arm)?;
    Ok(EmulatorEnd {
        line: Some(flexhil_driver::host::end_line(&report, options.period_ns)),
        fault: arm.fault().map(|(plant_t, why)| {
            (
                arm.fault_run_t_s().unwrap_or(plant_t),
                plant_t,
                why.to_string(),
            )
        }),
    })
}
