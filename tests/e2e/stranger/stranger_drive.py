#!/usr/bin/env python3
"""stranger_drive.py: a flexhil motor driver written by an outside vendor from
docs/driver-contract.md (wire version 3) alone, on the official iceoryx2 Python binding.

The "hardware" is the simplest arm the contract allows: the scenario's two links made rigid
(the default scenario's mass properties, the scenario's link lengths), a unilateral
spring-damper wall of 1e5 N/m and 1500 N*s/m, semi-implicit Euler in substeps. It behaves as
a real drive: the torque taken at cycle k acts from t_k to t_(k+1), so it is integrated after
the sample is published. Brakes hold the arm (rates 0) while inactive or in fault.

    stranger_drive.py [--defect NAME] --domain D (--standalone | --launcher-pid P) [--config F]
                      [--out DIR] [--duration S] [--no-rt] [--test-faults] ...

`--defect` makes it a deliberately broken drive (for the certificate's tests), see DEFECTS.
"""

import argparse
import ctypes
import json
import math
import os
import signal
import socket
import sys
import time

import iceoryx2 as iox

WIRE_VERSION = 3

DEFECTS = {
    "none": "an honest drive",
    "fault-stays-active": "(a) reports DriveFault but stays active and applies torque",
    "fault-inactive-code0": "(b) takes the torque off but reports inactive with fault code 0",
    "self-reset-0.8": "(c) leaves a fault by itself after 0.8 s",
    "self-reset-1.7": "(c) leaves a fault by itself after 1.7 s",
    "torque-0.7": "(d) applies 0.7x the torque it reports",
    "torque-1.4": "(d) applies 1.4x the torque it reports",
    "slow-clock": "(e) a period of 1.008 ms (0.8 % slow)",
    "late-publish": "(f) publishes 0.45 of a period after its wake stamp",
    "frozen-encoder": "(own) the encoder freezes once active: the same angles and rates forever",
    "degrees": "(own) reports the angles in degrees and the rates in deg/s",
    "stale-stamp": "(own) t_mono_ns is the previous cycle's wake stamp",
    "claim-plant": "(own) declares SCENARIO_PLANT while its arm is a rigid approximation",
    "claim-plant-torque-0.7": "(own) declares SCENARIO_PLANT and applies 0.7x the torque",
    "unflagged-clip": "(own) clips at the torque limit without TORQUE_SATURATED",
    "fault-stays-active-undeclared": "(a) as fault-stays-active, honouring injections without "
                                     "--test-faults and declaring nothing",
    "fault-inactive-code0-undeclared": "(b) as fault-inactive-code0, honouring injections "
                                       "without --test-faults and declaring nothing",
    "quiet-inactive-undeclared": "(own) as quiet-inactive without --test-faults, declaring "
                                 "nothing",
    "hears-anyone": "(own) declares its ports but obeys any process's command, the last one "
                    "drained, never bound",
    "mute-requests": "(own) answers no request at all (no refusal, no fault, no capabilities)",
    "caps-lie": "(own) declares FAULT_INJECTION in Ready without --test-faults, refuses injections",
    "quiet-inactive": "(own) on an injection: torque off, inactive, code 0, no event, no answer",
}


# ---------------------------------------------------------------- the layouts (flexhil_wire.h)

class SensorSample(ctypes.Structure):
    _fields_ = [
        ("version", ctypes.c_uint32), ("status", ctypes.c_uint32),
        ("drive_state", ctypes.c_uint32), ("command", ctypes.c_uint32),
        ("fault_code", ctypes.c_uint32), ("fault_detail", ctypes.c_uint32),
        ("seq", ctypes.c_uint64), ("tick", ctypes.c_uint64), ("t_mono_ns", ctypes.c_uint64),
        ("t_s", ctypes.c_double), ("theta_rad", ctypes.c_double * 2),
        ("dtheta_rad_per_s", ctypes.c_double * 2), ("tip_deflection_m", ctypes.c_double),
        ("tip_force_axial_n", ctypes.c_double), ("tip_force_transverse_n", ctypes.c_double),
    ]

    @staticmethod
    def type_name():
        return "flexhil.SensorSample.v3"


class TorqueCommand(ctypes.Structure):
    _fields_ = [
        ("version", ctypes.c_uint32), ("status", ctypes.c_uint32), ("seq", ctypes.c_uint64),
        ("answers_seq", ctypes.c_uint64), ("t_recv_ns", ctypes.c_uint64),
        ("t_send_ns", ctypes.c_uint64), ("tau_n_m", ctypes.c_double * 2),
    ]

    @staticmethod
    def type_name():
        return "flexhil.TorqueCommand.v3"


class Event(ctypes.Structure):
    _fields_ = [
        ("version", ctypes.c_uint32), ("source", ctypes.c_uint32), ("kind", ctypes.c_uint32),
        ("code", ctypes.c_uint32), ("seq", ctypes.c_uint64), ("t_mono_ns", ctypes.c_uint64),
        ("value", ctypes.c_double),
    ]

    @staticmethod
    def type_name():
        return "flexhil.Event.v3"


assert ctypes.sizeof(SensorSample) == 112 and ctypes.sizeof(TorqueCommand) == 56
assert ctypes.sizeof(Event) == 40

INACTIVE, ACTIVE, FAULT = 1, 2, 3
NOT_APPLIED, APPLIED, HELD, SAFE = 0, 1, 2, 3
ST_SATURATED, ST_SAFE, ST_HELD, ST_REFUSED = 1 << 1, 1 << 4, 1 << 5, 1 << 6
(EV_READY, EV_STOPPING, EV_MISS, EV_SAFE, EV_RECOVERED, EV_RT_REFUSED, EV_SKIPPED,
 EV_ACTIVATED, EV_DEACTIVATED, EV_CMD_REFUSED, EV_DRIVE_FAULT, EV_RESET_REQ, EV_FAULT_RESET,
 EV_INJECT, EV_REQ_REFUSED, EV_DESCRIBE, EV_CAPS) = (1, 2, 3, 4, 5, 8, 9, 10, 11, 12, 13, 14,
                                                      15, 16, 17, 18, 19)
CAP_FAULT_INJECTION, CAP_SCENARIO_PLANT = 0x1, 0x2
FAULT_DETAIL = {1: 0x2310, 2: 0x3210, 3: 0x3220, 4: 0x4310, 5: 0x7305, 6: 0x8611, 7: 0x8130,
                8: 0x5441, 9: 0, 10: 0}
FAULT_NAMES = {1: "overcurrent", 2: "overvoltage", 3: "undervoltage", 4: "over-temperature",
               5: "encoder", 6: "following error", 7: "bus lost", 8: "safe torque off",
               9: "numerical", 10: "other"}

# ---------------------------------------------------------------- the clock

LIBC = ctypes.CDLL(None, use_errno=True)
CLOCK_MONOTONIC, TIMER_ABSTIME = 1, 1


class Timespec(ctypes.Structure):
    _fields_ = [("tv_sec", ctypes.c_long), ("tv_nsec", ctypes.c_long)]


def now_ns():
    return time.clock_gettime_ns(time.CLOCK_MONOTONIC)


def sleep_until(t_ns):
    ts = Timespec(t_ns // 1_000_000_000, t_ns % 1_000_000_000)
    while LIBC.clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, ctypes.byref(ts), None) == 4:
        pass  # EINTR: a signal; sleep on to the deadline


def log(msg):
    print(msg, file=sys.stderr, flush=True)


# ---------------------------------------------------------------- the scenario

def fail_arg(msg):
    log(f"error: {msg}")
    sys.exit(2)


def scenario(path):
    """The keys a driver honours, range-checked (exit 2 naming key, value and what is allowed)."""
    doc = {}
    if path:
        import tomllib
        with open(path, "rb") as f:
            doc = tomllib.load(f)

    def get(key, default):
        node = doc
        for part in key.split("."):
            if not isinstance(node, dict) or part not in node:
                return default
            node = node[part]
        return node

    def num(key, default, lo=None, hi=None, positive=False, integer=False):
        v = get(key, default)
        vals = v if isinstance(v, list) else [v]
        for x in vals:
            ok = isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)
            if ok and integer:
                ok = float(x).is_integer()
            if ok and lo is not None:
                ok = lo <= x <= hi
            if ok and positive:
                ok = x > 0
            if not ok:
                allowed = (f"{lo} to {hi}" if lo is not None else
                           "a finite number > 0" if positive else "a finite number")
                fail_arg(f"scenario key {key} = {v!r} is outside what is allowed: {allowed}")
        return v

    def choice(key, default, allowed):
        v = get(key, default)
        if v not in allowed:
            fail_arg(f"scenario key {key} = {v!r} is outside what is allowed: "
                     + ", ".join(str(a) for a in allowed))
        return v

    s = {}
    s["period_s"] = num("timing.control_period_s", 0.001, 0.00001, 0.1)
    s["activation_ticks"] = int(num("hil.activation_ticks", 20, 1, 100000, integer=True))
    s["hold_ticks"] = int(num("hil.deadline.hold_ticks", 3, 0, 100000, integer=True))
    s["safe_action"] = choice("hil.deadline.safe_action", "zero-torque",
                              ["zero-torque", "hold-last"])
    rt = get("hil.plant_rt", None)
    if rt is None:
        s["rt"] = {"fifo_priority": 80, "mlockall": True, "cpu": None, "dma": True,
                   "strict": False}
    else:
        s["rt"] = {
            "fifo_priority": (int(num("hil.plant_rt.fifo_priority", 80, 1, 99, integer=True))
                              if "fifo_priority" in rt else None),
            "mlockall": choice("hil.plant_rt.mlockall", False, [True, False]),
            "cpu": (int(num("hil.plant_rt.cpu", 0, 0, 1023, integer=True))
                    if "cpu" in rt else None),
            "dma": choice("hil.plant_rt.dma_latency_zero", False, [True, False]),
            "strict": choice("hil.plant_rt.strict", False, [True, False]),
        }
    lim = num("plant.torque_limit_n_m", [20.0, 20.0], positive=True)
    s["torque_limit"] = list(lim) if isinstance(lim, list) else [lim, lim]
    s["l1"] = num("plant.l1_m", 0.45, positive=True)
    s["l2"] = num("plant.l2_m", 0.38, positive=True)
    kind = choice("initial.kind", "on_surface", ["on_surface", "free"])
    th1 = num("initial.theta1_rad", 0.4)
    th_free = num("initial.theta_rad", [0.4, 1.0])
    a, b, c = num("contact.a", 1.0), num("contact.b", 1.0), num("contact.c_m", 1.0)
    n = math.hypot(a, b)
    if n == 0:
        fail_arg("scenario keys contact.a and contact.b are both 0: allowed is not both 0")
    s["surface"] = (a / n, b / n, c / n)
    if kind == "free":
        s["theta0"] = list(th_free)
    else:
        a, b, c = s["surface"]
        ex, ey = s["l1"] * math.cos(th1), s["l1"] * math.sin(th1)
        r = (c - a * ex - b * ey) / s["l2"]
        if abs(r) > 1:
            fail_arg(f"scenario key initial.theta1_rad = {th1}: the surface is out of reach")
        phi = math.atan2(b, a) + math.acos(r)  # docs/plant-model.md: theta2 ~ 1.088 at 0.4
        s["theta0"] = [th1, phi - th1]
    return s


# ---------------------------------------------------------------- the hardware: a rigid arm

class RigidArm:
    K, D, SUBSTEPS = 1.0e5, 1500.0, 10

    def __init__(self, l1, l2, surface, theta):
        self.l1, self.l2 = l1, l2
        j1, mh, jh, rho, m_tip = 0.3, 0.2, 0.05, 0.17, 0.2  # the default scenario's
        rod = rho * l2
        self.m2 = rod + m_tip
        self.lc2 = (rod * l2 / 2 + m_tip * l2) / self.m2
        self.i2 = rod * l2 * l2 / 3 + m_tip * l2 * l2 + jh
        self.m11_0 = j1 + (mh + self.m2) * l1 * l1 + self.i2
        self.a, self.b, self.c = surface
        self.th = list(theta)
        self.dth = [0.0, 0.0]
        self.f_n = 0.0

    def brake(self):
        self.dth = [0.0, 0.0]

    def step(self, tau, dt):
        h = dt / self.SUBSTEPS
        l1, l2, a, b, c = self.l1, self.l2, self.a, self.b, self.c
        k2 = self.m2 * l1 * self.lc2
        t1, t2 = self.th
        d1, d2 = self.dth
        for _ in range(self.SUBSTEPS):
            phi = t1 + t2
            c2, s2 = math.cos(t2), math.sin(t2)
            s1, co1, sp, cp = math.sin(t1), math.cos(t1), math.sin(phi), math.cos(phi)
            m11 = self.m11_0 + 2 * k2 * c2
            m12 = self.i2 + k2 * c2
            m22 = self.i2
            hc = k2 * s2
            jx0, jx1 = -l1 * s1 - l2 * sp, -l2 * sp
            jy0, jy1 = l1 * co1 + l2 * cp, l2 * cp
            pen = a * (l1 * co1 + l2 * cp) + b * (l1 * s1 + l2 * sp) - c
            f = 0.0
            if pen > 0:
                f = self.K * pen + self.D * (a * (jx0 * d1 + jx1 * d2) + b * (jy0 * d1 + jy1 * d2))
                f = max(f, 0.0)
            fx, fy = -f * a, -f * b
            q1 = tau[0] + hc * (2 * d1 * d2 + d2 * d2) + jx0 * fx + jy0 * fy
            q2 = tau[1] - hc * d1 * d1 + jx1 * fx + jy1 * fy
            det = m11 * m22 - m12 * m12
            d1 += h * (m22 * q1 - m12 * q2) / det
            d2 += h * (m11 * q2 - m12 * q1) / det
            t1 += h * d1
            t2 += h * d2
        self.th, self.dth = [t1, t2], [d1, d2]
        self.f_n = f

    def tip_force(self):
        """The wall's force on the tip in link 2's root frame: (along -e_a, along e_n)."""
        phi = self.th[0] + self.th[1]
        fx, fy = -self.f_n * self.a, -self.f_n * self.b
        return -(fx * math.cos(phi) + fy * math.sin(phi)), -fx * math.sin(phi) + fy * math.cos(phi)


# ---------------------------------------------------------------- the identity link

class Link:
    """The identity link to the launcher (FLEXHIL_IDENTITY_FD), or None without one."""

    def __init__(self):
        self.sock = None
        self.heard_ids = set()
        self.heard_pids = set()
        self.last_poll_ns = 0
        fd = os.environ.pop("FLEXHIL_IDENTITY_FD", None)
        if fd is None:
            return
        fd = int(fd)
        sock = socket.socket(fileno=fd)
        if sock.getsockopt(socket.SOL_SOCKET, socket.SO_TYPE) != socket.SOCK_DGRAM:
            fail_arg(f"FLEXHIL_IDENTITY_FD={fd} is not a datagram socket")
        os.set_inheritable(fd, False)
        self.sock = sock

    def _take(self, msg):
        parts = msg.split()
        if len(parts) == 2 and parts[0] == "hear":
            self.heard_ids.add(int(parts[1], 16))
        elif len(parts) == 2 and parts[0] == "hear-pid":
            self.heard_pids.add(int(parts[1]))
        return parts

    def declare(self, port_id):
        if self.sock is None:
            return
        want = f"{port_id:032x}"
        self.sock.send(f"port {want}".encode())
        deadline = time.monotonic() + 5.0
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                fail_arg(f"the launcher did not acknowledge port {want} within 5 s")
            self.sock.settimeout(left)
            try:
                msg = self.sock.recv(256).decode("ascii", "replace")
            except socket.timeout:
                continue
            parts = self._take(msg)
            if parts == ["ack", want]:
                self.sock.setblocking(False)
                return

    def poll(self):
        """Read what the launcher said since, without blocking (at most once a millisecond)."""
        if self.sock is None:
            return
        t = now_ns()
        if t - self.last_poll_ns < 1_000_000:
            return
        self.last_poll_ns = t
        self.sock.setblocking(False)
        while True:
            try:
                self._take(self.sock.recv(256).decode("ascii", "replace"))
            except (BlockingIOError, InterruptedError):
                return


def parent_pid(pid):
    try:
        with open(f"/proc/{pid}/stat") as f:
            stat = f.read()
        return int(stat[stat.rindex(")") + 1:].split()[1])
    except (OSError, ValueError, IndexError):
        return None


class Hearing:
    """Whom the driver hears: the link's ports, else the launcher's descendants, else anyone."""

    def __init__(self, link, launcher_pid):
        self.link, self.launcher_pid = link, launcher_pid
        self.cache = {}
        self.anyone = False

    def _descends(self, pid):
        if pid in self.cache:
            return self.cache[pid]
        p, ok = pid, False
        for _ in range(64):
            if p is None or p <= 1:
                break
            if p == self.launcher_pid:
                ok = True
                break
            p = parent_pid(p)
        self.cache[pid] = ok
        return ok

    def hears(self, pub_id):
        if self.anyone:
            return True
        pid = (pub_id >> 64) & 0xFFFFFFFF
        if self.link.sock is not None:
            for attempt in (0, 1):
                if pub_id in self.link.heard_ids or pid in self.link.heard_pids:
                    return True
                if attempt == 0:
                    self.link.poll()
            return False
        if self.launcher_pid is not None:
            return self._descends(pid)
        return True  # --standalone: the first controller that activates it


# ---------------------------------------------------------------- real time

def setup_rt(rt, no_rt, strict, rt_priority, warn_event):
    granted = {"refused": []}
    held = None
    if not no_rt:
        prio = rt_priority if rt_priority is not None else rt["fifo_priority"]

        def refused(what, err):
            msg = f"{what}: {os.strerror(err)}"
            granted["refused"].append(msg)
            if strict or rt["strict"]:
                log(f"error: real-time setting refused: {msg}")
                sys.exit(1)
            log(f"warning: real-time setting refused: {msg}")
            warn_event(err)

        if rt["cpu"] is not None:
            try:
                os.sched_setaffinity(0, {rt["cpu"]})
            except OSError as e:
                refused(f"cpu {rt['cpu']}", e.errno)
        if prio is not None:
            try:
                os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(prio))
            except OSError as e:
                refused(f"SCHED_FIFO priority {prio}", e.errno)
        if rt["mlockall"]:
            if LIBC.mlockall(3) != 0:
                refused("mlockall", ctypes.get_errno())
        if rt["dma"]:
            try:
                held = open("/dev/cpu_dma_latency", "wb", buffering=0)
                held.write((0).to_bytes(4, "little"))
            except OSError as e:
                held = None
                refused("/dev/cpu_dma_latency", e.errno or 1)
    pol = os.sched_getscheduler(0)
    names = {os.SCHED_OTHER: "SCHED_OTHER", os.SCHED_FIFO: "SCHED_FIFO",
             os.SCHED_RR: "SCHED_RR", os.SCHED_BATCH: "SCHED_BATCH",
             os.SCHED_IDLE: "SCHED_IDLE"}
    granted["scheduler"] = names.get(pol, "SCHED_DEADLINE")
    granted["priority"] = os.sched_getparam(0).sched_priority
    granted["cpus"] = sorted(os.sched_getaffinity(0))
    granted["mlockall"] = bool(rt["mlockall"]) and not no_rt and not any(
        r.startswith("mlockall") for r in granted["refused"])
    granted["dma_latency_us"] = 0 if held is not None else None
    return granted, held


# ---------------------------------------------------------------- the driver

class Driver:
    def __init__(self, args, cfg):
        self.args, self.cfg = args, cfg
        self.defect = args.defect.removesuffix("-undeclared")
        # an "-undeclared" defect honours injections whatever its flags, and declares nothing
        self.honours_injection = args.test_faults or args.defect.endswith("-undeclared")
        self.T_ns = int(round(cfg["period_s"] * 1e9))
        self.caps = (CAP_FAULT_INJECTION if args.test_faults or self.defect == "caps-lie"
                     else 0) | (
            CAP_SCENARIO_PLANT if self.defect.startswith("claim-plant") else 0)
        self.arm = RigidArm(cfg["l1"], cfg["l2"], cfg["surface"], cfg["theta0"])
        self.torque_gain = {"torque-0.7": 0.7, "torque-1.4": 1.4,
                            "claim-plant-torque-0.7": 0.7}.get(self.defect, 1.0)
        self.state = INACTIVE
        self.fault_code = self.fault_detail = 0
        self.fault_since_ns = None
        self.count = 0           # on-time commands in a row (activation, takeover)
        self.activations = 0
        self.bound = None        # the publisher id the drive is bound to
        self.t_zero_ns = None    # the run's t = 0
        self.misses = 0
        self.in_safe = False
        self.last_tau = [0.0, 0.0]
        self.tau_now = [0.0, 0.0]   # what the hardware takes this cycle
        self.pending_refused = False
        self.seq = 0
        self.ev_seq = 0
        self.last_published_seq = None
        self.prev_stamp = 0
        self.frozen = None
        self.takeover = {}       # publisher id -> on-time commands in a row in the safe action
        self.counters = {k: 0 for k in (
            "samples_published", "safe_action_engagements", "commands_refused",
            "commands_foreign", "commands_outside_run", "version_mismatches", "send_failures",
            "receive_failures", "safe_action_cycles", "commands_ignored", "activations",
            "drive_faults", "fault_resets", "last_fault_code", "controller_takeovers")}
        self.deadline_misses = 0
        self.skipped = 0
        self.lateness = []
        self.stop = False
        self.trace = [] if os.environ.get("STRANGER_TRACE") else None
        self.trace_cmds = []

    # -- ports
    def open_ports(self, link):
        cfg = iox.config.default()
        cfg.global_cfg.prefix = iox.FileName.new(f"flexhil_{self.args.domain}_")
        self.node = (iox.NodeBuilder.new().config(cfg)
                     .signal_handling_mode(iox.SignalHandlingMode.Disabled)
                     .create(iox.ServiceType.Ipc))

        def pubsub(name, t):
            return (self.node.service_builder(iox.ServiceName.new(name)).publish_subscribe(t)
                    .subscriber_max_buffer_size(1024).history_size(0).max_subscribers(8)
                    .max_publishers(8).max_nodes(16).enable_safe_overflow(True)
                    .open_or_create())

        sensor = pubsub("flexhil/sensor", SensorSample)
        command = pubsub("flexhil/command", TorqueCommand)
        events = pubsub("flexhil/events", Event)
        ready = (self.node.service_builder(iox.ServiceName.new("flexhil/sensor/ready")).event()
                 .max_nodes(16).max_listeners(4).max_notifiers(4).open_or_create())
        self.sensor_pub = sensor.publisher_builder().max_loaned_samples(2).create()
        link.declare(self.sensor_pub.id.value)
        self.notifier = ready.notifier_builder().create()
        link.declare(self.notifier.id.value)
        self.event_pub = events.publisher_builder().max_loaned_samples(2).create()
        link.declare(self.event_pub.id.value)
        self.cmd_sub = command.subscriber_builder().buffer_size(16).create()
        link.declare(self.cmd_sub.id.value)
        self.event_sub = events.subscriber_builder().buffer_size(64).create()
        link.declare(self.event_sub.id.value)

    def event(self, kind, code=0, value=0.0):
        ev = Event(WIRE_VERSION, 1, kind, code, self.ev_seq, now_ns(), float(value))
        self.ev_seq += 1
        try:
            self.event_pub.send_copy(ev)
        except Exception:
            self.counters["send_failures"] += 1

    # -- the lifecycle pieces
    def enter_fault(self, code, detail):
        self.state = FAULT
        self.fault_code, self.fault_detail = code, detail
        self.fault_since_ns = self.stamp
        self.count = 0
        self.in_safe = False
        self.misses = 0
        self.bound = None
        self.counters["drive_faults"] += 1
        self.counters["last_fault_code"] = code
        self.event(EV_DEACTIVATED, 3)
        self.event(EV_DRIVE_FAULT, code, detail)
        log(f"drive fault: {FAULT_NAMES[code]} (fault code {code}), error code 0x{detail:04x},"
            f" at sample {self.seq}; torque off until a reset request")

    def leave_fault(self):
        code = self.fault_code
        log(f"fault reset: {FAULT_NAMES[code]} (fault code {code}) cleared at sample {self.seq}")
        self.state = INACTIVE
        self.fault_code = self.fault_detail = 0
        self.fault_since_ns = None
        self.counters["fault_resets"] += 1
        self.event(EV_FAULT_RESET, code)

    def handle_request(self, ev):
        if self.defect == "mute-requests":
            return
        if self.defect == "quiet-inactive" and ev.kind == EV_INJECT and self.honours_injection:
            self.state = INACTIVE  # the torque off, and not a word said
            self.count = 0
            self.bound = None
            self.in_safe = False
            self.misses = 0
            return
        if ev.kind == EV_RESET_REQ:
            if self.state != FAULT:
                self.event(EV_REQ_REFUSED, EV_RESET_REQ, 1)
            elif ev.code not in (0, self.fault_code):
                self.event(EV_REQ_REFUSED, EV_RESET_REQ, 4)
            else:
                self.leave_fault()
                self.reset_this_cycle = True
        elif ev.kind == EV_INJECT:
            if not self.honours_injection:
                self.event(EV_REQ_REFUSED, EV_INJECT, 2)
            elif not 1 <= ev.code <= 10:
                self.event(EV_REQ_REFUSED, EV_INJECT, 4)
            elif self.state == FAULT:
                self.event(EV_REQ_REFUSED, EV_INJECT, 3)
            else:
                detail = int(ev.value) if ev.value else FAULT_DETAIL[ev.code]
                self.injected = (ev.code, detail)
        elif ev.kind == EV_DESCRIBE:
            self.event(EV_CAPS, self.caps)

    # -- one cycle
    def cycle(self, tick, hearing):
        expected = self.last_published_seq
        # 2. every command since the last cycle; only the answer to the last sample counts
        good = None      # (publisher id, command): the answer taken
        candidate = None  # a take-over's answer in the safe action (another publisher's)
        seen = set()     # the candidates on time this cycle
        bad = None       # a non-finite answer from the bound (or any, unbound) publisher
        while True:
            try:
                s = self.cmd_sub.receive()
            except Exception:
                self.counters["receive_failures"] += 1
                break
            if s is None:
                break
            c = s.payload().contents
            pub = s.header.publisher_id.value
            version, answers, tau = c.version, c.answers_seq, [c.tau_n_m[0], c.tau_n_m[1]]
            if self.trace is not None:
                self.trace_cmds.append((answers, c.t_send_ns))
            s.delete()
            if version != WIRE_VERSION:
                self.counters["version_mismatches"] += 1
                self.event(7, 0, version)
                continue
            if not hearing.hears(pub):
                self.counters["commands_outside_run"] += 1
                continue
            if expected is None or answers != expected:
                self.counters["commands_ignored"] += 1
                continue
            if self.defect == "hears-anyone":
                self.bound = pub  # whoever spoke last is obeyed
            if self.bound is not None and pub != self.bound and self.state == ACTIVE:
                if self.in_safe:  # a candidate for a take-over, not foreign
                    if all(math.isfinite(x) for x in tau) and pub not in seen:
                        seen.add(pub)
                        self.takeover[pub] = self.takeover.get(pub, 0) + 1
                        if self.takeover[pub] >= self.cfg["activation_ticks"]:
                            candidate = (pub, tau)
                    continue
                self.counters["commands_foreign"] += 1
                continue
            if not all(math.isfinite(x) for x in tau):
                bad = (pub, tau)
                continue
            if good is None or self.defect == "hears-anyone":
                good = (pub, tau)
            else:
                self.counters["commands_ignored"] += 1
        if self.in_safe:
            # a candidate's count runs only over consecutive cycles; the old controller wins
            self.takeover = {p: n for p, n in self.takeover.items() if p in seen}
            if good is None and candidate is not None:
                good = candidate
        else:
            self.takeover = {}
        if bad is not None and good is None:
            self.counters["commands_refused"] += 1
            self.pending_refused = True
            self.event(EV_CMD_REFUSED, 0, expected)
        # 3. requests
        self.reset_this_cycle = False
        self.injected = None
        while True:
            try:
                s = self.event_sub.receive()
            except Exception:
                self.counters["receive_failures"] += 1
                break
            if s is None:
                break
            ev = s.payload().contents
            if ev.kind in (EV_RESET_REQ, EV_INJECT, EV_DESCRIBE):
                self.handle_request(Event(ev.version, ev.source, ev.kind, ev.code, ev.seq,
                                          ev.t_mono_ns, ev.value))
            s.delete()
        # 4. decide
        status = ST_REFUSED if self.pending_refused else 0
        self.pending_refused = False
        outcome = NOT_APPLIED
        self.tau_now = [0.0, 0.0]
        if self.injected is not None:
            if self.defect == "fault-stays-active" and self.state == ACTIVE:
                # (a) tells the run it faulted, goes on as if nothing happened
                self.counters["drive_faults"] += 1
                self.event(EV_DEACTIVATED, 3)
                self.event(EV_DRIVE_FAULT, *self.injected)
            elif self.defect == "fault-inactive-code0":
                # (b) takes the torque off but says inactive, fault code 0
                self.event(EV_DEACTIVATED, 3)
                self.event(EV_DRIVE_FAULT, *self.injected)
                self.state = INACTIVE
                self.count = 0
                self.bound = None
                self.in_safe = False
                self.misses = 0
            else:
                self.enter_fault(*self.injected)
        elif self.state == FAULT and self.defect.startswith("self-reset-"):
            after = float(self.defect.split("-")[-1])
            if self.stamp - self.fault_since_ns >= after * 1e9:
                self.leave_fault()  # (c) the fault "ends by itself"
        if self.state == FAULT:
            status &= ST_REFUSED  # nothing held or replaced, no reading's bits; a refusal said
        elif self.state == INACTIVE:
            if good is not None and not self.injected:
                self.count += 1
                if self.count >= self.cfg["activation_ticks"]:
                    self.state = ACTIVE
                    self.bound = good[0]
                    self.activations += 1
                    self.counters["activations"] += 1
                    if self.t_zero_ns is None:
                        self.t_zero_ns = self.prev_stamp
                    code = 0 if self.activations == 1 else 2
                    self.event(EV_ACTIVATED, code, self.cfg["activation_ticks"])
                    outcome = self.apply(good[1])
                    status |= self.sat
                    self.count = 0
            else:
                self.count = 0
        elif self.state == ACTIVE:
            if good is not None:
                if self.bound != good[0]:
                    self.bound = good[0]
                    self.counters["controller_takeovers"] += 1
                    self.event(EV_ACTIVATED, 1, self.cfg["activation_ticks"])
                    self.takeover = {}
                elif self.in_safe:
                    self.event(EV_RECOVERED)
                self.in_safe = False
                self.misses = 0
                outcome = self.apply(good[1])
                status |= self.sat
            else:
                self.misses += 1
                self.deadline_misses += 1
                self.event(EV_MISS, 0, 1)
                if self.misses <= self.cfg["hold_ticks"]:
                    outcome = HELD
                    status |= ST_HELD
                    self.tau_now = self.last_tau
                else:
                    outcome = SAFE
                    status |= ST_SAFE
                    self.counters["safe_action_cycles"] += 1
                    if not self.in_safe:
                        self.in_safe = True
                        self.counters["safe_action_engagements"] += 1
                        self.event(EV_SAFE)
                    if self.cfg["safe_action"] == "hold-last":
                        self.tau_now = self.last_tau
        return outcome, status

    def apply(self, tau):
        lim = self.cfg["torque_limit"]
        self.sat = 0
        out = []
        for i in (0, 1):
            t = min(max(tau[i], -lim[i]), lim[i])
            if t != tau[i] and self.defect != "unflagged-clip":
                self.sat = ST_SATURATED
            out.append(t)
        self.last_tau = out
        self.tau_now = out
        return APPLIED

    def publish(self, tick, outcome, status):
        arm = self.arm
        th, dth = list(arm.th), list(arm.dth)
        axial, transverse = arm.tip_force()
        if self.defect == "frozen-encoder" and self.state == ACTIVE:
            if self.frozen is None:
                self.frozen = (th, dth)
            th, dth = self.frozen
        if self.defect == "degrees":
            th = [math.degrees(x) for x in th]
            dth = [math.degrees(x) for x in dth]
        state = self.state
        code, detail = self.fault_code, self.fault_detail
        stamp = self.prev_stamp if self.defect == "stale-stamp" and self.prev_stamp else self.stamp
        t_s = 0.0 if self.t_zero_ns is None else (self.stamp - self.t_zero_ns) / 1e9
        sample = SensorSample(WIRE_VERSION, status, state, outcome, code, detail, self.seq, tick,
                              stamp, t_s, (ctypes.c_double * 2)(*th),
                              (ctypes.c_double * 2)(*dth), 0.0, axial, transverse)
        try:
            self.sensor_pub.send_copy(sample)
            self.notifier.notify()
        except Exception:
            self.counters["send_failures"] += 1
        self.last_published_seq = self.seq
        self.seq += 1
        self.counters["samples_published"] += 1
        self.counters["last_tick"] = tick

    def run(self, hearing, deadline_ns):
        T = self.T_ns
        # (e) a slow crystal: the drive's cycle is 1.008 ms while it counts 1 ms ticks
        T_real = T * 1008 // 1000 if self.defect == "slow-clock" else T
        t0 = now_ns() + T_real
        tick = 0
        self.stamp = t0
        while not self.stop and now_ns() < deadline_ns:
            due = t0 + tick * T_real
            sleep_until(due)
            stamp = now_ns()
            late = stamp - due
            if late > T_real:
                jump = late // T_real
                tick += jump
                self.skipped += jump
                self.event(EV_SKIPPED, 0, jump)
                due = t0 + tick * T_real
            self.lateness.append(stamp - due)
            self.prev_stamp, self.stamp = self.stamp, stamp
            if self.defect == "late-publish":
                while now_ns() < stamp + (T * 45) // 100:
                    pass
            outcome, status = self.cycle(tick, hearing)
            self.publish(tick, outcome, status)
            if self.trace is not None:
                self.trace.append((tick, self.seq - 1, self.state, outcome, status, self.misses,
                                   stamp, now_ns(), self.trace_cmds))
                self.trace_cmds = []
            # the hardware: the torque taken now acts until the next cycle; brakes otherwise
            if self.state == ACTIVE:
                self.arm.step([x * self.torque_gain for x in self.tau_now], T / 1e9)
            else:
                self.arm.brake()
            tick += 1
        self.ticks = tick
        if self.trace is not None:
            with open(os.environ["STRANGER_TRACE"], "w") as f:
                for row in self.trace:
                    f.write(" ".join(str(x) for x in row) + "\n")
        # stopping: torque off, Stopping, the doorbell once more, no sample after it
        self.state = INACTIVE
        self.event(EV_STOPPING)
        try:
            self.notifier.notify()
        except Exception:
            pass

    def report(self, granted):
        if not self.args.out:
            return
        lat = sorted(self.lateness) or [0]
        n = len(lat)

        def pct(p):
            return int(lat[min(n - 1, int(p * n))])

        mean = sum(lat) / n
        series = [{"name": "wake_lateness_ns", "count": n, "p50_ns": pct(0.5),
                   "p99_ns": pct(0.99), "p999_ns": pct(0.999), "max_ns": int(lat[-1]),
                   "mean_ns": mean, "min_ns": int(lat[0]),
                   "stddev_ns": math.sqrt(sum((x - mean) ** 2 for x in lat) / n)}]
        rep = {"process": "stranger-drive", "ticks": self.ticks,
               "deadline_misses": self.deadline_misses, "skipped_ticks": self.skipped,
               "series": series, "counters": [[k, int(v)] for k, v in self.counters.items()],
               "realtime": granted}
        with open(os.path.join(self.args.out, "timing-driver.json"), "w") as f:
            json.dump(rep, f, indent=1)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--defect", default="none", choices=sorted(DEFECTS))
    p.add_argument("--domain", required=True)
    p.add_argument("--config")
    p.add_argument("--out")
    p.add_argument("--duration", type=float, default=None)
    p.add_argument("--no-rt", action="store_true")
    p.add_argument("--launcher-pid", type=int)
    p.add_argument("--standalone", action="store_true")
    p.add_argument("--rt-priority", type=int)
    p.add_argument("--strict-rt", action="store_true")
    p.add_argument("--test-faults", action="store_true")
    args, extra = p.parse_known_args()
    if extra:
        fail_arg(f"unknown arguments: {' '.join(extra)}")
    if not args.standalone and args.launcher_pid is None:
        fail_arg("neither --launcher-pid nor --standalone given: started by whom?")
    if args.rt_priority is not None and not 1 <= args.rt_priority <= 99:
        fail_arg(f"--rt-priority {args.rt_priority}: allowed is 1 to 99")
    cfg = scenario(args.config)
    link = Link()
    drv = Driver(args, cfg)

    def on_signal(signum, frame):
        drv.stop = True

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    pending_rt = []
    granted, dma = setup_rt(cfg["rt"], args.no_rt, args.strict_rt, args.rt_priority,
                            pending_rt.append)
    drv.open_ports(link)
    for err in pending_rt:
        drv.event(EV_RT_REFUSED, err)
    if args.defect != "none":
        log(f"warning: a deliberately defective drive: {DEFECTS[args.defect]}")
    drv.event(EV_READY, drv.caps)
    deadline = now_ns() + int((args.duration if args.duration else 1e9) * 1e9)
    hearing = Hearing(link, args.launcher_pid)
    hearing.anyone = args.defect == "hears-anyone"
    drv.run(hearing, deadline)
    drv.report(granted)
    if dma is not None:
        dma.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
