//! The shadow plant's panels: per field, the drive's measurement against the model's
//! prediction (left), and the residual with its bound (right), along the run.

use super::axes::{extent, padded, tick_label, Unit};
use super::colour::{self, Paint as _, Rgb};
use super::style::{err, headline, Chart};
use super::{Picture, MAX_POINTS};
use crate::series::decimate;
use plotters::coord::Shift;
use plotters::prelude::*;

// the colours of the control panels: the sensors as measured are the controller's side, a
// model of the arm is the offline simulator's grey; the residual is a kind of its own
const MEASURED: Rgb = colour::CONTROLLER;
const MODEL: Rgb = colour::OTHER;
const RESIDUAL: Rgb = Rgb(44, 160, 44);

/// One field of the shadow, along the predictions' times.
#[derive(Debug, Clone)]
pub struct ShadowField {
    /// Its name.
    pub label: String,
    /// Its unit.
    pub unit: Unit,
    /// Its residual's unit.
    pub residual_unit: Unit,
    /// As the drive measured it (NaN where no sample was found).
    pub measured: Vec<f64>,
    /// As the model predicted it.
    pub predicted: Vec<f64>,
    /// Measured − predicted.
    pub residual: Vec<f64>,
    /// The residual's bound (0: none).
    pub bound: f64,
}

/// The shadow's figure: a bold title over a row per field.
#[derive(Debug, Clone)]
pub struct ShadowPanels<'a> {
    /// Its title.
    pub title: &'a str,
    /// The predictions' times, s.
    pub t_s: Vec<f64>,
    /// The fields drawn, top down.
    pub fields: Vec<ShadowField>,
}

impl Picture for ShadowPanels<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let root = headline(root, self.title)?;
        let rows = root.split_evenly((self.fields.len(), 2));
        let t = &self.t_s;
        let t_end = t.last().copied().unwrap_or(1.0).max(1e-3);
        for (i, f) in self.fields.iter().enumerate() {
            against_model(&rows[2 * i], f, (t, t_end))?;
            residual_panel(&rows[2 * i + 1], f, (t, t_end))?;
        }
        Ok(())
    }
}

/// The range of `v` padded (a flat line gets an axis of its own, at least 1e-9 of the unit).
fn lim(v: impl Iterator<Item = f64>) -> (f64, f64) {
    extent(v).map_or((-1.0, 1.0), |r| padded(r, 1e-6, 1e-9))
}

/// A y range `(lo, hi)` in the quantity's unit: the factor, the range scaled, the unit.
fn prefixed(unit: Unit, y: (f64, f64)) -> (f64, (f64, f64), String) {
    let (k, unit) = unit.axis();
    (k, (y.0 * k, y.1 * k), unit.to_string())
}

fn scale(v: &[f64], k: f64) -> Vec<f64> {
    v.iter().map(|x| x * k).collect()
}

/// A panel's axes over `0..t_end` s and `y`, captioned, its mesh drawn.
fn axes<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    caption: String,
    t_end: f64,
    y: (f64, f64),
) -> Result<Chart<'_, DB>, String> {
    let span = y.1 - y.0;
    let mut c = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 16))
        .margin(6)
        .margin_right(16)
        .x_label_area_size(44)
        .y_label_area_size(80)
        .build_cartesian_2d(0.0..t_end, y.0..y.1)
        .map_err(err)?;
    c.configure_mesh()
        .x_desc("t (s)")
        .x_label_formatter(&|v| tick_label(*v, t_end))
        .y_label_formatter(&|v| tick_label(*v, span))
        .light_line_style(TRANSPARENT)
        .label_style(("sans-serif", 12))
        .draw()
        .map_err(err)?;
    Ok(c)
}

/// A line of `y` against `t`, one pixel wide: plotters' miters grow spikes out of a wide,
/// dense, zig-zagging line across the next panel (the control panels say the same).
fn thin<DB: DrawingBackend>(
    c: &mut Chart<DB>,
    t: &[f64],
    y: &[f64],
    ink: Rgb,
) -> Result<(), String> {
    c.draw_series(LineSeries::new(
        decimate(t, y, MAX_POINTS),
        ink.stroke_width(1),
    ))
    .map_err(err)?;
    Ok(())
}

/// The field as measured (purple) and as the model predicted it (grey), against time `t`.
fn against_model<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    f: &ShadowField,
    (t, t_end): (&[f64], f64),
) -> Result<(), String> {
    let values = f.measured.iter().chain(&f.predicted).copied();
    let (k, y, unit) = prefixed(f.unit, lim(values));
    let mut c = axes(area, format!("{} ({unit})", f.label), t_end, y)?;
    thin(&mut c, t, &scale(&f.predicted, k), MODEL)?;
    thin(&mut c, t, &scale(&f.measured, k), MEASURED)
}

/// The field's residual (green) and its bound (dashed red, when there is one).
fn residual_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    f: &ShadowField,
    (t, t_end): (&[f64], f64),
) -> Result<(), String> {
    if f.residual.iter().all(|r| *r == 0.0) {
        let said = if f.bound > 0.0 {
            format!(
                "0 exactly at every prediction (bound ±{} {}): the model and the drive agree bit for bit.",
                tick_label(f.bound * f.residual_unit.axis().0, f.bound * f.residual_unit.axis().0),
                f.residual_unit.axis().1
            )
        } else {
            "0 exactly at every prediction: the model and the drive agree bit for bit.".into()
        };
        return super::panels::note_panel(area, &format!("{} residual", f.label), &said);
    }
    let mut ry = lim(f.residual.iter().copied());
    if f.bound > 0.0 {
        ry = (ry.0.min(-f.bound * 1.1), ry.1.max(f.bound * 1.1));
    }
    let (k, ry, unit) = prefixed(f.residual_unit, ry);
    let mut c = axes(area, format!("{} residual ({unit})", f.label), t_end, ry)?;
    thin(&mut c, t, &scale(&f.residual, k), RESIDUAL)?;
    let bound = f.bound * k;
    if bound > 0.0 {
        for b in [bound, -bound] {
            c.draw_series(DashedLineSeries::new(
                [(0.0, b), (t_end, b)],
                8,
                6,
                colour::LIMIT.stroke_width(2),
            ))
            .map_err(err)?;
        }
    }
    Ok(())
}
