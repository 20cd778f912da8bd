//! The axes: a quantity's unit scaled to an SI prefix (µrad, mm, mN) so that tick labels are
//! plain numbers, the labels themselves, and the ranges padded around the data.

/// A quantity's unit, scaled to an SI prefix for its axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Unit {
    /// Radians.
    Rad,
    /// Newtons.
    Newton,
    /// Metres.
    Metre,
    /// Newton metres.
    NewtonMetre,
    /// Radians per second.
    RadPerSecond,
}

impl Unit {
    fn symbol(self) -> &'static str {
        match self {
            Unit::Rad => "rad",
            Unit::Newton => "N",
            Unit::Metre => "m",
            Unit::NewtonMetre => "N·m",
            Unit::RadPerSecond => "rad/s",
        }
    }
}

/// The factor to multiply values by and the axis unit for values up to `max_abs`: the
/// largest SI prefix (n … k) that keeps them at 1 or more (`1e-5 m` → `×1e6`, `µm`).
pub fn scaled(unit: Unit, max_abs: f64) -> (f64, String) {
    const PREFIXES: [(f64, &str); 5] =
        [(1e3, "k"), (1.0, ""), (1e-3, "m"), (1e-6, "µ"), (1e-9, "n")];
    let (p, name) = PREFIXES
        .iter()
        .find(|(p, _)| max_abs >= *p * 0.999_999)
        .copied()
        .unwrap_or(PREFIXES[PREFIXES.len() - 1]);
    // no kilo-radians: an angle that large is a fault, shown as it is
    let base = (matches!(unit, Unit::Rad | Unit::RadPerSecond) && p > 1.0)
        || max_abs == 0.0
        || !max_abs.is_finite();
    let (p, name) = if base { (1.0, "") } else { (p, name) };
    (1.0 / p, format!("{name}{}", unit.symbol()))
}

/// A tick label for `v` on an axis spanning `span`: as many decimals as the tick step needs,
/// a plain `0` at zero (never `-0` or `-6.62e-24`).
pub fn tick_label(v: f64, span: f64) -> String {
    let step = (span / 10.0).abs().max(f64::MIN_POSITIVE);
    // a span a hair short of a decade (9.98 s) ticks like the decade
    let decimals = (-(step * 1.05).log10().floor()).clamp(0.0, 6.0) as usize;
    let v = if v.abs() < step * 1e-3 { 0.0 } else { v };
    let s = format!("{v:.decimals$}");
    if s.trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        s.trim_start_matches('-').to_string()
    } else {
        s
    }
}

/// A label on a log axis: `1`, `10`, `1000`, `0.5` (no `1000.0`, no exponent below 1e6).
pub fn log_label(v: f64) -> String {
    // 1, 2 and 5 of each decade only: plotters offers every integer multiple on short ranges
    let mantissa = v / 10f64.powf(v.log10().floor());
    if ![1.0, 2.0, 5.0, 10.0]
        .iter()
        .any(|m| (mantissa - m).abs() < 1e-6)
    {
        return String::new();
    }
    if v >= 1e6 {
        format!("{v:.0e}")
    } else if v >= 1.0 {
        format!("{}", v.round() as u64)
    } else {
        let s = format!("{v:.3}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}

/// The smallest and largest finite of `v` (`None`: none is finite).
pub(super) fn extent(v: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for x in v.filter(|x| x.is_finite()) {
        lo = lo.min(x);
        hi = hi.max(x);
    }
    lo.is_finite().then_some((lo, hi))
}

/// `(lo, hi)` widened by 8 % of its span on each side, and at least by `rel` of its largest
/// magnitude and by `floor`: a flat line gets an axis of its own.
pub(super) fn padded((lo, hi): (f64, f64), rel: f64, floor: f64) -> (f64, f64) {
    let pad = ((hi - lo) * 0.08)
        .max(hi.abs().max(lo.abs()) * rel)
        .max(floor);
    (lo - pad, hi + pad)
}
