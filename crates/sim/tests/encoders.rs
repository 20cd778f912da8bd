//! The law on quantised encoders: with the velocity differenced from the encoder angles, the
//! tracking observer (`rate_estimator = "auto"`) takes a 16-bit encoder's force band in the
//! default scenario from 1.6–1.7 N to below 0.5 N for both laws, and both laws hold on a
//! 12-bit encoder (differenced over 16 ticks in both force models, over 1 in the default).

use flexhil_control::rates::RateEstimator;
use flexhil_scenario::config::{ControllerKind, Scenario, VelocitySource};
use flexhil_sim::{offline, Metrics, Simulation};

fn root() -> std::path::PathBuf {
    std::path::PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
}

/// `file` with an encoder of `bits` per revolution, its velocity differenced over `ticks`.
fn encoder(file: &str, kind: ControllerKind, bits: u32, ticks: usize) -> Scenario {
    let mut s = Scenario::load(&root().join(file)).unwrap();
    s.controller.kind = kind;
    s.sensors.angle_rad.quantum = std::f64::consts::TAU / f64::from(1u32 << bits);
    s.sensors.velocity_source = VelocitySource::AngleDifference;
    s.sensors.velocity_window_ticks = ticks;
    s
}

/// `(held, largest |f_d − f_n| after the transient, N)` over `seconds`.
fn run(s: &Scenario, seconds: f64) -> (bool, f64) {
    let mut sim = Simulation::new(s).unwrap();
    let mut m = Metrics::new(s);
    let summary = sim.run(seconds, |r| m.add(&r.truth));
    let f = m.figures();
    let [lo, hi] = f.force_error_band_n;
    (
        offline::verdict(&summary, &f).is_ok(),
        lo.abs().max(hi.abs()),
    )
}

#[test]
fn the_observer_takes_a_16_bit_encoders_force_band_below_half_a_newton() {
    for kind in [ControllerKind::Rnn, ControllerKind::Pid] {
        let s = encoder("config/default.toml", kind, 16, 1);
        let (held, band) = run(&s, 30.0);
        assert!(held && band <= 0.5, "{kind:?}: held {held}, ±{band} N");
        let mut raw = s.clone();
        raw.controller.hybrid.rate_estimator = RateEstimator::Measured;
        let (_, raw_band) = run(&raw, 30.0);
        assert!(raw_band > 1.2, "{kind:?}, differenced rates: ±{raw_band} N");
    }
}

#[test]
fn both_laws_hold_on_a_12_bit_encoder() {
    for kind in [ControllerKind::Rnn, ControllerKind::Pid] {
        for (file, ticks) in [
            ("config/default.toml", 16),
            ("config/physical.toml", 16),
            ("config/default.toml", 1),
        ] {
            let (held, band) = run(&encoder(file, kind, 12, ticks), 30.0);
            assert!(held, "{kind:?} {file} over {ticks} ticks: ±{band} N");
        }
        // the differenced rates alone: one tick's quantum of 1.5 rad/s through kd1 = 20
        let mut raw = encoder("config/default.toml", kind, 12, 1);
        raw.controller.hybrid.rate_estimator = RateEstimator::Measured;
        assert!(
            !run(&raw, 30.0).0,
            "{kind:?} held on differenced 12-bit rates"
        );
    }
}
