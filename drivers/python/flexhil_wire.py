"""The flexhil wire contract for Python drivers, read from the C header.

The ctypes layouts and constants below are not written by hand: they are parsed at import time
from `crates/wire/include/flexhil_wire.h` (or the file named by `FLEXHIL_WIRE_H`), the header
that a test checks field by field against the Rust types. So a Python driver speaks exactly the
layout the rest of the rig does.
"""

import ctypes
import os
import re
from pathlib import Path

HEADER = Path(
    os.environ.get(
        "FLEXHIL_WIRE_H",
        Path(__file__).resolve().parents[2] / "crates" / "wire" / "include" / "flexhil_wire.h",
    )
)

_CTYPES = {"uint32_t": ctypes.c_uint32, "uint64_t": ctypes.c_uint64, "double": ctypes.c_double}


def _strip_comments(text: str) -> str:
    return re.sub(r"/\*.*?\*/", "", text, flags=re.S)


def _int_value(expr: str) -> int:
    # integer literals with a 'u' suffix, shifts and parentheses only
    expr = re.sub(r"\b(0x[0-9a-fA-F]+|\d+)u\b", r"\1", expr)
    if not re.fullmatch(r"[0-9a-fA-Fx()<\s]+", expr):
        raise ValueError(f"unsupported #define value {expr!r} in {HEADER}")
    return int(eval(expr, {"__builtins__": {}}))  # noqa: S307 - digits, shifts, parens only


def parse(text: str):
    """(constants, structs) of the header text: `#define` values and ctypes classes."""
    text = _strip_comments(text)
    consts = {}
    for name, value in re.findall(r"^#define\s+(FLEXHIL_\w+)\s+(.+?)\s*$", text, flags=re.M):
        if name == "FLEXHIL_WIRE_H":
            continue
        consts[name] = value.strip('"') if value.startswith('"') else _int_value(value)
    structs = {}
    for body, name in re.findall(r"typedef struct \{(.*?)\}\s*(\w+);", text, flags=re.S):
        fields = []
        for ctype, field, count in re.findall(r"(\w+)\s+(\w+)(?:\[(\d+)\])?\s*;", body):
            t = _CTYPES[ctype]
            fields.append((field, t * int(count) if count else t))
        structs[name] = fields
    return consts, structs


CONST, _STRUCTS = parse(HEADER.read_text())
WIRE_VERSION = CONST["FLEXHIL_WIRE_VERSION"]


def _struct(c_name: str, type_name: str):
    cls = type(
        c_name,
        (ctypes.Structure,),
        {"_fields_": _STRUCTS[c_name], "type_name": staticmethod(lambda: type_name)},
    )
    return cls


SensorSample = _struct("flexhil_sensor_sample_t", CONST["FLEXHIL_SENSOR_SAMPLE_TYPE_NAME"])
TorqueCommand = _struct("flexhil_torque_command_t", CONST["FLEXHIL_TORQUE_COMMAND_TYPE_NAME"])
EventSample = _struct("flexhil_event_t", CONST["FLEXHIL_EVENT_TYPE_NAME"])

# The contract's QoS (docs/driver-contract.md; crates/wire/src/ports.rs `qos`).
QOS = dict(
    max_buffer=1024,
    history=0,
    max_subscribers=8,
    max_publishers=8,
    max_nodes=16,
    max_listeners=4,
    max_notifiers=4,
)
