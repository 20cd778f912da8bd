//! The axes: a quantity's unit with its fixed SI prefix (µrad, µm, mN), the tick labels as
//! plain numbers, and the ranges padded around the data.

/// A quantity's axis unit, its SI prefix fixed by the quantity (never by the run's values: an
/// angle error is in µrad in every report, whether it peaks at 0.3 µrad or at 3000 µrad).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Unit {
    /// Angles, rad.
    Rad,
    /// Angle errors and residuals, µrad.
    MicroRad,
    /// Angular rates, rad/s.
    RadPerSecond,
    /// Angular rate residuals, µrad/s.
    MicroRadPerSecond,
    /// Forces, N.
    Newton,
    /// Force errors and residuals, mN.
    MilliNewton,
    /// Deflections and their residuals, µm.
    MicroMetre,
    /// Torques, N·m.
    NewtonMetre,
    /// The networks' small torques (their outputs, their learning errors), mN·m.
    MilliNewtonMetre,
    /// A pure number (a learning rate).
    Number,
}

impl Unit {
    /// The factor from SI and the axis' unit symbol (`""` for a pure number).
    pub fn axis(self) -> (f64, &'static str) {
        match self {
            Unit::Rad => (1.0, "rad"),
            Unit::MicroRad => (1e6, "µrad"),
            Unit::RadPerSecond => (1.0, "rad/s"),
            Unit::MicroRadPerSecond => (1e6, "µrad/s"),
            Unit::Newton => (1.0, "N"),
            Unit::MilliNewton => (1e3, "mN"),
            Unit::MicroMetre => (1e6, "µm"),
            Unit::NewtonMetre => (1.0, "N·m"),
            Unit::MilliNewtonMetre => (1e3, "mN·m"),
            Unit::Number => (1.0, ""),
        }
    }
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
    if !(1e-3..1e6).contains(&v) {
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
