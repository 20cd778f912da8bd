//! The drive's lifecycle, cycle by cycle: pure logic, no clock, no IPC, no allocation.
//!
//! ```text
//!   Inactive ──(activation_ticks consecutive on-time commands)──▶ Active
//!      ▲  │                                                        │
//!      │  └──────────── a fault of the drive (read, write) ────────┴──▶ Fault (stays)
//!      └───────────────────── an explicit reset request ◀──────────────────┘
//! ```
//!
//! A fault takes the torque off at once and is left only by a reset request (never by itself);
//! the drive is then inactive and needs a new activation (`activation_ticks` on-time commands)
//! to take torque again. CiA 402: inactive is "switch on disabled", "ready to switch on" and
//! "switched on"; active is "operation enabled"; fault is "fault reaction active" (the fault
//! cycle) and "fault" (`docs/driver-contract.md`).
//!
//! While inactive the drive publishes samples with torque off and the arm held, and no
//! command is applied ([`CommandOutcome::NotApplied`]); a late or missing command there is no
//! deadline miss, it only restarts the count. Once active, each cycle's command goes through
//! the deadline gate ([`flexhil_core::deadline`]): applied when on time, else held, then the safe
//! action. The cycle that activates applies the command that activated it.

use flexhil_core::deadline::{CommandGate, DeadlinePolicy};
use flexhil_core::signals::{CommandOutcome, DriveState, Fault};

/// What to do this cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plan {
    /// The state during the cycle.
    pub state: DriveState,
    /// What becomes of the command.
    pub outcome: CommandOutcome,
    /// The torque to write (meaningful when `state` is active), N·m.
    pub tau_n_m: [f64; 2],
    /// This cycle activates the drive.
    pub activated: bool,
    /// A deadline miss (active only).
    pub miss: bool,
    /// The safe action engages this cycle.
    pub safe_engaged: bool,
    /// Commands are on time again after the safe action.
    pub recovered: bool,
}

/// The lifecycle's state across cycles.
#[derive(Debug, Clone)]
pub struct Lifecycle {
    state: DriveState,
    gate: CommandGate,
    activation_ticks: u32,
    consecutive_on_time: u32,
    safe: bool,
    fault: Option<Fault>,
    activations: u64,
}

impl Lifecycle {
    /// Inactive, waiting for `activation_ticks` (at least 1) consecutive on-time commands.
    ///
    /// Once active, a missing command is a deadline miss: the last one is held for
    /// `hold_ticks` cycles, then the safe action (zero torque) takes over until commands are
    /// on time again.
    ///
    /// ```
    /// use flexhil_core::deadline::{DeadlinePolicy, SafeAction};
    /// use flexhil_driver::lifecycle::Lifecycle;
    /// use flexhil_driver::{CommandOutcome, DriveState};
    ///
    /// let policy = DeadlinePolicy { hold_ticks: 2, safe_action: SafeAction::ZeroTorque };
    /// let mut life = Lifecycle::new(policy, 3);
    /// let cmd = Some([1.5, -0.5]);
    /// for _ in 0..2 {
    ///     assert_eq!(life.tick(cmd).outcome, CommandOutcome::NotApplied);
    /// }
    /// let p = life.tick(cmd);
    /// assert!(p.activated && p.state == DriveState::Active);
    /// assert_eq!((p.outcome, p.tau_n_m), (CommandOutcome::Applied, [1.5, -0.5]));
    ///
    /// let silent: Vec<_> = (0..3).map(|_| life.tick(None)).collect();
    /// assert_eq!(silent[0].outcome, CommandOutcome::Held);
    /// assert_eq!(silent[1].tau_n_m, [1.5, -0.5], "held for hold_ticks cycles");
    /// assert_eq!((silent[2].outcome, silent[2].tau_n_m), (CommandOutcome::SafeAction, [0.0; 2]));
    /// assert!(silent[2].safe_engaged && life.in_safe_action());
    /// assert!(life.tick(cmd).recovered);
    /// assert_eq!((life.misses(), life.safe_engagements()), (3, 1));
    /// ```
    pub fn new(policy: DeadlinePolicy, activation_ticks: u32) -> Self {
        Lifecycle {
            state: DriveState::Inactive,
            gate: CommandGate::new(policy),
            activation_ticks: activation_ticks.max(1),
            consecutive_on_time: 0,
            safe: false,
            fault: None,
            activations: 0,
        }
    }

    /// The current state.
    pub fn state(&self) -> DriveState {
        self.state
    }

    /// Plan one cycle: `on_time` is the torque of the valid command answering the last
    /// published sample, if one arrived in time.
    #[inline]
    pub fn tick(&mut self, on_time: Option<[f64; 2]>) -> Plan {
        let mut p = Plan {
            state: self.state,
            outcome: CommandOutcome::NotApplied,
            tau_n_m: [0.0; 2],
            activated: false,
            miss: false,
            safe_engaged: false,
            recovered: false,
        };
        match self.state {
            DriveState::Fault => p,
            DriveState::Inactive => {
                self.consecutive_on_time = match on_time {
                    Some(_) => self.consecutive_on_time.saturating_add(1),
                    None => 0,
                };
                if self.consecutive_on_time >= self.activation_ticks {
                    self.state = DriveState::Active;
                    self.activations += 1;
                    let d = self.gate.decide(on_time);
                    p.state = DriveState::Active;
                    p.outcome = CommandOutcome::Applied;
                    p.tau_n_m = d.tau_n_m;
                    p.activated = true;
                }
                p
            }
            DriveState::Active => {
                let d = self.gate.decide(on_time);
                p.tau_n_m = d.tau_n_m;
                p.miss = !d.on_time;
                p.outcome = if d.on_time {
                    CommandOutcome::Applied
                } else if d.held {
                    CommandOutcome::Held
                } else {
                    CommandOutcome::SafeAction
                };
                p.safe_engaged = d.safe && !self.safe;
                p.recovered = self.safe && !d.safe;
                self.safe = d.safe;
                p
            }
        }
    }

    /// Active with the safe action engaged (the bound controller silent past the hold).
    pub fn in_safe_action(&self) -> bool {
        self.state == DriveState::Active && self.safe
    }

    /// A fault: torque off until a reset (the host calls the drive's safe stop). A second
    /// fault while in fault keeps the first one's code.
    pub fn fault(&mut self, f: Fault) {
        if self.state != DriveState::Fault {
            self.fault = Some(f);
        }
        self.state = DriveState::Fault;
        self.safe = false;
    }

    /// The fault the drive is in, if it is.
    pub fn current_fault(&self) -> Option<Fault> {
        self.fault.filter(|_| self.state == DriveState::Fault)
    }

    /// Leave the fault after an explicit reset: inactive, the activation count from zero, the
    /// deadline gate as new (zero torque until the next command). `false` (nothing done)
    /// when not in fault.
    ///
    /// ```
    /// use flexhil_core::deadline::DeadlinePolicy;
    /// use flexhil_driver::lifecycle::Lifecycle;
    /// use flexhil_driver::{DriveState, Fault, FaultCode};
    ///
    /// let mut life = Lifecycle::new(DeadlinePolicy::default(), 1);
    /// assert!(life.tick(Some([1.0; 2])).activated);
    /// life.fault(Fault::new(FaultCode::Encoder));
    /// assert_eq!(life.tick(Some([1.0; 2])).state, DriveState::Fault, "never left by itself");
    /// assert_eq!(life.current_fault(), Some(Fault::new(FaultCode::Encoder)));
    ///
    /// assert!(life.reset());
    /// assert_eq!((life.state(), life.current_fault()), (DriveState::Inactive, None));
    /// assert!(!life.reset(), "nothing to reset");
    /// assert!(life.tick(Some([2.0; 2])).activated, "a new activation");
    /// assert_eq!(life.activations(), 2);
    /// ```
    pub fn reset(&mut self) -> bool {
        if self.state != DriveState::Fault {
            return false;
        }
        self.state = DriveState::Inactive;
        self.fault = None;
        self.consecutive_on_time = 0;
        self.safe = false;
        self.gate.reset();
        true
    }

    /// Activations so far (the first, and one per re-activation after a reset).
    pub fn activations(&self) -> u64 {
        self.activations
    }

    /// Deadline misses while active.
    pub fn misses(&self) -> u64 {
        self.gate.misses()
    }

    /// Safe-action engagements.
    pub fn safe_engagements(&self) -> u64 {
        self.gate.safe_engagements()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lc() -> Lifecycle {
        Lifecycle::new(DeadlinePolicy::default(), 3)
    }

    #[test]
    fn activates_only_after_consecutive_on_time_commands() {
        let mut l = lc();
        let c = Some([1.0, 2.0]);
        for on in [c, c, None, c, c] {
            let p = l.tick(on);
            assert_eq!(p.state, DriveState::Inactive);
            assert_eq!(p.outcome, CommandOutcome::NotApplied);
            assert!(!p.miss, "an inactive drive has no deadlines");
        }
        let p = l.tick(c);
        assert!(p.activated && p.state == DriveState::Active);
        assert_eq!(p.outcome, CommandOutcome::Applied);
        assert_eq!(p.tau_n_m, [1.0, 2.0], "the activating command is applied");
        assert_eq!(l.misses(), 0);
    }

    #[test]
    fn an_active_drive_holds_then_makes_safe_then_recovers() {
        let mut l = lc();
        for _ in 0..3 {
            l.tick(Some([1.0, 1.0]));
        }
        let outcomes: Vec<_> = (0..5).map(|_| l.tick(None)).collect();
        assert!(outcomes[..3]
            .iter()
            .all(|p| p.outcome == CommandOutcome::Held && p.tau_n_m == [1.0, 1.0] && p.miss));
        assert_eq!(outcomes[3].outcome, CommandOutcome::SafeAction);
        assert!(outcomes[3].safe_engaged && !outcomes[4].safe_engaged);
        assert_eq!(outcomes[3].tau_n_m, [0.0; 2]);
        let p = l.tick(Some([2.0, 2.0]));
        assert!(p.recovered && p.outcome == CommandOutcome::Applied);
        assert_eq!((l.misses(), l.safe_engagements()), (5, 1));
    }

    #[test]
    fn a_fault_stays_until_a_reset_and_then_needs_a_new_activation() {
        use flexhil_core::signals::FaultCode;
        let mut l = lc();
        for _ in 0..3 {
            l.tick(Some([1.0, 1.0]));
        }
        assert!(!l.reset(), "a reset without a fault does nothing");
        assert_eq!(l.state(), DriveState::Active);
        l.fault(Fault::new(FaultCode::Encoder));
        l.fault(Fault::new(FaultCode::BusLost));
        assert_eq!(l.current_fault(), Some(Fault::new(FaultCode::Encoder)));
        for _ in 0..10 {
            let p = l.tick(Some([1.0, 1.0]));
            assert_eq!(p.state, DriveState::Fault, "never leaves by itself");
            assert_eq!(p.outcome, CommandOutcome::NotApplied);
        }
        assert!(l.reset());
        assert_eq!((l.state(), l.current_fault()), (DriveState::Inactive, None));
        // a new activation: activation_ticks (3) on-time commands again
        for _ in 0..2 {
            let p = l.tick(Some([2.0, 2.0]));
            assert_eq!(
                (p.state, p.outcome),
                (DriveState::Inactive, CommandOutcome::NotApplied)
            );
        }
        let p = l.tick(Some([2.0, 2.0]));
        assert!(p.activated && p.outcome == CommandOutcome::Applied);
        assert_eq!(l.activations(), 2);
        // the gate starts anew: a miss holds the new command, not the one before the fault
        let p = l.tick(None);
        assert_eq!((p.outcome, p.tau_n_m), (CommandOutcome::Held, [2.0, 2.0]));
    }
}
