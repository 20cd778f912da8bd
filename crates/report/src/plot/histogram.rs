//! Histograms of timing series (`(ns, count)` buckets) on log axes: one with its percentiles
//! and the budget, or several overlaid as outlines.

use super::colour::{self, Paint as _, Rgb};
use super::legend::{with_legend, Key, Stroke};
use super::style::{err, log_axes, strip_title};
use flexhil_rt::timing::SeriesSummary;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::collections::BTreeMap;

/// Bins per decade of the log axis.
const PER_DECADE: f64 = 10.0;

/// The foot of the log count axis (no 0 on a log axis).
const FOOT: f64 = 0.8;

/// `(ns, count)` buckets summed into log bins of µs: bin `k` spans `edge(k)..edge(k + 1)`.
fn rebin(h: &[(u64, u64)]) -> BTreeMap<i64, u64> {
    let mut bins = BTreeMap::new();
    for &(ns, n) in h {
        let us = ns.max(1) as f64 * 1e-3;
        *bins
            .entry((us.log10() * PER_DECADE).floor() as i64)
            .or_insert(0) += n;
    }
    bins
}

/// Where log bin `k` starts, µs.
fn edge(k: i64) -> f64 {
    10f64.powf(k as f64 / PER_DECADE)
}

/// The outline of a histogram on log axes: across adjacent bins from level to level, down to
/// the floor only where bins are missing (no fill: other outlines stay visible through it).
fn outline(bins: &BTreeMap<i64, u64>) -> Vec<(f64, f64)> {
    let mut pts = Vec::new();
    let mut prev: Option<i64> = None;
    for (&k, &n) in bins {
        if prev != Some(k - 1) {
            if let Some(p) = prev {
                pts.push((edge(p + 1), FOOT));
            }
            pts.push((edge(k), FOOT));
        }
        pts.push((edge(k), n as f64));
        pts.push((edge(k + 1), n as f64));
        prev = Some(k);
    }
    if let Some(p) = prev {
        pts.push((edge(p + 1), FOOT));
    }
    pts
}

/// A percentile's mark on a histogram: its name, its value (ns), its colour.
type Mark = (&'static str, u64, Rgb);

/// The marks of p50, p99, p99.9 and the maximum.
fn percentile_marks(s: &SeriesSummary) -> [Mark; 4] {
    [
        ("p50", s.p50_ns, Rgb(44, 160, 44)),
        ("p99", s.p99_ns, Rgb(148, 103, 189)),
        ("p99.9", s.p999_ns, Rgb(140, 86, 75)),
        ("max", s.max_ns, colour::INK),
    ]
}

/// A mark's place on the log axis, µs (at least 1 ns: the log axis has no 0).
fn ns_to_us(ns: u64) -> f64 {
    ns.max(1) as f64 * 1e-3
}

/// The histogram's legend: the bins, each mark with its value, the budget with the ticks
/// over it.
fn histogram_keys(s: &SeriesSummary, marks: &[Mark], budget_us: Option<f64>) -> Vec<Key> {
    let mut keys = vec![Key::Band(colour::ARM, "ticks per bin".into())];
    for &(name, ns, c) in marks {
        keys.push(Key::Line(
            c,
            Stroke::Dashed,
            format!("{name} {:.1} µs", ns_to_us(ns)),
        ));
    }
    if let Some(b) = budget_us {
        keys.push(Key::Line(
            colour::LIMIT,
            Stroke::Solid,
            format!("budget (the period) {b:.0} µs: {} over", s.over_budget),
        ));
    }
    keys
}

/// A vertical line at `x` µs from the foot to `top` ticks.
fn upright(x: f64, top: f64) -> Vec<(f64, f64)> {
    vec![(x, FOOT), (x, top)]
}

/// A histogram of one timing series on log axes, its percentiles marked and the budget
/// (the period) as a red line.
pub(super) fn histogram<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    s: &SeriesSummary,
) -> Result<(), String> {
    let bins = rebin(&s.histogram);
    let lo_us = bins.keys().next().map(|k| edge(*k)).unwrap_or(1.0);
    let budget_us = s.budget_ns.map(|b| b as f64 * 1e-3);
    let hi_us = bins
        .keys()
        .next_back()
        .map(|k| edge(*k + 1))
        .unwrap_or(10.0)
        .max(budget_us.unwrap_or(0.0) * 1.5);
    let top = bins.values().copied().max().unwrap_or(1) as f64 * 3.0;
    let marks = percentile_marks(s);
    let rest = strip_title(area, title)?;
    let body = with_legend(&rest, &histogram_keys(s, &marks, budget_us))?;
    let mut chart = log_axes(&body, lo_us * 0.8..hi_us, FOOT..top)?;
    chart
        .draw_series(bins.iter().map(|(k, c)| {
            let (a, b) = (edge(*k), edge(*k + 1));
            Rectangle::new([(a, FOOT), (b, *c as f64)], colour::ARM.mix(0.55).filled())
        }))
        .map_err(err)?;
    for (_, ns, c) in marks {
        let line = upright(ns_to_us(ns), top);
        chart
            .draw_series(DashedLineSeries::new(line, 6, 4, c.stroke_width(2)))
            .map_err(err)?;
    }
    if let Some(b) = budget_us {
        chart
            .draw_series(LineSeries::new(
                upright(b, top),
                colour::LIMIT.stroke_width(3),
            ))
            .map_err(err)?;
    }
    Ok(())
}

/// Several histograms (`(ns, count)` buckets) overlaid as outlines on log axes, the period as
/// a red line: how far one distribution sits from another. Each series has the colour of its
/// name ([`colour::of`]) in every panel.
pub(super) fn overlay<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    series: &[(&str, Vec<(u64, u64)>)],
    period_us: f64,
) -> Result<(), String> {
    let rebinned: Vec<_> = series.iter().map(|(_, h)| rebin(h)).collect();
    let keys = rebinned.iter().flat_map(|b| b.keys().copied());
    let (lo, hi) = keys.fold((i64::MAX, i64::MIN), |(a, b), k| (a.min(k), b.max(k)));
    let (lo, hi) = if lo > hi { (0, 30) } else { (lo, hi + 1) };
    let (x0, x1) = (edge(lo), edge(hi).max(period_us * 1.5));
    let top = rebinned
        .iter()
        .flat_map(|b| b.values().copied())
        .max()
        .unwrap_or(1) as f64
        * 3.0;
    let drawn = || series.iter().zip(&rebinned).filter(|(_, b)| !b.is_empty());
    let mut legend: Vec<Key> = drawn()
        .map(|((name, _), _)| Key::Line(colour::of(name), Stroke::Solid, name.to_string()))
        .collect();
    legend.push(Key::Line(
        colour::LIMIT,
        Stroke::Solid,
        format!("period {period_us:.0} µs"),
    ));
    let rest = strip_title(area, title)?;
    let body = with_legend(&rest, &legend)?;
    let mut chart = log_axes(&body, x0 * 0.8..x1, FOOT..top)?;
    for ((name, _), bins) in drawn() {
        chart
            .draw_series(LineSeries::new(
                outline(bins),
                colour::of(name).stroke_width(2),
            ))
            .map_err(err)?;
    }
    chart
        .draw_series(LineSeries::new(
            upright(period_us, top),
            colour::LIMIT.stroke_width(3),
        ))
        .map_err(err)?;
    Ok(())
}
