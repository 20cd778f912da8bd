//! The time series a report draws, taken from a run folder (and, for a HIL run, from the
//! offline simulator's run of the same scenario).

use flexhil_figures::{Figures, Metrics};
use flexhil_runfolder::Run;
use flexhil_signals::CommandOutcome;
use flexhil_wire::{EventKind, Source};
use std::collections::HashMap;

/// The paper's four panels against time.
#[derive(Debug, Clone, Default)]
pub struct Trace {
    /// Time, s.
    pub t_s: Vec<f64>,
    /// `ν1d − θ1`, rad.
    pub e1_rad: Vec<f64>,
    /// `Ψ(ν1d) − θ2`, rad.
    pub e2_rad: Vec<f64>,
    /// `f_n`, N.
    pub f_n: Vec<f64>,
    /// `f_d`, N.
    pub f_d: Vec<f64>,
    /// `w_E`, m.
    pub w_e_m: Vec<f64>,
}

impl Trace {
    /// Append one tick's ground truth, its errors taken by `m` (which the caller feeds too).
    pub fn push(&mut self, m: &Metrics, t: &flexhil_plant::Truth) {
        let k = m.tracking(t);
        self.t_s.push(t.t_s);
        self.e1_rad.push(k.e1_rad);
        self.e2_rad.push(k.e2_rad);
        self.f_n.push(k.force_n);
        self.f_d.push(k.force_desired_n);
        self.w_e_m.push(t.tip_deflection_m);
    }
}

/// The run's ground truth as panels, with its figures.
pub fn recorded(run: &Run) -> (Trace, Figures) {
    let mut m = Metrics::new(&run.scenario);
    let mut tr = Trace::default();
    for g in &run.truth {
        let t = flexhil_emulator::truth_of(g);
        m.add(&t);
        tr.push(&m, &t);
    }
    (tr, m.figures())
}

/// The offline simulator's run of the same scenario over `ticks` ticks.
pub fn offline(run: &Run, ticks: usize) -> Result<(Trace, Figures), flexhil_sim::SimError> {
    let mut sim = flexhil_sim::Simulation::new(&run.scenario)?;
    let mut m = Metrics::new(&run.scenario);
    let mut tr = Trace::default();
    sim.run(ticks as f64 * run.period_s(), |r| {
        m.add(&r.truth);
        tr.push(&m, &r.truth);
    });
    Ok((tr, m.figures()))
}

/// A stretch of ticks in which the drive held the last command or applied the safe action.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Episode {
    /// First tick's time, s.
    pub from_s: f64,
    /// Time one period after the last tick, s.
    pub to_s: f64,
    /// Held or safe action.
    pub outcome: CommandOutcome,
    /// Ticks.
    pub ticks: u64,
}

/// The held and safe-action episodes, from the sensor samples' outcome codes.
pub fn episodes(run: &Run) -> Vec<Episode> {
    let period = run.period_s();
    let mut out: Vec<Episode> = Vec::new();
    let mut prev_seq = None;
    for s in &run.sensor {
        let o = CommandOutcome::from_code(s.command).unwrap_or(CommandOutcome::NotApplied);
        if matches!(o, CommandOutcome::Held | CommandOutcome::SafeAction) {
            match out.last_mut() {
                Some(e) if e.outcome == o && prev_seq.is_some_and(|p: u64| p + 1 == s.seq) => {
                    e.to_s = s.t_s + period;
                    e.ticks += 1;
                }
                _ => out.push(Episode {
                    from_s: s.t_s,
                    to_s: s.t_s + period,
                    outcome: o,
                    ticks: 1,
                }),
            }
            prev_seq = Some(s.seq);
        } else {
            prev_seq = None;
        }
    }
    out
}

/// Timing along a HIL run, from the recording.
#[derive(Debug, Clone, Default)]
pub struct Along {
    /// Time of each answered sample, s.
    pub t_s: Vec<f64>,
    /// Sensor sample → its command, µs.
    pub sensor_to_command_us: Vec<f64>,
    /// Time of each sensor sample, s.
    pub sample_t_s: Vec<f64>,
    /// How late each sample was taken against the driver's schedule (first sample + tick·T), µs.
    pub sample_lateness_us: Vec<f64>,
    /// Times of the driver's deadline misses, s.
    pub misses_s: Vec<f64>,
    /// Times and counts of skipped ticks, s.
    pub skipped: Vec<(f64, f64)>,
}

/// Latency and lateness per tick, misses and skipped ticks.
pub fn along(run: &Run) -> Along {
    let mut a = Along::default();
    let by_seq: HashMap<u64, &flexhil_wire::SensorSample> =
        run.sensor.iter().map(|s| (s.seq, s)).collect();
    for c in &run.command {
        if let Some(s) = by_seq.get(&c.answers_seq) {
            a.t_s.push(s.t_s);
            a.sensor_to_command_us
                .push(c.t_send_ns.saturating_sub(s.t_mono_ns) as f64 * 1e-3);
        }
    }
    let period_ns = run.period_s() * 1e9;
    if let Some(s0) = run.sensor.first() {
        // lateness against the schedule the first sample set: its own lateness is unknown, so
        // the minimum is taken as 0
        let raw: Vec<f64> = run
            .sensor
            .iter()
            .map(|s| {
                s.t_mono_ns as f64
                    - s0.t_mono_ns as f64
                    - s.tick.saturating_sub(s0.tick) as f64 * period_ns
            })
            .collect();
        let floor = raw.iter().copied().fold(f64::INFINITY, f64::min);
        for (s, r) in run.sensor.iter().zip(raw) {
            a.sample_t_s.push(s.t_s);
            a.sample_lateness_us.push((r - floor) * 1e-3);
        }
    }
    for e in &run.events {
        if e.source != Source::Plant as u32 {
            continue;
        }
        if e.kind == EventKind::DeadlineMiss as u32 {
            a.misses_s.push(run.time_s(e.t_mono_ns));
        } else if e.kind == EventKind::TicksSkipped as u32 {
            a.skipped.push((run.time_s(e.t_mono_ns), e.value));
        }
    }
    a
}

/// At most about `n` points of `(x, y)` that keep every bucket's minimum and maximum (the
/// peaks stay; a 60 s run at 1 kHz draws in a few thousand points).
pub fn decimate(x: &[f64], y: &[f64], n: usize) -> Vec<(f64, f64)> {
    let len = x.len().min(y.len());
    if len <= n.max(2) {
        return x.iter().copied().zip(y.iter().copied()).collect();
    }
    let per = len.div_ceil(n / 2);
    let mut out = Vec::with_capacity(n + 2);
    for start in (0..len).step_by(per) {
        let end = (start + per).min(len);
        let (mut lo, mut hi) = (start, start);
        for i in start..end {
            if y[i] < y[lo] || y[lo].is_nan() {
                lo = i;
            }
            if y[i] > y[hi] || y[hi].is_nan() {
                hi = i;
            }
        }
        let (a, b) = if lo <= hi { (lo, hi) } else { (hi, lo) };
        out.push((x[a], y[a]));
        if b != a {
            out.push((x[b], y[b]));
        }
    }
    out
}
