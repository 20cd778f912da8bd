//! `flexhil reproduce`: the paper's simulation study (section VI) offline. Each of its cases
//! (Figs. 4–9) runs with the `pid` and the `rnn` law, on the paper's force model and on the
//! physical one; every figure the paper states in its text is set beside ours with the ratio
//! and, where they differ by more than a factor of two, the reason (`docs/control.md`).
//! `reproduction.md` holds the table and the panels of every case (RNN in blue, PID in grey).
#![deny(missing_docs)]

use flexhil_config::{ControllerKind, Scenario};
use flexhil_figures::{Figures, Metrics};
use flexhil_report::series::Trace;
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
pub const CASES: [Case; 5] = [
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
];

/// Size of each case's panels, pixels (PNG only: the copy under `docs/` is committed).
pub const PANELS: (u32, u32) = (1400, 1500);

/// The two force models, in the order of [`Case::files`].
pub const MODELS: [&str; 2] = ["paper", "physical"];

/// Why the study could not be run.
#[derive(Debug, thiserror::Error)]
pub enum ReproduceError {
    /// A case's scenario does not load.
    #[error(transparent)]
    Config(#[from] flexhil_config::ConfigError),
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
}

/// Every run: `[case][model][law]`, law 0 = PID, 1 = RNN.
pub struct Study {
    /// The outcomes.
    pub runs: Vec<[[Outcome; 2]; 2]>,
    /// Simulated seconds per run.
    pub duration_s: f64,
}

fn simulate(s: &Scenario, duration_s: f64) -> Result<Outcome, ReproduceError> {
    let mut sim = flexhil_sim::Simulation::new(s)?;
    let mut m = Metrics::new(s);
    let mut trace = Trace::default();
    sim.run(duration_s, |r| {
        m.add(&r.truth);
        trace.push(&m, &r.truth);
    });
    Ok(Outcome {
        figures: m.figures(),
        trace,
        amplitude_rad: s.reference.amplitude_rad,
        torque_limit_n_m: s.plant.torque_limit_n_m,
    })
}

/// Run every case of [`CASES`] from the scenario files under `config_dir` for `duration_s`;
/// `progress(done, total)` after each run.
pub fn run(
    config_dir: &Path,
    duration_s: f64,
    mut progress: impl FnMut(usize, usize),
) -> Result<Study, ReproduceError> {
    let total = CASES.len() * 4;
    let mut runs = Vec::new();
    let mut done = 0;
    for case in &CASES {
        let mut by_model = Vec::new();
        for file in case.files {
            let base = Scenario::load(&config_dir.join(file))?;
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

/// One figure the paper states.
struct Row {
    figure: &'static str,
    what: &'static str,
    paper: f64,
    unit: &'static str,
    ours: Ours,
    why: &'static str,
}

const BASE: usize = 0;
const TIP: usize = 1;
const INERTIA: usize = 2;
const FAST: usize = 3;
const INITIAL: usize = 4;
const PID: usize = 0;
const RNN: usize = 1;

fn f(s: &Study, case: usize, model: usize, law: usize) -> &Figures {
    &s.runs[case][model][law].figures
}
fn pct(s: &Study, case: usize, model: usize, x: f64) -> f64 {
    100.0 * x / s.runs[case][model][RNN].amplitude_rad
}
fn band(x: &Figures) -> f64 {
    x.force_error_band_n[0]
        .abs()
        .max(x.force_error_band_n[1].abs())
}

const WHY_ERRORS: &str = "the reference is slow (ν̈1d ≤ 4.7e-3 rad/s²): PD with kp1 = 100 alone leaves 3e-5 rad and the RNN less; the paper's errors are reachable by any law with kp1 ≥ 30 (docs/control.md, Results)";
const WHY_PID_TRANSIENT: &str = "the run starts on the reference at its velocity (no jolt) and the figures are taken from t = 1 s: there is no 0.02 rad start-up transient to see";
const WHY_DEFLECTION: &str = "paper model: the beam is driven only by the joints' accelerations, ~1e-5 m once the start is smooth; the paper's 0.5 mm is start-up ringing. Physical model: the static bend of the 10 N itself, 0.10 m (docs/control.md)";
const WHY_RATIO: &str = "both laws deflect alike: the deflection is the slow reference's forcing, which no law changes; the paper's one third is start-up ringing (docs/control.md)";
const WHY_OVERSHOOT: &str = "paper model: the force follows τ2 within one tick, the overshoot is the first tick's residual; physical model: the 4 s ramp sets the rise (docs/control.md)";
const WHY_FORCE: &str = "the force loop closes within a tick on the rigid contact: the error band is far inside the paper's";
const WHY_INITIAL: &str = "paper model: the jolt of the 0.02 rad error rings the undamped first mode (3 mm), against a smooth baseline of 2e-5 m with no ringing at all; physical model: the static bend of the 10 N (0.10 m) dominates both";
const WHY_INITIAL_DEFLECTION: &str = "paper model: the jolt of the 0.02 rad error rings the undamped first mode at 3 mm (the paper: 1.5 mm); physical model: the static bend of the 10 N itself, 0.10 m";
const WHY_UNCHANGED: &str = "paper model: the tip mass is the beam's inertial load under the same joint accelerations, so its small (2e-5 m) deflection doubles with it; physical model: the static bend of the force, unchanged";

fn rows() -> Vec<Row> {
    vec![
        Row { figure: "Fig. 4", what: "PID: joint-1 error amplitude", paper: 0.02, unit: "rad", ours: |s, m| f(s, BASE, m, PID).max_abs_e1_rad, why: WHY_PID_TRANSIENT },
        Row { figure: "Fig. 4", what: "PID: force error within ±", paper: 0.2, unit: "N", ours: |s, m| band(f(s, BASE, m, PID)), why: WHY_FORCE },
        Row { figure: "Fig. 4", what: "PID: max tip deflection", paper: 1.5e-3, unit: "m", ours: |s, m| f(s, BASE, m, PID).max_abs_tip_deflection_all_m, why: WHY_DEFLECTION },
        Row { figure: "Fig. 5", what: "RNN: joint-1 error within ±", paper: 1e-4, unit: "rad", ours: |s, m| f(s, BASE, m, RNN).max_abs_e1_rad, why: WHY_ERRORS },
        Row { figure: "Fig. 5", what: "RNN: joint-2 error within ±", paper: 6e-4, unit: "rad", ours: |s, m| f(s, BASE, m, RNN).max_abs_e2_rad, why: WHY_ERRORS },
        Row { figure: "Fig. 5", what: "RNN: force error within ±", paper: 0.2, unit: "N", ours: |s, m| band(f(s, BASE, m, RNN)), why: WHY_FORCE },
        Row { figure: "Fig. 5", what: "RNN: force overshoot", paper: 0.4, unit: "N", ours: |s, m| f(s, BASE, m, RNN).force_overshoot_n, why: WHY_OVERSHOOT },
        Row { figure: "Fig. 5", what: "RNN: max tip deflection", paper: 5e-4, unit: "m", ours: |s, m| f(s, BASE, m, RNN).max_abs_tip_deflection_all_m, why: WHY_DEFLECTION },
        Row { figure: "Figs. 4, 5", what: "RNN deflection / PID deflection (\"one third\")", paper: 1.0 / 3.0, unit: "", ours: |s, m| f(s, BASE, m, RNN).max_abs_tip_deflection_all_m / f(s, BASE, m, PID).max_abs_tip_deflection_all_m, why: WHY_RATIO },
        Row { figure: "Fig. 6", what: "tip mass: max joint-1 error", paper: 1.5e-3, unit: "rad", ours: |s, m| f(s, TIP, m, RNN).max_abs_e1_rad, why: WHY_ERRORS },
        Row { figure: "Fig. 6", what: "tip mass: max joint-1 error, % of the amplitude", paper: 0.5, unit: "%", ours: |s, m| pct(s, TIP, m, f(s, TIP, m, RNN).max_abs_e1_rad), why: WHY_ERRORS },
        Row { figure: "Fig. 6", what: "tip mass: max joint-2 error", paper: 1.5e-3, unit: "rad", ours: |s, m| f(s, TIP, m, RNN).max_abs_e2_rad, why: WHY_ERRORS },
        Row { figure: "Fig. 6", what: "tip mass: deflection / baseline's (\"nearly unchanged\")", paper: 1.0, unit: "", ours: |s, m| f(s, TIP, m, RNN).max_abs_tip_deflection_all_m / f(s, BASE, m, RNN).max_abs_tip_deflection_all_m, why: WHY_UNCHANGED },
        Row { figure: "Fig. 7", what: "J1: max joint-1 error", paper: 1.5e-3, unit: "rad", ours: |s, m| f(s, INERTIA, m, RNN).max_abs_e1_rad, why: WHY_ERRORS },
        Row { figure: "Fig. 7", what: "J1: max joint-1 error, % of the amplitude", paper: 0.5, unit: "%", ours: |s, m| pct(s, INERTIA, m, f(s, INERTIA, m, RNN).max_abs_e1_rad), why: WHY_ERRORS },
        Row { figure: "Fig. 7", what: "J1: max joint-2 error", paper: 1.5e-3, unit: "rad", ours: |s, m| f(s, INERTIA, m, RNN).max_abs_e2_rad, why: WHY_ERRORS },
        Row { figure: "Fig. 7", what: "J1: deflection / baseline's (\"nearly unchanged\")", paper: 1.0, unit: "", ours: |s, m| f(s, INERTIA, m, RNN).max_abs_tip_deflection_all_m / f(s, BASE, m, RNN).max_abs_tip_deflection_all_m, why: WHY_UNCHANGED },
        Row { figure: "Fig. 8", what: "doubled velocity: max joint-1 error", paper: 2e-3, unit: "rad", ours: |s, m| f(s, FAST, m, RNN).max_abs_e1_rad, why: WHY_ERRORS },
        Row { figure: "Fig. 8", what: "doubled velocity: max joint-1 error, % of the amplitude", paper: 0.45, unit: "%", ours: |s, m| pct(s, FAST, m, f(s, FAST, m, RNN).max_abs_e1_rad), why: WHY_ERRORS },
        Row { figure: "Fig. 8", what: "doubled velocity: max joint-2 error", paper: 3.8e-3, unit: "rad", ours: |s, m| f(s, FAST, m, RNN).max_abs_e2_rad, why: WHY_ERRORS },
        Row { figure: "Fig. 8", what: "doubled velocity: max joint-2 error, % of the amplitude", paper: 0.85, unit: "%", ours: |s, m| pct(s, FAST, m, f(s, FAST, m, RNN).max_abs_e2_rad), why: WHY_ERRORS },
        Row { figure: "Fig. 8", what: "doubled velocity: max tip deflection", paper: 1.5e-3, unit: "m", ours: |s, m| f(s, FAST, m, RNN).max_abs_tip_deflection_all_m, why: WHY_DEFLECTION },
        Row { figure: "Fig. 9", what: "initial error, % of the amplitude (an input)", paper: 5.7, unit: "%", ours: |s, m| pct(s, INITIAL, m, 0.02), why: "the paper's amplitude for this percentage is not the 0.3 rad of its reference" },
        Row { figure: "Fig. 9", what: "initial error: max joint-1 error / baseline's (\"almost not affected\")", paper: 1.0, unit: "", ours: |s, m| f(s, INITIAL, m, RNN).max_abs_e1_rad / f(s, BASE, m, RNN).max_abs_e1_rad, why: "the error decays over seconds from 0.02 rad, against a baseline of 3e-7 rad: unaffected in the paper's scale (1e-4 rad), not in ours" },
        Row { figure: "Fig. 9", what: "initial error: max tip deflection", paper: 1.5e-3, unit: "m", ours: |s, m| f(s, INITIAL, m, RNN).max_abs_tip_deflection_all_m, why: WHY_INITIAL_DEFLECTION },
        Row { figure: "Fig. 9", what: "initial error: deflection / baseline's (\"tripled\")", paper: 3.0, unit: "", ours: |s, m| f(s, INITIAL, m, RNN).max_abs_tip_deflection_all_m / f(s, BASE, m, RNN).max_abs_tip_deflection_all_m, why: WHY_INITIAL },
    ]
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

fn cell(ours: f64, paper: f64) -> (String, String, bool) {
    let ratio = ours / paper;
    let agrees = ratio.is_finite() && (0.5..=2.0).contains(&ratio);
    (num(ours), num(ratio), agrees)
}

/// The comparison table (Markdown), between the markers `<!-- table -->`.
pub fn table(s: &Study) -> String {
    let mut t = String::from("<!-- table -->\n| Fig. | the paper states | paper | ours, paper force model | ratio | ours, physical force model | ratio | where they differ (ratio outside ½–2), why |\n|---|---|---|---|---|---|---|---|\n");
    for r in rows() {
        let (a, ra, oka) = cell((r.ours)(s, 0), r.paper);
        let (b, rb, okb) = cell((r.ours)(s, 1), r.paper);
        let why = if oka && okb { "agrees" } else { r.why };
        let unit = if r.unit.is_empty() {
            String::new()
        } else {
            format!(" {}", r.unit)
        };
        let _ = writeln!(
            t,
            "| {} | {} | {}{unit} | {a} | {ra} | {b} | {rb} | {why} |",
            r.figure,
            r.what,
            num(r.paper)
        );
    }
    t.push_str("<!-- /table -->\n");
    t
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
        "# The paper's simulation study, reproduced\n\nGenerated by `flexhil reproduce --out docs/reproduction` (do not edit: `tests/e2e/reproduction.rs` checks that this table is what the command gives now). Every case runs {} s offline (`flexhil sim`'s lockstep at the 1 ms period) with the `pid` and the `rnn` law, on the paper's force model (the undeformed tip held, the force on the joints) and on the physical one (the deflected tip held, the force bends link 2; `docs/plant-model.md`). Errors are the ground truth's from t = 1 s (after the force ramp in the physical model); deflections over the whole run.\n",
        s.duration_s
    );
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
    let _ = writeln!(md, "\n## Panels\n\nBlue: the RNN law (the paper's Fig. 5 and on); grey: the PID law (Fig. 4); black dashed: the force reference.\n");
    let mut written = vec![];
    for (c, case) in CASES.iter().enumerate() {
        for (m, model) in MODELS.iter().enumerate() {
            let stem = format!("{}_{model}", case.name);
            let title = format!("{} ({}), {model} force model", case.name, case.figures);
            let rnn = (&s.runs[c][m][RNN].trace, "RNN law");
            let pid = Some((&s.runs[c][m][PID].trace, "PID law"));
            let from_s = s.runs[c][m][RNN].figures.from_s;
            let limit = s.runs[c][m][RNN].torque_limit_n_m;
            flexhil_report::plot::png(out, &stem, PANELS, |a| {
                flexhil_report::plot::panels(a, &title, rnn, pid, from_s, limit)
            })
            .map_err(|message| ReproduceError::Plot {
                file: stem.clone(),
                message,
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
