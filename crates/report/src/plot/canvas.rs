//! Where a picture goes: a PNG, a PNG and an SVG drawn by the same code, or pixels in memory.

use super::style::{err, fonts};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// A picture: plain data that draws itself, by the same code on every backend.
pub trait Picture {
    /// Draw it on `root`, already filled white.
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String>;
}

/// Fill `root` white, draw `p`, and finish the file `file`.
fn onto<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    p: &impl Picture,
    file: &Path,
) -> Result<(), String> {
    root.fill(&WHITE).map_err(err)?;
    p.draw(&root)?;
    root.present()
        .map_err(|e| format!("{}: {e}", file.display()))
}

/// Draw `p` into `<stem>.png` of `size` pixels.
pub fn png(dir: &Path, stem: &str, size: (u32, u32), p: &impl Picture) -> Result<(), String> {
    fonts();
    let png = dir.join(format!("{stem}.png"));
    onto(BitMapBackend::new(&png, size).into_drawing_area(), p, &png)
}

/// Draw `p` into `<stem>.png` and `<stem>.svg` of `size` pixels.
pub fn both(dir: &Path, stem: &str, size: (u32, u32), p: &impl Picture) -> Result<(), String> {
    png(dir, stem, size, p)?;
    let svg = dir.join(format!("{stem}.svg"));
    onto(SVGBackend::new(&svg, size).into_drawing_area(), p, &svg)
}

/// Draw `p` on `size` pixels in memory: their red, green and blue, row by row.
pub fn pixels(size: (u32, u32), p: &impl Picture) -> Result<Vec<u8>, String> {
    fonts();
    let mut buf = vec![0u8; size.0 as usize * size.1 as usize * 3];
    let root = BitMapBackend::with_buffer(&mut buf, size).into_drawing_area();
    onto(root, p, Path::new("pixels"))?;
    Ok(buf)
}
