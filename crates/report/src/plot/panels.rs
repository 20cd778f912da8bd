//! Panels of quantities against time: their lines, their axes scaled to an SI prefix, the
//! episodes shaded, and a figure of them under one legend.

use super::axes::{extent, padded, scaled, tick_label, Unit};
use super::colour::{self, Paint as _, Rgb};
use super::legend::{with_legend, Key, Stroke};
use super::style::{err, fonts, headline, quiet, Chart};
use super::{Picture, MAX_POINTS};
use crate::series::{decimate, Episode};
use flexhil_core::signals::CommandOutcome;
use plotters::coord::Shift;
use plotters::prelude::*;

/// One line of a panel, in SI units.
#[derive(Debug, Clone)]
pub struct Line {
    /// Its colour.
    pub colour: Rgb,
    /// Its stroke.
    pub stroke: Stroke,
    /// Its legend text.
    pub label: String,
    /// `(t, value)`, at most [`MAX_POINTS`] (min and max of each bucket kept).
    pub points: Vec<(f64, f64)>,
}

impl Line {
    /// A line of `y` against `t`.
    pub fn new(colour: Rgb, stroke: Stroke, label: &str, t: &[f64], y: &[f64]) -> Line {
        Line {
            colour,
            stroke,
            label: label.to_string(),
            points: decimate(t, y, MAX_POINTS),
        }
    }

    /// A constant from `t0` to `t1`.
    pub fn constant(colour: Rgb, stroke: Stroke, label: &str, v: f64, t: (f64, f64)) -> Line {
        Line {
            colour,
            stroke,
            label: label.to_string(),
            points: vec![(t.0, v), (t.1, v)],
        }
    }

    fn key(&self) -> Key {
        Key::Line(self.colour, self.stroke, self.label.clone())
    }
}

/// One panel: a quantity against time.
#[derive(Debug, Clone)]
pub struct Panel {
    /// Its caption.
    pub title: String,
    /// The quantity's symbol on the y axis (`e1`, `f_n`).
    pub symbol: String,
    /// Its unit.
    pub unit: Unit,
    /// Its lines, drawn in order (the last on top).
    pub lines: Vec<Line>,
    /// Scale the y axis to the values from this time on (what came before is clipped at the
    /// panel's edge: a start-up step that would flatten the rest).
    pub focus_from_s: Option<f64>,
    /// With `focus_from_s`: intervals whose values do not set the scale either (held commands
    /// and the safe action, shaded, and their aftermath), s.
    pub exclude_s: Vec<(f64, f64)>,
}

fn y_range(p: &Panel) -> (f64, f64) {
    let from = p.focus_from_s.unwrap_or(f64::NEG_INFINITY);
    let excluded =
        |t: f64| p.focus_from_s.is_some() && p.exclude_s.iter().any(|&(a, b)| (a..=b).contains(&t));
    let values = p.lines.iter().flat_map(|l| {
        l.points
            .iter()
            .filter(|&&(t, _)| t >= from && !excluded(t))
            .map(|&(_, v)| v)
    });
    match extent(values) {
        Some((lo, hi)) if lo != 0.0 || hi != 0.0 => padded((lo, hi), 1e-3, 1e-12),
        _ => (-1.0, 1.0),
    }
}

/// A figure: a bold title, one legend for all its panels, the panels in rows (a row of one
/// panel spans the width), the episodes shaded on each.
#[derive(Debug, Clone)]
pub struct Figure<'a> {
    /// Its title.
    pub title: &'a str,
    /// Its panels, row by row.
    pub rows: Vec<Vec<Panel>>,
    /// The held-command and safe-action episodes.
    pub episodes: &'a [Episode],
}

impl Picture for Figure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        fonts();
        let root = headline(root, self.title)?;
        let all: Vec<Panel> = self.rows.iter().flatten().cloned().collect();
        let body = with_legend(&root, &keys_of(&all, self.episodes))?;
        let t_end = all
            .iter()
            .flat_map(|p| p.lines.iter().flat_map(|l| l.points.last().map(|p| p.0)))
            .fold(1e-3, f64::max);
        let areas = body.split_evenly((self.rows.len().max(1), 1));
        for (area, row) in areas.iter().zip(&self.rows) {
            let cells = area.split_evenly((1, row.len().max(1)));
            for (cell, p) in cells.iter().zip(row) {
                panel(cell, p, t_end, self.episodes)?;
            }
        }
        Ok(())
    }
}

/// Draw one panel with the episodes shaded; its keys go to the figure's legend.
fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    p: &Panel,
    t_end: f64,
    episodes: &[Episode],
) -> Result<(), String> {
    let (lo, hi) = y_range(p);
    let (k, unit) = scaled(p.unit, lo.abs().max(hi.abs()));
    let (lo_k, hi_k) = (lo * k, hi * k);
    let span = hi_k - lo_k;
    let mut chart = ChartBuilder::on(area)
        .caption(caption(p, (lo, hi)), ("sans-serif", 17))
        .margin(8)
        .margin_right(20)
        .x_label_area_size(38)
        .y_label_area_size(78)
        .build_cartesian_2d(0.0..t_end, lo_k..hi_k)
        .map_err(err)?;
    quiet(
        chart
            .configure_mesh()
            .x_desc("t (s)")
            .y_desc(format!("{} ({unit})", p.symbol))
            .x_label_formatter(&|v| tick_label(*v, t_end))
            .y_label_formatter(&|v| tick_label(*v, span)),
    )
    .draw()
    .map_err(err)?;
    chart
        .draw_series(episodes.iter().map(|e| episode_band(e, (lo_k, hi_k))))
        .map_err(err)?;
    // one pixel of the plotting area in the axis' units
    let px = (hi_k - lo_k) / chart.plotting_area().dim_in_pixel().1.max(1) as f64;
    let width = chart.plotting_area().dim_in_pixel().0 as usize;
    for l in &p.lines {
        draw_line(&mut chart, l, k, (lo_k, hi_k), px, width)?;
    }
    Ok(())
}

/// A panel's caption: its title, and what its scale leaves out (all zero; scaled to the values
/// after the start, the rest off the scale). `(lo, hi)`: the axis, in the panel's unit.
fn caption(p: &Panel, (lo, hi): (f64, f64)) -> String {
    let clipped = p.lines.iter().any(|l| {
        l.points
            .iter()
            .any(|&(_, v)| v.is_finite() && (v < lo || v > hi))
    });
    let all_zero = p
        .lines
        .iter()
        .all(|l| l.points.iter().all(|&(_, v)| v == 0.0));
    match (p.focus_from_s, clipped) {
        _ if all_zero => format!("{}: 0 throughout", p.title),
        (Some(from), true) => format!(
            "{} (scaled from t = {} s{}; the rest off the scale)",
            p.title,
            crate::secs(from),
            if p.exclude_s.is_empty() {
                ""
            } else {
                ", outside the shaded episodes"
            }
        ),
        _ => p.title.clone(),
    }
}

/// One line of a panel, its values times `k` clamped to the axis `(lo_k, hi_k)`; `px` is a
/// pixel in the axis' units, `width` the plotting area's width in pixels.
fn draw_line<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    l: &Line,
    k: f64,
    (lo_k, hi_k): (f64, f64),
    px: f64,
    width: usize,
) -> Result<(), String> {
    let pts: Vec<(f64, f64)> = l
        .points
        .iter()
        .filter(|(_, v)| v.is_finite())
        .map(|&(t, v)| (t, (v * k).clamp(lo_k, hi_k)))
        .collect();
    // plotters joins the segments of a wide line with unbounded inner miters: a dense,
    // zig-zagging line (a bucket's min and max, then the next's) grows spikes across the
    // picture. Dense lines are drawn one pixel wide, twice, a pixel apart.
    let dense = pts.len() > width / 2;
    let (w, copies) = if dense { (1, 2) } else { (2, 1) };
    for c in 0..copies {
        let shifted: Vec<(f64, f64)> = pts
            .iter()
            .map(|&(t, v)| (t, (v + c as f64 * px).min(hi_k)))
            .collect();
        let style = l.colour.stroke_width(w);
        match l.stroke {
            Stroke::Solid => chart
                .draw_series(LineSeries::new(shifted, style))
                .map(|_| ()),
            Stroke::Dashed => chart
                .draw_series(DashedLineSeries::new(shifted, 8, 5, style))
                .map(|_| ()),
            Stroke::Dotted => chart
                .draw_series(DashedLineSeries::new(shifted, 4, 4, style))
                .map(|_| ()),
        }
        .map_err(err)?;
    }
    Ok(())
}

/// The keys of the lines of `panels`, each label once, in order of appearance; the episode
/// shading's if there are episodes.
pub fn keys_of(panels: &[Panel], episodes: &[Episode]) -> Vec<Key> {
    let mut keys: Vec<Key> = Vec::new();
    for p in panels {
        for l in &p.lines {
            let k = l.key();
            if !keys.iter().any(|o| o.text() == k.text()) {
                keys.push(k);
            }
        }
    }
    // one order in every figure: the other run, the arm, the controller, references, limits
    let rank = |k: &Key| match k {
        Key::Line(c, _, _) if *c == colour::OTHER => 0,
        Key::Line(c, _, _) if *c == colour::ARM => 1,
        Key::Line(c, _, _) if *c == colour::CONTROLLER => 2,
        Key::Line(c, _, _) if *c == colour::REFERENCE => 3,
        _ => 4,
    };
    keys.sort_by_key(rank);
    keys.extend(episode_keys(episodes));
    keys
}

/// The keys of the episodes' shading: held commands, the safe action (those present).
pub(super) fn episode_keys(episodes: &[Episode]) -> Vec<Key> {
    let mut keys = Vec::new();
    if episodes.iter().any(|e| e.outcome == CommandOutcome::Held) {
        keys.push(Key::Band(colour::HELD, "command held".into()));
    }
    if episodes
        .iter()
        .any(|e| e.outcome == CommandOutcome::SafeAction)
    {
        keys.push(Key::Band(colour::SAFE, "safe action".into()));
    }
    keys
}

/// An episode's band from `y.0` to `y.1`: orange while the command was held, red under the
/// safe action.
pub(super) fn episode_band(e: &Episode, y: (f64, f64)) -> Rectangle<(f64, f64)> {
    let c = if e.outcome == CommandOutcome::SafeAction {
        colour::SAFE
    } else {
        colour::HELD
    };
    Rectangle::new([(e.from_s, y.0), (e.to_s, y.1)], c.mix(0.25).filled())
}
