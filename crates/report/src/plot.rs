//! The pictures, drawn once per backend (PNG and SVG) by the same code. Text is set in the
//! embedded DejaVu Sans, so a machine without fonts draws the same figures.
//!
//! Every series has one colour for what it is ([`colour`]), the same in every panel and every
//! picture; legends sit in a strip above the data, never on it; each quantity has one SI
//! prefix in every report (angle errors in µrad, deflections in µm, force errors in mN).
//!
//! The one module of the workspace that names the drawing library: the commands compute their
//! data and hand it here as plain values (a [`Picture`]), with the file to write
//! ([`png`], [`both`]). What each file draws:
//! - `colour`, `style`, `axes`, `legend`: what every picture shares (colours, fonts, titles,
//!   the quiet mesh and the log axes, SI-prefixed axes and tick labels, the legend strip);
//! - `canvas`: the backends (a PNG, a PNG and an SVG, pixels in memory);
//! - `panels`: quantities against time, a [`Figure`] of them; `control`: the control panels
//!   of a run ([`Control`]); `network`: the networks' outputs and learning ([`network_rows`]);
//!   `spectrum`: amplitude spectra with the link's modes marked ([`Spectra`]);
//! - `histogram`: timing histograms on log axes; `timing`: the report's [`Histograms`] and
//!   [`AlongRun`]; `jitter`: the bench's [`Overlays`];
//! - `attribution`: the [`WorstTicks`], stage by stage; `robustness`: the map's [`Grid`];
//!   `shadow`: the [`ShadowPanels`].

mod attribution;
mod axes;
mod canvas;
pub mod colour;
mod control;
mod histogram;
mod jitter;
mod legend;
mod network;
mod panels;
mod robustness;
mod shadow;
mod spectrum;
mod style;
mod timing;

pub use attribution::{Bar, WorstTicks};
pub use axes::{log_label, tick_label, Unit};
pub use canvas::{both, pixels, png, Picture};
pub use colour::Rgb;
pub use control::{control_rows, Control, APPLIED, MEASURED, REFERENCE};
pub use jitter::{Overlays, Series};
pub use legend::{Key, Stroke};
pub use network::network_rows;
pub use panels::{band_span, keys_of, Figure, Line, Panel, MIN_BAND_PX};
pub use robustness::{Grid, GridCell, Verdict};
pub use shadow::{ShadowField, ShadowPanels};
pub use spectrum::{Spectra, SpectrumLine, SpectrumPanel};
pub use style::fonts;
pub use timing::{AlongRun, Histograms};

/// Points drawn per line at most.
pub const MAX_POINTS: usize = 4000;
