//! The pictures, drawn once per backend (PNG and SVG) by the same code. Text is set in the
//! embedded DejaVu Sans, so a machine without fonts draws the same figures.

use crate::series::{decimate, Along, Episode, Trace};
use flexhil_signals::CommandOutcome;
use flexhil_timing::SeriesSummary;
use plotters::coord::{CoordTranslate, Shift};
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

/// Points drawn per line at most.
pub(crate) const MAX_POINTS: usize = 4000;
const HELD: RGBColor = RGBColor(255, 165, 0);
const SAFE: RGBColor = RGBColor(220, 20, 60);
const OFFLINE: RGBColor = RGBColor(120, 120, 120);
const RUN: RGBColor = RGBColor(31, 119, 180);

fn fonts() {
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

/// Draw `f` into `<stem>.png` of `size` pixels.
pub fn png(
    dir: &Path,
    stem: &str,
    size: (u32, u32),
    f: impl Fn(&DrawingArea<BitMapBackend, Shift>) -> Result<(), String>,
) -> Result<(), String> {
    fonts();
    let png = dir.join(format!("{stem}.png"));
    let root = BitMapBackend::new(&png, size).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    f(&root)?;
    root.present()
        .map_err(|e| format!("{}: {e}", png.display()))
}

/// Draw `f` into `<stem>.png` and `<stem>.svg` of `size` pixels.
pub fn both(
    dir: &Path,
    stem: &str,
    size: (u32, u32),
    f: impl Fn(&DrawingArea<BitMapBackend, Shift>) -> Result<(), String>,
    g: impl Fn(&DrawingArea<SVGBackend, Shift>) -> Result<(), String>,
) -> Result<(), String> {
    fonts();
    let png = dir.join(format!("{stem}.png"));
    {
        let root = BitMapBackend::new(&png, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        f(&root)?;
        root.present()
            .map_err(|e| format!("{}: {e}", png.display()))?;
    }
    let svg = dir.join(format!("{stem}.svg"));
    let root = SVGBackend::new(&svg, size).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    g(&root)?;
    root.present()
        .map_err(|e| format!("{}: {e}", svg.display()))?;
    Ok(())
}

fn range(vals: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in vals.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let pad = ((hi - lo) * 0.08)
        .max(hi.abs().max(lo.abs()) * 1e-6)
        .max(1e-12);
    (lo - pad, hi + pad)
}

/// The series' legend, boxed, in the corner `pos`: the same on every picture.
fn legend<'a, DB: DrawingBackend + 'a, CT: CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
    pos: SeriesLabelPosition,
) -> Result<(), String> {
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 13))
        .position(pos)
        .draw()
        .map_err(|e| e.to_string())
}

/// An episode's band from `y.0` to `y.1`: orange while the command was held, red under the
/// safe action.
fn episode_band(e: &Episode, y: (f64, f64)) -> Rectangle<(f64, f64)> {
    let c = if e.outcome == CommandOutcome::SafeAction {
        SAFE
    } else {
        HELD
    };
    Rectangle::new([(e.from_s, y.0), (e.to_s, y.1)], c.mix(0.25).filled())
}

fn shade<DB: DrawingBackend>(
    chart: &mut ChartContext<
        '_,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    episodes: &[Episode],
    y: (f64, f64),
) -> Result<(), String> {
    chart
        .draw_series(episodes.iter().map(|e| episode_band(e, y)))
        .map_err(|e| e.to_string())?;
    Ok(())
}

/// What one panel shows.
struct Panel<'a> {
    title: &'a str,
    y_desc: &'a str,
    run: &'a [f64],
    offline: Option<&'a [f64]>,
    reference: Option<&'a [f64]>,
}

/// The paper's four panels (joint-1 error, joint-2 error, contact force with its reference,
/// tip deflection) against time: `run` labelled `label`, and `other` (a HIL run's offline
/// twin, or the PID baseline of the paper's Fig. 4) in grey beside it.
pub fn panels<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    (run, label): (&Trace, &str),
    other: Option<(&Trace, &str)>,
    episodes: &[Episode],
) -> Result<(), String> {
    let offline = other.map(|o| o.0);
    let other_label = other.map(|o| o.1).unwrap_or("");
    let root = root
        .titled(title, ("sans-serif", 24).into_font().style(FontStyle::Bold))
        .map_err(|e| e.to_string())?;
    let areas = root.split_evenly((4, 1));
    let panels = [
        Panel {
            title: "Joint 1 error  e1 = ν1d − θ1",
            y_desc: "e1 (rad)",
            run: &run.e1_rad,
            offline: offline.map(|o| &o.e1_rad[..]),
            reference: None,
        },
        Panel {
            title: "Joint 2 error  e2 = Ψ(ν1d) − θ2",
            y_desc: "e2 (rad)",
            run: &run.e2_rad,
            offline: offline.map(|o| &o.e2_rad[..]),
            reference: None,
        },
        Panel {
            title: "Contact force  f_n and its reference f_d (dashed)",
            y_desc: "force (N)",
            run: &run.f_n,
            offline: offline.map(|o| &o.f_n[..]),
            reference: Some(&run.f_d),
        },
        Panel {
            title: "Tip deflection  w_E",
            y_desc: "w_E (m)",
            run: &run.w_e_m,
            offline: offline.map(|o| &o.w_e_m[..]),
            reference: None,
        },
    ];
    let t_end = run.t_s.last().copied().unwrap_or(1.0).max(1e-3);
    for (area, p) in areas.iter().zip(&panels) {
        let y = range(
            p.run
                .iter()
                .chain(p.offline.unwrap_or(&[]))
                .chain(p.reference.unwrap_or(&[]))
                .copied(),
        );
        let mut chart = ChartBuilder::on(area)
            .caption(p.title, ("sans-serif", 18))
            .margin(8)
            .x_label_area_size(36)
            .y_label_area_size(90)
            .build_cartesian_2d(0.0..t_end, y.0..y.1)
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc("t (s)")
            .y_desc(p.y_desc)
            .y_label_formatter(&|v| format!("{v:.2e}"))
            .light_line_style(TRANSPARENT)
            .label_style(("sans-serif", 13))
            .draw()
            .map_err(|e| e.to_string())?;
        shade(&mut chart, episodes, y)?;
        if let (Some(o), Some(ot)) = (p.offline, offline) {
            chart
                .draw_series(LineSeries::new(
                    decimate(&ot.t_s, o, MAX_POINTS),
                    OFFLINE.stroke_width(2),
                ))
                .map_err(|e| e.to_string())?
                .label(other_label)
                .legend(|(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], OFFLINE.stroke_width(2))
                });
        }
        chart
            .draw_series(LineSeries::new(
                decimate(&run.t_s, p.run, MAX_POINTS),
                RUN.stroke_width(2),
            ))
            .map_err(|e| e.to_string())?
            .label(label)
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RUN.stroke_width(2)));
        if let Some(r) = p.reference {
            chart
                .draw_series(DashedLineSeries::new(
                    decimate(&run.t_s, r, MAX_POINTS),
                    8,
                    6,
                    BLACK.stroke_width(2),
                ))
                .map_err(|e| e.to_string())?
                .label("reference f_d")
                .legend(|(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(2))
                });
        }
        if !episodes.is_empty() {
            chart
                .draw_series(std::iter::empty::<Rectangle<(f64, f64)>>())
                .map_err(|e| e.to_string())?
                .label("command held (orange) / safe action (red)")
                .legend(|(x, y)| {
                    Rectangle::new([(x, y - 5), (x + 20, y + 5)], HELD.mix(0.4).filled())
                });
        }
        legend(&mut chart, SeriesLabelPosition::UpperRight)?;
    }
    Ok(())
}

/// A histogram of one timing series on log axes, its percentiles marked and the budget
/// (the period) as a red line.
pub fn histogram<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    s: &SeriesSummary,
) -> Result<(), String> {
    // rebin hdrhistogram's buckets into 10 per decade
    let per_decade = 10.0;
    let mut bins: std::collections::BTreeMap<i64, u64> = Default::default();
    for &(ns, count) in &s.histogram {
        let us = (ns.max(1) as f64) * 1e-3;
        *bins
            .entry((us.log10() * per_decade).floor() as i64)
            .or_insert(0) += count;
    }
    let lo_us = bins
        .keys()
        .next()
        .map(|k| 10f64.powf(*k as f64 / per_decade))
        .unwrap_or(1.0);
    let budget_us = s.budget_ns.map(|b| b as f64 * 1e-3);
    let hi_us = bins
        .keys()
        .next_back()
        .map(|k| 10f64.powf((*k + 1) as f64 / per_decade))
        .unwrap_or(10.0)
        .max(budget_us.unwrap_or(0.0) * 1.5);
    let max_count = bins.values().copied().max().unwrap_or(1) as f64;
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(
            (lo_us * 0.8..hi_us).log_scale(),
            (0.8..max_count * 3.0).log_scale(),
        )
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc("µs (log)")
        .y_desc("ticks (log)")
        .label_style(("sans-serif", 13))
        .draw()
        .map_err(|e| e.to_string())?;
    chart
        .draw_series(bins.iter().map(|(k, c)| {
            let a = 10f64.powf(*k as f64 / per_decade);
            let b = 10f64.powf((*k + 1) as f64 / per_decade);
            Rectangle::new([(a, 0.8), (b, *c as f64)], RUN.mix(0.7).filled())
        }))
        .map_err(|e| e.to_string())?;
    let marks = [
        ("p50", s.p50_ns, RGBColor(44, 160, 44)),
        ("p99", s.p99_ns, RGBColor(148, 103, 189)),
        ("p99.9", s.p999_ns, RGBColor(140, 86, 75)),
        ("max", s.max_ns, BLACK),
    ];
    for (name, ns, c) in marks {
        let x = (ns.max(1) as f64) * 1e-3;
        chart
            .draw_series(DashedLineSeries::new(
                vec![(x, 0.8), (x, max_count * 3.0)],
                6,
                4,
                c.stroke_width(2),
            ))
            .map_err(|e| e.to_string())?
            .label(format!("{name} {x:.1} µs"))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
    }
    if let Some(b) = budget_us {
        chart
            .draw_series(LineSeries::new(
                vec![(b, 0.8), (b, max_count * 3.0)],
                SAFE.stroke_width(3),
            ))
            .map_err(|e| e.to_string())?
            .label(format!("budget (period) {b:.0} µs: {} over", s.over_budget))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], SAFE.stroke_width(3)));
    }
    legend(&mut chart, SeriesLabelPosition::UpperRight)?;
    Ok(())
}

/// Several histograms (`(ns, count)` buckets) overlaid as step lines on log axes, the period
/// as a red line: how far one distribution sits from another.
pub fn overlay<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    series: &[(&str, Vec<(u64, u64)>)],
    period_us: f64,
) -> Result<(), String> {
    let per_decade = 10.0;
    let colours = [BLACK, RUN, HELD, RGBColor(44, 160, 44), OFFLINE];
    let rebinned: Vec<std::collections::BTreeMap<i64, u64>> = series
        .iter()
        .map(|(_, h)| {
            let mut bins = std::collections::BTreeMap::new();
            for &(ns, n) in h {
                let us = ns.max(1) as f64 * 1e-3;
                *bins
                    .entry((us.log10() * per_decade).floor() as i64)
                    .or_insert(0) += n;
            }
            bins
        })
        .collect();
    let keys = rebinned.iter().flat_map(|b| b.keys().copied());
    let (lo, hi) = keys.fold((i64::MAX, i64::MIN), |(a, b), k| (a.min(k), b.max(k)));
    let (lo, hi) = if lo > hi { (0, 30) } else { (lo, hi + 1) };
    let x0 = 10f64.powf(lo as f64 / per_decade);
    let x1 = 10f64.powf(hi as f64 / per_decade).max(period_us * 1.5);
    let top = rebinned
        .iter()
        .flat_map(|b| b.values().copied())
        .max()
        .unwrap_or(1) as f64
        * 3.0;
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d((x0 * 0.8..x1).log_scale(), (0.8..top).log_scale())
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc("µs (log)")
        .y_desc("ticks (log)")
        .light_line_style(TRANSPARENT)
        .label_style(("sans-serif", 13))
        .draw()
        .map_err(|e| e.to_string())?;
    for (i, ((name, _), bins)) in series.iter().zip(&rebinned).enumerate() {
        if bins.is_empty() {
            continue;
        }
        let c = colours[i % colours.len()];
        let mut pts = Vec::new();
        for (k, n) in bins {
            let a = 10f64.powf(*k as f64 / per_decade);
            let b = 10f64.powf((*k + 1) as f64 / per_decade);
            pts.push((a, 0.8));
            pts.push((a, *n as f64));
            pts.push((b, *n as f64));
            pts.push((b, 0.8));
        }
        chart
            .draw_series(LineSeries::new(pts, c.stroke_width(2)))
            .map_err(|e| e.to_string())?
            .label(name.to_string())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
    }
    chart
        .draw_series(LineSeries::new(
            vec![(period_us, 0.8), (period_us, top)],
            SAFE.stroke_width(3),
        ))
        .map_err(|e| e.to_string())?
        .label(format!("period {period_us:.0} µs"))
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], SAFE.stroke_width(3)));
    legend(&mut chart, SeriesLabelPosition::UpperRight)?;
    Ok(())
}

/// The driver's wake-up lateness and the controller's sensor → command latency, side by side.
pub fn histograms<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    wake: &SeriesSummary,
    latency: &SeriesSummary,
) -> Result<(), String> {
    let halves = root.split_evenly((1, 2));
    histogram(&halves[0], "Driver wake-up lateness", wake)?;
    histogram(&halves[1], "Sensor sample → command latency", latency)
}

/// Timing along the run: each sample's lateness and each command's latency (log), the
/// budget, the deadline misses and skipped ticks as marks, the episodes shaded.
pub fn along<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    a: &Along,
    period_us: f64,
    episodes: &[Episode],
) -> Result<(), String> {
    let root = root
        .titled(title, ("sans-serif", 24).into_font().style(FontStyle::Bold))
        .map_err(|e| e.to_string())?;
    let t_end = a.sample_t_s.last().copied().unwrap_or(1.0).max(1e-3);
    let rows = root.split_evenly((2, 1));
    let lines: [(&str, &[f64], &[f64]); 2] = [
        (
            "Sample lateness against the driver's schedule",
            &a.sample_t_s,
            &a.sample_lateness_us,
        ),
        (
            "Sensor sample → torque command latency",
            &a.t_s,
            &a.sensor_to_command_us,
        ),
    ];
    for (area, (caption, x, y)) in rows.iter().zip(lines) {
        let hi = y.iter().copied().fold(period_us * 2.0, f64::max) * 1.5;
        let mut chart = ChartBuilder::on(area)
            .caption(caption, ("sans-serif", 18))
            .margin(8)
            .x_label_area_size(36)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..t_end, (1.0..hi).log_scale())
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc("t (s)")
            .y_desc("µs (log)")
            .label_style(("sans-serif", 13))
            .draw()
            .map_err(|e| e.to_string())?;
        chart
            .draw_series(episodes.iter().map(|e| episode_band(e, (1.0, hi))))
            .map_err(|e| e.to_string())?;
        let pts: Vec<(f64, f64)> = decimate(x, y, MAX_POINTS)
            .into_iter()
            .map(|(t, v)| (t, v.max(1.0)))
            .collect();
        chart
            .draw_series(LineSeries::new(pts, RUN.stroke_width(1)))
            .map_err(|e| e.to_string())?
            .label("per tick (min and max of each pixel's ticks)")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RUN.stroke_width(2)));
        chart
            .draw_series(LineSeries::new(
                vec![(0.0, period_us), (t_end, period_us)],
                SAFE.stroke_width(2),
            ))
            .map_err(|e| e.to_string())?
            .label(format!("budget (period) {period_us:.0} µs"))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], SAFE.stroke_width(2)));
        chart
            .draw_series(
                a.misses_s
                    .iter()
                    .map(|t| Cross::new((*t, hi / 1.6), 6, SAFE.stroke_width(2))),
            )
            .map_err(|e| e.to_string())?
            .label(format!("deadline misses ({})", a.misses_s.len()))
            .legend(|(x, y)| Cross::new((x + 10, y), 6, SAFE.stroke_width(2)));
        chart
            .draw_series(
                a.skipped
                    .iter()
                    .map(|(t, _)| TriangleMarker::new((*t, hi / 2.6), 7, BLACK.filled())),
            )
            .map_err(|e| e.to_string())?
            .label(format!(
                "skipped ticks ({})",
                a.skipped.iter().map(|s| s.1).sum::<f64>()
            ))
            .legend(|(x, y)| TriangleMarker::new((x + 10, y), 7, BLACK.filled()));
        legend(&mut chart, SeriesLabelPosition::UpperLeft)?;
    }
    Ok(())
}
