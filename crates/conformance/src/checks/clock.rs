//! Time against the machine's clock: the period's mean by the drive's own stamps and by the
//! samples' arrival on the checker's CLOCK_MONOTONIC (a drive whose clock runs slow stamps
//! a true-looking period that the arrivals betray), and the publish latency (arrival − the
//! wake stamp), which the controller's answer must fit beside in one period.

use super::{line, pct, verdict};
use crate::{Check, CheckOptions, Trace, Verdict};

/// How far the period's mean may be from the scenario's: a fraction.
pub const MEAN_TOLERANCE: f64 = 0.005;

/// The publish latency's median bound, in periods: the controller computes and answers in
/// the rest of the period, so a drive that publishes this late as a rule leaves it too
/// little (half a period late fails).
pub const LATENCY_P50_PERIODS: f64 = 0.25;

/// The publish latency's p99 bound, in periods: a sample this late leaves the controller's
/// answer no time to arrive before the next wake. Over it fails when the checker ran at
/// real-time priority (else the checker's own late wake-ups may be the tail: inconclusive).
pub const LATENCY_P99_PERIODS: f64 = 0.9;

/// Fewer samples than this say nothing of a mean.
const MIN_SAMPLES: usize = 200;

/// The clock's rows: the two means and the latency.
pub(crate) fn rows(o: &CheckOptions, t: &Trace) -> Vec<Check> {
    let period_ns = o.settings.timing.control_period_s * 1e9;
    let ticks: Vec<u64> = t.s.iter().map(|x| x.tick).collect();
    let stamps: Vec<u64> = t.s.iter().map(|x| x.t_mono_ns).collect();
    vec![
        mean_row(
            "period mean (the drive's stamps)",
            &ticks,
            &stamps,
            period_ns,
        ),
        mean_row(
            "period mean (arrivals, the checker's clock)",
            &ticks,
            &t.recv_ns,
            period_ns,
        ),
        latency_row(t, period_ns),
    ]
}

/// The mean time per tick of `times` (ns) against `ticks`: the drift of the median offset
/// `time − tick·T` from the first quarter of the samples to the last, over the ticks between
/// them. The medians make it blind to the stalls of a shared machine, not to a clock's rate.
pub(crate) fn mean_period_ns(ticks: &[u64], times: &[u64], period_ns: f64) -> Option<f64> {
    let n = ticks.len().min(times.len());
    if n < MIN_SAMPLES {
        return None;
    }
    let q = n / 4;
    let t0 = times[0] as f64;
    let k0 = ticks[0] as f64;
    let off = |r: std::ops::Range<usize>| {
        let mut o: Vec<f64> = r
            .clone()
            .map(|i| (times[i] as f64 - t0) - (ticks[i] as f64 - k0) * period_ns)
            .collect();
        let mut k: Vec<f64> = r.map(|i| ticks[i] as f64 - k0).collect();
        (pct(&mut o, 0.5), pct(&mut k, 0.5))
    };
    let (o1, k1) = off(0..q);
    let (o2, k2) = off(n - q..n);
    (k2 > k1).then(|| period_ns + (o2 - o1) / (k2 - k1))
}

fn mean_row(name: &'static str, ticks: &[u64], times: &[u64], period_ns: f64) -> Check {
    let expected = format!(
        "{:.4} ms ± {:.1} %",
        period_ns * 1e-6,
        MEAN_TOLERANCE * 100.0
    );
    let Some(mean) = mean_period_ns(ticks, times, period_ns) else {
        return line(
            name,
            Verdict::Inconclusive,
            format!("too few samples (fewer than {MIN_SAMPLES})"),
            &expected,
        );
    };
    let off = mean / period_ns - 1.0;
    line(
        name,
        verdict(off.abs() <= MEAN_TOLERANCE),
        format!("{:.4} ms ({:+.2} %)", mean * 1e-6, off * 100.0),
        &expected,
    )
}

/// The publish latency: each sample's arrival at the checker minus its wake stamp.
fn latency_row(t: &Trace, period_ns: f64) -> Check {
    let mut lat: Vec<f64> =
        t.s.iter()
            .zip(&t.recv_ns)
            .map(|(x, r)| *r as f64 - x.t_mono_ns as f64)
            .collect();
    let bound = LATENCY_P99_PERIODS * period_ns;
    let bound50 = LATENCY_P50_PERIODS * period_ns;
    let expected = format!(
        "p50 ≤ {:.0} µs, p99 ≤ {:.0} µs ({LATENCY_P50_PERIODS}, {LATENCY_P99_PERIODS} of the \
         period), never before the stamp",
        bound50 * 1e-3,
        bound * 1e-3
    );
    if lat.len() < MIN_SAMPLES {
        let m = format!("too few samples (fewer than {MIN_SAMPLES})");
        return line(PUBLISH_LATENCY, Verdict::Inconclusive, m, &expected);
    }
    let early = lat.iter().filter(|l| **l < 0.0).count();
    let (p50, p99) = (pct(&mut lat, 0.5), pct(&mut lat, 0.99));
    let max = lat.last().copied().unwrap_or(f64::NAN);
    let mut m = format!(
        "p50 {:.0} µs, p99 {:.0} µs, max {:.0} µs",
        p50 * 1e-3,
        p99 * 1e-3,
        max * 1e-3
    );
    if early > 0 {
        m.push_str(&format!("; {early} arrived before their stamp"));
    }
    let v = if p50 > bound50 || early > 0 || (p99 > bound && t.checker_rt) {
        Verdict::Fail
    } else if p99 > bound {
        m.push_str(
            ": the checker ran without real-time priority, its own wake-ups may be the tail",
        );
        Verdict::Inconclusive
    } else {
        Verdict::Pass
    };
    line(PUBLISH_LATENCY, v, m, &expected)
}

/// The latency row's name.
pub const PUBLISH_LATENCY: &str = "publish latency (arrival − t_mono_ns)";

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_mean_sees_a_rate_through_stalls_and_skips() {
        let p = 1e6;
        let ticks: Vec<u64> = (0..2000u64)
            .map(|k| if k > 1000 { k + 3 } else { k })
            .collect();
        let honest: Vec<u64> = ticks.iter().map(|k| 5_000 + k * 1_000_000).collect();
        let m = mean_period_ns(&ticks, &honest, p).unwrap();
        assert!((m - p).abs() < 1.0, "{m}");
        // stalls of 5 ms on 1 % of the samples do not move it
        let mut stalled = honest.clone();
        for i in (0..2000).step_by(100) {
            stalled[i] += 5_000_000;
        }
        let m = mean_period_ns(&ticks, &stalled, p).unwrap();
        assert!((m - p).abs() < 1.0, "{m}");
        // a clock 1 % slow is 1 % off
        let slow: Vec<u64> = ticks.iter().map(|k| k * 1_010_000).collect();
        let m = mean_period_ns(&ticks, &slow, p).unwrap();
        assert!((m / p - 1.01).abs() < 1e-6, "{m}");
        assert!(mean_period_ns(&ticks[..10], &slow[..10], p).is_none());
    }
}
