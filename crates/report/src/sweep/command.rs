//! `flexhil sweep` and `flexhil collect`: what to run decided from the flags (the listing,
//! one point, every point in parallel, the merge of parts), the outcome in plain words and
//! its exit code.

use crate::sweep::{collect, point_dir, Collected, Sweep, SweepError};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// `flexhil sweep`'s flags.
#[derive(Debug, Clone)]
pub struct SweepRequest {
    /// The spec.
    pub spec: PathBuf,
    /// `--out` (default: `runs/sweep-<spec name>`).
    pub out: Option<PathBuf>,
    /// `--index`: this point alone.
    pub index: Option<usize>,
    /// `--jobs` (default: every core).
    pub jobs: Option<usize>,
    /// `--count`: list the points, run nothing.
    pub count: bool,
}

/// Why a sweep stopped.
#[derive(Debug, thiserror::Error)]
pub enum SweepCommandError {
    /// The spec was refused (exit code 2).
    #[error(transparent)]
    Load(SweepError),
    /// A point failed (exit code 2 for a bad point or index, 1 otherwise).
    #[error(transparent)]
    Run(SweepError),
    /// The Ctrl-C handler could not be installed (exit code 1).
    #[error("installing the Ctrl-C handler: {0}")]
    Signal(#[from] ctrlc::Error),
}

impl SweepCommandError {
    /// 2 for bad input, 1 otherwise.
    pub fn exit_code(&self) -> u8 {
        match self {
            SweepCommandError::Load(_) => 2,
            SweepCommandError::Run(e) => bad_input(e),
            SweepCommandError::Signal(_) => 1,
        }
    }
}

/// 2 when a point, the index or the spec was refused, else 1.
pub(crate) fn bad_input(e: &SweepError) -> u8 {
    match e {
        SweepError::Index { .. }
        | SweepError::Point { .. }
        | SweepError::Spec { .. }
        | SweepError::UsedPoint { .. }
        | SweepError::UsedSweep { .. } => 2,
        _ => 1,
    }
}

/// What `flexhil sweep` did.
#[derive(Debug, Clone)]
pub enum SweepOutcome {
    /// `--count`: each point's overrides.
    Listing(Vec<Vec<(String, String)>>),
    /// `--index I`: that point's folder.
    Point {
        /// The index.
        index: usize,
        /// How many points the grid has.
        count: usize,
        /// Its folder.
        dir: PathBuf,
    },
    /// Every point, collected.
    All {
        /// The summary.
        collected: Collected,
        /// Threads used.
        jobs: usize,
        /// Wall time, s.
        wall_s: f64,
    },
}

impl flexhil_rt::Outcome for SweepOutcome {
    /// 1 when points are missing (stopped early), else 0.
    fn exit_code(&self) -> u8 {
        match self {
            SweepOutcome::All { collected, .. } => u8::from(!collected.missing.is_empty()),
            _ => 0,
        }
    }
}

impl std::fmt::Display for SweepOutcome {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SweepOutcome::Listing(points) => {
                write!(f, "{} points", points.len())?;
                for (i, o) in points.iter().enumerate() {
                    let o: Vec<String> = o.iter().map(|(k, v)| format!("{k} = {v}")).collect();
                    write!(f, "\n{i:4}  {}", o.join(", "))?;
                }
                Ok(())
            }
            SweepOutcome::Point { index, count, dir } => {
                write!(f, "point {index} of {count}: {}", dir.display())
            }
            SweepOutcome::All {
                collected: c,
                jobs,
                wall_s,
            } => write!(
                f,
                "{}\n{} points on {jobs} threads in {wall_s:.1} s: {}, {}",
                summary_text(c),
                c.points.len(),
                c.csv.display(),
                c.markdown.display()
            ),
        }
    }
}

/// The collected summary's Markdown (empty if it cannot be read back).
fn summary_text(c: &Collected) -> String {
    std::fs::read_to_string(&c.markdown).unwrap_or_default()
}

/// The default output folder of a spec: `runs/sweep-<spec name>`.
pub fn default_out(spec: &Path) -> PathBuf {
    let name = spec.file_stem().unwrap_or_default().to_string_lossy();
    PathBuf::from(format!("runs/sweep-{name}"))
}

/// The worker threads: `jobs`, else every core.
pub fn jobs_or_cores(jobs: Option<usize>) -> usize {
    jobs.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    })
}

/// Run `flexhil sweep` as `r` says; `progress(done, total)` after each point of a whole
/// sweep, which Ctrl-C stops early (the unfinished points left for `--index` or a rerun).
pub fn sweep(
    r: &SweepRequest,
    progress: impl Fn(usize, usize) + Sync,
) -> Result<SweepOutcome, SweepCommandError> {
    let sw = Sweep::load(&r.spec).map_err(SweepCommandError::Load)?;
    if r.count {
        return Ok(SweepOutcome::Listing(
            (0..sw.count()).map(|i| sw.overrides(i)).collect(),
        ));
    }
    let out = r.out.clone().unwrap_or_else(|| default_out(&r.spec));
    if let Some(index) = r.index {
        let p = sw
            .write_spec(&out)
            .and_then(|_| sw.run_point(index, &out))
            .map_err(SweepCommandError::Run)?;
        return Ok(SweepOutcome::Point {
            index,
            count: p.count,
            dir: out.join(point_dir(index)),
        });
    }
    let stop = Arc::new(AtomicBool::new(false));
    let s2 = stop.clone();
    ctrlc::set_handler(move || s2.store(true, Ordering::Relaxed))?;
    let jobs = jobs_or_cores(r.jobs);
    let t0 = std::time::Instant::now();
    let collected = sw
        .run_all(&out, jobs, &stop, progress)
        .map_err(SweepCommandError::Run)?;
    Ok(SweepOutcome::All {
        collected,
        jobs,
        wall_s: t0.elapsed().as_secs_f64(),
    })
}

/// What `flexhil collect` merged (printed with `print!`: it ends its own lines).
#[derive(Debug, Clone)]
pub struct CollectOutcome(pub Collected);

impl flexhil_rt::Outcome for CollectOutcome {
    /// 1 when points are missing, else 0.
    fn exit_code(&self) -> u8 {
        u8::from(!self.0.missing.is_empty())
    }

    /// The merged summary on stdout as written (it ends its own lines), the missing points
    /// on stderr.
    fn print(
        &self,
        stdout: &mut dyn std::io::Write,
        stderr: &mut dyn std::io::Write,
    ) -> std::io::Result<()> {
        write!(stdout, "{self}")?;
        match self.missing() {
            Some(m) => writeln!(stderr, "{m}"),
            None => Ok(()),
        }
    }
}

impl CollectOutcome {
    /// The missing points, for stderr (`None` when none is).
    pub fn missing(&self) -> Option<String> {
        let m = &self.0.missing;
        let list: Vec<String> = m.iter().map(|i| i.to_string()).collect();
        (!m.is_empty()).then(|| {
            format!(
                "error: points missing: [{}] (run them with --index, then collect again)",
                list.join(", ")
            )
        })
    }
}

impl std::fmt::Display for CollectOutcome {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let c = &self.0;
        // the Markdown as written; the count after it only when nothing is missing
        write!(f, "{}", summary_text(c))?;
        if c.missing.is_empty() {
            writeln!(f, "\n{} points: {}", c.points.len(), c.csv.display())?;
        }
        Ok(())
    }
}

/// Why `flexhil collect` merged nothing (exit code 2: the folders or their specs do not fit).
#[derive(Debug, thiserror::Error)]
#[error(transparent)]
pub struct CollectError(#[from] pub SweepError);

impl CollectError {
    /// 2.
    pub fn exit_code(&self) -> u8 {
        2
    }
}

/// `flexhil collect --out OUT SOURCES…` (no sources: `OUT` itself).
pub fn collect_into(out: &Path, sources: &[PathBuf]) -> Result<CollectOutcome, CollectError> {
    let own = [out.to_path_buf()];
    let sources = if sources.is_empty() {
        &own[..]
    } else {
        sources
    };
    Ok(collect(out, sources).map(CollectOutcome)?)
}
