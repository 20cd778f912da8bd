//! The map as a picture: for each scenario a grid, one column per surface and one row per
//! sensor set and delay, each cell coloured by its verdict and marked with its worst ratio.

use crate::{Cell, Map, MAX_RATIO};
use plotters::prelude::*;
use std::path::Path;

const GOOD: RGBColor = RGBColor(46, 160, 67);
const FAIR: RGBColor = RGBColor(150, 200, 90);
const NEAR: RGBColor = RGBColor(240, 190, 60);
const BAD: RGBColor = RGBColor(215, 48, 39);
const GREY: RGBColor = RGBColor(160, 160, 160);
const BOTH: RGBColor = RGBColor(90, 90, 90);

fn colour(c: &Cell) -> RGBColor {
    if !c.rnn.bounded() && !c.pid.bounded() {
        BOTH
    } else if !c.rnn.bounded() {
        BAD
    } else if !c.pid.bounded() {
        GREY
    } else {
        let r = c.worst_ratio();
        if r <= 1.0 {
            GOOD
        } else if r <= 1.5 {
            FAIR
        } else if r <= MAX_RATIO {
            NEAR
        } else {
            BAD
        }
    }
}

/// The distinct values of condition `k`, in the cells' order.
fn distinct(map: &Map, k: usize) -> Vec<String> {
    let mut v: Vec<String> = Vec::new();
    for c in &map.cells {
        if !v.contains(&c.conditions[k]) {
            v.push(c.conditions[k].clone());
        }
    }
    v
}

pub fn draw(map: &Map, out: &Path) -> Result<(), String> {
    let n = map.axes.len();
    if n < 2 || map.cells.is_empty() {
        return Err("a map needs a scenario axis and at least one more".into());
    }
    // the first axis splits the picture, the second-to-last ... the columns, the rest the rows
    let panels = distinct(map, 0);
    let col_axis = n.min(3) - 1;
    let cols = distinct(map, col_axis);
    let row_key = |c: &Cell| -> String {
        (1..n)
            .filter(|&k| k != col_axis)
            .map(|k| c.conditions[k].clone())
            .collect::<Vec<_>>()
            .join(", delay ")
    };
    let mut rows: Vec<String> = Vec::new();
    for c in &map.cells {
        let r = row_key(c);
        if !rows.contains(&r) {
            rows.push(r);
        }
    }
    let (cw, ch, left, top, gap) = (88i32, 34i32, 210i32, 60i32, 50i32);
    let panel_h = top + ch * rows.len() as i32 + gap;
    let size = (
        (left + cw * cols.len() as i32 + 20).max(1120) as u32,
        (panel_h * panels.len() as i32 + 60) as u32,
    );
    flexhil_report::plot::png(out, "robustness", size, |root| {
        let font = ("sans-serif", 14).into_font();
        let bold = ("sans-serif", 16).into_font().style(FontStyle::Bold);
        let e = |e: DrawingAreaErrorKind<_>| e.to_string();
        for (p, name) in panels.iter().enumerate() {
            let y0 = p as i32 * panel_h;
            root.draw(&Text::new(
                format!("{name}: rnn / pid, worst of force error, |e1|, |e2|"),
                (10, y0 + 10),
                bold.clone(),
            ))
            .map_err(e)?;
            for (j, col) in cols.iter().enumerate() {
                root.draw(&Text::new(
                    col.clone(),
                    (left + cw * j as i32 + 8, y0 + top - 20),
                    font.clone(),
                ))
                .map_err(e)?;
            }
            for (i, row) in rows.iter().enumerate() {
                let y = y0 + top + ch * i as i32;
                root.draw(&Text::new(row.clone(), (10, y + 10), font.clone()))
                    .map_err(e)?;
                for (j, col) in cols.iter().enumerate() {
                    let Some(c) = map.cells.iter().find(|c| {
                        &c.conditions[0] == name
                            && &c.conditions[col_axis] == col
                            && &row_key(c) == row
                    }) else {
                        continue;
                    };
                    let x = left + cw * j as i32;
                    root.draw(&Rectangle::new(
                        [(x + 1, y + 1), (x + cw - 1, y + ch - 1)],
                        colour(c).filled(),
                    ))
                    .map_err(e)?;
                    let label = if !c.rnn.bounded() && !c.pid.bounded() {
                        "both diverge".to_string()
                    } else if !c.rnn.bounded() {
                        "diverged".to_string()
                    } else {
                        format!("{:.2}", c.worst_ratio())
                    };
                    let ink = if colour(c) == BOTH { WHITE } else { BLACK };
                    root.draw(&Text::new(label, (x + 6, y + 10), font.clone().color(&ink)))
                        .map_err(e)?;
                }
            }
        }
        let y = panel_h * panels.len() as i32 + 10;
        let mut x = 10;
        for (c, what) in [
            (GOOD, "rnn at most pid"),
            (FAIR, "up to 1.5x pid"),
            (NEAR, "up to 2x pid"),
            (BAD, "beyond 2x, or rnn diverged"),
            (GREY, "pid diverged"),
            (BOTH, "both diverged"),
        ] {
            root.draw(&Rectangle::new([(x, y), (x + 18, y + 18)], c.filled()))
                .map_err(e)?;
            root.draw(&Text::new(what, (x + 24, y + 2), font.clone()))
                .map_err(e)?;
            // each label as long as its words (about 7 px a character at this size)
            x += 44 + 7 * what.len() as i32;
        }
        Ok(())
    })
}
