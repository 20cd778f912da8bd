"""The Python driver's cycle (flexhil_host.Host, driving a fake drive through fake ports: no
iceoryx2, no shared memory) against the contract's table of cycles,
crates/driver/tests/cycle_table.json, which the Rust host's test reads too
(crates/driver/src/host/cycle_table.rs). Every row is checked and every disagreement named;
exit 1 if there is one. Run by `cargo test -p flexhil-driver` (crates/driver/tests/python.rs).
"""

import json
import math
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import flexhil_wire as w  # noqa: E402
from flexhil_host import Command, Fault, Host, HostError, Measurement  # noqa: E402

C = w.CONST
TABLE = HERE.parents[1] / "crates" / "driver" / "tests" / "cycle_table.json"
CONTROLLER, OTHER, STRANGER = 1 << 64 | 11, 2 << 64 | 22, 3 << 64 | 33
ENCODER = Fault(C["FLEXHIL_FAULT_ENCODER"], 0x7305)


def name_of(prefix, code):
    """The header's name of a code: name_of("FLEXHIL_DRIVE_", 2) == "ACTIVE"."""
    names = [k[len(prefix):] for k, v in C.items() if k.startswith(prefix) and v == code]
    return names[0] if names else f"?{code}"


def g(x):
    return f"{x:g}"


class FakeDrive:
    """A drive that does what the row's `drive` says, and writes down each call."""

    def __init__(self):
        self.behaviour, self.reads, self.last_good, self.injected, self.calls = "normal", 0, 0, None, []

    def begin_cycle(self, cycle):
        pass

    def activate(self):
        self.calls.append("activate")
        if self.behaviour == "refuses_activation":
            raise RuntimeError("refused")

    def write(self, tau, outcome):
        self.calls.append(f"write {g(tau[0])} {g(tau[1])} {name_of('FLEXHIL_COMMAND_', outcome)}")
        return Fault(C["FLEXHIL_FAULT_OVERCURRENT"], 0x2310) if self.behaviour == "write_fault" else None

    def hold(self):
        self.calls.append("hold")

    def read(self):
        self.calls.append("read")
        self.reads += 1
        n, b = float(self.reads), self.behaviour
        if b == "read_fault":
            return ENCODER
        theta = [n, -n]
        status = 0
        if b == "non_finite":
            theta[0] = math.nan
        elif b == "implausible":
            theta[0] = 1e4
        elif b in ("saturating", "write_fault"):
            status = C["FLEXHIL_STATUS_TORQUE_SATURATED"]
        elif b == "numerical_bit":
            status = C["FLEXHIL_STATUS_NUMERICAL_FAULT"]
        elif b == "rogue_bits":
            status = C["FLEXHIL_STATUS_TORQUE_SATURATED"] | C["FLEXHIL_STATUS_SAFE_ACTION"] | 1 << 9
        if self.injected is not None:
            f, self.injected = self.injected, None
            return Fault(f.code, 0x7305)
        m = Measurement(theta, (0.0, 0.0), 0.0, 0.0, 0.0, status)
        if m.plausible():
            self.last_good = self.reads
        return m

    def safe_stop(self):
        self.calls.append("safe_stop")

    def reset_fault(self):
        self.calls.append("reset_fault")
        return ENCODER if self.behaviour == "reset_fails" else None

    def inject_fault(self, f):
        # a drive that cannot inject has no such call (a C driver's NULL, the trait's default)
        if self.behaviour not in ("injects", "breaks_promise"):
            return False
        self.calls.append(f"inject {name_of('FLEXHIL_FAULT_', f.code)}")
        if self.behaviour == "injects":
            self.injected = f
        return True


class FakePorts:
    """What a cycle receives (set before it) and what it sends."""

    def __init__(self):
        self.inbox, self.inbox_requests, self.events, self.samples = [], [], [], []

    def commands(self):
        got, self.inbox = self.inbox, []
        yield from got

    def requests(self):
        got, self.inbox_requests = self.inbox_requests, []
        yield from got

    def emit(self, kind, code=0, value=0.0):
        self.events.append((kind, code, float(value)))

    def send(self, sample, wake):
        self.samples.append(sample)


class Hearing:
    """Every publisher but the stranger (a process the run did not start)."""

    def hears(self, origin):
        return origin != STRANGER


def settings(table, row):
    o = dict(table["options"])
    o.update(row.get("options", {}))
    return o, dict(
        period_s=o["period_ns"] * 1e-9,
        activation_ticks=o["activation_ticks"],
        hold_ticks=o["hold_ticks"],
        safe_zero=o["safe_action"] == "zero-torque",
    )


REQUESTS = {
    "reset": ("RESET_REQUEST", 0),
    "reset_encoder": ("RESET_REQUEST", C["FLEXHIL_FAULT_ENCODER"]),
    "reset_other": ("RESET_REQUEST", C["FLEXHIL_FAULT_OVERCURRENT"]),
    "inject_encoder": ("INJECT_FAULT", C["FLEXHIL_FAULT_ENCODER"]),
    "inject_bad": ("INJECT_FAULT", 11),
    "describe": ("DESCRIBE_REQUEST", 0),
}


def commands(kind, exp, tau, rogue):
    """(publisher, Command) of a step's commands, answering `exp`."""
    if kind == "absent":
        return []
    def cmd(answers, t, version=w.WIRE_VERSION):
        assert exp is not None, "a command answers a published sample"
        return Command(version, exp + answers, t)
    return {
        "on_time": [(CONTROLLER, cmd(0, tau))],
        "outside": [(STRANGER, cmd(0, tau))],
        "stale": [(CONTROLLER, cmd(-1, tau))],
        "future": [(CONTROLLER, cmd(1, tau))],
        "duplicate": [(CONTROLLER, cmd(0, tau)), (CONTROLLER, cmd(0, rogue))],
        "nan": [(CONTROLLER, cmd(0, [math.nan, 0.0]))],
        "inf": [(CONTROLLER, cmd(0, [0.0, math.inf]))],
        "version": [(CONTROLLER, cmd(0, tau, version=2))],
        "foreign": [(OTHER, cmd(0, tau))],
        "foreign_nan": [(OTHER, cmd(0, [math.nan, 0.0]))],
        "foreign_first": [(OTHER, cmd(0, rogue)), (CONTROLLER, cmd(0, tau))],
    }[kind]


def step(host, drive, ports, st, tau, table):
    """One cycle of the step `st`: (sample or None, calls, events, counters' growth)."""
    ports.inbox = commands(st.get("command", "absent"), host.expected, tau, table["torque"]["rogue"])
    if "request" in st:
        kind, code = REQUESTS[st["request"]]
        ports.inbox_requests = [(w.WIRE_VERSION, C["FLEXHIL_EVENT_" + kind], code, 0.0)]
    drive.behaviour, drive.calls, ports.events = st.get("drive", "normal"), [], []
    before = host.counters()
    deadline = (host.k + 1) * host.period_ns
    wake = deadline + int(st.get("wake_late_periods", 0.0) * host.period_ns)
    try:
        sample = host.cycle(drive, ports, deadline, wake)
    except HostError:
        sample = None
    after = host.counters()
    grew = {k: after[k] - before[k] for k in table["counters"]}
    return sample, drive.calls, ports.events, grew


def check(table, row):
    """The row's disagreements with what its cycle did (empty: it holds)."""
    _, s = settings(table, row)
    o, _ = settings(table, row)
    host = Host(s, o["test_faults"], Hearing())
    drive, ports = FakeDrive(), FakePorts()
    state = table["states"][row["state"]]
    last = None
    for st in state["steps"]:
        last = step(host, drive, ports, st, table["torque"]["before"], table)[0]
    bad = []
    is_ = [name_of("FLEXHIL_DRIVE_", last.drive_state), name_of("FLEXHIL_COMMAND_", last.command)]
    if is_ != state["is"]:
        bad.append(f"its state is {is_}, the table says {state['is']}")
    answered, good_before = host.expected, drive.last_good
    sample, calls, events, grew = step(host, drive, ports, row, table["torque"]["now"], table)
    want = row["expect"]

    def differs(what, got, wanted):
        if got != wanted:
            bad.append(f"{what}: got {got}, want {wanted}")

    ws = want["sample"]
    if sample is None or ws is None:
        differs("sample", sample is not None, ws is not None)
    else:
        differs("drive_state", name_of("FLEXHIL_DRIVE_", sample.drive_state), ws["drive_state"])
        differs("command", name_of("FLEXHIL_COMMAND_", sample.command), ws["command"])
        bits = sum(C["FLEXHIL_STATUS_" + b] for b in ws["status"])
        differs("status", hex(sample.status), hex(bits))
        differs("fault_code", name_of("FLEXHIL_FAULT_", sample.fault_code), ws["fault_code"])
        differs("fault_detail", sample.fault_detail, ws["fault_detail"])
        theta = float(drive.reads) if ws["reading"] == "this" else float(good_before)
        differs("theta_rad[0]", sample.theta_rad[0], theta)
        differs("ticks", sample.tick - last.tick, ws.get("ticks", 1))
        differs("seq", sample.seq - last.seq, 1)
        if "t_s" in ws and abs(sample.t_s - ws["t_s"]) > 1e-12:
            differs("t_s", sample.t_s, ws["t_s"])
    differs("calls", calls, want["calls"])
    events_want = [(k, c, float(answered) if v == "answered" else float(v)) for k, c, v in want["events"]]
    differs("events", events, events_want)
    grew_want = {k: want["counters"].get(k, 0) for k in table["counters"]}
    for k in want["counters"]:
        assert k in grew_want, f"counter {k} is not in the table's list"
    grew_want["samples_published"] = 1 if sample is not None else 0
    differs("counters", grew, grew_want)
    return bad


def main():
    table = json.loads(TABLE.read_text())
    rows = table["rows"]
    failures = [
        f"row {i} ({row['name']}): {why}" for i, row in enumerate(rows) for why in check(table, row)
    ]
    for f in failures:
        print(f, file=sys.stderr)
    print(f"the Python driver's cycle: {len(rows) - len({f.split(':')[0] for f in failures})} of "
          f"{len(rows)} rows of {TABLE.name} hold")
    return 1 if failures or len(rows) < 30 else 0


if __name__ == "__main__":
    sys.exit(main())
