//! `flexhil report RUN_DIR`: a run folder (HIL or offline) turned into `report.md` beside
//! its figures, each as PNG and SVG: the control panels — each joint's angle against its
//! reference (`ν1d`, `Ψ(ν1d)`), the paper's four (joint errors, contact force and its
//! reference, tip deflection), the force error scaled after the start, the torque of each
//! joint (commanded, applied, the limit) — drawn from the ground truth of an emulated drive and
//! from the sensor samples and the controller's telemetry (a real drive's run has only these),
//! a HIL run's beside the offline simulator's run of the same scenario; the networks of the
//! `rnn` law (outputs, learning errors, learning rates); the spectra of the force error and the
//! tip deflection with the flexible link's modes marked; for a HIL run the timing histograms
//! (wake-up lateness, sensor → command latency; log axes, p50/p99/p99.9/max, the budget) and
//! the timing along the run (the same wake lateness; misses, skipped ticks and unanswered
//! samples marked). Held-command and safe-action episodes are shaded on every panel.
#![deny(missing_docs)]

pub mod attribution;
pub mod command;
pub mod plot;
pub mod series;
pub mod shadow;
pub mod spectrum;

use flexhil_runfolder::{Mode, Run};
use flexhil_scenario::figures::Figures;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Figure sizes, pixels (the SVGs have the same).
pub mod size {
    /// The control panels (the angles and their references, the paper's four, the force
    /// error, the torques).
    pub const PANELS: (u32, u32) = (1600, 2200);
    /// The networks' outputs, learning errors and learning rates.
    pub const NETWORKS: (u32, u32) = (1600, 1200);
    /// The spectra of the force error and the tip deflection.
    pub const SPECTRUM: (u32, u32) = (1400, 1000);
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

/// A figure of merit as text: three significant digits, plain below 1e4 and from 1e-2,
/// else with an exponent; `0` for zero, `–` for none.
pub fn num(x: f64) -> String {
    if !x.is_finite() {
        "–".into()
    } else if x == 0.0 {
        "0".into()
    } else if (1e-2..1e4).contains(&x.abs()) {
        let d = (2 - x.abs().log10().floor() as i32).clamp(0, 4) as usize;
        format!("{x:.d$}")
    } else {
        format!("{x:.2e}")
    }
}

/// A time in seconds without trailing zeros: `1`, `0.5`, `4.25`.
pub fn secs(t: f64) -> String {
    let s = format!("{t:.3}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// One row of the figures table: its name, its window, and the value of each column.
type FigureRow = (&'static str, String, fn(&Figures) -> f64);

fn figure_rows(out: &mut String, columns: &[(&str, &Figures)], ratio: Option<(usize, usize)>) {
    let from = columns.first().map(|c| c.1.from_s).unwrap_or(1.0);
    let window = format!("from t = {} s", secs(from));
    let rows: [FigureRow; 8] = [
        ("max abs e1 (rad)", window.clone(), |f| f.max_abs_e1_rad),
        ("max abs e2 (rad)", window.clone(), |f| f.max_abs_e2_rad),
        ("force error f_d − f_n, min (N)", window.clone(), |f| {
            f.force_error_band_n[0]
        }),
        ("force error f_d − f_n, max (N)", window.clone(), |f| {
            f.force_error_band_n[1]
        }),
        ("max abs w_E (m)", window.clone(), |f| {
            f.max_abs_tip_deflection_m
        }),
        ("max abs w_E (m)", "whole run".into(), |f| {
            f.max_abs_tip_deflection_all_m
        }),
        (
            "force overshoot max(f_n − f_d) (N)",
            "whole run".into(),
            |f| f.force_overshoot_n,
        ),
        (
            "min f_n (N)",
            "whole run, after the first command".into(),
            |f| f.min_contact_force_n,
        ),
    ];
    let mut head = String::from("| figure | over |");
    let mut rule = String::from("|---|---|");
    for (name, _) in columns {
        head.push_str(&format!(" {name} |"));
        rule.push_str("---|");
    }
    if let Some((a, b)) = ratio {
        head.push_str(&format!(" {} / {} |", columns[a].0, columns[b].0));
        rule.push_str("---|");
    }
    let _ = writeln!(out, "{head}\n{rule}");
    for (name, over, get) in rows {
        let mut line = format!("| {name} | {over} |");
        for (_, f) in columns {
            line.push_str(&format!(" {} |", num(get(f))));
        }
        if let Some((a, b)) = ratio {
            let (x, y) = (get(columns[a].1), get(columns[b].1));
            let r = if x.is_finite() && y.is_finite() && y != 0.0 {
                num(x / y)
            } else {
                "–".into()
            };
            line.push_str(&format!(" {r} |"));
        }
        let _ = writeln!(out, "{line}");
    }
}

fn timing_table(out: &mut String, r: &flexhil_rt::timing::TimingReport) {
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

/// The scenario in plain words: `the RNN law (the paper's), rigid contact, the paper's force
/// model`.
pub fn scenario_words(s: &flexhil_scenario::config::Scenario) -> String {
    use flexhil_scenario::config::{ContactKind, ControllerKind, ForceModelKind};
    let law = match s.controller.kind {
        ControllerKind::Rnn => "the RNN law (the paper's)",
        ControllerKind::Pid => "the PID law (the paper's baseline)",
        ControllerKind::OpenLoop => "open-loop torques",
        ControllerKind::PdHold => "a PD hold",
    };
    let contact = match s.contact.model {
        ContactKind::Rigid => "rigid contact",
        ContactKind::Compliant => "a compliant wall",
        ContactKind::None => "no contact",
    };
    let model = match s.contact.force_model {
        ForceModelKind::Paper => "the paper's force model",
        ForceModelKind::Physical => "the physical force model",
    };
    format!("{law}, {contact}, {model}")
}

/// The real-time settings of a run's processes (`realtime.json`, written by `flexhil run`).
pub use flexhil_rt::run_files::REALTIME;

fn realtime_lines(md: &mut String, run: &Run) {
    let path = run.dir.join(REALTIME);
    let status: Option<Vec<flexhil_rt::RtStatus>> = std::fs::read_to_string(&path)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok());
    match status {
        Some(v) => {
            for st in v {
                let _ = writeln!(md, "- real time, {st}");
            }
        }
        None => {
            if let Some(m) = run.metadata.get("flexhil") {
                for (k, who) in [("driver_rt", "driver"), ("controller_rt", "controller")] {
                    if let Some(v) = m.get(k) {
                        let _ = writeln!(
                            md,
                            "- real time, {who}: asked for {v} (whether granted: not recorded)"
                        );
                    }
                }
            }
        }
    }
}

/// Write the report of the run in `dir` into `out` (default: `dir`).
pub fn report(dir: &Path, out: Option<&Path>) -> Result<Report, ReportError> {
    let run = Run::open(dir)?;
    let out = out.unwrap_or(dir);
    // the report says what the run's files say: it is as private as they are
    flexhil_rt::private_as(dir);
    std::fs::create_dir_all(out).map_err(|source| ReportError::Io {
        path: out.to_path_buf(),
        source,
    })?;
    let mut d = Draft::new(&run, out)?;
    d.header(dir);
    d.parameters();
    d.control()?;
    d.episodes();
    if run.mode == Mode::Hil {
        d.timing()?;
        // the model beside the drive: recorded by the shadow, or replayed from the recording
        if let Some(sh) = shadow::of(&run) {
            let files = shadow::section(&mut d.md, &run, &sh, out).map_err(plot_err("shadow"))?;
            d.written.extend(files);
        }
    }
    let markdown = out.join(flexhil_runfolder::files::REPORT);
    std::fs::write(&markdown, d.md).map_err(|source| ReportError::Io {
        path: markdown.clone(),
        source,
    })?;
    keep_private(dir, std::iter::once(&markdown).chain(&d.written))?;
    Ok(Report {
        markdown,
        figures: d.written,
    })
}

/// Files of a report made owner-only (0600) when the run folder `dir` is (0700, as `flexhil
/// run` makes it): the umask covers new files, this an older report's files written over.
fn keep_private<'a>(
    dir: &Path,
    files: impl Iterator<Item = &'a PathBuf>,
) -> Result<(), ReportError> {
    use std::os::unix::fs::PermissionsExt as _;
    let private = std::fs::metadata(dir).is_ok_and(|m| m.permissions().mode() & 0o077 == 0);
    if !private {
        return Ok(());
    }
    for f in files {
        std::fs::set_permissions(f, std::fs::Permissions::from_mode(0o600)).map_err(|source| {
            ReportError::Io {
                path: f.clone(),
                source,
            }
        })?;
    }
    Ok(())
}

/// A source of the spectra: its colour, its legend text, and the times and values of its
/// force error and its tip deflection.
type SpectrumSource<'a> = (plot::Rgb, &'static str, [(&'a [f64], Vec<f64>); 2]);

/// A report being written: the run's series, read once, and the Markdown and figures so far.
struct Draft<'a> {
    run: &'a Run,
    out: &'a Path,
    has_truth: bool,
    /// The ground truth's panels and figures.
    trace: series::Trace,
    figures: Figures,
    measured: series::Measured,
    /// The offline simulator's twin of a HIL run with ground truth.
    offline: Option<(series::Trace, Figures)>,
    episodes: Vec<series::Episode>,
    along: series::Along,
    /// Figures are taken from this time on, s.
    from_s: f64,
    title: String,
    md: String,
    written: Vec<PathBuf>,
}

impl<'a> Draft<'a> {
    /// Read every series the report draws from the run (and simulate its offline twin).
    fn new(run: &'a Run, out: &'a Path) -> Result<Self, ReportError> {
        let has_truth = !run.truth.is_empty();
        let (trace, figures) = series::recorded(run);
        let offline = match run.mode {
            Mode::Hil if has_truth => Some(series::offline(run, trace.t_s.len())?),
            _ => None,
        };
        let title = format!(
            "{} run: {}",
            if run.mode == Mode::Hil {
                "HIL"
            } else {
                "Offline"
            },
            scenario_words(&run.scenario)
        );
        Ok(Draft {
            run,
            out,
            has_truth,
            trace,
            figures,
            measured: series::measured(run),
            offline,
            episodes: series::episodes(run),
            along: series::along(run),
            from_s: flexhil_scenario::figures::Metrics::new(&run.scenario).from_s,
            title,
            md: String::new(),
            written: Vec::new(),
        })
    }

    /// The title and the run's particulars: mode, driver, scenario, what was recorded, the
    /// machine, the real-time settings, damage.
    fn header(&mut self, dir: &Path) {
        let (run, md) = (self.run, &mut self.md);
        let s = &run.scenario;
        let mode = match run.mode {
            Mode::Hil => "HIL (`flexhil run`)",
            Mode::Offline => "offline (`flexhil sim --out`)",
        };
        let _ = writeln!(md, "# Run report: {}\n", dir.display());
        let driver = match (run.mode, self.has_truth) {
            (Mode::Offline, _) => "the offline simulator (plant and controller in one process)",
            (Mode::Hil, true) => "emulated (`plant-emulator`: the ground truth is recorded)",
            (Mode::Hil, false) => {
                "a driver without ground truth (a real drive, or an emulation of its own): the panels come from its sensor samples and the controller's telemetry"
            }
        };
        let _ = writeln!(
            md,
            "- mode: {mode}\n- driver: {driver}\n- scenario: {}, {} beam modes, period {} ms\n- recorded: {} sensor samples, {} commands, {} ground-truth samples, {} events ({})",
            scenario_words(s),
            s.plant.modes,
            secs(s.timing.control_period_s * 1e3),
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
                "- flexhil {} (revision {}), host {}, kernel {}, {} × {}",
                g("version"),
                g("git_revision"),
                g("host"),
                g("kernel"),
                g("cpus"),
                g("cpu")
            );
        }
        if run.mode == Mode::Hil {
            realtime_lines(md, run);
        }
        if let Some(d) = &run.damage {
            let _ = writeln!(
                md,
                "- the recording is damaged ({d}): this report is of its readable part; `flexhil recover {}` writes that into a complete file",
                run.recording.display()
            );
        }
    }

    /// `## Live parameter changes`: each change the controller applied or refused while the
    /// loop ran, in the run's time (none: no section). The figures and panels below judge
    /// the force and the tracking against the set-point and amplitude of the moment.
    fn parameters(&mut self) {
        use flexhil_wire::EventKind;
        let (run, md) = (self.run, &mut self.md);
        // applied by the controller, refused by it or by the live view before it
        let changes: Vec<_> = run
            .events
            .iter()
            .filter(|e| {
                e.kind == EventKind::ParameterSet as u32
                    || e.kind == EventKind::ParameterRefused as u32
            })
            .collect();
        if changes.is_empty() {
            return;
        }
        let _ = writeln!(md, "\n## Live parameter changes\n");
        for e in changes {
            let applied = e.kind == EventKind::ParameterSet as u32;
            let what = flexhil_scenario::config::live::change_words(
                e.code,
                e.value,
                applied,
                Some(&run.scenario),
            );
            let _ = writeln!(md, "- at t = {:.3} s {what}", run.time_s(e.t_mono_ns));
        }
    }

    /// `## Control`: the figures of merit of each source side by side, and the control panels.
    fn control(&mut self) -> Result<(), ReportError> {
        let _ = writeln!(self.md, "\n## Control\n");
        let measured_figures = self.measured.figures(self.from_s);
        let mut columns: Vec<(&str, &Figures)> = Vec::new();
        if self.has_truth {
            columns.push(("ground truth", &self.figures));
        }
        if !self.measured.t_s.is_empty() {
            columns.push(("measured", &measured_figures));
        }
        if let Some(o) = &self.offline {
            columns.push(("offline simulator", &o.1));
        }
        let ratio = self.offline.as_ref().map(|_| (0, columns.len() - 1));
        if columns.is_empty() {
            let _ = writeln!(
                self.md,
                "Nothing to draw: the recording holds neither ground truth nor telemetry."
            );
            return Ok(());
        }
        let _ = writeln!(
            self.md,
            "Figures of merit ({}measured: the sensor samples as the controller saw them, its errors and its force estimate):\n",
            if self.has_truth {
                "ground truth: the emulated arm's state; "
            } else {
                ""
            }
        );
        figure_rows(&mut self.md, &columns, ratio);
        self.panels()?;
        self.networks()?;
        self.spectrum()
    }

    /// Write picture `stem` (PNG and SVG) and note both files.
    fn picture(
        out: &Path,
        written: &mut Vec<PathBuf>,
        (stem, size): (&str, (u32, u32)),
        p: &impl plot::Picture,
    ) -> Result<(), ReportError> {
        plot::both(out, stem, size, p).map_err(plot_err(stem))?;
        written.extend([
            out.join(format!("{stem}.png")),
            out.join(format!("{stem}.svg")),
        ]);
        Ok(())
    }

    /// The networks of the paper's law as the controller recorded them (the `rnn` law only:
    /// the PID law has none).
    fn networks(&mut self) -> Result<(), ReportError> {
        use flexhil_scenario::config::ControllerKind;
        if self.run.scenario.controller.kind != ControllerKind::Rnn || self.measured.t_s.is_empty()
        {
            return Ok(());
        }
        let stem = flexhil_runfolder::files::NETWORKS;
        let title = format!("The networks of the law: {}", self.title);
        let fig = plot::Figure::networks(&title, &self.measured, &self.episodes);
        Self::picture(self.out, &mut self.written, (stem, size::NETWORKS), &fig)?;
        let _ = writeln!(
            self.md,
            "\n![the networks]({stem}.png)\n\n[SVG]({stem}.svg). Each joint's network as the controller recorded it: its output N (the torque it adds to the law), its learning error ε (what it learns from) and its learning rates α1, α2, α3; a series constant over the run is said in words."
        );
        Ok(())
    }

    /// The series the spectra are of: the offline twin's, and the truth's (else the
    /// measured).
    fn spectrum_sources(&self) -> Vec<SpectrumSource<'_>> {
        let mut v: Vec<SpectrumSource<'_>> = Vec::new();
        if let Some((o, _)) = &self.offline {
            let e = [
                (&o.t_s[..], o.force_error_n()),
                (&o.t_s[..], o.w_e_m.clone()),
            ];
            v.push((plot::colour::OTHER, "offline simulator, same scenario", e));
        }
        if self.has_truth {
            let t = &self.trace;
            let e = [
                (&t.t_s[..], t.force_error_n()),
                (&t.t_s[..], t.w_e_m.clone()),
            ];
            v.push((plot::colour::ARM, "ground truth (the emulated arm)", e));
        } else if !self.measured.t_s.is_empty() {
            let m = &self.measured;
            let e = [
                (&m.t_s[..], m.force_error_n()),
                (&m.w_t_s[..], m.w_e_m.clone()),
            ];
            v.push((
                plot::colour::CONTROLLER,
                "measured (the sensors as the controller saw them)",
                e,
            ));
        }
        v
    }

    /// The frequency view: the amplitude spectra of the force error and the tip deflection
    /// from the figures' window on, the flexible link's natural frequencies marked.
    fn spectrum(&mut self) -> Result<(), ReportError> {
        let period = self.run.period_s();
        let from = self.from_s;
        let modes = spectrum::mode_frequencies_hz(&self.run.scenario);
        let sources = self.spectrum_sources();
        let panel = |i: usize, title: &str, symbol: &str, unit| plot::SpectrumPanel {
            title: title.into(),
            symbol: symbol.into(),
            unit,
            lines: sources
                .iter()
                .filter_map(|(c, label, s)| {
                    let (t, y) = &s[i];
                    spectrum::amplitude(t, y, from, period).map(|spectrum| plot::SpectrumLine {
                        colour: *c,
                        label: label.to_string(),
                        spectrum,
                    })
                })
                .collect(),
        };
        let panels = vec![
            panel(
                0,
                "Force error  f_d − f_n",
                "f_d − f_n",
                plot::Unit::MilliNewton,
            ),
            panel(1, "Tip deflection  w_E", "w_E", plot::Unit::MicroMetre),
        ];
        if panels.iter().all(|p| p.lines.is_empty()) {
            return Ok(());
        }
        let stem = flexhil_runfolder::files::SPECTRUM;
        let title = format!("Spectra from t = {} s: {}", secs(from), self.title);
        let pic = plot::Spectra {
            title: &title,
            panels,
            modes_hz: modes.clone(),
        };
        Self::picture(self.out, &mut self.written, (stem, size::SPECTRUM), &pic)?;
        let named: Vec<String> = modes
            .iter()
            .enumerate()
            .map(|(i, f)| format!("mode {} at {:.2} Hz", i + 1, f))
            .collect();
        let _ = writeln!(
            self.md,
            "\n![the spectra]({stem}.png)\n\n[SVG]({stem}.svg). Amplitude spectra (Hann window, mean and trend removed) of the force error and the tip deflection from t = {} s on; dashed red: the flexible link's natural frequencies ({}).",
            secs(from),
            named.join(", ")
        );
        Ok(())
    }

    /// The control panels (PNG and SVG) and the words under them.
    fn panels(&mut self) -> Result<(), ReportError> {
        let stem = flexhil_runfolder::files::PANELS;
        let truth_label = "ground truth (the emulated arm; torque: applied)";
        let c = plot::Control {
            truth: self.has_truth.then_some((&self.trace, truth_label)),
            measured: (!self.measured.t_s.is_empty()).then_some(&self.measured),
            other: self
                .offline
                .as_ref()
                .map(|o| (&o.0, "offline simulator, same scenario")),
            from_s: self.from_s,
            torque_limit_n_m: self.run.scenario.plant.torque_limit_n_m,
        };
        let (title, episodes) = (&self.title, &self.episodes);
        plot::both(
            self.out,
            stem,
            size::PANELS,
            &plot::Figure::control(title, &c, episodes),
        )
        .map_err(plot_err(stem))?;
        self.written.extend([
            self.out.join(format!("{stem}.png")),
            self.out.join(format!("{stem}.svg")),
        ]);
        let mut legend = Vec::new();
        if self.has_truth {
            legend.push("Blue: the emulated arm's ground truth (torque: what it received)");
        } else {
            legend.push("Blue: the torque the drive applied, rebuilt from the outcome code of each sensor sample");
        }
        legend.push("purple: what the sensors reported as the controller saw it (its errors, its force estimate; torque: what it commanded)");
        if self.offline.is_some() {
            legend.push("grey: the offline simulator on the same scenario (the cost of real timing is the gap)");
        }
        legend.push("black dashed: the force reference; red dashed: the torque limit; shaded: commands held (orange) and the safe action (red)");
        let _ = writeln!(
            self.md,
            "\n![the control panels]({stem}.png)\n\n[SVG]({stem}.svg). {}. The force error is scaled to its values from t = {} s on, outside the episodes.",
            legend.join("; "),
            secs(self.from_s)
        );
        Ok(())
    }

    /// The held-command and safe-action episodes: their totals and the first 30.
    fn episodes(&mut self) {
        let (episodes, md) = (&self.episodes, &mut self.md);
        if episodes.is_empty() {
            return;
        }
        let ticks = |o| -> u64 {
            episodes
                .iter()
                .filter(|e| e.outcome == o)
                .map(|e| e.ticks)
                .sum()
        };
        let held = ticks(flexhil_core::signals::CommandOutcome::Held);
        let safe = ticks(flexhil_core::signals::CommandOutcome::SafeAction);
        let _ = writeln!(md, "\n{} episodes: {held} ticks held, {safe} ticks of safe action.\n\n| from (s) | to (s) | what | ticks |\n|---|---|---|---|", episodes.len());
        for e in episodes.iter().take(30) {
            let what = match e.outcome {
                flexhil_core::signals::CommandOutcome::SafeAction => "safe action",
                _ => "command held",
            };
            let _ = writeln!(
                md,
                "| {:.3} | {:.3} | {what} | {} |",
                e.from_s, e.to_s, e.ticks
            );
        }
        if episodes.len() > 30 {
            let _ = writeln!(md, "| … | | {} more | |", episodes.len() - 30);
        }
    }

    /// `## Timing` of a HIL run: the counts, each process's timing table, the histograms and
    /// the timing along the run.
    fn timing(&mut self) -> Result<(), ReportError> {
        let run = self.run;
        let _ = writeln!(self.md, "\n## Timing\n");
        let counts = series::counts(run, &self.along);
        let _ = writeln!(
            self.md,
            "{} deadline misses, {} skipped ticks, {} active samples no command answered.",
            counts.deadline_misses, counts.skipped_ticks, counts.unanswered
        );
        for r in [&run.driver_timing, &run.controller_timing]
            .into_iter()
            .flatten()
        {
            timing_table(&mut self.md, r);
        }
        if run.driver_timing.is_none() {
            let _ = writeln!(self.md, "\nThe driver wrote no timing report (`timing-driver.json`): its wake-up lateness is not known; each sample's stamp against the cycle that was due, from the samples themselves (the least taken as 0), is drawn below.");
        }
        self.histograms()?;
        self.along()?;
        self.attribution()
    }

    /// Why the late ticks were late: the causes, the worst ticks' stages and their picture.
    fn attribution(&mut self) -> Result<(), ReportError> {
        let run = self.run;
        let period_ns = flexhil_rt::period_ns(run.period_s());
        let stamps = flexhil_runfolder::attribution::recorded::from_samples(
            &run.sensor,
            &run.command,
            run.driver_timing.as_ref(),
            &run.dir,
            period_ns,
        );
        let a = flexhil_runfolder::attribution::attribute(&stamps);
        let t0 = run.t0_mono_ns();
        let stem = flexhil_runfolder::files::TIMING_WORST_TICKS;
        let drawn = !(a.misses.is_empty() && a.late_wakes.is_empty());
        if drawn {
            plot::both(
                self.out,
                stem,
                attribution::SIZE,
                &attribution::picture(&a, t0),
            )
            .map_err(plot_err(stem))?;
            self.written.extend([
                self.out.join(format!("{stem}.png")),
                self.out.join(format!("{stem}.svg")),
            ]);
        }
        let figure = format!("{stem}.png");
        self.md.push_str(&attribution::markdown(
            &a,
            t0,
            drawn.then_some(figure.as_str()),
        ));
        Ok(())
    }

    /// The wake-up lateness and sensor → command latency histograms, when both were recorded.
    fn histograms(&mut self) -> Result<(), ReportError> {
        let run = self.run;
        let wake = run
            .driver_timing
            .as_ref()
            .and_then(|r| r.series("wake_lateness_ns"));
        let s2c = run
            .controller_timing
            .as_ref()
            .and_then(|r| r.series("sensor_to_command_ns"));
        let (Some(w), Some(l)) = (wake, s2c) else {
            return Ok(());
        };
        let stem = flexhil_runfolder::files::TIMING_HISTOGRAMS;
        plot::both(
            self.out,
            stem,
            size::HISTOGRAMS,
            &plot::Histograms {
                wake: w,
                latency: l,
            },
        )
        .map_err(plot_err(stem))?;
        self.written.extend([
            self.out.join(format!("{stem}.png")),
            self.out.join(format!("{stem}.svg")),
        ]);
        let _ = writeln!(self.md, "\n![timing histograms]({stem}.png)\n\n[SVG]({stem}.svg). Log axes; dashed: p50, p99, p99.9, max; red: the period, the budget.");
        Ok(())
    }

    /// The timing along the run: lateness, misses, skips and unanswered samples against time.
    fn along(&mut self) -> Result<(), ReportError> {
        let stem = flexhil_runfolder::files::TIMING_ALONG_RUN;
        let period_us = self.run.period_s() * 1e6;
        let t = "Timing along the run";
        let (along, episodes) = (&self.along, &self.episodes);
        plot::both(
            self.out,
            stem,
            size::ALONG,
            &plot::AlongRun {
                title: t,
                along,
                period_us,
                episodes,
            },
        )
        .map_err(plot_err(stem))?;
        self.written.extend([
            self.out.join(format!("{stem}.png")),
            self.out.join(format!("{stem}.svg")),
        ]);
        let _ = writeln!(
            self.md,
            "\n![timing along the run]({stem}.png)\n\n[SVG]({stem}.svg). Top: each sample's wake against the cycle that was due, the quantity of the wake-up histogram (a stall shows at its height, before the skipped ticks move the schedule on); bottom: each command's latency. Deadline misses (×): {}; skips (▲, the driver's events): {} of {} ticks; samples no command answered (purple ticks at the foot): {}.",
            along.misses_s.len(),
            along.skipped.len(),
            along.skipped_ticks(),
            along.unanswered_s.len()
        );
        Ok(())
    }
}
pub mod export;
pub mod identify;
pub mod jitter;
pub mod progress;
pub mod replay;
pub mod reproduction;
pub mod robustness;
pub mod sim_command;
pub mod sweep;
