//! The worst ticks of a HIL run, stage by stage: a bar a tick, its stages stacked, against the
//! period.

use super::colour::{self, Paint as _, Rgb};
use super::legend::{with_legend, Key, Stroke};
use super::style::{err, Chart};
use super::Picture;
use plotters::coord::Shift;
use plotters::prelude::*;

/// The stages stacked, bottom up (the order of a tick's stages): words and colour.
const STAGES: [(&str, Rgb); 3] = [
    ("driver wake", Rgb(31, 119, 180)),
    ("sample to controller", Rgb(255, 127, 14)),
    ("controller compute", Rgb(44, 160, 44)),
];

/// One tick's bar: its label (`M` a miss, `W` a late wake, and its time) and its stages, µs:
/// the driver's wake, the sample's way to the controller, the controller's compute.
#[derive(Debug, Clone, PartialEq)]
pub struct Bar {
    /// Written over the bar, upright.
    pub label: String,
    /// Its stages, bottom up, µs.
    pub stages_us: [f64; 3],
}

/// The stacked bars of the worst ticks, the period as a red line.
#[derive(Debug, Clone)]
pub struct WorstTicks {
    /// A bar a tick, worst first.
    pub bars: Vec<Bar>,
    /// The period, µs.
    pub period_us: f64,
}

impl Picture for WorstTicks {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let period_us = self.period_us;
        let top = self
            .bars
            .iter()
            .map(|b| b.stages_us.iter().sum::<f64>())
            .fold(period_us, f64::max)
            * 1.1;
        let keys: Vec<Key> = STAGES
            .iter()
            .map(|(w, c)| Key::Band(*c, w.to_string()))
            .chain([Key::Line(colour::LIMIT, Stroke::Solid, "the period".into())])
            .collect();
        let body = with_legend(root, &keys)?;
        let n = self.bars.len().max(1) as f64;
        let mut chart = ChartBuilder::on(&body)
            .caption("The worst ticks, stage by stage", ("sans-serif", 20))
            .margin(10)
            .x_label_area_size(30)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..n, 0.0..top)
            .map_err(err)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(0)
            .x_desc("each bar a tick: M a miss, W a late wake, with its t (s)")
            .y_desc("µs")
            .light_line_style(TRANSPARENT)
            .label_style(("sans-serif", 12))
            .draw()
            .map_err(err)?;
        for (i, bar) in self.bars.iter().enumerate() {
            draw_bar(&mut chart, i as f64, bar, top)?;
        }
        chart
            .draw_series(LineSeries::new(
                [(0.0, period_us), (n, period_us)],
                colour::LIMIT.stroke_width(2),
            ))
            .map_err(err)?;
        Ok(())
    }
}

/// One bar at `x`, its stages stacked and its label upright under the top `top`.
fn draw_bar<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    x: f64,
    bar: &Bar,
    top: f64,
) -> Result<(), String> {
    let mut base = 0.0;
    for (s, h) in bar.stages_us.iter().enumerate() {
        chart
            .draw_series([Rectangle::new(
                [(x + 0.15, base), (x + 0.85, base + h)],
                STAGES[s].1.mix(0.85).filled(),
            )])
            .map_err(err)?;
        base += h;
    }
    chart
        .draw_series([Text::new(
            bar.label.clone(),
            (x + 0.5, top * 0.985),
            ("sans-serif", 11)
                .into_font()
                .transform(FontTransform::Rotate90)
                .color(&BLACK),
        )])
        .map_err(err)?;
    Ok(())
}
