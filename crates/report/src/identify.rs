//! `flexhil identify RUN_DIR --param KEY …`: the chosen plant parameters estimated from a
//! recording by minimising the shadow plant's residual.
//!
//! The recorded sensor samples and the commands that answered them are replayed through the
//! shadow ([`flexhil_shadow::replay`]) with trial parameters; every residual of every
//! horizon (measured − predicted, each field weighed by its RMS at the starting parameters,
//! so that angles, rates, deflection and forces count alike) is one entry of a least-squares
//! problem, solved by Levenberg–Marquardt (the `levenberg-marquardt` crate; the Jacobian by
//! central differences of the replay). The uncertainty is the horizon-clustered sandwich
//! covariance at the solution (see `estimates`): the residuals within a horizon are
//! correlated (they share its starting state's error), horizons nearly independent.
#![deny(missing_docs)]

mod params;

use flexhil_scenario::config::Scenario;
use flexhil_shadow::{replay, Field, ShadowOptions, ShadowSummary};
use flexhil_wire::SensorSample;
use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra_lm::{storage::Owned, DMatrix, DVector, Dyn};
pub use params::{Param, PARAMS};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Why identification could not be done.
#[derive(Debug, thiserror::Error)]
pub enum IdentifyError {
    /// The run folder could not be read (exit code 2).
    #[error(transparent)]
    Run(#[from] flexhil_runfolder::RunFolderError),
    /// A parameter name is not one of [`PARAMS`] (exit code 2).
    #[error("--param {0}: allowed: {allowed}", allowed = params::allowed())]
    UnknownParam(String),
    /// No parameter was asked for (exit code 2).
    #[error("no --param given: allowed: {}", params::allowed())]
    NoParams,
    /// `--horizon` out of range (exit code 2).
    #[error(
        "--horizon {0}: allowed: one control period to {max} s",
        max = flexhil_scenario::config::limits::MAX_HORIZON_S
    )]
    Horizon(f64),
    /// The recording has nothing to compare (exit code 2).
    #[error("{0}: no active sensor samples with their commands to predict")]
    NothingToFit(PathBuf),
    /// The model at the starting parameters cannot be built.
    #[error("building the model: {0}")]
    Plant(#[from] flexhil_plant::PlantError),
    /// The solver stopped without a result.
    #[error("the solver stopped: {0}")]
    Solver(String),
    /// The scenario with the estimates could not be written.
    #[error("writing {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
}

impl IdentifyError {
    /// 2 for bad input, 1 otherwise.
    pub fn exit_code(&self) -> u8 {
        match self {
            IdentifyError::Run(_)
            | IdentifyError::UnknownParam(_)
            | IdentifyError::NoParams
            | IdentifyError::Horizon(_)
            | IdentifyError::NothingToFit(_) => 2,
            _ => 1,
        }
    }
}

/// What to identify.
#[derive(Debug, Clone)]
pub struct IdentifyOptions {
    /// The run folder.
    pub run_dir: PathBuf,
    /// Parameter names ([`PARAMS`], or their short names).
    pub params: Vec<String>,
    /// The horizon, s (`None`: the recording's `shadow.horizon_s`).
    pub horizon_s: Option<f64>,
    /// Where to write the scenario with the estimates (`None`: `RUN_DIR/identified.toml`).
    pub out: Option<PathBuf>,
}

/// One estimated parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct Estimate {
    /// Its scenario key.
    pub key: &'static str,
    /// Its unit.
    pub unit: &'static str,
    /// The recording's value, the start.
    pub start: f64,
    /// The estimate.
    pub estimate: f64,
    /// Its standard error (`s²·(JᵀJ)⁻¹`).
    pub std_error: f64,
}

/// The result.
#[derive(Debug, Clone)]
pub struct Identified {
    /// The run folder.
    pub run_dir: PathBuf,
    /// Per parameter.
    pub estimates: Vec<Estimate>,
    /// The residuals at the start.
    pub before: ShadowSummary,
    /// The residuals at the estimates.
    pub after: ShadowSummary,
    /// Weighted sum of squares at the start and at the estimates.
    pub cost: [f64; 2],
    /// Replays of the recording the solver asked for.
    pub evaluations: usize,
    /// Why it stopped.
    pub termination: String,
    /// The scenario with the estimates, and where it was written.
    pub scenario: (Scenario, PathBuf),
}

/// The recording, ready to be replayed.
struct Data {
    base: Scenario,
    opts: ShadowOptions,
    sensor: Vec<SensorSample>,
    answers: HashMap<u64, [f64; 2]>,
    params: Vec<&'static Param>,
    /// Per field, the weight (1 / starting RMS); 0 for a field not compared.
    weight: [f64; 7],
    /// Residual entries per replay.
    m: usize,
    /// The horizon of each residual entry (entries of one horizon are correlated: they share
    /// its starting state's error).
    horizon_of: Vec<u32>,
    /// Per horizon, its entries `start..end` and an orthonormal basis of how they follow the
    /// horizon's starting state (projected out of the residual: [`Data::start_state_basis`]).
    start_basis: Vec<(usize, usize, DMatrix<f64>)>,
    /// The modal state each horizon starts from, from the replay at the starting parameters
    /// ([`replay::replay_anchored`]).
    modal_track: Vec<[f64; 8]>,
    /// Modes of the model.
    n_modes: usize,
}

impl Data {
    fn scenario(&self, p: &[f64]) -> Scenario {
        let mut s = self.base.clone();
        for (q, v) in self.params.iter().zip(p) {
            (q.set)(&mut s, v.max(q.min));
        }
        s
    }

    /// The replay at `p`: its weighted residuals with each horizon's starting-state
    /// directions projected out, and its summary.
    fn residuals(&self, p: &[f64]) -> Option<(DVector<f64>, ShadowSummary)> {
        let (mut r, summary) = self.raw_residuals(p, [0.0; 5], [0.0; 8])?;
        for (a, b, q) in &self.start_basis {
            let mut seg = r.rows_mut(*a, b - a);
            let c = q.transpose() * &seg;
            seg -= q * c;
        }
        Some((r, summary))
    }

    /// The replay at `p` with every anchor shifted by `shift`: its weighted residuals, and
    /// its summary.
    fn raw_residuals(
        &self,
        p: &[f64],
        shift: [f64; 5],
        modal_shift: [f64; 8],
    ) -> Option<(DVector<f64>, ShadowSummary)> {
        let s = self.scenario(p);
        let modal = replay::ModalTrack {
            track: &self.modal_track,
            shift: modal_shift,
        };
        let (sh, out, _) = replay::replay_anchored(
            &s,
            self.opts,
            &self.sensor,
            &self.answers,
            shift,
            Some(modal),
        )
        .ok()?;
        let mut r = Vec::with_capacity(self.m);
        for x in &out {
            for (f, w) in Field::ALL.iter().zip(&self.weight) {
                if *w > 0.0 {
                    r.push(f.residual(x) * w);
                }
            }
        }
        let ok = r.len() == self.m && r.iter().all(|x| x.is_finite());
        let horizon_s = self.opts.horizon_ticks as f64 * s.timing.control_period_s;
        ok.then(|| (DVector::from_vec(r), sh.summary(horizon_s)))
    }

    /// The modal track and the starting-state basis again, at `p`.
    fn retrack(&mut self, p: &[f64]) -> Option<()> {
        let (_, _, track) = replay::replay_anchored(
            &self.scenario(p),
            self.opts,
            &self.sensor,
            &self.answers,
            [0.0; 5],
            None,
        )
        .ok()?;
        self.modal_track = track;
        self.start_basis.clear();
        self.start_state_basis(p)
    }

    /// Each horizon's residuals against a shift of its start `[θ1, θ2, θ̇1, θ̇2, w_E]` by
    /// central differences at `p0` (every anchor at once: a horizon's residuals follow its
    /// own start), as an orthonormal basis per horizon (singular vectors above 1e-8 of the
    /// largest: on a rigid surface the shifts off it are projected away, rank 2–3).
    ///
    /// Why: each horizon starts from the measured, noisy state. Its error propagates along
    /// the horizon by the model's own dynamics, so a fit of the masses to the raw residuals
    /// also tunes how fast that error grows (an errors-in-variables bias: a tip mass 30 % low
    /// with a 1e-3 rad/s rate noise). Removing the residual's component that a change of the
    /// start explains is the starting state estimated with the parameters (variable
    /// projection, to first order), without a nuisance parameter per horizon in the solver.
    fn start_state_basis(&mut self, p0: &[f64]) -> Option<()> {
        let mut cols = Vec::with_capacity(13);
        for (k, h) in [1e-6, 1e-6, 1e-5, 1e-5, 1e-7].iter().enumerate() {
            if k == 4 && !self.opts.deflection_measured {
                break;
            }
            let mut d = [0.0; 5];
            d[k] = *h;
            let plus = self.raw_residuals(p0, d, [0.0; 8])?.0;
            d[k] = -h;
            let minus = self.raw_residuals(p0, d, [0.0; 8])?.0;
            cols.push((plus - minus) / (2.0 * h));
        }
        // the unmeasured modal state: every modal rate, and every modal coordinate but the
        // share of the measured w_E (a shift of q_k taken from q_1)
        let w_measured = self.opts.deflection_measured;
        for k in (0..8).filter(|&k| {
            (k < self.n_modes && !(k == 0 && w_measured)) || (4..4 + self.n_modes).contains(&k)
        }) {
            let h = if k < 4 { 1e-7 } else { 1e-5 };
            let mut d = [0.0; 8];
            d[k] = h;
            if k < 4 && w_measured {
                d[0] = -h;
            }
            let plus = self.raw_residuals(p0, [0.0; 5], d)?.0;
            let minus = self.raw_residuals(p0, [0.0; 5], d.map(|x| -x))?.0;
            cols.push((plus - minus) / (2.0 * h));
        }
        let mut a = 0;
        while a < self.m {
            let mut b = a;
            while b < self.m && self.horizon_of[b] == self.horizon_of[a] {
                b += 1;
            }
            let s = DMatrix::from_fn(b - a, cols.len(), |i, j| cols[j][a + i]);
            self.start_basis.push((a, b, orthonormal_columns(s)));
            a = b;
        }
        Some(())
    }
}

/// The left singular vectors of `s` above 1e-8 of its largest singular value.
fn orthonormal_columns(s: DMatrix<f64>) -> DMatrix<f64> {
    let (rows, cols) = s.shape();
    if rows <= cols {
        return DMatrix::zeros(rows, 0);
    }
    let svd = s.svd(true, false);
    let Some(u) = svd.u else {
        return DMatrix::zeros(rows, 0);
    };
    let top = svd.singular_values.max();
    let keep: Vec<usize> = (0..svd.singular_values.len())
        .filter(|&i| top > 0.0 && svd.singular_values[i] > 1e-8 * top)
        .collect();
    DMatrix::from_fn(rows, keep.len(), |i, j| u[(i, keep[j])])
}

/// The least-squares problem over the scaled parameters `x = p / typical`.
struct Problem<'a> {
    data: &'a Data,
    x: DVector<f64>,
    evaluations: usize,
}

impl Problem<'_> {
    fn p(&self, x: &DVector<f64>) -> Vec<f64> {
        x.iter()
            .zip(&self.data.params)
            .map(|(x, q)| x * q.typical)
            .collect()
    }
}

impl LeastSquaresProblem<f64, Dyn, Dyn> for Problem<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, x: &DVector<f64>) {
        self.x.copy_from(x);
        self.evaluations += 1;
    }

    fn params(&self) -> DVector<f64> {
        self.x.clone()
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        self.data.residuals(&self.p(&self.x)).map(|r| r.0)
    }

    fn jacobian(&self) -> Option<DMatrix<f64>> {
        let n = self.x.len();
        let mut j = DMatrix::zeros(self.data.m, n);
        for i in 0..n {
            // central differences in the scaled parameter, a step of 1e-4 of its typical size
            let h = 1e-4 * self.x[i].abs().max(1.0);
            let (mut a, mut b) = (self.x.clone(), self.x.clone());
            a[i] += h;
            b[i] -= h;
            let ra = self.data.residuals(&self.p(&a))?.0;
            let rb = self.data.residuals(&self.p(&b))?.0;
            j.set_column(i, &((ra - rb) / (2.0 * h)));
        }
        Some(j)
    }
}

/// Identify the parameters of `o` from its run folder; writes the scenario with the estimates.
pub fn identify(o: &IdentifyOptions) -> Result<Identified, IdentifyError> {
    let params = resolve_params(&o.params)?;
    let run = flexhil_runfolder::Run::open(&o.run_dir)?;
    let base = run.scenario.clone();
    let base_modes = base.plant.modes;
    let opts = shadow_options(&base, o.horizon_s)?;
    let horizon_s = opts.horizon_ticks as f64 * base.timing.control_period_s;
    let answers = replay::answers(&run.command);
    let mut data = Data {
        base,
        opts,
        sensor: run.sensor,
        answers,
        params,
        weight: [0.0; 7],
        m: 0,
        horizon_of: Vec::new(),
        start_basis: Vec::new(),
        modal_track: Vec::new(),
        n_modes: base_modes,
    };
    let p0: Vec<f64> = data.params.iter().map(|q| (q.get)(&data.base)).collect();
    data.weigh(&p0, horizon_s, &o.run_dir)?;
    data.start_state_basis(&p0)
        .ok_or_else(|| IdentifyError::Solver("the starting parameters give no residual".into()))?;
    let (r0, before) = data
        .residuals(&p0)
        .ok_or_else(|| IdentifyError::Solver("the starting parameters give no residual".into()))?;
    let (p1, evaluations, why) = passes(&mut data, &p0)?;
    let problem = Problem {
        data: &data,
        x: DVector::from_iterator(
            p1.len(),
            p1.iter().zip(&data.params).map(|(p, q)| p / q.typical),
        ),
        evaluations,
    };
    let p1 = problem.p(&problem.x);
    let (r1, after) = data
        .residuals(&p1)
        .ok_or_else(|| IdentifyError::Solver("the estimates give no residual".into()))?;
    let estimates = estimates(&problem, &p0, &p1, &r1)?;
    let mut scenario = data.scenario(&p1);
    for (q, v) in data.params.iter().zip(&p1) {
        (q.set)(&mut scenario, v.max(q.floor));
    }
    let path = o
        .out
        .clone()
        .unwrap_or_else(|| o.run_dir.join(flexhil_runfolder::files::IDENTIFIED));
    write_scenario(&path, &scenario, &o.run_dir)?;
    Ok(Identified {
        run_dir: o.run_dir.clone(),
        estimates,
        before,
        after,
        cost: [r0.norm_squared(), r1.norm_squared()],
        evaluations,
        termination: why,
        scenario: (scenario, path),
    })
}

/// The solver's passes until self-consistent: the modal state each horizon starts from is
/// the replay's at the starting parameters `p0`, then at each pass's estimates, until they
/// move by less than 1e-4 of their typical size (at most [`MAX_PASSES`]). The estimates, the
/// residual evaluations and why the last pass ended.
fn passes(data: &mut Data, p0: &[f64]) -> Result<(Vec<f64>, usize, String), IdentifyError> {
    let mut p1 = p0.to_vec();
    let mut evaluations = 0;
    let mut why = String::new();
    for pass in 0..MAX_PASSES {
        if pass > 0 {
            data.retrack(&p1)
                .ok_or_else(|| IdentifyError::Solver("the estimates give no residual".into()))?;
        }
        let (p, n, t) = solve(data, &p1)?;
        let moved = p
            .iter()
            .zip(&p1)
            .zip(&data.params)
            .map(|((a, b), q)| ((a - b) / q.typical).abs())
            .fold(0.0, f64::max);
        (p1, why) = (p, t);
        evaluations += n;
        if pass > 0 && moved < 1e-4 {
            break;
        }
    }
    Ok((p1, evaluations, why))
}

/// Most passes of the solver, each from the last one's modal track (see [`passes`]).
const MAX_PASSES: usize = 6;

/// Levenberg–Marquardt from `p_start`: the estimates, the replays it took and why it stopped.
fn solve(data: &Data, p_start: &[f64]) -> Result<(Vec<f64>, usize, String), IdentifyError> {
    let x0 = DVector::from_iterator(
        p_start.len(),
        p_start.iter().zip(&data.params).map(|(p, q)| p / q.typical),
    );
    let problem = Problem {
        data,
        x: x0,
        evaluations: 0,
    };
    let (problem, report) = LevenbergMarquardt::new()
        .with_patience(200)
        .minimize(problem);
    if !report.termination.was_successful() {
        return Err(IdentifyError::Solver(termination(&report.termination)));
    }
    Ok((
        problem.p(&problem.x),
        problem.evaluations,
        termination(&report.termination),
    ))
}

/// The parameters `--param` names (a name may stand for several), each once, in order.
fn resolve_params(names: &[String]) -> Result<Vec<&'static Param>, IdentifyError> {
    if names.is_empty() {
        return Err(IdentifyError::NoParams);
    }
    let mut params: Vec<&'static Param> = Vec::new();
    for name in names {
        let found =
            params::resolve(name).ok_or_else(|| IdentifyError::UnknownParam(name.clone()))?;
        for q in found {
            if !params.iter().any(|p| p.key == q.key) {
                params.push(q);
            }
        }
    }
    Ok(params)
}

/// The shadow's options of the run's scenario, re-anchored every `horizon_s` if given (one
/// control period to an hour).
fn shadow_options(base: &Scenario, horizon_s: Option<f64>) -> Result<ShadowOptions, IdentifyError> {
    let mut opts = ShadowOptions::of(base);
    if let Some(h) = horizon_s {
        let period = base.timing.control_period_s;
        if !flexhil_scenario::config::limits::admits_horizon(h, period) {
            return Err(IdentifyError::Horizon(h));
        }
        opts.horizon_ticks = (h / period).round() as u32;
    }
    Ok(opts)
}

impl Data {
    /// Weigh each field by 1 / its RMS residual at the starting parameters `p0` (so that
    /// each counts alike, whatever its unit), and count the residual's entries.
    fn weigh(&mut self, p0: &[f64], horizon_s: f64, run_dir: &Path) -> Result<(), IdentifyError> {
        let (sh, out, track) = replay::replay_anchored(
            &self.scenario(p0),
            self.opts,
            &self.sensor,
            &self.answers,
            [0.0; 5],
            None,
        )?;
        self.modal_track = track;
        let start = sh.summary(horizon_s);
        if out.is_empty() {
            return Err(IdentifyError::NothingToFit(run_dir.to_path_buf()));
        }
        for (i, f) in Field::ALL.iter().enumerate() {
            if let Some(s) = start.field(f.key()) {
                self.weight[i] = if s.rms > 0.0 { 1.0 / s.rms } else { 1.0 };
            }
        }
        let fields = self.weight.iter().filter(|w| **w > 0.0).count();
        self.m = out.len() * fields;
        self.horizon_of = out
            .iter()
            .flat_map(|x| std::iter::repeat_n(x.horizon, fields))
            .collect();
        Ok(())
    }
}

/// Each parameter's estimate with its standard error, in the scaled parameters at the
/// solution, then in the parameters' units (infinite where `JᵀJ` is singular).
///
/// The error is the horizon-clustered sandwich `(JᵀJ)⁻¹·(Σ_h g_h·g_hᵀ)·(JᵀJ)⁻¹`, `g_h = J_hᵀ·r_h`
/// the gradient of horizon `h`'s residuals: the residuals of one horizon share its starting
/// state's error and are far from independent (the textbook `s²·(JᵀJ)⁻¹` assumes they are, and
/// was 10–300 times too small on noisy sensors); horizons are nearly independent of each
/// other, so their scatter is the residual's real statistics.
fn estimates(
    problem: &Problem,
    p0: &[f64],
    p1: &[f64],
    r1: &DVector<f64>,
) -> Result<Vec<Estimate>, IdentifyError> {
    let data = problem.data;
    let j = problem
        .jacobian()
        .ok_or_else(|| IdentifyError::Solver("no Jacobian at the estimates".into()))?;
    // a parameter the residual does not move (a wall's stiffness on a rigid surface) is not
    // identifiable from the run; the others' errors come from the columns that do move it
    let norms: Vec<f64> = (0..j.ncols()).map(|i| j.column(i).norm()).collect();
    let top = norms.iter().copied().fold(0.0, f64::max);
    let live: Vec<usize> = (0..j.ncols())
        .filter(|&i| top > 0.0 && norms[i] > 1e-9 * top)
        .collect();
    let jl = j.select_columns(&live);
    let cov = (jl.transpose() * &jl)
        .try_inverse()
        .map(|inv| &inv * clustered_scatter(&jl, r1, &data.horizon_of) * &inv);
    Ok(data
        .params
        .iter()
        .enumerate()
        .map(|(i, q)| {
            let at = live.iter().position(|&k| k == i);
            Estimate {
                key: q.key,
                unit: q.unit,
                start: p0[i],
                estimate: p1[i].max(q.min),
                std_error: match (at, cov.as_ref()) {
                    (Some(a), Some(c)) => c[(a, a)].max(0.0).sqrt() * q.typical,
                    _ => f64::INFINITY,
                },
            }
        })
        .collect())
}

/// `Σ_h g_h·g_hᵀ` with `g_h = Σ_{i∈h} J_i·r_i` over the horizons `horizon_of` (entries in
/// order), scaled by `H/(H − 1)` for the `H` horizons' own mean.
fn clustered_scatter(j: &DMatrix<f64>, r: &DVector<f64>, horizon_of: &[u32]) -> DMatrix<f64> {
    let n = j.ncols();
    let mut meat = DMatrix::<f64>::zeros(n, n);
    let mut g = DVector::<f64>::zeros(n);
    let mut clusters = 0usize;
    for i in 0..r.len() {
        if i > 0 && horizon_of.get(i) != horizon_of.get(i - 1) {
            meat += &g * g.transpose();
            g.fill(0.0);
            clusters += 1;
        }
        g += j.row(i).transpose() * r[i];
    }
    meat += &g * g.transpose();
    clusters += 1;
    let h = clusters as f64;
    meat * if h > 1.0 { h / (h - 1.0) } else { 1.0 }
}

/// Why the solver stopped, in words.
fn termination(t: &levenberg_marquardt::TerminationReason) -> String {
    use levenberg_marquardt::TerminationReason as T;
    match t {
        T::ResidualsZero => "the residuals are zero".into(),
        T::Converged { .. } => "converged".into(),
        T::Orthogonal => "converged (the gradient vanished)".into(),
        T::NoImprovementPossible(what) => format!("converged to the rounding ({what})"),
        T::LostPatience => "too many replays without converging".into(),
        T::User(what) => format!("a replay failed ({what}): the model left its range"),
        T::Numerical(what) => format!("a non-finite {what}"),
        T::NoParameters => "no parameters".into(),
        T::NoResiduals => "no residuals".into(),
        T::WrongDimensions(what) => format!("wrong dimensions ({what})"),
    }
}

fn write_scenario(path: &Path, s: &Scenario, from: &Path) -> Result<(), IdentifyError> {
    let text = format!(
        "# flexhil identify: the scenario of {} with the estimated plant parameters\n{}",
        from.display(),
        s.to_toml()
    );
    std::fs::write(path, text).map_err(|source| IdentifyError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Its `Display` on stdout, exit code 0.
impl flexhil_rt::Outcome for Identified {}

impl std::fmt::Display for Identified {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let sig = flexhil_shadow::stats::sig;
        writeln!(
            f,
            "identified from {}: {} predicted samples in {} horizons of {} s",
            self.run_dir.display(),
            self.after.predicted,
            self.after.horizons,
            self.after.horizon_s
        )?;
        writeln!(
            f,
            "  {:<50} {:>11} {:>11} {:>13} {:>9}",
            "parameter", "start", "estimate", "± std. error", "change"
        )?;
        for e in &self.estimates {
            let change = if e.start != 0.0 {
                format!("{:+.1} %", 100.0 * (e.estimate / e.start - 1.0))
            } else {
                "–".into()
            };
            writeln!(
                f,
                "  {:<50} {:>11} {:>11} {:>13} {:>9}",
                format!("{} ({})", e.key, e.unit),
                sig(e.start),
                sig(e.estimate),
                if e.std_error.is_finite() {
                    format!("± {}", sig(e.std_error))
                } else {
                    "not identifiable from this run".into()
                },
                change
            )?;
        }
        writeln!(f, "  residual rms, before → after:")?;
        for b in &self.before.fields {
            let a = self.after.field(&b.field);
            writeln!(
                f,
                "    {:<24} {:>6} {:>11} → {:<11}",
                b.label,
                b.unit,
                sig(b.rms),
                a.map_or("–".into(), |a| sig(a.rms))
            )?;
        }
        writeln!(
            f,
            "  weighted sum of squares {} → {} ({} replays of the recording; the solver: {})",
            sig(self.cost[0]),
            sig(self.cost[1]),
            self.evaluations,
            self.termination
        )?;
        write!(
            f,
            "scenario with the estimates: {}",
            self.scenario.1.display()
        )
    }
}
