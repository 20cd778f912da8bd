//! Residual statistics per field (RMS, largest and when), and the "model valid" bound.

use crate::{Field, ShadowOptions};
use flexhil_wire::{SensorSample, ShadowSample};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, Default)]
struct Acc {
    n: u64,
    sum_sq: f64,
    max_abs: f64,
    max_at_s: f64,
    over: u64,
    first_over_at_s: Option<f64>,
}

/// Pearson's correlation of two series, summed as they come.
#[derive(Debug, Clone, Copy, Default)]
struct Corr {
    n: f64,
    sx: f64,
    sy: f64,
    sxx: f64,
    syy: f64,
    sxy: f64,
}

impl Corr {
    fn add(&mut self, x: f64, y: f64) {
        if x.is_finite() && y.is_finite() {
            self.n += 1.0;
            self.sx += x;
            self.sy += y;
            self.sxx += x * x;
            self.syy += y * y;
            self.sxy += x * y;
        }
    }

    fn value(&self) -> Option<f64> {
        let vx = self.n * self.sxx - self.sx * self.sx;
        let vy = self.n * self.syy - self.sy * self.sy;
        let r = (self.n * self.sxy - self.sx * self.sy) / (vx * vy).sqrt();
        (self.n >= 3.0 && r.is_finite()).then_some(r)
    }
}

/// The running statistics of every prediction of a shadow.
#[derive(Debug, Clone)]
pub struct ResidualStats {
    opts: ShadowOptions,
    acc: [Acc; 7],
    /// Predictions made.
    pub predicted: u64,
    /// Horizons restarted after a lost sample or command.
    pub restarts: u64,
    /// The drive's samples the shadow never received (its subscription's buffer overflowed
    /// while it was stopped or slow): never predicted.
    pub missed: u64,
    /// Predictions whose model state went non-finite.
    pub numerical_faults: u64,
    horizons: u32,
    /// Per joint: the rate residual at a full horizon's end against the horizon's angle
    /// change, and against its rate change.
    signature: [[Corr; 2]; 2],
}

impl ResidualStats {
    /// Empty statistics.
    pub fn new(opts: ShadowOptions) -> Self {
        ResidualStats {
            opts,
            acc: [Acc::default(); 7],
            predicted: 0,
            restarts: 0,
            missed: 0,
            numerical_faults: 0,
            horizons: 0,
            signature: [[Corr::default(); 2]; 2],
        }
    }

    /// Add the prediction `x` of `s`; true if a residual exceeds its bound.
    pub fn add(&mut self, x: &ShadowSample, _s: &SensorSample) -> bool {
        self.predicted += 1;
        self.horizons = self.horizons.max(x.horizon + 1);
        if x.status & flexhil_wire::shadow_status::NUMERICAL_FAULT != 0 {
            self.numerical_faults += 1;
        }
        let mut out = false;
        for (f, a) in Field::ALL.iter().zip(self.acc.iter_mut()) {
            if *f == Field::TipDeflection && !self.opts.deflection_measured {
                continue;
            }
            let r = f.residual(x);
            if !r.is_finite() {
                continue;
            }
            a.n += 1;
            a.sum_sq += r * r;
            if r.abs() > a.max_abs || a.n == 1 {
                a.max_abs = r.abs();
                a.max_at_s = x.t_s;
            }
            let b = f.bound(&self.opts.bounds);
            if b > 0.0 && r.abs() > b {
                a.over += 1;
                a.first_over_at_s.get_or_insert(x.t_s);
                out = true;
            }
        }
        out
    }

    /// A full horizon ended at `end` (started from `start`) with the prediction `x`.
    pub fn horizon_end(&mut self, start: &SensorSample, end: &SensorSample, x: &ShadowSample) {
        for j in 0..2 {
            let r = x.residual_dtheta_rad_per_s[j];
            self.signature[j][0].add(end.theta_rad[j] - start.theta_rad[j], r);
            self.signature[j][1].add(end.dtheta_rad_per_s[j] - start.dtheta_rad_per_s[j], r);
        }
    }

    /// The summary (`shadow.json`).
    pub fn summary(&self, horizon_s: f64) -> ShadowSummary {
        ShadowSummary {
            horizon_s,
            predicted: self.predicted,
            horizons: self.horizons as u64,
            restarts: self.restarts,
            missed: self.missed,
            numerical_faults: self.numerical_faults,
            deflection_measured: self.opts.deflection_measured,
            outside_run: 0,
            fields: Field::ALL
                .iter()
                .zip(&self.acc)
                .filter(|(f, _)| **f != Field::TipDeflection || self.opts.deflection_measured)
                .map(|(f, a)| FieldSummary {
                    field: f.key().to_string(),
                    label: f.label().to_string(),
                    unit: f.unit().to_string(),
                    samples: a.n,
                    rms: if a.n > 0 {
                        (a.sum_sq / a.n as f64).sqrt()
                    } else {
                        0.0
                    },
                    max_abs: a.max_abs,
                    max_at_s: a.max_at_s,
                    bound: f.bound(&self.opts.bounds),
                    over_bound: a.over,
                    first_over_at_s: a.first_over_at_s,
                })
                .collect(),
            signature: (0..2)
                .map(|j| Signature {
                    joint: j as u32 + 1,
                    horizons: self.signature[j][0].n as u64,
                    with_angle_change: self.signature[j][0].value(),
                    with_rate_change: self.signature[j][1].value(),
                })
                .collect(),
        }
    }
}

/// The residual of one field over a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FieldSummary {
    /// Its key (`theta1_rad`).
    pub field: String,
    /// Its name for people.
    pub label: String,
    /// Its unit.
    pub unit: String,
    /// Residuals counted.
    pub samples: u64,
    /// Root mean square of measured − predicted.
    pub rms: f64,
    /// Largest |measured − predicted|.
    pub max_abs: f64,
    /// When it was largest, s since activation.
    pub max_at_s: f64,
    /// The "model valid" bound (0: none).
    pub bound: f64,
    /// Samples beyond the bound.
    pub over_bound: u64,
    /// The first of them, s since activation.
    pub first_over_at_s: Option<f64>,
}

/// Where a joint's residual comes from: its rate residual at the end of each full horizon
/// that the controller's commands drove throughout (no held command, no safe action),
/// correlated with what the joint did over that horizon. A viscous friction the model lacks
/// takes rate in proportion to the angle travelled (against the motion: close to −1 with the
/// angle change); a wrong inertia in proportion to the rate gained (with the rate change).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Signature {
    /// 1 or 2.
    pub joint: u32,
    /// Full horizons counted (those the controller's commands drove throughout).
    pub horizons: u64,
    /// Correlation with the horizon's angle change (friction-like when close to ±1).
    pub with_angle_change: Option<f64>,
    /// Correlation with the horizon's rate change (inertia-like when close to ±1).
    pub with_rate_change: Option<f64>,
}

impl Signature {
    /// `friction-like`, `inertia-like` or `mixed`: the larger correlation, if above 0.8.
    pub fn reading(&self) -> &'static str {
        let a = self.with_angle_change.map_or(0.0, f64::abs);
        let r = self.with_rate_change.map_or(0.0, f64::abs);
        match (a >= 0.8, r >= 0.8) {
            _ if a.max(r) < 0.8 => "no single cause",
            (true, _) if a > r => "friction-like (follows the angle travelled)",
            _ => "inertia-like (follows the rate gained)",
        }
    }
}

/// The shadow's summary of a run (`shadow.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShadowSummary {
    /// The horizon, s.
    pub horizon_s: f64,
    /// Samples predicted.
    pub predicted: u64,
    /// Horizons (anchors on the measurement).
    pub horizons: u64,
    /// Horizons restarted after a lost sample or command.
    pub restarts: u64,
    /// The drive's samples the shadow never received (lost while it was stopped or slow):
    /// never predicted.
    #[serde(default)]
    pub missed: u64,
    /// Predictions whose model state went non-finite.
    pub numerical_faults: u64,
    /// The tip deflection was compared.
    pub deflection_measured: bool,
    /// Per field.
    pub fields: Vec<FieldSummary>,
    /// Per joint: what its residual follows.
    #[serde(default)]
    pub signature: Vec<Signature>,
    /// Samples and commands of processes the run did not start, not modelled.
    #[serde(default)]
    pub outside_run: u64,
}

impl ShadowSummary {
    /// The fields whose residual exceeded their bound.
    pub fn out_of_bound(&self) -> Vec<&FieldSummary> {
        self.fields.iter().filter(|f| f.over_bound > 0).collect()
    }

    /// The field of that key.
    pub fn field(&self, key: &str) -> Option<&FieldSummary> {
        self.fields.iter().find(|f| f.field == key)
    }

    /// One sentence per field out of its bound, for a run's list of faults.
    pub fn faults(&self) -> Vec<String> {
        let mut v: Vec<String> = self
            .out_of_bound()
            .iter()
            .map(|f| {
                format!(
                    "the model left its valid bound: {} residual up to {} {} (bound {} {}), {} samples over, the first at t = {:.3} s",
                    f.label,
                    sig(f.max_abs),
                    f.unit,
                    sig(f.bound),
                    f.unit,
                    f.over_bound,
                    f.first_over_at_s.unwrap_or(0.0)
                )
            })
            .collect();
        if self.numerical_faults > 0 {
            v.push(format!(
                "the shadow model's state went non-finite in {} predictions",
                self.numerical_faults
            ));
        }
        if self.missed > 0 {
            v.push(format!(
                "the shadow model never received {} of the drive's samples (lost while it was \
                 stopped or slow): they were not predicted",
                self.missed
            ));
        }
        v
    }
}

/// A number in 4 significant digits, exactly 0 as `0`.
pub fn sig(x: f64) -> String {
    if x == 0.0 {
        "0".into()
    } else if (1e-3..1e4).contains(&x.abs()) {
        let digits = 3 - x.abs().log10().floor() as i32;
        format!("{:.*}", digits.max(0) as usize, x)
    } else {
        format!("{x:.3e}")
    }
}

impl ShadowSummary {
    /// The shadow's last line in its log: what it predicted, how often it restarted, what it
    /// never received.
    pub fn end_line(&self) -> String {
        format!(
            "shadow: {} samples predicted, {} restarts, {} samples never received (not \
             predicted)",
            self.predicted, self.restarts, self.missed
        )
    }
}

impl std::fmt::Display for ShadowSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "shadow model: {} samples predicted in {} horizons of {} s ({} restarted after a lost sample or command{}){}",
            self.predicted,
            self.horizons,
            self.horizon_s,
            self.restarts,
            match self.missed {
                0 => String::new(),
                n => format!("; {n} samples of the drive never received, not predicted"),
            },
            if self.deflection_measured {
                ""
            } else {
                "; tip deflection not measured"
            }
        )?;
        if self.outside_run > 0 {
            writeln!(
                f,
                "  {} samples and commands of processes the run did not start were not modelled",
                self.outside_run
            )?;
        }
        writeln!(
            f,
            "  {:<24} {:>6} {:>11} {:>11} {:>9} {:>10}",
            "residual (meas − model)", "unit", "rms", "max", "max at", "bound"
        )?;
        for x in &self.fields {
            let bound = if x.bound > 0.0 {
                format!(
                    "{}{}",
                    sig(x.bound),
                    if x.over_bound > 0 { " !" } else { "" }
                )
            } else {
                "–".into()
            };
            let at = if x.max_abs > 0.0 {
                format!("{:.3} s", x.max_at_s)
            } else {
                "–".into()
            };
            writeln!(
                f,
                "  {:<24} {:>6} {:>11} {:>11} {:>9} {:>10}",
                x.label,
                x.unit,
                sig(x.rms),
                sig(x.max_abs),
                at,
                bound
            )?;
        }
        let moving = self.fields.iter().any(|x| x.max_abs > 0.0);
        for g in self.signature.iter().filter(|_| moving) {
            let c = |x: Option<f64>| x.map_or("–".into(), |v| format!("{v:+.2}"));
            writeln!(
                f,
                "  joint {} rate residual at {} horizon ends: correlation {} with the angle travelled, {} with the rate gained: {}",
                g.joint,
                g.horizons,
                c(g.with_angle_change),
                c(g.with_rate_change),
                g.reading()
            )?;
        }
        Ok(())
    }
}
