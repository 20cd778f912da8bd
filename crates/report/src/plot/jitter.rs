//! `flexhil bench jitter`'s picture of a rate: its subjects' histograms overlaid, two panels
//! side by side under one title.

use super::histogram::overlay;
use super::style::err;
use super::Picture;
use plotters::coord::Shift;
use plotters::prelude::*;

/// One named series of a panel: its `(ns, count)` buckets.
pub type Series<'a> = (&'a str, Vec<(u64, u64)>);

/// Two panels of overlaid histograms (each a caption and its series), the period as a red
/// line; each name has its colour ([`super::colour::of`]) in both.
#[derive(Debug, Clone, Copy)]
pub struct Overlays<'a> {
    /// The picture's title.
    pub title: &'a str,
    /// The left panel and the right one: a caption, the series.
    pub panels: [(&'a str, &'a [Series<'a>]); 2],
    /// The period, µs.
    pub period_us: f64,
}

impl Picture for Overlays<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let root = root.titled(self.title, ("sans-serif", 22)).map_err(err)?;
        let halves = root.split_evenly((1, 2));
        for (half, (caption, series)) in halves.iter().zip(self.panels) {
            overlay(half, caption, series, self.period_us)?;
        }
        Ok(())
    }
}
