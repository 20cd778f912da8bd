//! The map as a picture: for each scenario a grid, one column per surface and one row per
//! sensor set and delay, each cell coloured by its verdict and marked with its worst ratio.

use crate::robustness::{Cell, Map, MAX_RATIO};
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
    let g = Grid::of(map);
    let panel_h = TOP + CH * g.rows.len() as i32 + GAP;
    let size = (
        (LEFT + CW * g.cols.len() as i32 + 20).max(1120) as u32,
        (panel_h * g.panels.len() as i32 + 60) as u32,
    );
    crate::plot::png(out, "robustness", size, |root| {
        for (p, name) in g.panels.iter().enumerate() {
            g.panel(root, name, p as i32 * panel_h)?;
        }
        legend(root, panel_h * g.panels.len() as i32 + 10)
    })
}

/// A cell's width, pixels.
const CW: i32 = 88;
/// A cell's height, pixels.
const CH: i32 = 34;
/// The width of the rows' names, pixels.
const LEFT: i32 = 210;
/// The height above a panel's cells (its title, the columns' names), pixels.
const TOP: i32 = 60;
/// The gap between panels, pixels.
const GAP: i32 = 50;

fn err<E: std::error::Error + Send + Sync>(e: DrawingAreaErrorKind<E>) -> String {
    e.to_string()
}

/// How the map is laid out: the first axis splits the picture into panels, the
/// second-to-last (at most the third) axis makes the columns, the rest the rows.
struct Grid<'a> {
    map: &'a Map,
    panels: Vec<String>,
    col_axis: usize,
    cols: Vec<String>,
    rows: Vec<String>,
}

impl<'a> Grid<'a> {
    fn of(map: &'a Map) -> Self {
        let n = map.axes.len();
        let col_axis = n.min(3) - 1;
        let mut g = Grid {
            map,
            panels: distinct(map, 0),
            col_axis,
            cols: distinct(map, col_axis),
            rows: Vec::new(),
        };
        for c in &map.cells {
            let r = g.row_key(c);
            if !g.rows.contains(&r) {
                g.rows.push(r);
            }
        }
        g
    }

    /// The row a cell is in: its conditions on every axis but the panels' and the columns'.
    fn row_key(&self, c: &Cell) -> String {
        (1..self.map.axes.len())
            .filter(|&k| k != self.col_axis)
            .map(|k| c.conditions[k].clone())
            .collect::<Vec<_>>()
            .join(", delay ")
    }

    /// The panel of scenario `name` from `y0` down: its title, the columns' and rows' names,
    /// its cells.
    fn panel<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, plotters::coord::Shift>,
        name: &str,
        y0: i32,
    ) -> Result<(), String> {
        let font = ("sans-serif", 14).into_font();
        let bold = ("sans-serif", 16).into_font().style(FontStyle::Bold);
        root.draw(&Text::new(
            format!("{name}: rnn / pid, worst of force error, |e1|, |e2|"),
            (10, y0 + 10),
            bold,
        ))
        .map_err(err)?;
        for (j, col) in self.cols.iter().enumerate() {
            root.draw(&Text::new(
                col.clone(),
                (LEFT + CW * j as i32 + 8, y0 + TOP - 20),
                font.clone(),
            ))
            .map_err(err)?;
        }
        for (i, row) in self.rows.iter().enumerate() {
            let y = y0 + TOP + CH * i as i32;
            root.draw(&Text::new(row.clone(), (10, y + 10), font.clone()))
                .map_err(err)?;
            for (j, col) in self.cols.iter().enumerate() {
                let found = self.map.cells.iter().find(|c| {
                    c.conditions[0] == name
                        && &c.conditions[self.col_axis] == col
                        && &self.row_key(c) == row
                });
                if let Some(c) = found {
                    cell(root, c, (LEFT + CW * j as i32, y))?;
                }
            }
        }
        Ok(())
    }
}

/// One cell at `(x, y)`: coloured by its verdict, marked with its worst ratio or what diverged.
fn cell<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    c: &Cell,
    (x, y): (i32, i32),
) -> Result<(), String> {
    let font = ("sans-serif", 14).into_font();
    root.draw(&Rectangle::new(
        [(x + 1, y + 1), (x + CW - 1, y + CH - 1)],
        colour(c).filled(),
    ))
    .map_err(err)?;
    let label = if !c.rnn.bounded() && !c.pid.bounded() {
        "both diverge".to_string()
    } else if !c.rnn.bounded() {
        "diverged".to_string()
    } else {
        format!("{:.2}", c.worst_ratio())
    };
    let ink = if colour(c) == BOTH { WHITE } else { BLACK };
    root.draw(&Text::new(label, (x + 6, y + 10), font.color(&ink)))
        .map_err(err)?;
    Ok(())
}

/// The colours' legend, one line at `y`.
fn legend<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    y: i32,
) -> Result<(), String> {
    let font = ("sans-serif", 14).into_font();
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
            .map_err(err)?;
        root.draw(&Text::new(what, (x + 24, y + 2), font.clone()))
            .map_err(err)?;
        // each label as long as its words (about 7 px a character at this size)
        x += 44 + 7 * what.len() as i32;
    }
    Ok(())
}
