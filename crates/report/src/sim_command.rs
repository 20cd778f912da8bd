//! `flexhil sim`: the scenario offline, into a run folder (`--out`, [`flexhil_sim::run_folder::write_offline`])
//! or not (the summary, the figures and `--csv`: [`flexhil_sim::offline`]), and the verdict of
//! either.

use flexhil_runfolder::{files, RunFolderError};
use flexhil_scenario::config::{ConfigError, Scenario};
use flexhil_sim::offline::{OfflineError, OfflineOptions, RunFault};
use flexhil_sim::run_folder::WriteOfflineError;
use std::path::{Path, PathBuf};

/// `flexhil sim`'s flags.
#[derive(Debug, Clone, Default)]
pub struct SimRequest {
    /// `--config` (default: `config/default.toml`).
    pub config: Option<PathBuf>,
    /// `--duration`, s (default: the scenario's `run.duration_s`).
    pub duration_s: Option<f64>,
    /// `--csv`.
    pub csv: Option<PathBuf>,
    /// `--out`: a run folder.
    pub out: Option<PathBuf>,
    /// `--load-weights`.
    pub load_weights: Option<PathBuf>,
    /// `--save-weights`.
    pub save_weights: Option<PathBuf>,
    /// `--set-at T:KEY=VALUE`, each as written: a live parameter change at `T` s.
    pub set_at: Vec<String>,
}

/// Why `flexhil sim` could not run.
#[derive(Debug, thiserror::Error)]
pub enum SimCommandError {
    /// The scenario was refused (exit code 2).
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// `--duration` is not a run length (exit code 2).
    #[error(transparent)]
    Duration(#[from] flexhil_rt::BadRunLength),
    /// A `--set-at` is refused (exit code 2).
    #[error("--set-at {given}: {why}")]
    SetAt {
        /// As written.
        given: String,
        /// Why, with what is allowed.
        why: String,
    },
    /// The run folder could not be written (exit code 2 if it holds a run, else 1).
    #[error(transparent)]
    Folder(#[from] RunFolderError),
    /// The offline run into its folder failed (exit code 2 if the folder holds a run, else 1).
    #[error(transparent)]
    Written(#[from] flexhil_sim::run_folder::WriteOfflineError),
    /// The run without a folder failed (exit code 1).
    #[error(transparent)]
    Offline(#[from] OfflineError),
    /// `--save-weights` could not be written (exit code 1).
    #[error("writing {path}: {source}")]
    SaveWeights {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
}

impl SimCommandError {
    /// 2 for bad input (the scenario, `--duration`, a used `--out`), 1 otherwise.
    pub fn exit_code(&self) -> u8 {
        match self {
            SimCommandError::Config(_)
            | SimCommandError::Duration(_)
            | SimCommandError::SetAt { .. }
            | SimCommandError::Folder(RunFolderError::Used { .. })
            | SimCommandError::Written(WriteOfflineError::Folder(RunFolderError::Used {
                ..
            })) => 2,
            _ => 1,
        }
    }
}

/// What `flexhil sim` ran.
#[derive(Debug, Clone)]
pub enum SimOutcome {
    /// Into the run folder `dir`.
    Folder {
        /// The run.
        run: flexhil_sim::run_folder::OfflineRun,
        /// Its folder.
        dir: PathBuf,
    },
    /// Without a folder; the live changes made, in words.
    Offline(flexhil_sim::offline::OfflineRun, Vec<String>),
}

impl std::fmt::Display for SimOutcome {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SimOutcome::Folder { run, dir } => write!(
                f,
                "{}\n{}\nrun folder {}",
                run.summary,
                run.figures,
                dir.display()
            ),
            SimOutcome::Offline(run, changes) => {
                if !changes.is_empty() {
                    writeln!(f, "live parameters:")?;
                    for l in changes {
                        writeln!(f, "  {l}")?;
                    }
                }
                write!(f, "{run}")
            }
        }
    }
}

impl flexhil_rt::Outcome for SimOutcome {
    /// 0, or the fault's code (3) if the run is no figure of merit.
    fn exit_code(&self) -> u8 {
        self.verdict().map_or_else(|f| f.exit_code(), |()| 0)
    }

    /// The run on stdout; its fault, if any, on stderr.
    fn print(
        &self,
        stdout: &mut dyn std::io::Write,
        stderr: &mut dyn std::io::Write,
    ) -> std::io::Result<()> {
        writeln!(stdout, "{self}")?;
        match self.verdict() {
            Err(fault) => writeln!(stderr, "error: {fault}"),
            Ok(()) => Ok(()),
        }
    }
}

impl SimOutcome {
    /// The run's verdict: a fault (exit code 3) if it is no figure of merit.
    pub fn verdict(&self) -> Result<(), RunFault> {
        match self {
            SimOutcome::Folder { run, .. } => {
                flexhil_sim::offline::verdict(&run.summary, &run.figures)
            }
            SimOutcome::Offline(run, _) => run.verdict(),
        }
    }
}

/// Run `flexhil sim` as `r` says; `progress(done, total)` (ticks) as the run folder is
/// written.
pub fn sim(r: &SimRequest, progress: impl FnMut(u64, u64)) -> Result<SimOutcome, SimCommandError> {
    let s = Scenario::load_or_default(r.config.as_deref())?;
    let duration_s = match r.duration_s {
        Some(d) => flexhil_rt::check_run_s("--duration", d)?,
        None => s.run.duration_s,
    };
    let (changes, words) = live_changes(&s, duration_s, &r.set_at)?;
    let Some(dir) = &r.out else {
        let o = OfflineOptions {
            scenario: &s,
            duration_s,
            csv: r.csv.as_deref(),
            load_weights: r.load_weights.as_deref(),
            save_weights: r.save_weights.as_deref(),
            changes: &changes,
        };
        return Ok(SimOutcome::Offline(flexhil_sim::offline::run(&o)?, words));
    };
    let run = flexhil_sim::run_folder::write_offline(
        &s,
        duration_s,
        dir,
        r.load_weights.as_deref(),
        progress,
    )?;
    if let Some(p) = &r.save_weights {
        copy_weights(&dir.join(files::WEIGHTS), p)?;
    }
    Ok(SimOutcome::Folder {
        run,
        dir: dir.clone(),
    })
}

/// `--save-weights` beside `--out`: the folder's weights copied there.
fn copy_weights(from: &Path, to: &Path) -> Result<(), SimCommandError> {
    std::fs::copy(from, to)
        .map(|_| ())
        .map_err(|source| SimCommandError::SaveWeights {
            path: to.to_path_buf(),
            source,
        })
}

/// The `--set-at T:KEY=VALUE` changes, checked in time order as the live view checks a
/// viewer's (`flexhil_scenario::config::live`, each against the scenario as changed before
/// it), each at the tick `T` falls on; and each in words, as `flexhil run`'s summary says it.
pub fn live_changes(
    s: &Scenario,
    duration_s: f64,
    set_at: &[String],
) -> Result<(Vec<flexhil_sim::LiveChange>, Vec<String>), SimCommandError> {
    let period_s = s.timing.control_period_s;
    let mut parsed = Vec::new();
    for given in set_at {
        let bad = |why: String| SimCommandError::SetAt {
            given: given.clone(),
            why,
        };
        let form = || {
            format!(
                "allowed: T:KEY=VALUE, T in s from 0 to the run's {duration_s} s, KEY one of {}",
                flexhil_scenario::config::live::names()
            )
        };
        let (t, rest) = given.split_once(':').ok_or_else(|| bad(form()))?;
        let (key, v) = rest.split_once('=').ok_or_else(|| bad(form()))?;
        let t: f64 = t.trim().parse().map_err(|_| bad(form()))?;
        let v: f64 = v.trim().parse().map_err(|_| bad(form()))?;
        if !(0.0..=duration_s).contains(&t) {
            return Err(bad(form()));
        }
        let p = flexhil_wire::parameter::of_key(key.trim()).ok_or_else(|| bad(form()))?;
        parsed.push(((t / period_s).round() as u64, p, v, given));
    }
    parsed.sort_by_key(|c| c.0);
    let (mut now, mut changes, mut words) = (s.clone(), Vec::new(), Vec::new());
    for (tick, p, value, given) in parsed {
        now = flexhil_scenario::config::live::set(&now, p, value).map_err(|e| {
            SimCommandError::SetAt {
                given: given.clone(),
                why: e.to_string(),
            }
        })?;
        let v = match p.unit {
            "" => format!("{value}"),
            u => format!("{value} {u}"),
        };
        let t_s = tick as f64 * period_s;
        words.push(format!("at {t_s:.3} s {} was set to {v}", p.words));
        changes.push(flexhil_sim::LiveChange {
            tick,
            code: p.code,
            value,
        });
    }
    Ok((changes, words))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn set_at_takes_a_change_at_its_tick_and_refuses_what_the_live_view_refuses() {
        let s = Scenario::default();
        let given = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>();
        let (c, w) = live_changes(
            &s,
            5.0,
            &given(&[
                "3:controller.hybrid.kp_n_m_per_rad=150",
                "2.5:reference.force_n=12",
            ]),
        )
        .unwrap();
        assert_eq!((c[0].tick, c[0].code, c[0].value), (2500, 6, 12.0));
        assert_eq!(c[1].tick, 3000);
        assert_eq!(w[0], "at 2.500 s the force set-point was set to 12 N");
        let why = |v: &str| live_changes(&s, 5.0, &given(&[v])).unwrap_err().to_string();
        assert_eq!(
            why("1:reference.force_n=-5"),
            "--set-at 1:reference.force_n=-5: reference.force_n = -5.0: allowed: a finite number >= 0"
        );
        assert!(why("9:reference.force_n=5").contains("from 0 to the run's 5 s"));
        assert!(why("1:kp=5").contains("KEY one of controller.hybrid.kp_n_m_per_rad"));
        assert!(why("nonsense").contains("allowed: T:KEY=VALUE"));
    }
}
