//! The host's guards on what a drive hands it, every cycle, whatever the drive's language:
//! the wake `wait_next_cycle` returns is checked against the clock, each measurement
//! against the contract's bounds and status bits, and the drive's share of the cycle
//! against the period. A violation is never published as good: a bad wake is replaced by
//! the clock's, an implausible reading is an encoder fault (the last good measurement is
//! published), undefined status bits are masked off. Each is counted on the real-time path
//! (no allocation, no I/O) and named with its cycle and values in the driver's log at the
//! end ([`Guards::lines`]).

use flexhil_core::signals::{status, Measurement};

/// The status bits a drive may set itself: non-finite torque replaced (its own guard),
/// torque saturated, contact pulling. The numerical fault (bit 3) only a drive of the
/// scenario's plant (an emulator) may set; bits 4–6 are the host's.
pub const DRIVE_BITS: u32 =
    status::NON_FINITE_TORQUE | status::TORQUE_SATURATED | status::CONTACT_PULLING;

/// One kind of violation: how often, and the first (sample, its wake stamp, and what was
/// seen).
#[derive(Debug, Clone, Copy, Default)]
struct Seen<T: Copy> {
    n: u64,
    first: Option<(u64, u64, T)>,
}

impl<T: Copy> Seen<T> {
    #[inline]
    fn note(&mut self, seq: u64, wake_ns: u64, what: T) {
        self.n += 1;
        self.first.get_or_insert((seq, wake_ns, what));
    }
}

/// What the guards saw in a run.
#[derive(Debug, Clone, Default)]
pub(crate) struct Guards {
    /// A wake before its deadline, before the previous wake, or after the clock's now:
    /// (reported, deadline, now).
    wake: Seen<(u64, u64, u64)>,
    /// A reading outside the contract's bounds (non-finite or implausible).
    reading: Seen<Measurement>,
    /// Status bits a drive may not set: the bits.
    bits: Seen<u32>,
    /// The drive's write and read together longer than a period: ns.
    overrun: Seen<u64>,
    /// Each callback alone longer than a period: ns, by [`Callback`].
    call: [Seen<u64>; Callback::ALL.len()],
}

/// A drive's callback, as the host times it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Callback {
    Write,
    Hold,
    Read,
    Activate,
    ResetFault,
    InjectFault,
}

impl Callback {
    pub(crate) const ALL: [Callback; 6] = [
        Callback::Write,
        Callback::Hold,
        Callback::Read,
        Callback::Activate,
        Callback::ResetFault,
        Callback::InjectFault,
    ];

    /// Its name in the contract.
    fn name(self) -> &'static str {
        match self {
            Callback::Write => "write",
            Callback::Hold => "hold",
            Callback::Read => "read",
            Callback::Activate => "activate",
            Callback::ResetFault => "reset_fault",
            Callback::InjectFault => "inject_fault",
        }
    }
}

impl Guards {
    /// The wake to use for the cycle due at `deadline_ns`, given what the drive returned:
    /// a wake in the future, before the deadline or before `prev_wake` is not a wake (a
    /// drive that returns at once would run its cycles back to back): the host sleeps to
    /// the deadline itself and stamps the clock's now.
    #[inline]
    pub(crate) fn wake(
        &mut self,
        seq: u64,
        deadline_ns: u64,
        reported: u64,
        prev: Option<u64>,
    ) -> u64 {
        let now = flexhil_rt::now_ns();
        let bad = reported > now || reported < deadline_ns || prev.is_some_and(|p| reported <= p);
        if !bad {
            return reported;
        }
        self.wake
            .note(seq, deadline_ns, (reported, deadline_ns, now));
        flexhil_rt::sleep_until_ns(deadline_ns);
        flexhil_rt::now_ns()
    }

    /// `Some` (the reading refused) when `m` is not plausible; else `m` with only the bits
    /// a drive may set (`emulator`: the numerical fault too).
    #[inline]
    pub(crate) fn reading(
        &mut self,
        (seq, wake_ns): (u64, u64),
        mut m: Measurement,
        emulator: bool,
    ) -> Result<Measurement, ()> {
        if !m.plausible() {
            self.reading.note(seq, wake_ns, m);
            return Err(());
        }
        let allowed = DRIVE_BITS | if emulator { status::NUMERICAL_FAULT } else { 0 };
        if m.status & !allowed != 0 {
            self.bits.note(seq, wake_ns, m.status & !allowed);
            m.status &= allowed;
        }
        Ok(m)
    }

    /// The drive's write (or hold) and read took `ns` of a `period_ns` cycle.
    #[inline]
    pub(crate) fn drive_time(&mut self, (seq, wake_ns): (u64, u64), ns: u64, period_ns: u64) {
        if ns > period_ns {
            self.overrun.note(seq, wake_ns, ns);
        }
    }

    /// One callback took `ns` of a `period_ns` cycle: past the period it is named.
    #[inline]
    pub(crate) fn call_time(
        &mut self,
        (seq, wake_ns): (u64, u64),
        which: Callback,
        ns: u64,
        period_ns: u64,
    ) {
        if ns > period_ns {
            self.call[which as usize].note(seq, wake_ns, ns);
        }
    }

    /// The driver log's lines, one per kind of violation seen; `t` names a wake stamp in the
    /// run's time (`t = 1.234 s`).
    pub(crate) fn lines(
        &self,
        name: &str,
        period_ns: u64,
        t: &dyn Fn(u64) -> String,
    ) -> Vec<String> {
        let mut out = Vec::new();
        if let Some((seq, w, (r, d, now))) = self.wake.first {
            out.push(format!(
                "error: {name}: wait_next_cycle returned a wake that is not one {} times \
                 (first on sample {seq}, {}: {r} ns, the deadline {d} ns, the clock {now} ns on \
                 CLOCK_MONOTONIC): it \
                 must return CLOCK_MONOTONIC at or after the deadline, after the previous \
                 wake; the host slept to the deadline itself",
                self.wake.n,
                t(w)
            ));
        }
        if let Some((seq, w, m)) = self.reading.first {
            out.push(format!(
                "error: {name}: read returned {} readings outside the contract's bounds (first \
                 on sample {seq}, {}: θ = {:?} rad, θ̇ = {:?} rad/s, w_E = {} m, F = {}, {} N): \
                 never published, each an encoder fault",
                self.reading.n,
                t(w),
                m.theta_rad,
                m.dtheta_rad_per_s,
                m.tip_deflection_m,
                m.tip_force_axial_n,
                m.tip_force_transverse_n
            ));
        }
        if let Some((seq, w, bits)) = self.bits.first {
            let named: Vec<String> = (0..32)
                .filter(|b| bits & (1 << b) != 0)
                .map(|b| b.to_string())
                .collect();
            out.push(format!(
                "error: {name}: read set status bits a drive may not set {} times (first on \
                 sample {seq}, {}: 0x{bits:x}, bits {}): masked off, never published; a drive \
                 sets bits 0-2 only (NON_FINITE_TORQUE, TORQUE_SATURATED, CONTACT_PULLING)",
                self.bits.n,
                t(w),
                named.join(", ")
            ));
        }
        if let Some((seq, w, ns)) = self.overrun.first {
            out.push(format!(
                "error: {name}: the drive's write and read overran the cycle {} times (first \
                 on sample {seq}, {}: {:.3} ms of a {:.3} ms period)",
                self.overrun.n,
                t(w),
                ns as f64 * 1e-6,
                period_ns as f64 * 1e-6
            ));
        }
        for c in Callback::ALL {
            if let Some((seq, w, ns)) = self.call[c as usize].first {
                out.push(format!(
                    "error: {name}: the drive's {} callback overran the cycle {} times (first \
                     on sample {seq}, {}: {:.3} ms of a {:.3} ms period): a callback must \
                     return within the cycle",
                    c.name(),
                    self.call[c as usize].n,
                    t(w),
                    ns as f64 * 1e-6,
                    period_ns as f64 * 1e-6
                ));
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A callback past the period is named alone, with its cycle and duration; one within it,
    /// or the others, are not.
    #[test]
    fn each_callback_that_overruns_the_cycle_is_named_with_its_cycle() {
        let mut g = Guards::default();
        let period = 1_000_000;
        g.call_time((3, 3_000_000), Callback::Write, 999_000, period);
        g.call_time((7, 7_000_000), Callback::Read, 1_500_000, period);
        g.call_time((9, 9_000_000), Callback::Read, 2_000_000, period);
        g.call_time((11, 11_000_000), Callback::ResetFault, 4_000_000, period);
        let t = |w: u64| format!("t = {:.3} s", w as f64 * 1e-9);
        let lines = g.lines("drive", period, &t);
        assert_eq!(lines.len(), 2, "{lines:?}");
        assert!(
            lines[0].contains(
                "read callback overran the cycle 2 times (first on sample 7, t = 0.007 s: 1.500 ms of a 1.000 ms period)"
            ),
            "{}",
            lines[0]
        );
        assert!(
            lines[1].contains("reset_fault callback overran the cycle 1 times"),
            "{}",
            lines[1]
        );
        assert!(!lines.iter().any(|l| l.contains("write callback")));
    }
}
