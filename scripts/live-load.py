#!/usr/bin/env python3
"""Load on the live view of `flexhil run --live`, for docs/performance.md: the standard library only.

usage: live-load.py big HOST:PORT [--count 10] [--mib 48] [--frame-mib 8] [--hold S]
       live-load.py many HOST:PORT [--count 200] [--hold S] [--stall]

`big`: COUNT viewers each upgrade, then send one text message of MIB MiB (in frames of
FRAME_MIB MiB) and hold its last byte pending for HOLD s. `many`: COUNT viewers each upgrade, subscribe to every channel the
server advertises and read (or, with --stall, read nothing more) for HOLD s. Prints one JSON
line: how many upgraded, how many were refused and with which status.
"""

import argparse
import base64
import json
import os
import selectors
import socket
import struct
import sys
import time


def upgrade(addr, timeout=10.0):
    host, port = addr.rsplit(":", 1)
    s = socket.create_connection((host, int(port)), timeout=timeout)
    key = base64.b64encode(os.urandom(16)).decode()
    s.sendall(
        (
            f"GET / HTTP/1.1\r\nHost: {addr}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
            f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n"
            "Sec-WebSocket-Protocol: foxglove.sdk.v1\r\n\r\n"
        ).encode()
    )
    head = b""
    while b"\r\n\r\n" not in head:
        b = s.recv(4096)
        if not b:
            break
        head += b
    status = head.split(b"\r\n", 1)[0].decode(errors="replace")
    rest = head.split(b"\r\n\r\n", 1)[1] if b"\r\n\r\n" in head else b""
    return s, status, rest


def frame(payload, opcode=1, length=None, fin=True):
    n = len(payload) if length is None else length
    h = bytes([(0x80 if fin else 0) | opcode])
    if n < 126:
        h += bytes([0x80 | n])
    elif n < 1 << 16:
        h += bytes([0x80 | 126]) + struct.pack("!H", n)
    else:
        h += bytes([0x80 | 127]) + struct.pack("!Q", n)
    return h + b"\0\0\0\0" + payload  # a zero mask: the payload as is


def read_frames(s, buf, want):
    """Read server frames until `want(opcode, payload)` is true; (found, buf)."""
    while True:
        while len(buf) >= 2:
            n = buf[1] & 0x7F
            off = 2
            if n == 126:
                if len(buf) < 4:
                    break
                n, off = struct.unpack("!H", buf[2:4])[0], 4
            elif n == 127:
                if len(buf) < 10:
                    break
                n, off = struct.unpack("!Q", buf[2:10])[0], 10
            if len(buf) < off + n:
                break
            op, payload, buf = buf[0] & 0x0F, buf[off : off + n], buf[off + n :]
            if want(op, payload):
                return True, buf
        b = s.recv(1 << 16)
        if not b:
            return False, buf
        buf += b


def big(a):
    conns, refused = [], {}
    for _ in range(a.count):
        try:
            s, status, rest = upgrade(a.addr)
        except OSError as e:
            refused[str(e)] = refused.get(str(e), 0) + 1
            continue
        if " 101 " not in status + " ":
            refused[status] = refused.get(status, 0) + 1
            continue
        n, f = a.mib << 20, a.frame_mib << 20
        try:
            chunk = b"x" * (1 << 20)
            sent = 0
            while sent < n:
                m = min(f, n - sent)
                s.sendall(frame(b"", 1 if sent == 0 else 0, m, sent + m == n))
                left = m - 1 if sent + m == n else m
                while left > 0:
                    k = min(len(chunk), left)
                    s.sendall(chunk[:k])
                    left -= k
                sent += m
        except OSError as e:
            refused[f"closed while sending: {e}"] = refused.get(f"closed while sending: {e}", 0) + 1
        conns.append((s, rest))
    time.sleep(a.hold)
    closes = {}
    for s, rest in conns:
        s.settimeout(0.5)
        code = close_code(s, rest)
        closes[code] = closes.get(code, 0) + 1
    return {"upgraded": len(conns), "refused": refused, "closed_with": closes}


def close_code(s, rest):
    """The status of the close frame the server sent, if any, else what happened."""
    try:
        found = {}

        def want(op, p):
            if op == 8:
                found["code"] = struct.unpack("!H", p[:2])[0] if len(p) >= 2 else 1005
                return True
            return False

        read_frames(s, rest, want)
        return str(found.get("code", "eof"))
    except OSError as e:
        return type(e).__name__


def many(a):
    sel, refused, up = selectors.DefaultSelector(), {}, 0
    for _ in range(a.count):
        try:
            s, status, rest = upgrade(a.addr)
        except OSError as e:
            refused[str(e)] = refused.get(str(e), 0) + 1
            continue
        if " 101 " not in status + " ":
            refused[status] = refused.get(status, 0) + 1
            s.close()
            continue
        chans = []

        def want(op, p):
            if op == 1:
                m = json.loads(p)
                if m.get("op") == "advertise":
                    chans.extend(c["id"] for c in m["channels"])
                    return True
            return False

        ok, _ = read_frames(s, rest, want)
        if not ok:
            continue
        subs = [{"id": i, "channelId": c} for i, c in enumerate(chans)]
        s.sendall(frame(json.dumps({"op": "subscribe", "subscriptions": subs}).encode()))
        s.setblocking(False)
        sel.register(s, selectors.EVENT_READ)
        up += 1
    got, t_end = 0, time.time() + a.hold
    while time.time() < t_end:
        if a.stall:
            time.sleep(0.1)
            continue
        for k, _ in sel.select(0.1):
            try:
                b = k.fileobj.recv(1 << 16)
            except OSError:
                b = b""
            if not b:
                sel.unregister(k.fileobj)
            got += len(b)
    return {"upgraded": up, "refused": refused, "bytes_read": got}


def main():
    p = argparse.ArgumentParser()
    p.add_argument("mode", choices=["big", "many"])
    p.add_argument("addr")
    p.add_argument("--count", type=int)
    p.add_argument("--mib", type=int, default=48)
    p.add_argument("--frame-mib", type=int, default=8)
    p.add_argument("--hold", type=float, default=3.0)
    p.add_argument("--stall", action="store_true")
    a = p.parse_args()
    a.count = a.count or (10 if a.mode == "big" else 200)
    print(json.dumps(big(a) if a.mode == "big" else many(a)))
    sys.stdout.flush()


if __name__ == "__main__":
    main()
