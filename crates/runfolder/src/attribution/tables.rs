//! The attribution in words: the run summary's short breakdown, and the report's and the
//! benchmark's tables.

use crate::attribution::{Attribution, Cause, Explained, Kind, Witness};
use std::fmt::Write as _;

fn us(ns: u64) -> String {
    format!("{:.1}", ns as f64 * 1e-3)
}

fn opt_us(ns: Option<u64>) -> String {
    ns.map(us).unwrap_or_else(|| "–".into())
}

/// `12 the machine stalled, 3 controller compute` (the causes that explain any).
fn by_cause(counts: &[(Cause, usize)]) -> String {
    let parts: Vec<String> = counts
        .iter()
        .filter(|(_, n)| *n > 0)
        .map(|(c, n)| format!("{n} {}", c.words()))
        .collect();
    parts.join(", ")
}

impl Explained {
    /// Who saw it, in words (`–` unless the machine stalled).
    pub fn witness_words(&self) -> &'static str {
        match self.witness {
            Some(Witness::Sentinel) => "the sentinel",
            Some(Witness::DriverStamps) => "the driver's stamps",
            Some(Witness::ControllerStamps) => "the controller's stamps",
            None => "–",
        }
    }
}

impl Attribution {
    /// The run summary's breakdown: one line for the misses, one for the late wakes (none
    /// when there were neither).
    pub fn summary_lines(&self) -> Vec<String> {
        let mut lines = Vec::new();
        let sentinel = if self.sentinel {
            ""
        } else {
            " (no sentinel ran: a stall is seen only where both processes' stamps show it)"
        };
        if !self.misses.is_empty() {
            lines.push(format!(
                "misses by stage: {}{sentinel}",
                by_cause(&self.counts(Kind::Miss))
            ));
        }
        if !self.late_wakes.is_empty() {
            lines.push(format!(
                "wakes over a period late, by stage: {}",
                by_cause(&self.counts(Kind::LateWake))
            ));
        }
        lines
    }

    /// A Markdown table: per cause, how many misses and late wakes it explains.
    pub fn counts_markdown(&self) -> String {
        let mut t = String::from("| stage that used the budget | deadline misses | wakes over a period late |\n|---|---|---|\n");
        let (m, w) = (self.counts(Kind::Miss), self.counts(Kind::LateWake));
        for ((c, a), (_, b)) in m.iter().zip(w.iter()) {
            if a + b > 0 {
                let _ = writeln!(t, "| {} | {a} | {b} |", c.words());
            }
        }
        let _ = writeln!(
            t,
            "| all | {} | {} |",
            self.misses.len(),
            self.late_wakes.len()
        );
        t
    }

    /// A Markdown table of the `n` worst misses and late wakes, their stages in µs.
    pub fn worst_markdown(&self, n: usize, t0_ns: u64) -> String {
        let mut t = String::from("| t (s) | seq | what | driver wake | sample to controller | compute | slack | budget | stage | seen by |\n|---|---|---|---|---|---|---|---|---|---|\n");
        for e in self.worst(n) {
            let _ = writeln!(
                t,
                "| {:.4} | {} | {} | {} | {}{} | {} | {} | {} | {} | {} |",
                (e.t_mono_ns as i128 - t0_ns as i128) as f64 * 1e-9,
                e.seq,
                match e.kind {
                    Kind::Miss => "miss",
                    Kind::LateWake => "late wake",
                },
                us(e.wake_ns),
                opt_us(e.to_controller_ns),
                if e.superseded { " (superseded)" } else { "" },
                opt_us(e.compute_ns),
                e.slack_ns
                    .map(|s| format!("{:.1}", s as f64 * 1e-3))
                    .unwrap_or_else(|| "–".into()),
                us(e.budget_ns),
                e.cause.words(),
                e.witness_words()
            );
        }
        t
    }

    /// The medians the stages are judged against, in words.
    pub fn medians_line(&self) -> String {
        format!(
            "Each is put on the stage furthest over its median (on-time cycles: driver wake {} µs, sample to controller {} µs, compute {} µs), or on the machine when another witness saw a gap of at least a quarter period over the same interval{}.",
            us(self.median_ns[0]),
            us(self.median_ns[1]),
            us(self.median_ns[2]),
            if self.sentinel {
                " (the other process's stamps, or the sentinel thread)"
            } else {
                " (the other process's stamps; no sentinel ran)"
            }
        )
    }
}
