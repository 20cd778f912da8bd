//! The plant parameters that can be identified: their scenario keys, short names, units,
//! sizes and lower bounds.

use flexhil_scenario::config::Scenario;

/// One identifiable parameter.
pub struct Param {
    /// The scenario key (`plant.m2_kg`).
    pub key: &'static str,
    /// Other names accepted by `--param`.
    pub short: &'static [&'static str],
    /// Its unit.
    pub unit: &'static str,
    /// A typical size: the solver works on the parameter divided by it.
    pub typical: f64,
    /// The smallest value the model takes (`-∞` for a dissipation: the solver may cross 0,
    /// so that an estimate of a friction that is not there reads 0 ± its error).
    pub min: f64,
    /// The smallest physical value, for the scenario written.
    pub floor: f64,
    /// Read it from a scenario.
    pub get: fn(&Scenario) -> f64,
    /// Write it into a scenario.
    pub set: fn(&mut Scenario, f64),
}

/// Every identifiable parameter.
pub static PARAMS: [Param; 11] = [
    Param {
        key: "plant.m2_kg",
        short: &["m2_kg", "m2", "tip_mass"],
        unit: "kg",
        typical: 0.1,
        min: 1e-6,
        floor: 1e-6,
        get: |s| s.plant.m2_kg,
        set: |s, v| s.plant.m2_kg = v,
    },
    Param {
        key: "plant.j1_kg_m2",
        short: &["j1_kg_m2", "j1"],
        unit: "kg·m²",
        typical: 0.1,
        min: 1e-6,
        floor: 1e-6,
        get: |s| s.plant.j1_kg_m2,
        set: |s, v| s.plant.j1_kg_m2 = v,
    },
    Param {
        key: "plant.mh_kg",
        short: &["mh_kg", "mh"],
        unit: "kg",
        typical: 0.1,
        min: 0.0,
        floor: 0.0,
        get: |s| s.plant.mh_kg,
        set: |s, v| s.plant.mh_kg = v,
    },
    Param {
        key: "plant.jh_kg_m2",
        short: &["jh_kg_m2", "jh"],
        unit: "kg·m²",
        typical: 0.01,
        min: 0.0,
        floor: 0.0,
        get: |s| s.plant.jh_kg_m2,
        set: |s, v| s.plant.jh_kg_m2 = v,
    },
    Param {
        key: "plant.rho_kg_per_m",
        short: &["rho_kg_per_m", "rho"],
        unit: "kg/m",
        typical: 0.1,
        min: 1e-6,
        floor: 1e-6,
        get: |s| s.plant.rho_kg_per_m,
        set: |s, v| s.plant.rho_kg_per_m = v,
    },
    Param {
        key: "plant.ei_n_m2",
        short: &["ei_n_m2", "ei"],
        unit: "N·m²",
        typical: 1.0,
        min: 1e-6,
        floor: 1e-6,
        get: |s| s.plant.ei_n_m2,
        set: |s, v| s.plant.ei_n_m2 = v,
    },
    Param {
        key: "plant.joint_friction_n_m_s_per_rad[0]",
        short: &["joint_friction_1", "b1"],
        unit: "N·m·s/rad",
        typical: 0.1,
        min: f64::NEG_INFINITY,
        floor: 0.0,
        get: |s| s.plant.joint_friction_n_m_s_per_rad[0],
        set: |s, v| s.plant.joint_friction_n_m_s_per_rad[0] = v,
    },
    Param {
        key: "plant.joint_friction_n_m_s_per_rad[1]",
        short: &["joint_friction_2", "b2"],
        unit: "N·m·s/rad",
        typical: 0.1,
        min: f64::NEG_INFINITY,
        floor: 0.0,
        get: |s| s.plant.joint_friction_n_m_s_per_rad[1],
        set: |s, v| s.plant.joint_friction_n_m_s_per_rad[1] = v,
    },
    Param {
        key: "plant.modal_damping_ratio",
        short: &["modal_damping_ratio", "zeta"],
        unit: "1",
        typical: 0.01,
        min: f64::NEG_INFINITY,
        floor: 0.0,
        get: |s| s.plant.modal_damping_ratio,
        set: |s, v| s.plant.modal_damping_ratio = v,
    },
    Param {
        key: "contact.stiffness_n_per_m",
        short: &["stiffness_n_per_m", "wall_stiffness"],
        unit: "N/m",
        typical: 1e4,
        min: 1.0,
        floor: 1.0,
        get: |s| s.contact.stiffness_n_per_m,
        set: |s, v| s.contact.stiffness_n_per_m = v,
    },
    Param {
        key: "contact.damping_n_s_per_m",
        short: &["damping_n_s_per_m", "wall_damping"],
        unit: "N·s/m",
        typical: 10.0,
        min: f64::NEG_INFINITY,
        floor: 0.0,
        get: |s| s.contact.damping_n_s_per_m,
        set: |s, v| s.contact.damping_n_s_per_m = v,
    },
];

/// The parameters a `--param` name stands for: one, or both joints' frictions for
/// `joint_friction` (`plant.joint_friction_n_m_s_per_rad`).
pub fn resolve(name: &str) -> Option<Vec<&'static Param>> {
    let name = name.trim();
    let name = name.strip_prefix("plant.").unwrap_or(name);
    if matches!(name, "joint_friction" | "joint_friction_n_m_s_per_rad") {
        return Some(
            PARAMS
                .iter()
                .filter(|p| p.key.contains("friction"))
                .collect(),
        );
    }
    PARAMS
        .iter()
        .find(|p| {
            p.key == name
                || p.key.strip_prefix("plant.") == Some(name)
                || p.key.strip_prefix("contact.") == Some(name)
                || p.short.contains(&name)
        })
        .map(|p| vec![p])
}

/// The names `--param` takes, for messages.
pub fn allowed() -> String {
    let mut v: Vec<&str> = PARAMS.iter().map(|p| p.short[0]).collect();
    v.insert(6, "joint_friction (both joints)");
    v.join(", ")
}
