//! Layouts as axes of the benchmark: where the loop's processes run (CPU placement) and how
//! the controller waits for a sample (the doorbell event, or polling), each a scenario of its
//! own measured in the same alternation, and their table.

use crate::jitter::{median, write, JitterError, Measurement, RateResult, Subject};
use flexhil_scenario::config::{Scenario, WaitMode};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Where the loop's processes run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Placement {
    /// Wherever the scheduler puts them (the scenario's pinning left as it is).
    Free,
    /// The driver and the controller on the last CPU, the recorder apart on CPU 0.
    OneCore,
    /// The driver on CPU 0, the controller on CPU 1, the recorder anywhere.
    OneEach,
}

/// One layout: its name in tables and on the command line, the tag of its folder.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Layout {
    /// In tables: `rig one core/spin`.
    pub name: &'static str,
    /// On the command line: `one-core/spin`.
    pub spelled: &'static str,
    /// Its folder and domain tag.
    pub tag: &'static str,
    /// CPU placement.
    pub placement: Placement,
    /// The controller's wait.
    pub wait: WaitMode,
}

const fn layout(
    name: &'static str,
    spelled: &'static str,
    tag: &'static str,
    placement: Placement,
    wait: WaitMode,
) -> Layout {
    Layout {
        name,
        spelled,
        tag,
        placement,
        wait,
    }
}

/// Every layout `--layout` names.
pub const ALL: [Layout; 6] = [
    layout(
        "rig free/event",
        "free/event",
        "lfe",
        Placement::Free,
        WaitMode::Event,
    ),
    layout(
        "rig free/spin",
        "free/spin",
        "lfs",
        Placement::Free,
        WaitMode::Spin,
    ),
    layout(
        "rig one core/event",
        "one-core/event",
        "lce",
        Placement::OneCore,
        WaitMode::Event,
    ),
    layout(
        "rig one core/spin",
        "one-core/spin",
        "lcs",
        Placement::OneCore,
        WaitMode::Spin,
    ),
    layout(
        "rig one each/event",
        "one-each/event",
        "lee",
        Placement::OneEach,
        WaitMode::Event,
    ),
    layout(
        "rig one each/spin",
        "one-each/spin",
        "les",
        Placement::OneEach,
        WaitMode::Spin,
    ),
];

/// The layouts a `--layout` value names (`all`: every one), as indices into [`ALL`].
pub fn parse(spelled: &str) -> Result<Vec<usize>, String> {
    if spelled == "all" {
        return Ok((0..ALL.len()).collect());
    }
    ALL.iter()
        .position(|l| l.spelled == spelled)
        .map(|i| vec![i])
        .ok_or_else(|| {
            format!(
                "--layout {spelled}: allowed: all, {}",
                ALL.iter().map(|l| l.spelled).collect::<Vec<_>>().join(", ")
            )
        })
}

/// `rig` in layout `l` on a machine of `cpus` CPUs.
pub fn scenario(rig: &Scenario, l: &Layout, cpus: usize) -> Scenario {
    let mut s = rig.clone();
    let last = cpus.saturating_sub(1);
    let h = &mut s.hil;
    match l.placement {
        Placement::Free => {}
        Placement::OneCore => {
            h.plant_rt.cpu = Some(last);
            h.controller_rt.cpu = Some(last);
            h.recorder_rt.cpu = Some(0);
        }
        Placement::OneEach => {
            h.plant_rt.cpu = Some(0);
            h.controller_rt.cpu = Some(1.min(last));
            h.recorder_rt.cpu = None;
        }
    }
    h.controller_wait.mode = l.wait;
    s
}

/// Each layout's scenario written into `dir` (`layout-<tag>.toml`), with its index.
pub fn write_scenarios(
    layouts: &[usize],
    rig: &Scenario,
    dir: &Path,
) -> Result<Vec<(usize, PathBuf)>, JitterError> {
    let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
    let mut out = Vec::new();
    for &i in layouts {
        let l = &ALL[i];
        let path = dir.join(format!("layout-{}.toml", l.tag));
        write(&path, &scenario(rig, l, cpus).to_toml())?;
        out.push((i, path));
    }
    Ok(out)
}

impl RateResult {
    /// The median over the rounds of `f` of `subject`'s measurements.
    fn med_of(&self, subject: Subject, f: impl Fn(&Measurement) -> Option<f64>) -> Option<f64> {
        median(
            self.measurements
                .iter()
                .filter(|m| m.subject == subject)
                .filter_map(f)
                .collect(),
        )
    }

    /// Per round, the rig's misses per tick over the two-thread union's late ticks per tick.
    fn misses_over_union(&self, subject: Subject) -> Option<f64> {
        let vals = self
            .rounds()
            .iter()
            .filter_map(|&k| {
                let (a, b) = (self.get(subject, k)?, self.get(Subject::Probe, k)?);
                let union = b.per_100k(b.late_union?);
                Some(crate::jitter::ratio(a.per_100k(a.misses?), union))
            })
            .collect();
        median(vals)
    }

    /// The layouts' table: the scenario's own rig and every layout measured, the medians
    /// over the rounds.
    pub(crate) fn layouts_table(&self, t: &mut String) {
        let mut subjects: Vec<Subject> = self
            .measurements
            .iter()
            .map(|m| m.subject)
            .filter(|s| matches!(s, Subject::Layout(_)))
            .collect();
        if subjects.is_empty() {
            return;
        }
        // each layout once, in the order measured (the rounds repeat them)
        let mut seen = Vec::new();
        subjects.retain(|s| {
            let new = !seen.contains(s);
            seen.push(*s);
            new
        });
        subjects.insert(0, Subject::Rig);
        let _ = writeln!(t, "\nLayouts, medians over the rounds (µs; misses per 100 000 ticks, and per the two-thread probe's late ticks in the same round):\n\n| layout | misses /100k | misses / union | wake p99 | s→c p50 | s→c p99 | controller compute p99 | the machine stalled / all misses |\n|---|---|---|---|---|---|---|---|");
        let f = |x: Option<f64>, d: usize| x.map_or("–".into(), |v| format!("{v:.d$}"));
        for s in subjects {
            let us = |g: fn(&Measurement) -> Option<u64>| {
                self.med_of(s, |m| g(m).map(|ns| ns as f64 * 1e-3))
            };
            let machine = self.med_of(s, |m| {
                let b = m.breakdown.as_ref()?;
                let all: usize = b.misses.iter().map(|x| x.1).sum();
                let stalled = b
                    .misses
                    .iter()
                    .find(|(w, _)| {
                        w == flexhil_runfolder::attribution::Cause::MachineStalled.words()
                    })
                    .map_or(0, |x| x.1);
                Some(if all == 0 {
                    f64::NAN
                } else {
                    stalled as f64 / all as f64
                })
            });
            let _ = writeln!(
                t,
                "| {} | {} | {} | {} | {} | {} | {} | {} |",
                s.name(),
                f(self.med_of(s, |m| m.misses.map(|n| m.per_100k(n))), 0),
                f(self.misses_over_union(s), 2),
                f(us(|m| Some(m.wake.p99_ns)), 1),
                f(us(|m| m.sensor_to_command.as_ref().map(|x| x.p50_ns)), 1),
                f(us(|m| m.sensor_to_command.as_ref().map(|x| x.p99_ns)), 1),
                f(us(|m| m.controller_compute.as_ref().map(|x| x.p99_ns)), 1),
                f(machine, 2),
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_layout_pins_and_sets_the_wait_and_bad_names_are_refused() {
        let base = Scenario::default();
        let one_core = scenario(&base, &ALL[3], 2);
        assert_eq!(one_core.hil.plant_rt.cpu, Some(1));
        assert_eq!(one_core.hil.controller_rt.cpu, Some(1));
        assert_eq!(one_core.hil.recorder_rt.cpu, Some(0));
        assert_eq!(one_core.hil.controller_wait.mode, WaitMode::Spin);
        let each = scenario(&base, &ALL[4], 2);
        assert_eq!(
            (each.hil.plant_rt.cpu, each.hil.controller_rt.cpu),
            (Some(0), Some(1))
        );
        assert_eq!(each.hil.controller_wait.mode, WaitMode::Event);
        assert_eq!(parse("all").unwrap().len(), 6);
        assert_eq!(parse("one-each/spin").unwrap(), [5]);
        let e = parse("two-cores").unwrap_err();
        assert!(
            e.starts_with("--layout two-cores: allowed: all, free/event"),
            "{e}"
        );
    }
}
