//! What a motor driver would report, made from the ground truth: optional seeded Gaussian noise,
//! a constant bias and quantisation per channel (all off by default), and optionally the joint
//! velocities derived from the reported (quantised) angles, as most drives derive them.

use flexhil_core::signals::Measurement;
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
        quantise(y, self.quantum)
    }
}

/// `x` rounded to a multiple of `quantum` (unchanged for a quantum of 0).
#[inline]
fn quantise(x: f64, quantum: f64) -> f64 {
    if quantum > 0.0 {
        (x / quantum).round() * quantum
    } else {
        x
    }
}

/// The longest window of a derived velocity, samples.
pub const MAX_VELOCITY_WINDOW: usize = 64;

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
    /// Report each joint velocity as the difference quotient of the reported angles over the
    /// last `velocity_window` samples, `(θ_k − θ_{k−n})/(t_k − t_{k−n})` (then the velocity
    /// channel's own noise, bias and quantum on top); `None`: a velocity sensor (tachometer,
    /// or the drive's own estimate) read through the velocity channel.
    pub velocity_window: Option<usize>,
}

/// The sensors of one run: a spec and its seeded noise stream.
#[derive(Debug, Clone)]
pub struct Sensors {
    spec: SensorSpec,
    rng: ChaCha8Rng,
    /// No channel has any imperfection: readings are the truth.
    ideal: bool,
    /// Reported angles and their times, newest at `newest` (derived velocity only).
    history: [([f64; 2], f64); MAX_VELOCITY_WINDOW + 1],
    newest: usize,
    /// Samples in `history`.
    filled: usize,
}

impl Sensors {
    /// Sensors with the given spec, their noise stream started from `spec.seed`.
    pub fn new(spec: SensorSpec) -> Self {
        Sensors {
            spec,
            rng: ChaCha8Rng::seed_from_u64(spec.seed),
            ideal: spec.velocity_window.is_none()
                && [spec.angle, spec.velocity, spec.deflection, spec.force]
                    .iter()
                    .all(|c| *c == ChannelSpec::default()),
            history: [([0.0; 2], 0.0); MAX_VELOCITY_WINDOW + 1],
            newest: 0,
            filled: 0,
        }
    }

    /// The velocity from the reported angles `theta` at `t_s` over the window (the first
    /// sample fills the history as if the arm had moved steadily at its true velocity `v`).
    fn derived_velocity(&mut self, n: usize, theta: [f64; 2], t_s: f64, v: [f64; 2]) -> [f64; 2] {
        let n = n.clamp(1, MAX_VELOCITY_WINDOW);
        let len = self.history.len();
        if self.filled == 0 {
            let q = self.spec.angle.quantum;
            for k in 1..=len {
                // the k-th sample back (index 0 the newest), a nominal 1 ms apart
                let dt = k as f64 * 1e-3;
                let th = std::array::from_fn(|i| quantise(theta[i] - v[i] * dt, q));
                self.history[(len + 1 - k) % len] = (th, t_s - dt);
            }
            self.newest = 0;
            self.filled = len;
        }
        self.newest = (self.newest + 1) % len;
        self.history[self.newest] = (theta, t_s);
        let (old, t_old) = self.history[(self.newest + len - n) % len];
        let dt = t_s - t_old;
        if dt > 0.0 {
            [(theta[0] - old[0]) / dt, (theta[1] - old[1]) / dt]
        } else {
            [0.0; 2]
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
        let theta_rad = [
            s.angle.apply(t.theta_rad[0], r),
            s.angle.apply(t.theta_rad[1], r),
        ];
        let velocity = match s.velocity_window {
            Some(n) => self.derived_velocity(n, theta_rad, t.t_s, t.dtheta_rad_per_s),
            None => t.dtheta_rad_per_s,
        };
        let r = &mut self.rng;
        Measurement {
            t_s: t.t_s,
            theta_rad,
            dtheta_rad_per_s: [
                s.velocity.apply(velocity[0], r),
                s.velocity.apply(velocity[1], r),
            ],
            tip_deflection_m: s.deflection.apply(t.tip_deflection_m, r),
            tip_force_axial_n: s.force.apply(t.tip_force_axial_n, r),
            tip_force_transverse_n: s.force.apply(t.tip_force_transverse_n, r),
            status,
            ..Measurement::default()
        }
    }
}
