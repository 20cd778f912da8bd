#!/usr/bin/env python3
"""A flexhil motor driver in Python: a rigid two-link arm pressing on a compliant wall.

Proof that `docs/driver-contract.md` and the C header suffice to write a driver without reading
Rust: `flexhil run --driver "target/py-venv/bin/python drivers/python/flexhil_driver.py"` runs
it in the emulator's place against the real controller and recorder. It needs the official
iceoryx2 binding (`pip install iceoryx2==0.10.0`, the version of the Rust crate), which
`scripts/py-venv` installs into target/py-venv.

What it implements of the contract: the services and QoS, one sensor sample per cycle with
`seq` +1, the doorbell, the lifecycle (inactive with the arm held until `activation_ticks`
consecutive on-time commands, then active, bound to the publisher that activated it), the
deadline policy (a command counts only if it answers the last sample and is finite; else hold
`hold_ticks` cycles, then the safe action; a new controller takes over in the safe action),
the outcome and status bits in every sample, the guards on its own readings, the fault path
(a fault takes the torque off at once and stays until a `ResetRequest`, then a new activation;
with `--test-faults` an `InjectFault` request faults it), the requests' answers, and the
Ready/Activated/.../Stopping events. The cycle itself is `flexhil_host.Host`, step by step the
Rust host's (crates/driver/src/host.rs), and runs the contract's table of cycles
(crates/driver/tests/cycle_table.json) in drivers/python/test_cycle_table.py; this file is
the arm (`RigidArm`, with the Rust `Drive` trait's calls), the iceoryx2 ports and the loop,
with the real-time set-up of `[hil.plant_rt]` (`RealTime`) and the report, `timing-driver.json`,
whose `realtime` record says what it was granted.

The arm is the paper's two links made rigid (link 2 a uniform rod with the tip mass, no
flexible modes: w_E = 0) and the surface a unilateral spring-damper wall, integrated with
semi-implicit Euler in substeps. It is a mock of a real drive, not the emulator's physics.

`--fault DEFECT` breaks it on purpose, for the conformance checker's tests (`flexhil
check-driver`): `skip-seq`, `ignore-withheld`; a broken fault path (`fault-event-only`: it
says DriveFault but stays active and applies the torque; `fault-inactive-code0`: it takes the
torque off but reports inactive, fault code 0); a fault that ends by itself (`self-reset-0.5`,
`self-reset-1.5`, s); `half-torque` (applies half the torque it reports); `clock-1pct` (its
clock runs 1 % slow: cycles of 1.01 ms stamped as 1 ms); `late-publish` (publishes half a
period after its wake stamp); `doorbell-1-in-10` (rings the doorbell for one sample in ten:
the controller must find the others by itself); `nan-read` (its encoders read NaN joint angles
from t = 1.5 s for 3.5 s, and its guard, broken, publishes them: the run must judge the state
it cannot trust).
"""

import argparse
import gc
import json
import math
import os
import select
import signal
import socket
import sys
import time
import tomllib
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import flexhil_wire as w  # noqa: E402
from flexhil_host import Command, Host, HostError, Measurement  # noqa: E402

try:
    import iceoryx2 as iox2  # noqa: E402
except ModuleNotFoundError:
    iox2 = None  # the arm and the cycle run without it (their tests); main() says what to do

C = w.CONST
DEFECTS = [
    "none", "skip-seq", "ignore-withheld", "fault-event-only", "fault-inactive-code0",
    "self-reset-0.5", "self-reset-1.5", "half-torque", "clock-1pct", "late-publish",
    "doorbell-1-in-10", "nan-read",
]
NAN_READ_S = (1.5, 3.5)  # the `nan-read` defect: from t = 1.5 s, for 3.5 s


def parse_args():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--domain", required=True)
    p.add_argument("--config")
    p.add_argument("--out")
    p.add_argument("--duration", type=float)
    p.add_argument("--no-rt", action="store_true", help="request no real-time setting at all")
    p.add_argument("--rt-priority", type=int, help="SCHED_FIFO priority 1-99 (the scenario's otherwise)")
    p.add_argument("--strict-rt", action="store_true", help="exit 1 when a real-time setting is refused")
    who = p.add_mutually_exclusive_group(required=True)
    who.add_argument("--launcher-pid", type=int, help="hear only processes this launcher started")
    who.add_argument("--standalone", action="store_true", help="started by hand: hear anyone")
    p.add_argument("--test-faults", action="store_true", help="honour InjectFault requests")
    p.add_argument("--fault", choices=DEFECTS, default="none")
    a = p.parse_args()
    if a.duration is not None and not (a.duration > 0 and math.isfinite(a.duration)):
        p.error(f"--duration {a.duration}: allowed: a number of seconds > 0")
    if a.rt_priority is not None and not 1 <= a.rt_priority <= 99:
        p.error(f"--rt-priority {a.rt_priority}: allowed: 1 to 99")
    return a


def settings(path):
    """What a driver reads of the scenario file (the launcher validated all of it)."""
    s = {}
    if path:
        with open(path, "rb") as f:
            s = tomllib.load(f)
    hil = s.get("hil", {})
    dl = hil.get("deadline", {})
    plant = s.get("plant", {})
    contact = s.get("contact", {})
    init = s.get("initial", {})
    return dict(
        period_s=s.get("timing", {}).get("control_period_s", 1e-3),
        activation_ticks=max(1, hil.get("activation_ticks", 20)),
        hold_ticks=dl.get("hold_ticks", 3),
        safe_zero=dl.get("safe_action", "zero-torque") == "zero-torque",
        l1=plant.get("l1_m", 0.45),
        l2=plant.get("l2_m", 0.38),
        j1=plant.get("j1_kg_m2", 0.3),
        mh=plant.get("mh_kg", 0.2),
        jh=plant.get("jh_kg_m2", 0.05),
        rho=plant.get("rho_kg_per_m", 0.17),
        m2=plant.get("m2_kg", 0.2),
        tau_max=plant.get("torque_limit_n_m", [20.0, 20.0]),
        a=contact.get("a", 1.0),
        b=contact.get("b", 1.0),
        c=contact.get("c_m", 1.0),
        theta1=init.get("theta1_rad", 0.4),
        plant_rt=hil.get("plant_rt", DEFAULT_PLANT_RT),
    )


# a scenario without [hil.plant_rt] asks this (the contract's "Real-time options"); a table
# that omits a key means that setting off (no fifo_priority: the default scheduler)
DEFAULT_PLANT_RT = {"fifo_priority": 80, "mlockall": True, "dma_latency_zero": True}


class RealTime:
    """The real-time settings asked (`[hil.plant_rt]`, `--rt-priority`, `--no-rt`), applied as
    the Rust host applies them, and what was granted: the contract's record, measured."""

    def __init__(self, asked, args):
        asked = {} if args.no_rt else dict(asked)
        if args.rt_priority is not None and not args.no_rt:
            asked["fifo_priority"] = args.rt_priority
        self.asked, self.strict = asked, args.strict_rt or asked.get("strict", False)
        self.locked, self.dma, self.refused = False, None, []  # refused: (setting, errno, reason)

    def apply(self):
        """Each setting asked; a refusal is a warning (strict: the first one is an error)."""
        a = self.asked
        if a.get("mlockall"):
            self.locked = self.attempt("mlockall", mlockall)
        if a.get("cpu") is not None:
            self.attempt(f"pinning to CPU {a['cpu']}", lambda: os.sched_setaffinity(0, {a["cpu"]}))
        if a.get("fifo_priority") is not None:
            p = a["fifo_priority"]
            self.attempt(f"SCHED_FIFO priority {p}",
                         lambda: os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(p)))
        if a.get("dma_latency_zero"):
            self.attempt("/dev/cpu_dma_latency = 0", self.hold_dma_latency)

    def attempt(self, setting, call):
        try:
            call()
            return True
        except OSError as e:
            if self.strict:
                sys.exit(f"error: {setting} refused: {e.strerror}")
            print(f"warning: {setting} refused: {e.strerror} (continuing without it; use strict "
                  "mode to fail)", file=sys.stderr)
            self.refused.append((setting, e.errno or 0, e.strerror))
            return False

    def hold_dma_latency(self):
        f = open("/dev/cpu_dma_latency", "wb", buffering=0)  # held open for the process's life
        f.write((0).to_bytes(4, sys.byteorder, signed=True))
        self.dma = f

    def granted(self):
        """The contract's `realtime` record: the scheduler, priority and CPUs as the kernel
        has them now, the memory lock, the DMA latency held, each refusal."""
        policies = {os.SCHED_OTHER: "SCHED_OTHER", os.SCHED_FIFO: "SCHED_FIFO",
                    os.SCHED_RR: "SCHED_RR", os.SCHED_BATCH: "SCHED_BATCH",
                    os.SCHED_IDLE: "SCHED_IDLE"}
        policy = os.sched_getscheduler(0) & ~getattr(os, "SCHED_RESET_ON_FORK", 0)
        return dict(
            scheduler=policies.get(policy, "SCHED_OTHER"),
            priority=os.sched_getparam(0).sched_priority,
            cpus=sorted(os.sched_getaffinity(0)),
            mlockall=self.locked,
            dma_latency_us=0 if self.dma is not None else None,
            refused=[f"{s}: {why}" for s, _, why in self.refused],
        )


def mlockall():
    """mlockall(MCL_CURRENT | MCL_FUTURE) through libc; OSError when refused."""
    import ctypes
    libc = ctypes.CDLL(None, use_errno=True)
    if libc.mlockall(1 | 2) != 0:
        e = ctypes.get_errno()
        raise OSError(e, os.strerror(e))


def write_report(out, host, rt):
    """timing-driver.json (docs/driver-contract.md, "Counters and reports"): the cycles, the
    verdict's counters by their names, and what the process was granted of real time."""
    if not out:
        return
    c = host.counters()
    names = ("samples_published", "safe_action_engagements", "commands_refused",
             "commands_foreign", "commands_outside_run", "version_mismatches", "send_failures",
             "receive_failures", "safe_action_cycles", "commands_ignored",
             "controller_takeovers", "activations", "drive_faults", "fault_resets")
    report = dict(
        process="python-driver", ticks=host.seq, deadline_misses=c["deadline_misses"],
        skipped_ticks=c["skipped_ticks"], series=[], counters=[[n, c[n]] for n in names],
        realtime=rt.granted(),
    )
    path = Path(out) / "timing-driver.json"
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(report, indent=2))
    os.replace(tmp, path)


class RigidArm:
    """Two rigid links on a compliant wall: the drive's 'hardware', with the Rust `Drive`
    trait's calls (flexhil_host.Host drives it). `half_torque` (the defect): it applies half
    the torque it reports."""

    K_N_PER_M = 1.0e5  # wall stiffness: 0.1 mm at 10 N
    D_N_S_PER_M = 1500.0  # wall damping, about critical: the paper law assumes a rigid surface
    SUBSTEPS = 10

    def __init__(self, s, half_torque=False, nan_read=False):
        self.s, self.half_torque, self.nan_read, self.t_s = s, half_torque, nan_read, 0.0
        self.wake, self.dt = None, 0.0
        n = math.hypot(s["a"], s["b"])
        self.a, self.b, self.c = s["a"] / n, s["b"] / n, s["c"] / n
        rod = s["rho"] * s["l2"]
        self.m2 = rod + s["m2"]
        self.lc2 = (rod * s["l2"] / 2 + s["m2"] * s["l2"]) / self.m2
        self.i2 = rod * s["l2"] ** 2 / 3 + s["m2"] * s["l2"] ** 2 + s["jh"]
        # on the wall at theta1: the branch of the spec's closed form for Psi
        t1 = s["theta1"]
        l1, l2 = s["l1"], s["l2"]
        arg = (self.c - l1 * (self.a * math.cos(t1) + self.b * math.sin(t1))) / l2
        phi = math.pi - math.asin(max(-1.0, min(1.0, arg))) - math.atan2(self.a, self.b)
        self.th = [t1, phi - t1]
        self.dth = [0.0, 0.0]
        self.f_n = 0.0
        self.saturated = False

    def tip(self, th):
        l1, l2 = self.s["l1"], self.s["l2"]
        phi = th[0] + th[1]
        return (l1 * math.cos(th[0]) + l2 * math.cos(phi), l1 * math.sin(th[0]) + l2 * math.sin(phi))

    def step(self, tau, dt):
        lim = self.s["tau_max"]
        sat = [max(-lim[i], min(lim[i], tau[i])) for i in range(2)]
        self.saturated = sat != list(tau)
        h = dt / self.SUBSTEPS
        l1, l2 = self.s["l1"], self.s["l2"]
        for _ in range(self.SUBSTEPS):
            t1, t2 = self.th
            d1, d2 = self.dth
            phi = t1 + t2
            c2, s2 = math.cos(t2), math.sin(t2)
            m11 = self.s["j1"] + (self.s["mh"] + self.m2) * l1**2 + self.i2 + 2 * self.m2 * l1 * self.lc2 * c2
            m12 = self.i2 + self.m2 * l1 * self.lc2 * c2
            m22 = self.i2
            hc = self.m2 * l1 * self.lc2 * s2
            c_1 = -hc * (2 * d1 * d2 + d2 * d2)
            c_2 = hc * d1 * d1
            # wall: penetration of the tip along the normal, force pushing back
            jx = (-l1 * math.sin(t1) - l2 * math.sin(phi), -l2 * math.sin(phi))
            jy = (l1 * math.cos(t1) + l2 * math.cos(phi), l2 * math.cos(phi))
            x, y = self.tip(self.th)
            pen = self.a * x + self.b * y - self.c
            dpen = self.a * (jx[0] * d1 + jx[1] * d2) + self.b * (jy[0] * d1 + jy[1] * d2)
            f = max(0.0, self.K_N_PER_M * pen + self.D_N_S_PER_M * dpen) if pen > 0 else 0.0
            self.f_n = f
            fx, fy = -f * self.a, -f * self.b
            q1 = sat[0] - c_1 + jx[0] * fx + jy[0] * fy
            q2 = sat[1] - c_2 + jx[1] * fx + jy[1] * fy
            det = m11 * m22 - m12 * m12
            a1 = (m22 * q1 - m12 * q2) / det
            a2 = (m11 * q2 - m12 * q1) / det
            self.dth = [d1 + h * a1, d2 + h * a2]
            self.th = [t1 + h * self.dth[0], t2 + h * self.dth[1]]

    # the Drive calls
    def begin_cycle(self, cycle):
        self.dt = (cycle.wake_ns - self.wake) * 1e-9 if self.wake is not None else 0.0
        self.wake, self.t_s = cycle.wake_ns, cycle.t_s

    def activate(self):
        pass

    def write(self, tau, outcome):
        self.step([t * 0.5 for t in tau] if self.half_torque else tau, self.dt)  # half: on purpose
        return None

    def hold(self):
        self.saturated = False  # brakes on: the arm frozen as it is

    def read(self):
        q_ax, q_tr = self.tip_force()
        status = C["FLEXHIL_STATUS_TORQUE_SATURATED"] if self.saturated else 0
        th = self.th
        if self.nan_read and NAN_READ_S[0] <= self.t_s < sum(NAN_READ_S):
            th = [math.nan, math.nan]  # broken on purpose: the encoders read NaN
        return Measurement(th, self.dth, 0.0, q_ax, q_tr, status)

    def safe_stop(self):
        self.dth = [0.0, 0.0]  # torque off, brakes on

    def reset_fault(self):
        return None

    def inject_fault(self, fault):
        return False  # no hardware to fault: the host faults it

    def deactivate(self):
        self.safe_stop()

    def tip_force(self):
        """(axial along -e_a, transverse along e_n) of the wall's force on the tip, N."""
        phi = self.th[0] + self.th[1]
        fx, fy = -self.f_n * self.a, -self.f_n * self.b
        ea, en = (math.cos(phi), math.sin(phi)), (-math.sin(phi), math.cos(phi))
        return -(fx * ea[0] + fy * ea[1]), fx * en[0] + fy * en[1]


class Clock:
    """CLOCK_MONOTONIC, or (the `clock-1pct` defect) a clock that runs 1 % slow."""

    def __init__(self, slow):
        self.rate = 1 / 1.01 if slow else 1.0
        self.origin = time.monotonic_ns()

    def now(self):
        return self.origin + round((time.monotonic_ns() - self.origin) * self.rate)

    def sleep_until(self, t_ns):
        real = self.origin + (t_ns - self.origin) / self.rate
        now = time.monotonic_ns()
        if real > now:
            time.sleep((real - now) * 1e-9)


def pubsub(node, name, t):
    q = w.QOS
    return (
        node.service_builder(iox2.ServiceName.new(name))
        .publish_subscribe(t)
        .subscriber_max_buffer_size(q["max_buffer"])
        .history_size(q["history"])
        .max_subscribers(q["max_subscribers"])
        .max_publishers(q["max_publishers"])
        .max_nodes(q["max_nodes"])
        .enable_safe_overflow(True)
        .open_or_create()
    )


def parent_of(pid):
    """The parent of pid from /proc/<pid>/stat (None: gone). Fields count after the last ')'."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as f:
            stat = f.read()
    except OSError:
        return None
    fields = stat[stat.rindex(b")") + 1 :].split()
    return int(fields[1])


class Link:
    """The identity link to `flexhil run` (docs/driver-contract.md, "Whom a driver hears"): a
    Unix datagram socket inherited from the launcher, its number in FLEXHIL_IDENTITY_FD. The
    driver declares every port it makes (`port <id>`) and waits for the launcher's `ack`;
    the launcher names the run's ports to it (`hear <id>`, `hear-pid <pid>`). Taken once:
    the variable is removed and the socket is not inherited by programs this one starts."""

    ENV = "FLEXHIL_IDENTITY_FD"

    def __init__(self):
        self.sock, self.named, self.pids, self.acked = None, set(), set(), set()
        fd = os.environ.pop(self.ENV, None)
        if fd is None:
            return
        try:
            s = socket.socket(fileno=int(fd))
        except (OSError, ValueError):
            return
        if s.type != socket.SOCK_DGRAM:
            s.detach()
            return
        s.set_inheritable(False)
        s.setblocking(False)
        self.sock = s

    def drain(self):
        """Every message waiting (without blocking)."""
        while self.sock is not None:
            try:
                words = self.sock.recv(64).decode("ascii", "replace").split()
            except (BlockingIOError, InterruptedError):
                return
            if len(words) != 2:
                continue
            kind, value = words
            try:
                if kind == "hear":
                    self.named.add(int(value, 16))
                elif kind == "hear-pid":
                    self.pids.add(int(value))
                elif kind == "ack":
                    self.acked.add(int(value, 16))
            except ValueError:
                continue

    def declare(self, port_id):
        """Declare one of this driver's ports and wait for the launcher's acknowledgement."""
        if self.sock is None:
            return
        self.sock.send(f"port {port_id:032x}".encode("ascii"))
        deadline = time.monotonic() + 5.0
        while port_id not in self.acked:
            if time.monotonic() > deadline:
                sys.exit(
                    f"error: flexhil run did not acknowledge this driver's port within 5 s on "
                    f"its identity link ({self.ENV}): it takes declarations only from the "
                    "process it started (a wrapper script must exec the driver)"
                )
            select.select([self.sock], [], [], 0.02)
            self.drain()
        self.named.add(port_id)  # it hears its own ports too

    def hears(self, origin):
        return origin in self.named or ((origin >> 64) & 0xFFFFFFFF) in self.pids


class Hearing:
    """Whose commands are heard (docs/driver-contract.md, "Whom a driver hears"). Under
    `flexhil run` (an identity link): only the ports the launcher named, an unknown one after
    one more look at the link (at most once a millisecond). Without a link, with
    --launcher-pid P: publishers whose process is P or descends from P, by the pid in bits
    64-95 of the iceoryx2 id (forgeable: a cross-check only); each classified once."""

    def __init__(self, launcher_pid, link=None):
        self.launcher_pid = launcher_pid
        self.link = link if link is not None and link.sock is not None else None
        self.seen = {}
        self.last_look_ns = 0

    def hears(self, publisher_id):
        if self.launcher_pid is None:
            return True
        if self.link is not None:
            if self.link.hears(publisher_id):
                return True
            now = time.monotonic_ns()
            if now - self.last_look_ns < 1_000_000:
                return False
            self.last_look_ns = now
            self.link.drain()
            return self.link.hears(publisher_id)
        v = self.seen.get(publisher_id)
        if v is None:
            pid, v = (publisher_id >> 64) & 0xFFFFFFFF, False
            for _ in range(64):
                if pid == self.launcher_pid:
                    v = True
                    break
                pid = parent_of(pid)
                if not pid:
                    break
            self.seen[publisher_id] = v
        return v


class Ports:
    """The driver's ports of the contract on iceoryx2: what the cycle reads (commands,
    requests) and sends (events, the sensor sample and its doorbell)."""

    def __init__(self, domain, clock, period_ns, late_publish, link):
        config = iox2.config.global_config()
        config.global_cfg.prefix = iox2.FileName.new(f"flexhil_{domain}_")
        self.node = (
            iox2.NodeBuilder.new()
            .name(iox2.NodeName.new("python-driver"))
            .config(config)
            .signal_handling_mode(iox2.SignalHandlingMode.Disabled)
            .create(iox2.ServiceType.Ipc)
        )
        node, q = self.node, w.QOS
        self.sensor = (
            pubsub(node, C["FLEXHIL_SERVICE_SENSOR"], w.SensorSample)
            .publisher_builder()
            .max_loaned_samples(2)
            .create()
        )
        self.command = (
            pubsub(node, C["FLEXHIL_SERVICE_COMMAND"], w.TorqueCommand)
            .subscriber_builder()
            .buffer_size(16)
            .create()
        )
        self.doorbell = (
            node.service_builder(iox2.ServiceName.new(C["FLEXHIL_SERVICE_SENSOR_READY"]))
            .event()
            .max_nodes(q["max_nodes"])
            .max_listeners(q["max_listeners"])
            .max_notifiers(q["max_notifiers"])
            .open_or_create()
            .notifier_builder()
            .create()
        )
        events = pubsub(node, C["FLEXHIL_SERVICE_EVENTS"], w.EventSample)
        self.events, self.event_seq = events.publisher_builder().create(), 0
        # requests to the driver (ResetRequest, InjectFault, DescribeRequest) come on events
        self.requests_sub = events.subscriber_builder().buffer_size(64).create()
        # each port declared to flexhil run before it is used: the run hears only those
        for port in (self.sensor, self.command, self.doorbell, self.events, self.requests_sub):
            link.declare(port.id.value)
        self.clock, self.period_ns, self.late_publish = clock, period_ns, late_publish
        self.quiet_doorbell = False  # the `doorbell-1-in-10` defect

    def commands(self):
        """(publisher id, Command) of each command received since the last cycle."""
        while True:
            smp = self.command.receive()
            if smp is None:
                return
            c = smp.payload().contents
            yield smp.header.publisher_id.value, Command(c.version, c.answers_seq, c.tau_n_m)

    def requests(self):
        """(version, kind, code, value) of each event received since the last cycle."""
        while True:
            req = self.requests_sub.receive()
            if req is None:
                return
            e = req.payload().contents
            yield e.version, e.kind, e.code, e.value

    def emit(self, kind, code=0, value=0.0):
        self.event_seq += 1
        e = w.EventSample(
            version=w.WIRE_VERSION,
            source=C["FLEXHIL_SOURCE_PLANT"],
            kind=C["FLEXHIL_EVENT_" + kind],
            code=code,
            seq=self.event_seq,
            t_mono_ns=time.monotonic_ns(),
            value=value,
        )
        self.events.loan_uninit().write_payload(e).send()

    def send(self, sample, wake):
        if self.late_publish:
            self.clock.sleep_until(wake + self.period_ns // 2)  # broken on purpose: half a period late
        self.sensor.loan_uninit().write_payload(sample).send()
        if self.quiet_doorbell and sample.seq % 10 != 0:
            return  # broken on purpose: the doorbell rings for one sample in ten
        self.doorbell.notify()

    def announce_stop(self):
        """`Stopping`, then one ring more: the controller wakes, reads it, and does not take
        the silence after it for a fault."""
        self.emit("STOPPING")
        self.doorbell.notify()


def main():
    args = parse_args()
    if iox2 is None:
        sys.exit(
            f"error: {sys.executable} has no iceoryx2 Python binding: run scripts/py-venv (it "
            "makes target/py-venv with iceoryx2==0.10.0) and start the driver with "
            "target/py-venv/bin/python"
        )
    s = settings(args.config)
    stop = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.append(1))
    period_ns = round(s["period_s"] * 1e9)
    rt = RealTime(s["plant_rt"], args)
    rt.apply()
    clock = Clock(args.fault == "clock-1pct")
    link = Link()
    ports = Ports(args.domain, clock, period_ns, args.fault == "late-publish", link)
    ports.quiet_doorbell = args.fault == "doorbell-1-in-10"
    host = Host(s, args.test_faults, Hearing(args.launcher_pid, link), args.fault)
    arm = RigidArm(s, half_torque=args.fault == "half-torque", nan_read=args.fault == "nan-read")
    for _, errno, _ in rt.refused:
        ports.emit("RT_REFUSED", errno)
    ports.emit("READY", host.capabilities)
    code = run(host, arm, ports, clock, args.duration, stop)
    write_report(args.out, host, rt)
    c = host.counters()
    print(f"python-driver: {host.seq} samples, {c['deadline_misses']} deadline misses", file=sys.stderr)
    return code


def run(host, arm, ports, clock, duration_s, stop):
    """The cycles, due at t0 + k*T, until a signal or the duration; 1 when the drive refused
    to activate."""
    period_ns = host.period_ns
    t0 = clock.now() + period_ns
    end = t0 + int(duration_s * 1e9) if duration_s else None
    code = 0
    while not stop:
        deadline = t0 + host.k * period_ns
        if end is not None and deadline >= end:
            break
        clock.sleep_until(deadline)
        try:
            host.cycle(arm, ports, deadline, clock.now())
        except HostError as e:
            print(f"python-driver: error: {e}", file=sys.stderr)
            code = 1
            break
    arm.deactivate()
    ports.announce_stop()
    return code



def leave_domain(argv):
    """The last process of a domain removes what is left of it, as the Rust processes do:
    iceoryx2 keeps its node-id counter (`flexhil_<domain>_<hash>_...global_mgmt` in /dev/shm)
    after the last node has gone. Only when no node of the domain is alive, and only files
    named as iceoryx2 names them (the prefix, then a 40-digit hash)."""
    domain = next((b for a, b in zip(argv, argv[1:]) if a == "--domain"), None)
    if domain is None:
        return
    prefix = f"flexhil_{domain}_"
    config = iox2.config.global_config()
    config.global_cfg.prefix = iox2.FileName.new(prefix)
    try:
        if iox2.Node.list(iox2.ServiceType.Ipc, config):
            return  # another process of the domain is still there: its files stay
    except Exception:  # the domain cannot be listed: leave it as it is
        return
    for name in os.listdir("/dev/shm"):
        rest = name[len(prefix):]
        if name.startswith(prefix) and len(rest) > 40 and all(
            c in "0123456789abcdef" for c in rest[:40]
        ) and rest[40] in "_.":
            try:
                os.remove(os.path.join("/dev/shm", name))
            except OSError:
                pass


if __name__ == "__main__":
    code = main()
    gc.collect()  # the node and its ports are gone before the domain is listed
    leave_domain(sys.argv)
    sys.exit(code)
