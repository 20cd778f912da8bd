//! cyclictest (rt-tests), the reference for what the machine's timer can do: run with the
//! rig's interval, priority and length, its histogram read back into the rig's series form.

use flexhil_rt::timing::{Series, SeriesSummary};
use std::path::{Path, PathBuf};
use std::process::Command;

/// Where cyclictest is, if installed.
pub fn find() -> Option<PathBuf> {
    std::env::var_os("PATH")?
        .to_str()?
        .split(':')
        .map(|d| Path::new(d).join("cyclictest"))
        .find(|p| p.is_file())
}

/// How to install it.
pub const INSTALL: &str = "cyclictest not found: install rt-tests (Debian/Ubuntu: `apt-get install rt-tests`) to compare the rig with the machine's timer; the bare loop and the rig are measured without it";

/// One cyclictest run: its wake-up latency, and the wake-ups later than one period.
#[derive(Debug, Clone)]
pub struct Measured {
    /// Wake-up latency (budget: the period).
    pub wake: SeriesSummary,
    /// The command line run.
    pub command: String,
}

/// A cyclictest histogram: `(µs, count)` per bucket, the overflows (latencies of `N` µs or
/// more for `-h N`), the largest latency in µs.
pub type Histogram = (Vec<(u64, u64)>, u64, u64);

/// The histogram of cyclictest's `-q -h N` output.
pub fn parse(text: &str) -> Option<Histogram> {
    let mut buckets = Vec::new();
    let (mut overflows, mut max_us) = (0, 0);
    for line in text.lines() {
        if let Some(rest) = line.strip_prefix("# Histogram Overflows:") {
            overflows = rest.split_whitespace().next()?.parse().ok()?;
        } else if let Some(rest) = line.strip_prefix("# Max Latencies:") {
            max_us = rest.split_whitespace().next()?.parse().ok()?;
        } else if !line.starts_with('#') {
            let mut f = line.split_whitespace();
            if let (Some(a), Some(b)) = (f.next(), f.next()) {
                if let (Ok(us), Ok(n)) = (a.parse::<u64>(), b.parse::<u64>()) {
                    buckets.push((us, n));
                }
            }
        }
    }
    (!buckets.is_empty()).then_some((buckets, overflows, max_us))
}

/// The series of a parsed histogram, each bucket's value its µs, overflows at the maximum.
pub fn series(
    buckets: &[(u64, u64)],
    overflows: u64,
    max_us: u64,
    period_ns: u64,
) -> SeriesSummary {
    let mut s = Series::with_budget("wake_latency_ns", period_ns);
    for &(us, n) in buckets {
        for _ in 0..n {
            s.record(us * 1000);
        }
    }
    for _ in 0..overflows {
        s.record(max_us * 1000);
    }
    s.summary()
}

/// cyclictest for `seconds` at `period_ns` (`priority`: SCHED_FIFO, `None`: the default
/// scheduler; `cpu`: pinned there), one thread.
fn command(
    exe: &Path,
    period_ns: u64,
    seconds: f64,
    priority: Option<i32>,
    cpu: Option<usize>,
) -> Command {
    let interval_us = (period_ns / 1000).max(1);
    let loops = ((seconds * 1e9) / period_ns as f64).round().max(1.0) as u64;
    // buckets up to two periods: every wake-up later than one period is counted exactly
    let hist_us = (2 * interval_us).max(100);
    let mut cmd = Command::new(exe);
    cmd.args(["-m", "-q"]);
    cmd.arg(format!("-i{interval_us}"))
        .arg(format!("-l{loops}"))
        .arg(format!("-h{hist_us}"));
    if let Some(p) = priority {
        cmd.arg(format!("-p{p}"));
    }
    if let Some(c) = cpu {
        cmd.arg(format!("-a{c}"));
    }
    cmd
}

/// A finished cyclictest's output read: its log written, its histogram parsed.
fn measured(
    command: String,
    out: std::process::Output,
    period_ns: u64,
    log: &Path,
) -> Result<Measured, String> {
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    let _ = std::fs::write(
        log,
        format!("{command}\n{text}{}", String::from_utf8_lossy(&out.stderr)),
    );
    if !out.status.success() {
        return Err(format!(
            "{command}: {} ({})",
            out.status,
            String::from_utf8_lossy(&out.stderr).trim()
        ));
    }
    let (b, o, m) = parse(&text).ok_or_else(|| {
        format!(
            "{command}: no histogram in its output (see {})",
            log.display()
        )
    })?;
    Ok(Measured {
        wake: series(&b, o, m, period_ns),
        command,
    })
}

/// Run cyclictest for `seconds` at `period_ns` (`priority`: SCHED_FIFO, `None`: the default
/// scheduler); its output goes to `log`.
pub fn run(
    exe: &Path,
    period_ns: u64,
    seconds: f64,
    priority: Option<i32>,
    log: &Path,
) -> Result<Measured, String> {
    let mut cmd = command(exe, period_ns, seconds, priority, None);
    let line = format!("{cmd:?}").replace('"', "");
    let out = cmd
        .output()
        .map_err(|e| format!("{}: {e}", exe.display()))?;
    measured(line, out, period_ns, log)
}

/// One cyclictest per thread of `threads` (priority, CPU) at the same interval, all at
/// once: the machine measured as the loop's processes use it, each at its own priority
/// (one cyclictest with `-t2` runs every thread at one priority when it keeps histograms).
/// Logs go to `log_stem-<n>.log`.
pub fn run_threads(
    exe: &Path,
    period_ns: u64,
    seconds: f64,
    threads: &[(Option<i32>, Option<usize>)],
    log_stem: &Path,
) -> Result<Vec<Measured>, String> {
    let mut running = Vec::new();
    for &(p, c) in threads {
        let mut cmd = command(exe, period_ns, seconds, p, c);
        let line = format!("{cmd:?}").replace('"', "");
        cmd.stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped());
        match cmd.spawn() {
            Ok(child) => running.push((line, child)),
            Err(e) => {
                // reap what was started before saying why
                for (_, mut c) in running {
                    let _ = c.kill();
                    let _ = c.wait();
                }
                return Err(format!("{}: {e}", exe.display()));
            }
        }
    }
    let mut out = Vec::new();
    for (n, (line, child)) in running.into_iter().enumerate() {
        let o = child
            .wait_with_output()
            .map_err(|e| format!("{line}: {e}"))?;
        let log = log_stem.with_file_name(format!(
            "{}-{n}.log",
            log_stem.file_name().unwrap_or_default().to_string_lossy()
        ));
        out.push(measured(line, o, period_ns, &log));
    }
    out.into_iter().collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_histogram_is_read_with_its_overflows() {
        let text = "# /dev/cpu_dma_latency set to 0us\n000000 000000\n000001 000010\n000002 000080\n000003 000009\n# Total: 000000100\n# Min Latencies: 00001\n# Avg Latencies: 00002\n# Max Latencies: 00042\n# Histogram Overflows: 00001\n# Histogram Overflow at cycle number:\n# Thread 0: 00057\n";
        let (b, o, m) = parse(text).unwrap();
        assert_eq!((b.len(), o, m), (4, 1, 42));
        let s = series(&b, o, m, 3000);
        assert_eq!(s.count, 100);
        assert_eq!(
            s.over_budget, 1,
            "the 42 µs overflow is later than a 3 µs period"
        );
        assert!((1990..=2010).contains(&s.p50_ns), "{s:?}");
        assert!((41_000..=42_100).contains(&s.max_ns), "{s:?}");
    }
}
