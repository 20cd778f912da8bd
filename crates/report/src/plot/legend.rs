//! Legends: a strip above the data, never on it, its keys in centred rows.

use super::colour::{Paint as _, Rgb};
use super::style::err;
use plotters::coord::Shift;
use plotters::prelude::*;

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
    Line(Rgb, Stroke, String),
    /// A shaded band.
    Band(Rgb, String),
    /// A cross marker.
    Cross(Rgb, String),
    /// A triangle marker.
    Triangle(Rgb, String),
    /// A short vertical tick at the foot of the panel.
    Tick(Rgb, String),
}

impl Key {
    /// What it says.
    pub fn text(&self) -> &str {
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
pub(super) fn with_legend<DB: DrawingBackend>(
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
            sample(&strip, k, (x, y))?;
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

/// A key's sample (its line, band or marker) at `(x, y)`: 30 px wide from `x + 4`.
fn sample<DB: DrawingBackend>(
    strip: &DrawingArea<DB, Shift>,
    k: &Key,
    (x, y): (i32, i32),
) -> Result<(), String> {
    let (a, b) = ((x + 4, y), (x + 30, y));
    match k {
        Key::Line(c, s, _) => return line_sample(strip, *c, *s, (a.0, b.0), y),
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
    .map_err(err)
}

/// A line's sample from `x.0` to `x.1` at `y`, dashed as the line is.
fn line_sample<DB: DrawingBackend>(
    strip: &DrawingArea<DB, Shift>,
    c: Rgb,
    s: Stroke,
    (x0, x1): (i32, i32),
    y: i32,
) -> Result<(), String> {
    let style = c.stroke_width(if s == Stroke::Solid { 3 } else { 2 });
    let (on, off) = match s {
        Stroke::Solid => {
            return strip
                .draw(&PathElement::new(vec![(x0, y), (x1, y)], style))
                .map_err(err)
        }
        Stroke::Dashed => (8, 4),
        Stroke::Dotted => (4, 3),
    };
    let mut x = x0;
    while x < x1 {
        strip
            .draw(&PathElement::new(
                vec![(x, y), ((x + on).min(x1), y)],
                style,
            ))
            .map_err(err)?;
        x += on + off;
    }
    Ok(())
}
