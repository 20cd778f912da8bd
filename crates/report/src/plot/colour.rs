//! One colour per kind of series, in every picture.

use plotters::style::{Color as _, RGBAColor, RGBColor, ShapeStyle};

/// A colour: red, green, blue (0–255).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Rgb(pub u8, pub u8, pub u8);

/// The arm: this run's ground truth, the torque the arm received (blue).
pub const ARM: Rgb = Rgb(31, 119, 180);
/// The controller's side: what the sensors reported as it saw them, what it commanded
/// (purple).
pub const CONTROLLER: Rgb = Rgb(148, 103, 189);
/// The offline simulator on the same scenario, or a baseline law (grey).
pub const OTHER: Rgb = Rgb(127, 127, 127);
/// A reference (black, dashed).
pub const REFERENCE: Rgb = Rgb(0, 0, 0);
/// A limit or a budget (red).
pub const LIMIT: Rgb = Rgb(214, 39, 40);
/// Shading of held commands (orange).
pub const HELD: Rgb = Rgb(255, 165, 0);
/// Shading of the safe action (crimson).
pub const SAFE: Rgb = Rgb(220, 20, 60);
/// Text and marks that are no series (black).
pub const INK: Rgb = Rgb(0, 0, 0);

/// The colour of a named series of the timing pictures: the same name, the same colour
/// in every panel (`flexhil bench jitter`'s subjects first, then a fixed palette).
pub fn of(name: &str) -> Rgb {
    match name {
        "cyclictest" => Rgb(0, 0, 0),
        "bare loop" => Rgb(44, 160, 44),
        "rig" => ARM,
        "rig, no recorder" => Rgb(255, 127, 14),
        _ => {
            const PALETTE: [Rgb; 5] = [
                Rgb(140, 86, 75),
                Rgb(227, 119, 194),
                Rgb(188, 189, 34),
                Rgb(23, 190, 207),
                CONTROLLER,
            ];
            let h = name
                .bytes()
                .fold(0u32, |h, b| h.wrapping_mul(31).wrapping_add(b as u32));
            PALETTE[h as usize % PALETTE.len()]
        }
    }
}

/// Our colour as the drawing library's, with the few styles the pictures make of it (the
/// library stays inside `plot`: the commands name colours by [`Rgb`]).
pub(super) trait Paint: Copy {
    /// The library's colour.
    fn paint(self) -> RGBColor;
    /// Translucent, `a` of opaque.
    fn mix(self, a: f64) -> RGBAColor {
        self.paint().mix(a)
    }
    /// A stroke `w` pixels wide.
    fn stroke_width(self, w: u32) -> ShapeStyle {
        self.paint().stroke_width(w)
    }
    /// A fill.
    fn filled(self) -> ShapeStyle {
        self.paint().filled()
    }
}

impl Paint for Rgb {
    fn paint(self) -> RGBColor {
        RGBColor(self.0, self.1, self.2)
    }
}
