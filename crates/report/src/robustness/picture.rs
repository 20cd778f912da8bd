//! The map as a picture: for each scenario a grid, one column per surface and one row per
//! sensor set and delay, each cell coloured by its verdict and marked with its worst ratio
//! (drawn by [`crate::plot::Grid`]).

use crate::plot::{Grid, GridCell, Verdict};
use crate::robustness::{Cell, Map, MAX_RATIO};
use std::path::Path;

/// A cell's verdict: which of `rnn` and `pid` diverged, else how far `rnn`'s worst ratio is.
fn verdict(c: &Cell) -> Verdict {
    if !c.rnn.bounded() && !c.pid.bounded() {
        Verdict::BothDiverged
    } else if !c.rnn.bounded() {
        Verdict::Beyond
    } else if !c.pid.bounded() {
        Verdict::PidDiverged
    } else {
        let r = c.worst_ratio();
        if r <= 1.0 {
            Verdict::AtMost
        } else if r <= 1.5 {
            Verdict::Within1_5
        } else if r <= MAX_RATIO {
            Verdict::Within2
        } else {
            Verdict::Beyond
        }
    }
}

/// What a cell says: its worst ratio, or what diverged.
fn mark(c: &Cell) -> String {
    if !c.rnn.bounded() && !c.pid.bounded() {
        "both diverge".to_string()
    } else if !c.rnn.bounded() {
        "diverged".to_string()
    } else {
        format!("{:.2}", c.worst_ratio())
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

/// An axis' title in one word for a row's label: its last word before any parenthesis
/// (`extra delay (ticks)` → `delay`).
fn short_title(title: &str) -> &str {
    let head = title.split('(').next().unwrap_or(title).trim();
    head.rsplit(' ').next().unwrap_or(head)
}

/// Draw the map into `robustness.png` in `out`.
pub fn draw(map: &Map, out: &Path) -> Result<(), String> {
    let n = map.axes.len();
    if n < 2 || map.cells.is_empty() {
        return Err("a map needs a scenario axis and at least one more".into());
    }
    let grid = Layout::of(map).grid();
    crate::plot::png(out, "robustness", grid.size(), &grid)
}

/// How the map is laid out: the first axis splits the picture into panels, the
/// second-to-last (at most the third) axis makes the columns, the rest the rows.
struct Layout<'a> {
    map: &'a Map,
    panels: Vec<String>,
    col_axis: usize,
    cols: Vec<String>,
    rows: Vec<String>,
}

impl<'a> Layout<'a> {
    fn of(map: &'a Map) -> Self {
        let n = map.axes.len();
        let col_axis = n.min(3) - 1;
        let mut g = Layout {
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

    /// The row a cell is in: its conditions on every axis but the panels' and the columns',
    /// a bare number named by its axis (`delay 1`, of `extra delay (ticks)`).
    fn row_key(&self, c: &Cell) -> String {
        (1..self.map.axes.len())
            .filter(|&k| k != self.col_axis)
            .map(|k| {
                let v = &c.conditions[k];
                match v.parse::<f64>() {
                    Ok(_) => format!("{} {v}", short_title(&self.map.axes[k])),
                    Err(_) => v.clone(),
                }
            })
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// The cells of scenario `name`'s panel, row by row.
    fn cells(&self, name: &str) -> Vec<Vec<Option<GridCell>>> {
        let at = |row: &String, col: &String| {
            self.map.cells.iter().find(|c| {
                c.conditions[0] == name
                    && &c.conditions[self.col_axis] == col
                    && &self.row_key(c) == row
            })
        };
        self.rows
            .iter()
            .map(|row| {
                self.cols
                    .iter()
                    .map(|col| {
                        at(row, col).map(|c| GridCell {
                            verdict: verdict(c),
                            label: mark(c),
                        })
                    })
                    .collect()
            })
            .collect()
    }

    /// The grid to draw: a panel per scenario, titled.
    fn grid(&self) -> Grid {
        let axes = &self.map.axes;
        let row_title = (1..axes.len())
            .filter(|&k| k != self.col_axis)
            .map(|k| axes[k].clone())
            .collect::<Vec<_>>()
            .join(", ");
        Grid {
            cols: self.cols.clone(),
            rows: self.rows.clone(),
            col_title: axes[self.col_axis].clone(),
            row_title,
            panels: self
                .panels
                .iter()
                .map(|name| {
                    let title = format!("{name}: rnn / pid, worst of force error, |e1|, |e2|");
                    (title, self.cells(name))
                })
                .collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robustness::Outcome;
    use flexhil_scenario::figures::Figures;

    #[test]
    fn the_map_names_what_its_columns_and_rows_are() {
        let figures = Figures {
            max_abs_e1_rad: 1e-6,
            max_abs_e2_rad: 1e-6,
            force_error_band_n: [-1e-3, 1e-3],
            ..Figures::default()
        };
        let o = Outcome {
            figures,
            numerical_fault: false,
        };
        let cell = |c: [&str; 4]| Cell {
            conditions: c.iter().map(|s| s.to_string()).collect(),
            rnn: o.clone(),
            pid: o.clone(),
        };
        let map = Map {
            axes: ["scenario", "sensors", "surface", "extra delay (ticks)"]
                .map(String::from)
                .to_vec(),
            cells: vec![
                cell(["default", "ideal", "rigid", "0"]),
                cell(["default", "ideal", "2e3/10", "1"]),
            ],
        };
        let g = Layout::of(&map).grid();
        assert_eq!(g.col_title, "surface");
        assert_eq!(g.row_title, "sensors, extra delay (ticks)");
        assert_eq!(g.cols, ["rigid", "2e3/10"]);
        assert_eq!(g.rows, ["ideal, delay 0", "ideal, delay 1"]);
    }
}
