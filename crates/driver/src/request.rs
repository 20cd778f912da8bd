//! Requests to a running driver over `flexhil/events` (`flexhil fault reset|inject`): a fault
//! reset (the drive leaves its fault, inactive until a new activation) and, for a driver
//! started with `--test-faults`, a fault injection. Each waits for the driver's answer.

use flexhil_core::signals::{Fault, FaultCode};
use flexhil_wire::ports::{self, Events, PortError};
use flexhil_wire::{service, EventKind, EventSample, Source, WIRE_VERSION};
use std::time::{Duration, Instant};

/// What the driver answered.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Answer {
    /// It left the fault (`FaultReset`): inactive, it activates again on on-time commands.
    Reset(FaultCode),
    /// It is in fault (`DriveFault`): the injected one, or the one that persists after a reset.
    Faulted(Fault),
    /// It refused the request (`RequestRefused`), with the reason
    /// ([`flexhil_wire::refusal`]).
    Refused(u32),
    /// No answer in time: no driver (or one that does not answer every request).
    Silent,
}

/// Why a request could not be sent.
#[derive(Debug, thiserror::Error)]
pub enum RequestError {
    /// A port of the contract.
    #[error(transparent)]
    Port(#[from] PortError),
}

/// Ask the driver of `domain` to reset its fault; its answer within `wait`.
pub fn reset(domain: &str, wait: Duration) -> Result<Answer, RequestError> {
    request(domain, EventKind::ResetRequest, 0, 0.0, wait)
}

/// Ask the driver of `domain` (started with `--test-faults`) to fault with `f`; its answer
/// within `wait`.
pub fn inject(domain: &str, f: Fault, wait: Duration) -> Result<Answer, RequestError> {
    request(
        domain,
        EventKind::InjectFault,
        f.code as u32,
        f.detail as f64,
        wait,
    )
}

fn request(
    domain: &str,
    kind: EventKind,
    code: u32,
    value: f64,
    wait: Duration,
) -> Result<Answer, RequestError> {
    let node = ports::node(domain, &format!("flexhil-request-{}", std::process::id()))?;
    let answers = ports::subscriber::<EventSample>(&node, service::EVENTS, 256)?;
    let mut events = Events::new(&node, Source::Launcher)?;
    events.emit(kind, code, value);
    let answer = wait_answer(&answers, kind, wait);
    drop(answers);
    // the request's sample lives in this publisher's memory: stay until every subscriber (the
    // recorder polls every 10 ms, the launcher every 50 ms) has taken it
    std::thread::sleep(Duration::from_millis(300));
    drop(events);
    drop(node);
    // as every process of a domain does at exit: remove what dead nodes left
    let _ = flexhil_wire::domain::clean(domain);
    Ok(answer)
}

fn wait_answer(
    answers: &iceoryx2::port::subscriber::Subscriber<
        iceoryx2::prelude::ipc::Service,
        EventSample,
        (),
    >,
    kind: EventKind,
    wait: Duration,
) -> Answer {
    let t = Instant::now();
    while t.elapsed() < wait {
        while let Ok(Some(e)) = answers.receive() {
            if e.version != WIRE_VERSION || e.source != Source::Plant as u32 {
                continue;
            }
            match EventKind::from_code(e.kind) {
                Some(EventKind::FaultReset) => {
                    return Answer::Reset(FaultCode::from_code(e.code).unwrap_or(FaultCode::Other))
                }
                Some(EventKind::RequestRefused) if e.code == kind as u32 => {
                    return Answer::Refused(e.value as u32)
                }
                Some(EventKind::DriveFault) => {
                    return Answer::Faulted(Fault {
                        code: FaultCode::from_code(e.code).unwrap_or(FaultCode::Other),
                        detail: e.value as u32,
                    })
                }
                _ => {}
            }
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    Answer::Silent
}
