//! `flexhil sweep SPEC`: a grid of scenario overrides (e.g. learning-rate fraction × case ×
//! force model) run offline, in parallel on every core, one run folder per point
//! (`point-0007/`), then a summary table of the figures of merit (`summary.csv`,
//! `summary.md`). Point `i` of a grid is fixed by the spec alone (the first axis varies
//! slowest), so `--index I` runs one point anywhere: the same sweep runs unchanged as an array
//! job of a batch scheduler (Slurm, Kubernetes Jobs) across machines, and [`collect`] merges
//! the folders they wrote. A point is deterministic: alone or in a sweep, the same figures
//! bit for bit. `docs/sweeps.md` has the spec format and a Slurm example.
#![deny(missing_docs)]

pub mod command;
pub mod scaling;

use flexhil_scenario::config::Scenario;
use flexhil_scenario::figures::Figures;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;

/// A sweep spec (TOML).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Spec {
    /// The base scenario, relative to the spec file (default: the built-in default).
    #[serde(default)]
    pub base: Option<String>,
    /// Simulated seconds per point.
    pub duration_s: f64,
    /// Write each point's recording (`run.mcap`: `flexhil report` then works on the point);
    /// default false (figures only).
    #[serde(default)]
    pub record: bool,
    /// The axes; the grid is their product.
    #[serde(rename = "axis")]
    pub axes: Vec<Axis>,
}

/// One axis of the grid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Axis {
    /// A dotted scenario key (`controller.rnn.learning_rate_fraction`), `file`: scenario
    /// files (relative to the spec) in place of the base, or `set`: each value a table of
    /// dotted keys set together (`{ "contact.model" = "compliant", "contact.stiffness_n_per_m"
    /// = 2e3 }`).
    pub key: String,
    /// The values, as TOML values (numbers, strings, booleans, arrays; tables for `set`).
    pub values: Vec<toml::Value>,
    /// Names of the values in the summary (default: the values themselves).
    #[serde(default)]
    pub names: Vec<String>,
    /// What the axis varies, for tables (default: its key).
    #[serde(default)]
    pub title: Option<String>,
}

/// Set the dotted `key` of `table` to `value`, making the tables on the way.
fn set_dotted(table: &mut toml::Table, key: &str, value: toml::Value) -> Result<(), String> {
    let mut t = table;
    let parts: Vec<&str> = key.split('.').collect();
    for p in &parts[..parts.len() - 1] {
        t = t
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(Default::default()))
            .as_table_mut()
            .ok_or_else(|| format!("axis {key}: {p} is not a table"))?;
    }
    t.insert(parts[parts.len() - 1].to_string(), value);
    Ok(())
}

/// Why a sweep could not run.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// The spec file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The spec is not a sweep spec.
    #[error("{path}: {message} (a sweep spec: duration_s = S, optional base = \"FILE\" and record = true, and [[axis]] tables of key = \"dotted.key\" or \"file\" and values = [...])")]
    Spec {
        /// The file.
        path: PathBuf,
        /// What was wrong.
        message: String,
    },
    /// A point's scenario is refused.
    #[error("point {index} ({overrides}): {source}")]
    Point {
        /// The point.
        index: usize,
        /// Its overrides.
        overrides: String,
        /// Why.
        source: Box<flexhil_scenario::config::ConfigError>,
    },
    /// `--index` is outside the grid.
    #[error("--index {index}: allowed: 0 to {last} (the grid has {count} points)")]
    Index {
        /// Asked.
        index: usize,
        /// Last valid.
        last: usize,
        /// Points.
        count: usize,
    },
    /// A point could not be simulated or written.
    #[error("point {index}: {message}")]
    Run {
        /// The point.
        index: usize,
        /// What failed.
        message: String,
    },
    /// A point's folder holds a run already (nothing was run or written over).
    #[error("point {index}: {dir} holds an earlier run: give another --out (a new folder), or remove {dir} to run the point there again")]
    UsedPoint {
        /// The point.
        index: usize,
        /// Its folder.
        dir: PathBuf,
    },
    /// The sweep's folder holds points of an earlier run (nothing was run or written over).
    #[error("{out} holds an earlier sweep ({point} has its run): give another --out (a new folder), or remove {out} to run the sweep there again")]
    UsedSweep {
        /// The sweep's folder.
        out: PathBuf,
        /// The first point folder found with a run.
        point: String,
    },
    /// Folders of different sweeps, or a point with two different results.
    #[error("collect: {0}")]
    Collect(String),
}

/// A loaded spec: its grid resolved against its folder.
#[derive(Debug, Clone)]
pub struct Sweep {
    /// The spec.
    pub spec: Spec,
    /// The spec's folder (base and files are relative to it).
    pub dir: PathBuf,
    /// The spec's text (copied into every output folder as `sweep.toml`).
    pub text: String,
}

/// What one point gave (`point.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PointResult {
    /// Its index.
    pub index: usize,
    /// Points in the grid.
    pub count: usize,
    /// A fingerprint of the spec (points of different sweeps are not merged).
    pub spec_fingerprint: String,
    /// `(key, value)` of each axis.
    pub overrides: Vec<(String, String)>,
    /// The figures of merit.
    pub figures: Figures,
    /// The plant's state went non-finite (the figures are not to be trusted).
    pub numerical_fault: bool,
}

fn fingerprint(text: &str) -> String {
    // FNV-1a, 64 bits: stable across machines and builds
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    format!("{h:016x}")
}

fn value_text(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

impl Sweep {
    /// Read a spec file.
    pub fn load(path: &Path) -> Result<Sweep, SweepError> {
        let text = std::fs::read_to_string(path).map_err(|source| SweepError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Sweep::from_text(text, path, dir)
    }

    /// A spec made in memory (`flexhil bench sweep`'s), its relative paths from `dir`.
    pub fn from_spec(spec: Spec, dir: &Path) -> Result<Sweep, SweepError> {
        let text = toml::to_string(&spec).map_err(|e| SweepError::Spec {
            path: dir.join("(spec)"),
            message: e.to_string(),
        })?;
        Sweep::from_text(text, &dir.join("(spec)"), dir.to_path_buf())
    }

    /// A spec's text checked (`path` names it in errors; relative paths from `dir`).
    fn from_text(text: String, path: &Path, dir: PathBuf) -> Result<Sweep, SweepError> {
        let bad = |message: String| SweepError::Spec {
            path: path.to_path_buf(),
            message,
        };
        let spec: Spec =
            toml::from_str(&text).map_err(|e| bad(e.to_string().trim().to_string()))?;
        if !(spec.duration_s.is_finite() && spec.duration_s > 0.0 && spec.duration_s <= 1e6) {
            return Err(bad(format!(
                "duration_s = {}: allowed: more than 0 and at most 1e6 s",
                spec.duration_s
            )));
        }
        if spec.axes.is_empty() {
            return Err(bad("no [[axis]]".into()));
        }
        for a in &spec.axes {
            if a.values.is_empty() {
                return Err(bad(format!("axis {}: no values", a.key)));
            }
            if !a.names.is_empty() && a.names.len() != a.values.len() {
                return Err(bad(format!(
                    "axis {}: {} names for {} values",
                    a.key,
                    a.names.len(),
                    a.values.len()
                )));
            }
            if a.key == "set" && a.values.iter().any(|v| !v.is_table()) {
                return Err(bad(
                    "axis set: every value must be a table of dotted keys".into()
                ));
            }
        }
        Ok(Sweep { spec, dir, text })
    }

    /// Points in the grid.
    pub fn count(&self) -> usize {
        self.spec.axes.iter().map(|a| a.values.len()).product()
    }

    /// The value index of each axis of point `i` (the first axis varies slowest).
    fn coords(&self, mut i: usize) -> Vec<usize> {
        let mut c = vec![0; self.spec.axes.len()];
        for (k, a) in self.spec.axes.iter().enumerate().rev() {
            c[k] = i % a.values.len();
            i /= a.values.len();
        }
        c
    }

    /// `(key, value)` of each axis at point `i`.
    pub fn overrides(&self, i: usize) -> Vec<(String, String)> {
        self.coords(i)
            .iter()
            .zip(&self.spec.axes)
            .map(|(&c, a)| {
                let v = match a.names.get(c) {
                    Some(n) => n.clone(),
                    None => value_text(&a.values[c]),
                };
                (a.key.clone(), v)
            })
            .collect()
    }

    /// The scenario of point `i`: the base (or the axis's file), its keys set, validated.
    pub fn scenario(&self, i: usize) -> Result<Scenario, SweepError> {
        let coords = self.coords(i);
        let describe = || {
            self.overrides(i)
                .iter()
                .map(|(k, v)| format!("{k} = {v}"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let point_err = |source| SweepError::Point {
            index: i,
            overrides: describe(),
            source: Box::new(source),
        };
        let mut file = self.spec.base.as_ref().map(|b| self.dir.join(b));
        for (&c, a) in coords.iter().zip(&self.spec.axes) {
            if a.key == "file" {
                file = Some(self.dir.join(value_text(&a.values[c])));
            }
        }
        let text = match &file {
            Some(f) => std::fs::read_to_string(f).map_err(|source| SweepError::Io {
                path: f.clone(),
                source,
            })?,
            None => flexhil_scenario::config::DEFAULT_TOML.to_string(),
        };
        let mut table: toml::Table = toml::from_str(&text).map_err(|e| SweepError::Spec {
            path: file.clone().unwrap_or_default(),
            message: e.to_string(),
        })?;
        let spec_err = |message: String| SweepError::Spec {
            path: self.dir.join("(spec)"),
            message,
        };
        for (&c, a) in coords.iter().zip(&self.spec.axes) {
            match (a.key.as_str(), &a.values[c]) {
                ("file", _) => {}
                ("set", toml::Value::Table(keys)) => {
                    for (k, v) in keys {
                        set_dotted(&mut table, k, v.clone()).map_err(spec_err)?;
                    }
                }
                (key, v) => set_dotted(&mut table, key, v.clone()).map_err(spec_err)?,
            }
        }
        let merged = toml::to_string(&table).expect("a table serialises");
        Scenario::from_toml_str(&merged, &format!("sweep point {i}")).map_err(point_err)
    }

    /// Run point `i` into `out/point-NNNN/` (refused if it holds a run).
    pub fn run_point(&self, i: usize, out: &Path) -> Result<PointResult, SweepError> {
        let count = self.count();
        if i >= count {
            return Err(SweepError::Index {
                index: i,
                last: count - 1,
                count,
            });
        }
        let s = self.scenario(i)?;
        let dir = out.join(point_dir(i));
        if dir.join(flexhil_runfolder::files::CONFIG).exists() {
            return Err(SweepError::UsedPoint { index: i, dir });
        }
        let err = |message: String| SweepError::Run { index: i, message };
        let (figures, fault) = if self.spec.record {
            let r = flexhil_sim::run_folder::write_offline(
                &s,
                self.spec.duration_s,
                &dir,
                None,
                |_, _| {},
            )
            .map_err(|e| err(e.to_string()))?;
            (r.figures, r.summary.numerical_fault_at_s.is_some())
        } else {
            std::fs::create_dir_all(&dir).map_err(|e| err(format!("{}: {e}", dir.display())))?;
            let cfg = dir.join(flexhil_runfolder::files::CONFIG);
            std::fs::write(&cfg, s.to_toml())
                .map_err(|e| err(format!("{}: {e}", cfg.display())))?;
            let run =
                flexhil_sim::measure(&s, self.spec.duration_s).map_err(|e| err(e.to_string()))?;
            write_json(&dir.join(flexhil_runfolder::files::FIGURES), &run.figures).map_err(err)?;
            write_json(
                &dir.join(flexhil_runfolder::files::SIM_SUMMARY),
                &run.summary,
            )
            .map_err(err)?;
            (run.figures, run.summary.numerical_fault_at_s.is_some())
        };
        let p = PointResult {
            index: i,
            count,
            spec_fingerprint: fingerprint(&self.text),
            overrides: self.overrides(i),
            figures,
            numerical_fault: fault,
        };
        write_json(&dir.join(flexhil_runfolder::files::POINT), &p).map_err(err)?;
        Ok(p)
    }

    /// Run every point on `jobs` threads into `out`, then [`collect`] it; `progress(done,
    /// total)` after each point; stops early (unfinished points left) when `stop` is set.
    pub fn run_all(
        &self,
        out: &Path,
        jobs: usize,
        stop: &AtomicBool,
        progress: impl Fn(usize, usize) + Sync,
    ) -> Result<Collected, SweepError> {
        let count = self.count();
        // refused before anything runs: an earlier sweep's points are never mixed with these
        if let Some(i) = (0..count).find(|&i| {
            out.join(point_dir(i))
                .join(flexhil_runfolder::files::CONFIG)
                .exists()
        }) {
            return Err(SweepError::UsedSweep {
                out: out.to_path_buf(),
                point: point_dir(i),
            });
        }
        self.write_spec(out)?;
        let next = AtomicUsize::new(0);
        let done = AtomicUsize::new(0);
        let first_error: Mutex<Option<SweepError>> = Mutex::new(None);
        std::thread::scope(|sc| {
            for _ in 0..jobs.clamp(1, count) {
                sc.spawn(|| loop {
                    if stop.load(Ordering::Relaxed)
                        || first_error.lock().map(|e| e.is_some()).unwrap_or(true)
                    {
                        return;
                    }
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    if i >= count {
                        return;
                    }
                    if let Err(e) = self.run_point(i, out) {
                        if let Ok(mut slot) = first_error.lock() {
                            slot.get_or_insert(e);
                        }
                        return;
                    }
                    progress(done.fetch_add(1, Ordering::Relaxed) + 1, count);
                });
            }
        });
        if let Some(e) = first_error.into_inner().ok().flatten() {
            return Err(e);
        }
        collect(out, &[out.to_path_buf()])
    }

    /// Copy the spec into `out/sweep.toml` (collect compares it).
    pub fn write_spec(&self, out: &Path) -> Result<(), SweepError> {
        std::fs::create_dir_all(out).map_err(|source| SweepError::Io {
            path: out.to_path_buf(),
            source,
        })?;
        let p = out.join("sweep.toml");
        std::fs::write(&p, &self.text).map_err(|source| SweepError::Io { path: p, source })
    }
}

/// `point-0007`.
pub fn point_dir(i: usize) -> String {
    format!("point-{i:04}")
}

fn write_json<T: Serialize>(path: &Path, v: &T) -> Result<(), String> {
    let text = serde_json::to_string_pretty(&flexhil_runfolder::recording::Finite(v))
        .map_err(|e| e.to_string())?;
    std::fs::write(path, text).map_err(|e| format!("{}: {e}", path.display()))
}

/// A merged sweep.
#[derive(Debug, Clone)]
pub struct Collected {
    /// Every point found, by index.
    pub points: Vec<PointResult>,
    /// Points of the grid not found.
    pub missing: Vec<usize>,
    /// `summary.csv`.
    pub csv: PathBuf,
    /// `summary.md`.
    pub markdown: PathBuf,
}

fn copy_dir(from: &Path, to: &Path) -> std::io::Result<()> {
    std::fs::create_dir_all(to)?;
    for e in std::fs::read_dir(from)? {
        let e = e?;
        if e.file_type()?.is_file() {
            std::fs::copy(e.path(), to.join(e.file_name()))?;
        }
    }
    Ok(())
}

/// Merge the point folders of `sources` (each a folder a sweep or `--index` runs wrote) into
/// `out`, and write its summary; a point found twice must have the same figures, and every
/// point must come from the same spec.
pub fn collect(out: &Path, sources: &[PathBuf]) -> Result<Collected, SweepError> {
    std::fs::create_dir_all(out).map_err(io_at(out))?;
    let mut found = Found::default();
    for src in sources {
        for d in point_dirs(src)? {
            if let Some(p) = read_point(&d)? {
                found.add(p, d, out)?;
            }
        }
        let spec = src.join("sweep.toml");
        if spec.exists() && src != out {
            let _ = std::fs::copy(&spec, out.join("sweep.toml"));
        }
    }
    let points: Vec<PointResult> = found.0.into_values().map(|(p, _)| p).collect();
    let count = points.first().map(|p| p.count).unwrap_or(0);
    let missing: Vec<usize> = (0..count)
        .filter(|i| points.binary_search_by_key(i, |p| p.index).is_err())
        .collect();
    let (csv, md) = summary(&points, count, &missing);
    let csv_path = out.join("summary.csv");
    std::fs::write(&csv_path, csv).map_err(io_at(&csv_path))?;
    let md_path = out.join("summary.md");
    std::fs::write(&md_path, md).map_err(io_at(&md_path))?;
    Ok(Collected {
        points,
        missing,
        csv: csv_path,
        markdown: md_path,
    })
}

/// The error of an I/O operation on `path`.
fn io_at(path: &Path) -> impl FnOnce(std::io::Error) -> SweepError {
    let path = path.to_path_buf();
    move |source| SweepError::Io { path, source }
}

/// The point folders (`point-*`) under `src`, sorted.
fn point_dirs(src: &Path) -> Result<Vec<PathBuf>, SweepError> {
    let entries = std::fs::read_dir(src).map_err(io_at(src))?;
    let mut dirs: Vec<PathBuf> = entries
        .flatten()
        .map(|e| e.path())
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with("point-"))
        })
        .collect();
    dirs.sort();
    Ok(dirs)
}

/// The result of the point in folder `d`; `None` if it has none yet (a point still running,
/// or killed: it counts as missing).
fn read_point(d: &Path) -> Result<Option<PointResult>, SweepError> {
    let pj = d.join(flexhil_runfolder::files::POINT);
    let Ok(text) = std::fs::read_to_string(&pj) else {
        return Ok(None);
    };
    let v: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| SweepError::Collect(format!("{}: {e}", pj.display())))?;
    let p: PointResult = flexhil_runfolder::recording::decode(&v)
        .map_err(|e| SweepError::Collect(format!("{}: {e}", pj.display())))?;
    Ok(Some(p))
}

/// The points collected so far, by index, each with the folder it was found in.
#[derive(Default)]
struct Found(std::collections::BTreeMap<usize, (PointResult, PathBuf)>);

impl Found {
    /// Add the point `p` found in `d`, copied into `out` the first time its index is seen;
    /// refused if it is of another sweep, or if its figures differ from the same point's
    /// found elsewhere.
    fn add(&mut self, p: PointResult, d: PathBuf, out: &Path) -> Result<(), SweepError> {
        if let Some((q, _)) = self.0.values().next() {
            if q.spec_fingerprint != p.spec_fingerprint || q.count != p.count {
                return Err(SweepError::Collect(format!(
                    "{} is a point of another sweep (spec {} of {} points, not {} of {})",
                    d.display(),
                    p.spec_fingerprint,
                    p.count,
                    q.spec_fingerprint,
                    q.count
                )));
            }
        }
        let figures = |x: &PointResult| {
            serde_json::to_string(&flexhil_runfolder::recording::Finite(&x.figures)).ok()
        };
        match self.0.get(&p.index) {
            Some((q, other)) if figures(q) != figures(&p) => Err(SweepError::Collect(format!(
                "point {} differs between {} and {}: not the same build or machine arithmetic",
                p.index,
                other.display(),
                d.display()
            ))),
            Some(_) => Ok(()),
            None => {
                let dest = out.join(point_dir(p.index));
                if dest != d {
                    copy_dir(&d, &dest).map_err(io_at(&dest))?;
                }
                self.0.insert(p.index, (p, d));
                Ok(())
            }
        }
    }
}

/// The summary's columns after the index and the overridden keys.
const FIGURE_COLUMNS: [&str; 10] = [
    "max_abs_e1_rad",
    "max_abs_e2_rad",
    "force_error_min_n",
    "force_error_max_n",
    "force_overshoot_n",
    "max_abs_tip_deflection_m",
    "max_abs_tip_deflection_all_m",
    "min_contact_force_n",
    "numerical_fault",
    "limit_exceeded_at_s",
];

/// A point's figures in the summary's order (its first eight columns after the keys), SI.
fn figure_values(f: &Figures) -> [f64; 8] {
    [
        f.max_abs_e1_rad,
        f.max_abs_e2_rad,
        f.force_error_band_n[0],
        f.force_error_band_n[1],
        f.force_overshoot_n,
        f.max_abs_tip_deflection_m,
        f.max_abs_tip_deflection_all_m,
        f.min_contact_force_n,
    ]
}

/// A point's row of the summary: its index, its overrides, its figures (every digit), the
/// fault, when it went beyond the scenario's `[limits]`.
fn summary_row(p: &PointResult) -> Vec<String> {
    let f = &p.figures;
    let mut r = vec![p.index.to_string()];
    r.extend(p.overrides.iter().map(|o| o.1.clone()));
    r.extend(figure_values(f).iter().map(|x| format!("{x:e}")));
    r.push(p.numerical_fault.to_string());
    // beyond the scenario's [limits]: the figures are not figures of merit
    r.push(
        f.limit_exceeded
            .map_or(String::new(), |x| format!("{:.3}", x.t_s)),
    );
    r
}

/// `summary.csv` and `summary.md` of the points of a grid of `count`, `missing` said.
fn summary(points: &[PointResult], count: usize, missing: &[usize]) -> (String, String) {
    let keys: Vec<String> = points
        .first()
        .map(|p| p.overrides.iter().map(|o| o.0.clone()).collect())
        .unwrap_or_default();
    let mut header = vec!["index".to_string()];
    header.extend(keys.iter().cloned());
    header.extend(FIGURE_COLUMNS.iter().map(|s| s.to_string()));
    let mut csv = header.join(",") + "\n";
    for p in points {
        let r = summary_row(p);
        // a value with a comma (an array) is quoted
        let quoted: Vec<String> = r
            .iter()
            .map(|x| {
                if x.contains(',') {
                    format!("\"{x}\"")
                } else {
                    x.clone()
                }
            })
            .collect();
        csv.push_str(&quoted.join(","));
        csv.push('\n');
    }
    (csv, summary_md(points, count, missing, &keys))
}

/// The summary's columns for reading: each figure's words, its unit and its factor from SI.
const FIGURE_WORDS: [(&str, &str, f64); 8] = [
    ("max abs e1", "µrad", 1e6),
    ("max abs e2", "µrad", 1e6),
    ("force error f_d − f_n, min", "mN", 1e3),
    ("force error f_d − f_n, max", "mN", 1e3),
    ("force overshoot max(f_n − f_d)", "mN", 1e3),
    ("max abs w_E", "µm", 1e6),
    ("max abs w_E, whole run", "µm", 1e6),
    ("min f_n, whole run", "N", 1.0),
];

/// A figure in fixed point, four significant digits (`0.2910`, `42.50`, `12500`); `–` for
/// none (a run too short for its window).
fn fixed(x: f64) -> String {
    if !x.is_finite() {
        return "–".into();
    }
    if x == 0.0 {
        return "0".into();
    }
    let d = (3 - x.abs().log10().floor() as i32).clamp(0, 12) as usize;
    format!("{x:.d$}")
}

/// `summary.md`: the points' table in words, each figure in fixed point in its unit (the CSV
/// keeps the keys and every digit).
fn summary_md(points: &[PointResult], count: usize, missing: &[usize], keys: &[String]) -> String {
    let from = points.first().map_or(1.0, |p| p.figures.from_s);
    let mut header = vec!["point".to_string()];
    header.extend(keys.iter().cloned());
    header.extend(FIGURE_WORDS.iter().map(|(w, u, _)| format!("{w} ({u})")));
    header.extend(["numerical fault".into(), "beyond the limits at (s)".into()]);
    let mut md = format!(
        "# Sweep summary\n\n{} of {} points{}. The errors and the force band are taken from t = {} s on, the rest over the whole run; `summary.csv` has every digit, in SI units.\n\n| {} |\n|{}\n",
        points.len(),
        count,
        if missing.is_empty() {
            String::new()
        } else {
            let names: Vec<String> = missing.iter().map(|i| i.to_string()).collect();
            format!("; missing: points {}", names.join(", "))
        },
        crate::secs(from),
        header.join(" | "),
        "---|".repeat(header.len())
    );
    for p in points {
        let f = &p.figures;
        let values = figure_values(f);
        let mut row = vec![p.index.to_string()];
        row.extend(p.overrides.iter().map(|o| o.1.clone()));
        row.extend(
            values
                .iter()
                .zip(FIGURE_WORDS)
                .map(|(v, (_, _, k))| fixed(v * k)),
        );
        row.push(if p.numerical_fault { "yes" } else { "no" }.into());
        row.push(
            f.limit_exceeded
                .map_or("no".into(), |x| format!("{:.3}", x.t_s)),
        );
        let _ = writeln!(md, "| {} |", row.join(" | "));
    }
    md
}
