//! The shadow plant's panels: per field, the drive's measurement against the model's
//! prediction, and the residual (measured − predicted) with its bound, along the run. From the
//! recorded `flexhil/shadow` channel; a run recorded without the shadow is replayed through it
//! (the same predictor, `flexhil_shadow::replay`).

use crate::plot::{both, colour, scaled, tick_label, Unit, MAX_POINTS};
use crate::series::decimate;
use flexhil_runfolder::Run;
use flexhil_shadow::{Field, ShadowSummary};
use flexhil_wire::{service, SensorSample, ShadowSample};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The panels' size, pixels.
pub const SIZE: (u32, u32) = (1500, 2100);

// the colours of the control panels: the sensors as measured are the controller's side, a
// model of the arm is the offline simulator's grey; the residual is a kind of its own
const MEASURED: RGBColor = colour::CONTROLLER;
const MODEL: RGBColor = colour::OTHER;
const RESIDUAL: RGBColor = RGBColor(44, 160, 44);

/// The shadow of a run: its predictions and their summary; `replayed` when the run was
/// recorded without the shadow.
pub struct Shadowed {
    /// The predictions, in order.
    pub predictions: Vec<ShadowSample>,
    /// Their summary (`shadow.json`, or the replay's).
    pub summary: ShadowSummary,
    /// Made by replaying the recording, not recorded live.
    pub replayed: bool,
}

/// The run's shadow: recorded, or replayed (`None`: nothing to predict, e.g. an offline run).
pub fn of(run: &Run) -> Option<Shadowed> {
    let recorded: Vec<ShadowSample> =
        flexhil_runfolder::recording::read(&run.recording, service::SHADOW)
            .ok()?
            .into_iter()
            .map(|(_, x)| x)
            .collect();
    let file = run.dir.join(flexhil_rt::run_files::SHADOW);
    let summary: Option<ShadowSummary> = std::fs::read_to_string(file)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok());
    if let (false, Some(summary)) = (recorded.is_empty(), summary) {
        return Some(Shadowed {
            predictions: recorded,
            summary,
            replayed: false,
        });
    }
    let answers = flexhil_shadow::replay::answers(&run.command);
    let (sh, predictions) =
        flexhil_shadow::replay::replay(&run.scenario, &run.sensor, &answers).ok()?;
    if predictions.is_empty() {
        return None;
    }
    Some(Shadowed {
        summary: sh.summary(run.scenario.shadow.horizon_s),
        predictions,
        replayed: true,
    })
}

/// Draw the panels into `out` and write their section of the report into `md`; returns the
/// files written.
pub fn section(
    md: &mut String,
    run: &Run,
    sh: &Shadowed,
    out: &Path,
) -> Result<Vec<PathBuf>, String> {
    let _ = writeln!(md, "\n## The model beside the drive\n");
    let how = if sh.replayed {
        "replayed from the recording (the run had no shadow): the scenario's model fed each recorded torque"
    } else {
        "the shadow plant of the run (`flexhil run --shadow`): the scenario's model fed each torque the drive applied"
    };
    let _ = writeln!(
        md,
        "{how}, re-anchored on the measurement every {} s; residual = measured − predicted.\n\n| field | unit | rms | max | max at (s) | bound | samples over |\n|---|---|---|---|---|---|---|",
        sh.summary.horizon_s
    );
    let sig = flexhil_shadow::stats::sig;
    for f in &sh.summary.fields {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {:.3} | {} | {} |",
            f.label,
            f.unit,
            sig(f.rms),
            sig(f.max_abs),
            f.max_at_s,
            if f.bound > 0.0 {
                sig(f.bound)
            } else {
                "–".into()
            },
            f.over_bound
        );
    }
    for g in &sh.summary.signature {
        let c = |x: Option<f64>| x.map_or("–".into(), |v| format!("{v:+.2}"));
        let _ = writeln!(
            md,
            "\nJoint {}: the rate residual at {} horizon ends correlates {} with the angle travelled and {} with the rate gained: {}.",
            g.joint,
            g.horizons,
            c(g.with_angle_change),
            c(g.with_rate_change),
            g.reading()
        );
    }
    for l in sh.summary.faults() {
        let _ = writeln!(md, "\n**Fault:** {l}.");
    }
    let by_seq: HashMap<u64, &SensorSample> = run.sensor.iter().map(|s| (s.seq, s)).collect();
    let title = "Measured against the model, and the residual";
    let stem = flexhil_runfolder::files::SHADOW_PICTURE;
    both(
        out,
        stem,
        SIZE,
        |a| draw(a, title, sh, &by_seq, run),
        |a| draw(a, title, sh, &by_seq, run),
    )?;
    let _ = writeln!(
        md,
        "\n![measured against the model]({stem}.png)\n\n[SVG]({stem}.svg). Left: measured (purple, as in the control panels) and predicted by the model (grey); right: the residual (green), its bound dashed red. Axes in SI units with a prefix where the values are small."
    );
    Ok(vec![
        out.join(format!("{stem}.png")),
        out.join(format!("{stem}.svg")),
    ])
}

fn lim(v: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for x in v.filter(|x| x.is_finite()) {
        lo = lo.min(x);
        hi = hi.max(x);
    }
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    // a residual that is exactly zero (the emulator as the hardware) gets a ±1 n-unit axis,
    // not one of 1e-15 whose ticks no prefix can name
    let pad = ((hi - lo) * 0.08)
        .max(hi.abs().max(lo.abs()) * 1e-6)
        .max(1e-9);
    (lo - pad, hi + pad)
}

/// The axis unit of a field.
fn unit_of(f: Field) -> Unit {
    match f.unit() {
        "rad" => Unit::Rad,
        "rad/s" => Unit::RadPerSecond,
        "m" => Unit::Metre,
        _ => Unit::Newton,
    }
}

/// A y range `(lo, hi)` scaled to its SI prefix: the factor, the range scaled, the unit.
fn prefixed(f: Field, y: (f64, f64)) -> (f64, (f64, f64), String) {
    let (k, unit) = scaled(unit_of(f), y.0.abs().max(y.1.abs()));
    (k, (y.0 * k, y.1 * k), unit)
}

fn scale(v: &[f64], k: f64) -> Vec<f64> {
    v.iter().map(|x| x * k).collect()
}

/// The shadow's figure: for each field, the measured against the model's prediction (left)
/// and the residual against its bound (right).
fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    sh: &Shadowed,
    by_seq: &HashMap<u64, &SensorSample>,
    run: &Run,
) -> Result<(), String> {
    let root = root
        .titled(title, ("sans-serif", 24).into_font().style(FontStyle::Bold))
        .map_err(|e| e.to_string())?;
    let fields: Vec<Field> = Field::ALL
        .into_iter()
        .filter(|f| *f != Field::TipDeflection || sh.summary.deflection_measured)
        .collect();
    let rows = root.split_evenly((fields.len(), 2));
    let t: Vec<f64> = sh.predictions.iter().map(|x| x.t_s).collect();
    let t_end = t.last().copied().unwrap_or(1.0).max(1e-3);
    for (i, f) in fields.iter().enumerate() {
        let measured: Vec<f64> = sh
            .predictions
            .iter()
            .map(|x| {
                by_seq
                    .get(&x.predicts_seq)
                    .map_or(f64::NAN, |s| f.measured(s))
            })
            .collect();
        let predicted: Vec<f64> = sh.predictions.iter().map(|x| f.predicted(x)).collect();
        let residual: Vec<f64> = sh.predictions.iter().map(|x| f.residual(x)).collect();
        let bound = f.bound(&run.scenario.shadow.valid);
        against_model(&rows[2 * i], *f, (&t, t_end), &measured, &predicted)?;
        residual_panel(&rows[2 * i + 1], *f, (&t, t_end), &residual, bound)?;
    }
    Ok(())
}

/// A panel's axes over `0..t_end` s and `y`, captioned, its mesh drawn.
fn axes<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    caption: String,
    t_end: f64,
    y: (f64, f64),
) -> Result<ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>, String> {
    let span = y.1 - y.0;
    let mut c = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 16))
        .margin(6)
        .x_label_area_size(28)
        .y_label_area_size(80)
        .build_cartesian_2d(0.0..t_end, y.0..y.1)
        .map_err(|e| e.to_string())?;
    c.configure_mesh()
        .x_desc("t (s)")
        .y_label_formatter(&|v| tick_label(*v, span))
        .light_line_style(TRANSPARENT)
        .label_style(("sans-serif", 12))
        .draw()
        .map_err(|e| e.to_string())?;
    Ok(c)
}

/// The field as measured (purple) and as the model predicted it (grey), against time `t`.
fn against_model<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    f: Field,
    (t, t_end): (&[f64], f64),
    measured: &[f64],
    predicted: &[f64],
) -> Result<(), String> {
    let (k, y, unit) = prefixed(f, lim(measured.iter().chain(predicted).copied()));
    let (measured, predicted) = (scale(measured, k), scale(predicted, k));
    let mut c = axes(area, format!("{} ({unit})", f.label()), t_end, y)?;
    // one pixel wide: plotters' miters grow spikes out of a wide, dense, zig-zagging line
    // across the next panel (`plot::panel` says the same)
    c.draw_series(LineSeries::new(
        decimate(t, &predicted, MAX_POINTS),
        MODEL.stroke_width(1),
    ))
    .map_err(|e| e.to_string())?;
    c.draw_series(LineSeries::new(
        decimate(t, &measured, MAX_POINTS),
        MEASURED.stroke_width(1),
    ))
    .map_err(|e| e.to_string())?;
    Ok(())
}

/// The field's residual (green) and its bound (dashed red, when there is one).
fn residual_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    f: Field,
    (t, t_end): (&[f64], f64),
    residual: &[f64],
    bound: f64,
) -> Result<(), String> {
    let mut ry = lim(residual.iter().copied());
    if bound > 0.0 {
        ry = (ry.0.min(-bound * 1.1), ry.1.max(bound * 1.1));
    }
    let (k, ry, unit) = prefixed(f, ry);
    let (residual, bound) = (scale(residual, k), bound * k);
    let mut c = axes(area, format!("{} residual ({unit})", f.label()), t_end, ry)?;
    c.draw_series(LineSeries::new(
        decimate(t, &residual, MAX_POINTS),
        RESIDUAL.stroke_width(1),
    ))
    .map_err(|e| e.to_string())?;
    if bound > 0.0 {
        for b in [bound, -bound] {
            c.draw_series(DashedLineSeries::new(
                [(0.0, b), (t_end, b)],
                8,
                6,
                colour::LIMIT.stroke_width(2),
            ))
            .map_err(|e| e.to_string())?;
        }
    }
    Ok(())
}
