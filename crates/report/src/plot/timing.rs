//! The timing pictures of a HIL run's report: the two histograms side by side, and the timing
//! along the run.

use super::axes::{log_label, tick_label};
use super::colour::{self, Paint as _};
use super::histogram::histogram;
use super::legend::{with_legend, Key, Stroke};
use super::panels::{episode_band, episode_keys, min_band_s};
use super::style::{err, headline, quiet, TimeLogChart};
use super::{Picture, MAX_POINTS};
use crate::series::{decimate, Along, Episode};
use flexhil_rt::timing::SeriesSummary;
use plotters::coord::Shift;
use plotters::prelude::*;

/// The driver's wake-up lateness and the controller's sensor → command latency, side by side.
#[derive(Debug, Clone, Copy)]
pub struct Histograms<'a> {
    /// The driver's wake-up lateness.
    pub wake: &'a SeriesSummary,
    /// The controller's sensor → command latency.
    pub latency: &'a SeriesSummary,
}

impl Picture for Histograms<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let halves = root.split_evenly((1, 2));
        histogram(&halves[0], "Driver wake-up lateness", self.wake)?;
        histogram(&halves[1], "Sensor sample → command latency", self.latency)
    }
}

/// Timing along the run: each sample's lateness and each command's latency (log), the
/// budget, the deadline misses, skipped ticks and unanswered samples as marks, the episodes
/// shaded.
#[derive(Debug, Clone, Copy)]
pub struct AlongRun<'a> {
    /// Its title.
    pub title: &'a str,
    /// The series along the run.
    pub along: &'a Along,
    /// The budget, the period, µs.
    pub period_us: f64,
    /// The held-command and safe-action episodes.
    pub episodes: &'a [Episode],
}

impl Picture for AlongRun<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let a = self.along;
        let root = headline(root, self.title)?;
        let body = with_legend(&root, &self.keys())?;
        let t_end = a.sample_t_s.last().copied().unwrap_or(1.0).max(1e-3);
        let rows = body.split_evenly((2, 1));
        let lines: [(&str, &[f64], &[f64]); 2] = [
            (
                "Driver wake-up lateness (each sample's wake against the cycle due)",
                &a.sample_t_s,
                &a.sample_lateness_us,
            ),
            (
                "Sensor sample → command latency",
                &a.t_s,
                &a.sensor_to_command_us,
            ),
        ];
        for (area, (caption, x, y)) in rows.iter().zip(lines) {
            self.panel(area, caption, t_end, (x, y))?;
        }
        Ok(())
    }
}

impl AlongRun<'_> {
    /// The legend: the series, the budget, and the count of each mark.
    fn keys(&self) -> Vec<Key> {
        let a = self.along;
        let mut keys = vec![
            Key::Line(
                colour::ARM,
                Stroke::Solid,
                "per tick (min and max of each pixel's ticks)".into(),
            ),
            Key::Line(
                colour::LIMIT,
                Stroke::Solid,
                format!("budget (the period) {:.0} µs", self.period_us),
            ),
            Key::Cross(
                colour::LIMIT,
                format!("deadline misses ({})", a.misses_s.len()),
            ),
            Key::Triangle(
                colour::INK,
                format!("skipped ticks ({})", a.skipped_ticks()),
            ),
            Key::Tick(
                colour::CONTROLLER,
                format!("samples no command answered ({})", a.unanswered_s.len()),
            ),
        ];
        keys.extend(episode_keys(self.episodes));
        keys
    }

    /// One panel over `0..t_end` s: the series `y` (µs) against `x` (s) on a log axis, the
    /// budget, and the marks above the data (the top decade is kept free for them).
    fn panel<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        caption: &str,
        t_end: f64,
        (x, y): (&[f64], &[f64]),
    ) -> Result<(), String> {
        let period_us = self.period_us;
        let hi = y.iter().copied().fold(period_us * 2.0, f64::max) * 2.0;
        let mut chart = ChartBuilder::on(area)
            .caption(caption, ("sans-serif", 18))
            .margin(8)
            .margin_right(20)
            .x_label_area_size(36)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..t_end, (1.0..hi).log_scale())
            .map_err(err)?;
        quiet(
            chart
                .configure_mesh()
                .x_desc("t (s)")
                .y_desc("µs (log)")
                .x_label_formatter(&|v| tick_label(*v, t_end))
                .y_label_formatter(&|v| log_label(*v)),
        )
        .draw()
        .map_err(err)?;
        let min_s = min_band_s(t_end, chart.plotting_area().dim_in_pixel().0);
        chart
            .draw_series(
                self.episodes
                    .iter()
                    .map(|e| episode_band(e, (1.0, hi), min_s)),
            )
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
        self.marks(&mut chart, hi)
    }

    /// The misses (crosses) and skips (triangles) near the top `hi`, the unanswered samples
    /// (ticks) at the foot.
    fn marks<DB: DrawingBackend>(
        &self,
        chart: &mut TimeLogChart<DB>,
        hi: f64,
    ) -> Result<(), String> {
        let a = self.along;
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
                    .map(|(t, _)| TriangleMarker::new((*t, hi / 1.2), 7, colour::INK.filled())),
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
