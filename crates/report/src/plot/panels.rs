//! Panels of quantities against time: their lines, their axes scaled to an SI prefix, the
//! episodes shaded, and a figure of them under one legend.

use super::axes::{extent, padded, tick_label, Unit};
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
    /// Said in words instead of drawn: a panel that would carry nothing (a force held at its
    /// set-point to a pixel, its error drawn beside it).
    pub note: Option<String>,
}

/// Buckets along time in which two lines are compared (about a pixel column each).
const SAME_BUCKETS: usize = 400;

/// The min and max of `l`'s values in each of [`SAME_BUCKETS`] buckets over `0..t_end`.
fn envelope(l: &Line, t_end: f64) -> Vec<(f64, f64)> {
    let mut e = vec![(f64::INFINITY, f64::NEG_INFINITY); SAME_BUCKETS];
    for &(t, v) in l.points.iter().filter(|p| p.1.is_finite()) {
        let i = ((t / t_end * SAME_BUCKETS as f64) as usize).min(SAME_BUCKETS - 1);
        e[i] = (e[i].0.min(v), e[i].1.max(v));
    }
    e
}

/// Whether `a` and `b` draw the same line on an axis of `span`: in every bucket their
/// extremes within 0.2 % of the span (half a pixel of a panel 250 px high).
fn same_line(a: &Line, b: &Line, t_end: f64, span: f64) -> bool {
    let tol = span.abs() * 2e-3;
    envelope(a, t_end)
        .iter()
        .zip(envelope(b, t_end))
        .all(|(x, y)| match (x.0.is_finite(), y.0.is_finite()) {
            (true, true) => (x.0 - y.0).abs() <= tol && (x.1 - y.1).abs() <= tol,
            (a, b) => a == b,
        })
}

impl Panel {
    /// A panel of `lines` with neither a focus window nor excluded stretches, nor a note.
    pub fn plain(title: impl Into<String>, symbol: &str, unit: Unit, lines: Vec<Line>) -> Panel {
        Panel {
            title: title.into(),
            symbol: symbol.into(),
            unit,
            lines,
            focus_from_s: None,
            exclude_s: Vec::new(),
            note: None,
        }
    }

    /// The panel with every line that draws the same as another left out (it could not be
    /// told apart), and which label each left out line lies under. The arm's line is kept
    /// before the controller's, that before another run's, those before the rest in the
    /// order drawn; references and limits always stay (dashed, drawn on top: both remain
    /// visible).
    pub fn distinct(&self, t_end: f64) -> (Panel, Vec<(String, String)>) {
        let (lo, hi) = y_range(self);
        let rank = |l: &Line| match l.colour {
            c if c == colour::ARM => 0,
            c if c == colour::CONTROLLER => 1,
            c if c == colour::OTHER => 2,
            c if c == colour::REFERENCE || c == colour::LIMIT => 4,
            _ => 3,
        };
        let mut order: Vec<usize> = (0..self.lines.len()).collect();
        order.sort_by_key(|&i| rank(&self.lines[i]));
        let mut keep = vec![true; self.lines.len()];
        let mut under = Vec::new();
        for (n, &i) in order.iter().enumerate() {
            let l = &self.lines[i];
            if rank(l) == 4 {
                continue;
            }
            let same = order[..n]
                .iter()
                .find(|&&k| keep[k] && same_line(&self.lines[k], l, t_end, hi - lo));
            if let Some(&k) = same {
                keep[i] = false;
                under.push((l.label.clone(), self.lines[k].label.clone()));
            }
        }
        let lines = self
            .lines
            .iter()
            .zip(keep)
            .filter(|(_, k)| *k)
            .map(|(l, _)| l.clone())
            .collect();
        (
            Panel {
                lines,
                ..self.clone()
            },
            under,
        )
    }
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
        let (rows, keys) = self.distinct();
        let body = with_legend(&root, &keys)?;
        let t_end = self.t_end();
        let areas = body.split_evenly((rows.len().max(1), 1));
        for (area, row) in areas.iter().zip(&rows) {
            let cells = area.split_evenly((1, row.len().max(1)));
            for (cell, p) in cells.iter().zip(row) {
                panel(cell, p, t_end, self.episodes)?;
            }
        }
        Ok(())
    }
}

impl Figure<'_> {
    /// The last time any line reaches, s (at least 1 ms).
    fn t_end(&self) -> f64 {
        self.rows
            .iter()
            .flatten()
            .flat_map(|p| p.lines.iter().flat_map(|l| l.points.last().map(|p| p.0)))
            .fold(1e-3, f64::max)
    }

    /// The rows with each panel's indistinct lines left out, and the legend of the lines
    /// drawn: a line left out of every panel it is in, each time under the same other line,
    /// is said in that line's key (`… = measured`), not given a key of its own.
    pub fn distinct(&self) -> (Vec<Vec<Panel>>, Vec<Key>) {
        let t_end = self.t_end();
        let mut under: Vec<(String, String)> = Vec::new();
        let rows: Vec<Vec<Panel>> = self
            .rows
            .iter()
            .map(|r| {
                r.iter()
                    .map(|p| {
                        let (d, u) = p.distinct(t_end);
                        under.extend(u);
                        d
                    })
                    .collect()
            })
            .collect();
        let all: Vec<Panel> = rows.iter().flatten().cloned().collect();
        let mut keys = keys_of(&all, self.episodes);
        for k in keys.iter_mut() {
            if let Key::Line(_, _, text) = k {
                let hidden: Vec<&str> = under
                    .iter()
                    .filter(|(_, on)| on == text)
                    .map(|(l, _)| l.as_str())
                    .filter(|l| !all.iter().any(|p| p.lines.iter().any(|x| x.label == *l)))
                    .collect();
                let mut names: Vec<&str> = Vec::new();
                for h in hidden {
                    if !names.contains(&h) {
                        names.push(h);
                    }
                }
                if !names.is_empty() {
                    *text = format!("{text}  =  {}", names.join("  =  "));
                }
            }
        }
        (rows, keys)
    }
}

/// Draw one panel with the episodes shaded; its keys go to the figure's legend.
fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    p: &Panel,
    t_end: f64,
    episodes: &[Episode],
) -> Result<(), String> {
    if let Some(n) = p.note.clone().or_else(|| flat_note(p)) {
        return note_panel(area, &p.title, &n);
    }
    let (lo, hi) = y_range(p);
    let (k, unit) = p.unit.axis();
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
            .y_desc(if unit.is_empty() {
                p.symbol.clone()
            } else {
                format!("{} ({unit})", p.symbol)
            })
            .x_label_formatter(&|v| tick_label(*v, t_end))
            .y_label_formatter(&|v| tick_label(*v, span)),
    )
    .draw()
    .map_err(err)?;
    let min_s = min_band_s(t_end, chart.plotting_area().dim_in_pixel().0);
    chart
        .draw_series(
            episodes
                .iter()
                .map(|e| episode_band(e, (lo_k, hi_k), min_s)),
        )
        .map_err(err)?;
    // one pixel of the plotting area in the axis' units
    let px = (hi_k - lo_k) / chart.plotting_area().dim_in_pixel().1.max(1) as f64;
    let width = chart.plotting_area().dim_in_pixel().0 as usize;
    for l in &p.lines {
        draw_line(&mut chart, l, k, (lo_k, hi_k), px, width)?;
    }
    Ok(())
}

/// Every line of `p` constant (a set-point alone, a rate that does not adapt, a zero): its
/// values in words, for no axis to be read as if it carried information.
fn flat_note(p: &Panel) -> Option<String> {
    let value = |l: &Line| {
        let mut v = l.points.iter().map(|q| q.1);
        let first = v.next()?;
        v.all(|x| x.to_bits() == first.to_bits()).then_some(first)
    };
    let values: Vec<(String, f64)> = p
        .lines
        .iter()
        .map(|l| value(l).map(|v| (l.label.clone(), v)))
        .collect::<Option<_>>()?;
    if values.is_empty() {
        return None;
    }
    if values.iter().all(|v| v.1 == 0.0) {
        return Some(format!("{} is 0 throughout (exactly).", p.symbol));
    }
    let (k, unit) = p.unit.axis();
    let said: Vec<String> = values
        .iter()
        .map(|(l, v)| format!("{l}: {} {unit}", crate::num(v * k)))
        .collect();
    Some(format!("Constant throughout — {}.", said.join("; ")))
}

/// A panel said in words: its caption over a framed note, no axes to read a flat line off.
pub(super) fn note_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    note: &str,
) -> Result<(), String> {
    let area = area.margin(8, 8, 8, 20);
    let rest = super::style::strip_title(&area, title)?;
    let (w, h) = rest.dim_in_pixel();
    rest.draw(&Rectangle::new(
        [(0, 0), (w as i32 - 1, h as i32 - 1)],
        colour::OTHER.mix(0.6).stroke_width(1),
    ))
    .map_err(err)?;
    let ink = colour::INK.paint();
    let style = TextStyle::from(("sans-serif", 16).into_font())
        .color(&ink)
        .pos(plotters::style::text_anchor::Pos::new(
            plotters::style::text_anchor::HPos::Center,
            plotters::style::text_anchor::VPos::Center,
        ));
    // a long note in lines of about 70 characters
    let mut lines: Vec<String> = vec![String::new()];
    for word in note.split(' ') {
        let cur = lines.last_mut().expect("a line");
        if !cur.is_empty() && cur.len() + word.len() > 70 {
            lines.push(word.to_string());
        } else {
            if !cur.is_empty() {
                cur.push(' ');
            }
            cur.push_str(word);
        }
    }
    let n = lines.len() as i32;
    for (i, l) in lines.iter().enumerate() {
        let y = h as i32 / 2 + (2 * i as i32 - n + 1) * 11;
        rest.draw_text(l, &style, (w as i32 / 2, y)).map_err(err)?;
    }
    Ok(())
}

/// A panel's caption: its title, and what its scale leaves out (scaled to the values after
/// the start, the rest off the scale). `(lo, hi)`: the axis, in the panel's unit.
fn caption(p: &Panel, (lo, hi): (f64, f64)) -> String {
    let clipped = p.lines.iter().any(|l| {
        l.points
            .iter()
            .any(|&(_, v)| v.is_finite() && (v < lo || v > hi))
    });
    match (p.focus_from_s, clipped) {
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

/// The least width of an episode's band, pixels: one held tick of a 60 s run is a
/// sixtieth of a pixel, and would vanish.
pub const MIN_BAND_PX: f64 = 4.0;

/// An episode's band from `y.0` to `y.1`, at least `min_s` wide (centred on the episode):
/// orange while the command was held, red under the safe action.
pub(super) fn episode_band(e: &Episode, y: (f64, f64), min_s: f64) -> Rectangle<(f64, f64)> {
    let c = if e.outcome == CommandOutcome::SafeAction {
        colour::SAFE
    } else {
        colour::HELD
    };
    let (a, b) = band_span(e, min_s);
    Rectangle::new([(a, y.0), (b, y.1)], c.mix(0.35).filled())
}

/// An episode's span, s, widened about its middle to at least `min_s`.
pub fn band_span(e: &Episode, min_s: f64) -> (f64, f64) {
    let half = 0.5 * (min_s - (e.to_s - e.from_s)).max(0.0);
    (e.from_s - half, e.to_s + half)
}

/// [`MIN_BAND_PX`] in seconds on a time axis of `t_end` s across `width_px` pixels.
pub(super) fn min_band_s(t_end: f64, width_px: u32) -> f64 {
    MIN_BAND_PX * t_end / f64::from(width_px.max(1))
}
