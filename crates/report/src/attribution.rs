//! `## Why the late ticks were late` of a HIL run's report: every deadline miss and late
//! wake split into its stages (`flexhil_runfolder::attribution`), a table of causes, the worst ticks'
//! stages, and a stacked picture of them against the period.

use crate::plot::{self, colour};
use flexhil_runfolder::attribution::{Attribution, Explained, Kind};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::fmt::Write as _;

/// The worst ticks the table and the picture show.
pub const WORST: usize = 20;

/// The picture's size, pixels.
pub const SIZE: (u32, u32) = (1200, 560);

/// The stages stacked, bottom up: words and colour.
const STAGES: [(&str, RGBColor); 3] = [
    ("driver wake", RGBColor(31, 119, 180)),
    ("sample to controller", RGBColor(255, 127, 14)),
    ("controller compute", RGBColor(44, 160, 44)),
];

/// The section's Markdown (with `figure` the picture's file name when one was drawn).
pub fn markdown(a: &Attribution, t0_ns: u64, figure: Option<&str>) -> String {
    let mut md = String::from("\n### Why the late ticks were late\n\n");
    if a.misses.is_empty() && a.late_wakes.is_empty() {
        let _ = writeln!(
            md,
            "No deadline miss and no wake over a period late in {} samples.",
            a.ticks
        );
        return md;
    }
    let _ = writeln!(
        md,
        "Every deadline miss and every wake more than a period late, split into its stages from the processes' own stamps. {}\n",
        a.medians_line()
    );
    md.push_str(&a.counts_markdown());
    let _ = writeln!(
        md,
        "\nThe {} worst (µs; t from the first sample; slack: the command's time to spare before the driver's next wake, negative when sent after it):\n",
        a.worst(WORST).len()
    );
    md.push_str(&a.worst_markdown(WORST, t0_ns));
    if let Some(f) = figure {
        let svg = f.replace(".png", ".svg");
        let _ = writeln!(md, "\n![the worst ticks' stages]({f})\n\n[SVG]({svg}). Each bar one miss (M) or late wake (W), its stages stacked; red: the period.");
    }
    md
}

/// The stacked bars of the worst ticks.
pub fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    a: &Attribution,
    t0_ns: u64,
) -> Result<(), String> {
    let worst: Vec<&Explained> = a.worst(WORST);
    let period_us = a.period_ns as f64 * 1e-3;
    let top = worst
        .iter()
        .map(|e| e.used_ns().iter().sum::<u64>() as f64 * 1e-3)
        .fold(period_us, f64::max)
        * 1.1;
    let body = plot::with_legend(
        root,
        &STAGES
            .iter()
            .map(|(w, c)| plot::Key::Band(*c, w.to_string()))
            .chain([plot::Key::Line(
                colour::LIMIT,
                plot::Stroke::Solid,
                "the period".into(),
            )])
            .collect::<Vec<_>>(),
    )?;
    let n = worst.len().max(1) as f64;
    let mut chart = ChartBuilder::on(&body)
        .caption("The worst ticks, stage by stage", ("sans-serif", 20))
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..n, 0.0..top)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(0)
        .x_desc("each bar a tick: M a miss, W a late wake, with its t (s)")
        .y_desc("µs")
        .light_line_style(TRANSPARENT)
        .label_style(("sans-serif", 12))
        .draw()
        .map_err(|e| e.to_string())?;
    for (i, e) in worst.iter().enumerate() {
        let x = i as f64;
        let mut base = 0.0;
        for (s, v) in e.used_ns().iter().enumerate() {
            let h = *v as f64 * 1e-3;
            chart
                .draw_series([Rectangle::new(
                    [(x + 0.15, base), (x + 0.85, base + h)],
                    STAGES[s].1.mix(0.85).filled(),
                )])
                .map_err(|e| e.to_string())?;
            base += h;
        }
        let label = format!(
            "{} {:.3}",
            if e.kind == Kind::Miss { "M" } else { "W" },
            e.t_mono_ns.saturating_sub(t0_ns) as f64 * 1e-9
        );
        chart
            .draw_series([Text::new(
                label,
                (x + 0.5, top * 0.985),
                ("sans-serif", 11)
                    .into_font()
                    .transform(FontTransform::Rotate90)
                    .color(&BLACK),
            )])
            .map_err(|e| e.to_string())?;
    }
    chart
        .draw_series(LineSeries::new(
            [(0.0, period_us), (n, period_us)],
            colour::LIMIT.stroke_width(2),
        ))
        .map_err(|e| e.to_string())?;
    Ok(())
}
