//! The seed paper's two-link arm — link 1 rigid, link 2 a flexible beam with a tip mass —
//! sliding its tip on a surface, as fixed by `docs/plant-model.md`.
//!
//! Where to look: mode shapes in [`modes`], the mass matrix and Coriolis terms in
//! [`mass_matrix`], the surface and contact force in [`contact`], the RK4 and Gauss–Legendre
//! steppers in [`integrator`], the equations of motion in [`plant`], sensor imperfections in [`sensors`].
//! [`Arm`] picks the statically sized plant for the configured number of modes at run time.
//!
//! This crate knows nothing of IPC, files or configuration formats.
#![deny(missing_docs)]

pub mod contact;
pub mod integrator;
pub mod mass_matrix;
pub mod modes;
pub mod plant;
pub mod sensors;

use contact::{ContactGeometry, ContactModel, ForceModel, Surface};
use flexhil_core::signals::Measurement;
use modes::BeamModes;
pub use plant::{ModelLimits, Plant, PlantFault, Scheme};
use sensors::{SensorSpec, Sensors};

/// Sines and cosines of `θ1`, `θ2` and `φ = θ1 + θ2`, computed once per evaluation.
#[derive(Debug, Clone, Copy)]
pub struct Trig {
    /// `sin θ1`.
    pub s1: f64,
    /// `cos θ1`.
    pub c1: f64,
    /// `sin θ2`.
    pub s2: f64,
    /// `cos θ2`.
    pub c2: f64,
    /// `sin φ`.
    pub sp: f64,
    /// `cos φ`.
    pub cp: f64,
}

impl Trig {
    /// From `z = [θ1, θ2, …]`.
    #[inline]
    pub fn of(z: &[f64]) -> Self {
        let (s1, c1) = z[0].sin_cos();
        let (s2, c2) = z[1].sin_cos();
        Trig {
            s1,
            c1,
            s2,
            c2,
            sp: s1 * c2 + c1 * s2,
            cp: c1 * c2 - s1 * s2,
        }
    }

    /// The values at `z` from these, taken at the angles `at`, by the angle-addition formulas
    /// with `sin δ`, `cos δ` from their series to `δ⁶` (truncation below 2e-18 for
    /// `|δ| ≤ 0.01 rad`); farther away it falls back to [`Trig::of`].
    #[inline]
    pub fn near(&self, at: [f64; 2], z: &[f64]) -> Self {
        let (d1, d2) = (z[0] - at[0], z[1] - at[1]);
        if !(d1.abs() <= 1e-2 && d2.abs() <= 1e-2) {
            return Trig::of(z);
        }
        let rotate = flexhil_core::kinematics::near::rotate;
        let (s1, c1) = rotate((self.s1, self.c1), d1);
        let (s2, c2) = rotate((self.s2, self.c2), d2);
        Trig {
            s1,
            c1,
            s2,
            c2,
            sp: s1 * c2 + c1 * s2,
            cp: c1 * c2 - s1 * s2,
        }
    }
}

/// Link 2 as a beam.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BeamParams {
    /// Length `L2`, m.
    pub l2_m: f64,
    /// Mass per length `ρ`, kg/m.
    pub rho_kg_per_m: f64,
    /// Flexural rigidity `EI`, N·m².
    pub ei_n_m2: f64,
    /// Tip (payload) mass `M2`, kg.
    pub m2_kg: f64,
}

/// The arm's physical parameters (the paper's Table I and the spec's additions).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmParams {
    /// Link-1 length `L1`, m.
    pub l1_m: f64,
    /// Inertia of link 1 and rotor 1 about joint 1, `J1`, kg·m².
    pub j1_kg_m2: f64,
    /// Mass of motor 2 at joint 2, `Mh`, kg.
    pub mh_kg: f64,
    /// Rotor inertia of motor 2, `Jh`, kg·m².
    pub jh_kg_m2: f64,
    /// Link 2.
    pub beam: BeamParams,
    /// Number of assumed modes, 1–4.
    pub modes: usize,
    /// Viscous friction at joints 1 and 2, N·m·s/rad.
    pub joint_friction_n_m_s_per_rad: [f64; 2],
    /// Modal damping ratio `ζ` of every mode (dimensionless).
    pub modal_damping_ratio: f64,
    /// Torque limits of motors 1 and 2, N·m (symmetric).
    pub torque_limit_n_m: [f64; 2],
}

impl ArmParams {
    /// The paper's Table I with the spec's defaults: `M2 = 0.2 kg`, 2 modes, no dissipation,
    /// 20 N·m limits.
    pub fn paper() -> Self {
        ArmParams {
            l1_m: 0.45,
            j1_kg_m2: 0.3,
            mh_kg: 0.2,
            jh_kg_m2: 0.05,
            beam: BeamParams {
                l2_m: 0.38,
                rho_kg_per_m: 0.17,
                ei_n_m2: 1.0,
                m2_kg: 0.2,
            },
            modes: 2,
            joint_friction_n_m_s_per_rad: [0.0; 2],
            modal_damping_ratio: 0.0,
            torque_limit_n_m: [20.0; 2],
        }
    }
}

/// Everything the emulated plant needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantSpec {
    /// Bodies.
    pub arm: ArmParams,
    /// The surface.
    pub surface: Surface,
    /// Reaction model.
    pub contact: ContactModel,
    /// Held point and where the force acts.
    pub force_model: ForceModel,
    /// Largest RK4 substep, s.
    pub max_step_s: f64,
    /// Sensor imperfections.
    pub sensors: SensorSpec,
    /// Where the model holds: beyond these the plant flags a numerical fault.
    pub limits: ModelLimits,
}

impl PlantSpec {
    /// The contact kinematics of this arm and surface.
    pub fn geometry(&self) -> ContactGeometry {
        ContactGeometry {
            l1_m: self.arm.l1_m,
            l2_m: self.arm.beam.l2_m,
            surface: self.surface,
            force_model: self.force_model,
        }
    }
}

/// Errors of building or placing the plant.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlantError {
    /// The number of modes is outside 1–4.
    #[error("{0} modes requested: allowed 1 to 4")]
    Modes(usize),
    /// `θ1` puts the surface out of link 2's reach.
    #[error("the surface is out of reach at theta1 = {theta1_rad} rad")]
    Unreachable {
        /// The requested joint-1 angle, rad.
        theta1_rad: f64,
    },
    /// The static equilibrium on the surface did not converge.
    #[error("no static equilibrium on the surface was found for the initial force")]
    NoEquilibrium,
    /// A free initial state has the wrong number of entries.
    #[error("initial state has {got} modal entries, the plant has {want} modes")]
    StateLength {
        /// Modal entries given.
        got: usize,
        /// Modes of the plant.
        want: usize,
    },
}

/// The ground truth of the emulated arm (emulator only: a real driver has none of it).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Truth {
    /// Simulated time, s.
    pub t_s: f64,
    /// Number of valid entries in `q_m`, `dq_m_per_s`.
    pub n_modes: usize,
    /// `θ1, θ2`, rad.
    pub theta_rad: [f64; 2],
    /// `θ̇1, θ̇2`, rad/s.
    pub dtheta_rad_per_s: [f64; 2],
    /// Modal coordinates (each mode's share of the tip deflection), m.
    pub q_m: [f64; 4],
    /// Modal velocities, m/s.
    pub dq_m_per_s: [f64; 4],
    /// Tip deflection `w_E = Σ q_i`, m.
    pub tip_deflection_m: f64,
    /// Tip position `p_E` (deflected), m.
    pub tip_xy_m: [f64; 2],
    /// `f_n` of the spec (> 0 pressing), N: at this state under the torque of the interval
    /// that just ended.
    pub contact_force_n: f64,
    /// Tip force along `−e_a`, N.
    pub tip_force_axial_n: f64,
    /// Tip force along `e_n`, N.
    pub tip_force_transverse_n: f64,
    /// `Ω` of the held point, m.
    pub constraint_m: f64,
    /// Saturated torque applied over the interval that just ended, N·m.
    pub applied_torque_n_m: [f64; 2],
    /// `T + V`, J.
    pub energy_j: f64,
}

/// A plant of 1–4 modes chosen at run time; each variant is statically sized.
#[derive(Debug, Clone)]
pub enum AnyPlant {
    /// One mode of link 2 (three coordinates: `θ1`, `θ2`, `q1`).
    M1(Plant<3>),
    /// Two modes (`θ1`, `θ2`, `q1`, `q2`).
    M2(Plant<4>),
    /// Three modes.
    M3(Plant<5>),
    /// Four modes.
    M4(Plant<6>),
}

macro_rules! dispatch {
    ($self:expr, $p:ident => $e:expr) => {
        match $self {
            AnyPlant::M1($p) => $e,
            AnyPlant::M2($p) => $e,
            AnyPlant::M3($p) => $e,
            AnyPlant::M4($p) => $e,
        }
    };
}

impl AnyPlant {
    /// Build the plant for `spec.arm.modes` modes.
    pub fn new(spec: &PlantSpec) -> Result<(Self, BeamModes), PlantError> {
        let modes = BeamModes::new(&spec.arm.beam, spec.arm.modes)?;
        let p = match spec.arm.modes {
            1 => AnyPlant::M1(Plant::new(spec, &modes)),
            2 => AnyPlant::M2(Plant::new(spec, &modes)),
            3 => AnyPlant::M3(Plant::new(spec, &modes)),
            4 => AnyPlant::M4(Plant::new(spec, &modes)),
            n => return Err(PlantError::Modes(n)),
        };
        Ok((p, modes))
    }

    /// See [`Plant::set_time_s`].
    pub fn set_time_s(&mut self, t_s: f64) {
        dispatch!(self, p => p.set_time_s(t_s))
    }

    /// See [`Plant::applied_torque_n_m`].
    #[inline]
    pub fn applied_torque_n_m(&self) -> [f64; 2] {
        dispatch!(self, p => p.applied_torque_n_m())
    }

    /// See [`Plant::highest_frequency_rad_per_s`].
    pub fn highest_frequency_rad_per_s(&self) -> f64 {
        dispatch!(self, p => p.highest_frequency_rad_per_s())
    }

    /// See [`Plant::substep_bound_s`].
    pub fn substep_bound_s(&self) -> f64 {
        dispatch!(self, p => p.substep_bound_s())
    }

    /// See [`Plant::scheme`].
    pub fn scheme(&self) -> Scheme {
        dispatch!(self, p => p.scheme())
    }

    /// See [`Plant::fault`].
    #[inline]
    pub fn fault(&self) -> Option<(f64, PlantFault)> {
        dispatch!(self, p => p.fault())
    }

    /// See [`Plant::advance`].
    #[inline]
    pub fn advance(&mut self, dt_s: f64, tau_n_m: [f64; 2]) -> u32 {
        dispatch!(self, p => p.advance(dt_s, tau_n_m))
    }

    /// See [`Plant::truth`].
    pub fn truth(&self) -> Truth {
        dispatch!(self, p => p.truth())
    }

    /// See [`Plant::place_on_surface`].
    pub fn place_on_surface(
        &mut self,
        th1: f64,
        dth1: f64,
        f_n: f64,
    ) -> Result<[f64; 2], PlantError> {
        dispatch!(self, p => p.place_on_surface(th1, dth1, f_n))
    }

    /// Set `θ, θ̇, q, q̇` (the modal slices must have one entry per mode).
    pub fn set_state(
        &mut self,
        theta_rad: [f64; 2],
        dtheta_rad_per_s: [f64; 2],
        q_m: &[f64],
        dq_m_per_s: &[f64],
    ) -> Result<(), PlantError> {
        let n = self.n_modes();
        for got in [q_m.len(), dq_m_per_s.len()] {
            if got != n {
                return Err(PlantError::StateLength { got, want: n });
            }
        }
        let z: Vec<f64> = theta_rad.iter().chain(q_m).copied().collect();
        let zd: Vec<f64> = dtheta_rad_per_s.iter().chain(dq_m_per_s).copied().collect();
        dispatch!(self, p => p.set_state(0.0, &z, &zd));
        Ok(())
    }

    /// See [`Plant::anchor`].
    pub fn anchor(&mut self, theta_rad: [f64; 2], dtheta_rad_per_s: [f64; 2], w_e_m: Option<f64>) {
        dispatch!(self, p => p.anchor(theta_rad, dtheta_rad_per_s, w_e_m))
    }

    /// Number of flexible modes.
    pub fn n_modes(&self) -> usize {
        dispatch!(self, p => p.z().len() - 2)
    }

    /// `T + V`, J.
    pub fn energy_j(&self) -> f64 {
        dispatch!(self, p => p.energy_j())
    }
}

/// The longest transport delay of commands an [`Arm`] emulates, control ticks.
pub const MAX_COMMAND_DELAY_TICKS: usize = 16;

/// The emulated arm as a driver sees it: the plant, its sensors and the status it reports.
#[derive(Debug, Clone)]
pub struct Arm {
    /// The true dynamics.
    pub plant: AnyPlant,
    /// The modes of link 2.
    pub modes: BeamModes,
    sensors: Sensors,
    status: u32,
    /// Commands in transit (a delay line of `delay_ticks` entries), N·m.
    in_transit: [[f64; 2]; MAX_COMMAND_DELAY_TICKS],
    delay_ticks: usize,
    next: usize,
}

impl Arm {
    /// An arm at `z = 0`, at rest.
    pub fn new(spec: &PlantSpec) -> Result<Self, PlantError> {
        let (plant, modes) = AnyPlant::new(spec)?;
        Ok(Arm {
            plant,
            modes,
            sensors: Sensors::new(spec.sensors),
            status: 0,
            in_transit: [[0.0; 2]; MAX_COMMAND_DELAY_TICKS],
            delay_ticks: 0,
            next: 0,
        })
    }

    /// Apply each command `ticks` steps after it was given (a drive or bus that is that many
    /// cycles late, at most [`MAX_COMMAND_DELAY_TICKS`]); until then `initial_n_m` acts.
    pub fn set_command_delay(&mut self, ticks: usize, initial_n_m: [f64; 2]) {
        self.delay_ticks = ticks.min(MAX_COMMAND_DELAY_TICKS);
        self.in_transit = [initial_n_m; MAX_COMMAND_DELAY_TICKS];
        self.next = 0;
    }

    /// Apply `tau_n_m` (or, with a command delay, the command given that many steps ago) for
    /// `dt_s`; see [`Plant::advance`].
    #[inline]
    pub fn step(&mut self, dt_s: f64, tau_n_m: [f64; 2]) {
        let tau = if self.delay_ticks == 0 {
            tau_n_m
        } else {
            let k = self.next;
            self.next = if k + 1 == self.delay_ticks { 0 } else { k + 1 };
            std::mem::replace(&mut self.in_transit[k], tau_n_m)
        };
        self.status = self.plant.advance(dt_s, tau);
    }

    /// What the sensors report now.
    #[inline]
    pub fn measure(&mut self) -> Measurement {
        let t = self.plant.truth();
        self.sensors.read(&t, self.status)
    }

    /// What the sensors report of the ground truth `t` just taken with [`Arm::truth`].
    #[inline]
    pub fn measure_truth(&mut self, t: &Truth) -> Measurement {
        self.sensors.read(t, self.status)
    }

    /// The ground truth now.
    pub fn truth(&self) -> Truth {
        self.plant.truth()
    }

    /// Status bits of the last step.
    pub fn status(&self) -> u32 {
        self.status
    }
}
