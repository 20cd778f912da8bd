//! `flexhil robustness`: the robustness map. The sweep `config/sweeps/robustness.toml` runs
//! both shipped scenarios with the `rnn` law and its `pid` baseline under sensor noise, on a
//! rigid surface and on compliant walls of every stiffness and damping, with and without one
//! tick of extra loop delay; each cell of the map sets the two laws side by side — bounded or
//! not (the run's verdict), the force error band, the joint errors, and the worst ratio of
//! `rnn`'s figures to `pid`'s — in `robustness.md` (a table) and `robustness.png` (a picture).
#![deny(missing_docs)]

use crate::sweep::{PointResult, Sweep, SweepError};
use flexhil_scenario::figures::Figures;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// Which cells to run, by their conditions' names.
pub type Select = dyn Fn(&[String]) -> bool + Sync;

/// The largest ratio of a `rnn` figure to the `pid` baseline's that a cell may show (beyond
/// [`FORCE_SLACK_N`] and [`ANGLE_SLACK_RAD`]).
pub const MAX_RATIO: f64 = 2.0;
/// The force error `rnn` may show beyond [`MAX_RATIO`] × `pid`'s, N (a band of a few
/// hundredths of a newton is the force sensor's noise, not the law's).
pub const FORCE_SLACK_N: f64 = 0.02;
/// The joint errors `rnn` may show beyond [`MAX_RATIO`] × `pid`'s, rad.
pub const ANGLE_SLACK_RAD: f64 = 1e-5;

/// Why the map could not be made.
#[derive(Debug, thiserror::Error)]
pub enum MapError {
    /// The sweep spec or one of its points.
    #[error(transparent)]
    Sweep(#[from] SweepError),
    /// The spec is not a map: its last axis must be `controller.kind` with `rnn` then `pid`.
    #[error("{0}")]
    Shape(String),
    /// A file could not be written.
    #[error("{path}: {message}")]
    Write {
        /// The file.
        path: PathBuf,
        /// What failed.
        message: String,
    },
}

/// One law's run in a cell.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// The run's figures (with its verdict).
    pub figures: Figures,
    /// The plant flagged a numerical fault (non-finite, or out of its model's range).
    pub numerical_fault: bool,
}

impl Outcome {
    fn of(p: &PointResult) -> Self {
        Outcome {
            figures: p.figures,
            numerical_fault: p.numerical_fault,
        }
    }

    /// Neither a numerical fault nor beyond the scenario's `[limits]`.
    pub fn bounded(&self) -> bool {
        !self.numerical_fault && self.figures.limit_exceeded.is_none()
    }

    /// The largest `|f_d − f_n|` after the transient, N.
    pub fn force_error_n(&self) -> f64 {
        let [lo, hi] = self.figures.force_error_band_n;
        lo.abs().max(hi.abs())
    }

    /// `[force error, max |e1|, max |e2|]`.
    fn figures_of_merit(&self) -> [f64; 3] {
        [
            self.force_error_n(),
            self.figures.max_abs_e1_rad,
            self.figures.max_abs_e2_rad,
        ]
    }

    fn verdict(&self) -> String {
        if self.numerical_fault {
            "numerical fault".into()
        } else if let Some(x) = &self.figures.limit_exceeded {
            format!("diverged at {:.1} s", x.t_s)
        } else {
            "bounded".into()
        }
    }
}

/// One cell of the map: one set of conditions, both laws.
#[derive(Debug, Clone, PartialEq)]
pub struct Cell {
    /// The names of the conditions (every axis but the law), in the spec's order.
    pub conditions: Vec<String>,
    /// The `rnn` law.
    pub rnn: Outcome,
    /// The `pid` baseline.
    pub pid: Outcome,
}

impl Cell {
    /// The largest ratio of `rnn`'s force error, `|e1|` and `|e2|` to `pid`'s.
    pub fn worst_ratio(&self) -> f64 {
        let (r, p) = (self.rnn.figures_of_merit(), self.pid.figures_of_merit());
        (0..3)
            .map(|k| r[k] / p[k].max(1e-300))
            .fold(0.0f64, f64::max)
    }

    /// Where `pid` holds, `rnn` holds too and within [`MAX_RATIO`] of it (where `pid` does
    /// not, the shared structure of the law failed, not the learning: see [`Cell::judged`]).
    pub fn holds(&self) -> bool {
        !self.pid.bounded() || (self.rnn.bounded() && self.within_target())
    }

    /// Each of `rnn`'s figures at most [`MAX_RATIO`] × `pid`'s plus its slack
    /// ([`FORCE_SLACK_N`], [`ANGLE_SLACK_RAD`]).
    pub fn within_target(&self) -> bool {
        let (r, p) = (self.rnn.figures_of_merit(), self.pid.figures_of_merit());
        let slack = [FORCE_SLACK_N, ANGLE_SLACK_RAD, ANGLE_SLACK_RAD];
        (0..3).all(|k| r[k] <= MAX_RATIO * p[k] + slack[k])
    }

    /// The cell's verdict in words.
    pub fn judged(&self) -> &'static str {
        match (self.rnn.bounded(), self.pid.bounded()) {
            (false, false) => "both diverge",
            (true, false) => "holds (pid diverges)",
            (false, true) => "**rnn diverges**",
            (true, true) if self.within_target() => "holds",
            (true, true) => "**rnn beyond 2x pid**",
        }
    }
}

/// A finished map.
#[derive(Debug, Clone)]
pub struct Map {
    /// The titles of the condition axes (their keys where the spec gives none).
    pub axes: Vec<String>,
    /// The cells, in the spec's order.
    pub cells: Vec<Cell>,
}

/// The map's corner cells of `spec`: on each axis the first and the last value, and on an axis
/// of walls named `k/d` (stiffness / damping) the four corners of its k × d grid and every value
/// that is not a wall (`rigid`). The scenario axis (the first) is kept whole.
pub fn corners(spec: &Path) -> Result<impl Fn(&[String]) -> bool + Sync, MapError> {
    let sweep = Sweep::load(spec)?;
    let axes = &sweep.spec.axes[..sweep.spec.axes.len().saturating_sub(1)];
    let keep: Vec<Vec<String>> = axes
        .iter()
        .enumerate()
        .map(|(k, a)| {
            let names: Vec<String> = (0..a.values.len())
                .map(|v| match a.names.get(v) {
                    Some(n) => n.clone(),
                    None => a.values[v].to_string(),
                })
                .collect();
            if k == 0 {
                return names;
            }
            let walls: Vec<(f64, f64)> = names.iter().filter_map(|n| wall(n)).collect();
            if walls.is_empty() {
                return [names.first(), names.last()]
                    .into_iter()
                    .flatten()
                    .cloned()
                    .collect();
            }
            let ext = |f: fn(&(f64, f64)) -> f64| {
                let v: Vec<f64> = walls.iter().map(f).collect();
                [
                    v.iter().cloned().fold(f64::INFINITY, f64::min),
                    v.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
                ]
            };
            let (ks, ds) = (ext(|w| w.0), ext(|w| w.1));
            names
                .into_iter()
                .filter(|n| wall(n).is_none_or(|(k, d)| ks.contains(&k) && ds.contains(&d)))
                .collect()
        })
        .collect();
    Ok(move |c: &[String]| c.iter().zip(&keep).all(|(v, keep)| keep.contains(v)))
}

/// `(k, d)` of a wall's name `k/d`.
fn wall(name: &str) -> Option<(f64, f64)> {
    let (k, d) = name.split_once('/')?;
    Some((k.trim().parse().ok()?, d.trim().parse().ok()?))
}

/// The point indices of the spec's grid to run: `select(conditions)` for each cell.
fn points(sweep: &Sweep, select: &dyn Fn(&[String]) -> bool) -> Result<Vec<usize>, MapError> {
    let last = sweep.spec.axes.last();
    let laws: Vec<String> = last
        .map(|a| {
            a.values
                .iter()
                .map(|v| v.as_str().unwrap_or("").to_string())
                .collect()
        })
        .unwrap_or_default();
    if last.map(|a| a.key.as_str()) != Some("controller.kind") || laws != ["rnn", "pid"] {
        return Err(MapError::Shape(
            "a robustness map's last axis is key = \"controller.kind\", values = [\"rnn\", \"pid\"]"
                .into(),
        ));
    }
    Ok((0..sweep.count())
        .filter(|&i| {
            let names: Vec<String> = sweep.overrides(i).into_iter().map(|o| o.1).collect();
            select(&names[..names.len() - 1])
        })
        .collect())
}

/// Run the cells of `spec` that `select` keeps (by their conditions' names) on `jobs`
/// threads, their point folders under `work`.
pub fn run(
    spec: &Path,
    work: &Path,
    jobs: usize,
    select: &Select,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Map, MapError> {
    let sweep = Sweep::load(spec)?;
    let todo = points(&sweep, select)?;
    let results: Mutex<Vec<Option<PointResult>>> = Mutex::new(vec![None; todo.len()]);
    let first_error: Mutex<Option<SweepError>> = Mutex::new(None);
    let (next, done) = (AtomicUsize::new(0), AtomicUsize::new(0));
    std::thread::scope(|sc| {
        for _ in 0..jobs.clamp(1, todo.len().max(1)) {
            sc.spawn(|| loop {
                let k = next.fetch_add(1, Ordering::Relaxed);
                if k >= todo.len() || first_error.lock().map_or(true, |e| e.is_some()) {
                    return;
                }
                match sweep.run_point(todo[k], work) {
                    Ok(p) => {
                        if let Ok(mut r) = results.lock() {
                            r[k] = Some(p);
                        }
                        progress(done.fetch_add(1, Ordering::Relaxed) + 1, todo.len());
                    }
                    Err(e) => {
                        if let Ok(mut slot) = first_error.lock() {
                            slot.get_or_insert(e);
                        }
                        return;
                    }
                }
            });
        }
    });
    if let Some(e) = first_error.into_inner().ok().flatten() {
        return Err(e.into());
    }
    let results: Vec<PointResult> = results
        .into_inner()
        .unwrap_or_default()
        .into_iter()
        .flatten()
        .collect();
    let axes = sweep.spec.axes[..sweep.spec.axes.len() - 1]
        .iter()
        .map(|a| a.title.clone().unwrap_or_else(|| a.key.clone()))
        .collect();
    let mut cells = Vec::new();
    for pair in results.chunks(2) {
        if let [r, p] = pair {
            cells.push(Cell {
                conditions: r.overrides[..r.overrides.len() - 1]
                    .iter()
                    .map(|o| o.1.clone())
                    .collect(),
                rnn: Outcome::of(r),
                pid: Outcome::of(p),
            });
        }
    }
    Ok(Map { axes, cells })
}

/// The table's start and end markers in `robustness.md`.
pub const TABLE_MARKERS: [&str; 2] = ["<!-- table -->", "<!-- /table -->"];

impl Map {
    /// One Markdown row per cell (the table of `robustness.md`, without its header).
    pub fn rows(&self) -> Vec<String> {
        self.cells
            .iter()
            .map(|c| {
                // a diverged run's figures are not figures of merit (and not reproducible
                // digit for digit: the growth amplifies rounding)
                let law = |o: &Outcome| {
                    let [f, e1, e2] = o.figures_of_merit();
                    if o.bounded() {
                        format!("{} | {f:.2e} | {e1:.2e} | {e2:.2e}", o.verdict())
                    } else {
                        format!("{} | — | — | —", o.verdict())
                    }
                };
                let ratio = if c.rnn.bounded() && c.pid.bounded() {
                    format!("{:.2}", c.worst_ratio())
                } else {
                    "—".to_string()
                };
                format!(
                    "| {} | {} | {} | {ratio} | {} |",
                    c.conditions.join(" | "),
                    law(&c.rnn),
                    law(&c.pid),
                    c.judged()
                )
            })
            .collect()
    }

    /// The table with its header.
    pub fn table(&self) -> String {
        let conds: Vec<&str> = self.axes.iter().map(String::as_str).collect();
        let mut t = format!(
            "| {} | rnn | rnn max abs f_d - f_n (N) | rnn max abs e1 (rad) | rnn max abs e2 (rad) | pid | pid max abs f_d - f_n (N) | pid max abs e1 (rad) | pid max abs e2 (rad) | worst rnn/pid | cell |\n|{}\n",
            conds.join(" | "),
            "---|".repeat(conds.len() + 10)
        );
        for r in self.rows() {
            t.push_str(&r);
            t.push('\n');
        }
        t
    }

    /// Cells where `pid` holds and `rnn` does not, or goes beyond [`MAX_RATIO`] of it.
    pub fn failing(&self) -> Vec<&Cell> {
        self.cells.iter().filter(|c| !c.holds()).collect()
    }

    /// Write `robustness.md` and `robustness.png` into `out`; `command` is how to regenerate,
    /// `about` what the map's cells are ([`about`]).
    pub fn write(&self, out: &Path, command: &str, about: &str) -> Result<(), MapError> {
        let w = |path: PathBuf, message: String| MapError::Write { path, message };
        std::fs::create_dir_all(out).map_err(|e| w(out.to_path_buf(), e.to_string()))?;
        let n = self.cells.len();
        let bounded = self.cells.iter().filter(|c| c.rnn.bounded()).count();
        let pid_bounded = self.cells.iter().filter(|c| c.pid.bounded()).count();
        let worst = self
            .cells
            .iter()
            .filter(|c| c.pid.bounded())
            .map(Cell::worst_ratio)
            .fold(0.0f64, f64::max);
        let mut md = String::new();
        let _ = writeln!(
            md,
            "# Robustness map: the paper's law beside its PID baseline\n"
        );
        let _ = writeln!(md, "Regenerate: `{command}`. {about}\n");
        let _ = writeln!(md, "{JUDGED}\n");
        let _ = writeln!(
            md,
            "Of {n} cells, `rnn` is bounded in {bounded} and `pid` in {pid_bounded}; where `pid` is \
             bounded the worst ratio is {worst:.2}, and `rnn` fails (diverges, or goes beyond \
             {MAX_RATIO}x `pid` + {FORCE_SLACK_N} N / {ANGLE_SLACK_RAD:e} rad) in {} cells.\n",
            self.failing().len()
        );
        let _ = writeln!(md, "![the map](robustness.png)\n");
        let _ = writeln!(md, "{}", TABLE_MARKERS[0]);
        md.push_str(&self.table());
        let _ = writeln!(md, "{}", TABLE_MARKERS[1]);
        let path = out.join("robustness.md");
        std::fs::write(&path, md).map_err(|e| w(path.clone(), e.to_string()))?;
        picture::draw(self, out).map_err(|e| w(out.join("robustness.png"), e))
    }
}

pub mod about;
pub mod command;
mod picture;
pub mod random;

use about::JUDGED;
