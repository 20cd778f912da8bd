//! The frequency view: amplitude spectra on log axes, the flexible link's natural
//! frequencies marked.

use super::axes::{log_label, Unit};
use super::colour::{self, Paint as _, Rgb};
use super::legend::{with_legend, Key, Stroke};
use super::style::{err, headline, quiet};
use super::Picture;
use crate::spectrum::Spectrum;
use plotters::coord::Shift;
use plotters::prelude::*;

/// One spectrum drawn: its colour, its legend text, its data.
#[derive(Debug, Clone)]
pub struct SpectrumLine {
    /// Its colour.
    pub colour: Rgb,
    /// Its legend text.
    pub label: String,
    /// The spectrum.
    pub spectrum: Spectrum,
}

/// One panel: a quantity's spectra.
#[derive(Debug, Clone)]
pub struct SpectrumPanel {
    /// Its caption.
    pub title: String,
    /// The quantity's symbol (`|f_d − f_n|`).
    pub symbol: String,
    /// The quantity's unit.
    pub unit: Unit,
    /// Its spectra.
    pub lines: Vec<SpectrumLine>,
}

/// The frequency figure: panels stacked, the modes' frequencies dashed on each.
#[derive(Debug, Clone)]
pub struct Spectra<'a> {
    /// Its title.
    pub title: &'a str,
    /// Its panels, top down.
    pub panels: Vec<SpectrumPanel>,
    /// The flexible link's natural frequencies, Hz.
    pub modes_hz: Vec<f64>,
}

impl Picture for Spectra<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        super::style::fonts();
        let root = headline(root, self.title)?;
        let mut keys: Vec<Key> = Vec::new();
        for l in self.panels.iter().flat_map(|p| &p.lines) {
            let k = Key::Line(l.colour, Stroke::Solid, l.label.clone());
            if !keys.contains(&k) {
                keys.push(k);
            }
        }
        keys.push(Key::Line(
            colour::LIMIT,
            Stroke::Dashed,
            "natural frequencies of the flexible link (clamped beam with its tip mass)".into(),
        ));
        let body = with_legend(&root, &keys)?;
        let areas = body.split_evenly((self.panels.len().max(1), 1));
        for (a, p) in areas.iter().zip(&self.panels) {
            self.panel(a, p)?;
        }
        Ok(())
    }
}

impl Spectra<'_> {
    /// One panel: its spectra on log axes, each mode dashed and named.
    fn panel<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        p: &SpectrumPanel,
    ) -> Result<(), String> {
        let (k, unit) = p.unit.axis();
        let pts = |l: &SpectrumLine| -> Vec<(f64, f64)> {
            l.spectrum
                .f_hz
                .iter()
                .zip(&l.spectrum.amplitude)
                .map(|(f, a)| (*f, a * k))
                .filter(|(_, a)| a.is_finite() && *a > 0.0)
                .collect()
        };
        let all: Vec<(f64, f64)> = p.lines.iter().flat_map(pts).collect();
        let f_lo = all.iter().map(|p| p.0).fold(f64::INFINITY, f64::min);
        let f_hi = all.iter().map(|p| p.0).fold(0.0, f64::max);
        let a_hi = all.iter().map(|p| p.1).fold(0.0, f64::max);
        if all.is_empty() || f_hi <= f_lo || a_hi <= 0.0 {
            let said = if p.lines.is_empty() {
                "Too few samples in the window for a spectrum.".to_string()
            } else {
                format!("{} is 0 throughout: it has no spectrum.", p.symbol)
            };
            return super::panels::note_panel(area, &p.title, &said);
        }
        // six decades under the peak: the noise floor, not the rounding's 1e-16
        let a_lo = a_hi * 1e-6;
        let mut chart = ChartBuilder::on(area)
            .caption(&p.title, ("sans-serif", 17))
            .margin(8)
            .margin_right(20)
            .x_label_area_size(40)
            .y_label_area_size(80)
            .build_cartesian_2d((f_lo..f_hi).log_scale(), (a_lo..a_hi * 3.0).log_scale())
            .map_err(err)?;
        quiet(
            chart
                .configure_mesh()
                .x_desc("frequency (Hz, log)")
                .y_desc(format!("amplitude of {} ({unit}, log)", p.symbol))
                .x_label_formatter(&|v| log_label(*v))
                .y_label_formatter(&|v| log_label(*v)),
        )
        .draw()
        .map_err(err)?;
        for l in &p.lines {
            let v: Vec<(f64, f64)> = pts(l).into_iter().map(|(f, a)| (f, a.max(a_lo))).collect();
            chart
                .draw_series(LineSeries::new(v, l.colour.stroke_width(1)))
                .map_err(err)?;
        }
        for (i, f) in self.modes_hz.iter().enumerate() {
            if !(f_lo..=f_hi).contains(f) {
                continue;
            }
            chart
                .draw_series(DashedLineSeries::new(
                    [(*f, a_lo), (*f, a_hi * 3.0)],
                    8,
                    5,
                    colour::LIMIT.stroke_width(2),
                ))
                .map_err(err)?;
            let name = format!("mode {}: {:.2} Hz", i + 1, f);
            chart
                .draw_series([Text::new(name, (*f * 1.06, a_hi * 1.5), ("sans-serif", 14))])
                .map_err(err)?;
        }
        Ok(())
    }
}
