//! The emulated arm as a [`Drive`]: the plant model (`crates/plant`) behind the same hardware
//! interface a real motor driver implements. This adapter is the only place where the rig
//! knows it is emulated (copper-rs's rule: simulator code sits in an adapter).
//!
//! Emulation of a cycle: the drive's clock is `clock_nanosleep` on the host's absolute
//! deadlines; [`Drive::write`] integrates the arm over the wall-clock time that really passed
//! since the previous cycle under the chosen torque (the offline simulator's zero-order hold:
//! the command answering sample `k−1` acts over `[t_{k−1}, t_k]`), and [`Drive::hold`]
//! freezes the state as brakes would (the arm stays at its initial pose until activation).
#![deny(missing_docs)]

pub mod process;

use flexhil_driver::{CommandOutcome, Drive, Fault, GroundTruthSample, Measurement};
use flexhil_plant::{Arm, PlantError, Truth};
use flexhil_scenario::model_wire::ground_truth_sample;

/// The emulated arm and its drives.
pub struct EmulatedArm {
    arm: Arm,
    prev_wake_ns: Option<u64>,
    wake_ns: u64,
    /// Length of the interval integrated by the last cycle, s (0 when held).
    last_dt_s: f64,
    /// The last cycle held the arm (torque off).
    held: bool,
    /// A fault injected by a test bench (`--test-faults`), until reset.
    injected: Option<Fault>,
    truth: Truth,
    /// The run's t of the cycle under way, s (the host's `CycleContext::t_s`).
    cycle_t_s: f64,
    /// The run's t of the cycle whose step met the plant's numerical fault, s.
    fault_t_s: Option<f64>,
}

impl EmulatedArm {
    /// The scenario's arm in its initial state.
    pub fn from_scenario(s: &flexhil_scenario::config::Scenario) -> Result<Self, PlantError> {
        let (arm, _) = flexhil_scenario::arm::build_arm(s)?;
        Ok(Self::new(arm))
    }

    /// An emulator of `arm`.
    pub fn new(arm: Arm) -> Self {
        let truth = arm.truth();
        EmulatedArm {
            arm,
            prev_wake_ns: None,
            wake_ns: 0,
            last_dt_s: 0.0,
            held: true,
            injected: None,
            truth,
            cycle_t_s: 0.0,
            fault_t_s: None,
        }
    }

    /// Mark a cycle at `wake_ns` without sleeping (tests drive the clock themselves).
    pub fn set_wake_ns(&mut self, wake_ns: u64) {
        self.prev_wake_ns = Some(self.wake_ns).filter(|_| self.wake_ns != 0);
        self.wake_ns = wake_ns;
    }

    /// The plant's first numerical fault (its state non-finite, or out of its model's range),
    /// with its time, s: the drive faulted there (torque off, the arm held).
    pub fn fault(&self) -> Option<(f64, flexhil_plant::PlantFault)> {
        self.arm.plant.fault()
    }

    /// The run's t (as the samples' `t_s`) of the cycle the plant's numerical fault came in,
    /// s: the plant's own time stands still while the arm is held, the run's does not.
    pub fn fault_run_t_s(&self) -> Option<f64> {
        self.fault_t_s
    }

    fn dt_s(&self) -> f64 {
        self.prev_wake_ns
            .map_or(0.0, |p| self.wake_ns.saturating_sub(p) as f64 * 1e-9)
    }
}

impl Drive for EmulatedArm {
    // building the arm is where the emulator can fail; at run time it cannot
    type Error = std::convert::Infallible;
    const PUBLISHES_GROUND_TRUTH: bool = true;
    const SCENARIO_PLANT: bool = true;

    fn name(&self) -> &'static str {
        "plant-emulator"
    }

    #[inline]
    fn begin_cycle(&mut self, cycle: flexhil_driver::CycleContext) {
        self.cycle_t_s = cycle.t_s;
    }

    #[inline]
    fn wait_next_cycle(&mut self, deadline_ns: u64) -> u64 {
        flexhil_rt::sleep_until_ns(deadline_ns);
        let now = flexhil_rt::now_ns();
        self.set_wake_ns(now);
        now
    }

    fn activate(&mut self) -> Result<(), Self::Error> {
        Ok(())
    }

    #[inline]
    fn write(&mut self, tau_n_m: [f64; 2], _outcome: CommandOutcome) -> Result<(), Fault> {
        // an injected fault trips the drive before the torque acts: the interval is held
        if let Some(f) = self.injected {
            self.hold();
            return Err(f);
        }
        self.held = false;
        self.last_dt_s = self.dt_s();
        self.arm.step(self.last_dt_s, tau_n_m);
        if self.fault_t_s.is_none() && self.arm.plant.fault().is_some() {
            self.fault_t_s = Some(self.cycle_t_s);
        }
        Ok(())
    }

    #[inline]
    fn hold(&mut self) {
        // brakes: the state is frozen, time passes without physics
        self.last_dt_s = 0.0;
        self.held = true;
    }

    #[inline]
    fn read(&mut self) -> Result<Measurement, Fault> {
        self.truth = self.arm.truth();
        let m = self.arm.measure_truth(&self.truth);
        match self.injected {
            // the encoder is gone: no reading (the host publishes the last good one)
            Some(f) if f.code == flexhil_driver::FaultCode::Encoder => Err(f),
            _ => Ok(m),
        }
    }

    fn safe_stop(&mut self) {}

    /// The emulated fault clears (its cause is gone once injected).
    fn reset_fault(&mut self) -> Result<(), Fault> {
        self.injected = None;
        Ok(())
    }

    fn inject_fault(&mut self, fault: Fault) -> bool {
        self.injected = Some(fault);
        true
    }

    #[inline]
    fn ground_truth(&self) -> Option<GroundTruthSample> {
        let mut g = ground_truth_sample(&self.truth, self.last_dt_s);
        if self.held {
            // torque off: nothing acted over the interval
            g.applied_torque_n_m = [0.0; 2];
        }
        Some(g)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn held_cycles_freeze_the_arm_and_written_ones_move_it() {
        let mut e =
            EmulatedArm::from_scenario(&flexhil_scenario::config::Scenario::default()).unwrap();
        let m0 = e.read().unwrap();
        for k in 1..=10 {
            e.set_wake_ns(k * 1_000_000);
            e.hold();
            assert_eq!(
                e.read().unwrap().theta_rad,
                m0.theta_rad,
                "brakes hold the arm"
            );
        }
        e.set_wake_ns(11_000_000);
        e.write([1.0, 1.0], CommandOutcome::Applied).unwrap();
        assert_ne!(e.read().unwrap().theta_rad, m0.theta_rad);
        assert!((e.ground_truth().unwrap().dt_s - 1e-3).abs() < 1e-12);
        assert_eq!(e.ground_truth().unwrap().applied_torque_n_m, [1.0, 1.0]);
    }

    #[test]
    fn an_injected_encoder_fault_stops_the_torque_until_reset() {
        use flexhil_driver::FaultCode;
        let mut e =
            EmulatedArm::from_scenario(&flexhil_scenario::config::Scenario::default()).unwrap();
        e.set_wake_ns(1_000_000);
        e.write([1.0, 1.0], CommandOutcome::Applied).unwrap();
        let before = e.read().unwrap();
        let f = Fault::new(FaultCode::Encoder);
        assert!(e.inject_fault(f));
        e.set_wake_ns(2_000_000);
        assert_eq!(e.write([1.0, 1.0], CommandOutcome::Applied), Err(f));
        assert_eq!(e.read(), Err(f), "no encoder, no reading");
        let g = e.ground_truth().unwrap();
        assert_eq!(
            g.applied_torque_n_m, [0.0; 2],
            "torque off on the fault cycle"
        );
        assert_eq!(g.theta_rad, before.theta_rad, "the arm held");
        e.reset_fault().unwrap();
        e.set_wake_ns(3_000_000);
        e.write([1.0, 1.0], CommandOutcome::Applied).unwrap();
        assert!(e.read().is_ok());
    }
}
