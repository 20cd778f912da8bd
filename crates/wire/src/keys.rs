//! The scenario keys a driver honours, one row each: name, unit, what is allowed, default and
//! what the driver does with it. The driver's range checks (`flexhil_driver::cli`) and the
//! scenario's table of limits (`flexhil_scenario::config::limits`) are built from these rows;
//! the contract's key table (`docs/driver-contract.md`) and the key block of
//! `include/flexhil_wire.h` are [`doc_table`] and [`header_block`] (`tests/contract_doc.rs`
//! and `tests/c_header.rs` fail when they differ). Needs no iceoryx2.
//!
//! Every other key of a scenario belongs to the other processes and a driver ignores it
//! (`hil.controller_rt` is the checker's: `flexhil check-driver --probe` plays the controller
//! at it).

/// What a key allows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Allowed {
    /// Any finite number (each of a list).
    Finite,
    /// A finite number > 0 (each of a list).
    Positive,
    /// A finite number in `[lo, hi]`.
    Between(f64, f64),
    /// A whole number in `[lo, hi]`.
    Count(u64, u64),
    /// One of these words.
    Words(&'static [&'static str]),
    /// `true` or `false`.
    Flag,
}

/// One key a driver honours.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriverKey {
    /// The dotted key, e.g. `hil.activation_ticks`.
    pub key: &'static str,
    /// Its unit (SI symbol, `ticks`; empty: a pure number, a word or a flag).
    pub unit: &'static str,
    /// What it allows.
    pub allowed: Allowed,
    /// The error's words where they say more than the range (`None`: from the range).
    pub words: Option<&'static str>,
    /// Its default as TOML writes it (`config/default.toml`'s value; empty: absent, off).
    pub default: &'static str,
    /// What the driver does with it.
    pub what: &'static str,
}

impl DriverKey {
    /// What the error says is allowed, e.g. `allowed: 1 to 100000`.
    pub fn allowed(&self) -> String {
        if let Some(w) = self.words {
            return w.to_string();
        }
        match self.allowed {
            Allowed::Finite => "allowed: a finite number".into(),
            Allowed::Positive => "allowed: a finite number > 0".into(),
            Allowed::Between(lo, hi) => format!("allowed: {lo} to {hi}"),
            Allowed::Count(lo, hi) => format!("allowed: {lo} to {hi}"),
            Allowed::Words(w) => format!("allowed: {}", quoted(w).join(", ")),
            Allowed::Flag => "allowed: true, false".into(),
        }
    }

    /// Whether the number `v` is allowed (a word or a flag: never, serde reads those).
    pub fn admits(&self, v: f64) -> bool {
        v.is_finite()
            && match self.allowed {
                Allowed::Finite => true,
                Allowed::Positive => v > 0.0,
                Allowed::Between(lo, hi) => (lo..=hi).contains(&v),
                Allowed::Count(lo, hi) => v.fract() == 0.0 && v >= lo as f64 && v <= hi as f64,
                Allowed::Words(_) | Allowed::Flag => false,
            }
    }

    /// `v` if allowed, else the refusal naming the key, the value and what is allowed.
    pub fn check(&'static self, v: f64) -> Result<f64, KeyRefused> {
        match self.admits(v) {
            true => Ok(v),
            false => Err(KeyRefused {
                key: self.key,
                value: v.to_string(),
                allowed: self.allowed(),
            }),
        }
    }

    /// The allowed values as the contract's table writes them.
    fn allowed_cell(&self) -> String {
        let a = self.allowed();
        let a = a.strip_prefix("allowed: ").unwrap_or(&a);
        match self.allowed {
            Allowed::Words(w) => quoted(w).join(", "),
            _ => a.to_string(),
        }
    }
}

fn quoted(words: &[&str]) -> Vec<String> {
    words.iter().map(|w| format!("`{w}`")).collect()
}

/// A value of a driver key out of range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{key} = {value}: {allowed}")]
pub struct KeyRefused {
    /// The key.
    pub key: &'static str,
    /// The value given.
    pub value: String,
    /// What is allowed.
    pub allowed: String,
}

const fn key(
    key: &'static str,
    unit: &'static str,
    allowed: Allowed,
    default: &'static str,
    what: &'static str,
) -> DriverKey {
    DriverKey {
        key,
        unit,
        allowed,
        words: None,
        default,
        what,
    }
}

/// `timing.control_period_s`.
pub const CONTROL_PERIOD_S: DriverKey = key(
    "timing.control_period_s",
    "s",
    Allowed::Between(
        *flexhil_rt::limits::CONTROL_PERIOD_S.start(),
        *flexhil_rt::limits::CONTROL_PERIOD_S.end(),
    ),
    "0.001",
    "the cycle period `T`",
);
/// `hil.activation_ticks`.
pub const ACTIVATION_TICKS: DriverKey = key(
    "hil.activation_ticks",
    "ticks",
    Allowed::Count(
        *flexhil_rt::limits::ACTIVATION_TICKS.start() as u64,
        *flexhil_rt::limits::ACTIVATION_TICKS.end() as u64,
    ),
    "20",
    "on-time commands in a row before it activates",
);
/// `hil.deadline.hold_ticks`.
pub const HOLD_TICKS: DriverKey = key(
    "hil.deadline.hold_ticks",
    "ticks",
    Allowed::Count(
        *flexhil_rt::limits::HOLD_TICKS.start() as u64,
        *flexhil_rt::limits::HOLD_TICKS.end() as u64,
    ),
    "3",
    "late commands it holds the last one through before the safe action",
);
/// `hil.deadline.safe_action`.
pub const SAFE_ACTION: DriverKey = key(
    "hil.deadline.safe_action",
    "",
    Allowed::Words(&["zero-torque", "hold-last"]),
    "\"zero-torque\"",
    "the safe action after the hold: torque off, or the last good command kept",
);
/// `hil.plant_rt.fifo_priority`.
pub const FIFO_PRIORITY: DriverKey = key(
    "hil.plant_rt.fifo_priority",
    "",
    Allowed::Count(1, 99),
    "80",
    "its SCHED_FIFO priority (a `[hil.plant_rt]` table without it: the default scheduler)",
);
/// `hil.plant_rt.mlockall`.
pub const MLOCKALL: DriverKey = key(
    "hil.plant_rt.mlockall",
    "",
    Allowed::Flag,
    "true",
    "lock its memory (`mlockall`)",
);
/// `hil.plant_rt.cpu`.
pub const CPU: DriverKey = DriverKey {
    words: Some("allowed: 0 to 1023 (a CPU number of this machine)"),
    ..key(
        "hil.plant_rt.cpu",
        "CPU number",
        Allowed::Count(0, flexhil_rt::MAX_CPUS as u64 - 1),
        "",
        "pin it to this CPU (absent: not pinned)",
    )
};
/// `hil.plant_rt.dma_latency_zero`.
pub const DMA_LATENCY_ZERO: DriverKey = key(
    "hil.plant_rt.dma_latency_zero",
    "",
    Allowed::Flag,
    "true",
    "hold `/dev/cpu_dma_latency` at 0 µs for its life",
);
/// `hil.plant_rt.strict`.
pub const STRICT: DriverKey = key(
    "hil.plant_rt.strict",
    "",
    Allowed::Flag,
    "false",
    "exit 1 instead of warning when a real-time setting is refused",
);
/// `plant.torque_limit_n_m`.
pub const TORQUE_LIMIT_N_M: DriverKey = key(
    "plant.torque_limit_n_m",
    "N·m",
    Allowed::Positive,
    "[20.0, 20.0]",
    "saturate each joint there (or at the drive's own lower limit) and flag `TORQUE_SATURATED`",
);
/// `plant.l1_m`.
pub const L1_M: DriverKey = key(
    "plant.l1_m",
    "m",
    Allowed::Positive,
    "0.45",
    "link 1's length (joint 1 to joint 2) the controller assumes: an emulating driver's; a real arm must have it",
);
/// `plant.l2_m`.
pub const L2_M: DriverKey = key(
    "plant.l2_m",
    "m",
    Allowed::Positive,
    "0.38",
    "link 2's length (joint 2 to the tip) the controller assumes: an emulating driver's; a real arm must have it",
);
/// `initial.kind`.
pub const INITIAL_KIND: DriverKey = key(
    "initial.kind",
    "",
    Allowed::Words(&["on_surface", "free"]),
    "\"on_surface\"",
    "the pose the controller expects at the start: `on_surface` is `[θ1, Ψ(θ1)]`, the undeformed tip on the surface with the elbow away from it; `free` is `initial.theta_rad`. An emulating driver starts its arm there; a real drive reports where the arm is (the library computes the pose: `initial_theta_rad`)",
);
/// `initial.theta1_rad`.
pub const THETA1_RAD: DriverKey = key(
    "initial.theta1_rad",
    "rad",
    Allowed::Finite,
    "0.4",
    "`on_surface`: joint 1's angle at the start (the surface must be in the arm's reach there)",
);
/// `initial.theta_rad`.
pub const THETA_RAD: DriverKey = key(
    "initial.theta_rad",
    "rad",
    Allowed::Finite,
    "[0.4, 1.0]",
    "`free`: both joints' angles at the start",
);
/// `contact.a`.
pub const CONTACT_A: DriverKey = key(
    "contact.a",
    "",
    Allowed::Finite,
    "1.0",
    "`a` of the surface `a·X + b·Y = c`, used normalised (`a² + b² = 1`, `c` divided by the same norm; the library's `surface`); the solid is the side `a·X + b·Y > c`",
);
/// `contact.b`.
pub const CONTACT_B: DriverKey = key(
    "contact.b",
    "",
    Allowed::Finite,
    "1.0",
    "`b` of the surface (with `contact.a` not both 0)",
);
/// `contact.c_m`.
pub const CONTACT_C_M: DriverKey = key(
    "contact.c_m",
    "m",
    Allowed::Finite,
    "1.0",
    "`c` of the surface. On a real rig the surface must be where the scenario says (the controller's geometry assumes it)",
);

/// Every key a driver honours, in the contract's order.
pub const DRIVER_KEYS: [&DriverKey; 18] = [
    &CONTROL_PERIOD_S,
    &ACTIVATION_TICKS,
    &HOLD_TICKS,
    &SAFE_ACTION,
    &FIFO_PRIORITY,
    &MLOCKALL,
    &CPU,
    &DMA_LATENCY_ZERO,
    &STRICT,
    &TORQUE_LIMIT_N_M,
    &L1_M,
    &L2_M,
    &INITIAL_KIND,
    &THETA1_RAD,
    &THETA_RAD,
    &CONTACT_A,
    &CONTACT_B,
    &CONTACT_C_M,
];

/// The row of `key`, `None` for a key no driver honours.
pub fn driver_key(key: &str) -> Option<&'static DriverKey> {
    DRIVER_KEYS.iter().copied().find(|k| k.key == key)
}

/// The contract's key table (`docs/driver-contract.md`, "Scenario keys a driver honours"),
/// its header line included.
pub fn doc_table() -> String {
    let mut t = String::from(
        "| key | unit | allowed | default | what the driver does with it |\n|---|---|---|---|---|\n",
    );
    for k in DRIVER_KEYS {
        let default = match k.default {
            "" => "absent".to_string(),
            d => format!("`{}`", d.trim_matches('"')),
        };
        t.push_str(&format!(
            "| `{}` | {} | {} | {} | {} |\n",
            k.key,
            k.unit,
            k.allowed_cell(),
            default,
            k.what
        ));
    }
    t
}

/// The key block of `include/flexhil_wire.h`: one comment line per key, `key  unit  allowed
/// (default)`.
pub fn header_block() -> Vec<String> {
    DRIVER_KEYS
        .iter()
        .map(|k| {
            let default = match k.default {
                "" => "absent".to_string(),
                d => d.trim_matches('"').to_string(),
            };
            let unit = if k.unit.is_empty() { "-" } else { k.unit };
            format!(
                " *   {:<30} {:<10} {} (default {default})",
                k.key,
                unit,
                k.allowed_cell().replace('`', "")
            )
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_row_refuses_what_it_does_not_allow_with_its_words() {
        assert!(ACTIVATION_TICKS.check(20.0).is_ok());
        let e = ACTIVATION_TICKS.check(0.0).unwrap_err().to_string();
        assert_eq!(e, "hil.activation_ticks = 0: allowed: 1 to 100000");
        assert!(ACTIVATION_TICKS.check(2.5).is_err());
        assert!(L1_M.check(0.0).is_err() && L1_M.check(f64::NAN).is_err());
        assert!(THETA1_RAD.check(-7.0).is_ok() && THETA1_RAD.check(f64::INFINITY).is_err());
        assert!(CONTROL_PERIOD_S.check(1e-3).is_ok() && CONTROL_PERIOD_S.check(1.0).is_err());
        assert_eq!(
            CPU.check(1024.0).unwrap_err().allowed,
            "allowed: 0 to 1023 (a CPU number of this machine)"
        );
        assert_eq!(SAFE_ACTION.allowed(), "allowed: `zero-torque`, `hold-last`");
    }

    #[test]
    fn one_row_per_key_and_every_default_is_allowed() {
        for (i, k) in DRIVER_KEYS.iter().enumerate() {
            assert!(
                DRIVER_KEYS[i + 1..].iter().all(|o| o.key != k.key),
                "{}",
                k.key
            );
            assert_eq!(driver_key(k.key), Some(*k));
            let v: toml::Value = match k.default {
                "" => continue,
                d => toml::from_str::<toml::Table>(&format!("v = {d}")).unwrap()["v"].clone(),
            };
            let each: Vec<toml::Value> = match v {
                toml::Value::Array(a) => a,
                v => vec![v],
            };
            for v in each {
                let ok = match (k.allowed, &v) {
                    (Allowed::Words(w), toml::Value::String(s)) => w.contains(&s.as_str()),
                    (Allowed::Flag, toml::Value::Boolean(_)) => true,
                    (_, toml::Value::Integer(n)) => k.admits(*n as f64),
                    (_, toml::Value::Float(x)) => k.admits(*x),
                    _ => false,
                };
                assert!(ok, "{} = {}: {}", k.key, k.default, k.allowed());
            }
        }
    }
}
