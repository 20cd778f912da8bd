//! The start-up of the rig's own processes (`controller`, `recorder`, `shadow`, `monitor`):
//! the flags every process of a run takes ([`ProcessCli`], shared with the drivers), the
//! whole scenario read and validated, Ctrl-C, the real-time set-up.

use crate::process::ProcessArgs;
use flexhil_scenario::config::Scenario;
pub use flexhil_wire::process_cli::{ProcessCli, StartError};

/// Which process is starting (selects its real-time options).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// `controller`.
    Controller,
    /// `recorder`.
    Recorder,
}

/// Load the scenario, install the Ctrl-C/SIGTERM handler, apply the real-time options. Keep
/// the returned guard alive for the process's life.
pub fn prepare(
    cli: &ProcessCli,
    role: Role,
) -> Result<(ProcessArgs, flexhil_rt::RtGuard), StartError> {
    let hearing = cli.check()?;
    let scenario = Scenario::load_or_default(cli.config.as_deref())
        .map_err(|e| StartError::Scenario(Box::new(e)))?;
    let rt = match role {
        Role::Controller => &scenario.hil.controller_rt,
        Role::Recorder => &scenario.hil.recorder_rt,
    };
    let started = cli.start(hearing, rt)?;
    Ok((
        ProcessArgs {
            domain: cli.domain.clone(),
            scenario,
            out: cli.out.clone(),
            duration_s: cli.duration,
            stop: started.stop,
            no_rt: cli.no_rt,
            hearing: started.hearing,
            rt_refused_errno: started.guard.refused_errno(),
        },
        started.guard,
    ))
}
