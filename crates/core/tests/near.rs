//! The carried trigonometry of `near` against libm: rounding-level agreement along the walks a
//! control loop makes (slow drifts, tick-sized steps), exact after jumps, NaN passed through.

use flexhil_core::kinematics::near::{small_angle_sin_cos, NearAsin, NearSinCos, REANCHOR};
use proptest::prelude::*;

#[test]
fn the_small_angle_series_is_exact_to_rounding_up_to_a_hundredth_of_a_radian() {
    for k in -100..=100 {
        let d = k as f64 * 1e-4;
        let (s, c) = small_angle_sin_cos(d);
        // two ulp of the result
        assert!(
            (s - d.sin()).abs() <= 4.5e-16 * d.abs(),
            "{d}: {s} vs {}",
            d.sin()
        );
        assert!((c - d.cos()).abs() <= 2.3e-16, "{d}");
    }
}

/// The bound of both walks: the worst of 100 000 walks of each kind was 2.3e-15 (sin, cos) and
/// 2.4e-15 (asin), the rounding of up to 64 carried steps; 2e-15 failed on a rare walk.
const WALK_TOL: f64 = 3e-15;

/// A deterministic walk's steps (xorshift), uniform in `[−1, 1]`.
fn steps(seed: u64) -> impl Iterator<Item = f64> {
    let mut r = seed | 1;
    std::iter::repeat_with(move || {
        r ^= r << 13;
        r ^= r >> 7;
        r ^= r << 17;
        (r % 2001) as f64 / 1000.0 - 1.0
    })
}

proptest! {
    /// A random walk of 5 000 steps up to `step` rad each: every value within [`WALK_TOL`] of libm's.
    #[test]
    fn sin_cos_carried_along_a_walk_stays_within_rounding(
        x0 in -4.0f64..4.0,
        step in 1e-7f64..5e-3,
        seed in any::<u64>(),
    ) {
        let mut t = NearSinCos::new();
        let mut x = x0;
        for u in steps(seed).take(5000) {
            x += step * u;
            let (s, c) = t.at(x);
            prop_assert!((s - x.sin()).abs() <= WALK_TOL && (c - x.cos()).abs() <= WALK_TOL,
                "x {x}: {s} {c} vs {} {}", x.sin(), x.cos());
        }
    }

    /// The same for the arcsine, over the range the law's `Ψ` uses.
    #[test]
    fn asin_carried_along_a_walk_stays_within_rounding(
        s0 in -0.85f64..0.85,
        step in 1e-8f64..5e-4,
        seed in any::<u64>(),
    ) {
        let mut t = NearAsin::new();
        let mut s = s0;
        for u in steps(seed).take(5000) {
            s = (s + step * u).clamp(-0.95, 0.95);
            let y = t.at(s);
            prop_assert!((y - s.asin()).abs() <= WALK_TOL, "s {s}: {y} vs {}", s.asin());
        }
    }
}

#[test]
fn jumps_and_non_finite_values_fall_back_to_libm_exactly() {
    let mut t = NearSinCos::new();
    assert_eq!(t.at(0.3), 0.3f64.sin_cos(), "the first call is exact");
    assert_eq!(t.at(2.0), 2.0f64.sin_cos(), "a jump is exact");
    let (s, c) = t.at(f64::NAN);
    assert!(s.is_nan() && c.is_nan());
    assert_eq!(t.at(1.0), 1.0f64.sin_cos(), "recovers after NaN");
    let mut a = NearAsin::new();
    assert_eq!(a.at(0.5), 0.5f64.asin());
    assert!(a.at(1.5).is_nan(), "outside [-1, 1]");
    assert_eq!(a.at(0.2), 0.2f64.asin(), "recovers");
    assert_eq!(a.at(0.95), 0.95f64.asin(), "near ±1 exact");
}

#[test]
fn the_trackers_re_anchor_on_libm_every_reanchor_calls() {
    let mut t = NearSinCos::new();
    let mut x = 0.7;
    t.at(x);
    for _ in 0..REANCHOR {
        x += 1e-4;
        t.at(x);
    }
    // this call is the anchor: bit-identical to libm
    x += 1e-4;
    assert_eq!(t.at(x), x.sin_cos());
}
