//! `flexhil bench sweep`: how a sweep's throughput scales with `--jobs`. The same grid
//! (`points` copies of one scenario, figures only) runs on one thread and on `jobs` threads,
//! alternating round by round; per round the points per wall second of each and their ratio,
//! against the target of 0.9·jobs.

use crate::sweep::{Axis, Spec, Sweep, SweepError};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::Instant;

/// What to measure.
#[derive(Debug, Clone)]
pub struct ScalingOptions {
    /// The scenario (`None`: the default).
    pub config: Option<PathBuf>,
    /// Threads of the parallel sweep.
    pub jobs: usize,
    /// Points of the grid.
    pub points: usize,
    /// Simulated seconds per point.
    pub duration_s: f64,
    /// Rounds of one job, then `jobs`.
    pub rounds: usize,
}

/// One round: points per wall second on one thread and on `jobs`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Round {
    /// One thread, points/s.
    pub one: f64,
    /// `jobs` threads, points/s.
    pub many: f64,
}

/// The measurement.
#[derive(Debug, Clone)]
pub struct Scaling {
    /// Its options.
    pub options: ScalingOptions,
    /// Per round.
    pub rounds: Vec<Round>,
}

/// Its `Display` on stdout, exit code 0.
impl flexhil_rt::Outcome for Scaling {}

/// The grid: `points` copies of the scenario, each its own point folder.
fn grid(o: &ScalingOptions) -> Result<Sweep, SweepError> {
    let base = o
        .config
        .as_ref()
        .map(|p| std::path::absolute(p).unwrap_or_else(|_| p.clone()));
    let spec = Spec {
        base: base.map(|p| p.display().to_string()),
        duration_s: o.duration_s,
        record: false,
        axes: vec![Axis {
            key: "set".into(),
            values: vec![toml::Value::Table(Default::default()); o.points.max(1)],
            names: (1..=o.points.max(1)).map(|i| format!("copy {i}")).collect(),
            title: Some("copy".into()),
        }],
    };
    Sweep::from_spec(spec, Path::new("."))
}

/// Points per wall second of one run of the whole grid on `jobs` threads, in a fresh
/// folder under `tmp`.
fn rate(sweep: &Sweep, jobs: usize, tmp: &Path, tag: &str) -> Result<f64, SweepError> {
    let out = tmp.join(tag);
    let _ = std::fs::remove_dir_all(&out);
    let t = Instant::now();
    sweep.run_all(&out, jobs, &AtomicBool::new(false), |_, _| {})?;
    let wall = t.elapsed().as_secs_f64();
    let _ = std::fs::remove_dir_all(&out);
    Ok(sweep.count() as f64 / wall.max(1e-9))
}

/// Why `bench sweep` gave no table.
#[derive(Debug, thiserror::Error)]
pub enum ScalingError {
    /// An option out of its range (exit code 2).
    #[error("{0}")]
    Option(String),
    /// The sweep failed.
    #[error(transparent)]
    Sweep(#[from] SweepError),
}

impl ScalingError {
    /// 2 for bad input, 1 otherwise.
    pub fn exit_code(&self) -> u8 {
        match self {
            ScalingError::Option(_) => 2,
            ScalingError::Sweep(e) => crate::sweep::command::bad_input(e),
        }
    }
}

/// The options checked, then [`scaling`].
pub fn bench(o: &ScalingOptions, progress: impl Fn(usize, usize)) -> Result<Scaling, ScalingError> {
    let bad = |what: String| Err(ScalingError::Option(what));
    if !(1..=256).contains(&o.jobs) {
        return bad(format!("--jobs {}: allowed: 1 to 256", o.jobs));
    }
    if !(1..=10_000).contains(&o.points) {
        return bad(format!("--points {}: allowed: 1 to 10000", o.points));
    }
    if !(1..=100).contains(&o.rounds) {
        return bad(format!("--rounds {}: allowed: 1 to 100", o.rounds));
    }
    if !(o.duration_s.is_finite() && o.duration_s > 0.0 && o.duration_s <= 3600.0) {
        return bad(format!(
            "--duration {}: allowed: more than 0 and at most 3600 s",
            o.duration_s
        ));
    }
    Ok(scaling(o, progress)?)
}

/// Measure: per round the grid on one thread, then on `jobs`; `progress(done, total)`.
pub fn scaling(o: &ScalingOptions, progress: impl Fn(usize, usize)) -> Result<Scaling, SweepError> {
    let sweep = grid(o)?;
    let tmp = std::env::temp_dir().join(format!("flexhil-bench-sweep-{}", std::process::id()));
    let mut rounds = Vec::new();
    for r in 0..o.rounds.max(1) {
        progress(2 * r, 2 * o.rounds.max(1));
        let one = rate(&sweep, 1, &tmp, "one")?;
        progress(2 * r + 1, 2 * o.rounds.max(1));
        let many = rate(&sweep, o.jobs.max(1), &tmp, "many")?;
        rounds.push(Round { one, many });
    }
    let _ = std::fs::remove_dir_all(&tmp);
    Ok(Scaling {
        options: o.clone(),
        rounds,
    })
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    match v.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => v[n / 2],
        n => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
}

impl Scaling {
    /// The per-round ratios `jobs`/one, their median.
    pub fn median_ratio(&self) -> f64 {
        median(self.rounds.iter().map(|r| r.many / r.one).collect())
    }
}

impl std::fmt::Display for Scaling {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let o = &self.options;
        let mut t = String::new();
        let _ = writeln!(
            t,
            "sweep throughput, {} points of {} s simulated each, one thread then {} (alternating, {} rounds):\n",
            o.points, o.duration_s, o.jobs, self.rounds.len()
        );
        let _ = writeln!(
            t,
            "| round | 1 job (points/s) | {} jobs (points/s) | ratio |\n|---|---|---|---|",
            o.jobs
        );
        for (i, r) in self.rounds.iter().enumerate() {
            let _ = writeln!(
                t,
                "| {} | {:.2} | {:.2} | {:.2} |",
                i + 1,
                r.one,
                r.many,
                r.many / r.one
            );
        }
        let target = 0.9 * o.jobs as f64;
        let m = self.median_ratio();
        let _ = write!(
            t,
            "\nmedian ratio {m:.2} (target ≥ {target:.1} = 0.9 × {} jobs: {})",
            o.jobs,
            if m >= target { "met" } else { "missed" }
        );
        write!(f, "{t}")
    }
}
