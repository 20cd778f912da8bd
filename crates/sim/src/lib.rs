//! The offline simulator: plant and controller in lockstep at the control period, in one
//! process, deterministic and as fast as the machine allows.
//!
//! Tick `k` at `t_k = k·T`: the sensors are read (the force as it was at the end of the last
//! interval, before the new torque), the controller computes `τ_k`, the row `(t_k, state, τ_k)`
//! is recorded, and the plant advances by `T` under `τ_k`. A row's torque is the one applied
//! from its time until the next row's.
#![deny(missing_docs)]

pub mod columns;
pub mod compare;
pub mod offline;
pub mod run_folder;
pub mod speed;
mod trace;

pub use flexhil_scenario::figures::{Figures, Limit, LimitExceeded, Metrics};
pub use trace::CsvTrace;

use flexhil_control::{AnyController, Controller, Telemetry};
use flexhil_core::signals::Measurement;
use flexhil_plant::{Arm, PlantError, Truth};
use flexhil_scenario::config::Scenario;
use std::time::{Duration, Instant};

/// Why a simulation could not start.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The plant could not be built or placed.
    #[error("plant: {0}")]
    Plant(#[from] PlantError),
}

/// One control tick.
#[derive(Debug, Clone, Copy)]
pub struct Row {
    /// The ground truth at the tick.
    pub truth: Truth,
    /// What the controller saw.
    pub measurement: Measurement,
    /// The torque commanded for the coming interval, N·m (before saturation).
    pub tau_n_m: [f64; 2],
    /// The torque the plant applied over the coming interval, N·m (after saturation).
    pub applied_tau_n_m: [f64; 2],
    /// The controller's internals at this tick.
    pub telemetry: Telemetry,
}

/// The plant, its controller and the clock.
pub struct Simulation {
    /// The emulated arm.
    pub arm: Arm,
    /// The controller.
    pub controller: AnyController,
    period_s: f64,
    ticks: u64,
    /// The scenario's figures of merit before the first row, copied for each measured run.
    metrics: Metrics,
    /// Live parameter changes to make (`flexhil sim --set-at`), in tick order, and how many
    /// are made.
    changes: Vec<LiveChange>,
    changed: usize,
}

/// A live parameter change of an offline run: set `code` (`flexhil_wire::parameter`) to
/// `value` before the controller answers tick `tick`'s measurement, as the HIL controller
/// applies a viewer's change before it answers its next sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LiveChange {
    /// The tick (`t = tick·T`).
    pub tick: u64,
    /// The parameter.
    pub code: u32,
    /// Its new value.
    pub value: f64,
}

/// A finished offline run: what the simulator saw and the figures of merit of its ground truth.
#[derive(Debug, Clone)]
pub struct Measured {
    /// The simulator's summary.
    pub summary: Summary,
    /// The figures of merit, taken from `figures.from_s` on.
    pub figures: Figures,
}

/// The offline loop every offline caller shares: build the scenario's plant and controller, run
/// it for `duration_s` and collect its figures of merit. Callers that need the simulation
/// itself (to load weights first, to see every row) use [`Simulation::new`] and
/// [`Simulation::run_measured`].
pub fn measure(s: &Scenario, duration_s: f64) -> Result<Measured, SimError> {
    Ok(Simulation::new(s)?.run_measured(duration_s, |_, _| {}))
}

/// Figures of a finished run.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Summary {
    /// Simulated time, s.
    pub duration_s: f64,
    /// Control ticks.
    pub ticks: u64,
    /// Wall-clock time, s.
    pub wall_s: f64,
    /// Largest `|Ω|` of the held point, m.
    pub max_abs_constraint_m: f64,
    /// Smallest and largest `f_n`, N.
    pub contact_force_range_n: [f64; 2],
    /// Largest `|w_E|`, m.
    pub max_abs_tip_deflection_m: f64,
    /// Energy at the end, J.
    pub final_energy_j: f64,
    /// When the plant first flagged `NUMERICAL_FAULT` (its state went non-finite, or left the
    /// model's range: tip deflection, constraint drift, wall penetration): the run stopped
    /// there and is not to be trusted.
    pub numerical_fault_at_s: Option<f64>,
    /// Why, in words.
    #[serde(default)]
    pub numerical_fault: Option<String>,
}

impl Summary {
    /// Simulated seconds per wall second.
    pub fn real_time_factor(&self) -> f64 {
        self.duration_s / self.wall_s.max(1e-12)
    }
}

impl std::fmt::Display for Summary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(f, "duration        {:.3} s simulated", self.duration_s)?;
        writeln!(f, "ticks           {}", self.ticks)?;
        writeln!(f, "wall time       {:.3} s", self.wall_s)?;
        writeln!(f, "real-time x     {:.0}", self.real_time_factor())?;
        writeln!(f, "max |Omega|     {:.3e} m", self.max_abs_constraint_m)?;
        writeln!(
            f,
            "f_n range       [{:.4}, {:.4}] N",
            self.contact_force_range_n[0], self.contact_force_range_n[1]
        )?;
        writeln!(f, "max |w_E|       {:.4e} m", self.max_abs_tip_deflection_m)?;
        write!(f, "final energy    {:.6e} J", self.final_energy_j)?;
        if let Some(t) = self.numerical_fault_at_s {
            let why = self.numerical_fault.as_deref().unwrap_or("numerical fault");
            write!(
                f,
                "\nNUMERICAL FAULT at t = {t:.4} s: {why}; the run stopped there"
            )?;
        }
        Ok(())
    }
}

impl Simulation {
    /// Build and place the plant and its controller as the scenario says.
    pub fn new(s: &Scenario) -> Result<Self, SimError> {
        let (arm, hold) = flexhil_scenario::arm::build_arm(s)?;
        let pose = arm.truth().theta_rad;
        Ok(Simulation {
            controller: flexhil_assembly::controller(s, Some(pose), hold),
            arm,
            period_s: s.timing.control_period_s,
            ticks: 0,
            metrics: Metrics::new(s),
            changes: Vec::new(),
            changed: 0,
        })
    }

    /// Make `changes` as the run goes (sorted by tick here); ticks already run are past.
    pub fn schedule(&mut self, mut changes: Vec<LiveChange>) {
        changes.sort_by_key(|c| c.tick);
        self.changes = changes;
        self.changed = 0;
    }

    /// One control tick; returns its row. No allocation.
    #[inline]
    pub fn tick(&mut self) -> Row {
        let truth = self.arm.truth();
        let measurement = self.arm.measure_truth(&truth);
        while let Some(c) = self
            .changes
            .get(self.changed)
            .filter(|c| c.tick <= self.ticks)
        {
            self.controller.set_parameter(c.code, c.value);
            self.changed += 1;
        }
        let cmd = self.controller.step(&measurement);
        self.arm.step(self.period_s, cmd.tau_n_m);
        self.ticks += 1;
        // t = k·T, not a running sum
        self.arm.plant.set_time_s(self.ticks as f64 * self.period_s);
        Row {
            truth,
            measurement,
            tau_n_m: cmd.tau_n_m,
            applied_tau_n_m: self.arm.plant.applied_torque_n_m(),
            telemetry: self.controller.telemetry(),
        }
    }

    /// Run for `duration_s` as [`Simulation::run`] does, the figures of merit accumulated from
    /// each row's ground truth; `on_row` sees the row and the figures so far.
    pub fn run_measured(
        &mut self,
        duration_s: f64,
        mut on_row: impl FnMut(&Row, &Metrics),
    ) -> Measured {
        let mut metrics = self.metrics.clone();
        // the figures judge against a change from the tick after it (the first state its
        // command drove), as the HIL recorder's do
        let changes = self.changes.clone();
        let (mut row, mut taken) = (self.ticks, 0);
        let summary = self.run(duration_s, |r| {
            metrics.add(&r.truth);
            while let Some(c) = changes.get(taken).filter(|c| c.tick <= row) {
                metrics.set_parameter(c.code, c.value);
                taken += 1;
            }
            row += 1;
            on_row(r, &metrics);
        });
        Measured {
            summary,
            figures: metrics.figures(),
        }
    }

    /// Run for `duration_s` (rounded to whole ticks), handing every row to `on_row`.
    pub fn run(&mut self, duration_s: f64, mut on_row: impl FnMut(&Row)) -> Summary {
        let n = (duration_s / self.period_s).round().max(0.0) as u64;
        let start = Instant::now();
        let mut max_om: f64 = 0.0;
        let mut f_rng = [f64::INFINITY, f64::NEG_INFINITY];
        let mut max_w: f64 = 0.0;
        let mut fault_at = None;
        let mut ticks = 0;
        for _ in 0..n {
            let r = self.tick();
            ticks += 1;
            max_om = max_om.max(r.truth.constraint_m.abs());
            f_rng[0] = f_rng[0].min(r.truth.contact_force_n);
            f_rng[1] = f_rng[1].max(r.truth.contact_force_n);
            max_w = max_w.max(r.truth.tip_deflection_m.abs());
            on_row(&r);
            if self.arm.status() & flexhil_core::signals::status::NUMERICAL_FAULT != 0 {
                // the model no longer describes the arm: nothing after this is physics
                fault_at = Some(self.arm.plant.fault().map_or(r.truth.t_s, |f| f.0));
                break;
            }
        }
        let wall = start.elapsed().max(Duration::from_nanos(1));
        Summary {
            duration_s: ticks as f64 * self.period_s,
            ticks,
            wall_s: wall.as_secs_f64(),
            max_abs_constraint_m: max_om,
            contact_force_range_n: f_rng,
            max_abs_tip_deflection_m: max_w,
            final_energy_j: self.arm.plant.energy_j(),
            numerical_fault_at_s: fault_at,
            numerical_fault: fault_at
                .and(self.arm.plant.fault())
                .map(|(_, f)| f.to_string()),
        }
    }
}
