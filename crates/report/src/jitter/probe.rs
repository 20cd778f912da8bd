//! Threads that wake on a shared tick grid `t0 + k·T` and stamp every tick: the two-thread
//! probe (one thread per real-time process of the loop, at its priority and CPU: the ticks on
//! which either was late is the limit a two-process loop can reach, which cyclictest's
//! per-thread counts only bound from above), and the sentinels that run beside the rig (one
//! low-priority real-time thread per CPU: where all of them were late at once, the machine
//! stalled).

use flexhil_rt::RtOptions;
use flexhil_runfolder::attribution::Gap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// A tick the thread slept through (it woke later than the next tick's deadline).
pub const SKIPPED: u32 = u32::MAX;

/// One thread of a probe: its priority and CPU.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ThreadSpec {
    /// SCHED_FIFO priority (`None`: the default scheduler).
    pub priority: Option<i32>,
    /// The CPU it is pinned to (`None`: any).
    pub cpu: Option<usize>,
}

/// What the threads stamped.
#[derive(Debug, Clone)]
pub struct Stamped {
    /// The period, ns.
    pub period_ns: u64,
    /// The grid's start, CLOCK_MONOTONIC ns.
    pub t0_ns: u64,
    /// Per thread, per tick: the wake's lateness, ns ([`SKIPPED`]: slept through).
    pub lateness_ns: Vec<Vec<u32>>,
}

/// One thread's loop: its settings applied to itself, then a wake per tick until `ticks` or
/// `stop`. Preallocated: the loop itself does not allocate.
fn stamp(spec: ThreadSpec, t0: u64, period: u64, ticks: usize, stop: &AtomicBool) -> Vec<u32> {
    let _guard = flexhil_rt::apply(&RtOptions {
        fifo_priority: spec.priority,
        cpu: spec.cpu,
        ..RtOptions::default()
    });
    let mut late = vec![SKIPPED; ticks];
    let mut k = 0;
    while k < ticks && !stop.load(Ordering::Relaxed) {
        let deadline = t0 + k as u64 * period;
        flexhil_rt::sleep_until_ns(deadline);
        let wake = flexhil_rt::now_ns();
        late[k] = wake.saturating_sub(deadline).min(SKIPPED as u64 - 1) as u32;
        // skip, never burst: the next tick is the first still ahead
        k = (wake.saturating_sub(t0) / period + 1) as usize;
    }
    late
}

/// Run one thread per `spec` on the grid of `period_ns` for `ticks` ticks, from a start a
/// few periods ahead (so that every thread is up and set before it).
pub fn run(specs: &[ThreadSpec], period_ns: u64, ticks: usize, stop: &Arc<AtomicBool>) -> Stamped {
    let period = period_ns.max(1);
    let t0 = flexhil_rt::now_ns() + 20_000_000u64.max(10 * period);
    let handles: Vec<_> = specs
        .iter()
        .map(|&spec| {
            let stop = Arc::clone(stop);
            std::thread::spawn(move || stamp(spec, t0, period, ticks, &stop))
        })
        .collect();
    Stamped {
        period_ns: period,
        t0_ns: t0,
        lateness_ns: handles
            .into_iter()
            .map(|h| h.join().unwrap_or_default())
            .collect(),
    }
}

impl Stamped {
    /// Ticks every thread stamped or slept through.
    pub fn ticks(&self) -> usize {
        self.lateness_ns.iter().map(Vec::len).min().unwrap_or(0)
    }

    fn late(&self, thread: usize, k: usize) -> bool {
        let l = self.lateness_ns[thread][k];
        l != SKIPPED && u64::from(l) > self.period_ns
    }

    /// Per thread, its wakes later than a period.
    pub fn late_per_thread(&self) -> Vec<u64> {
        (0..self.lateness_ns.len())
            .map(|t| (0..self.ticks()).filter(|&k| self.late(t, k)).count() as u64)
            .collect()
    }

    /// The ticks on which any thread woke later than a period: the union.
    pub fn late_union(&self) -> u64 {
        (0..self.ticks())
            .filter(|&k| (0..self.lateness_ns.len()).any(|t| self.late(t, k)))
            .count() as u64
    }

    /// The intervals in which every thread was at least `min_ns` late at once (each
    /// thread's late wake from its deadline to its wake, intersected across threads).
    pub fn common_gaps(&self, min_ns: u64) -> Vec<Gap> {
        let per: Vec<Vec<(u64, u64)>> = self
            .lateness_ns
            .iter()
            .map(|lat| {
                lat.iter()
                    .enumerate()
                    .filter(|(_, &l)| l != SKIPPED && u64::from(l) >= min_ns)
                    .map(|(k, &l)| {
                        let d = self.t0_ns + k as u64 * self.period_ns;
                        (d, d + u64::from(l))
                    })
                    .collect()
            })
            .collect();
        let mut common = per.first().cloned().unwrap_or_default();
        for other in per.iter().skip(1) {
            common = intersect(&common, other);
        }
        common
            .into_iter()
            .filter(|(a, b)| b - a >= min_ns)
            .map(|(from_ns, to_ns)| Gap { from_ns, to_ns })
            .collect()
    }
}

/// The intersection of two sorted lists of intervals.
fn intersect(a: &[(u64, u64)], b: &[(u64, u64)]) -> Vec<(u64, u64)> {
    let (mut i, mut j, mut out) = (0, 0, Vec::new());
    while i < a.len() && j < b.len() {
        let lo = a[i].0.max(b[j].0);
        let hi = a[i].1.min(b[j].1);
        if hi > lo {
            out.push((lo, hi));
        }
        if a[i].1 < b[j].1 {
            i += 1;
        } else {
            j += 1;
        }
    }
    out
}

/// Sentinels beside a run: one low-priority real-time thread per CPU at `period_ns`, until
/// stopped; their common gaps of at least `min_ns` on [`Sentinels::finish`].
pub struct Sentinels {
    stop: Arc<AtomicBool>,
    handle: std::thread::JoinHandle<Stamped>,
    min_ns: u64,
}

impl Sentinels {
    /// Start them for at most `seconds`.
    pub fn start(period_ns: u64, seconds: f64, min_ns: u64) -> Sentinels {
        let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
        let specs: Vec<ThreadSpec> = (0..cpus)
            .map(|c| ThreadSpec {
                priority: Some(1),
                cpu: Some(c),
            })
            .collect();
        let ticks = (seconds * 1e9 / period_ns.max(1) as f64).ceil() as usize;
        let stop = Arc::new(AtomicBool::new(false));
        let s = Arc::clone(&stop);
        let handle = std::thread::spawn(move || run(&specs, period_ns, ticks, &s));
        Sentinels {
            stop,
            handle,
            min_ns,
        }
    }

    /// Stop them; the intervals in which every one of them was late.
    pub fn finish(self) -> Vec<Gap> {
        self.stop.store(true, Ordering::Relaxed);
        self.handle
            .join()
            .map(|s| s.common_gaps(self.min_ns))
            .unwrap_or_default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stamped(lat: Vec<Vec<u32>>) -> Stamped {
        Stamped {
            period_ns: 100,
            t0_ns: 1000,
            lateness_ns: lat,
        }
    }

    #[test]
    fn the_union_counts_a_tick_once_and_the_sum_bounds_it() {
        let s = stamped(vec![
            vec![10, 150, 20, 300, SKIPPED, SKIPPED, 5],
            vec![10, 120, 20, 30, 40, 101, 5],
        ]);
        assert_eq!(s.late_per_thread(), [2, 2]);
        assert_eq!(s.late_union(), 3, "ticks 1, 3 and 5");
        assert!(s.late_union() <= s.late_per_thread().iter().sum::<u64>());
    }

    #[test]
    fn common_gaps_are_where_every_thread_was_late() {
        // thread 0 late over [1100, 1400) at tick 1; thread 1 over [1200, 1350) at tick 2
        let s = stamped(vec![vec![0, 300, SKIPPED, 0], vec![0, 0, 150, 0]]);
        assert_eq!(
            s.common_gaps(100),
            [Gap {
                from_ns: 1200,
                to_ns: 1350
            }]
        );
        assert!(s.common_gaps(200).is_empty());
    }

    #[test]
    fn a_probe_stamps_every_tick_it_did_not_sleep_through() {
        let stop = Arc::new(AtomicBool::new(false));
        let spec = ThreadSpec {
            priority: None,
            cpu: None,
        };
        let s = run(&[spec, spec], 1_000_000, 50, &stop);
        assert_eq!(s.ticks(), 50);
        for lat in &s.lateness_ns {
            assert!(lat.iter().any(|&l| l != SKIPPED));
        }
        assert!(s.late_union() <= 50);
    }
}
