//! `## Why the late ticks were late` of a HIL run's report: every deadline miss and late
//! wake split into its stages (`flexhil_runfolder::attribution`), a table of causes, the worst ticks'
//! stages, and a stacked picture of them against the period.

use crate::plot;
use flexhil_runfolder::attribution::{Attribution, Explained, Kind};
use std::fmt::Write as _;

/// The worst ticks the table and the picture show.
pub const WORST: usize = 20;

/// The picture's size, pixels.
pub const SIZE: (u32, u32) = (1200, 560);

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

/// The stacked bars of the worst ticks: a bar a tick (`M` a miss, `W` a late wake, with its t
/// in s from `t0_ns`), its stages in µs.
pub fn picture(a: &Attribution, t0_ns: u64) -> plot::WorstTicks {
    let bars = a
        .worst(WORST)
        .iter()
        .map(|e: &&Explained| plot::Bar {
            label: format!(
                "{} {:.3}",
                if e.kind == Kind::Miss { "M" } else { "W" },
                (e.t_mono_ns as i128 - t0_ns as i128) as f64 * 1e-9
            ),
            stages_us: e.used_ns().map(|v| v as f64 * 1e-3),
        })
        .collect();
    plot::WorstTicks {
        bars,
        period_us: a.period_ns as f64 * 1e-3,
    }
}
