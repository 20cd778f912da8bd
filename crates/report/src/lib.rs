//! `flexhil report RUN_DIR`: a run folder (HIL or offline) turned into `report.md` beside
//! its figures, each as PNG and SVG: the paper's four panels (a HIL run's with the offline
//! simulator's run of the same scenario beside it), and for a HIL run the timing histograms
//! (wake-up lateness, sensor → command latency; log axes, p50/p99/p99.9/max, the budget) and
//! the timing along the run (misses and skipped ticks marked). Held-command and safe-action
//! episodes are shaded on every panel.
#![deny(missing_docs)]

pub mod plot;
pub mod series;
pub mod shadow;

use flexhil_figures::Figures;
use flexhil_runfolder::{Mode, Run};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Figure sizes, pixels (the SVGs have the same).
pub mod size {
    /// The paper's four panels.
    pub const PANELS: (u32, u32) = (1200, 1500);
    /// The two timing histograms side by side.
    pub const HISTOGRAMS: (u32, u32) = (1400, 520);
    /// Timing along the run.
    pub const ALONG: (u32, u32) = (1200, 800);
}

/// Why a report could not be made.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// The run folder could not be read.
    #[error(transparent)]
    Run(#[from] flexhil_runfolder::RunFolderError),
    /// The offline comparison could not be simulated.
    #[error("the offline comparison: {0}")]
    Sim(#[from] flexhil_sim::SimError),
    /// A figure could not be drawn.
    #[error("drawing {file}: {message}")]
    Plot {
        /// The figure.
        file: String,
        /// What plotters said.
        message: String,
    },
    /// The report could not be written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
}

/// A written report.
#[derive(Debug, Clone)]
pub struct Report {
    /// `report.md`.
    pub markdown: PathBuf,
    /// Every figure written (PNG and SVG).
    pub figures: Vec<PathBuf>,
}

fn plot_err(stem: &str) -> impl FnOnce(String) -> ReportError + '_ {
    move |message| ReportError::Plot {
        file: stem.to_string(),
        message,
    }
}

fn figure_rows(out: &mut String, run: &Figures, offline: Option<&Figures>) {
    let rows: [(&str, f64, Option<f64>); 7] = [
        (
            "max abs e1 (rad)",
            run.max_abs_e1_rad,
            offline.map(|o| o.max_abs_e1_rad),
        ),
        (
            "max abs e2 (rad)",
            run.max_abs_e2_rad,
            offline.map(|o| o.max_abs_e2_rad),
        ),
        (
            "force error, min (N)",
            run.force_error_band_n[0],
            offline.map(|o| o.force_error_band_n[0]),
        ),
        (
            "force error, max (N)",
            run.force_error_band_n[1],
            offline.map(|o| o.force_error_band_n[1]),
        ),
        (
            "force overshoot (N)",
            run.force_overshoot_n,
            offline.map(|o| o.force_overshoot_n),
        ),
        (
            "max abs w_E, whole run (m)",
            run.max_abs_tip_deflection_all_m,
            offline.map(|o| o.max_abs_tip_deflection_all_m),
        ),
        (
            "min f_n (N)",
            run.min_contact_force_n,
            offline.map(|o| o.min_contact_force_n),
        ),
    ];
    match offline {
        Some(_) => {
            let _ = writeln!(out, "| figure (from t = {:.1} s) | this run | offline simulator | ratio |\n|---|---|---|---|", run.from_s);
        }
        None => {
            let _ = writeln!(
                out,
                "| figure (from t = {:.1} s) | this run |\n|---|---|",
                run.from_s
            );
        }
    }
    for (name, a, b) in rows {
        match b {
            Some(b) => {
                let ratio = if b != 0.0 {
                    format!("{:.2}", a / b)
                } else {
                    "–".into()
                };
                let _ = writeln!(out, "| {name} | {a:.3e} | {b:.3e} | {ratio} |");
            }
            None => {
                let _ = writeln!(out, "| {name} | {a:.3e} |");
            }
        }
    }
}

fn timing_table(out: &mut String, r: &flexhil_timing::TimingReport) {
    let _ = writeln!(
        out,
        "\n**{}**: {} ticks, {} deadline misses, {} skipped ticks\n\n| µs | min | mean | sd | p50 | p99 | p99.9 | max | over budget |\n|---|---|---|---|---|---|---|---|---|",
        r.process, r.ticks, r.deadline_misses, r.skipped_ticks
    );
    for s in &r.series {
        let over = match s.budget_ns {
            Some(b) => format!("{} > {:.0}", s.over_budget, b as f64 * 1e-3),
            None => "".into(),
        };
        let cells: Vec<String> = s.row_us().iter().map(|v| format!("{v:.1}")).collect();
        let _ = writeln!(
            out,
            "| {} | {} | {over} |",
            s.name.trim_end_matches("_ns"),
            cells.join(" | ")
        );
    }
}

/// Write the report of the run in `dir` into `out` (default: `dir`).
pub fn report(dir: &Path, out: Option<&Path>) -> Result<Report, ReportError> {
    let run = Run::open(dir)?;
    let out = out.unwrap_or(dir);
    std::fs::create_dir_all(out).map_err(|source| ReportError::Io {
        path: out.to_path_buf(),
        source,
    })?;
    let (trace, figures) = series::recorded(&run);
    let offline = match run.mode {
        Mode::Hil if !run.truth.is_empty() => Some(series::offline(&run, run.truth.len())?),
        _ => None,
    };
    let episodes = series::episodes(&run);
    let s = &run.scenario;
    let mode = match run.mode {
        Mode::Hil => "HIL (`flexhil run`)",
        Mode::Offline => "offline (`flexhil sim --out`)",
    };
    let title = format!(
        "{} run, {:?} law, {:?} contact, {:?} force model",
        if run.mode == Mode::Hil {
            "HIL"
        } else {
            "Offline"
        },
        s.controller.kind,
        s.contact.model,
        s.contact.force_model
    );
    let mut written = Vec::new();
    let mut md = String::new();
    let _ = writeln!(md, "# Run report: {}\n", dir.display());
    let _ = writeln!(
        md,
        "- mode: {mode}\n- scenario: {:?} law, {:?} contact, {:?} force model, {} modes, period {} ms\n- recorded: {} sensor samples, {} commands, {} ground-truth samples, {} events ({})",
        s.controller.kind,
        s.contact.model,
        s.contact.force_model,
        s.plant.modes,
        s.timing.control_period_s * 1e3,
        run.sensor.len(),
        run.command.len(),
        run.truth.len(),
        run.events.len(),
        run.recording.file_name().unwrap_or_default().to_string_lossy()
    );
    if let Some(m) = run.metadata.get("flexhil") {
        let g = |k: &str| m.get(k).cloned().unwrap_or_default();
        let _ = writeln!(
            md,
            "- flexhil {} ({}), host {}, kernel {}, {} × {}",
            g("version"),
            g("git_revision"),
            g("host"),
            g("kernel"),
            g("cpus"),
            g("cpu")
        );
        if run.mode == Mode::Hil {
            let _ = writeln!(
                md,
                "- real time: driver {}, controller {}",
                g("driver_rt"),
                g("controller_rt")
            );
        }
    }

    let _ = writeln!(md, "\n## Figures of merit (ground truth)\n");
    if run.truth.is_empty() {
        let _ = writeln!(
            md,
            "The driver published no ground truth (a real drive): no panels."
        );
    } else {
        figure_rows(&mut md, &figures, offline.as_ref().map(|o| &o.1));
        let stem = "panels";
        let main = (&trace, "this run");
        let off = offline
            .as_ref()
            .map(|o| (&o.0, "offline simulator, same scenario"));
        plot::both(
            out,
            stem,
            size::PANELS,
            |a| plot::panels(a, &title, main, off, &episodes),
            |a| plot::panels(a, &title, main, off, &episodes),
        )
        .map_err(plot_err(stem))?;
        written.extend([out.join("panels.png"), out.join("panels.svg")]);
        let _ = writeln!(
            md,
            "\n![the paper's four panels](panels.png)\n\n[SVG](panels.svg). Blue: this run; {}black dashed: the force reference; shaded: commands held (orange) and the safe action (red).",
            if offline.is_some() { "grey: the offline simulator on the same scenario (the cost of real timing is the gap); " } else { "" }
        );
    }
    if !episodes.is_empty() {
        let held: u64 = episodes
            .iter()
            .filter(|e| e.outcome == flexhil_signals::CommandOutcome::Held)
            .map(|e| e.ticks)
            .sum();
        let safe: u64 = episodes
            .iter()
            .filter(|e| e.outcome == flexhil_signals::CommandOutcome::SafeAction)
            .map(|e| e.ticks)
            .sum();
        let _ = writeln!(md, "\n{} episodes: {held} ticks held, {safe} ticks of safe action.\n\n| from (s) | to (s) | what | ticks |\n|---|---|---|---|", episodes.len());
        for e in episodes.iter().take(30) {
            let _ = writeln!(
                md,
                "| {:.3} | {:.3} | {:?} | {} |",
                e.from_s, e.to_s, e.outcome, e.ticks
            );
        }
        if episodes.len() > 30 {
            let _ = writeln!(md, "| … | | {} more | |", episodes.len() - 30);
        }
    }

    if run.mode == Mode::Hil {
        let _ = writeln!(md, "\n## Timing\n");
        for r in [&run.driver_timing, &run.controller_timing]
            .into_iter()
            .flatten()
        {
            timing_table(&mut md, r);
        }
        let wake = run
            .driver_timing
            .as_ref()
            .and_then(|r| r.series("wake_lateness_ns"));
        let s2c = run
            .controller_timing
            .as_ref()
            .and_then(|r| r.series("sensor_to_command_ns"));
        if let (Some(w), Some(l)) = (wake, s2c) {
            let stem = "timing-histograms";
            plot::both(
                out,
                stem,
                size::HISTOGRAMS,
                |a| plot::histograms(a, w, l),
                |a| plot::histograms(a, w, l),
            )
            .map_err(plot_err(stem))?;
            written.extend([
                out.join("timing-histograms.png"),
                out.join("timing-histograms.svg"),
            ]);
            let _ = writeln!(md, "\n![timing histograms](timing-histograms.png)\n\n[SVG](timing-histograms.svg). Log axes; dashed: p50, p99, p99.9, max; red: the period, the budget.");
        }
        let a = series::along(&run);
        let stem = "timing-along-run";
        let period_us = run.period_s() * 1e6;
        let t = "Timing along the run";
        plot::both(
            out,
            stem,
            size::ALONG,
            |x| plot::along(x, t, &a, period_us, &episodes),
            |x| plot::along(x, t, &a, period_us, &episodes),
        )
        .map_err(plot_err(stem))?;
        written.extend([
            out.join("timing-along-run.png"),
            out.join("timing-along-run.svg"),
        ]);
        let _ = writeln!(
            md,
            "\n![timing along the run](timing-along-run.png)\n\n[SVG](timing-along-run.svg). {} deadline misses (×), {} skipped ticks (▲).",
            a.misses_s.len(),
            a.skipped.iter().map(|s| s.1).sum::<f64>()
        );
    }
    // the model beside the drive: recorded by the shadow, or replayed from the recording
    if run.mode == Mode::Hil {
        if let Some(sh) = shadow::of(&run) {
            written.extend(shadow::section(&mut md, &run, &sh, out).map_err(plot_err("shadow"))?);
        }
    }
    let markdown = out.join("report.md");
    std::fs::write(&markdown, md).map_err(|source| ReportError::Io {
        path: markdown.clone(),
        source,
    })?;
    Ok(Report {
        markdown,
        figures: written,
    })
}
