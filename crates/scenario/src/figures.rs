//! The paper's figures of merit, from the ground truth of a run (offline or HIL): joint errors,
//! force error band, overshoot, rise time, tip deflection.
#![deny(missing_docs)]

pub mod state;

use crate::config::{ContactKind, ControllerKind, ForceModelKind, Scenario};
use flexhil_core::kinematics::TaskGeometry;
use flexhil_core::task::Reference;
use flexhil_plant::Truth;
pub use state::{Gate, StateJudge, StateReport, WindowStart};

/// The first window of a run, s: `limits.settle_s` or the force ramp's end, the later (the
/// errors are judged from there on).
pub fn first_window_s(s: &Scenario) -> f64 {
    s.limits.settle_s.max(s.reference.force_ramp_s)
}

/// Accumulates [`Figures`] row by row.
#[derive(Debug, Clone)]
pub struct Metrics {
    reference: Reference,
    task: TaskGeometry,
    deflected: bool,
    /// Figures are taken from this time on, s (the transient is excluded).
    pub from_s: f64,
    figures: Figures,
    t10_s: Option<f64>,
    started_low: Option<bool>,
    /// `[limits]`: largest force error, N, and joint errors `e1`, `e2`, rad (`e2` unbounded
    /// on a surface: there it holds the wall's static give, which the force loop owns).
    limits: [f64; 3],
}

/// One tick's tracking, from the ground truth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tracking {
    /// `ν1d − θ1`, rad.
    pub e1_rad: f64,
    /// `Ψ(ν1d) − θ2`, rad.
    pub e2_rad: f64,
    /// `f_d`, N.
    pub force_desired_n: f64,
    /// `f_n`, N.
    pub force_n: f64,
}

/// Figures of merit of a run (errors from the ground truth, not the sensors).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Figures {
    /// Time from which the windowed figures are taken, s.
    #[serde(deserialize_with = "nan_if_null")]
    pub from_s: f64,
    /// max `|ν1d − θ1|`, rad.
    #[serde(deserialize_with = "nan_if_null")]
    pub max_abs_e1_rad: f64,
    /// max `|Ψ(ν1d) − θ2|`, rad.
    #[serde(deserialize_with = "nan_if_null")]
    pub max_abs_e2_rad: f64,
    /// `[min, max]` of `f_d − f_n`, N.
    #[serde(deserialize_with = "nan2_if_null")]
    pub force_error_band_n: [f64; 2],
    /// max `|w_E|`, m.
    #[serde(deserialize_with = "nan_if_null")]
    pub max_abs_tip_deflection_m: f64,
    /// max `|w_E|` over the whole run, m.
    #[serde(deserialize_with = "nan_if_null")]
    pub max_abs_tip_deflection_all_m: f64,
    /// max `(f_n − f_d)⁺` over the whole run, N.
    #[serde(deserialize_with = "nan_if_null")]
    pub force_overshoot_n: f64,
    /// 10 % → 90 % rise time of `f_n` from a start below 10 % of `f_d`, s.
    pub force_rise_time_s: Option<f64>,
    /// min `f_n` over the whole run after the first command (> 0: the contact was held), N.
    #[serde(deserialize_with = "nan_if_null")]
    pub min_contact_force_n: f64,
    /// The first excursion beyond the scenario's `[limits]` after `from_s`: the run diverged,
    /// and the figures above are not figures of merit.
    #[serde(default)]
    pub limit_exceeded: Option<LimitExceeded>,
    /// From the driver's sensor samples (a real drive publishes no ground truth), not from the
    /// ground truth.
    #[serde(default)]
    pub measured: bool,
    /// Samples judged against the limits (0: none was: no verdict on the errors).
    #[serde(default)]
    pub judged_samples: u64,
}

/// A number of a figures file: JSON has no NaN or infinity (`serde_json` writes them as
/// `null`), so `null` reads back as NaN instead of making the whole file unreadable.
fn nan_if_null<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    use serde::Deserialize;
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// [`nan_if_null`] for a pair.
fn nan2_if_null<'de, D: serde::Deserializer<'de>>(d: D) -> Result<[f64; 2], D::Error> {
    use serde::Deserialize;
    let [a, b] = <[Option<f64>; 2]>::deserialize(d)?;
    Ok([a.unwrap_or(f64::NAN), b.unwrap_or(f64::NAN)])
}

/// Which bound of `[limits]` a run went beyond (in files: `force-error`, `joint-1-error`,
/// `joint-2-error`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(into = "String", try_from = "String")]
pub enum Limit {
    /// `|f_d − f_n|` beyond `limits.force_error_n`.
    ForceError,
    /// `|e1|` beyond `limits.joint_error_rad`.
    Joint1Error,
    /// `|e2|` beyond `limits.joint_error_rad`.
    Joint2Error,
}

impl Limit {
    const NAMES: [(Limit, &'static str); 3] = [
        (Limit::ForceError, "force-error"),
        (Limit::Joint1Error, "joint-1-error"),
        (Limit::Joint2Error, "joint-2-error"),
    ];
}

impl From<Limit> for String {
    fn from(l: Limit) -> String {
        Limit::NAMES
            .iter()
            .find(|n| n.0 == l)
            .map_or("", |n| n.1)
            .to_string()
    }
}

impl TryFrom<String> for Limit {
    type Error = String;
    fn try_from(s: String) -> Result<Limit, String> {
        Limit::NAMES
            .iter()
            .find(|n| n.1 == s)
            .map(|n| n.0)
            .ok_or_else(|| format!("{s}: allowed: force-error, joint-1-error, joint-2-error"))
    }
}

/// The first excursion of a run beyond its `[limits]`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LimitExceeded {
    /// Which bound.
    pub limit: Limit,
    /// When, s.
    pub t_s: f64,
    /// The error then (N or rad).
    #[serde(deserialize_with = "nan_if_null")]
    pub value: f64,
    /// The bound (N or rad).
    #[serde(deserialize_with = "nan_if_null")]
    pub bound: f64,
    /// The excursion was the first judged sample after this settling window: the loop did
    /// not settle within it.
    #[serde(default)]
    pub after: Option<WindowStart>,
}

impl std::fmt::Display for LimitExceeded {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let (what, unit, key) = match self.limit {
            Limit::ForceError => ("the force error f_d - f_n", "N", "limits.force_error_n"),
            Limit::Joint1Error => ("the joint-1 error e1", "rad", "limits.joint_error_rad"),
            Limit::Joint2Error => ("the joint-2 error e2", "rad", "limits.joint_error_rad"),
        };
        if let Some(w) = &self.after {
            write!(
                f,
                "the loop did not settle within {:.1} s after {w} (limits.settle_s): ",
                w.window_s
            )?;
        }
        write!(
            f,
            "{what} reached {:+.4e} {unit} at t = {:.3} s, beyond its bound of {:.4e} {unit} \
             ({key})",
            self.value, self.t_s, self.bound
        )
    }
}

impl Metrics {
    /// Figures for the scenario, windowed from `max(1 s, force ramp end)`.
    pub fn new(s: &Scenario) -> Self {
        let from_s = first_window_s(s);
        Metrics {
            reference: s.reference,
            task: s.task(),
            deflected: s.contact.force_model == ForceModelKind::Physical,
            from_s,
            figures: Figures {
                from_s,
                force_error_band_n: [f64::INFINITY, f64::NEG_INFINITY],
                min_contact_force_n: f64::INFINITY,
                ..Figures::default()
            },
            t10_s: None,
            started_low: None,
            // the limits judge the composite law's tracking: not an open-loop schedule or a
            // pose hold, and no force without a surface
            limits: match s.controller.kind {
                ControllerKind::Rnn | ControllerKind::Pid => {
                    let surface = s.contact.model != ContactKind::None;
                    let j = s.limits.joint_error_rad;
                    match surface {
                        true => [s.limits.force_error_n, j, f64::INFINITY],
                        false => [f64::INFINITY, j, j],
                    }
                }
                ControllerKind::OpenLoop | ControllerKind::PdHold => [f64::INFINITY; 3],
            },
        }
    }

    /// A live change of the reference from here on (`flexhil_wire::parameter`: the force
    /// set-point and the amplitude are what the figures judge against; a gain changes nothing
    /// they judge).
    pub fn set_parameter(&mut self, code: u32, value: f64) {
        match code {
            flexhil_wire::parameter::FORCE_SETPOINT => self.reference.force_n = value,
            flexhil_wire::parameter::AMPLITUDE => self.reference.amplitude_rad = value,
            _ => {}
        }
    }

    /// Take one tick's ground truth into account (an offline run: judged from `from_s`).
    pub fn add(&mut self, t: &Truth) {
        let gate = match t.t_s >= self.from_s {
            true => Gate::Judged { window: None },
            false => Gate::Settling,
        };
        self.add_gated(t, gate);
    }

    /// Take one tick's ground truth into account as `gate` says: not at all, in the whole
    /// run's figures only, or judged (the windowed figures and the limits).
    pub fn add_gated(&mut self, t: &Truth, gate: Gate) {
        let window = match gate {
            Gate::Unused => return,
            Gate::Settling => None,
            Gate::Judged { window } => Some(window),
        };
        self.whole_run(t);
        if let Some(w) = window {
            self.judged(t, w);
        }
    }

    /// The whole run's figures: deflection, overshoot, min force, rise time.
    fn whole_run(&mut self, t: &Truth) {
        let f = &mut self.figures;
        let f_d = self.reference.force(t.t_s);
        let f_n = t.contact_force_n;
        let target = self.reference.force_n;
        f.max_abs_tip_deflection_all_m =
            f.max_abs_tip_deflection_all_m.max(t.tip_deflection_m.abs());
        f.force_overshoot_n = f.force_overshoot_n.max(f_n - f_d);
        if t.t_s > 0.0 {
            // the t = 0 row is the state before the first command
            f.min_contact_force_n = f.min_contact_force_n.min(f_n);
        }
        let low = *self.started_low.get_or_insert(f_n < 0.1 * target);
        if low && target > 0.0 {
            if self.t10_s.is_none() && f_n >= 0.1 * target {
                self.t10_s = Some(t.t_s);
            }
            if let (Some(t10), None) = (self.t10_s, f.force_rise_time_s) {
                if f_n >= 0.9 * target {
                    f.force_rise_time_s = Some(t.t_s - t10);
                }
            }
        }
    }

    /// The windowed figures and the limits.
    fn judged(&mut self, t: &Truth, window: Option<WindowStart>) {
        let f_d = self.reference.force(t.t_s);
        let f_n = t.contact_force_n;
        let k = self.tracking(t);
        let f = &mut self.figures;
        f.judged_samples += 1;
        f.max_abs_e1_rad = f.max_abs_e1_rad.max(k.e1_rad.abs());
        f.max_abs_e2_rad = f.max_abs_e2_rad.max(k.e2_rad.abs());
        let ef = f_d - f_n;
        f.force_error_band_n = [
            f.force_error_band_n[0].min(ef),
            f.force_error_band_n[1].max(ef),
        ];
        f.max_abs_tip_deflection_m = f.max_abs_tip_deflection_m.max(t.tip_deflection_m.abs());
        if f.limit_exceeded.is_none() {
            let [fb, j1, j2] = self.limits;
            // NaN is beyond every bound (a comparison with NaN is false)
            let beyond = |x: f64, b: f64| x.is_nan() || x.abs() > b;
            f.limit_exceeded = [
                (Limit::ForceError, ef, fb),
                (Limit::Joint1Error, k.e1_rad, j1),
                (Limit::Joint2Error, k.e2_rad, j2),
            ]
            .into_iter()
            .find(|&(_, x, b)| beyond(x, b))
            .map(|(limit, value, bound)| LimitExceeded {
                limit,
                t_s: t.t_s,
                value,
                bound,
                after: window,
            });
        }
    }

    /// Take one sensor sample into account, for a run without ground truth (a real drive):
    /// the contact force from the tip force sensor, the rest as measured; `gate` as
    /// [`StateJudge::see`] gave it.
    pub fn add_measured(
        &mut self,
        gate: Gate,
        t_s: f64,
        theta_rad: [f64; 2],
        tip_deflection_m: f64,
        tip_force_axial_n: f64,
        tip_force_transverse_n: f64,
    ) {
        self.figures.measured = true;
        let t = Truth {
            t_s,
            theta_rad,
            tip_deflection_m,
            contact_force_n: self.task.contact_force_n(
                theta_rad[0] + theta_rad[1],
                tip_force_axial_n,
                tip_force_transverse_n,
            ),
            ..Truth::default()
        };
        self.add_gated(&t, gate);
    }

    /// The tracking errors of one tick (the paper's panels), from the ground truth.
    pub fn tracking(&self, t: &Truth) -> Tracking {
        let [nu1d, _, _] = self.reference.motion(t.t_s);
        let w = if self.deflected {
            t.tip_deflection_m
        } else {
            0.0
        };
        let th2d = self.task.psi(nu1d, w).unwrap_or(f64::NAN);
        let f_d = self.reference.force(t.t_s);
        Tracking {
            e1_rad: nu1d - t.theta_rad[0],
            e2_rad: th2d - t.theta_rad[1],
            force_desired_n: f_d,
            force_n: t.contact_force_n,
        }
    }

    /// The figures so far.
    pub fn figures(&self) -> Figures {
        self.figures
    }
}

/// Three significant digits whatever the size: `0.0170`, `-7.50e-5`, `10.0`; `0` for zero.
fn sig(x: f64, sign: bool) -> String {
    let s = if !x.is_finite() {
        return "–".into();
    } else if x == 0.0 {
        "0".to_string()
    } else if (1e-2..1e4).contains(&x.abs()) {
        let d = (2 - x.abs().log10().floor() as i32).clamp(0, 4) as usize;
        format!("{x:.d$}")
    } else {
        format!("{x:.2e}")
    };
    if sign && !s.starts_with('-') {
        format!("+{s}")
    } else {
        s
    }
}

impl Figures {
    /// Header of [`Figures::table_row`].
    pub fn table_header() -> String {
        "| case | max abs e1 (rad) | max abs e2 (rad) | force error band (N) | force overshoot (N) | rise time (s) | max abs w_E (m) | min f_n (N) |\n|---|---|---|---|---|---|---|---|".to_string()
    }

    /// A row of [`Self::table_header`]'s table for a run that is no figure of merit (it
    /// diverged or left its model's range): `why` in place of its figures, the other cells
    /// empty.
    pub fn table_row_of_fault(case: &str, why: &dyn std::fmt::Display) -> String {
        let header = Self::table_header();
        let columns = header
            .lines()
            .next()
            .unwrap_or_default()
            .matches('|')
            .count()
            - 1;
        format!("| {case} | {why} |{}", " |".repeat(columns - 2))
    }

    /// One Markdown table row of the figures.
    pub fn table_row(&self, case: &str) -> String {
        let rise = match self.force_rise_time_s {
            Some(r) if r < 1e-3 => "< 1 tick".to_string(),
            Some(r) => format!("{r:.3}"),
            None => "n/a".to_string(),
        };
        format!(
            "| {case} | {:.2e} | {:.2e} | [{}, {}] | {} | {rise} | {:.2e} | {} |",
            self.max_abs_e1_rad,
            self.max_abs_e2_rad,
            sig(self.force_error_band_n[0], true),
            sig(self.force_error_band_n[1], true),
            sig(self.force_overshoot_n, false),
            self.max_abs_tip_deflection_m,
            sig(self.min_contact_force_n, false)
        )
    }
}

/// The figures under the state's word ([`Figures::judged`]).
pub struct Judged<'a> {
    fig: &'a Figures,
    state: Option<&'a state::StateReport>,
}

impl Figures {
    /// The figures with the verdict the run's state gives first: an arm that left the
    /// model's range is DIVERGED and an unknown state a FAULT, each with its time, whatever
    /// the limits say (unless a limit was exceeded before); a run with no judged sample says
    /// which fault left it so.
    pub fn judged<'a>(&'a self, state: Option<&'a state::StateReport>) -> Judged<'a> {
        Judged { fig: self, state }
    }
}

impl std::fmt::Display for Figures {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.judged(None).fmt(f)
    }
}

impl std::fmt::Display for Judged<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.write_verdict(f)?;
        self.fig.write_figures(f)
    }
}

impl Judged<'_> {
    /// The verdict line and the figures' heading.
    fn write_verdict(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let fig = self.fig;
        let source = if fig.measured {
            "the driver's sensors"
        } else {
            "ground truth"
        };
        let limit_t = fig.limit_exceeded.as_ref().map_or(f64::INFINITY, |x| x.t_s);
        let state_fault = self
            .state
            .and_then(|s| s.verdict_fault())
            .filter(|sf| sf.t_s <= limit_t);
        let reached = |f: &mut std::fmt::Formatter<'_>| match fig.judged_samples {
            0 => writeln!(f, "what the run reached (not figures of merit; {source}):"),
            _ => writeln!(
                f,
                "what the run reached (not figures of merit), from t = {:.1} s ({source}):",
                fig.from_s
            ),
        };
        if let Some(sf) = state_fault {
            let word = if sf.diverged { "DIVERGED" } else { "FAULT" };
            writeln!(f, "verdict: {word}: {}", sf.what)?;
            reached(f)
        } else if let Some(x) = &fig.limit_exceeded {
            writeln!(f, "verdict: DIVERGED: {x}")?;
            reached(f)
        } else if fig.judged_samples == 0 {
            let why = match self.state.and_then(|s| s.early_fault().map(|e| (s, e))) {
                Some((s, e)) => format!(
                    "the drive's {} at t = {:.3} s came before its first settling window \
                     ended (t = {:.1} s)",
                    flexhil_wire::Fault {
                        code: flexhil_wire::FaultCode::from_code(e.fault_code)
                            .unwrap_or(flexhil_wire::FaultCode::Other),
                        detail: e.fault_detail,
                    },
                    e.from_t_s,
                    s.first_window_s
                ),
                None => "no sample of an active drive past its settling window".into(),
            };
            writeln!(f, "verdict: not judged: {why}")?;
            writeln!(f, "what the run reached ({source}):")
        } else {
            writeln!(f, "verdict: within limits")?;
            writeln!(f, "figures from t = {:.1} s ({source}):", fig.from_s)
        }
    }
}

impl Figures {
    /// The figures' lines under the verdict.
    fn write_figures(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.judged_samples == 0 {
            // no judged sample: the windowed figures hold nothing (zeros are no measurement)
            writeln!(f, "  errors            none judged")?;
            writeln!(
                f,
                "  max |w_E|         {:.3e} m (whole run)",
                self.max_abs_tip_deflection_all_m
            )?;
            return write!(
                f,
                "  min f_n           {} N (whole run)",
                sig(self.min_contact_force_n, false)
            );
        }
        writeln!(f, "  max |e1|          {:.3e} rad", self.max_abs_e1_rad)?;
        writeln!(f, "  max |e2|          {:.3e} rad", self.max_abs_e2_rad)?;
        writeln!(
            f,
            "  force error       [{}, {}] N",
            sig(self.force_error_band_n[0], true),
            sig(self.force_error_band_n[1], true)
        )?;
        writeln!(
            f,
            "  max |w_E|         {:.3e} m (whole run {:.3e} m)",
            self.max_abs_tip_deflection_m, self.max_abs_tip_deflection_all_m
        )?;
        writeln!(
            f,
            "  force overshoot   {} N (whole run)",
            sig(self.force_overshoot_n, false)
        )?;
        match self.force_rise_time_s {
            Some(r) if r < 1e-3 => {
                writeln!(f, "  force rise time   < 1 ms (within the first tick)")?
            }
            Some(r) => writeln!(f, "  force rise time   {:.4} s", r)?,
            None => writeln!(f, "  force rise time   n/a (started pressing)")?,
        }
        write!(
            f,
            "  min f_n           {} N (whole run)",
            sig(self.min_contact_force_n, false)
        )
    }
}

#[cfg(test)]
mod tests {
    use super::Figures;

    #[test]
    fn a_faulted_runs_row_has_the_headers_cells() {
        let header = Figures::table_header();
        let cells = |l: &str| l.matches('|').count();
        let row = Figures::table_row_of_fault("x / pid", &"the run diverged");
        assert_eq!(cells(&row), cells(header.lines().next().unwrap()), "{row}");
        assert_eq!(row, "| x / pid | the run diverged | | | | | | |");
    }
}
