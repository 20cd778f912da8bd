//! The command line `flexhil run` gives a driver process, and its start-up (settings, Ctrl-C,
//! real-time options).
//!
//! `--domain D --config F --out DIR --duration S [--no-rt]` (`docs/driver-contract.md`). The
//! driver reads only the keys of the contract's table, `flexhil_wire::keys::DRIVER_KEYS`
//! (the cycle's period, the activation, the deadline policy, its real-time options, the arm
//! the controller assumes, where it starts, the surface), and checks each against its row;
//! `hil.controller_rt` is read for `flexhil check-driver`. The other keys belong to the other
//! processes and are ignored here (the launcher has validated the whole file).

use crate::host::DriverOptions;
use flexhil_core::deadline::DeadlinePolicy;
use flexhil_core::kinematics::{Surface, TaskGeometry};
use flexhil_rt::RtOptions;
use flexhil_wire::keys::DRIVER_KEYS;
pub use flexhil_wire::process_cli::{ProcessCli, StartError, Started};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The arguments of a driver process: the flags of every process and the driver's own.
#[derive(Debug, Clone, clap::Args)]
pub struct DriverCli {
    /// The flags every process takes.
    #[command(flatten)]
    pub process: ProcessCli,
    /// A test bench: honour `InjectFault` requests (`flexhil fault inject`, the fault probes
    /// of `flexhil check-driver`) by faulting the drive as its hardware would.
    #[arg(long)]
    pub test_faults: bool,
}

#[derive(clap::Parser)]
#[command(about = "A flexhil motor driver (docs/driver-contract.md)")]
struct ParseDriverCli {
    #[command(flatten)]
    driver: DriverCli,
}

impl DriverCli {
    /// The driver's arguments from the process's command line (exits with usage on error).
    pub fn from_args() -> Self {
        <ParseDriverCli as clap::Parser>::parse().driver
    }
}

/// What a driver takes from the scenario file; the keys of the other processes are ignored.
///
/// ```
/// use flexhil_driver::cli::{DriverSettings, InitialKind};
///
/// let s: DriverSettings = toml::from_str(
///     r#"
///     [plant]
///     l1_m = 0.5
///     l2_m = 0.4
///     [contact]       # the wall X = 0.6 m
///     a = 2.0
///     b = 0.0
///     c_m = 1.2
///     [initial]
///     theta1_rad = 0.3
///     [controller]    # the controller's, not the driver's
///     kind = "rnn"
///     "#,
/// )
/// .unwrap();
/// assert_eq!(s.initial.kind, InitialKind::OnSurface);
/// assert_eq!(s.hil.activation_ticks, 20, "the defaults fill what the file leaves out");
/// // the arm starts with its undeformed tip on the wall
/// let [th1, th2] = s.initial_pose_rad().expect("the wall is in reach");
/// let x_m = 0.5 * th1.cos() + 0.4 * (th1 + th2).cos();
/// assert_eq!(th1, 0.3);
/// assert!((x_m - 0.6).abs() < 1e-12, "tip at X = {x_m} m");
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default)]
pub struct DriverSettings {
    /// `[timing]`.
    pub timing: TimingView,
    /// `[hil]`.
    pub hil: HilView,
    /// `[plant]`: the drive's torque limit.
    pub plant: PlantView,
    /// `[initial]`: where an emulating drive starts.
    pub initial: InitialView,
    /// `[contact]`: the surface an emulating drive presses on.
    pub contact: ContactView,
}

/// `[plant]` as a driver sees it: the torque limit and the arm's geometry the controller
/// assumes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PlantView {
    /// Saturate each joint's torque at this, N·m (a real drive: at this or its own lower
    /// limit), and flag `TORQUE_SATURATED`.
    pub torque_limit_n_m: [f64; 2],
    /// Link 1's length `L1`, m (joint 1 to joint 2).
    pub l1_m: f64,
    /// Link 2's length `L2`, m (joint 2 to the tip).
    pub l2_m: f64,
}

impl Default for PlantView {
    fn default() -> Self {
        PlantView {
            torque_limit_n_m: [20.0, 20.0],
            l1_m: 0.45,
            l2_m: 0.38,
        }
    }
}

/// How the arm starts (`initial.kind`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum InitialKind {
    /// The undeformed tip on the surface: `θ2 = Ψ(θ1)` (`docs/plant-model.md`).
    #[default]
    OnSurface,
    /// The pose `initial.theta_rad`.
    Free,
}

/// `[initial]` as a driver sees it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct InitialView {
    /// `on_surface` (default) or `free`.
    pub kind: InitialKind,
    /// Joint 1's initial angle, rad (`on_surface`: the arm starts on the surface there).
    pub theta1_rad: f64,
    /// `free`: the initial joint angles, rad.
    pub theta_rad: [f64; 2],
}

impl Default for InitialView {
    fn default() -> Self {
        InitialView {
            kind: InitialKind::OnSurface,
            theta1_rad: 0.4,
            theta_rad: [0.4, 1.0],
        }
    }
}

/// The gravity the controller's model has in the arm's plane, m/s²: none, the arm moves in a
/// horizontal plane (`docs/plant-model.md`). A rig whose arm moves in a vertical plane must
/// compensate gravity in its drive.
pub const GRAVITY_M_PER_S2: f64 = 0.0;

/// `[contact]` as a driver sees it: the surface `a·X + b·Y = c`. The solid is the side
/// `a·X + b·Y > c` (a tip there penetrates by `a·X + b·Y − c` and the surface pushes it back
/// with `F = −f_n·(a, b)`, `f_n > 0`); the arm's base is on the other side.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ContactView {
    /// `a`.
    pub a: f64,
    /// `b`.
    pub b: f64,
    /// `c`, m.
    pub c_m: f64,
}

impl Default for ContactView {
    fn default() -> Self {
        ContactView {
            a: 1.0,
            b: 1.0,
            c_m: 1.0,
        }
    }
}

impl ContactView {
    /// `(a, b, c)` scaled so that `a² + b² = 1` (`c` then the distance from the origin, m).
    ///
    /// ```
    /// use flexhil_driver::cli::ContactView;
    ///
    /// let wall = ContactView { a: 3.0, b: 4.0, c_m: 10.0 };
    /// assert_eq!(wall.normalised(), [0.6, 0.8, 2.0]);
    /// let degenerate = ContactView { a: 0.0, b: 0.0, c_m: 1.0 };
    /// assert_eq!(degenerate.normalised(), [1.0, 0.0, 1.0], "no normal: the wall X = c");
    /// ```
    pub fn normalised(&self) -> [f64; 3] {
        let n = self.a.hypot(self.b);
        if n > 0.0 && n.is_finite() {
            [self.a / n, self.b / n, self.c_m / n]
        } else {
            [1.0, 0.0, self.c_m]
        }
    }
}

/// `[timing]` as a driver sees it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct TimingView {
    /// The cycle period, s.
    pub control_period_s: f64,
}

impl Default for TimingView {
    fn default() -> Self {
        TimingView {
            control_period_s: 1e-3,
        }
    }
}

/// `[hil]` as a driver sees it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct HilView {
    /// Consecutive on-time commands before the drive activates.
    pub activation_ticks: u32,
    /// The deadline policy.
    pub deadline: DeadlinePolicy,
    /// The driver's real-time options.
    pub plant_rt: RtOptions,
    /// The controller's (`flexhil check-driver` plays the controller at its priority).
    pub controller_rt: RtOptions,
}

impl Default for HilView {
    fn default() -> Self {
        HilView {
            activation_ticks: DEFAULT_ACTIVATION_TICKS,
            deadline: DeadlinePolicy::default(),
            // the scenario's defaults (a test holds them to config/default.toml): the driver
            // SCHED_FIFO 80, mlockall, DMA latency 0; the controller SCHED_FIFO 70, mlockall
            plant_rt: RtOptions {
                fifo_priority: Some(80),
                mlockall: true,
                dma_latency_zero: true,
                ..RtOptions::default()
            },
            controller_rt: RtOptions {
                fifo_priority: Some(70),
                mlockall: true,
                ..RtOptions::default()
            },
        }
    }
}

/// Consecutive on-time commands before a drive activates, by default (20 ms at 1 kHz).
pub const DEFAULT_ACTIVATION_TICKS: u32 = 20;

impl DriverSettings {
    /// The settings of a scenario file (`None`: `config/default.toml` if present, else the
    /// defaults), range-checked.
    pub fn load(path: Option<&Path>) -> Result<Self, StartError> {
        let path = match path {
            Some(p) => Some(p.to_path_buf()),
            None => flexhil_rt::scenario_file::default_file().map(Path::to_path_buf),
        };
        let s: DriverSettings = match &path {
            None => DriverSettings::default(),
            Some(p) => {
                let text = std::fs::read_to_string(p).map_err(|source| StartError::Read {
                    path: p.clone(),
                    source,
                })?;
                toml::from_str(&text).map_err(|e| StartError::Parse {
                    path: p.clone(),
                    message: e.to_string(),
                })?
            }
        };
        s.checked()
    }

    /// These settings if every key a driver reads is in its range: the contract's rows
    /// (`flexhil_wire::keys::DRIVER_KEYS`), which the scenario's table of limits takes whole.
    fn checked(self) -> Result<Self, StartError> {
        for k in DRIVER_KEYS {
            for v in self.numbers(k.key) {
                k.check(v)?;
            }
        }
        if self
            .initial_pose_rad()
            .is_none_or(|p| !p.iter().all(|x| x.is_finite()))
        {
            return Err(StartError::Range {
                key: "initial.theta1_rad",
                value: self.initial.theta1_rad.to_string(),
                allowed: "a joint-1 angle where the arm reaches the surface (plant.l1_m, plant.l2_m, [contact])".into(),
            });
        }
        Ok(self)
    }

    /// The numbers of a key of the contract's table, as read (none: a word, a flag, an absent
    /// option, or a key no driver reads; a test holds every numeric row to a field here).
    fn numbers(&self, key: &str) -> Vec<f64> {
        let (h, rt) = (&self.hil, &self.hil.plant_rt);
        match key {
            "timing.control_period_s" => vec![self.timing.control_period_s],
            "hil.activation_ticks" => vec![h.activation_ticks.into()],
            "hil.deadline.hold_ticks" => vec![h.deadline.hold_ticks.into()],
            "hil.plant_rt.fifo_priority" => rt.fifo_priority.map(f64::from).into_iter().collect(),
            "hil.plant_rt.cpu" => rt.cpu.map(|c| c as f64).into_iter().collect(),
            "plant.torque_limit_n_m" => self.plant.torque_limit_n_m.to_vec(),
            "plant.l1_m" => vec![self.plant.l1_m],
            "plant.l2_m" => vec![self.plant.l2_m],
            // each kind of start reads its own key, as the scenario checks them
            "initial.theta1_rad" if self.initial.kind == InitialKind::OnSurface => {
                vec![self.initial.theta1_rad]
            }
            "initial.theta_rad" if self.initial.kind == InitialKind::Free => {
                self.initial.theta_rad.to_vec()
            }
            "contact.a" => vec![self.contact.a],
            "contact.b" => vec![self.contact.b],
            "contact.c_m" => vec![self.contact.c_m],
            _ => Vec::new(),
        }
    }
}

impl DriverSettings {
    /// The task geometry the controller assumes: link lengths and the surface, normalised.
    pub fn task(&self) -> TaskGeometry {
        let [a, b, c_m] = self.contact.normalised();
        TaskGeometry {
            l1_m: self.plant.l1_m,
            l2_m: self.plant.l2_m,
            surface: Surface { a, b, c_m },
        }
    }

    /// The pose the controller expects the arm in when the run starts, rad: `[θ1, Ψ(θ1)]`
    /// (the undeformed tip on the surface, elbow away from it: the branch of
    /// `docs/plant-model.md`) for `initial.kind = "on_surface"`, else `initial.theta_rad`.
    /// `None` where the surface is out of the arm's reach at `θ1` (refused by [`Self::load`]).
    pub fn initial_pose_rad(&self) -> Option<[f64; 2]> {
        match self.initial.kind {
            InitialKind::Free => Some(self.initial.theta_rad),
            InitialKind::OnSurface => {
                let th1 = self.initial.theta1_rad;
                self.task().psi(th1, 0.0).map(|th2| [th1, th2])
            }
        }
    }
}

/// Which scenario a process without `--config` uses, said in a line for its stderr:
/// `config/default.toml` of the working directory if there is one, else the built-in
/// defaults. `None` when a file was given.
pub fn config_note(path: Option<&Path>) -> Option<String> {
    if path.is_some() {
        return None;
    }
    use flexhil_rt::scenario_file::DEFAULT_PATH as DEFAULT_CONFIG;
    let cwd = std::env::current_dir()
        .map(|d| d.display().to_string())
        .unwrap_or_else(|_| "the working directory".into());
    Some(if flexhil_rt::scenario_file::default_file().is_some() {
        format!("note: no --config given: the scenario is {cwd}/{DEFAULT_CONFIG}")
    } else {
        format!(
            "warning: no --config given and no {DEFAULT_CONFIG} in {cwd}: the built-in \
             defaults (the values of the repository's {DEFAULT_CONFIG}); pass --config FILE \
             to use another scenario"
        )
    })
}

/// Read the settings, install the Ctrl-C/SIGTERM handler, apply the real-time options. Keep
/// the returned guard alive for the process's life.
pub fn prepare(cli: &DriverCli) -> Result<(DriverOptions, flexhil_rt::RtGuard), StartError> {
    let p = &cli.process;
    let hearing = p.check()?;
    let s = DriverSettings::load(p.config.as_deref())?;
    if let Some(note) = config_note(p.config.as_deref()) {
        flexhil_rt::errln!("{note}");
    }
    let started = p.start(hearing, &s.hil.plant_rt)?;
    Ok((
        DriverOptions {
            domain: p.domain.clone(),
            period_ns: flexhil_rt::period_ns(s.timing.control_period_s),
            policy: s.hil.deadline,
            activation_ticks: s.hil.activation_ticks,
            duration_s: p.duration,
            out: p.out.clone(),
            stop: started.stop,
            test_faults: cli.test_faults,
            hearing: started.hearing,
            rt_refused_errno: started.guard.refused_errno(),
            rt_granted: Some(started.guard.granted()),
        },
        started.guard,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use flexhil_rt::scenario_file::DEFAULT_TOML;
    use flexhil_wire::keys::{Allowed, DriverKey};

    #[test]
    fn the_built_in_defaults_are_the_values_of_config_default_toml() {
        let file: DriverSettings = toml::from_str(DEFAULT_TOML).unwrap();
        assert_eq!(file, DriverSettings::default());
    }

    /// The built-in scenario with `key` set to `value` (a TOML value).
    fn with(key: &str, value: &str) -> String {
        let mut table: toml::Table = toml::from_str(DEFAULT_TOML).unwrap();
        let parts: Vec<&str> = key.split('.').collect();
        let mut t = &mut table;
        for p in &parts[..parts.len() - 1] {
            t = t.get_mut(*p).and_then(toml::Value::as_table_mut).unwrap();
        }
        let v: toml::Table = toml::from_str(&format!("v = {value}")).unwrap();
        t.insert(parts[parts.len() - 1].into(), v["v"].clone());
        toml::to_string(&table).unwrap()
    }

    /// Values of `k` outside its range, as TOML writes them (a list key: both entries).
    fn refused_values(k: &DriverKey) -> Vec<String> {
        let one = match k.allowed {
            Allowed::Finite => vec!["nan".to_string(), "inf".to_string()],
            Allowed::Positive => vec!["0.0".into(), "-1.0".into(), "nan".into()],
            Allowed::Between(lo, hi) => {
                vec![format!("{:?}", hi * 10.0), format!("{:?}", lo / 10.0)]
            }
            Allowed::Count(lo, hi) => {
                let mut v = vec![(hi + 1).to_string()];
                v.extend((lo > 0).then(|| (lo - 1).to_string()));
                v
            }
            Allowed::Words(_) | Allowed::Flag => Vec::new(),
        };
        match k.default.starts_with('[') {
            true => one.into_iter().map(|v| format!("[{v}, {v}]")).collect(),
            false => one,
        }
    }

    /// [`with`], and `initial.kind = "free"` for the free start's key.
    fn with_start(key: &str, value: &str) -> String {
        let text = with(key, value);
        match key {
            "initial.theta_rad" => text.replace("kind = \"on_surface\"", "kind = \"free\""),
            _ => text,
        }
    }

    #[test]
    fn every_number_a_driver_honours_is_refused_as_the_contracts_row_and_the_scenario_refuse_it() {
        let mut checked = 0;
        for k in DRIVER_KEYS {
            for value in refused_values(k) {
                let text = with_start(k.key, &value);
                let driver = toml::from_str::<DriverSettings>(&text).unwrap().checked();
                let e = driver
                    .expect_err(&format!("{} = {value}", k.key))
                    .to_string();
                assert!(e.starts_with(&format!("{} = ", k.key)), "{e}");
                assert!(e.ends_with(&format!(": {}", k.allowed())), "{e} vs {k:?}");
                let scenario = flexhil_scenario::config::Scenario::from_toml_str(&text, "test");
                assert!(scenario.is_err(), "the scenario takes {} = {value}", k.key);
                checked += 1;
            }
            // its default is taken by both
            if !k.default.is_empty() {
                let text = with_start(k.key, k.default);
                assert!(toml::from_str::<DriverSettings>(&text)
                    .unwrap()
                    .checked()
                    .is_ok());
                assert!(flexhil_scenario::config::Scenario::from_toml_str(&text, "t").is_ok());
            }
        }
        assert!(checked >= 25, "{checked}");
    }

    /// The leaves of a JSON value as dotted keys.
    fn leaves(prefix: &str, v: &serde_json::Value, out: &mut Vec<(String, serde_json::Value)>) {
        match v.as_object() {
            Some(o) => {
                for (k, v) in o {
                    let key = match prefix {
                        "" => k.clone(),
                        p => format!("{p}.{k}"),
                    };
                    leaves(&key, v, out);
                }
            }
            None => out.push((prefix.to_string(), v.clone())),
        }
    }

    #[test]
    fn the_driver_reads_exactly_the_keys_of_the_contracts_table_with_their_defaults() {
        let mut read = Vec::new();
        let defaults = serde_json::to_value(DriverSettings::default()).unwrap();
        leaves("", &defaults, &mut read);
        // the checker's own real-time options (`flexhil check-driver --probe`), not a driver's
        read.retain(|(k, _)| !k.starts_with("hil.controller_rt."));
        let mut keys: Vec<&str> = read.iter().map(|(k, _)| k.as_str()).collect();
        let mut table: Vec<&str> = DRIVER_KEYS.iter().map(|k| k.key).collect();
        keys.sort();
        table.sort();
        assert_eq!(
            keys, table,
            "the keys DriverSettings reads vs the contract's table"
        );
        for (key, value) in &read {
            let row = flexhil_wire::keys::driver_key(key).unwrap();
            let want: serde_json::Value = match row.default {
                "" => serde_json::Value::Null,
                d => {
                    let t: toml::Table = toml::from_str(&format!("v = {d}")).unwrap();
                    serde_json::to_value(&t["v"]).unwrap()
                }
            };
            assert_eq!(
                value, &want,
                "{key}: the driver's default vs the contract's row"
            );
        }
        // every number of the table is one the range check sees
        let mut s = DriverSettings::default();
        s.hil.plant_rt.cpu = Some(1);
        let mut free = s.clone();
        free.initial.kind = InitialKind::Free;
        for k in DRIVER_KEYS {
            let numeric = !matches!(k.allowed, Allowed::Words(_) | Allowed::Flag);
            let seen = !s.numbers(k.key).is_empty() || !free.numbers(k.key).is_empty();
            assert_eq!(seen, numeric, "{}", k.key);
        }
    }
}
