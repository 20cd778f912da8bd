//! The machine's limit for a two-process loop: cyclictest with one thread per real-time
//! process (each at its priority and CPU, the same interval), and the two-thread probe
//! that stamps every tick, whose union of late ticks is the limit itself (cyclictest's
//! per-thread sum only bounds it from above); and the receipt that keeps them.

use crate::jitter::{median, probe, Bench, Jitter, JitterOptions, Measurement, Subject};
use flexhil_rt::receipt::{RateLimit, Receipt};
use flexhil_rt::timing::Series;
use flexhil_scenario::config::Scenario;
use std::path::Path;

/// The loop's real-time threads: the driver's and the controller's priority and CPU.
pub(crate) fn threads(o: &JitterOptions, base: &Scenario) -> [(Option<i32>, Option<usize>); 2] {
    let h = &base.hil;
    if o.no_rt {
        return [(None, h.plant_rt.cpu), (None, h.controller_rt.cpu)];
    }
    [
        (h.plant_rt.fifo_priority, h.plant_rt.cpu),
        (h.controller_rt.fifo_priority, h.controller_rt.cpu),
    ]
}

impl Bench<'_, '_> {
    /// cyclictest, a thread per real-time process of the loop at once.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn cyclictest_threads_round(
        &mut self,
        exe: &Path,
        base: &Scenario,
        rate: f64,
        round: usize,
        period_ns: u64,
        rd: &Path,
        ms: &mut Vec<Measurement>,
    ) {
        (self.progress)(
            self.done,
            self.total,
            &format!("{rate} Hz, round {round}: cyclictest, a thread per process"),
        );
        let t = threads(self.o, base);
        let stem = rd.join("cyclictest-threads");
        match crate::jitter::cyclictest::run_threads(exe, period_ns, self.o.seconds, &t, &stem) {
            Ok(each) => {
                let mut all = Series::with_budget("wake_latency_ns", period_ns);
                for m in &each {
                    for &(ns, n) in &m.wake.histogram {
                        for _ in 0..n {
                            all.record(ns);
                        }
                    }
                }
                let ticks = each.iter().map(|m| m.wake.count).min().unwrap_or(0);
                ms.push(Measurement {
                    ticks,
                    late_threads: Some(each.iter().map(|m| m.wake.over_budget).collect()),
                    ..Measurement::machine(Subject::CyclictestThreads, round, all.summary())
                });
            }
            Err(e) => self.notes.push(e),
        }
        self.done += 1;
    }

    /// The two-thread probe at the loop's priorities and CPUs.
    pub(crate) fn probe_round(
        &mut self,
        base: &Scenario,
        rate: f64,
        round: usize,
        period_ns: u64,
        ms: &mut Vec<Measurement>,
    ) {
        (self.progress)(
            self.done,
            self.total,
            &format!("{rate} Hz, round {round}: two-thread probe"),
        );
        let specs =
            threads(self.o, base).map(|(priority, cpu)| probe::ThreadSpec { priority, cpu });
        let ticks = (self.o.seconds * 1e9 / period_ns as f64).round().max(1.0) as usize;
        let s = probe::run(&specs, period_ns, ticks, &self.o.stop);
        let mut all = Series::with_budget("wake_lateness_ns", period_ns);
        for lat in &s.lateness_ns {
            for &l in lat.iter().filter(|&&l| l != probe::SKIPPED) {
                all.record(u64::from(l));
            }
        }
        ms.push(Measurement {
            ticks: s.ticks() as u64,
            late_threads: Some(s.late_per_thread()),
            late_union: Some(s.late_union()),
            ..Measurement::machine(Subject::Probe, round, all.summary())
        });
        self.done += 1;
    }
}

/// The median over the rounds of `f` of `subject`'s measurements at one rate.
fn med(
    ms: &[Measurement],
    subject: Subject,
    f: impl Fn(&Measurement) -> Option<f64>,
) -> Option<f64> {
    median(
        ms.iter()
            .filter(|m| m.subject == subject)
            .filter_map(f)
            .collect(),
    )
}

impl Jitter {
    /// The receipt of this benchmark: per rate the medians of the two-thread union, the
    /// per-thread sum, one thread and the rig's misses; the machine and the settings.
    pub fn receipt(&self) -> Receipt {
        let rates = self
            .rates
            .iter()
            .map(|r| {
                let ms = &r.measurements;
                let count = |x: u64| Some(x as f64);
                RateLimit {
                    rate_hz: r.rate_hz,
                    ticks: med(ms, Subject::Probe, |m| Some(m.ticks as f64))
                        .map_or((1e9 / r.period_ns as f64) as u64, |t| t as u64),
                    union_late: med(ms, Subject::Probe, |m| m.late_union.and_then(count)),
                    per_thread_sum_late: med(ms, Subject::CyclictestThreads, |m| count(m.late())),
                    one_thread_late: med(ms, Subject::Cyclictest, |m| count(m.late())),
                    rig_misses: med(ms, Subject::Rig, |m| m.misses.and_then(count)),
                }
            })
            .collect();
        let taken_unix_s = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_secs());
        let (machine, settings): (Vec<_>, Vec<_>) = self
            .machine
            .iter()
            .cloned()
            .partition(|(k, _)| ["host", "kernel", "cpu", "cpus"].contains(&k.as_str()));
        Receipt {
            taken_unix_s,
            machine,
            settings,
            rates,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::jitter::RateResult;

    /// A machine measurement of `ticks` wakes at a 1 ms period, `late` of them 2 ms late.
    fn wakes(subject: Subject, round: usize, ticks: u64, late: u64) -> Measurement {
        let mut s = Series::with_budget("wake_lateness_ns", 1_000_000);
        for k in 0..ticks {
            s.record(if k < late { 2_000_000 } else { 20_000 });
        }
        Measurement::machine(subject, round, s.summary())
    }

    #[test]
    fn the_receipt_holds_the_medians_of_the_union_the_sum_and_one_thread() {
        let mut ms = Vec::new();
        for (round, union) in [(1, 5), (2, 1), (3, 10)] {
            ms.push(wakes(Subject::Cyclictest, round, 5000, 2 * round as u64));
            ms.push(Measurement {
                late_threads: Some(vec![union, union]),
                ..wakes(Subject::CyclictestThreads, round, 5000, 2 * union)
            });
            ms.push(Measurement {
                late_threads: Some(vec![union, 0]),
                late_union: Some(union),
                ..wakes(Subject::Probe, round, 5000, union)
            });
        }
        let j = Jitter {
            rates: vec![RateResult {
                rate_hz: 1000.0,
                period_ns: 1_000_000,
                measurements: ms,
            }],
            machine: vec![
                ("kernel".into(), "7.3".into()),
                ("cyclictest".into(), "-m -q -p80".into()),
            ],
            notes: vec![],
        };
        let r = j.receipt();
        let l = &r.rates[0];
        assert_eq!(l.ticks, 5000);
        assert_eq!(l.union_late, Some(5.0));
        assert_eq!(l.per_thread_sum_late, Some(10.0));
        assert_eq!(l.one_thread_late, Some(4.0));
        assert_eq!(l.rig_misses, None, "no rig was measured");
        assert_eq!(r.machine_value("kernel"), Some("7.3"));
        assert_eq!(r.settings.len(), 1, "the settings apart from the machine");
    }
}
