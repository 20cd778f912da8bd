//! The command line `flexhil run` gives a driver process, and its start-up (settings, Ctrl-C,
//! real-time options).
//!
//! `--domain D --config F --out DIR --duration S [--no-rt]` (`docs/driver-contract.md`). The
//! driver reads only what it needs from the scenario file: `timing.control_period_s`,
//! `[hil] activation_ticks`, `[hil.deadline]`, `[hil.plant_rt]`, and the arm the controller
//! assumes (`plant.torque_limit_n_m`, `plant.l1_m`, `plant.l2_m`, `[initial]`, `[contact]`'s
//! surface); the other keys belong to the other processes and are ignored here (the launcher
//! has validated the whole file).

use crate::host::DriverOptions;
use flexhil_core::deadline::DeadlinePolicy;
use flexhil_core::kinematics::{Surface, TaskGeometry};
use flexhil_rt::RtOptions;
pub use flexhil_wire::process_cli::{ProcessCli, StartError, Started};
use serde::Deserialize;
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
#[derive(Debug, Clone, PartialEq, Deserialize, Default)]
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
#[derive(Debug, Clone, PartialEq, Deserialize)]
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
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum InitialKind {
    /// The undeformed tip on the surface: `θ2 = Ψ(θ1)` (`docs/plant-model.md`).
    #[default]
    OnSurface,
    /// The pose `initial.theta_rad`.
    Free,
}

/// `[initial]` as a driver sees it.
#[derive(Debug, Clone, PartialEq, Deserialize)]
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
#[derive(Debug, Clone, PartialEq, Deserialize)]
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
#[derive(Debug, Clone, PartialEq, Deserialize)]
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
#[derive(Debug, Clone, PartialEq, Deserialize)]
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

    /// These settings if every key a driver reads is in its range, the ranges (and words) of
    /// the scenario's table of limits: the constants of `flexhil_rt::limits` both use.
    fn checked(self) -> Result<Self, StartError> {
        let s = self;
        flexhil_rt::limits::check_period_s(s.timing.control_period_s)?;
        let ticks = flexhil_rt::limits::ACTIVATION_TICKS;
        if !ticks.contains(&s.hil.activation_ticks) {
            return Err(StartError::Range {
                key: "hil.activation_ticks",
                value: s.hil.activation_ticks.to_string(),
                allowed: format!("{} to {}", ticks.start(), ticks.end()),
            });
        }
        for (key, v) in [("plant.l1_m", s.plant.l1_m), ("plant.l2_m", s.plant.l2_m)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(StartError::Range {
                    key,
                    value: v.to_string(),
                    allowed: "a finite number > 0".into(),
                });
            }
        }
        if s.initial_pose_rad()
            .is_none_or(|p| !p.iter().all(|x| x.is_finite()))
        {
            return Err(StartError::Range {
                key: "initial.theta1_rad",
                value: s.initial.theta1_rad.to_string(),
                allowed: "a joint-1 angle where the arm reaches the surface (plant.l1_m, plant.l2_m, [contact])".into(),
            });
        }
        let hold = flexhil_rt::limits::HOLD_TICKS;
        if !hold.contains(&s.hil.deadline.hold_ticks) {
            return Err(StartError::Range {
                key: "hil.deadline.hold_ticks",
                value: s.hil.deadline.hold_ticks.to_string(),
                allowed: format!("{} to {}", hold.start(), hold.end()),
            });
        }
        Ok(s)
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
        },
        started.guard,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use flexhil_rt::scenario_file::DEFAULT_TOML;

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

    #[test]
    fn the_keys_a_driver_checks_itself_are_refused_as_the_scenario_refuses_them() {
        let cases: &[(&str, &[&str])] = &[
            ("hil.activation_ticks", &["0", "1", "100000", "100001"]),
            ("hil.deadline.hold_ticks", &["0", "100000", "100001"]),
            ("plant.l1_m", &["0.0", "-0.45", "0.45", "0.5"]),
            ("plant.l2_m", &["0.0", "-0.38", "0.38", "0.4"]),
        ];
        for (key, values) in cases {
            let row = flexhil_scenario::config::limits::limit(key);
            for value in *values {
                let text = with(key, value);
                let driver = toml::from_str::<DriverSettings>(&text).unwrap().checked();
                let v: f64 = value.parse().unwrap();
                assert_eq!(driver.is_ok(), row.admits(v), "{key} = {value}: {driver:?}");
                let scenario = flexhil_scenario::config::Scenario::from_toml_str(&text, "test");
                assert_eq!(scenario.is_ok(), row.admits(v), "{key} = {value}");
                if let Err(e) = driver {
                    let e = e.to_string();
                    assert!(e.starts_with(&format!("{key} = ")), "{e}");
                    assert!(
                        e.ends_with(&format!(": {}", row.allowed())),
                        "{e} vs {row:?}"
                    );
                }
            }
        }
    }
}
