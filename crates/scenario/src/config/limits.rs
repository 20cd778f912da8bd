//! The table of limits: every range-checked key of a scenario with its allowed range, its unit
//! and the words its error says. [`Scenario::validate`](crate::config::Scenario::validate) checks each
//! key against its row here and nowhere else. Where a command-line option or another process
//! checks a key's range too, the row is built from the constant both use: `run.duration_s`
//! checks through `flexhil_rt::check_run_s`, the one check of every `--duration`, and says its
//! words ([`Range::RunLength`]); the keys a driver honours are the contract's rows
//! (`flexhil_wire::keys::DRIVER_KEYS`, which the driver checks itself), taken whole.
//!
//! Checks that relate two keys (the reference within the arm's reach, `shadow.horizon_s` at
//! least one control period, `initial.q_m` as long as `plant.modes`, the schedule's order) are
//! not ranges of one key and stay in the validation itself.

/// What a key allows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Range {
    /// Any finite number.
    Finite,
    /// A finite number > 0.
    Positive,
    /// A finite number ≥ 0.
    NonNegative,
    /// A finite number in `[lo, hi]`.
    Between(f64, f64),
    /// A run length: what `flexhil_rt::check_run_s` admits (a number of seconds > 0 and at
    /// most `flexhil_rt::MAX_RUN_S`), with its words.
    RunLength,
    /// A number strictly between 0 and 1.
    OpenFraction,
    /// A whole number in `[lo, hi]`.
    Count(u64, u64),
    /// 0 (off), or a whole number in `[lo, hi]`.
    ZeroOr(u64, u64),
}

/// One row of the table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limit {
    /// The dotted key; `*` stands for each of a set of names (`sensors.*.noise_std`).
    pub key: &'static str,
    /// What it allows.
    pub range: Range,
    /// Its unit (SI symbol, `ticks`, `samples`, `ms`, `µs`; empty: a pure number).
    pub unit: &'static str,
    /// The error's words where they say more than the range (`None`: from the range).
    pub words: Option<&'static str>,
}

impl Limit {
    const fn new(key: &'static str, range: Range, unit: &'static str) -> Limit {
        Limit {
            key,
            range,
            unit,
            words: None,
        }
    }

    /// The row of a key a driver honours: the contract's row (`flexhil_wire::keys`), so that the
    /// driver and the scenario refuse the same values with the same words.
    const fn of(k: &'static DriverKey) -> Limit {
        let range = match k.allowed {
            Allowed::Finite => Finite,
            Allowed::Positive => Positive,
            Allowed::Between(lo, hi) => Between(lo, hi),
            Allowed::Count(lo, hi) => Count(lo, hi),
            // words and flags are read by serde, not ranges: such a row is no limit
            Allowed::Words(_) | Allowed::Flag => panic!("a word or a flag is not a range"),
        };
        Limit {
            key: k.key,
            range,
            unit: k.unit,
            words: k.words,
        }
    }

    /// [`Limit::of`] under another key (`hil.*.cpu`: the driver's and the controller's).
    const fn named(self, key: &'static str) -> Limit {
        Limit { key, ..self }
    }

    const fn says(self, words: &'static str) -> Limit {
        Limit {
            words: Some(words),
            ..self
        }
    }

    /// What the error says is allowed, e.g. `allowed: a finite number > 0`.
    pub fn allowed(&self) -> String {
        if let Some(w) = self.words {
            return w.to_string();
        }
        match self.range {
            Range::Finite => "allowed: a finite number".into(),
            Range::Positive => "allowed: a finite number > 0".into(),
            Range::NonNegative => "allowed: a finite number >= 0".into(),
            Range::Between(lo, hi) => format!("allowed: {lo} to {hi}"),
            Range::RunLength => flexhil_rt::limits::run_length_allowed(),
            Range::OpenFraction => "allowed: 0 < f < 1".into(),
            Range::Count(lo, hi) => format!("allowed: {lo} to {hi}"),
            Range::ZeroOr(lo, hi) => format!("allowed: 0 (never) or {lo} to {hi}"),
        }
    }

    /// Whether the number `v` is in range.
    pub fn admits(&self, v: f64) -> bool {
        let whole = |lo: u64, hi: u64| v.fract() == 0.0 && v >= lo as f64 && v <= hi as f64;
        v.is_finite()
            && match self.range {
                Range::Finite => true,
                Range::Positive => v > 0.0,
                Range::NonNegative => v >= 0.0,
                Range::Between(lo, hi) => (lo..=hi).contains(&v),
                Range::RunLength => flexhil_rt::check_run_s(self.key, v).is_ok(),
                Range::OpenFraction => v > 0.0 && v < 1.0,
                Range::Count(lo, hi) => whole(lo, hi),
                Range::ZeroOr(lo, hi) => v == 0.0 || whole(lo, hi),
            }
    }

    /// `v` checked under this row's key.
    pub fn check(&self, v: f64) -> Result<(), Violation> {
        self.check_as(self.key, v)
    }

    /// `v` checked under `key` (a row of `*` names the key it checks).
    pub fn check_as(&self, key: &str, v: f64) -> Result<(), Violation> {
        self.check_shown(key, v, &v)
    }

    /// A whole number checked under `key`, shown as written.
    pub fn check_count<N>(&self, key: &str, n: N) -> Result<(), Violation>
    where
        N: TryInto<u64> + Copy + std::fmt::Debug,
    {
        // a negative number is never a count: NaN is refused by every row
        let v = n.try_into().map_or(f64::NAN, |n| n as f64);
        self.check_shown(key, v, &n)
    }

    /// Each of `v` checked under `key`; the error shows the whole list.
    pub fn check_each(&self, key: &str, v: &[f64]) -> Result<(), Violation> {
        match v.iter().find(|x| !self.admits(**x)) {
            Some(_) => Err(Violation::new(key, v, self.allowed())),
            None => Ok(()),
        }
    }

    fn check_shown(&self, key: &str, v: f64, shown: &dyn std::fmt::Debug) -> Result<(), Violation> {
        if self.admits(v) {
            Ok(())
        } else {
            Err(Violation::new(key, shown, self.allowed()))
        }
    }
}

use flexhil_wire::keys::{self, Allowed, DriverKey};
use Range::*;

/// A value out of range.
#[derive(Debug, Clone, PartialEq)]
pub struct Violation {
    /// Dotted key.
    pub key: String,
    /// The value as written.
    pub value: String,
    /// What is allowed.
    pub allowed: String,
}

impl Violation {
    /// `key = value` refused, with what is allowed.
    pub(crate) fn new(key: &str, value: impl std::fmt::Debug, allowed: String) -> Violation {
        Violation {
            key: key.to_string(),
            value: format!("{value:?}"),
            allowed,
        }
    }
}

impl std::fmt::Display for Violation {
    /// `key = value: allowed: …`, as a scenario's error says it (without the file's name).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} = {}: {}", self.key, self.value, self.allowed)
    }
}

impl std::error::Error for Violation {}

/// Every range-checked key of a scenario, in the order they are checked.
pub const LIMITS: &[Limit] = &[
    Limit::new("plant.modes", Count(1, 4), ""),
    Limit::of(&keys::L1_M),
    Limit::of(&keys::L2_M),
    Limit::new("plant.rho_kg_per_m", Positive, "kg/m"),
    Limit::new("plant.ei_n_m2", Positive, "N·m²"),
    Limit::new("plant.j1_kg_m2", NonNegative, "kg·m²"),
    Limit::new("plant.mh_kg", NonNegative, "kg"),
    Limit::new("plant.jh_kg_m2", NonNegative, "kg·m²"),
    Limit::new("plant.m2_kg", NonNegative, "kg"),
    Limit::new(
        "plant.joint_friction_n_m_s_per_rad",
        NonNegative,
        "N·m·s/rad",
    ),
    Limit::new("plant.modal_damping_ratio", Between(0.0, 1.0), ""),
    Limit::of(&keys::TORQUE_LIMIT_N_M),
    Limit::new("plant.max_tip_deflection_ratio", Positive, ""),
    Limit::of(&keys::CONTACT_A),
    Limit::of(&keys::CONTACT_B),
    Limit::of(&keys::CONTACT_C_M),
    Limit::new("contact.stiffness_n_per_m", Positive, "N/m"),
    Limit::new("contact.damping_n_s_per_m", NonNegative, "N·s/m"),
    Limit::new("contact.max_constraint_drift_m", Positive, "m"),
    Limit::new("contact.max_penetration_m", Positive, "m"),
    Limit::new("sensors.*.noise_std", NonNegative, "as the channel"),
    Limit::new("sensors.*.bias", Finite, "as the channel"),
    Limit::new("sensors.*.quantum", NonNegative, "as the channel"),
    Limit::new(
        "sensors.velocity_window_ticks",
        Count(1, flexhil_plant::sensors::MAX_VELOCITY_WINDOW as u64),
        "samples",
    )
    .says("allowed: 1 to 64 samples"),
    Limit::of(&keys::CONTROL_PERIOD_S),
    Limit::new("timing.max_step_s", Between(1e-7, 0.01), "s"),
    Limit::new(
        "timing.command_delay_ticks",
        Count(0, flexhil_plant::MAX_COMMAND_DELAY_TICKS as u64),
        "ticks",
    )
    .says("allowed: 0 to 16 ticks"),
    // past a year a duration is a mistake (1e20 s never ends); `--duration` is bounded alike
    Limit::new("run.duration_s", RunLength, "s"),
    Limit::new("limits.force_error_n", Positive, "N"),
    Limit::new("limits.joint_error_rad", Positive, "rad"),
    Limit::new("limits.settle_s", Between(0.0, 60.0), "s"),
    // a driver checks the keys it honours itself, with the same rows
    Limit::of(&keys::ACTIVATION_TICKS),
    Limit::of(&keys::HOLD_TICKS),
    Limit::new("hil.restart.max_restarts", Count(0, 100), ""),
    Limit::new("hil.restart.checkpoint_ms", ZeroOr(10, 3_600_000), "ms"),
    Limit::new(
        "hil.controller_wait.spin_window_us",
        Count(1, 1_000_000),
        "µs",
    ),
    Limit::new("hil.watchdog_ms", Count(1, 10_000), "ms"),
    Limit::new("hil.recorder_flush_ms", Count(10, 10_000), "ms"),
    // the driver's row, for the controller's real-time options too
    Limit::of(&keys::CPU).named("hil.*.cpu"),
    Limit::of(&keys::FIFO_PRIORITY).named("hil.*.fifo_priority"),
    Limit::new("shadow.valid.theta_rad", NonNegative, "rad"),
    Limit::new("shadow.valid.dtheta_rad_per_s", NonNegative, "rad/s"),
    Limit::new("shadow.valid.tip_deflection_m", NonNegative, "m"),
    Limit::new("shadow.valid.tip_force_n", NonNegative, "N"),
    Limit::of(&keys::THETA1_RAD),
    Limit::new("initial.dtheta1_rad_per_s", Finite, "rad/s"),
    Limit::new("initial.static_force_n", NonNegative, "N"),
    Limit::of(&keys::THETA_RAD),
    Limit::new("initial.dtheta_rad_per_s", Finite, "rad/s"),
    Limit::new("initial.q_m", Finite, "m"),
    Limit::new("initial.dq_m_per_s", Finite, "m/s"),
    Limit::new("reference.offset_rad", Finite, "rad"),
    Limit::new("reference.amplitude_rad", Finite, "rad"),
    Limit::new("reference.frequency_hz", NonNegative, "Hz"),
    Limit::new("reference.force_n", NonNegative, "N"),
    Limit::new("reference.force_ramp_s", NonNegative, "s"),
    Limit::new("reference.force_initial_n", NonNegative, "N"),
    Limit::new("controller.hybrid.kp_n_m_per_rad", NonNegative, "N·m/rad"),
    Limit::new(
        "controller.hybrid.kd_n_m_s_per_rad",
        NonNegative,
        "N·m·s/rad",
    ),
    Limit::new(
        "controller.hybrid.ki_n_m_per_rad_s",
        NonNegative,
        "N·m/(rad·s)",
    ),
    Limit::new("controller.hybrid.force_gain", Between(0.0, 0.9), ""),
    Limit::new("controller.hybrid.force_integral_per_s", NonNegative, "1/s"),
    Limit::new("controller.hybrid.force_integral_limit_n", NonNegative, "N"),
    Limit::new(
        "controller.hybrid.deflection_rate_gain_n_m_s_per_m",
        NonNegative,
        "N·m·s/m",
    ),
    Limit::new(
        "controller.hybrid.normal_damping_n_s_per_m",
        NonNegative,
        "N·s/m",
    ),
    Limit::new("controller.hybrid.derivative_filter_s", NonNegative, "s"),
    Limit::new("controller.hybrid.torque_limit_n_m", Positive, "N·m"),
    Limit::new(
        "controller.hybrid.rate_observer_bandwidth_rad_per_s",
        Between(0.0, 10_000.0),
        "rad/s",
    ),
    Limit::new(
        "controller.rnn.hidden_units",
        Count(1, flexhil_core::task::MAX_HIDDEN as u64),
        "",
    ),
    Limit::new("controller.rnn.init_scale", Between(0.0, 1e6), ""),
    Limit::new("controller.rnn.learning_rate_fraction", OpenFraction, "")
        .says("allowed: a fraction of the Theorem-1 bound, 0 < f < 1"),
    Limit::new("controller.rnn.learning_rate_cap", NonNegative, ""),
    Limit::new("controller.rnn.input_scale", Finite, ""),
    Limit::new("controller.rnn.max_gain", Positive, ""),
    Limit::new("controller.rnn.max_output_n_m", Positive, "N·m"),
    Limit::new("controller.rnn.normalising_torque_n_m", Positive, "N·m"),
    Limit::new("controller.rnn.normalising_highpass_s", Positive, "s"),
    Limit::new("controller.rnn.normalising_window_s", Positive, "s"),
    Limit::new("controller.rnn.normalising_floor", Between(0.0, 1.0), ""),
    Limit::new(
        "controller.open_loop.schedule",
        Count(0, flexhil_core::task::MAX_ENTRIES as u64),
        "entries",
    )
    .says("allowed: at most 64 entries"),
    Limit::new("controller.open_loop.schedule[*].t_s", Finite, "s"),
    Limit::new("controller.open_loop.schedule[*].tau_n_m", Finite, "N·m"),
    Limit::new("controller.pd_hold.theta_rad", Finite, "rad"),
    Limit::new("controller.pd_hold.kp_n_m_per_rad", NonNegative, "N·m/rad"),
    Limit::new(
        "controller.pd_hold.kd_n_m_s_per_rad",
        NonNegative,
        "N·m·s/rad",
    ),
];

/// The longest shadow horizon, s (an hour): `shadow.horizon_s` and `flexhil identify
/// --horizon`.
pub const MAX_HORIZON_S: f64 = 3600.0;

/// Whether `horizon_s` is a shadow horizon at the control period `period_s`: one period to
/// [`MAX_HORIZON_S`] (a check of two keys, so not a row of [`LIMITS`]).
pub fn admits_horizon(horizon_s: f64, period_s: f64) -> bool {
    horizon_s.is_finite() && horizon_s >= period_s && horizon_s <= MAX_HORIZON_S
}

/// The row of `key` (as written in [`LIMITS`], `*` included).
///
/// # Panics
/// If the table has no such row: a key the validation names must be in the table (a test
/// checks every row the validation uses).
pub fn limit(key: &str) -> &'static Limit {
    LIMITS
        .iter()
        .find(|l| l.key == key)
        .unwrap_or_else(|| panic!("no row {key:?} in the table of limits"))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The row of a driver's key in [`LIMITS`]: its own, or the `hil.*` row it shares with the
    /// controller's real-time options.
    fn row_of(key: &str) -> Option<&'static Limit> {
        let shared = key.replace("hil.plant_rt.", "hil.*.");
        LIMITS.iter().find(|l| l.key == key || l.key == shared)
    }

    #[test]
    fn every_number_a_driver_honours_is_checked_here_by_the_contracts_row() {
        for k in keys::DRIVER_KEYS {
            if matches!(k.allowed, Allowed::Words(_) | Allowed::Flag) {
                continue;
            }
            let row = row_of(k.key).unwrap_or_else(|| panic!("{} has no row here", k.key));
            assert_eq!(row.unit, k.unit, "{}", k.key);
            assert_eq!(row.allowed(), k.allowed(), "{}", k.key);
            for v in [
                -1.0,
                0.0,
                0.5,
                1.0,
                3.0,
                99.0,
                100.0,
                1e5,
                1e6,
                1e-5,
                0.1,
                f64::NAN,
            ] {
                assert_eq!(row.admits(v), k.admits(v), "{} = {v}", k.key);
            }
        }
    }

    /// The value of a dotted key in a TOML table, `None` when absent.
    fn value_at(t: &toml::Table, key: &str) -> Option<toml::Value> {
        let (head, last) = key.rsplit_once('.')?;
        let mut t = t;
        for p in head.split('.') {
            t = t.get(p)?.as_table()?;
        }
        t.get(last).cloned()
    }

    /// The scenario's defaults for the keys a driver honours, both the schema's (a file that
    /// omits them) and `config/default.toml`'s, are the contract's rows'.
    #[test]
    fn the_scenarios_defaults_of_the_driver_keys_are_the_contracts() {
        let schema = crate::config::Scenario::from_toml_str("", "an empty file").unwrap();
        let file =
            crate::config::Scenario::from_toml_str(crate::config::DEFAULT_TOML, "d").unwrap();
        for (what, s) in [("the schema", schema), ("config/default.toml", file)] {
            let t: toml::Table = toml::from_str(&s.to_toml()).unwrap();
            for k in keys::DRIVER_KEYS {
                let want = match k.default {
                    "" => None,
                    d => Some(
                        toml::from_str::<toml::Table>(&format!("v = {d}")).unwrap()["v"].clone(),
                    ),
                };
                assert_eq!(value_at(&t, k.key), want, "{what}: {}", k.key);
            }
        }
    }
}
