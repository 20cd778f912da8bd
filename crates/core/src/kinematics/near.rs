//! Sines, cosines and arcsines of quantities that move little from one control tick to the
//! next (joint angles, the reference, `Ψ`'s argument): the last tick's values carried forward
//! by the increment instead of a libm call each tick (four `sin_cos` and an `asin` were a fifth
//! of the RNN law's step). Each tracker falls back to the exact function when the
//! increment is large, the argument is not finite, or every [`REANCHOR`] calls, so its error
//! against libm stays at rounding level (tested: `tests/near.rs`).

/// Calls between exact re-anchorings: the carried values' rounding errors add up as a random
/// walk of ~1e-16 per call, so ≤ ~1e-15 between anchors.
pub const REANCHOR: u32 = 64;

/// Largest increment carried forward, rad (the series below are exact to 2e-18 there).
const MAX_STEP_RAD: f64 = 1e-2;

/// `(sin δ, cos δ)` from their series to `δ⁶`: truncation below 2e-18 for `|δ| ≤ 0.01` rad.
/// The coefficients are multiplied, not divided: a division by a constant is a real `divsd`
/// (10–20 cycles, unpipelined), and the plant calls this twice per RK4 stage.
#[inline]
pub fn small_angle_sin_cos(d: f64) -> (f64, f64) {
    const S3: f64 = 1.0 / 6.0;
    const S5: f64 = 1.0 / 120.0;
    const C4: f64 = 1.0 / 24.0;
    const C6: f64 = 1.0 / 720.0;
    let d2 = d * d;
    (
        d * (1.0 - d2 * (S3 - d2 * S5)),
        1.0 - d2 * (0.5 - d2 * (C4 - d2 * C6)),
    )
}

/// `(sin(x + δ), cos(x + δ))` from `(sin x, cos x)` by angle addition with
/// [`small_angle_sin_cos`]`(δ)`: for `|δ| ≤ 0.01` rad.
#[inline]
pub fn rotate((s, c): (f64, f64), d: f64) -> (f64, f64) {
    let (sd, cd) = small_angle_sin_cos(d);
    (s * cd + c * sd, c * cd - s * sd)
}

/// `sin x`, `cos x` of an `x` that moves little between calls: the last values rotated by
/// `δ = x − x_last` (angle addition with [`small_angle_sin_cos`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NearSinCos {
    x: f64,
    sin: f64,
    cos: f64,
    age: u32,
}

impl Default for NearSinCos {
    fn default() -> Self {
        NearSinCos::new()
    }
}

impl NearSinCos {
    /// A tracker whose first call is exact.
    pub const fn new() -> Self {
        NearSinCos {
            x: f64::NAN,
            sin: f64::NAN,
            cos: f64::NAN,
            age: REANCHOR,
        }
    }

    /// `(sin x, cos x)`.
    #[inline]
    pub fn at(&mut self, x: f64) -> (f64, f64) {
        let d = x - self.x;
        // false for a NaN anywhere: exact
        let carry = self.age < REANCHOR && d.abs() <= MAX_STEP_RAD;
        if !carry {
            let (sin, cos) = x.sin_cos();
            *self = NearSinCos {
                x,
                sin,
                cos,
                age: 0,
            };
        } else {
            let (sin, cos) = rotate((self.sin, self.cos), d);
            *self = NearSinCos {
                x,
                sin,
                cos,
                age: self.age + 1,
            };
        }
        (self.sin, self.cos)
    }
}

/// `asin s` of an `s` that moves little between calls, by the difference formula
/// `asin s − asin s₀ = asin(s·√(1−s₀²) − s₀·√(1−s²))` with the small arcsine from its series
/// (to `d⁵`; the next term is below 1e-19 for the steps taken). Exact `asin` when
/// `|s − s₀| > 1e-3`, `|s| > 0.9` (where `√(1−s²)` loses digits) or every [`REANCHOR`] calls.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NearAsin {
    s: f64,
    /// `√(1 − s²)`.
    c: f64,
    y: f64,
    age: u32,
}

impl Default for NearAsin {
    fn default() -> Self {
        NearAsin::new()
    }
}

impl NearAsin {
    /// A tracker whose first call is exact.
    pub const fn new() -> Self {
        NearAsin {
            s: f64::NAN,
            c: f64::NAN,
            y: f64::NAN,
            age: REANCHOR,
        }
    }

    /// `asin s` (NaN outside `[−1, 1]`, as `f64::asin`).
    #[inline]
    pub fn at(&mut self, s: f64) -> f64 {
        let c = ((1.0 - s) * (1.0 + s)).sqrt();
        let carry = self.age < REANCHOR && (s - self.s).abs() <= 1e-3 && s.abs() <= 0.9;
        if !carry {
            *self = NearAsin {
                s,
                c,
                y: s.asin(),
                age: 0,
            };
        } else {
            let d = s * self.c - self.s * c;
            let d2 = d * d;
            *self = NearAsin {
                s,
                c,
                y: self.y + d * (1.0 + d2 * (1.0 / 6.0 + d2 * (3.0 / 40.0))),
                age: self.age + 1,
            };
        }
        self.y
    }
}
