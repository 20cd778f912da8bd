"""The driver's cycle, step by step, with the names of the Rust host's (crates/driver/src/host.rs):
`Host.cycle` calls `time_wake`, `take_command`, `take_over`, `requests` (`reset_request`,
`injection`), `Lifecycle.tick`, `activate`, `measure` (`write_and_read`, `fault_cycle`,
`unkept_promise`) and `publish`, in the Rust host's order, so that the two read side by side.

No iceoryx2 here: the cycle reads its commands and requests from `ports` and hands it its
events and samples, and drives a `drive` with the Rust `Drive` trait's calls (`begin_cycle`,
`activate`, `write`, `hold`, `read`, `safe_stop`, `reset_fault`, `inject_fault`). So the same
table of cycles (crates/driver/tests/cycle_table.json) runs against it without shared memory
(drivers/python/test_cycle_table.py) as against the Rust host.

`defect` breaks it on purpose for the conformance checker's tests (flexhil_driver.py's
`--fault`): `skip-seq`, `ignore-withheld`, `fault-event-only`, `fault-inactive-code0`,
`self-reset-0.5`, `self-reset-1.5`; each is marked "broken on purpose" where it acts.
"""

import math

import flexhil_wire as w

C = w.CONST
INACTIVE, ACTIVE, FAULT = C["FLEXHIL_DRIVE_INACTIVE"], C["FLEXHIL_DRIVE_ACTIVE"], C["FLEXHIL_DRIVE_FAULT"]
NOT_APPLIED, APPLIED = C["FLEXHIL_COMMAND_NOT_APPLIED"], C["FLEXHIL_COMMAND_APPLIED"]
HELD, SAFE_ACTION = C["FLEXHIL_COMMAND_HELD"], C["FLEXHIL_COMMAND_SAFE_ACTION"]
ENCODER, OTHER = C["FLEXHIL_FAULT_ENCODER"], C["FLEXHIL_FAULT_OTHER"]
BIT_HELD, BIT_SAFE = C["FLEXHIL_STATUS_COMMAND_HELD"], C["FLEXHIL_STATUS_SAFE_ACTION"]
BIT_REFUSED = C["FLEXHIL_STATUS_COMMAND_REFUSED"]
RESET_REQUEST, INJECT_FAULT = C["FLEXHIL_EVENT_RESET_REQUEST"], C["FLEXHIL_EVENT_INJECT_FAULT"]
DESCRIBE_REQUEST = C["FLEXHIL_EVENT_DESCRIBE_REQUEST"]
SELF_RESET_S = {"self-reset-0.5": 0.5, "self-reset-1.5": 1.5}
# the status bits a drive may set itself (the host's guard masks off the others)
DRIVE_BITS = (
    C["FLEXHIL_STATUS_NON_FINITE_TORQUE"]
    | C["FLEXHIL_STATUS_TORQUE_SATURATED"]
    | C["FLEXHIL_STATUS_CONTACT_PULLING"]
)
# docs/driver-contract.md, "Plausible samples"
ANGLE_RAD, RATE_RAD_PER_S, DEFLECTION_M, FORCE_N = 1000.0, 1000.0, 10.0, 1e6


class Fault(tuple):
    """(code, detail): a FLEXHIL_FAULT_* and the drive's own error code (0: none)."""

    def __new__(cls, code, detail=0):
        return tuple.__new__(cls, (code, detail))

    code = property(lambda self: self[0])
    detail = property(lambda self: self[1])


def error_code(code):
    """The contract's CiA 402 error code of fault `code` (FLEXHIL_ERROR_CODE_*; 0 without one)."""
    names = {v: k[len("FLEXHIL_FAULT_"):] for k, v in C.items() if k.startswith("FLEXHIL_FAULT_")}
    return C.get("FLEXHIL_ERROR_CODE_" + names.get(code, "NONE"), 0)


class Measurement:
    """What a drive's `read` returns; the host adds the state and the outcome."""

    __slots__ = ("theta_rad", "dtheta_rad_per_s", "tip_deflection_m", "tip_force_axial_n",
                 "tip_force_transverse_n", "status", "drive_state", "command", "t_s")

    def __init__(self, theta_rad=(0.0, 0.0), dtheta_rad_per_s=(0.0, 0.0), tip_deflection_m=0.0,
                 tip_force_axial_n=0.0, tip_force_transverse_n=0.0, status=0):
        self.theta_rad, self.dtheta_rad_per_s = tuple(theta_rad), tuple(dtheta_rad_per_s)
        self.tip_deflection_m = tip_deflection_m
        self.tip_force_axial_n, self.tip_force_transverse_n = tip_force_axial_n, tip_force_transverse_n
        self.status, self.drive_state, self.command, self.t_s = status, INACTIVE, NOT_APPLIED, 0.0

    def copy(self, status=None):
        m = Measurement(self.theta_rad, self.dtheta_rad_per_s, self.tip_deflection_m,
                        self.tip_force_axial_n, self.tip_force_transverse_n,
                        self.status if status is None else status)
        return m

    def plausible(self):
        """Every reading finite and within the contract's bounds (NaN fails every `<=`)."""
        (t1, t2), (d1, d2) = self.theta_rad, self.dtheta_rad_per_s
        return (abs(t1) <= ANGLE_RAD and abs(t2) <= ANGLE_RAD
                and abs(d1) <= RATE_RAD_PER_S and abs(d2) <= RATE_RAD_PER_S
                and abs(self.tip_deflection_m) <= DEFLECTION_M
                and abs(self.tip_force_axial_n) <= FORCE_N
                and abs(self.tip_force_transverse_n) <= FORCE_N)


class Command:
    """One received torque command: its wire version, the sample it answers, its torque."""

    __slots__ = ("version", "answers_seq", "tau_n_m")

    def __init__(self, version, answers_seq, tau_n_m):
        self.version, self.answers_seq, self.tau_n_m = version, answers_seq, list(tau_n_m)


class Cycle:
    """The cycle under way, as a drive's `begin_cycle` gets it (the Rust `CycleContext`)."""

    __slots__ = ("tick", "seq", "wake_ns", "t_s")

    def __init__(self, tick, seq, wake_ns, t_s):
        self.tick, self.seq, self.wake_ns, self.t_s = tick, seq, wake_ns, t_s


class HostError(Exception):
    """The host stopped with an error (the drive refused to activate)."""


class Plan:
    """What to do this cycle (crates/driver/src/lifecycle.rs `Plan`)."""

    __slots__ = ("state", "outcome", "tau_n_m", "activated", "miss", "safe_engaged", "recovered")

    def __init__(self, state):
        self.state, self.outcome, self.tau_n_m = state, NOT_APPLIED, [0.0, 0.0]
        self.activated = self.miss = self.safe_engaged = self.recovered = False


class CommandGate:
    """The deadline policy (crates/core/src/deadline.rs): on time, applied; else held `hold_ticks`
    cycles, then the safe action (zero torque or the last good command)."""

    def __init__(self, hold_ticks, safe_zero):
        self.hold_ticks, self.safe_zero = hold_ticks, safe_zero
        self.last_good, self.late_ticks, self.misses, self.safe_engagements = [0.0, 0.0], 0, 0, 0

    def decide(self, on_time):
        """(torque, on time, held, safe) for the command answering the last sample, or None."""
        if on_time is not None:
            self.last_good, self.late_ticks = on_time, 0
            return on_time, True, False, False
        self.misses += 1
        self.late_ticks += 1
        if self.late_ticks <= self.hold_ticks:
            return self.last_good, False, True, False
        if self.late_ticks == self.hold_ticks + 1:
            self.safe_engagements += 1
        return ([0.0, 0.0] if self.safe_zero else self.last_good), False, False, True

    def reset(self):
        self.last_good, self.late_ticks = [0.0, 0.0], 0


class Lifecycle:
    """Inactive until `activation_ticks` on-time commands in a row, then active through the
    gate; a fault stays until a reset request (crates/driver/src/lifecycle.rs)."""

    def __init__(self, gate, activation_ticks):
        self.gate, self.activation_ticks = gate, max(1, activation_ticks)
        self.state, self.consecutive_on_time, self.safe, self._fault, self.activations = INACTIVE, 0, False, None, 0

    def tick(self, on_time):
        p = Plan(self.state)
        if self.state == INACTIVE:
            self.consecutive_on_time = self.consecutive_on_time + 1 if on_time is not None else 0
            if self.consecutive_on_time >= self.activation_ticks:
                self.state, p.state = ACTIVE, ACTIVE
                self.activations += 1
                p.tau_n_m = self.gate.decide(on_time)[0]
                p.outcome, p.activated = APPLIED, True
        elif self.state == ACTIVE:
            tau, on, held, safe = self.gate.decide(on_time)
            p.tau_n_m, p.miss = tau, not on
            p.outcome = APPLIED if on else HELD if held else SAFE_ACTION
            p.safe_engaged, p.recovered = safe and not self.safe, self.safe and not safe
            self.safe = safe
        return p

    def in_safe_action(self):
        return self.state == ACTIVE and self.safe

    def fault(self, f):
        if self.state != FAULT:
            self._fault = f
        self.state, self.safe = FAULT, False

    def current_fault(self):
        return self._fault if self.state == FAULT else None

    def reset(self, force=False):
        """Leave the fault: inactive, the count from zero, the gate as new (`force`: from any
        state, for the defects only)."""
        if self.state != FAULT and not force:
            return False
        self.state, self._fault, self.consecutive_on_time, self.safe = INACTIVE, None, 0, False
        self.gate.reset()
        return True


class Taken:
    """What the cycle's command selection found (the Rust `Taken`)."""

    __slots__ = ("on_time", "refused", "origin", "foreign_on_time")

    def __init__(self, on_time, refused, origin, foreign_on_time):
        self.on_time, self.refused, self.origin, self.foreign_on_time = on_time, refused, origin, foreign_on_time


COUNTERS = ("skipped_ticks", "safe_action_cycles", "version_mismatches", "commands_ignored",
            "commands_foreign", "commands_refused", "commands_outside_run", "controller_takeovers",
            "drive_faults", "fault_resets", "samples_published", "send_failures", "receive_failures")


def finite(tau):
    return math.isfinite(tau[0]) and math.isfinite(tau[1])


class Host:
    """The host's state across cycles (the Rust `Host`)."""

    def __init__(self, s, test_faults, hearing, defect="none"):
        self.life = Lifecycle(CommandGate(s["hold_ticks"], s["safe_zero"]), s["activation_ticks"])
        self.period_ns = max(1, round(s["period_s"] * 1e9))
        self.activation_ticks, self.test_faults, self.hearing = s["activation_ticks"], test_faults, hearing
        self.defect = defect
        self.k, self.seq, self.prev_wake, self.expected, self.t_zero_ns = 0, 0, None, None, None
        self.bound, self.candidate = None, None
        self.last_m, self.promised, self.fault_at = Measurement(), None, None
        # a defect's fault that is not the lifecycle's (fault-event-only, fault-inactive-code0)
        self.pretend = None
        self.capabilities = C["FLEXHIL_CAP_FAULT_INJECTION"] if test_faults else 0
        self.count = dict.fromkeys(COUNTERS, 0)

    def counters(self):
        """The counters by their report names (docs/driver-contract.md, "Counters")."""
        c = dict(self.count)
        c["deadline_misses"] = self.life.gate.misses
        c["safe_action_engagements"] = self.life.gate.safe_engagements
        c["activations"] = self.life.activations
        return c

    def t_s(self, wake):
        return (wake - self.t_zero_ns) * 1e-9 if self.t_zero_ns is not None else 0.0

    def cycle(self, drive, ports, deadline_ns, wake):
        """One cycle after the wake at `wake` for the deadline `deadline_ns`: command, plan,
        write or hold, read, publish. Returns the published sample."""
        self.time_wake(ports, deadline_ns, wake)
        drive.begin_cycle(Cycle(self.k, self.seq, wake, self.t_s(wake)))
        taken = self.take_command(ports)
        on_time, rebound = self.take_over(taken)
        host_fault = self.requests(drive, ports, wake)
        if self.defect == "ignore-withheld" and on_time is None and self.life.state == ACTIVE:
            on_time = self.life.gate.last_good  # broken on purpose: a missing command passes as applied
        plan = self.life.tick(on_time)
        if rebound:
            ports.emit("ACTIVATED", 1, float(self.activation_ticks))
        if plan.activated:
            self.activate(drive, ports, taken.origin, wake)
        m = self.measure(drive, ports, plan, host_fault, taken.refused, wake)
        if plan.miss:
            ports.emit("DEADLINE_MISS", 0, 1.0)
        if plan.safe_engaged:
            ports.emit("SAFE_ACTION")
        if plan.recovered:
            ports.emit("RECOVERED")
        sample = self.publish(ports, m, wake)
        self.prev_wake, self.expected = wake, self.seq
        self.seq += 2 if (self.defect == "skip-seq" and self.seq % 100 == 99) else 1  # skip: on purpose
        self.k += 1
        return sample

    def time_wake(self, ports, deadline_ns, wake):
        """A wake a period late or more skips the missed cycles (counted, evented), never
        bursts them."""
        late = max(0, wake - deadline_ns)
        if late >= self.period_ns:
            skip = late // self.period_ns
            self.k += skip
            self.count["skipped_ticks"] += skip
            ports.emit("TICKS_SKIPPED", 0, float(skip))

    def take_command(self, ports):
        """The valid command that answers the sample published last, from everything received
        since the last cycle. Once bound, every other publisher's command is ignored and
        counted foreign (while the safe action holds, an on-time one is a candidate)."""
        found, foreign_on_time, count = None, None, self.count
        takeover_open = self.life.in_safe_action()
        for origin, c in ports.commands():
            if not self.hearing.hears(origin):
                count["commands_outside_run"] += 1  # a process the run did not start: never heard
                continue
            if c.version != w.WIRE_VERSION:
                count["version_mismatches"] += 1
                ports.emit("VERSION_MISMATCH", 0, float(c.version))
                continue
            if self.bound is not None and origin != self.bound:
                if self.expected == c.answers_seq and finite(c.tau_n_m) and foreign_on_time is None:
                    foreign_on_time = (c.tau_n_m, origin)
                if not takeover_open:
                    count["commands_foreign"] += 1
            elif self.expected is not None and self.expected == c.answers_seq and found is None:
                found = (c, origin)
            else:
                count["commands_ignored"] += 1
        if found is None:
            return Taken(None, False, None, foreign_on_time)
        c, origin = found
        if not finite(c.tau_n_m):
            count["commands_refused"] += 1
            ports.emit("COMMAND_REFUSED", 0, float(c.answers_seq))
            return Taken(None, True, origin, foreign_on_time)
        return Taken(c.tau_n_m, False, origin, foreign_on_time)

    def take_over(self, taken):
        """The torque this cycle acts on, and whether a new controller took the drive over:
        in the safe action, `activation_ticks` on-time answers in a row of another publisher."""
        if not self.life.in_safe_action():
            self.candidate = None
            return taken.on_time, False
        f = taken.foreign_on_time
        if f is None:
            self.candidate = None
        elif self.candidate is not None and self.candidate[0] == f[1]:
            self.candidate = (f[1], self.candidate[1] + 1)
        else:
            self.candidate = (f[1], 1)
        if f is not None and self.candidate[1] >= self.activation_ticks and taken.on_time is None:
            self.bound, self.candidate = f[1], None
            self.count["controller_takeovers"] += 1
            return f[0], True
        return taken.on_time, False

    def requests(self, drive, ports, wake):
        """The requests since the last cycle, each answered; the fault the host must fault
        with itself (an injection the drive cannot do), if any."""
        host_fault = None
        for version, kind, code, value in ports.requests():
            if version != w.WIRE_VERSION:
                continue
            if kind == RESET_REQUEST:
                self.reset_request(drive, ports, code)
            elif kind == INJECT_FAULT:
                host_fault = self.injection(drive, ports, code, value, wake) or host_fault
            elif kind == DESCRIBE_REQUEST:
                ports.emit("CAPABILITIES", self.capabilities)
        after = SELF_RESET_S.get(self.defect)
        if after and self.life.state == FAULT and wake - self.fault_at > after * 1e9:
            self.life.reset()  # broken on purpose: the fault ends by itself, silently
        return host_fault

    def reset_request(self, drive, ports, code):
        """A reset request naming fault `code` (0: any): honoured in fault, refused otherwise."""
        kind = RESET_REQUEST
        f = self.life.current_fault()
        if f is None and self.pretend is not None and self.defect == "fault-event-only":
            f = self.pretend  # broken on purpose: the fault it only said it had is reset
        if f is None:
            ports.emit("REQUEST_REFUSED", kind, float(C["FLEXHIL_REFUSED_NOT_IN_FAULT"]))
            return
        if code not in (0, f.code):
            ports.emit("REQUEST_REFUSED", kind, float(C["FLEXHIL_REFUSED_BAD_CODE"]))
            return
        still = drive.reset_fault()
        if still is not None:
            ports.emit("DRIVE_FAULT", still.code, float(still.detail))  # the fault persists
            return
        self.life.reset(force=self.pretend is not None)
        self.count["fault_resets"] += 1
        self.promised = self.pretend = None
        ports.emit("FAULT_RESET", f.code)

    def injection(self, drive, ports, code, value, wake):
        """An injection of fault `code`: refused (with the reason) without --test-faults, for
        a code outside the table, or in fault; else handed to the drive. The fault the host
        must fault with itself, if any; an accepted one must trip this very cycle."""
        kind = INJECT_FAULT
        why = None
        if not self.test_faults:
            why = "NO_FAULT_INJECTION"
        elif not 1 <= code <= OTHER:
            why = "BAD_CODE"
        elif self.life.state == FAULT or self.promised is not None or self.pretend is not None:
            why = "ALREADY_IN_FAULT"
        if why:
            ports.emit("REQUEST_REFUSED", kind, float(C["FLEXHIL_REFUSED_" + why]))
            return None
        # an injection of value 0 carries the contract's error code of the fault, so a drive
        # that injects and the host that faults for a drive that cannot report the same
        f = Fault(code, int(value) if math.isfinite(value) and 1 <= value <= 0xFFFFFFFF
                  else error_code(code))
        if self.defect in ("fault-event-only", "fault-inactive-code0"):
            return self.broken_fault(drive, ports, f, wake)
        if drive.inject_fault(f):
            self.promised = f
            return None
        return f

    def broken_fault(self, drive, ports, f, wake):
        """Broken on purpose: `fault-event-only` says it faulted and goes on as before;
        `fault-inactive-code0` takes the torque off but reports inactive, fault code 0."""
        ports.emit("DEACTIVATED", FAULT)
        ports.emit("DRIVE_FAULT", f.code, float(f.detail))
        self.pretend, self.fault_at = f, wake
        if self.defect == "fault-inactive-code0":
            drive.safe_stop()
            self.life.reset(force=True)
        return None

    def activate(self, drive, ports, origin, wake):
        """The lifecycle activated the drive: bind it to the controller whose commands did,
        fix t = 0 at the first activation, and activate the drive (a refusal is a fault,
        torque off, and the end of the run)."""
        self.bound = origin
        if self.t_zero_ns is None:
            self.t_zero_ns = self.prev_wake if self.prev_wake is not None else wake
        try:
            drive.activate()
        except Exception as e:
            self.life.fault(Fault(OTHER))
            drive.safe_stop()
            ports.emit("DEACTIVATED", FAULT)
            raise HostError(f"activating the drive: {e}") from e
        ports.emit("ACTIVATED", 2 if self.life.activations > 1 else 0, float(self.activation_ticks))

    def measure(self, drive, ports, plan, host_fault, refused, wake):
        """Write (or hold) and read, then stamp the measurement with the run's time, the
        planned state and outcome and their status bits; a fault takes the torque off now."""
        m, fault = self.write_and_read(drive, plan, host_fault)
        m.t_s, m.drive_state, m.command = self.t_s(wake), plan.state, plan.outcome
        if plan.outcome == HELD:
            m.status |= BIT_HELD
        elif plan.outcome == SAFE_ACTION:
            m.status |= BIT_SAFE
            self.count["safe_action_cycles"] += 1
        if refused:
            m.status |= BIT_REFUSED
        self.fault_cycle(drive, ports, m, fault, wake)
        return m

    def write_and_read(self, drive, plan, injected):
        """The drive's part: write the planned torque (or hold), read, the reading guarded.
        The measurement (the last good one when `read` fails) and the fault, if any."""
        if injected is not None:
            drive.hold()
            wrote = injected
        elif plan.state == ACTIVE:
            wrote = drive.write(plan.tau_n_m, plan.outcome)
        else:
            drive.hold()
            wrote = None
        r = drive.read()
        if isinstance(r, Fault):
            read = r
        elif not r.plausible() and self.defect != "nan-read":
            read = Fault(ENCODER)  # the host's guard: never published as good
        elif not r.plausible():
            read, self.last_m = None, r  # broken on purpose (`nan-read`): published as read
        else:
            read = None
            r.status &= DRIVE_BITS  # the bits a drive may not set are masked off
            self.last_m = r
        m = self.last_m.copy(status=0) if read is not None else self.last_m.copy()
        return m, wrote if wrote is not None else read

    def fault_cycle(self, drive, ports, m, fault, wake):
        """A fault takes the torque off now and is evented; in fault, the cycle's sample
        says so: no command drives the arm, the fault cycle included."""
        fault = fault or self.unkept_promise()
        self.promised = None
        if fault is not None and self.life.state != FAULT:
            self.life.fault(fault)
            drive.safe_stop()
            # a drive in fault is bound to no one: the next activation binds anew
            self.bound = self.candidate = None
            self.count["drive_faults"] += 1
            self.fault_at = wake
            ports.emit("DEACTIVATED", FAULT)
            ports.emit("DRIVE_FAULT", fault.code, float(fault.detail))
        if self.life.state == FAULT:
            m.drive_state, m.command = FAULT, NOT_APPLIED
            m.status &= ~(BIT_HELD | BIT_SAFE)

    def unkept_promise(self):
        """An injection the drive accepted but did not fault on: the host faults with it."""
        return self.promised

    def publish(self, ports, m, wake):
        """The cycle's sensor sample (with the current fault), handed to the ports."""
        f = self.life.current_fault()
        if f is None and self.defect == "fault-event-only":
            f = self.pretend  # broken on purpose: active, applied, with a fault code
        sample = w.SensorSample(
            version=w.WIRE_VERSION, status=m.status, drive_state=m.drive_state, command=m.command,
            fault_code=f.code if f else 0, fault_detail=f.detail if f else 0,
            seq=self.seq, tick=self.k, t_mono_ns=wake, t_s=m.t_s,
            theta_rad=m.theta_rad, dtheta_rad_per_s=m.dtheta_rad_per_s,
            tip_deflection_m=m.tip_deflection_m, tip_force_axial_n=m.tip_force_axial_n,
            tip_force_transverse_n=m.tip_force_transverse_n,
        )
        ports.send(sample, wake)
        self.count["samples_published"] += 1
        return sample
