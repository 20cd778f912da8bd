//! A process of the rig's set from start to end: the flags and scenario ([`crate::process::cli`]), its
//! loop, and what is left of the domain removed when it leaves (the last process of a domain
//! to go cleans it). The `controller`, `recorder`, `shadow` and `monitor` binaries are this
//! and a line of output.

use crate::process::cli::{prepare, ProcessCli, Role, StartError};
use crate::process::{LoopError, ProcessArgs};
use flexhil_wire::ports::Events;
use flexhil_wire::EventKind;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

/// Why a process of the set ended in error.
#[derive(Debug, thiserror::Error)]
pub enum ProcessError<E: std::error::Error + 'static> {
    /// It could not start (the start error's exit code).
    #[error(transparent)]
    Start(#[from] StartError),
    /// Its loop failed.
    #[error(transparent)]
    Run(E),
}

/// An error of a process's loop with the exit code it ends the process with.
pub trait ExitCoded: std::error::Error {
    /// The process's exit code.
    fn exit_code(&self) -> u8;
}

impl<E: ExitCoded + 'static> ProcessError<E> {
    /// The start error's code, or the loop's.
    pub fn exit_code(&self) -> u8 {
        match self {
            ProcessError::Start(e) => e.exit_code(),
            ProcessError::Run(e) => e.exit_code(),
        }
    }
}

impl ExitCoded for LoopError {
    /// 1: the loop failed.
    fn exit_code(&self) -> u8 {
        1
    }
}

/// Start the process as `cli` says with the real-time options of `role`, run `body`, then
/// remove what is left of the domain if it was the last of it.
pub fn run<T, E: std::error::Error + 'static>(
    cli: &ProcessCli,
    role: Role,
    body: impl FnOnce(&ProcessArgs) -> Result<T, E>,
) -> Result<T, ProcessError<E>> {
    let (args, _rt) = prepare(cli, role)?;
    let result = body(&args);
    // the last process of a domain to leave removes what is left of it
    let _ = flexhil_wire::domain::clean(&args.domain);
    result.map_err(ProcessError::Run)
}

/// The loop of a process outside the real-time path (recorder, shadow, monitor), once its
/// ports are open: tell each real-time setting the OS refused (`RtRefused`, before `Ready`, as
/// [`ProcessArgs::rt_refused_errno`] says) and `Ready` (its value `ready_value`: the monitor's
/// port), then `poll` every `period` until `args.stop` is set or `args.duration_s` has passed.
/// The stop is read before the poll, so the last poll takes what arrived before the stop.
pub fn poll_until_stopped<E>(
    args: &ProcessArgs,
    events: &mut Events,
    ready_value: f64,
    period: Duration,
    mut poll: impl FnMut() -> Result<(), E>,
) -> Result<(), E> {
    poll_until_stopped_with(args, events, ready_value, period, |_| poll())
}

/// [`poll_until_stopped`] whose `poll` may publish events of its own on `events`.
pub fn poll_until_stopped_with<E>(
    args: &ProcessArgs,
    events: &mut Events,
    ready_value: f64,
    period: Duration,
    mut poll: impl FnMut(&mut Events) -> Result<(), E>,
) -> Result<(), E> {
    for &errno in &args.rt_refused_errno {
        events.emit(EventKind::RtRefused, errno, 0.0);
    }
    events.emit(EventKind::Ready, 0, ready_value);
    let t_end = args
        .duration_s
        .map(|d| Instant::now() + Duration::from_secs_f64(d));
    loop {
        let stopping =
            args.stop.load(Ordering::Relaxed) || t_end.is_some_and(|e| Instant::now() >= e);
        poll(events)?;
        if stopping {
            if !args.stop.load(Ordering::Relaxed) {
                // said, so that a summary that finds samples missing knows why
                flexhil_rt::errln!(
                    "stopped by itself at its --duration limit of {} s, before it was asked \
                     to: what came after is neither recorded nor served",
                    args.duration_s.unwrap_or(0.0)
                );
            }
            return Ok(());
        }
        std::thread::sleep(period);
    }
}
