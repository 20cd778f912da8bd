//! `flexhil bench jitter`: the options this crate owns checked with what is allowed, the
//! benchmark run, its tables and files written.

use crate::jitter::{run, Jitter, JitterError, JitterOptions};
use std::path::PathBuf;

/// The length of one measurement `--seconds` allows, s.
pub const SECONDS: std::ops::RangeInclusive<f64> = 0.5..=3600.0;

/// The rounds of the alternation `--rounds` allows.
pub const ROUNDS: std::ops::RangeInclusive<usize> = 1..=100;

/// Why `bench jitter` gave no tables.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    /// `--seconds` out of [`SECONDS`] (exit code 2).
    #[error("--seconds {0}: allowed: {lo} to {hi}", lo = SECONDS.start(), hi = SECONDS.end())]
    Seconds(f64),
    /// `--rounds` out of [`ROUNDS`] (exit code 2).
    #[error("--rounds {0}: allowed: {lo} to {hi}", lo = ROUNDS.start(), hi = ROUNDS.end())]
    Rounds(usize),
    /// The benchmark failed, or its scenario or a rate was refused.
    #[error(transparent)]
    Run(#[from] JitterError),
}

impl BenchError {
    /// 2 for bad input (an option, the scenario, a rate), 1 otherwise.
    pub fn exit_code(&self) -> u8 {
        match self {
            BenchError::Run(JitterError::Io { .. } | JitterError::Run(_)) => 1,
            _ => 2,
        }
    }
}

/// The benchmark's result and the files it wrote.
#[derive(Debug, Clone)]
pub struct Benched {
    /// The measurements.
    pub jitter: Jitter,
    /// The files written into the output folder.
    pub files: Vec<PathBuf>,
}

/// Its `Display` on stdout, exit code 0.
impl flexhil_rt::Outcome for Benched {}

impl std::fmt::Display for Benched {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.jitter.markdown())?;
        for p in &self.files {
            write!(f, "\n{}", p.display())?;
        }
        Ok(())
    }
}

/// The options checked, the benchmark run (`progress(done, total, what)` before each
/// measurement; a warning on stderr when cyclictest is missing), its files written into
/// `o.out`.
pub fn bench(
    o: &JitterOptions,
    progress: impl FnMut(usize, usize, &str),
) -> Result<Benched, BenchError> {
    if !(o.seconds.is_finite() && SECONDS.contains(&o.seconds)) {
        return Err(BenchError::Seconds(o.seconds));
    }
    if !ROUNDS.contains(&o.rounds) {
        return Err(BenchError::Rounds(o.rounds));
    }
    if crate::jitter::cyclictest::find().is_none() {
        flexhil_rt::errln!("warning: {}", crate::jitter::cyclictest::INSTALL);
    }
    let mut jitter = run(o, progress)?;
    let mut files = jitter.write(&o.out_dir())?;
    // the machine's limit as measured: the receipt every later run is read against
    match jitter.receipt().save() {
        Ok(p) => files.push(p),
        Err(e) => jitter.notes.push(format!(
            "the receipt could not be kept in {}: {e}",
            flexhil_rt::receipt::path().display()
        )),
    }
    Ok(Benched { jitter, files })
}

/// The default output folder: `runs/bench-jitter-<pid>`.
pub fn default_out() -> PathBuf {
    PathBuf::from(format!("runs/bench-jitter-{}", std::process::id()))
}

impl JitterOptions {
    /// The output folder: `out`, else [`default_out`].
    pub fn out_dir(&self) -> PathBuf {
        self.out.clone().unwrap_or_else(default_out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::AtomicBool;
    use std::sync::Arc;

    #[test]
    fn seconds_and_rounds_out_of_range_are_refused_before_anything_runs() {
        let o = JitterOptions {
            rates_hz: vec![1000.0],
            seconds: 0.1,
            rounds: 3,
            out: Some(PathBuf::from("/nonexistent/never-written")),
            no_rt: true,
            config: None,
            bin_dir: PathBuf::new(),
            stop: Arc::new(AtomicBool::new(false)),
            with_shadow: false,
            with_viewer: false,
            layouts: vec![],
        };
        let e = bench(&o, |_, _, _| panic!("nothing runs")).unwrap_err();
        assert_eq!(e.to_string(), "--seconds 0.1: allowed: 0.5 to 3600");
        assert_eq!(e.exit_code(), 2);
        let o = JitterOptions {
            seconds: 1.0,
            rounds: 0,
            ..o
        };
        let e = bench(&o, |_, _, _| panic!("nothing runs")).unwrap_err();
        assert_eq!(e.to_string(), "--rounds 0: allowed: 1 to 100");
    }
}
