//! `flexhil reproduce`: the paper's simulation study (section VI) offline. Each of its cases
//! (Figs. 4–9, and the baseline started at rest as the paper's figures evidently are) runs
//! with the `pid` and the `rnn` law, on the paper's force model and on the physical one; every
//! figure the paper states in its text is set beside ours with the ratio and, where they
//! differ by more than a factor of two, the reason (`docs/control.md`), each reason stated
//! once. `reproduction.md` opens with the verdict, then the table and the panels of every
//! case (RNN in blue, PID in grey). The scenarios are built in (the files under `config/`
//! as this binary was built), so the command works from any folder.
#![deny(missing_docs)]

pub mod command;

use crate::series::Trace;
use flexhil_scenario::config::{ControllerKind, Scenario};
use flexhil_scenario::figures::Figures;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// One case of the paper's study.
#[derive(Debug, Clone, Copy)]
pub struct Case {
    /// Short name (file stems).
    pub name: &'static str,
    /// The paper's figures.
    pub figures: &'static str,
    /// What changes, and what was chosen where the paper does not say.
    pub what: &'static str,
    /// Scenario files under the config folder: the paper's force model, the physical one.
    pub files: [&'static str; 2],
}

/// The cases, in the paper's order.
pub const CASES: [Case; 6] = [
    Case {
        name: "baseline",
        figures: "Figs. 4, 5",
        what: "the paper's set-up (Table I), ν1d = 0.4 + 0.3·sin(0.04π·t) rad, f_d = 10 N",
        files: ["default.toml", "physical.toml"],
    },
    Case {
        name: "tip_mass",
        figures: "Fig. 6",
        what: "mass increased, the controller unchanged: the paper does not say by how much; chosen: the tip mass M2 doubled, 0.2 → 0.4 kg",
        files: ["cases/paper_tip_mass.toml", "cases/physical_tip_mass.toml"],
    },
    Case {
        name: "inertia",
        figures: "Fig. 7",
        what: "J1 increased, the controller unchanged: the paper does not say by how much; chosen: doubled, 0.3 → 0.6 kg·m²",
        files: ["cases/paper_inertia.toml", "cases/physical_inertia.toml"],
    },
    Case {
        name: "fast",
        figures: "Fig. 8",
        what: "doubled velocity: the reference at 0.04 Hz",
        files: ["cases/paper_fast.toml", "cases/physical_fast.toml"],
    },
    Case {
        name: "initial_error",
        figures: "Fig. 9",
        what: "a 0.02 rad initial error of joint 1 (θ1(0) = 0.42 rad)",
        files: ["cases/paper_initial_error.toml", "cases/physical_initial_error.toml"],
    },
    Case {
        name: "at_rest",
        figures: "Figs. 4, 5, start-up",
        what: "the baseline started as the paper's figures evidently are: at rest (θ̇(0) = 0) at ν1d(0) = 0.4 rad while the reference already moves at 0.038 rad/s, the force stepping to 10 N; its figures over the whole run, start-up included (the other cases start on the reference at its velocity)",
        files: ["cases/paper_at_rest.toml", "cases/physical_at_rest.toml"],
    },
];

/// The scenario files of [`CASES`] as they were when this binary was built.
pub const BUILT_IN: [(&str, &str); 12] = [
    ("default.toml", include_str!("../../../config/default.toml")),
    (
        "physical.toml",
        include_str!("../../../config/physical.toml"),
    ),
    (
        "cases/paper_tip_mass.toml",
        include_str!("../../../config/cases/paper_tip_mass.toml"),
    ),
    (
        "cases/physical_tip_mass.toml",
        include_str!("../../../config/cases/physical_tip_mass.toml"),
    ),
    (
        "cases/paper_inertia.toml",
        include_str!("../../../config/cases/paper_inertia.toml"),
    ),
    (
        "cases/physical_inertia.toml",
        include_str!("../../../config/cases/physical_inertia.toml"),
    ),
    (
        "cases/paper_fast.toml",
        include_str!("../../../config/cases/paper_fast.toml"),
    ),
    (
        "cases/physical_fast.toml",
        include_str!("../../../config/cases/physical_fast.toml"),
    ),
    (
        "cases/paper_initial_error.toml",
        include_str!("../../../config/cases/paper_initial_error.toml"),
    ),
    (
        "cases/physical_initial_error.toml",
        include_str!("../../../config/cases/physical_initial_error.toml"),
    ),
    (
        "cases/paper_at_rest.toml",
        include_str!("../../../config/cases/paper_at_rest.toml"),
    ),
    (
        "cases/physical_at_rest.toml",
        include_str!("../../../config/cases/physical_at_rest.toml"),
    ),
];

/// A case's scenario: from `config_dir` if given, else the copy built in.
fn scenario(config_dir: Option<&Path>, file: &str) -> Result<Scenario, ReproduceError> {
    Ok(match config_dir {
        Some(dir) => Scenario::load(&dir.join(file))?,
        None => {
            let text = BUILT_IN
                .iter()
                .find(|(f, _)| *f == file)
                .map(|(_, t)| *t)
                .expect("every case's file is built in");
            Scenario::from_toml_str(text, &format!("config/{file} (built in)"))?
        }
    })
}

/// Size of each case's panels, pixels (PNG only: the copy under `docs/` is committed).
pub const PANELS: (u32, u32) = (1200, 1650);

/// The two force models, in the order of [`Case::files`].
pub const MODELS: [&str; 2] = ["paper", "physical"];

/// Why the study could not be run.
#[derive(Debug, thiserror::Error)]
pub enum ReproduceError {
    /// A case's scenario does not load.
    #[error(transparent)]
    Config(#[from] flexhil_scenario::config::ConfigError),
    /// A case could not be simulated.
    #[error(transparent)]
    Sim(#[from] flexhil_sim::SimError),
    /// A figure could not be drawn.
    #[error("drawing {file}: {message}")]
    Plot {
        /// The figure.
        file: String,
        /// What plotters said.
        message: String,
    },
    /// A file could not be written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
}

/// One run of the study.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// The figures of merit.
    pub figures: Figures,
    /// The panels' series.
    pub trace: Trace,
    /// The reference's amplitude, rad.
    pub amplitude_rad: f64,
    /// The drive's torque limits, N·m.
    pub torque_limit_n_m: [f64; 2],
    /// The figures over the whole run, start-up included.
    pub whole: Whole,
}

/// Figures over the whole run, start-up included (the first row, the state before the first
/// command, excepted).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Whole {
    /// max `|e1|`, rad.
    pub max_abs_e1_rad: f64,
    /// max `|e2|`, rad.
    pub max_abs_e2_rad: f64,
    /// max `|f_d − f_n|`, N.
    pub max_abs_force_error_n: f64,
    /// max `|w_E|` over the run's last 5 s, m (how much of a start-up ringing is left).
    pub late_max_abs_w_m: f64,
}

impl Whole {
    fn of(t: &Trace) -> Whole {
        let mut w = Whole::default();
        for i in 1..t.t_s.len() {
            w.max_abs_e1_rad = w.max_abs_e1_rad.max(t.e1_rad[i].abs());
            w.max_abs_e2_rad = w.max_abs_e2_rad.max(t.e2_rad[i].abs());
            w.max_abs_force_error_n = w.max_abs_force_error_n.max((t.f_d[i] - t.f_n[i]).abs());
        }
        let end = t.t_s.last().copied().unwrap_or(0.0);
        for (ti, wi) in t.t_s.iter().zip(&t.w_e_m) {
            if *ti >= end - 5.0 {
                w.late_max_abs_w_m = w.late_max_abs_w_m.max(wi.abs());
            }
        }
        w
    }
}

/// Every run: `[case][model][law]`, law 0 = PID, 1 = RNN.
pub struct Study {
    /// The outcomes.
    pub runs: Vec<[[Outcome; 2]; 2]>,
    /// Simulated seconds per run.
    pub duration_s: f64,
}

fn simulate(s: &Scenario, duration_s: f64) -> Result<Outcome, ReproduceError> {
    let mut trace = Trace::default();
    let run =
        flexhil_sim::Simulation::new(s)?.run_measured(duration_s, |r, m| trace.push(m, &r.truth));
    Ok(Outcome {
        figures: run.figures,
        whole: Whole::of(&trace),
        trace,
        amplitude_rad: s.reference.amplitude_rad,
        torque_limit_n_m: s.plant.torque_limit_n_m,
    })
}

/// Run every case of [`CASES`] for `duration_s`, from the scenario files under `config_dir`
/// (`None`: the copies built in); `progress(done, total)` after each run.
pub fn run(
    config_dir: Option<&Path>,
    duration_s: f64,
    mut progress: impl FnMut(usize, usize),
) -> Result<Study, ReproduceError> {
    let total = CASES.len() * 4;
    let mut runs = Vec::new();
    let mut done = 0;
    for case in &CASES {
        let mut by_model = Vec::new();
        for file in case.files {
            let base = scenario(config_dir, file)?;
            let mut laws = Vec::new();
            for kind in [ControllerKind::Pid, ControllerKind::Rnn] {
                let mut s = base.clone();
                s.controller.kind = kind;
                laws.push(simulate(&s, duration_s)?);
                done += 1;
                progress(done, total);
            }
            let [pid, rnn]: [Outcome; 2] = laws.try_into().expect("two laws");
            by_model.push([pid, rnn]);
        }
        let [p, q]: [[Outcome; 2]; 2] = by_model.try_into().expect("two models");
        runs.push([p, q]);
    }
    Ok(Study { runs, duration_s })
}

/// Which of ours a row compares.
type Ours = fn(&Study, usize) -> f64;

/// Why ours and the paper's differ: a headline for the verdict, the reason in full (with
/// figures of the study) for the list under the table.
struct Reason {
    headline: &'static str,
    text: fn(&Study) -> String,
}

/// One figure the paper states.
struct Row {
    figure: &'static str,
    what: &'static str,
    paper: f64,
    unit: &'static str,
    ours: Ours,
    why: &'static Reason,
}

const BASE: usize = 0;
const TIP: usize = 1;
const INERTIA: usize = 2;
const FAST: usize = 3;
const INITIAL: usize = 4;
const AT_REST: usize = 5;
const PID: usize = 0;
const RNN: usize = 1;
const PAPER_MODEL: usize = 0;

fn f(s: &Study, case: usize, model: usize, law: usize) -> &Figures {
    &s.runs[case][model][law].figures
}
fn pct(s: &Study, case: usize, model: usize, x: f64) -> f64 {
    100.0 * x / s.runs[case][model][RNN].amplitude_rad
}
fn whole(s: &Study, case: usize, model: usize, law: usize) -> &Whole {
    &s.runs[case][model][law].whole
}
fn band(x: &Figures) -> f64 {
    x.force_error_band_n[0]
        .abs()
        .max(x.force_error_band_n[1].abs())
}

macro_rules! reason {
    ($name:ident, $headline:expr, $text:expr) => {
        const $name: Reason = Reason {
            headline: $headline,
            text: |_| $text.to_string(),
        };
    };
}

reason!(WHY_ERRORS, "our joint errors are far smaller: the paper's slow reference is tracked closely by any law with kp1 ≥ 30", "the reference is slow (ν̈1d ≤ 4.7e-3 rad/s²): PD with kp1 = 100 alone leaves 3e-5 rad and the RNN less; the paper's errors are reachable by any law with kp1 ≥ 30 (docs/control.md, Results)");
reason!(WHY_PID_TRANSIENT, "the shipped cases start on the reference at its velocity, so their figures hold no start-up transient (the at-rest case has one)", "the run starts on the reference at its velocity (no jolt) and the figures are taken from t = 1 s: there is no 0.02 rad start-up transient to see; the at-rest case below has one");
reason!(WHY_DEFLECTION, "from a smooth start the tip deflection is the slow reference's inertial forcing, ~1e-5 m on the paper's force model (both laws alike, twice that with a doubled tip mass); the physical model adds the static bend of the 10 N (0.10 m)", "paper model: the beam is driven only by the joints' accelerations, ~1e-5 m once the start is smooth: no law changes it (both deflect alike), a tip of twice the mass deflects twice as far, and the paper's 0.5 mm and its one third are start-up ringing (the at-rest case). Physical model: the static bend of the 10 N itself, 0.10 m (docs/control.md)");
reason!(WHY_OVERSHOOT, "the force overshoot is the first tick's residual (paper model) or set by the 4 s ramp (physical model)", "paper model: the force follows τ2 within one tick, the overshoot is the first tick's residual; physical model: the 4 s ramp sets the rise (docs/control.md)");
reason!(WHY_FORCE, "the force loop closes within a tick on the rigid contact: the force error is far inside the paper's band", "the force loop closes within a tick on the rigid contact: the error band is far inside the paper's");
reason!(WHY_INITIAL, "a 0.02 rad start error jolts the arm: the error decays over seconds and the undamped first mode rings to 3 mm, against a smooth baseline with no ringing at all", "paper model: the jolt of the 0.02 rad error decays over seconds (unaffected on the paper's scale of 1e-4 rad, not on ours, against a baseline of 3e-7 rad) and rings the undamped first mode at 3 mm (the paper: 1.5 mm), against a smooth baseline of 2e-5 m with no ringing at all; physical model: the static bend of the 10 N (0.10 m) dominates both");
reason!(
    WHY_AMPLITUDE,
    "the paper's percentages are of another amplitude than its reference's",
    "the paper's amplitude for this percentage is not the 0.3 rad of its reference"
);
const WHY_AT_REST_ERRORS: Reason = Reason {
    headline: "started at rest, the law takes up the start-up velocity error within a few hundredths of a second: a smaller peak error than the paper's PID amplitude, a larger one than its RNN bound",
    text: |s| {
        let w = |law| whole(s, AT_REST, PAPER_MODEL, law).max_abs_e1_rad;
        format!(
            "the arm at rest on a reference already moving at 0.038 rad/s: the PD part of the law (kp1 = 100, kd1 = 20) takes the velocity error up at once, peaking at {} rad (PID) and {} rad (RNN, whose networks start from zero output); the paper's 0.02 rad PID amplitude would need softer gains or a larger start error than it states",
            num(w(PID)),
            num(w(RNN))
        )
    },
};
const WHY_AT_REST_DEFLECTION: Reason = Reason {
    headline: "started at rest, both laws ring the first mode to about a millimetre: the PID law lets it decay, the RNN law does not",
    text: |s| {
        let late = |law: usize| s.runs[AT_REST][PAPER_MODEL][law].whole.late_max_abs_w_m;
        let all = |law| f(s, AT_REST, PAPER_MODEL, law).max_abs_tip_deflection_all_m;
        format!(
            "paper model: the start-up jolt rings the undamped first mode under both laws ({} m PID, {} m RNN); over the last 5 s of the run it is down to {} m under PID and still {} m under RNN: our RNN law does not damp the mode the paper says it reduces to a third (a deflection-rate gain does: docs/control.md). Physical model: the static bend of the 10 N, 0.10 m",
            num(all(PID)),
            num(all(RNN)),
            num(late(PID)),
            num(late(RNN))
        )
    },
};
const WHY_AT_REST_FORCE: Reason = Reason {
    headline:
        "the force step on an arm at rest leaves a residual of half a newton in the first ticks",
    text: |s| {
        format!(
            "the force steps to 10 N on an arm at rest: the first ticks' residual is {} N (RNN); after 1 s the band is within ±{} N",
            num(whole(s, AT_REST, PAPER_MODEL, RNN).max_abs_force_error_n),
            num(band(f(s, AT_REST, PAPER_MODEL, RNN)))
        )
    },
};

/// Figs. 4 and 5: the baseline under each law.
const BASELINE: &[Row] = &[
    Row {
        figure: "Fig. 4",
        what: "PID: joint-1 error amplitude",
        paper: 0.02,
        unit: "rad",
        ours: |s, m| f(s, BASE, m, PID).max_abs_e1_rad,
        why: &WHY_PID_TRANSIENT,
    },
    Row {
        figure: "Fig. 4",
        what: "PID: force error within ±",
        paper: 0.2,
        unit: "N",
        ours: |s, m| band(f(s, BASE, m, PID)),
        why: &WHY_FORCE,
    },
    Row {
        figure: "Fig. 4",
        what: "PID: max tip deflection",
        paper: 1.5e-3,
        unit: "m",
        ours: |s, m| f(s, BASE, m, PID).max_abs_tip_deflection_all_m,
        why: &WHY_DEFLECTION,
    },
    Row {
        figure: "Fig. 5",
        what: "RNN: joint-1 error within ±",
        paper: 1e-4,
        unit: "rad",
        ours: |s, m| f(s, BASE, m, RNN).max_abs_e1_rad,
        why: &WHY_ERRORS,
    },
    Row {
        figure: "Fig. 5",
        what: "RNN: joint-2 error within ±",
        paper: 6e-4,
        unit: "rad",
        ours: |s, m| f(s, BASE, m, RNN).max_abs_e2_rad,
        why: &WHY_ERRORS,
    },
    Row {
        figure: "Fig. 5",
        what: "RNN: force error within ±",
        paper: 0.2,
        unit: "N",
        ours: |s, m| band(f(s, BASE, m, RNN)),
        why: &WHY_FORCE,
    },
    Row {
        figure: "Fig. 5",
        what: "RNN: force overshoot",
        paper: 0.4,
        unit: "N",
        ours: |s, m| f(s, BASE, m, RNN).force_overshoot_n,
        why: &WHY_OVERSHOOT,
    },
    Row {
        figure: "Fig. 5",
        what: "RNN: max tip deflection",
        paper: 5e-4,
        unit: "m",
        ours: |s, m| f(s, BASE, m, RNN).max_abs_tip_deflection_all_m,
        why: &WHY_DEFLECTION,
    },
    Row {
        figure: "Figs. 4, 5",
        what: "RNN deflection / PID deflection (\"one third\")",
        paper: 1.0 / 3.0,
        unit: "",
        ours: |s, m| {
            f(s, BASE, m, RNN).max_abs_tip_deflection_all_m
                / f(s, BASE, m, PID).max_abs_tip_deflection_all_m
        },
        why: &WHY_DEFLECTION,
    },
];

/// Fig. 6: the doubled tip mass.
const TIP_MASS: &[Row] = &[
    Row {
        figure: "Fig. 6",
        what: "tip mass: max joint-1 error",
        paper: 1.5e-3,
        unit: "rad",
        ours: |s, m| f(s, TIP, m, RNN).max_abs_e1_rad,
        why: &WHY_ERRORS,
    },
    Row {
        figure: "Fig. 6",
        what: "tip mass: max joint-1 error, % of the amplitude",
        paper: 0.5,
        unit: "%",
        ours: |s, m| pct(s, TIP, m, f(s, TIP, m, RNN).max_abs_e1_rad),
        why: &WHY_ERRORS,
    },
    Row {
        figure: "Fig. 6",
        what: "tip mass: max joint-2 error",
        paper: 1.5e-3,
        unit: "rad",
        ours: |s, m| f(s, TIP, m, RNN).max_abs_e2_rad,
        why: &WHY_ERRORS,
    },
    Row {
        figure: "Fig. 6",
        what: "tip mass: deflection / baseline's (\"nearly unchanged\")",
        paper: 1.0,
        unit: "",
        ours: |s, m| {
            f(s, TIP, m, RNN).max_abs_tip_deflection_all_m
                / f(s, BASE, m, RNN).max_abs_tip_deflection_all_m
        },
        why: &WHY_DEFLECTION,
    },
];

/// Fig. 7: the larger hub inertia `J1`.
const INERTIA_ROWS: &[Row] = &[
    Row {
        figure: "Fig. 7",
        what: "J1: max joint-1 error",
        paper: 1.5e-3,
        unit: "rad",
        ours: |s, m| f(s, INERTIA, m, RNN).max_abs_e1_rad,
        why: &WHY_ERRORS,
    },
    Row {
        figure: "Fig. 7",
        what: "J1: max joint-1 error, % of the amplitude",
        paper: 0.5,
        unit: "%",
        ours: |s, m| pct(s, INERTIA, m, f(s, INERTIA, m, RNN).max_abs_e1_rad),
        why: &WHY_ERRORS,
    },
    Row {
        figure: "Fig. 7",
        what: "J1: max joint-2 error",
        paper: 1.5e-3,
        unit: "rad",
        ours: |s, m| f(s, INERTIA, m, RNN).max_abs_e2_rad,
        why: &WHY_ERRORS,
    },
    Row {
        figure: "Fig. 7",
        what: "J1: deflection / baseline's (\"nearly unchanged\")",
        paper: 1.0,
        unit: "",
        ours: |s, m| {
            f(s, INERTIA, m, RNN).max_abs_tip_deflection_all_m
                / f(s, BASE, m, RNN).max_abs_tip_deflection_all_m
        },
        why: &WHY_DEFLECTION,
    },
];

/// Fig. 8: the doubled reference velocity.
const FAST_ROWS: &[Row] = &[
    Row {
        figure: "Fig. 8",
        what: "doubled velocity: max joint-1 error",
        paper: 2e-3,
        unit: "rad",
        ours: |s, m| f(s, FAST, m, RNN).max_abs_e1_rad,
        why: &WHY_ERRORS,
    },
    Row {
        figure: "Fig. 8",
        what: "doubled velocity: max joint-1 error, % of the amplitude",
        paper: 0.45,
        unit: "%",
        ours: |s, m| pct(s, FAST, m, f(s, FAST, m, RNN).max_abs_e1_rad),
        why: &WHY_ERRORS,
    },
    Row {
        figure: "Fig. 8",
        what: "doubled velocity: max joint-2 error",
        paper: 3.8e-3,
        unit: "rad",
        ours: |s, m| f(s, FAST, m, RNN).max_abs_e2_rad,
        why: &WHY_ERRORS,
    },
    Row {
        figure: "Fig. 8",
        what: "doubled velocity: max joint-2 error, % of the amplitude",
        paper: 0.85,
        unit: "%",
        ours: |s, m| pct(s, FAST, m, f(s, FAST, m, RNN).max_abs_e2_rad),
        why: &WHY_ERRORS,
    },
    Row {
        figure: "Fig. 8",
        what: "doubled velocity: max tip deflection",
        paper: 1.5e-3,
        unit: "m",
        ours: |s, m| f(s, FAST, m, RNN).max_abs_tip_deflection_all_m,
        why: &WHY_DEFLECTION,
    },
];

/// Fig. 9: the initial error.
const INITIAL_ROWS: &[Row] = &[
    Row {
        figure: "Fig. 9",
        what: "initial error, % of the amplitude (an input)",
        paper: 5.7,
        unit: "%",
        ours: |s, m| pct(s, INITIAL, m, 0.02),
        why: &WHY_AMPLITUDE,
    },
    Row {
        figure: "Fig. 9",
        what: "initial error: max joint-1 error / baseline's (\"almost not affected\")",
        paper: 1.0,
        unit: "",
        ours: |s, m| f(s, INITIAL, m, RNN).max_abs_e1_rad / f(s, BASE, m, RNN).max_abs_e1_rad,
        why: &WHY_INITIAL,
    },
    Row {
        figure: "Fig. 9",
        what: "initial error: max tip deflection",
        paper: 1.5e-3,
        unit: "m",
        ours: |s, m| f(s, INITIAL, m, RNN).max_abs_tip_deflection_all_m,
        why: &WHY_INITIAL,
    },
    Row {
        figure: "Fig. 9",
        what: "initial error: deflection / baseline's (\"tripled\")",
        paper: 3.0,
        unit: "",
        ours: |s, m| {
            f(s, INITIAL, m, RNN).max_abs_tip_deflection_all_m
                / f(s, BASE, m, RNN).max_abs_tip_deflection_all_m
        },
        why: &WHY_INITIAL,
    },
];

/// Figs. 4 and 5 again, from an arm at rest (start-up included).
const AT_REST_ROWS: &[Row] = &[
    Row {
        figure: "Fig. 4, at rest",
        what: "PID: joint-1 error amplitude, start-up included",
        paper: 0.02,
        unit: "rad",
        ours: |s, m| whole(s, AT_REST, m, PID).max_abs_e1_rad,
        why: &WHY_AT_REST_ERRORS,
    },
    Row {
        figure: "Fig. 4, at rest",
        what: "PID: max tip deflection",
        paper: 1.5e-3,
        unit: "m",
        ours: |s, m| f(s, AT_REST, m, PID).max_abs_tip_deflection_all_m,
        why: &WHY_AT_REST_DEFLECTION,
    },
    Row {
        figure: "Fig. 5, at rest",
        what: "RNN: joint-1 error within ±, start-up included",
        paper: 1e-4,
        unit: "rad",
        ours: |s, m| whole(s, AT_REST, m, RNN).max_abs_e1_rad,
        why: &WHY_AT_REST_ERRORS,
    },
    Row {
        figure: "Fig. 5, at rest",
        what: "RNN: joint-2 error within ±, start-up included",
        paper: 6e-4,
        unit: "rad",
        ours: |s, m| whole(s, AT_REST, m, RNN).max_abs_e2_rad,
        why: &WHY_AT_REST_ERRORS,
    },
    Row {
        figure: "Fig. 5, at rest",
        what: "RNN: force error within ±, start-up included",
        paper: 0.2,
        unit: "N",
        ours: |s, m| whole(s, AT_REST, m, RNN).max_abs_force_error_n,
        why: &WHY_AT_REST_FORCE,
    },
    Row {
        figure: "Fig. 5, at rest",
        what: "RNN: force overshoot",
        paper: 0.4,
        unit: "N",
        ours: |s, m| f(s, AT_REST, m, RNN).force_overshoot_n,
        why: &WHY_AT_REST_FORCE,
    },
    Row {
        figure: "Fig. 5, at rest",
        what: "RNN: max tip deflection",
        paper: 5e-4,
        unit: "m",
        ours: |s, m| f(s, AT_REST, m, RNN).max_abs_tip_deflection_all_m,
        why: &WHY_AT_REST_DEFLECTION,
    },
    Row {
        figure: "Figs. 4, 5, at rest",
        what: "RNN deflection / PID deflection (\"one third\")",
        paper: 1.0 / 3.0,
        unit: "",
        ours: |s, m| {
            f(s, AT_REST, m, RNN).max_abs_tip_deflection_all_m
                / f(s, AT_REST, m, PID).max_abs_tip_deflection_all_m
        },
        why: &WHY_AT_REST_DEFLECTION,
    },
];

/// Every figure the paper states, in the order of its figures: the table's rows.
fn rows() -> Vec<&'static Row> {
    [
        BASELINE,
        TIP_MASS,
        INERTIA_ROWS,
        FAST_ROWS,
        INITIAL_ROWS,
        AT_REST_ROWS,
    ]
    .iter()
    .flat_map(|g| g.iter())
    .collect()
}

fn num(x: f64) -> String {
    if !x.is_finite() {
        "–".into()
    } else if x == 0.0 || (1e-2..1e3).contains(&x.abs()) {
        format!("{x:.3}")
    } else {
        format!("{x:.2e}")
    }
}

fn agrees(ours: f64, paper: f64) -> bool {
    let ratio = ours / paper;
    ratio.is_finite() && (0.5..=2.0).contains(&ratio)
}

/// The reasons of the rows that differ, each once, in the order of the table, keyed A, B, …
fn reasons(s: &Study) -> Vec<(char, &'static Reason)> {
    let mut out: Vec<(char, &'static Reason)> = Vec::new();
    for r in rows() {
        let differs = (0..2).any(|m| !agrees((r.ours)(s, m), r.paper));
        if differs && !out.iter().any(|(_, x)| std::ptr::eq(*x, r.why)) {
            out.push(((b'A' + out.len() as u8) as char, r.why));
        }
    }
    out
}

/// The comparison table (Markdown), between the markers `<!-- table -->`, each row's reason
/// by its key; the reasons follow the table, each once.
pub fn table(s: &Study) -> String {
    let keys = reasons(s);
    let mut t = String::from("<!-- table -->\n| Fig. | the paper states | paper | ours, paper force model | ratio | ours, physical force model | ratio | why they differ (ratio outside ½–2) |\n|---|---|---|---|---|---|---|---|\n");
    for r in rows() {
        let unit = if r.unit.is_empty() {
            String::new()
        } else {
            format!(" {}", r.unit)
        };
        let mut cells = Vec::new();
        let mut ok = true;
        for m in 0..2 {
            let ours = (r.ours)(s, m);
            ok &= agrees(ours, r.paper);
            cells.push(format!("{}{unit} | {}", num(ours), num(ours / r.paper)));
        }
        let why = if ok {
            "agrees".to_string()
        } else {
            let k = keys
                .iter()
                .find(|(_, x)| std::ptr::eq(*x, r.why))
                .map(|(k, _)| *k)
                .unwrap_or('?');
            format!("[{k}]")
        };
        let _ = writeln!(
            t,
            "| {} | {} | {}{unit} | {} | {} | {why} |",
            r.figure,
            r.what,
            num(r.paper),
            cells[0],
            cells[1]
        );
    }
    t.push('\n');
    for (k, r) in &keys {
        let _ = writeln!(t, "- **[{k}]** {}.", (r.text)(s));
    }
    t.push_str("<!-- /table -->\n");
    t
}

/// The verdict, in a few lines: how many of the paper's figures ours reproduce, which hold and
/// which do not, and why (each reason once, by the key of the table's list).
pub fn verdict(s: &Study) -> String {
    let all = rows();
    let n = all.len();
    let holds = |m: usize| {
        all.iter()
            .filter(|r| agrees((r.ours)(s, m), r.paper))
            .count()
    };
    let mut v = format!(
        "Of the {n} figures the paper states, {} agree with ours within a factor of two on the paper's force model, {} on the physical one.\n\n",
        holds(0),
        holds(1)
    );
    let held: Vec<String> = all
        .iter()
        .filter(|r| agrees((r.ours)(s, PAPER_MODEL), r.paper))
        .map(|r| format!("{} {}", r.figure, r.what))
        .collect();
    let _ = writeln!(
        v,
        "- **Holds** on the paper's force model: {}.",
        if held.is_empty() {
            "none".to_string()
        } else {
            held.join("; ")
        }
    );
    let _ = writeln!(v, "- **Does not hold**, and why:");
    for (k, r) in reasons(s) {
        let count = all
            .iter()
            .filter(|x| std::ptr::eq(x.why, r) && (0..2).any(|m| !agrees((x.ours)(s, m), x.paper)))
            .count();
        let _ = writeln!(
            v,
            "  - [{k}] {} ({count} figure{}).",
            r.headline,
            if count == 1 { "" } else { "s" }
        );
    }
    v
}

/// Write `reproduction.md` and the panels of every case (PNG and SVG) into `out`.
pub fn write(s: &Study, out: &Path) -> Result<Vec<PathBuf>, ReproduceError> {
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| ReproduceError::Io { path, source }
    };
    std::fs::create_dir_all(out).map_err(io(out))?;
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# The paper's simulation study, reproduced\n\nGenerated by `flexhil reproduce --out docs/reproduction` (do not edit: `tests/e2e/reproduction.rs` checks that this table is what the command gives now). Every case runs {} s offline (`flexhil sim`'s lockstep at the 1 ms period) with the `pid` and the `rnn` law, on the paper's force model (the undeformed tip held, the force on the joints) and on the physical one (the deflected tip held, the force bends link 2; `docs/plant-model.md`). Errors are the ground truth's from t = 1 s (from the end of the force ramp in the physical model), except in the at-rest case, whose rows say \"start-up included\"; deflections and the force overshoot are over the whole run. Each \"ours\" is in the unit of the paper's figure beside it.\n",
        s.duration_s
    );
    let _ = writeln!(md, "## Verdict\n\n{}", verdict(s));
    let _ = writeln!(
        md,
        "## The cases\n\n| case | the paper's figures | what changes |\n|---|---|---|"
    );
    for c in &CASES {
        let _ = writeln!(md, "| {} | {} | {} |", c.name, c.figures, c.what);
    }
    let _ = writeln!(md, "\n## Each figure the paper states, beside ours\n");
    md.push_str(&table(s));
    let _ = writeln!(
        md,
        "\n## Figures of merit of every run\n\n{}",
        Figures::table_header()
    );
    for (c, case) in CASES.iter().enumerate() {
        for (m, model) in MODELS.iter().enumerate() {
            for (l, law) in ["PID", "RNN"].iter().enumerate() {
                let _ = writeln!(
                    md,
                    "{}",
                    s.runs[c][m][l]
                        .figures
                        .table_row(&format!("{} / {model} / {law}", case.name))
                );
            }
        }
    }
    let _ = writeln!(md, "\n## Panels\n\nEach case: the paper's four panels (joint errors, contact force, tip deflection), the force error scaled from t = 1 s on, and the torque each joint received. Blue: the RNN law (the paper's Fig. 5 and on); grey: the PID law (Fig. 4); black dashed: the force reference.\n");
    let mut written = vec![];
    for (c, case) in CASES.iter().enumerate() {
        for (m, model) in MODELS.iter().enumerate() {
            let stem = format!("{}_{model}", case.name);
            let title = format!("{} ({}), {model} force model", case.name, case.figures);
            let rnn = (&s.runs[c][m][RNN].trace, "RNN law");
            let pid = Some((&s.runs[c][m][PID].trace, "PID law"));
            let from_s = s.runs[c][m][RNN].figures.from_s;
            let limit = s.runs[c][m][RNN].torque_limit_n_m;
            let figure = crate::plot::Figure::panels(&title, rnn, pid, from_s, limit);
            crate::plot::png(out, &stem, PANELS, &figure).map_err(|message| {
                ReproduceError::Plot {
                    file: stem.clone(),
                    message,
                }
            })?;
            let _ = writeln!(md, "### {title}\n\n![{stem}]({stem}.png)\n");
            written.push(out.join(format!("{stem}.png")));
        }
    }
    let path = out.join("reproduction.md");
    std::fs::write(&path, md).map_err(io(&path))?;
    written.insert(0, path);
    Ok(written)
}
