//! What every picture shares: the embedded fonts, the titles, the quiet mesh, the log axes,
//! and the drawing library's errors as words.

use plotters::chart::MeshStyle;
use plotters::coord::combinators::LogCoord;
use plotters::coord::ranged1d::Ranged;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::sync::Once;

/// A chart of linear axes (a quantity against time).
pub(super) type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;
/// A chart of log axes (µs against ticks).
pub(super) type LogChart<'a, DB> = ChartContext<'a, DB, Cartesian2d<LogCoord<f64>, LogCoord<f64>>>;
/// A chart of time against a log axis (µs).
pub(super) type TimeLogChart<'a, DB> =
    ChartContext<'a, DB, Cartesian2d<RangedCoordf64, LogCoord<f64>>>;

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

/// The drawing library's error, in its words.
pub(super) fn err(e: impl std::fmt::Display) -> String {
    e.to_string()
}

/// A picture's bold title (24 px) above the rest, which it returns.
pub(super) fn headline<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
) -> Result<DrawingArea<DB, Shift>, String> {
    root.titled(title, ("sans-serif", 24).into_font().style(FontStyle::Bold))
        .map_err(err)
}

/// A panel's title in a 28 px strip on top (18 px); returns the rest.
pub(super) fn strip_title<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
) -> Result<DrawingArea<DB, Shift>, String> {
    let (cap, rest) = area.split_vertically(28);
    cap.titled(title, ("sans-serif", 18)).map_err(err)?;
    Ok(rest)
}

/// The mesh of every chart: no light lines, faint bold ones, 13 px labels.
pub(super) fn quiet<'m, 'a, 'b, X: Ranged, Y: Ranged, DB: DrawingBackend>(
    m: &'m mut MeshStyle<'a, 'b, X, Y, DB>,
) -> &'m mut MeshStyle<'a, 'b, X, Y, DB> {
    m.light_line_style(TRANSPARENT)
        .bold_line_style(BLACK.mix(0.12))
        .label_style(("sans-serif", 13))
}

/// A chart over log axes `x` (µs) and `y` (ticks), its mesh drawn: the timing histograms'.
pub(super) fn log_axes<DB: DrawingBackend>(
    body: &DrawingArea<DB, Shift>,
    x: std::ops::Range<f64>,
    y: std::ops::Range<f64>,
) -> Result<LogChart<'_, DB>, String> {
    let mut chart = ChartBuilder::on(body)
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(x.log_scale(), y.log_scale())
        .map_err(err)?;
    quiet(
        chart
            .configure_mesh()
            .x_desc("µs (log)")
            .y_desc("ticks (log)")
            .x_label_formatter(&|v| super::log_label(*v))
            .y_label_formatter(&|v| super::log_label(*v)),
    )
    .draw()
    .map_err(err)?;
    Ok(chart)
}
