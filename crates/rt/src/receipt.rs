//! The machine's limit as `flexhil bench jitter` last measured it: a receipt every HIL run is
//! read against. The benchmark stores it at [`path`] (one file per user and machine: the
//! latest measurement replaces the one before); each run's recording carries it in its
//! metadata and `flexhil run`'s summary says it in one line, or that none exists, or that it
//! was taken on another kernel.

use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// The receipt's file name inside [`dir`].
pub const FILE: &str = "machine-limit.json";

/// The limit at one rate: medians over the benchmark's rounds of the wake-ups later than a
/// period, each count per the ticks measured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RateLimit {
    /// Hz.
    pub rate_hz: f64,
    /// Ticks per measurement.
    pub ticks: u64,
    /// The two-thread probe: ticks on which either thread woke a period late (the union: the
    /// limit of a two-process loop).
    pub union_late: Option<f64>,
    /// cyclictest, one thread per real-time process at the same interval (`-t2 -d0`): their
    /// late wake-ups summed (an upper bound of the union).
    pub per_thread_sum_late: Option<f64>,
    /// cyclictest, one thread.
    pub one_thread_late: Option<f64>,
    /// The rig's deadline misses.
    pub rig_misses: Option<f64>,
}

/// One benchmark's receipt.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Receipt {
    /// When it was taken, s since the Unix epoch.
    pub taken_unix_s: u64,
    /// The machine: host, kernel, cpu, cpus ([`crate::machine`]).
    pub machine: Vec<(String, String)>,
    /// How it was measured (priorities, CPUs, wait mode, lengths).
    pub settings: Vec<(String, String)>,
    /// Per rate.
    pub rates: Vec<RateLimit>,
}

/// Where receipts are kept: `$FLEXHIL_STATE_DIR`, else `$XDG_STATE_HOME/flexhil`, else
/// `~/.local/state/flexhil`.
pub fn dir() -> PathBuf {
    let env = |k: &str| {
        std::env::var_os(k)
            .filter(|v| !v.is_empty())
            .map(PathBuf::from)
    };
    env("FLEXHIL_STATE_DIR")
        .or_else(|| env("XDG_STATE_HOME").map(|d| d.join("flexhil")))
        .or_else(|| env("HOME").map(|h| h.join(".local/state/flexhil")))
        .unwrap_or_else(|| PathBuf::from(".flexhil-state"))
}

/// The receipt's file.
pub fn path() -> PathBuf {
    dir().join(FILE)
}

impl Receipt {
    /// The machine's value of `key` (`kernel`, `cpus`, …).
    pub fn machine_value(&self, key: &str) -> Option<&str> {
        self.machine
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }

    /// Store it at [`path`] (its folder made), replacing the one before.
    pub fn save(&self) -> std::io::Result<PathBuf> {
        let p = path();
        if let Some(d) = p.parent() {
            std::fs::create_dir_all(d)?;
        }
        let text = serde_json::to_string_pretty(self).map_err(std::io::Error::other)?;
        crate::write_atomic(&p, text.as_bytes())?;
        Ok(p)
    }

    /// The latest receipt, if one was stored and reads.
    pub fn latest() -> Option<Receipt> {
        serde_json::from_str(&std::fs::read_to_string(path()).ok()?).ok()
    }

    /// Its figures in one phrase: per rate the union, the per-thread sum and one thread.
    pub fn figures(&self) -> String {
        let n = |x: Option<f64>, ticks: u64| {
            x.map(|v| format!("{:.0}", v * 100_000.0 / ticks.max(1) as f64))
                .unwrap_or_else(|| "–".into())
        };
        self.rates
            .iter()
            .map(|r| {
                format!(
                    "at {} Hz {} late wakes per 100 000 ticks for two threads (cyclictest's two summed {}, one thread {})",
                    r.rate_hz,
                    n(r.union_late, r.ticks),
                    n(r.per_thread_sum_late, r.ticks),
                    n(r.one_thread_late, r.ticks)
                )
            })
            .collect::<Vec<_>>()
            .join("; ")
    }
}

/// `2026-12-25 03:10 UTC` of a Unix time.
pub fn utc(unix_s: u64) -> String {
    let (y, m, d) = civil_date(unix_s.div_euclid(86_400) as i64);
    let secs = unix_s % 86_400;
    format!(
        "{y:04}-{m:02}-{d:02} {:02}:{:02} UTC",
        secs / 3600,
        (secs % 3600) / 60
    )
}

/// The civil date (year, month 1–12, day 1–31) of a day counted from 1970-01-01 (Howard
/// Hinnant's algorithm): the one conversion every UTC label of the rig uses.
pub fn civil_date(days: i64) -> (i64, i64, i64) {
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    (yoe + era * 400 + i64::from(m <= 2), m, d)
}

/// The run summary's line on `latest` read against this machine's `kernel`.
pub fn line_for(latest: Option<&Receipt>, kernel: &str) -> String {
    match latest {
        None => format!(
            "machine limit: none measured here: `flexhil bench jitter` measures it and keeps its receipt in {}",
            path().display()
        ),
        Some(r) if r.machine_value("kernel") != Some(kernel) => format!(
            "machine limit: the latest receipt ({}) was taken on kernel {}, this run on {kernel}: measure again with `flexhil bench jitter`",
            utc(r.taken_unix_s),
            r.machine_value("kernel").unwrap_or("unknown"),
        ),
        Some(r) => format!(
            "machine limit (`flexhil bench jitter`, {}, kernel {kernel}): {}",
            utc(r.taken_unix_s),
            r.figures()
        ),
    }
}

/// The run summary's line on the latest receipt, read against this machine.
pub fn summary_line() -> String {
    let kernel = crate::machine()[1].1.clone();
    line_for(Receipt::latest().as_ref(), &kernel)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn receipt(kernel: &str) -> Receipt {
        Receipt {
            taken_unix_s: 1_798_167_000,
            machine: vec![
                ("kernel".into(), kernel.into()),
                ("cpus".into(), "2".into()),
            ],
            settings: vec![],
            rates: vec![RateLimit {
                rate_hz: 10_000.0,
                ticks: 200_000,
                union_late: Some(300.0),
                per_thread_sum_late: Some(400.0),
                one_thread_late: Some(100.0),
                rig_misses: Some(500.0),
            }],
        }
    }

    #[test]
    fn the_line_says_none_another_kernel_or_the_figures_per_100k_ticks() {
        assert!(line_for(None, "7.3").contains("none measured here"));
        let other = line_for(Some(&receipt("6.1")), "7.3");
        assert!(other.contains("kernel 6.1, this run on 7.3"), "{other}");
        let same = line_for(Some(&receipt("7.3")), "7.3");
        assert!(
            same.contains("at 10000 Hz 150 late wakes per 100 000 ticks for two threads (cyclictest's two summed 200, one thread 50)"),
            "{same}"
        );
    }

    #[test]
    fn utc_dates_are_civil() {
        assert_eq!(utc(0), "1970-01-01 00:00 UTC");
        assert_eq!(utc(951_782_400), "2000-02-29 00:00 UTC");
        assert_eq!(
            utc(1_798_167_059),
            utc(1_798_167_000),
            "minutes, not seconds"
        );
    }
}
