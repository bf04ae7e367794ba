#!/usr/bin/python3
"""python-can udp_multicast <-> finhil udp backend, both directions (run inside tools/netns/confine.sh).

C++ -> python: `finhil can send` frames; a python-can udp_multicast bus receives and compares them.
python -> C++: python-can sends; `finhil can dump` shows them, `finhil can log` records them in candump format,
read back with python-can's CanutilsLogReader.
Exit 0 on success, 1 on a mismatch, 77 if python-can/msgpack are missing.
"""
import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time

try:
    import can
    import msgpack  # noqa: F401  (python-can's udp_multicast needs it)
except ImportError as e:  # pragma: no cover
    print(f"SKIP: {e}", file=sys.stderr)
    sys.exit(77)


def frames():
    return [
        can.Message(arbitration_id=0x080, data=bytes(range(8)), is_extended_id=False),
        can.Message(arbitration_id=0x181, data=b"\xde\xad\xbe\xef", is_extended_id=False),
        can.Message(arbitration_id=0x1ABCDEF0, data=b"\x00\x11", is_extended_id=True),
        can.Message(arbitration_id=0x701, is_remote_frame=True, dlc=1, is_extended_id=False),
        can.Message(arbitration_id=0x123, data=bytes(range(12)), is_fd=True, bitrate_switch=True, is_extended_id=False),
        can.Message(arbitration_id=0x7FF, data=b"", is_extended_id=False),
    ]


def cansend_text(m):
    ident = f"{m.arbitration_id:08X}" if m.is_extended_id else f"{m.arbitration_id:03X}"
    if m.is_remote_frame:
        return f"{ident}#R{m.dlc if m.dlc else ''}"
    if m.is_fd:
        return f"{ident}##{1 if m.bitrate_switch else 0}{bytes(m.data).hex().upper()}"
    return f"{ident}#{bytes(m.data).hex().upper()}"


def same(a, b):
    return (a.arbitration_id == b.arbitration_id and a.is_extended_id == b.is_extended_id
            and a.is_remote_frame == b.is_remote_frame and a.is_fd == b.is_fd
            and (not a.is_fd or a.bitrate_switch == b.bitrate_switch)
            and a.dlc == b.dlc and (a.is_remote_frame or bytes(a.data) == bytes(b.data)))


def wait_listening(proc, what, timeout=5.0):
    deadline = time.time() + timeout
    while time.time() < deadline:
        line = proc.stderr.readline()
        if not line:
            break
        if "listening on" in line:
            return
    raise RuntimeError(f"{what} did not start listening")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--finhil", required=True)
    ap.add_argument("--group", default="239.74.163.2")
    ap.add_argument("--port", type=int, default=43113)
    a = ap.parse_args()
    uri = f"udp://{a.group}:{a.port}"
    failures = 0
    bus = can.Bus(interface="udp_multicast", channel=a.group, port=a.port, fd=True)
    try:
        # ---- C++ -> python ----
        expected = frames()
        subprocess.run([a.finhil, "can", "send", uri + "?node=5"] + [cansend_text(m) for m in expected],
                       check=True, timeout=20)
        got = []
        deadline = time.time() + 5
        while len(got) < len(expected) and time.time() < deadline:
            m = bus.recv(timeout=0.2)
            if m is not None:
                got.append(m)
        if len(got) != len(expected):
            print(f"FAIL C++->python: received {len(got)} of {len(expected)} frames", file=sys.stderr)
            failures += 1
        for e, g in zip(expected, got):
            if not same(e, g):
                print(f"FAIL C++->python: sent {e} received {g}", file=sys.stderr)
                failures += 1
            elif g.channel != 5:
                print(f"FAIL C++->python: channel {g.channel!r}, expected the sender node 5", file=sys.stderr)
                failures += 1
        print(f"C++ -> python: {len(got)} frames ok" if failures == 0 else "C++ -> python: FAILED")

        # ---- python -> C++ (dump and log) ----
        log_path = os.path.join(tempfile.mkdtemp(prefix="finhil-interop-"), "bus.log")
        dump = subprocess.Popen([a.finhil, "can", "dump", uri, "--duration", "20"], stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
        log = subprocess.Popen([a.finhil, "can", "log", uri, log_path, "--duration", "20", "--iface", "vcan0"],
                               stderr=subprocess.PIPE, text=True)
        wait_listening(dump, "finhil can dump")
        wait_listening(log, "finhil can log")
        for m in expected:
            bus.send(m)
        time.sleep(0.5)
        for p in (dump, log):
            p.send_signal(signal.SIGINT)
        out, _ = dump.communicate(timeout=10)
        log.communicate(timeout=10)
        lines = [l for l in out.splitlines() if l.strip()]
        if len(lines) != len(expected):
            print(f"FAIL python->C++ dump: {len(lines)} lines, expected {len(expected)}:\n{out}", file=sys.stderr)
            failures += 1
        for e, l in zip(expected, lines):
            ident = f"{e.arbitration_id:08X}" if e.is_extended_id else f"{e.arbitration_id:03X}"
            if ident not in l:
                print(f"FAIL python->C++ dump: '{l}' lacks id {ident}", file=sys.stderr)
                failures += 1
        logged = list(can.io.CanutilsLogReader(log_path))
        if len(logged) != len(expected):
            print(f"FAIL python->C++ log: {len(logged)} records, expected {len(expected)}", file=sys.stderr)
            failures += 1
        for e, g in zip(expected, logged):
            if not same(e, g):
                print(f"FAIL python->C++ log: sent {e} logged {g}", file=sys.stderr)
                failures += 1
            if g.channel != "vcan0" or not (time.time() - 60 < g.timestamp < time.time() + 1):
                print(f"FAIL python->C++ log: channel/timestamp of {g}", file=sys.stderr)
                failures += 1
        print(f"python -> C++: {len(lines)} dumped, {len(logged)} logged" + ("" if failures == 0 else " FAILED"))
    finally:
        bus.shutdown()
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
