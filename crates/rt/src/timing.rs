//! Per-tick timing of one process, in nanoseconds, into preallocated histograms
//! (`hdrhistogram`, 1 ns to 10 s, 3 significant digits): recording never allocates.
#![deny(missing_docs)]

use hdrhistogram::Histogram;
use serde::{Deserialize, Serialize};

/// One named histogram.
pub struct Series {
    name: &'static str,
    h: Histogram<u64>,
    budget_ns: Option<u64>,
    over: u64,
    n: u64,
    worst_ns: u64,
    worst_index: u64,
}

impl Series {
    /// A histogram of values from 1 ns to 10 s.
    pub fn new(name: &'static str) -> Self {
        Series {
            name,
            h: Histogram::new_with_bounds(1, 10_000_000_000, 3).expect("valid bounds"),
            budget_ns: None,
            over: 0,
            n: 0,
            worst_ns: 0,
            worst_index: 0,
        }
    }

    /// A histogram that also counts the values over `budget_ns` (e.g. the period).
    pub fn with_budget(name: &'static str, budget_ns: u64) -> Self {
        Series {
            budget_ns: Some(budget_ns),
            ..Series::new(name)
        }
    }

    /// Record one value, ns (clamped into the range; never allocates).
    #[inline]
    pub fn record(&mut self, ns: u64) {
        let _ = self.h.record(ns.clamp(1, 10_000_000_000));
        if self.budget_ns.is_some_and(|b| ns > b) {
            self.over += 1;
        }
        if ns > self.worst_ns || self.n == 0 {
            self.worst_ns = ns;
            self.worst_index = self.n;
        }
        self.n += 1;
    }

    /// Percentile summary.
    pub fn summary(&self) -> SeriesSummary {
        let q = |p: f64| self.h.value_at_quantile(p);
        SeriesSummary {
            name: self.name.to_string(),
            count: self.h.len(),
            p50_ns: q(0.5),
            p99_ns: q(0.99),
            p999_ns: q(0.999),
            max_ns: self.h.max(),
            mean_ns: self.h.mean(),
            min_ns: self.h.min(),
            stddev_ns: self.h.stdev(),
            budget_ns: self.budget_ns,
            over_budget: self.over,
            worst_index: self.worst_index,
            histogram: self
                .h
                .iter_recorded()
                .map(|v| {
                    (
                        self.h.highest_equivalent(v.value_iterated_to()),
                        v.count_at_value(),
                    )
                })
                .collect(),
        }
    }
}

/// Percentiles of one series.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SeriesSummary {
    /// What was measured, e.g. `wake_lateness_ns`.
    pub name: String,
    /// Values recorded.
    pub count: u64,
    /// Median, ns.
    pub p50_ns: u64,
    /// 99th percentile, ns.
    pub p99_ns: u64,
    /// 99.9th percentile, ns.
    pub p999_ns: u64,
    /// Largest, ns.
    pub max_ns: u64,
    /// Mean, ns.
    pub mean_ns: f64,
    /// Smallest, ns.
    #[serde(default)]
    pub min_ns: u64,
    /// Standard deviation, ns.
    #[serde(default)]
    pub stddev_ns: f64,
    /// The budget values are counted against (the period, for lateness and latency), ns.
    #[serde(default)]
    pub budget_ns: Option<u64>,
    /// Values over the budget.
    #[serde(default)]
    pub over_budget: u64,
    /// Which value (0-based, in recording order: the tick for a once-per-tick series) was the
    /// largest.
    #[serde(default)]
    pub worst_index: u64,
    /// The histogram: `(upper bound of the bucket, ns; count)` for every non-empty bucket.
    pub histogram: Vec<(u64, u64)>,
}

impl SeriesSummary {
    /// `[min, mean, sd, p50, p99, p99.9, max]` in µs: the columns of every timing table
    /// (`flexhil run`'s summary, `flexhil report`).
    pub fn row_us(&self) -> [f64; 7] {
        [
            self.min_ns as f64,
            self.mean_ns,
            self.stddev_ns,
            self.p50_ns as f64,
            self.p99_ns as f64,
            self.p999_ns as f64,
            self.max_ns as f64,
        ]
        .map(|ns| ns * 1e-3)
    }
}

/// The timing report of one process, written to `<run>/timing-driver.json` or `timing-controller.json` at exit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct TimingReport {
    /// `plant-emulator`, `controller` or `recorder`.
    pub process: String,
    /// Ticks handled.
    pub ticks: u64,
    /// Deadline misses (see the process's docs for what counts).
    pub deadline_misses: u64,
    /// Ticks skipped because the process woke more than a period late.
    pub skipped_ticks: u64,
    /// Other counters by name.
    pub counters: Vec<(String, u64)>,
    /// The histograms.
    pub series: Vec<SeriesSummary>,
}

impl TimingReport {
    /// A report from series and counters.
    pub fn new(process: &str, series: &[&Series]) -> Self {
        TimingReport {
            process: process.to_string(),
            series: series.iter().map(|s| s.summary()).collect(),
            ..TimingReport::default()
        }
    }

    /// The series of that name.
    pub fn series(&self, name: &str) -> Option<&SeriesSummary> {
        self.series.iter().find(|s| s.name == name)
    }

    /// A named counter (0 if absent).
    pub fn counter(&self, name: &str) -> u64 {
        self.counters
            .iter()
            .find(|c| c.0 == name)
            .map(|c| c.1)
            .unwrap_or(0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_of_known_values() {
        let mut s = Series::new("x");
        for v in 1..=1000u64 {
            s.record(v * 1000);
        }
        let m = s.summary();
        assert_eq!(m.count, 1000);
        assert!((m.p50_ns as f64 - 500_000.0).abs() < 1000.0, "{m:?}");
        assert!((m.p99_ns as f64 - 990_000.0).abs() < 2000.0, "{m:?}");
        assert!((m.max_ns as f64 - 1_000_000.0).abs() < 1000.0, "{m:?}");
        assert!((m.min_ns as f64 - 1000.0).abs() < 2.0, "{m:?}");
        // uniform on 1..1000 µs: sd = 1000/√12 µs
        assert!((m.stddev_ns / 288_675.0 - 1.0).abs() < 0.01, "{m:?}");
        assert_eq!(m.worst_index, 999);
    }

    #[test]
    fn values_over_the_budget_are_counted_and_the_worst_is_located() {
        let mut s = Series::with_budget("lateness_ns", 1_000_000);
        for (i, v) in [10, 2_000_000, 500, 5_000_000, 999_999, 1_000_001]
            .iter()
            .enumerate()
        {
            s.record(*v);
            assert_eq!(s.summary().count, i as u64 + 1);
        }
        let m = s.summary();
        assert_eq!(
            (m.over_budget, m.worst_index, m.budget_ns),
            (3, 3, Some(1_000_000))
        );
    }
}

/// The counters of a driver's report (`timing-driver.json`) that feed the run's verdict, as
/// one typed record: the launcher reads them by this record, never by a name that may be
/// misspelt. A report that lacks one of them, or carries a name no driver writes, is an
/// error the run's summary shows: its verdict cannot rest on it.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct DriverCounters {
    /// Sensor samples published.
    pub samples_published: u64,
    /// Safe-action engagements.
    pub safe_action_engagements: u64,
    /// Commands refused (NaN, ±∞).
    pub commands_refused: u64,
    /// Commands of a second controller of the run, ignored.
    pub commands_foreign: u64,
    /// Commands of processes the run did not start, ignored.
    pub commands_outside_run: u64,
    /// Samples of another wire version, dropped.
    pub version_mismatches: u64,
    /// iceoryx2 sends that failed.
    pub send_failures: u64,
    /// iceoryx2 receives that failed.
    pub receive_failures: u64,
}

impl DriverCounters {
    /// The names of the verdict's counters, in the record's order (the contract's schema).
    pub const VERDICT: [&'static str; 8] = [
        "samples_published",
        "safe_action_engagements",
        "commands_refused",
        "commands_foreign",
        "commands_outside_run",
        "version_mismatches",
        "send_failures",
        "receive_failures",
    ];

    /// The other names a driver may write (informational: not read by the verdict).
    pub const OTHERS: [&'static str; 10] = [
        "safe_action_cycles",
        "last_tick",
        "commands_ignored",
        "outside_publisher_pid",
        "controller_takeovers",
        "activations",
        "drive_faults",
        "fault_resets",
        "last_fault_code",
        "activated_at_seq",
    ];

    /// The record from a report's counters: every verdict counter present, every name known.
    pub fn from_report(r: &TimingReport) -> Result<DriverCounters, CounterError> {
        let unknown: Vec<String> = r
            .counters
            .iter()
            .map(|c| c.0.clone())
            .filter(|n| !Self::VERDICT.contains(&n.as_str()) && !Self::OTHERS.contains(&n.as_str()))
            .collect();
        let missing: Vec<&'static str> = Self::VERDICT
            .iter()
            .copied()
            .filter(|n| !r.counters.iter().any(|c| c.0 == *n))
            .collect();
        if !unknown.is_empty() || !missing.is_empty() {
            return Err(CounterError { unknown, missing });
        }
        let c = |n: &str| r.counter(n);
        Ok(DriverCounters {
            samples_published: c("samples_published"),
            safe_action_engagements: c("safe_action_engagements"),
            commands_refused: c("commands_refused"),
            commands_foreign: c("commands_foreign"),
            commands_outside_run: c("commands_outside_run"),
            version_mismatches: c("version_mismatches"),
            send_failures: c("send_failures"),
            receive_failures: c("receive_failures"),
        })
    }
}

/// A driver's counters that do not read as [`DriverCounters`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "the driver's report (timing-driver.json) cannot be trusted for the verdict:{}{} (its counters, docs/driver-contract.md: {})",
    if unknown.is_empty() { String::new() } else { format!(" unknown counters {}", unknown.join(", ")) },
    if missing.is_empty() { String::new() } else { format!(" missing counters {}", missing.join(", ")) },
    DriverCounters::VERDICT.join(", ")
)]
pub struct CounterError {
    /// Names no driver writes (a misspelt or renamed counter).
    pub unknown: Vec<String>,
    /// Verdict counters absent.
    pub missing: Vec<&'static str>,
}

#[cfg(test)]
mod counter_tests {
    use super::*;

    fn report(names: &[&str]) -> TimingReport {
        TimingReport {
            counters: names.iter().map(|n| (n.to_string(), 1)).collect(),
            ..TimingReport::default()
        }
    }

    #[test]
    fn a_renamed_or_missing_counter_is_an_error_never_a_zero() {
        let all = report(&DriverCounters::VERDICT);
        assert_eq!(
            DriverCounters::from_report(&all)
                .unwrap()
                .safe_action_engagements,
            1
        );
        let mut names = DriverCounters::VERDICT.to_vec();
        names[1] = "safe_actions_engaged";
        let e = DriverCounters::from_report(&report(&names)).unwrap_err();
        assert_eq!(e.unknown, vec!["safe_actions_engaged".to_string()]);
        assert_eq!(e.missing, vec!["safe_action_engagements"]);
        assert!(
            e.to_string()
                .contains("unknown counters safe_actions_engaged"),
            "{e}"
        );
    }
}
