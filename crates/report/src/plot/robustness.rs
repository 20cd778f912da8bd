//! `flexhil robustness`'s map as a picture: a grid per scenario, one column per surface and one
//! row per sensor set and delay, each cell coloured by its verdict and marked.

use super::colour::{Paint as _, Rgb};
use super::style::err;
use super::Picture;
use plotters::coord::Shift;
use plotters::prelude::*;

/// A cell's verdict: how `rnn` fared against `pid`, which gives its colour.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// `rnn` at most `pid` (green).
    AtMost,
    /// Up to 1.5× `pid` (light green).
    Within1_5,
    /// Up to 2× `pid` (amber).
    Within2,
    /// Beyond 2×, or `rnn` diverged (red).
    Beyond,
    /// `pid` diverged (grey).
    PidDiverged,
    /// Both diverged (dark grey).
    BothDiverged,
}

impl Verdict {
    /// Every verdict, in the legend's order, with its words.
    const ALL: [(Verdict, &'static str); 6] = [
        (Verdict::AtMost, "rnn at most pid"),
        (Verdict::Within1_5, "up to 1.5x pid"),
        (Verdict::Within2, "up to 2x pid"),
        (Verdict::Beyond, "beyond 2x, or rnn diverged"),
        (Verdict::PidDiverged, "pid diverged"),
        (Verdict::BothDiverged, "both diverged"),
    ];

    fn colour(self) -> Rgb {
        match self {
            Verdict::AtMost => Rgb(46, 160, 67),
            Verdict::Within1_5 => Rgb(150, 200, 90),
            Verdict::Within2 => Rgb(240, 190, 60),
            Verdict::Beyond => Rgb(215, 48, 39),
            Verdict::PidDiverged => Rgb(160, 160, 160),
            Verdict::BothDiverged => Rgb(90, 90, 90),
        }
    }
}

/// One cell: its verdict and what is written in it.
#[derive(Debug, Clone, PartialEq)]
pub struct GridCell {
    /// Its colour.
    pub verdict: Verdict,
    /// Its mark (the worst ratio, or what diverged).
    pub label: String,
}

/// The map: panels of the same columns and rows, each cell present or not.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    /// The columns' names.
    pub cols: Vec<String>,
    /// The rows' names.
    pub rows: Vec<String>,
    /// What the columns are (their axis' title).
    pub col_title: String,
    /// What the rows are (their axes' titles).
    pub row_title: String,
    /// Each panel: its title, its cells row by row (`cells[row][col]`).
    pub panels: Vec<(String, Vec<Vec<Option<GridCell>>>)>,
}

/// A cell's width, pixels.
const CW: i32 = 88;
/// A cell's height, pixels.
const CH: i32 = 34;
/// The width of the rows' names, pixels.
const LEFT: i32 = 210;
/// The height above a panel's cells (its title, the axes' titles, the columns' names), pixels.
const TOP: i32 = 100;
/// The gap between panels, pixels.
const GAP: i32 = 50;

impl Grid {
    /// A panel's height, pixels.
    fn panel_h(&self) -> i32 {
        TOP + CH * self.rows.len() as i32 + GAP
    }

    /// The picture's size, pixels: every panel and the legend under them.
    pub fn size(&self) -> (u32, u32) {
        (
            (LEFT + CW * self.cols.len() as i32 + 20).max(1120) as u32,
            (self.panel_h() * self.panels.len() as i32 + 60) as u32,
        )
    }

    /// Panel `p` from `y0` down: its title, the columns' and rows' names, its cells.
    fn panel<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        p: usize,
        y0: i32,
    ) -> Result<(), String> {
        let font = ("sans-serif", 14).into_font();
        let bold = ("sans-serif", 16).into_font().style(FontStyle::Bold);
        let (title, cells) = &self.panels[p];
        root.draw(&Text::new(title.clone(), (10, y0 + 10), bold))
            .map_err(err)?;
        let axis = ("sans-serif", 14).into_font().style(FontStyle::Bold);
        let cols = format!("columns: {} →", self.col_title);
        root.draw(&Text::new(cols, (LEFT + 8, y0 + 36), axis.clone()))
            .map_err(err)?;
        // on a line of its own: a long title would run into the columns' names
        let rows = format!("rows: {} ↓", self.row_title);
        root.draw(&Text::new(rows, (10, y0 + 56), axis))
            .map_err(err)?;
        for (j, col) in self.cols.iter().enumerate() {
            let at = (LEFT + CW * j as i32 + 8, y0 + TOP - 20);
            root.draw(&Text::new(col.clone(), at, font.clone()))
                .map_err(err)?;
        }
        for (i, row) in self.rows.iter().enumerate() {
            let y = y0 + TOP + CH * i as i32;
            root.draw(&Text::new(row.clone(), (10, y + 10), font.clone()))
                .map_err(err)?;
            let found = cells.get(i).into_iter().flatten().enumerate();
            for (j, c) in found.filter_map(|(j, c)| c.as_ref().map(|c| (j, c))) {
                cell(root, c, (LEFT + CW * j as i32, y))?;
            }
        }
        Ok(())
    }
}

impl Picture for Grid {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let h = self.panel_h();
        for p in 0..self.panels.len() {
            self.panel(root, p, p as i32 * h)?;
        }
        legend(root, h * self.panels.len() as i32 + 10)
    }
}

/// One cell at `(x, y)`: coloured by its verdict, its mark written in it.
fn cell<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    c: &GridCell,
    (x, y): (i32, i32),
) -> Result<(), String> {
    let font = ("sans-serif", 14).into_font();
    root.draw(&Rectangle::new(
        [(x + 1, y + 1), (x + CW - 1, y + CH - 1)],
        c.verdict.colour().filled(),
    ))
    .map_err(err)?;
    let ink = if c.verdict == Verdict::BothDiverged {
        WHITE
    } else {
        BLACK
    };
    root.draw(&Text::new(
        c.label.clone(),
        (x + 6, y + 10),
        font.color(&ink),
    ))
    .map_err(err)?;
    Ok(())
}

/// The colours' legend, one line at `y`.
fn legend<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, y: i32) -> Result<(), String> {
    let font = ("sans-serif", 14).into_font();
    let mut x = 10;
    for (v, what) in Verdict::ALL {
        root.draw(&Rectangle::new(
            [(x, y), (x + 18, y + 18)],
            v.colour().filled(),
        ))
        .map_err(err)?;
        root.draw(&Text::new(what, (x + 24, y + 2), font.clone()))
            .map_err(err)?;
        // each label as long as its words (about 7 px a character at this size)
        x += 44 + 7 * what.len() as i32;
    }
    Ok(())
}
