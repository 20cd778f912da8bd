//! Every miss of a recorded rig run explained (`flexhil_runfolder::attribution`), with the sentinels
//! that watched the machine beside it, and the benchmark's table of the causes.

use crate::jitter::{probe, RateResult};
use flexhil_runfolder::attribution::{Cause, Kind};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::Path;

/// The sentinels' period, ns: short enough to see a stall of a few hundred µs, long enough
/// to cost little (a wake per CPU every 200 µs, at the lowest real-time priority).
pub const SENTINEL_PERIOD_NS: u64 = 200_000;

/// A gap the sentinels report: all of them this late at once, ns (the rig's own threads,
/// above them, can hold one CPU for a spin window, never both for this long).
pub fn sentinel_min_ns(period_ns: u64) -> u64 {
    (period_ns / 4).max(100_000)
}

/// Whether the kernel offers a probe that would split a stall further (tracefs's `timerlat`
/// and `osnoise` tracers), in words for the settings table: the sentinels stand in for it.
pub fn kernel_probe() -> String {
    let tracers = ["/sys/kernel/tracing", "/sys/kernel/debug/tracing"]
        .iter()
        .find_map(|d| std::fs::read_to_string(format!("{d}/available_tracers")).ok());
    match tracers {
        None => "tracefs not mounted or not readable: no timerlat/osnoise probe; the sentinels stand in".into(),
        Some(t) if t.split_whitespace().any(|x| x == "timerlat" || x == "osnoise") => format!(
            "tracefs offers {}: not read by this benchmark (`rtla timerlat` splits a stall into IRQ and thread latency); the sentinels stand in",
            t.split_whitespace()
                .filter(|x| *x == "timerlat" || *x == "osnoise")
                .collect::<Vec<_>>()
                .join(" and ")
        ),
        Some(t) => format!(
            "this kernel has no timerlat or osnoise tracer (tracefs offers: {}): the sentinels stand in",
            t.trim()
        ),
    }
}

/// A rig run's misses and late wakes by the stage that used the budget.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Breakdown {
    /// Per cause (its words), the misses it explains.
    pub misses: Vec<(String, usize)>,
    /// Per cause, the wakes over a period late it explains.
    pub late_wakes: Vec<(String, usize)>,
    /// The intervals in which every sentinel was late at once.
    pub sentinel_gaps: usize,
}

/// Sentinels for a run of `seconds` (and its start and stop).
pub fn sentinels(period_ns: u64, seconds: f64) -> probe::Sentinels {
    probe::Sentinels::start(
        SENTINEL_PERIOD_NS,
        seconds + 30.0,
        sentinel_min_ns(period_ns),
    )
}

/// The breakdown of the run in `dir`, the sentinels' `gaps` stored beside it first (a run
/// whose recording cannot be read is a note).
pub fn of_run(
    dir: &Path,
    period_ns: u64,
    gaps: &[flexhil_runfolder::attribution::Gap],
    notes: &mut Vec<String>,
) -> Option<Breakdown> {
    let path = dir.join(flexhil_runfolder::attribution::recorded::SENTINEL);
    if let Ok(text) = serde_json::to_string(gaps) {
        let _ = std::fs::write(&path, text);
    }
    match flexhil_runfolder::attribution::recorded::of_run(dir, period_ns) {
        Ok(a) => {
            let words = |k| {
                a.counts(k)
                    .iter()
                    .map(|(c, n)| (c.words().to_string(), *n))
                    .collect()
            };
            Some(Breakdown {
                misses: words(Kind::Miss),
                late_wakes: words(Kind::LateWake),
                sentinel_gaps: gaps.len(),
            })
        }
        Err(e) => {
            notes.push(format!("{}: misses not explained: {e}", dir.display()));
            None
        }
    }
}

impl Breakdown {
    fn count(list: &[(String, usize)], c: Cause) -> usize {
        list.iter()
            .find(|(w, _)| w == c.words())
            .map_or(0, |(_, n)| *n)
    }
}

impl RateResult {
    /// Per recorded rig run: its misses by stage, its late wakes and how many the machine
    /// explains, the sentinels' gaps.
    pub(crate) fn breakdown_table(&self, t: &mut String) {
        if !self.measurements.iter().any(|m| m.breakdown.is_some()) {
            return;
        }
        let _ = write!(t, "\nEvery miss of each recorded run by the stage that used the budget (`flexhil_runfolder::attribution`: from the processes' stamps; the machine when the other process's stamps or the sentinels — one SCHED_FIFO 1 thread per CPU every 200 µs — saw the same gap):\n\n| round | measured | misses explained / of the run |");
        for c in Cause::ALL {
            let _ = write!(t, " {} |", c.words());
        }
        let _ = writeln!(t, " late wakes | of them the machine | sentinel gaps |");
        let _ = writeln!(
            t,
            "|---|---|---|{}---|---|---|",
            "---|".repeat(Cause::ALL.len())
        );
        for m in &self.measurements {
            let Some(b) = &m.breakdown else { continue };
            let total: usize = b.misses.iter().map(|x| x.1).sum();
            // misses whose samples the recorder lost are in the run's count, not in its file
            let _ = write!(
                t,
                "| {} | {} | {total} / {} |",
                m.round,
                m.subject.name(),
                m.misses.unwrap_or(0)
            );
            for c in Cause::ALL {
                let _ = write!(t, " {} |", Breakdown::count(&b.misses, c));
            }
            let late: usize = b.late_wakes.iter().map(|x| x.1).sum();
            let _ = writeln!(
                t,
                " {late} | {} | {} |",
                Breakdown::count(&b.late_wakes, Cause::MachineStalled),
                b.sentinel_gaps
            );
        }
    }
}
