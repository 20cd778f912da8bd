//! The arm's equations of motion with contact, advanced by fixed RK4 (or, on a stiff beam,
//! Gauss–Legendre) substeps.

use nalgebra::{SMatrix, SVector};

use crate::contact::{ConstraintEval, ContactGeometry, ContactModel, ForceModel};
use crate::integrator::{gauss2_step, rk4_step, substeps};
use crate::mass_matrix::Inertia;
use crate::modes::BeamModes;
use crate::{PlantError, PlantSpec, Trig, Truth};
use flexhil_core::signals::status;

/// How fast RK4 may let the phase of the arm's highest mode drift, rad per simulated second:
/// the substep is chosen so that the discrete oscillation of `ẍ = −ω_max²·x` is off by less
/// than a radian over a run of the paper's length (60 s). Stability alone (`ω·h < 2√2`)
/// allowed `ω·h = 1`, a 0.56 % frequency error: a stiff 4-mode beam (ω_max = 3.9e3 rad/s)
/// drifted 22 rad/s and was 1e-4 rad off a converged solution over 2 s. The default arm
/// (ω_max = 270 rad/s, `ω·h = 0.27` at 1 ms: 0.012 rad/s) is within it already, so it keeps
/// one substep per tick.
pub const PHASE_DRIFT_TOLERANCE_RAD_PER_S: f64 = 1.0 / 60.0;

/// The relative frequency error of one RK4 step of `ẍ = −ω²·x` at `θ = ω·h`: `1 − arg R(iθ)/θ`
/// with `R(z) = 1 + z + z²/2 + z³/6 + z⁴/24` the method's amplification factor.
pub fn rk4_frequency_error(omega_h: f64) -> f64 {
    let t = omega_h;
    let (re, im) = (1.0 - t * t / 2.0 + t.powi(4) / 24.0, t - t.powi(3) / 6.0);
    1.0 - im.atan2(re) / t
}

/// The relative frequency error of one two-stage Gauss–Legendre step of `ẍ = −ω²·x` at
/// `θ = ω·h`: its amplification factor is the (2, 2) Padé approximant of `e^{iθ}`, of modulus
/// exactly 1 and argument `2·atan((θ/2)/(1 − θ²/12))`, so the error is `≈ θ⁴/720`, a sixth
/// of RK4's.
pub fn gauss2_frequency_error(omega_h: f64) -> f64 {
    let t = omega_h;
    1.0 - 2.0 * (0.5 * t).atan2(1.0 - t * t / 12.0) / t
}

/// The largest `ω·h` (at most 1) whose RK4 relative frequency error is within `tolerance`
/// (bisection; the error grows monotonically with `ω·h` below the stability limit).
pub fn max_omega_h(tolerance: f64) -> f64 {
    max_omega_h_of(rk4_frequency_error, tolerance)
}

/// [`max_omega_h`] for the method of relative frequency error `error(ω·h)`.
fn max_omega_h_of(error: fn(f64) -> f64, tolerance: f64) -> f64 {
    if error(1.0).abs() <= tolerance {
        return 1.0;
    }
    let (mut lo, mut hi) = (1e-6, 1.0);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if error(mid).abs() <= tolerance {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

/// The largest substep, s, at which RK4 follows a mode of `omega_rad_per_s` within
/// [`PHASE_DRIFT_TOLERANCE_RAD_PER_S`] (`∞` for a rigid arm).
pub fn accurate_step_s(omega_rad_per_s: f64) -> f64 {
    accurate_step_of(rk4_frequency_error, omega_rad_per_s)
}

/// [`accurate_step_s`] for the two-stage Gauss–Legendre method ([`gauss2_frequency_error`]).
pub fn gauss2_accurate_step_s(omega_rad_per_s: f64) -> f64 {
    accurate_step_of(gauss2_frequency_error, omega_rad_per_s)
}

fn accurate_step_of(error: fn(f64) -> f64, omega_rad_per_s: f64) -> f64 {
    if !(omega_rad_per_s.is_finite() && omega_rad_per_s > 0.0) {
        return f64::INFINITY;
    }
    max_omega_h_of(error, PHASE_DRIFT_TOLERANCE_RAD_PER_S / omega_rad_per_s) / omega_rad_per_s
}

/// How the plant advances a substep.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scheme {
    /// Classical RK4: where the configured step follows the arm's highest mode
    /// ([`accurate_step_s`]), as on the default arm (one substep per tick). Its numerical
    /// damping of that mode, `(ω·h)⁶/72` of its energy a step, is what it costs there.
    Rk4,
    /// Two-stage Gauss–Legendre ([`crate::integrator::gauss2_step`]) at
    /// [`gauss2_accurate_step_s`]: on a beam stiffer than the configured step follows, where
    /// RK4's substeps would damp the fast modes (`docs/plant-model.md`, "Integration").
    Gauss2,
}

/// Where the model stops describing a real arm (`docs/plant-model.md`, "Where the model
/// holds"): a state beyond any of these is flagged as a numerical fault.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelLimits {
    /// Largest `|w_E|`, m: the assumed-modes beam is a small-deflection model.
    pub max_tip_deflection_m: f64,
    /// Largest `|Ω|` of the held point on a rigid surface, m (the projection keeps it below
    /// 1e-13 m: beyond this the constraint is lost).
    pub max_constraint_drift_m: f64,
    /// Deepest penetration `Ω` into a compliant wall, m.
    pub max_penetration_m: f64,
}

impl ModelLimits {
    /// No limits (tests of the equations themselves).
    pub const NONE: ModelLimits = ModelLimits {
        max_tip_deflection_m: f64::INFINITY,
        max_constraint_drift_m: f64::INFINITY,
        max_penetration_m: f64::INFINITY,
    };
}

impl Default for ModelLimits {
    fn default() -> Self {
        ModelLimits::NONE
    }
}

/// Why the plant flagged a numerical fault.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PlantFault {
    /// The state went non-finite (or the mass matrix singular): the last good state is held.
    NonFinite,
    /// `|w_E|` beyond [`ModelLimits::max_tip_deflection_m`].
    TipDeflection {
        /// `w_E`, m.
        value_m: f64,
        /// The limit, m.
        limit_m: f64,
    },
    /// `|Ω|` beyond [`ModelLimits::max_constraint_drift_m`] on a rigid surface.
    ConstraintDrift {
        /// `Ω`, m.
        value_m: f64,
        /// The limit, m.
        limit_m: f64,
    },
    /// Penetration beyond [`ModelLimits::max_penetration_m`] into a compliant wall.
    Penetration {
        /// `Ω`, m.
        value_m: f64,
        /// The limit, m.
        limit_m: f64,
    },
}

impl std::fmt::Display for PlantFault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            PlantFault::NonFinite => write!(
                f,
                "the plant's state went non-finite (it held its last good state)"
            ),
            PlantFault::TipDeflection { value_m, limit_m } => write!(
                f,
                "the tip deflection reached {value_m:.3e} m, beyond the beam model's \
                 small-deflection range of {limit_m:.3e} m"
            ),
            PlantFault::ConstraintDrift { value_m, limit_m } => write!(
                f,
                "the tip left the rigid surface by {value_m:.3e} m (constraint drift beyond \
                 {limit_m:.1e} m)"
            ),
            PlantFault::Penetration { value_m, limit_m } => write!(
                f,
                "the tip penetrated the wall by {value_m:.3e} m, beyond the wall model's \
                 {limit_m:.3e} m"
            ),
        }
    }
}

/// The arm with `N − 2` flexible modes: constants, contact and the true state.
#[derive(Debug, Clone)]
pub struct Plant<const N: usize> {
    inertia: Inertia<N>,
    /// Modal stiffness `K_ii` (zero at the joints): diagonal, as the modes are orthogonal.
    stiffness: SVector<f64, N>,
    /// Joint friction and modal damping, diagonal.
    damping: SVector<f64, N>,
    geometry: ContactGeometry,
    contact: ContactModel,
    torque_limit_n_m: [f64; 2],
    /// The substep bound: the configured maximum, or less for a stiff beam
    /// ([`Plant::highest_frequency_rad_per_s`]).
    max_step_s: f64,
    /// `timing.max_step_s` as configured, s.
    configured_step_s: f64,
    /// RK4, or Gauss–Legendre on a stiff beam.
    scheme: Scheme,
    t_s: f64,
    z: SVector<f64, N>,
    zd: SVector<f64, N>,
    /// Saturated torque applied over the last interval.
    tau_n_m: [f64; 2],
    /// Contact force at the current state under `tau_n_m`.
    f_n: f64,
    /// The decomposition at the current state, reused as the next step's first stage.
    cached: Option<Affine<N>>,
    /// Steps since `cached`'s sines and cosines were last taken from libm: they are carried
    /// from step to step like the RK4 stages' and re-anchored every
    /// [`flexhil_core::kinematics::near::REANCHOR`] steps, so their rounding stays at ~1e-15.
    trig_age: u32,
    limits: ModelLimits,
    /// The first numerical fault and its time, s.
    fault: Option<(f64, PlantFault)>,
}

/// The state-dependent part of the accelerations at one state: `z̈ = a0 + u·τ − y·f_n`.
#[derive(Debug, Clone, Copy)]
struct Affine<const N: usize> {
    /// Sines and cosines of the state's angles.
    trig: Trig,
    /// `M⁻¹·(−h − K·z − D·ż)`.
    a0: SVector<f64, N>,
    /// `M⁻¹·e_1`, `M⁻¹·e_2`: the response to `τ1`, `τ2`.
    u: [SVector<f64, N>; 2],
    /// `M⁻¹·∇Ω` (zero without contact).
    y: SVector<f64, N>,
    /// `∇Ω` (rigid only).
    grad: SVector<f64, N>,
    /// `∇Ω·M⁻¹·∇Ω` (rigid only).
    jy: f64,
    /// `J̇·ż` (rigid only).
    jd: f64,
    /// The compliant wall's force.
    f_wall: f64,
    /// `Ω` of the held point (0 without contact).
    omega_m: f64,
    rigid: bool,
}

impl<const N: usize> Affine<N> {
    /// Accelerations and contact force under `tau`.
    #[inline]
    fn at(&self, tau: [f64; 2]) -> (SVector<f64, N>, f64) {
        let zf = self.a0 + self.u[0] * tau[0] + self.u[1] * tau[1];
        let f_n = if self.rigid {
            (self.grad.dot(&zf) + self.jd) / self.jy
        } else {
            self.f_wall
        };
        (zf - self.y * f_n, f_n)
    }
}

impl<const N: usize> Plant<N> {
    /// A plant at rest at `z = 0` (call a placement method before running).
    pub fn new(spec: &PlantSpec, modes: &BeamModes) -> Self {
        let inertia = Inertia::new(&spec.arm, modes);
        let mut stiffness = SVector::<f64, N>::zeros();
        let mut damping = SVector::<f64, N>::zeros();
        damping[0] = spec.arm.joint_friction_n_m_s_per_rad[0];
        damping[1] = spec.arm.joint_friction_n_m_s_per_rad[1];
        for i in 0..N - 2 {
            stiffness[2 + i] = modes.stiffness_n_per_m[i][i];
            damping[2 + i] =
                2.0 * spec.arm.modal_damping_ratio * modes.omega_rad_per_s[i] * modes.mass_kg[i][i];
        }
        let mut p = Plant {
            inertia,
            stiffness,
            damping,
            geometry: spec.geometry(),
            contact: spec.contact,
            torque_limit_n_m: spec.arm.torque_limit_n_m,
            max_step_s: spec.max_step_s,
            configured_step_s: spec.max_step_s,
            scheme: Scheme::Rk4,
            t_s: 0.0,
            z: SVector::zeros(),
            zd: SVector::zeros(),
            tau_n_m: [0.0; 2],
            f_n: 0.0,
            cached: None,
            trig_age: 0,
            limits: spec.limits,
            fault: None,
        };
        // RK4 is stable for ω·h < 2√2 on an undamped mode, but accurate only well below it.
        // Where the configured step follows the highest mode within PHASE_DRIFT_TOLERANCE,
        // RK4 at that step; beyond it, Gauss–Legendre at its own accurate step: RK4's
        // substeps would damp the fast modes (docs/plant-model.md, "Integration")
        if accurate_step_s(p.highest_frequency_rad_per_s()) < p.max_step_s {
            p.set_scheme(Scheme::Gauss2);
        }
        p
    }

    /// Integrate with `scheme` from now on, at the configured step or the scheme's accurate
    /// step of `ω_max` if that is shorter (the default is chosen by [`Plant::new`]).
    pub fn set_scheme(&mut self, scheme: Scheme) {
        let omega = self.highest_frequency_rad_per_s();
        let accurate = match scheme {
            Scheme::Rk4 => accurate_step_s(omega),
            Scheme::Gauss2 => gauss2_accurate_step_s(omega),
        };
        self.scheme = scheme;
        self.max_step_s = self.configured_step_s.min(accurate);
    }

    /// The substep bound in use, s: the configured `timing.max_step_s`, or
    /// [`gauss2_accurate_step_s`] of `ω_max` if the beam is stiffer than that step follows
    /// accurately.
    pub fn substep_bound_s(&self) -> f64 {
        self.max_step_s
    }

    /// The integration scheme in use ([`Scheme`]).
    pub fn scheme(&self) -> Scheme {
        self.scheme
    }

    /// The arm's highest natural frequency without contact, rad/s: `√λ_max(M⁻¹·K)` by power
    /// iteration, the largest over link-2 angles of 0, ±π/2 and π (the coupling of the beam
    /// to the joints, through `M`, raises it above the clamped beam's `ω_n`). Zero for a
    /// rigid arm.
    pub fn highest_frequency_rad_per_s(&self) -> f64 {
        if N <= 2 {
            return 0.0;
        }
        let mut best = 0.0f64;
        for th2 in [
            0.0,
            std::f64::consts::FRAC_PI_2,
            -std::f64::consts::FRAC_PI_2,
            std::f64::consts::PI,
        ] {
            let mut z = SVector::<f64, N>::zeros();
            z[1] = th2;
            let Some(f) = self.inertia.factor(&z, &Trig::of(z.as_slice())) else {
                continue;
            };
            let mut x = SVector::<f64, N>::from_element(1.0);
            let mut lambda = 0.0;
            for _ in 0..500 {
                let y = f.solve(&self.stiffness.component_mul(&x));
                let n = y.norm();
                if !(n.is_finite() && n > 0.0) {
                    break;
                }
                lambda = n / x.norm();
                x = y / n;
            }
            best = best.max(lambda.sqrt());
        }
        best
    }

    /// Equations of motion (`docs/dynamics.md`): `M·z̈ = Q − h − K·z − D·ż − f_n·∇Ω`, with
    /// `f_n` the Lagrange multiplier of `Ω̈ = 0` (rigid) or the wall law (compliant).
    ///
    /// `z̈` is affine in the torque, so the state-dependent part is computed once here and
    /// [`Affine::at`] finishes it for any `τ`: the decomposition made at the end of one tick
    /// (for the force the sensors report) is the first RK4 stage of the next.
    /// `z̈` under `tau` at one state: the inner RK4 stages, two triangular solves (rigid).
    #[inline]
    fn accel(
        &self,
        z: &SVector<f64, N>,
        zd: &SVector<f64, N>,
        tau: [f64; 2],
        base: &(Trig, [f64; 2]),
    ) -> SVector<f64, N> {
        let trig = base.0.near(base.1, z.as_slice());
        let Some(chol) = self.inertia.factor(z, &trig) else {
            return SVector::from_element(f64::NAN);
        };
        let mut q = self.generalised_force(z, zd, &trig);
        q[0] += tau[0];
        q[1] += tau[1];
        let zdd_free = chol.solve(&q);
        if self.contact == ContactModel::None {
            return zdd_free;
        }
        let c = self.geometry.eval_trig(z, zd, &trig);
        if self.contact == ContactModel::Rigid {
            let y = chol.solve(&c.grad);
            return zdd_free - y * ((c.grad.dot(&zdd_free) + c.grad_dot_zd) / c.grad.dot(&y));
        }
        let f_n = self.wall_force_of(&c, zd);
        if f_n == 0.0 {
            return zdd_free;
        }
        zdd_free - chol.solve(&c.grad) * f_n
    }

    /// `−h − K·z − D·ż` (stiffness and damping are diagonal: the modes are orthogonal).
    #[inline]
    fn generalised_force(
        &self,
        z: &SVector<f64, N>,
        zd: &SVector<f64, N>,
        t: &Trig,
    ) -> SVector<f64, N> {
        -self.inertia.velocity_terms_trig(z, zd, t)
            - self.stiffness.component_mul(z)
            - self.damping.component_mul(zd)
    }

    /// The compliant wall's `f_n = max(0, k·Ω + d·Ω̇)` while penetrating, else 0, at an
    /// evaluated constraint.
    #[inline]
    fn wall_force_of(&self, c: &ConstraintEval<N>, zd: &SVector<f64, N>) -> f64 {
        let ContactModel::Compliant {
            stiffness_n_per_m,
            damping_n_s_per_m,
        } = self.contact
        else {
            return 0.0;
        };
        if c.omega_m > 0.0 {
            (stiffness_n_per_m * c.omega_m + damping_n_s_per_m * c.grad.dot(zd)).max(0.0)
        } else {
            0.0
        }
    }

    #[inline]
    fn decompose(
        &self,
        z: &SVector<f64, N>,
        zd: &SVector<f64, N>,
        trig: Trig,
    ) -> Option<Affine<N>> {
        let chol = self.inertia.factor(z, &trig)?;
        let q = self.generalised_force(z, zd, &trig);
        let mut e = SVector::<f64, N>::zeros();
        e[0] = 1.0;
        let u0 = chol.solve(&e);
        e[0] = 0.0;
        e[1] = 1.0;
        let u1 = chol.solve(&e);
        let mut out = Affine {
            trig,
            a0: chol.solve(&q),
            u: [u0, u1],
            y: SVector::zeros(),
            grad: SVector::zeros(),
            jy: 1.0,
            jd: 0.0,
            f_wall: 0.0,
            omega_m: 0.0,
            rigid: false,
        };
        match self.contact {
            ContactModel::None => {}
            ContactModel::Rigid => {
                let c = self.geometry.eval_trig(z, zd, &trig);
                out.y = chol.solve(&c.grad);
                out.jy = c.grad.dot(&out.y);
                out.jd = c.grad_dot_zd;
                out.grad = c.grad;
                out.omega_m = c.omega_m;
                out.rigid = true;
            }
            ContactModel::Compliant { .. } => {
                let c = self.geometry.eval_trig(z, zd, &trig);
                out.f_wall = self.wall_force_of(&c, zd);
                out.omega_m = c.omega_m;
                if out.f_wall > 0.0 {
                    out.y = chol.solve(&c.grad);
                }
            }
        }
        Some(out)
    }

    /// Put `(z, ż)` back on the rigid constraint: positions by Newton steps along `M⁻¹∇Ω`,
    /// velocities by the `M`-orthogonal projection (the smallest kinetic-energy change).
    ///
    /// One factorisation of `M` serves every Newton step and the velocity projection: any SPD
    /// metric makes the projections exact, `M` at the step's end just makes them the
    /// kinetic-energy-optimal ones to within the step's drift.
    fn project(&mut self, base: &(Trig, [f64; 2])) -> Option<()> {
        let trig = base.0.near(base.1, self.z.as_slice());
        let chol = self.inertia.factor(&self.z, &trig)?;
        let mut c: ConstraintEval<N> = self.geometry.eval_trig(&self.z, &self.zd, &trig);
        // One Newton step leaves O(Ω²) ≈ 1e-24 m after an RK4 step's drift; iterate only after
        // a large violation (a state set by hand).
        for k in 0..6 {
            if c.omega_m.abs() < 1e-14 {
                break;
            }
            let y = chol.solve(&c.grad);
            self.z -= y * (c.omega_m / c.grad.dot(&y));
            if k == 0 && c.omega_m.abs() < 1e-10 {
                break;
            }
            c = self.geometry.eval(&self.z, &self.zd);
        }
        let y = chol.solve(&c.grad);
        self.zd -= y * (c.grad.dot(&self.zd) / c.grad.dot(&y));
        Some(())
    }

    /// Saturate a commanded torque; NaN or infinite components become 0. Returns status bits.
    pub fn saturate(&self, tau_n_m: [f64; 2]) -> ([f64; 2], u32) {
        let mut flags = 0;
        let mut out = [0.0; 2];
        for i in 0..2 {
            let lim = self.torque_limit_n_m[i];
            out[i] = if !tau_n_m[i].is_finite() {
                flags |= status::NON_FINITE_TORQUE;
                0.0
            } else if tau_n_m[i].abs() > lim {
                flags |= status::TORQUE_SATURATED;
                tau_n_m[i].clamp(-lim, lim)
            } else {
                tau_n_m[i]
            };
        }
        (out, flags)
    }

    /// Advance the true state by `dt_s` under the constant (saturated) torque `tau_n_m`, in
    /// equal RK4 substeps of at most the configured maximum step. No allocation; never panics.
    /// Returns status bits ([`flexhil_core::signals::status`]).
    pub fn advance(&mut self, dt_s: f64, tau_n_m: [f64; 2]) -> u32 {
        let (tau, mut flags) = self.saturate(tau_n_m);
        self.tau_n_m = tau;
        if !(dt_s > 0.0 && dt_s.is_finite()) {
            return flags;
        }
        let n = substeps(dt_s, self.max_step_s);
        let h = dt_s / n as f64;
        let (z0, zd0, t0) = (self.z, self.zd, self.t_s);
        let mut ok = true;
        let mut last_base = None;
        for _ in 0..n {
            // Sines and cosines of every stage follow from the step's start by a series in
            // the small angle change (see `Trig::near`): no libm call in a step, but the
            // two of the end state's every REANCHOR steps (not ten a step).
            let (k1, base) = match self.cached.take() {
                Some(a) => (a.at(tau).0, (a.trig, [self.z[0], self.z[1]])),
                None => {
                    let base = (Trig::of(self.z.as_slice()), [self.z[0], self.z[1]]);
                    (self.accel(&self.z, &self.zd, tau, &base), base)
                }
            };
            let stage = |z: &SVector<f64, N>, zd: &SVector<f64, N>| self.accel(z, zd, tau, &base);
            let (z, zd) = match self.scheme {
                Scheme::Rk4 => rk4_step(stage, &self.z, &self.zd, k1, h),
                Scheme::Gauss2 => gauss2_step(stage, &self.z, &self.zd, k1, h),
            };
            self.z = z;
            self.zd = zd;
            if self.contact == ContactModel::Rigid && self.project(&base).is_none() {
                ok = false;
            }
            last_base = Some(base);
            if !ok || !self.z.iter().chain(self.zd.iter()).all(|x| x.is_finite()) {
                ok = false;
                break;
            }
        }
        self.t_s = t0 + dt_s;
        // the end state's sines and cosines carried from the last substep's start, as its
        // stages' are; from libm every REANCHOR steps
        let trig = match last_base {
            Some((t, at)) if self.trig_age < flexhil_core::kinematics::near::REANCHOR => {
                self.trig_age += 1;
                t.near(at, self.z.as_slice())
            }
            _ => {
                self.trig_age = 0;
                Trig::of(self.z.as_slice())
            }
        };
        match self.decompose(&self.z, &self.zd, trig) {
            Some(a) if ok && a.at(tau).1.is_finite() => {
                self.f_n = a.at(tau).1;
                self.cached = Some(a);
                if let Some(f) = self.out_of_range(a.omega_m) {
                    flags |= status::NUMERICAL_FAULT;
                    self.fault.get_or_insert((self.t_s, f));
                }
            }
            _ => {
                // Hold the last good state: the emulator must never feed NaN downstream.
                self.z = z0;
                self.zd = zd0;
                self.refresh_force();
                flags |= status::NUMERICAL_FAULT;
                self.fault.get_or_insert((self.t_s, PlantFault::NonFinite));
            }
        }
        if self.f_n < 0.0 {
            flags |= status::CONTACT_PULLING;
        }
        flags
    }

    /// The state's first excursion beyond [`ModelLimits`], if any (`omega_m`: `Ω` now).
    #[inline]
    fn out_of_range(&self, omega_m: f64) -> Option<PlantFault> {
        let l = &self.limits;
        let w = self.z.rows(2, N - 2).sum();
        if w.abs() > l.max_tip_deflection_m {
            return Some(PlantFault::TipDeflection {
                value_m: w,
                limit_m: l.max_tip_deflection_m,
            });
        }
        match self.contact {
            ContactModel::Rigid if omega_m.abs() > l.max_constraint_drift_m => {
                Some(PlantFault::ConstraintDrift {
                    value_m: omega_m,
                    limit_m: l.max_constraint_drift_m,
                })
            }
            ContactModel::Compliant { .. } if omega_m > l.max_penetration_m => {
                Some(PlantFault::Penetration {
                    value_m: omega_m,
                    limit_m: l.max_penetration_m,
                })
            }
            _ => None,
        }
    }

    /// The first numerical fault of the run and its time, s (`None`: the state stayed finite
    /// and within [`ModelLimits`]).
    pub fn fault(&self) -> Option<(f64, PlantFault)> {
        self.fault
    }

    /// Set the full state; `z` and `zd` must have `N` entries. Resets time to `t_s`.
    /// Set the clock only (the offline simulator keeps `t = k·T` exactly instead of a sum of
    /// steps, whose rounding drifts by a tick within seconds).
    pub fn set_time_s(&mut self, t_s: f64) {
        self.t_s = t_s;
    }

    /// The torque applied over the last interval (after saturation), N·m.
    pub fn applied_torque_n_m(&self) -> [f64; 2] {
        self.tau_n_m
    }

    /// Set the state; see [`AnyPlant::set_state`](crate::AnyPlant::set_state).
    pub fn set_state(&mut self, t_s: f64, z: &[f64], zd: &[f64]) {
        self.t_s = t_s;
        self.z = SVector::from_column_slice(z);
        self.zd = SVector::from_column_slice(zd);
        self.refresh_force();
    }

    /// Move the measured coordinates to measured values and keep the rest of the state:
    /// `θ`, `θ̇`, and with `w_e_m` the tip deflection `w_E = Σ q_i` (the correction goes to the
    /// first mode, which carries nearly all of a quasi-static deflection; the modal velocities
    /// are not measured and stay). A state already there is left untouched, with its carried
    /// trigonometry: a model anchored on its own measurements runs on bit for bit. A measured
    /// state off a rigid surface is put back on it by the smallest change of the joints'
    /// coordinates (`onto_surface_by_joints`), not by the mass-weighted projection.
    pub fn anchor(&mut self, theta_rad: [f64; 2], dtheta_rad_per_s: [f64; 2], w_e_m: Option<f64>) {
        let (mut z, mut zd) = (self.z, self.zd);
        z[0] = theta_rad[0];
        z[1] = theta_rad[1];
        zd[0] = dtheta_rad_per_s[0];
        zd[1] = dtheta_rad_per_s[1];
        if let Some(w) = w_e_m {
            let sum: f64 = z.iter().skip(2).sum();
            if N > 2 && sum != w {
                z[2] += w - sum;
            }
        }
        if z == self.z && zd == self.zd {
            return;
        }
        if self.contact == ContactModel::Rigid {
            self.onto_surface_by_joints(&mut z, &mut zd);
        }
        self.z = z;
        self.zd = zd;
        self.refresh_force();
    }

    /// Put measured joint coordinates back on the rigid surface by the smallest change of the
    /// joint angles and rates (Euclidean, modes kept): the least-squares state on the surface
    /// given two equally noisy encoders and rate sensors. The step's own projection
    /// ([`Plant::project`]) is `M`-orthogonal: applied to a measured state it would move the
    /// measurement's noise by a share that depends on the masses, a bias of any mass fitted
    /// through it (an errors-in-variables bias: a tip mass fitted 30 % low on a 16-bit encoder).
    fn onto_surface_by_joints(&self, z: &mut SVector<f64, N>, zd: &mut SVector<f64, N>) {
        let zero = SVector::<f64, N>::zeros();
        for _ in 0..6 {
            let c = self.geometry.eval(z, &zero);
            let (g0, g1) = (c.grad[0], c.grad[1]);
            let gg = g0 * g0 + g1 * g1;
            if !(gg > 0.0 && c.omega_m.is_finite()) || c.omega_m.abs() < 1e-15 {
                break;
            }
            z[0] -= g0 * c.omega_m / gg;
            z[1] -= g1 * c.omega_m / gg;
        }
        let c = self.geometry.eval(z, zd);
        let (g0, g1) = (c.grad[0], c.grad[1]);
        let gg = g0 * g0 + g1 * g1;
        let rate = c.grad.dot(zd);
        if gg > 0.0 && rate.is_finite() {
            zd[0] -= g0 * rate / gg;
            zd[1] -= g1 * rate / gg;
        }
    }

    fn refresh_force(&mut self) {
        self.cached = self.decompose(&self.z, &self.zd, Trig::of(self.z.as_slice()));
        self.trig_age = 0;
        self.f_n = self.cached.map(|a| a.at(self.tau_n_m).1).unwrap_or(0.0);
    }

    /// Place the arm on the surface: `θ1` given, `θ̇1` given with `θ̇2` and `q̇ = 0` consistent
    /// with the constraint, and `θ2`, `q` in static equilibrium under a pressing force
    /// `f_static_n` (for the `paper` model the force does not reach the beam, so `q = 0`).
    /// Returns the joint torques that hold that equilibrium, N·m.
    pub fn place_on_surface(
        &mut self,
        theta1_rad: f64,
        dtheta1_rad_per_s: f64,
        f_static_n: f64,
    ) -> Result<[f64; 2], PlantError> {
        let theta2 = self
            .geometry
            .psi(theta1_rad)
            .ok_or(PlantError::Unreachable { theta1_rad })?;
        let mut z = SVector::<f64, N>::zeros();
        z[0] = theta1_rad;
        z[1] = theta2;
        // Target Ω: 0 for a rigid surface, the static penetration f/k for a compliant wall.
        let target = match self.contact {
            ContactModel::Compliant {
                stiffness_n_per_m, ..
            } => f_static_n / stiffness_n_per_m,
            _ => 0.0,
        };
        let zero = SVector::<f64, N>::zeros();
        for _ in 0..100 {
            if self.geometry.force_model == ForceModel::Physical && f_static_n != 0.0 {
                // K·q = −f·∂Ω/∂q: the modal rows of the static balance.
                let c = self.geometry.eval(&z, &zero);
                for k in 2..N {
                    z[k] = -f_static_n * c.grad[k] / self.stiffness[k];
                }
            }
            let c = self.geometry.eval(&z, &zero);
            let step = (c.omega_m - target) / c.grad[1];
            z[1] -= step;
            if step.abs() < 1e-15 && (c.omega_m - target).abs() < 1e-14 {
                break;
            }
        }
        let c = self.geometry.eval(&z, &zero);
        if (c.omega_m - target).abs() > 1e-12 || !z.iter().all(|x| x.is_finite()) {
            return Err(PlantError::NoEquilibrium);
        }
        let mut zd = SVector::<f64, N>::zeros();
        zd[0] = dtheta1_rad_per_s;
        zd[1] = -c.grad[0] * dtheta1_rad_per_s / c.grad[1];
        // the torque that held the equilibrium before t = 0: the force reads f_static_n
        let hold = [f_static_n * c.grad[0], f_static_n * c.grad[1]];
        self.tau_n_m = hold;
        self.set_state(0.0, z.as_slice(), zd.as_slice());
        Ok(hold)
    }

    /// Generalised coordinates `z`.
    pub fn z(&self) -> &[f64] {
        self.z.as_slice()
    }

    /// Generalised velocities `ż`.
    pub fn zd(&self) -> &[f64] {
        self.zd.as_slice()
    }

    /// Kinetic plus elastic energy `T + V`, J.
    pub fn energy_j(&self) -> f64 {
        self.inertia.kinetic_energy_j(&self.z, &self.zd)
            + 0.5 * self.z.dot(&self.stiffness.component_mul(&self.z))
    }

    /// The mass matrix at an arbitrary `z` (N entries).
    pub fn mass_matrix_at(&self, z: &[f64]) -> SMatrix<f64, N, N> {
        self.inertia.mass_matrix(&SVector::from_column_slice(z))
    }

    /// The ground truth at the current state.
    pub fn truth(&self) -> Truth {
        let n = N - 2;
        let mut q = [0.0; 4];
        let mut dq = [0.0; 4];
        q[..n].copy_from_slice(&self.z.as_slice()[2..]);
        dq[..n].copy_from_slice(&self.zd.as_slice()[2..]);
        let w = q.iter().sum::<f64>();
        let t = match &self.cached {
            Some(a) => a.trig,
            None => Trig::of(self.z.as_slice()),
        };
        let (l1, l2) = (self.geometry.l1_m, self.geometry.l2_m);
        let tip = [
            l1 * t.c1 + l2 * t.cp - w * t.sp,
            l1 * t.s1 + l2 * t.sp + w * t.cp,
        ];
        let s = self.geometry.surface;
        let n_ea = s.a * t.cp + s.b * t.sp;
        let n_en = -s.a * t.sp + s.b * t.cp;
        let omega = self.geometry.eval_trig(&self.z, &self.zd, &t).omega_m;
        let energy = 0.5
            * self
                .zd
                .dot(&(self.inertia.mass_matrix_trig(&self.z, &t) * self.zd))
            + 0.5 * self.z.dot(&self.stiffness.component_mul(&self.z));
        Truth {
            t_s: self.t_s,
            n_modes: n,
            theta_rad: [self.z[0], self.z[1]],
            dtheta_rad_per_s: [self.zd[0], self.zd[1]],
            q_m: q,
            dq_m_per_s: dq,
            tip_deflection_m: w,
            tip_xy_m: tip,
            contact_force_n: self.f_n,
            // F = −f_n·(a, b); axial along −e_a, transverse along e_n.
            tip_force_axial_n: self.f_n * n_ea,
            tip_force_transverse_n: -self.f_n * n_en,
            constraint_m: omega,
            applied_torque_n_m: self.tau_n_m,
            energy_j: energy,
        }
    }
}
