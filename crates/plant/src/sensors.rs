//! What a motor driver would report, made from the ground truth: optional seeded Gaussian noise,
//! a constant bias and quantisation per channel (all off by default).

use flexhil_signals::Measurement;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::Truth;

/// Imperfections of one kind of channel: also a `[sensors.*]` table of the scenario, key for key.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ChannelSpec {
    /// Standard deviation of additive white Gaussian noise, in the channel's unit.
    pub noise_std: f64,
    /// Constant offset added to every reading, in the channel's unit.
    pub bias: f64,
    /// Resolution: readings are rounded to a multiple of it; 0 for none.
    pub quantum: f64,
}

impl ChannelSpec {
    fn apply(&self, x: f64, rng: &mut ChaCha8Rng) -> f64 {
        let mut y = x + self.bias;
        if self.noise_std > 0.0 {
            let n: f64 = StandardNormal.sample(rng);
            y += self.noise_std * n;
        }
        if self.quantum > 0.0 {
            y = (y / self.quantum).round() * self.quantum;
        }
        y
    }
}

/// Sensor set-up of the arm.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SensorSpec {
    /// Seed of the noise generator: the same seed gives the same readings.
    pub seed: u64,
    /// Joint encoders, rad.
    pub angle: ChannelSpec,
    /// Joint velocities, rad/s.
    pub velocity: ChannelSpec,
    /// Tip deflection strain gauges, m.
    pub deflection: ChannelSpec,
    /// Tip force sensor (both components), N.
    pub force: ChannelSpec,
}

/// The sensors of one run: a spec and its seeded noise stream.
#[derive(Debug, Clone)]
pub struct Sensors {
    spec: SensorSpec,
    rng: ChaCha8Rng,
    /// No channel has any imperfection: readings are the truth.
    ideal: bool,
}

impl Sensors {
    /// Sensors with the given spec, their noise stream started from `spec.seed`.
    pub fn new(spec: SensorSpec) -> Self {
        Sensors {
            spec,
            rng: ChaCha8Rng::seed_from_u64(spec.seed),
            ideal: [spec.angle, spec.velocity, spec.deflection, spec.force]
                .iter()
                .all(|c| *c == ChannelSpec::default()),
        }
    }

    /// The reading of the ground truth `t` (no allocation).
    pub fn read(&mut self, t: &Truth, status: u32) -> Measurement {
        let s = self.spec;
        if self.ideal {
            return Measurement {
                t_s: t.t_s,
                theta_rad: t.theta_rad,
                dtheta_rad_per_s: t.dtheta_rad_per_s,
                tip_deflection_m: t.tip_deflection_m,
                tip_force_axial_n: t.tip_force_axial_n,
                tip_force_transverse_n: t.tip_force_transverse_n,
                status,
                ..Measurement::default()
            };
        }
        let r = &mut self.rng;
        Measurement {
            t_s: t.t_s,
            theta_rad: [
                s.angle.apply(t.theta_rad[0], r),
                s.angle.apply(t.theta_rad[1], r),
            ],
            dtheta_rad_per_s: [
                s.velocity.apply(t.dtheta_rad_per_s[0], r),
                s.velocity.apply(t.dtheta_rad_per_s[1], r),
            ],
            tip_deflection_m: s.deflection.apply(t.tip_deflection_m, r),
            tip_force_axial_n: s.force.apply(t.tip_force_axial_n, r),
            tip_force_transverse_n: s.force.apply(t.tip_force_transverse_n, r),
            status,
            ..Measurement::default()
        }
    }
}
