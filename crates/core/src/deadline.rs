//! The plant side's deadline policy (`docs/architecture.md`, "Fault policy").
//!
//! At tick `k+1` the command answering sensor sample `k` must be there: then it is applied.
//! Otherwise the tick is a deadline miss: the last good command is held for at most
//! `hold_ticks` ticks, after which the safe action (zero torque by default) is applied and
//! flagged, until a command is on time again. Pure logic: no clock, no IPC, no allocation.
#![deny(missing_docs)]

use serde::{Deserialize, Serialize};

/// What to do once a late command has been held too long.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum SafeAction {
    /// Zero torque on both joints.
    #[default]
    ZeroTorque,
    /// Keep holding the last good command.
    HoldLast,
}

/// Settings of the policy.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DeadlinePolicy {
    /// Ticks a late command's predecessor is held before the safe action.
    pub hold_ticks: u32,
    /// The safe action.
    pub safe_action: SafeAction,
}

impl Default for DeadlinePolicy {
    fn default() -> Self {
        DeadlinePolicy {
            hold_ticks: 3,
            safe_action: SafeAction::ZeroTorque,
        }
    }
}

/// What the policy decided for one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decision {
    /// The torque to apply, N·m.
    pub tau_n_m: [f64; 2],
    /// The command for the last sample arrived in time.
    pub on_time: bool,
    /// The torque is a held (stale) command.
    pub held: bool,
    /// The safe action is engaged.
    pub safe: bool,
}

/// The policy's state across ticks.
#[derive(Debug, Clone)]
pub struct CommandGate {
    policy: DeadlinePolicy,
    last_good: [f64; 2],
    late_ticks: u32,
    misses: u64,
    safe_engagements: u64,
}

impl CommandGate {
    /// A gate with the policy; zero torque until the first command.
    pub fn new(policy: DeadlinePolicy) -> Self {
        CommandGate {
            policy,
            last_good: [0.0; 2],
            late_ticks: 0,
            misses: 0,
            safe_engagements: 0,
        }
    }

    /// Decide tick `k+1` of an active drive: `on_time` is the torque of the valid command that
    /// answers sample `k` (the caller has already refused commands for other samples and
    /// non-finite ones), `None` when there is none.
    #[inline]
    pub fn decide(&mut self, on_time: Option<[f64; 2]>) -> Decision {
        if let Some(tau) = on_time {
            self.last_good = tau;
            self.late_ticks = 0;
            return Decision {
                tau_n_m: tau,
                on_time: true,
                held: false,
                safe: false,
            };
        }
        self.misses += 1;
        self.late_ticks = self.late_ticks.saturating_add(1);
        if self.late_ticks <= self.policy.hold_ticks {
            return Decision {
                tau_n_m: self.last_good,
                on_time: false,
                held: true,
                safe: false,
            };
        }
        if self.late_ticks == self.policy.hold_ticks.saturating_add(1) {
            self.safe_engagements += 1;
        }
        let tau = match self.policy.safe_action {
            SafeAction::ZeroTorque => [0.0; 2],
            SafeAction::HoldLast => self.last_good,
        };
        Decision {
            tau_n_m: tau,
            on_time: false,
            held: false,
            safe: true,
        }
    }

    /// As new for a new activation (after a fault reset): zero torque until the next command,
    /// no miss pending; the counters are kept.
    pub fn reset(&mut self) {
        self.last_good = [0.0; 2];
        self.late_ticks = 0;
    }

    /// Deadline misses so far.
    pub fn misses(&self) -> u64 {
        self.misses
    }

    /// Times the safe action was engaged.
    pub fn safe_engagements(&self) -> u64 {
        self.safe_engagements
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn on_time_commands_pass_late_ones_are_held_then_made_safe() {
        let mut g = CommandGate::new(DeadlinePolicy::default());
        let d = g.decide(Some([1.0, 2.0]));
        assert!(d.on_time && d.tau_n_m == [1.0, 2.0]);
        // nothing on time: held 3 ticks, then the safe action
        for k in 1..=3 {
            let d = g.decide(None);
            assert!(
                d.held && !d.safe && d.tau_n_m == [1.0, 2.0],
                "tick {k}: {d:?}"
            );
        }
        let d = g.decide(None);
        assert!(d.safe && d.tau_n_m == [0.0; 2]);
        assert_eq!(g.safe_engagements(), 1);
        let d = g.decide(None);
        assert!(d.safe);
        assert_eq!(g.safe_engagements(), 1, "one engagement per episode");
        let d = g.decide(Some([3.0, 3.0]));
        assert!(d.on_time && !d.safe && d.tau_n_m == [3.0, 3.0]);
        assert_eq!(g.misses(), 5);
    }

    #[test]
    fn hold_last_keeps_the_last_good_command() {
        let mut g = CommandGate::new(DeadlinePolicy {
            hold_ticks: 0,
            safe_action: SafeAction::HoldLast,
        });
        g.decide(Some([4.0, -4.0]));
        let d = g.decide(None);
        assert!(d.safe && d.tau_n_m == [4.0, -4.0]);
    }
}
