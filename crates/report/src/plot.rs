//! The pictures, drawn once per backend (PNG and SVG) by the same code. Text is set in the
//! embedded DejaVu Sans, so a machine without fonts draws the same figures.
//!
//! Every series has one colour for what it is ([`colour`]), the same in every panel and every
//! picture; legends sit in a strip above the data, never on it; axes are scaled to an SI
//! prefix (µrad, mm, mN) so that tick labels are plain numbers.

use crate::series::{decimate, Along, Episode, Measured, Trace};
use flexhil_core::signals::CommandOutcome;
use flexhil_rt::timing::SeriesSummary;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

/// Points drawn per line at most.
pub(crate) const MAX_POINTS: usize = 4000;

/// One colour per kind of series, in every picture.
pub mod colour {
    use plotters::style::RGBColor;
    /// The arm: this run's ground truth, the torque the arm received (blue).
    pub const ARM: RGBColor = RGBColor(31, 119, 180);
    /// The controller's side: what the sensors reported as it saw them, what it commanded
    /// (purple).
    pub const CONTROLLER: RGBColor = RGBColor(148, 103, 189);
    /// The offline simulator on the same scenario, or a baseline law (grey).
    pub const OTHER: RGBColor = RGBColor(127, 127, 127);
    /// A reference (black, dashed).
    pub const REFERENCE: RGBColor = RGBColor(0, 0, 0);
    /// A limit or a budget (red).
    pub const LIMIT: RGBColor = RGBColor(214, 39, 40);
    /// Shading of held commands (orange).
    pub const HELD: RGBColor = RGBColor(255, 165, 0);
    /// Shading of the safe action (crimson).
    pub const SAFE: RGBColor = RGBColor(220, 20, 60);

    /// The colour of a named series of the timing pictures: the same name, the same colour
    /// in every panel (`flexhil bench jitter`'s subjects first, then a fixed palette).
    pub fn of(name: &str) -> RGBColor {
        match name {
            "cyclictest" => RGBColor(0, 0, 0),
            "bare loop" => RGBColor(44, 160, 44),
            "rig" => ARM,
            "rig, no recorder" => RGBColor(255, 127, 14),
            _ => {
                const PALETTE: [RGBColor; 5] = [
                    RGBColor(140, 86, 75),
                    RGBColor(227, 119, 194),
                    RGBColor(188, 189, 34),
                    RGBColor(23, 190, 207),
                    CONTROLLER,
                ];
                let h = name
                    .bytes()
                    .fold(0u32, |h, b| h.wrapping_mul(31).wrapping_add(b as u32));
                PALETTE[h as usize % PALETTE.len()]
            }
        }
    }
}

/// Register the embedded fonts (once; every drawing function calls it).
pub fn fonts() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // the bytes are a valid font: a failure here is a broken build of the dejavu crate
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
        let _ = plotters::style::register_font("sans-serif", FontStyle::Bold, dejavu::sans::bold());
    });
}

/// Draw `f` into `<stem>.png` of `size` pixels.
pub fn png(
    dir: &Path,
    stem: &str,
    size: (u32, u32),
    f: impl Fn(&DrawingArea<BitMapBackend, Shift>) -> Result<(), String>,
) -> Result<(), String> {
    fonts();
    let png = dir.join(format!("{stem}.png"));
    let root = BitMapBackend::new(&png, size).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    f(&root)?;
    root.present()
        .map_err(|e| format!("{}: {e}", png.display()))
}

/// Draw `f` into `<stem>.png` and `<stem>.svg` of `size` pixels.
pub fn both(
    dir: &Path,
    stem: &str,
    size: (u32, u32),
    f: impl Fn(&DrawingArea<BitMapBackend, Shift>) -> Result<(), String>,
    g: impl Fn(&DrawingArea<SVGBackend, Shift>) -> Result<(), String>,
) -> Result<(), String> {
    png(dir, stem, size, f)?;
    let svg = dir.join(format!("{stem}.svg"));
    let root = SVGBackend::new(&svg, size).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    g(&root)?;
    root.present()
        .map_err(|e| format!("{}: {e}", svg.display()))?;
    Ok(())
}

fn err(e: impl std::fmt::Display) -> String {
    e.to_string()
}

/// How a line is stroked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stroke {
    /// Solid.
    Solid,
    /// Long dashes (a reference, a limit).
    Dashed,
    /// Short dashes (drawn over a solid line it may equal).
    Dotted,
}

/// One legend entry: what it looks like and what it says.
#[derive(Debug, Clone, PartialEq)]
pub enum Key {
    /// A line.
    Line(RGBColor, Stroke, String),
    /// A shaded band.
    Band(RGBColor, String),
    /// A cross marker.
    Cross(RGBColor, String),
    /// A triangle marker.
    Triangle(RGBColor, String),
    /// A short vertical tick at the foot of the panel.
    Tick(RGBColor, String),
}

impl Key {
    fn text(&self) -> &str {
        match self {
            Key::Line(_, _, t)
            | Key::Band(_, t)
            | Key::Cross(_, t)
            | Key::Triangle(_, t)
            | Key::Tick(_, t) => t,
        }
    }
}

const KEY_FONT: u32 = 14;
const KEY_ROW_PX: u32 = 20;

fn key_widths<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, keys: &[Key]) -> Vec<u32> {
    let font: TextStyle = ("sans-serif", KEY_FONT).into_font().into();
    keys.iter()
        .map(|k| {
            let w = area
                .estimate_text_size(k.text(), &font)
                .map(|s| s.0)
                .unwrap_or(k.text().chars().count() as u32 * 8);
            34 + w + 22
        })
        .collect()
}

/// Rows of a legend strip of `keys` on `area`'s width.
fn key_rows<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, keys: &[Key]) -> Vec<Vec<usize>> {
    let width = area.dim_in_pixel().0.saturating_sub(20).max(100);
    let mut rows: Vec<Vec<usize>> = Vec::new();
    let mut x = 0;
    for (i, w) in key_widths(area, keys).into_iter().enumerate() {
        if rows.is_empty() || (x + w > width && x > 0) {
            rows.push(Vec::new());
            x = 0;
        }
        rows.last_mut().expect("a row").push(i);
        x += w;
    }
    rows
}

/// Split `area` into a legend strip of `keys` on top (drawn) and the rest for the data.
pub fn with_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    keys: &[Key],
) -> Result<DrawingArea<DB, Shift>, String> {
    if keys.is_empty() {
        return Ok(area.clone());
    }
    let rows = key_rows(area, keys);
    let h = rows.len() as u32 * KEY_ROW_PX + 8;
    let (strip, rest) = area.split_vertically(h);
    let widths = key_widths(area, keys);
    let font = ("sans-serif", KEY_FONT).into_font().color(&BLACK);
    for (r, row) in rows.iter().enumerate() {
        let total: u32 = row.iter().map(|&i| widths[i]).sum();
        let mut x = (strip.dim_in_pixel().0.saturating_sub(total) / 2) as i32;
        let y = (r as u32 * KEY_ROW_PX + KEY_ROW_PX / 2 + 4) as i32;
        for &i in row {
            let k = &keys[i];
            let (a, b) = ((x + 4, y), (x + 30, y));
            match k {
                Key::Line(c, s, _) => {
                    let style = c.stroke_width(if *s == Stroke::Solid { 3 } else { 2 });
                    match s {
                        Stroke::Solid => strip.draw(&PathElement::new(vec![a, b], style)),
                        Stroke::Dashed | Stroke::Dotted => {
                            let (on, off) = if *s == Stroke::Dashed { (8, 4) } else { (4, 3) };
                            let mut x0 = a.0;
                            let mut res = Ok(());
                            while x0 < b.0 && res.is_ok() {
                                res = strip.draw(&PathElement::new(
                                    vec![(x0, y), ((x0 + on).min(b.0), y)],
                                    style,
                                ));
                                x0 += on + off;
                            }
                            res
                        }
                    }
                }
                Key::Band(c, _) => strip.draw(&Rectangle::new(
                    [(a.0, y - 7), (b.0, y + 7)],
                    c.mix(0.35).filled(),
                )),
                Key::Cross(c, _) => strip.draw(&Cross::new((x + 17, y), 6, c.stroke_width(2))),
                Key::Triangle(c, _) => strip.draw(&TriangleMarker::new((x + 17, y), 7, c.filled())),
                Key::Tick(c, _) => strip.draw(&PathElement::new(
                    vec![(x + 17, y - 7), (x + 17, y + 7)],
                    c.stroke_width(2),
                )),
            }
            .map_err(err)?;
            strip
                .draw(&Text::new(
                    k.text().to_string(),
                    (x + 36, y - 8),
                    font.clone(),
                ))
                .map_err(err)?;
            x += widths[i] as i32;
        }
    }
    Ok(rest)
}

/// A quantity's unit, scaled to an SI prefix for its axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Unit {
    /// Radians.
    Rad,
    /// Newtons.
    Newton,
    /// Metres.
    Metre,
    /// Newton metres.
    NewtonMetre,
    /// Radians per second.
    RadPerSecond,
}

impl Unit {
    fn symbol(self) -> &'static str {
        match self {
            Unit::Rad => "rad",
            Unit::Newton => "N",
            Unit::Metre => "m",
            Unit::NewtonMetre => "N·m",
            Unit::RadPerSecond => "rad/s",
        }
    }
}

/// The factor to multiply values by and the axis unit for values up to `max_abs`: the
/// largest SI prefix (n … k) that keeps them at 1 or more (`1e-5 m` → `×1e6`, `µm`).
pub fn scaled(unit: Unit, max_abs: f64) -> (f64, String) {
    const PREFIXES: [(f64, &str); 5] =
        [(1e3, "k"), (1.0, ""), (1e-3, "m"), (1e-6, "µ"), (1e-9, "n")];
    let (p, name) = PREFIXES
        .iter()
        .find(|(p, _)| max_abs >= *p * 0.999_999)
        .copied()
        .unwrap_or(PREFIXES[PREFIXES.len() - 1]);
    // no kilo-radians: an angle that large is a fault, shown as it is
    let base = (matches!(unit, Unit::Rad | Unit::RadPerSecond) && p > 1.0)
        || max_abs == 0.0
        || !max_abs.is_finite();
    let (p, name) = if base { (1.0, "") } else { (p, name) };
    (1.0 / p, format!("{name}{}", unit.symbol()))
}

/// A tick label for `v` on an axis spanning `span`: as many decimals as the tick step needs,
/// a plain `0` at zero (never `-0` or `-6.62e-24`).
pub fn tick_label(v: f64, span: f64) -> String {
    let step = (span / 10.0).abs().max(f64::MIN_POSITIVE);
    // a span a hair short of a decade (9.98 s) ticks like the decade
    let decimals = (-(step * 1.05).log10().floor()).clamp(0.0, 6.0) as usize;
    let v = if v.abs() < step * 1e-3 { 0.0 } else { v };
    let s = format!("{v:.decimals$}");
    if s.trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        s.trim_start_matches('-').to_string()
    } else {
        s
    }
}

/// One line of a panel, in SI units.
#[derive(Debug, Clone)]
pub struct Line {
    /// Its colour.
    pub colour: RGBColor,
    /// Its stroke.
    pub stroke: Stroke,
    /// Its legend text.
    pub label: String,
    /// `(t, value)`, at most `MAX_POINTS` (min and max of each bucket kept).
    pub points: Vec<(f64, f64)>,
}

impl Line {
    /// A line of `y` against `t`.
    pub fn new(colour: RGBColor, stroke: Stroke, label: &str, t: &[f64], y: &[f64]) -> Line {
        Line {
            colour,
            stroke,
            label: label.to_string(),
            points: decimate(t, y, MAX_POINTS),
        }
    }

    /// A constant from `t0` to `t1`.
    pub fn constant(colour: RGBColor, stroke: Stroke, label: &str, v: f64, t: (f64, f64)) -> Line {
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
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for l in &p.lines {
        for &(t, v) in &l.points {
            if t >= from && v.is_finite() && !excluded(t) {
                lo = lo.min(v);
                hi = hi.max(v);
            }
        }
    }
    if !lo.is_finite() || (lo == 0.0 && hi == 0.0) {
        return (-1.0, 1.0);
    }
    let pad = ((hi - lo) * 0.08)
        .max(hi.abs().max(lo.abs()) * 1e-3)
        .max(1e-12);
    (lo - pad, hi + pad)
}

/// Draw one panel with the episodes shaded; its keys go to the figure's legend.
pub fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    p: &Panel,
    t_end: f64,
    episodes: &[Episode],
) -> Result<(), String> {
    let (lo, hi) = y_range(p);
    let (k, unit) = scaled(p.unit, lo.abs().max(hi.abs()));
    let (lo_k, hi_k) = (lo * k, hi * k);
    let caption = caption(p, (lo, hi));
    let span = hi_k - lo_k;
    let t_span = t_end;
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 17))
        .margin(8)
        .margin_right(20)
        .x_label_area_size(38)
        .y_label_area_size(78)
        .build_cartesian_2d(0.0..t_end, lo_k..hi_k)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("t (s)")
        .y_desc(format!("{} ({unit})", p.symbol))
        .x_label_formatter(&|v| tick_label(*v, t_span))
        .y_label_formatter(&|v| tick_label(*v, span))
        .light_line_style(TRANSPARENT)
        .bold_line_style(BLACK.mix(0.12))
        .label_style(("sans-serif", 13))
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
    chart: &mut ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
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

fn episode_keys(episodes: &[Episode]) -> Vec<Key> {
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

/// A figure: a bold title, one legend for all its panels, the panels in rows (a row of one
/// panel spans the width).
pub fn figure<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    rows: &[Vec<Panel>],
    episodes: &[Episode],
) -> Result<(), String> {
    fonts();
    let root = root
        .titled(title, ("sans-serif", 24).into_font().style(FontStyle::Bold))
        .map_err(err)?;
    let all: Vec<Panel> = rows.iter().flatten().cloned().collect();
    let body = with_legend(&root, &keys_of(&all, episodes))?;
    let t_end = all
        .iter()
        .flat_map(|p| p.lines.iter().flat_map(|l| l.points.last().map(|p| p.0)))
        .fold(1e-3, f64::max);
    let areas = body.split_evenly((rows.len().max(1), 1));
    for (area, row) in areas.iter().zip(rows) {
        let cells = area.split_evenly((1, row.len().max(1)));
        for (cell, p) in cells.iter().zip(row) {
            panel(cell, p, t_end, episodes)?;
        }
    }
    Ok(())
}

/// An episode's band from `y.0` to `y.1`: orange while the command was held, red under the
/// safe action.
fn episode_band(e: &Episode, y: (f64, f64)) -> Rectangle<(f64, f64)> {
    let c = if e.outcome == CommandOutcome::SafeAction {
        colour::SAFE
    } else {
        colour::HELD
    };
    Rectangle::new([(e.from_s, y.0), (e.to_s, y.1)], c.mix(0.25).filled())
}

/// What the control figure shows of a run: its ground truth, its measurements, an offline
/// twin; any may be absent.
#[derive(Debug, Clone, Copy, Default)]
pub struct Control<'a> {
    /// The run's ground truth (an emulated drive), and its legend text.
    pub truth: Option<(&'a Trace, &'a str)>,
    /// The run's measurements and commands.
    pub measured: Option<&'a Measured>,
    /// Another run of the same scenario (the offline simulator, a baseline law) and its text.
    pub other: Option<(&'a Trace, &'a str)>,
    /// The figures' window start, s (the force error is scaled from it).
    pub from_s: f64,
    /// The drive's torque limits, N·m.
    pub torque_limit_n_m: [f64; 2],
}

/// Labels of the measured series.
pub const MEASURED: &str = "measured: the sensors as the controller saw them; torque: commanded";
/// Label of the applied torque rebuilt from a real drive's outcome codes.
pub const APPLIED: &str = "the arm: torque applied (from the drive's outcome codes)";

/// The control panels of a run: the paper's four (joint errors, contact force with its
/// reference, tip deflection), the force error scaled after the start, and the torque of
/// each joint (commanded, applied, the limit).
pub fn control_rows(c: &Control, episodes: &[Episode]) -> Vec<Vec<Panel>> {
    let t_end = c.t_end_s();
    vec![
        c.joint_errors(),
        vec![c.contact_force(), c.force_error(episodes)],
        vec![c.deflection()],
        vec![c.torque(0, t_end), c.torque(1, t_end)],
    ]
}

/// The series a panel draws of a run's ground truth.
type Pick = fn(&Trace) -> Vec<f64>;
/// The same series of its measurements: their times and values.
type PickMeasured = fn(&Measured) -> (&[f64], Vec<f64>);

impl Control<'_> {
    /// One series of every run shown: the other run (grey), the ground truth (blue), the
    /// measured (purple, dotted over the truth it may equal: both stay visible).
    fn lines(&self, pick: Pick, pick_m: Option<PickMeasured>) -> Vec<Line> {
        let mut v = Vec::new();
        if let Some((o, label)) = self.other {
            v.push(Line::new(
                colour::OTHER,
                Stroke::Solid,
                label,
                &o.t_s,
                &pick(o),
            ));
        }
        if let Some((t, label)) = self.truth {
            v.push(Line::new(
                colour::ARM,
                Stroke::Solid,
                label,
                &t.t_s,
                &pick(t),
            ));
        }
        if let (Some(m), Some(f)) = (self.measured, pick_m) {
            let (t, y) = f(m);
            let stroke = if self.truth.is_some() {
                Stroke::Dotted
            } else {
                Stroke::Solid
            };
            v.push(Line::new(colour::CONTROLLER, stroke, MEASURED, t, &y));
        }
        v
    }

    /// The last time any series reaches, s (at least 1 ms).
    fn t_end_s(&self) -> f64 {
        [
            self.truth.and_then(|t| t.0.t_s.last().copied()),
            self.measured.and_then(|m| m.t_s.last().copied()),
            self.other.and_then(|o| o.0.t_s.last().copied()),
        ]
        .into_iter()
        .flatten()
        .fold(1e-3, f64::max)
    }

    /// A panel of `lines` with neither a focus window nor excluded stretches.
    fn plain(title: &str, symbol: &str, unit: Unit, lines: Vec<Line>) -> Panel {
        Panel {
            title: title.into(),
            symbol: symbol.into(),
            unit,
            lines,
            focus_from_s: None,
            exclude_s: Vec::new(),
        }
    }

    /// The paper's joint errors `e1`, `e2`.
    fn joint_errors(&self) -> Vec<Panel> {
        vec![
            Self::plain(
                "Joint 1 error  e1 = ν1d − θ1",
                "e1",
                Unit::Rad,
                self.lines(|t| t.e1_rad.clone(), Some(|m| (&m.t_s, m.e1_rad.clone()))),
            ),
            Self::plain(
                "Joint 2 error  e2 = Ψ(ν1d) − θ2",
                "e2",
                Unit::Rad,
                self.lines(|t| t.e2_rad.clone(), Some(|m| (&m.t_s, m.e2_rad.clone()))),
            ),
        ]
    }

    /// The contact force `f_n` and its reference `f_d` (dashed black, from the first run that
    /// has it).
    fn contact_force(&self) -> Panel {
        let mut force = self.lines(|t| t.f_n.clone(), Some(|m| (&m.t_s, m.f_n.clone())));
        let f_d = self
            .truth
            .map(|t| (t.0.t_s.clone(), t.0.f_d.clone()))
            .or(self.measured.map(|m| (m.t_s.clone(), m.f_d.clone())))
            .or(self.other.map(|o| (o.0.t_s.clone(), o.0.f_d.clone())));
        if let Some((t, y)) = f_d {
            force.push(Line::new(
                colour::REFERENCE,
                Stroke::Dashed,
                "reference f_d",
                &t,
                &y,
            ));
        }
        Self::plain(
            "Contact force  f_n and its reference f_d",
            "f_n",
            Unit::Newton,
            force,
        )
    }

    /// The force error `f_d − f_n`, scaled to its values after the start and outside the
    /// episodes.
    fn force_error(&self, episodes: &[Episode]) -> Panel {
        Panel {
            title: "Force error  f_d − f_n".into(),
            symbol: "f_d − f_n".into(),
            unit: Unit::Newton,
            lines: self.lines(|t| t.force_error_n(), Some(|m| (&m.t_s, m.force_error_n()))),
            focus_from_s: Some(self.from_s),
            // an episode and the 50 ms after it: the loop not closed, then settling
            exclude_s: episodes.iter().map(|e| (e.from_s, e.to_s + 0.05)).collect(),
        }
    }

    /// The tip deflection `w_E`.
    fn deflection(&self) -> Panel {
        Self::plain(
            "Tip deflection  w_E",
            "w_E",
            Unit::Metre,
            self.lines(|t| t.w_e_m.clone(), Some(|m| (&m.w_t_s, m.w_e_m.clone()))),
        )
    }

    /// Joint `j`'s torque: the other run's and the arm's applied (the truth's, else rebuilt
    /// from a real drive's outcome codes), the commanded, and the limit when it is near.
    fn torque(&self, j: usize, t_end_s: f64) -> Panel {
        let mut v = Vec::new();
        if let Some((o, label)) = self.other {
            v.push(Line::new(
                colour::OTHER,
                Stroke::Solid,
                label,
                &o.t_s,
                &o.tau_applied_n_m[j],
            ));
        }
        match (self.truth, self.measured) {
            (Some((t, label)), _) => v.push(Line::new(
                colour::ARM,
                Stroke::Solid,
                label,
                &t.t_s,
                &t.tau_applied_n_m[j],
            )),
            (None, Some(m)) => v.push(Line::new(
                colour::ARM,
                Stroke::Solid,
                APPLIED,
                &m.applied_t_s,
                &m.tau_applied_n_m[j],
            )),
            _ => {}
        }
        if let Some(m) = self.measured {
            v.push(Line::new(
                colour::CONTROLLER,
                Stroke::Dotted,
                MEASURED,
                &m.cmd_t_s,
                &m.tau_cmd_n_m[j],
            ));
        }
        let lim = self.torque_limit_n_m[j];
        // the limit only when the torque comes near it: otherwise it flattens the panel
        let peak = v
            .iter()
            .flat_map(|l| l.points.iter().map(|p| p.1.abs()))
            .filter(|x| x.is_finite())
            .fold(0.0, f64::max);
        let near = peak > 0.5 * lim;
        if near {
            for s in [1.0, -1.0] {
                v.push(Line::constant(
                    colour::LIMIT,
                    Stroke::Dashed,
                    "torque limit",
                    s * lim,
                    (0.0, t_end_s),
                ));
            }
        }
        let title = format!(
            "Joint {} torque  τ{}  (limit ±{} N·m{})",
            j + 1,
            j + 1,
            tick_label(lim, lim),
            if near { "" } else { ", off the scale" }
        );
        Self::plain(&title, &format!("τ{}", j + 1), Unit::NewtonMetre, v)
    }
}

/// The control figure of [`control_rows`].
pub fn control<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    c: &Control,
    episodes: &[Episode],
) -> Result<(), String> {
    figure(root, title, &control_rows(c, episodes), episodes)
}

/// The paper's panels of `run` (blue, labelled) beside `other` (grey: a HIL run's offline
/// twin, or the PID baseline of the paper's Fig. 4), with the torques each applied.
pub fn panels<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    run: (&Trace, &str),
    other: Option<(&Trace, &str)>,
    from_s: f64,
    torque_limit_n_m: [f64; 2],
) -> Result<(), String> {
    let c = Control {
        truth: Some(run),
        measured: None,
        other,
        from_s,
        torque_limit_n_m,
    };
    control(root, title, &c, &[])
}

fn rebin(h: &[(u64, u64)], per_decade: f64) -> std::collections::BTreeMap<i64, u64> {
    let mut bins = std::collections::BTreeMap::new();
    for &(ns, n) in h {
        let us = ns.max(1) as f64 * 1e-3;
        *bins
            .entry((us.log10() * per_decade).floor() as i64)
            .or_insert(0) += n;
    }
    bins
}

/// The outline of a histogram on log axes: across adjacent bins from level to level, down to
/// the floor only where bins are missing (no fill: other outlines stay visible through it).
fn outline(
    bins: &std::collections::BTreeMap<i64, u64>,
    per_decade: f64,
    floor: f64,
) -> Vec<(f64, f64)> {
    let edge = |k: i64| 10f64.powf(k as f64 / per_decade);
    let mut pts = Vec::new();
    let mut prev: Option<i64> = None;
    for (&k, &n) in bins {
        if prev != Some(k - 1) {
            if let Some(p) = prev {
                pts.push((edge(p + 1), floor));
            }
            pts.push((edge(k), floor));
        }
        pts.push((edge(k), n as f64));
        pts.push((edge(k + 1), n as f64));
        prev = Some(k);
    }
    if let Some(p) = prev {
        pts.push((edge(p + 1), floor));
    }
    pts
}

/// A percentile's mark on a histogram: its name, its value (ns), its colour.
type Mark = (&'static str, u64, RGBColor);

/// The marks of p50, p99, p99.9 and the maximum.
fn percentile_marks(s: &SeriesSummary) -> [Mark; 4] {
    [
        ("p50", s.p50_ns, RGBColor(44, 160, 44)),
        ("p99", s.p99_ns, RGBColor(148, 103, 189)),
        ("p99.9", s.p999_ns, RGBColor(140, 86, 75)),
        ("max", s.max_ns, BLACK),
    ]
}

/// A mark's place on the log axis, µs (at least 1 ns: the log axis has no 0).
fn ns_to_us(ns: u64) -> f64 {
    ns.max(1) as f64 * 1e-3
}

/// The histogram's legend: the bins, each mark with its value, the budget with the ticks
/// over it.
fn histogram_keys(s: &SeriesSummary, marks: &[Mark], budget_us: Option<f64>) -> Vec<Key> {
    let mut keys = vec![Key::Band(colour::ARM, "ticks per bin".into())];
    for &(name, ns, c) in marks {
        keys.push(Key::Line(
            c,
            Stroke::Dashed,
            format!("{name} {:.1} µs", ns_to_us(ns)),
        ));
    }
    if let Some(b) = budget_us {
        keys.push(Key::Line(
            colour::LIMIT,
            Stroke::Solid,
            format!("budget (the period) {b:.0} µs: {} over", s.over_budget),
        ));
    }
    keys
}

/// A histogram of one timing series on log axes, its percentiles marked and the budget
/// (the period) as a red line.
pub fn histogram<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    s: &SeriesSummary,
) -> Result<(), String> {
    let per_decade = 10.0;
    let bins = rebin(&s.histogram, per_decade);
    let lo_us = bins
        .keys()
        .next()
        .map(|k| 10f64.powf(*k as f64 / per_decade))
        .unwrap_or(1.0);
    let budget_us = s.budget_ns.map(|b| b as f64 * 1e-3);
    let hi_us = bins
        .keys()
        .next_back()
        .map(|k| 10f64.powf((*k + 1) as f64 / per_decade))
        .unwrap_or(10.0)
        .max(budget_us.unwrap_or(0.0) * 1.5);
    let max_count = bins.values().copied().max().unwrap_or(1) as f64;
    let marks = percentile_marks(s);
    let (cap, rest) = area.split_vertically(28);
    cap.titled(title, ("sans-serif", 18)).map_err(err)?;
    let body = with_legend(&rest, &histogram_keys(s, &marks, budget_us))?;
    let mut chart = ChartBuilder::on(&body)
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(
            (lo_us * 0.8..hi_us).log_scale(),
            (0.8..max_count * 3.0).log_scale(),
        )
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("µs (log)")
        .y_desc("ticks (log)")
        .x_label_formatter(&|v| log_label(*v))
        .y_label_formatter(&|v| log_label(*v))
        .light_line_style(TRANSPARENT)
        .bold_line_style(BLACK.mix(0.12))
        .label_style(("sans-serif", 13))
        .draw()
        .map_err(err)?;
    chart
        .draw_series(bins.iter().map(|(k, c)| {
            let a = 10f64.powf(*k as f64 / per_decade);
            let b = 10f64.powf((*k + 1) as f64 / per_decade);
            Rectangle::new([(a, 0.8), (b, *c as f64)], colour::ARM.mix(0.55).filled())
        }))
        .map_err(err)?;
    for (_, ns, c) in marks {
        let x = ns_to_us(ns);
        chart
            .draw_series(DashedLineSeries::new(
                vec![(x, 0.8), (x, max_count * 3.0)],
                6,
                4,
                c.stroke_width(2),
            ))
            .map_err(err)?;
    }
    if let Some(b) = budget_us {
        chart
            .draw_series(LineSeries::new(
                vec![(b, 0.8), (b, max_count * 3.0)],
                colour::LIMIT.stroke_width(3),
            ))
            .map_err(err)?;
    }
    Ok(())
}

/// A label on a log axis: `1`, `10`, `1000`, `0.5` (no `1000.0`, no exponent below 1e6).
pub fn log_label(v: f64) -> String {
    // 1, 2 and 5 of each decade only: plotters offers every integer multiple on short ranges
    let mantissa = v / 10f64.powf(v.log10().floor());
    if ![1.0, 2.0, 5.0, 10.0]
        .iter()
        .any(|m| (mantissa - m).abs() < 1e-6)
    {
        return String::new();
    }
    if v >= 1e6 {
        format!("{v:.0e}")
    } else if v >= 1.0 {
        format!("{}", v.round() as u64)
    } else {
        let s = format!("{v:.3}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}

/// Several histograms (`(ns, count)` buckets) overlaid as outlines on log axes, the period as
/// a red line: how far one distribution sits from another. Each series has the colour of its
/// name ([`colour::of`]) in every panel.
pub fn overlay<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    series: &[(&str, Vec<(u64, u64)>)],
    period_us: f64,
) -> Result<(), String> {
    let per_decade = 10.0;
    let rebinned: Vec<_> = series.iter().map(|(_, h)| rebin(h, per_decade)).collect();
    let keys = rebinned.iter().flat_map(|b| b.keys().copied());
    let (lo, hi) = keys.fold((i64::MAX, i64::MIN), |(a, b), k| (a.min(k), b.max(k)));
    let (lo, hi) = if lo > hi { (0, 30) } else { (lo, hi + 1) };
    let x0 = 10f64.powf(lo as f64 / per_decade);
    let x1 = 10f64.powf(hi as f64 / per_decade).max(period_us * 1.5);
    let top = rebinned
        .iter()
        .flat_map(|b| b.values().copied())
        .max()
        .unwrap_or(1) as f64
        * 3.0;
    let mut legend: Vec<Key> = series
        .iter()
        .zip(&rebinned)
        .filter(|(_, b)| !b.is_empty())
        .map(|((name, _), _)| Key::Line(colour::of(name), Stroke::Solid, name.to_string()))
        .collect();
    legend.push(Key::Line(
        colour::LIMIT,
        Stroke::Solid,
        format!("period {period_us:.0} µs"),
    ));
    let (cap, rest) = area.split_vertically(28);
    cap.titled(title, ("sans-serif", 18)).map_err(err)?;
    let body = with_legend(&rest, &legend)?;
    let mut chart = ChartBuilder::on(&body)
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d((x0 * 0.8..x1).log_scale(), (0.8..top).log_scale())
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("µs (log)")
        .y_desc("ticks (log)")
        .x_label_formatter(&|v| log_label(*v))
        .y_label_formatter(&|v| log_label(*v))
        .light_line_style(TRANSPARENT)
        .bold_line_style(BLACK.mix(0.12))
        .label_style(("sans-serif", 13))
        .draw()
        .map_err(err)?;
    for ((name, _), bins) in series.iter().zip(&rebinned) {
        if bins.is_empty() {
            continue;
        }
        chart
            .draw_series(LineSeries::new(
                outline(bins, per_decade, 0.8),
                colour::of(name).stroke_width(2),
            ))
            .map_err(err)?;
    }
    chart
        .draw_series(LineSeries::new(
            vec![(period_us, 0.8), (period_us, top)],
            colour::LIMIT.stroke_width(3),
        ))
        .map_err(err)?;
    Ok(())
}

/// The driver's wake-up lateness and the controller's sensor → command latency, side by side.
pub fn histograms<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    wake: &SeriesSummary,
    latency: &SeriesSummary,
) -> Result<(), String> {
    let halves = root.split_evenly((1, 2));
    histogram(&halves[0], "Driver wake-up lateness", wake)?;
    histogram(&halves[1], "Sensor sample → command latency", latency)
}

/// Timing along the run: each sample's lateness and each command's latency (log), the
/// budget, the deadline misses, skipped ticks and unanswered samples as marks, the episodes
/// shaded.
pub fn along<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    a: &Along,
    period_us: f64,
    episodes: &[Episode],
) -> Result<(), String> {
    let root = root
        .titled(title, ("sans-serif", 24).into_font().style(FontStyle::Bold))
        .map_err(err)?;
    let body = with_legend(&root, &along_keys(a, period_us, episodes))?;
    let t_end = a.sample_t_s.last().copied().unwrap_or(1.0).max(1e-3);
    let rows = body.split_evenly((2, 1));
    let lines: [(&str, &[f64], &[f64]); 2] = [
        (
            "Sample lateness against the driver's schedule",
            &a.sample_t_s,
            &a.sample_lateness_us,
        ),
        (
            "Sensor sample → torque command latency",
            &a.t_s,
            &a.sensor_to_command_us,
        ),
    ];
    let marks = AlongMarks {
        a,
        period_us,
        t_end,
        episodes,
    };
    for (area, (caption, x, y)) in rows.iter().zip(lines) {
        marks.panel(area, caption, x, y)?;
    }
    Ok(())
}

/// The legend of the timing along the run: the series, the budget, and the count of each mark.
fn along_keys(a: &Along, period_us: f64, episodes: &[Episode]) -> Vec<Key> {
    let mut keys = vec![
        Key::Line(
            colour::ARM,
            Stroke::Solid,
            "per tick (min and max of each pixel's ticks)".into(),
        ),
        Key::Line(
            colour::LIMIT,
            Stroke::Solid,
            format!("budget (the period) {period_us:.0} µs"),
        ),
        Key::Cross(
            colour::LIMIT,
            format!("deadline misses ({})", a.misses_s.len()),
        ),
        Key::Triangle(BLACK, format!("skipped ticks ({})", a.skipped_ticks())),
        Key::Tick(
            colour::CONTROLLER,
            format!("samples no command answered ({})", a.unanswered_s.len()),
        ),
    ];
    keys.extend(episode_keys(episodes));
    keys
}

/// What each panel of the timing along the run marks: the budget, the episodes, the misses,
/// skips and unanswered samples, over `0..t_end` s.
struct AlongMarks<'a> {
    a: &'a Along,
    period_us: f64,
    t_end: f64,
    episodes: &'a [Episode],
}

impl AlongMarks<'_> {
    /// One panel: the series `y` (µs) against `x` (s) on a log axis, the budget, and the marks
    /// above the data (the top decade is kept free for them).
    fn panel<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        caption: &str,
        x: &[f64],
        y: &[f64],
    ) -> Result<(), String> {
        let (a, period_us, t_end) = (self.a, self.period_us, self.t_end);
        let hi = y.iter().copied().fold(period_us * 2.0, f64::max) * 2.0;
        let mut chart = ChartBuilder::on(area)
            .caption(caption, ("sans-serif", 18))
            .margin(8)
            .margin_right(20)
            .x_label_area_size(36)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..t_end, (1.0..hi).log_scale())
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("t (s)")
            .y_desc("µs (log)")
            .x_label_formatter(&|v| tick_label(*v, t_end))
            .y_label_formatter(&|v| log_label(*v))
            .light_line_style(TRANSPARENT)
            .bold_line_style(BLACK.mix(0.12))
            .label_style(("sans-serif", 13))
            .draw()
            .map_err(err)?;
        chart
            .draw_series(self.episodes.iter().map(|e| episode_band(e, (1.0, hi))))
            .map_err(err)?;
        let pts: Vec<(f64, f64)> = decimate(x, y, MAX_POINTS)
            .into_iter()
            .map(|(t, v)| (t, v.max(1.0)))
            .collect();
        chart
            .draw_series(LineSeries::new(pts, colour::ARM.stroke_width(1)))
            .map_err(err)?;
        chart
            .draw_series(LineSeries::new(
                vec![(0.0, period_us), (t_end, period_us)],
                colour::LIMIT.stroke_width(2),
            ))
            .map_err(err)?;
        chart
            .draw_series(
                a.misses_s
                    .iter()
                    .map(|t| Cross::new((*t, hi / 1.5), 6, colour::LIMIT.stroke_width(2))),
            )
            .map_err(err)?;
        chart
            .draw_series(
                a.skipped
                    .iter()
                    .map(|(t, _)| TriangleMarker::new((*t, hi / 1.2), 7, BLACK.filled())),
            )
            .map_err(err)?;
        chart
            .draw_series(a.unanswered_s.iter().map(|t| {
                PathElement::new(
                    vec![(*t, 1.0), (*t, 1.6)],
                    colour::CONTROLLER.stroke_width(2),
                )
            }))
            .map_err(err)?;
        Ok(())
    }
}
