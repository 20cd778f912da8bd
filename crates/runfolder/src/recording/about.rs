//! What a run's recording says about itself, in plain words: the flexhil version and
//! revision, the run's mode (`hil` or `offline`), the domain, the machine, the real-time
//! settings each process asked for, the clocks; and the scenario as run.

use crate::recording::{Recording, RecordingError};
use flexhil_scenario::config::Scenario;
use serde::Serialize;

/// CLOCK_REALTIME − CLOCK_MONOTONIC, ns: added to a sample's monotonic stamp, the message's
/// log time on the wall clock (viewers show dates).
pub fn wall_clock_offset_ns() -> u64 {
    let wall = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0);
    wall.saturating_sub(flexhil_rt::now_ns())
}

/// A value as the scenario file spells it (`rnn`, `rigid`, `zero-torque`).
fn spelled<T: Serialize + std::fmt::Debug>(v: &T) -> String {
    match serde_json::to_value(v) {
        Ok(serde_json::Value::String(s)) => s,
        _ => format!("{v:?}"),
    }
}

/// The repository's short revision (`unknown` outside a git checkout).
fn git_revision() -> String {
    std::process::Command::new("git")
        .args(["rev-parse", "--short", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "unknown".into())
}

/// How the recording was made: the `flexhil` metadata (`describe`'s first record).
fn run_pairs(
    scenario: &Scenario,
    domain: &str,
    mode: &str,
    wall_offset: u64,
    no_rt: bool,
) -> Vec<(&'static str, String)> {
    // what each process asked for (`no_rt`: none); what was granted is realtime.json
    let asked = |o: &flexhil_rt::RtOptions| {
        if no_rt {
            "none (started with --no-rt)".to_string()
        } else {
            format!("{o} (asked for; what was granted: realtime.json in the run folder)")
        }
    };
    let mut pairs = vec![
        ("version", env!("CARGO_PKG_VERSION").to_string()),
        ("git_revision", git_revision()),
        ("mode", mode.to_string()),
        ("domain", domain.to_string()),
    ];
    pairs.extend(flexhil_rt::machine());
    if mode == "hil" {
        pairs.push(("driver_rt", asked(&scenario.hil.plant_rt)));
        pairs.push(("controller_rt", asked(&scenario.hil.controller_rt)));
    }
    pairs.extend([
        (
            "clocks",
            "log_time and publish_time: the message's own stamp (t_mono_ns, a command's t_send_ns) on CLOCK_REALTIME, ns (PlotJuggler reads publish_time, Foxglove log_time); inside every message its stamps on CLOCK_MONOTONIC, ns"
                .to_string(),
        ),
        ("realtime_minus_monotonic_ns", wall_offset.to_string()),
    ]);
    pairs
}

/// The scenario's main choices at a glance (the `scenario` metadata; the whole file is the
/// `config.toml` attachment).
fn scenario_pairs(s: &Scenario) -> Vec<(&'static str, String)> {
    let h = &s.hil;
    let d = &h.deadline;
    vec![
        ("control_period_s", s.timing.control_period_s.to_string()),
        ("controller", spelled(&s.controller.kind)),
        ("contact", spelled(&s.contact.model)),
        ("force_model", spelled(&s.contact.force_model)),
        ("modes", s.plant.modes.to_string()),
        ("activation_ticks", h.activation_ticks.to_string()),
        (
            "deadline",
            format!(
                "a late command: the last good one held {} ticks, then {}",
                d.hold_ticks,
                spelled(&d.safe_action)
            ),
        ),
    ]
}

/// The machine's limit the run is read against: the latest `flexhil bench jitter` receipt
/// (`flexhil_rt::receipt`), or that there is none or it was taken on another kernel.
fn limit_pairs() -> Vec<(&'static str, String)> {
    let mut pairs = vec![("summary", flexhil_rt::receipt::summary_line())];
    if let Some(r) = flexhil_rt::receipt::Receipt::latest() {
        pairs.push(("taken", flexhil_rt::receipt::utc(r.taken_unix_s)));
        pairs.push(("receipt", serde_json::to_string(&r).unwrap_or_default()));
    }
    pairs
}

/// The recording says what it is, in plain words: the flexhil version and revision, the run's
/// mode (`hil` or `offline`), the domain, the machine, the real-time settings each process
/// asked for (`no_rt`: none; what was granted is the run folder's `realtime.json`), the
/// clocks; and it carries the scenario as run.
pub fn describe(
    rec: &mut Recording,
    scenario: &Scenario,
    domain: &str,
    mode: &str,
    wall_offset: u64,
    no_rt: bool,
) -> Result<(), RecordingError> {
    rec.metadata(
        "flexhil",
        &run_pairs(scenario, domain, mode, wall_offset, no_rt),
    )?;
    rec.metadata("scenario", &scenario_pairs(scenario))?;
    rec.metadata("machine_limit", &limit_pairs())?;
    rec.attach(
        flexhil_rt::run_files::CONFIG,
        "application/toml",
        flexhil_rt::now_ns().saturating_add(wall_offset),
        scenario.to_toml().as_bytes(),
    )
}
