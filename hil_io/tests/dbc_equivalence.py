#!/usr/bin/python3
"""Proof that hil_io/fin_actuator.dbc and the C++ codec (frames.hpp/codec.cpp/e2e.cpp) are the same contract.

Run by CTest (hil_io.codec.dbc_equivalence) with Debian's python3-canmatrix:
  1. the DBC loads in canmatrix without any warning/error log record; every message and signal is sane
     (fits its DLC, no overlapping bits, Intel order, comment, range representable, sender/receivers known);
  2. the C++ constexpr tables (finhil_codec_probe {"op":"table"}) equal the DBC field by field
     (id, DLC, sender, cycle time, E2E profile + data ID, signal start/length/order/sign/scale/offset/range/unit);
  3. for every message, seeded random raw values and the range ends: canmatrix encodes the physical values
     (with the E2E CRC computed here by an independent AUTOSAR-style reference), the C++ typed encoder and the
     C++ generic signal packer give the same bytes, and the C++ typed decoder returns canmatrix's values;
  4. off-grid physical values round to nearest, out-of-range values clamp to the range ends (status
     "clamped"), corrupted frames are rejected (wrong_crc / wrong_dlc);
  5. the generic packer equals canmatrix on an ad-hoc DBC with Motorola (big-endian) and Intel signals.
Exit 0 = all equal, 1 = a mismatch (printed), 77 = canmatrix missing.
"""
import argparse
import contextlib
import io
import json
import logging
import random
import subprocess
import sys
from decimal import ROUND_CEILING, ROUND_FLOOR, ROUND_HALF_UP, Decimal

FAILURES = []


def fail(msg):
    FAILURES.append(msg)
    if len(FAILURES) <= 40:
        print("FAIL:", msg)


# ---------------------------------------------------------------- independent E2E reference (AUTOSAR style)
def crc8_calculate(data, start_value, is_first_call):
    """AUTOSAR Crc_CalculateCRC8: SAE J1850, poly 0x1D, init 0xFF, xor 0xFF, bitwise."""
    reg = 0xFF if is_first_call else (start_value ^ 0xFF)
    for b in data:
        reg ^= b
        for _ in range(8):
            reg = ((reg << 1) ^ 0x1D) & 0xFF if reg & 0x80 else (reg << 1) & 0xFF
    return reg ^ 0xFF


def e2e_p01_crc(data_id, payload):
    """E2E_P01 CRC, DataIDMode BOTH, CRCOffset 0, as in the AUTOSAR E2E library."""
    crc = crc8_calculate(bytes([data_id & 0xFF, (data_id >> 8) & 0xFF]), 0xFF, False)
    crc = crc8_calculate(bytes(payload[1:]), crc, False)
    return crc ^ 0xFF


class Probe:
    def __init__(self, path):
        self.p = subprocess.Popen([path], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, bufsize=1)

    def __call__(self, req):
        self.p.stdin.write(json.dumps(req) + "\n")
        self.p.stdin.flush()
        line = self.p.stdout.readline()
        if not line:
            raise RuntimeError("probe died")
        rep = json.loads(line)
        if "error" in rep:
            raise RuntimeError("probe error %s for %s" % (rep["error"], req))
        return rep

    def close(self):
        self.p.stdin.close()
        self.p.wait(timeout=10)


class Capture(logging.Handler):
    def __init__(self):
        super().__init__(level=logging.WARNING)
        self.records = []

    def emit(self, record):
        self.records.append(record)


def import_canmatrix():
    # Importing logs/prints notes about optional formats (e.g. "ldf is not supported"): not about our DBC.
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        import canmatrix.formats
    return canmatrix.formats


def load_dbc(path=None, text=None):
    """Load a DBC and return (dbs, warning-or-worse log records emitted while parsing it)."""
    formats = import_canmatrix()
    cap = Capture()
    root = logging.getLogger()
    old_level = root.level
    root.addHandler(cap)
    root.setLevel(logging.INFO)
    out, err = io.StringIO(), io.StringIO()
    try:
        # The DBC parser reports some problems by print() rather than logging: capture those too.
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            dbs = formats.loadp(path) if path is not None else formats.loads(text, "dbc")
    finally:
        root.removeHandler(cap)
        root.setLevel(old_level)
    problems = ["%s: %s" % (r.levelname, r.getMessage()) for r in cap.records]
    problems += ["output: " + line for line in (out.getvalue() + err.getvalue()).splitlines() if line.strip()]
    return dbs, problems


def raw_range(sig):
    f, o = Decimal(sig.factor), Decimal(sig.offset)
    lo_bits, hi_bits = (-(1 << (sig.size - 1)), (1 << (sig.size - 1)) - 1) if sig.is_signed else (0, (1 << sig.size) - 1)
    lo = int(((Decimal(sig.min) - o) / f).to_integral_value(ROUND_CEILING))
    hi = int(((Decimal(sig.max) - o) / f).to_integral_value(ROUND_FLOOR))
    return max(lo, lo_bits), min(hi, hi_bits), lo_bits, hi_bits


def phys(sig, raw):
    return Decimal(raw) * Decimal(sig.factor) + Decimal(sig.offset)


def close(a, b):
    return abs(a - b) <= 1e-9 * max(1.0, abs(a), abs(b))


def check_dbc_sanity(db):
    nodes = {ecu.name for ecu in db.ecus}
    ids = set()
    for fr in db.frames:
        fid = fr.arbitration_id.id
        if fr.arbitration_id.extended:
            fail("%s: extended id" % fr.name)
        if fid in ids:
            fail("%s: duplicate id" % fr.name)
        ids.add(fid)
        if not fr.transmitters or any(t not in nodes for t in fr.transmitters):
            fail("%s: transmitter %s not a node" % (fr.name, fr.transmitters))
        if not fr.comment:
            fail("%s: no comment" % fr.name)
        if not fr.cycle_time:
            fail("%s: no GenMsgCycleTime" % fr.name)
        used = {}
        for s in fr.signals:
            if not s.is_little_endian:
                fail("%s.%s: not Intel byte order" % (fr.name, s.name))
            if not s.receivers or any(r not in nodes for r in s.receivers):
                fail("%s.%s: receivers %s" % (fr.name, s.name, s.receivers))
            if not s.comment:
                fail("%s.%s: no comment" % (fr.name, s.name))
            for b in range(s.start_bit, s.start_bit + s.size):
                if b >= 8 * fr.size:
                    fail("%s.%s: bit %d outside DLC %d" % (fr.name, s.name, b, fr.size))
                if b in used:
                    fail("%s.%s overlaps %s at bit %d" % (fr.name, s.name, used[b], b))
                used[b] = s.name
            lo, hi, lo_bits, hi_bits = raw_range(s)
            if not (lo_bits <= lo <= hi <= hi_bits):
                fail("%s.%s: range [%s|%s] not representable" % (fr.name, s.name, s.min, s.max))
            # the range ends must be exactly on the raw grid
            if phys(s, lo) != Decimal(s.min) or phys(s, hi) != Decimal(s.max):
                fail("%s.%s: range ends not on the grid" % (fr.name, s.name))


def check_tables(db, table):
    by_id = {m["id"]: m for m in table["messages"]}
    node_ids = {ecu.name: int(ecu.attributes.get("NodeId", 0)) for ecu in db.ecus}
    if set(by_id) != {fr.arbitration_id.id for fr in db.frames}:
        fail("message id sets differ: C++ %s DBC %s" % (sorted(by_id), sorted(fr.arbitration_id.id for fr in db.frames)))
    for fr in db.frames:
        m = by_id.get(fr.arbitration_id.id)
        if m is None:
            continue
        name = fr.name
        for what, a, b in (("name", m["name"], fr.name), ("dlc", m["dlc"], fr.size),
                           ("cycle_time", m["cycle_time_ms"], int(fr.cycle_time)),
                           ("sender", m["sender"], node_ids.get(fr.transmitters[0], -1)),
                           ("e2e", m["e2e"], fr.attributes.get("E2EProfile", "") == "AUTOSAR_P01_DATAID_BOTH"),
                           ("data_id", m["data_id"], int(fr.attributes.get("E2EDataId", 0)))):
            if a != b:
                fail("%s: %s C++=%r DBC=%r" % (name, what, a, b))
        cs = {s["name"]: s for s in m["signals"]}
        if set(cs) != {s.name for s in fr.signals}:
            fail("%s: signal sets differ C++ %s DBC %s" % (name, sorted(cs), sorted(s.name for s in fr.signals)))
        for s in fr.signals:
            c = cs.get(s.name)
            if c is None:
                continue
            lo, hi, _, _ = raw_range(s)
            checks = (("start_bit", c["start_bit"], s.start_bit), ("length", c["length"], s.size),
                      ("byte_order", c["byte_order"], "little" if s.is_little_endian else "big"),
                      ("signed", c["signed"], bool(s.is_signed)), ("unit", c["unit"], s.unit or ""),
                      ("raw_min", c["raw_min"], lo), ("raw_max", c["raw_max"], hi))
            for what, a, b in checks:
                if a != b:
                    fail("%s.%s: %s C++=%r DBC=%r" % (name, s.name, what, a, b))
            for what, a, b in (("scale", c["scale"], s.factor), ("offset", c["offset"], s.offset),
                               ("min", c["min"], s.min), ("max", c["max"], s.max)):
                if float(Decimal(b)) != a:  # the C++ literal must be the double nearest to the DBC decimal
                    fail("%s.%s: %s C++=%r DBC=%s" % (name, s.name, what, a, b))


def choose_raw(sig, rng, mode):
    lo, hi, _, _ = raw_range(sig)
    if sig.values:  # enumerated: only defined values (the typed API rejects others)
        return rng.choice(sorted(int(k) for k in sig.values))
    if mode == "lo":
        return lo
    if mode == "hi":
        return hi
    if mode == "mid":
        return min(max(0, lo), hi)
    return rng.randint(lo, hi)


def is_e2e(fr):
    return fr.attributes.get("E2EProfile", "") == "AUTOSAR_P01_DATAID_BOTH"


def dbc_encode(fr, values):
    """canmatrix: physical → raw with each signal's phys2raw (DBC scale/offset), then Frame.encode (which packs
    raw values)."""
    raws = {}
    for s in fr.signals:
        if s.name in values:
            raws[s.name] = s.phys2raw(values[s.name])
    return fr.encode(raws)


def expected_bytes(fr, raws):
    """canmatrix encodes the physical values; the E2E CRC is computed by the reference and encoded too."""
    values = {s.name: phys(s, raws[s.name]) for s in fr.signals}
    for s in fr.signals:
        if s.phys2raw(values[s.name]) != raws[s.name]:
            fail("%s.%s: canmatrix phys2raw(%s) = %s, want %s" % (fr.name, s.name, values[s.name],
                                                                s.phys2raw(values[s.name]), raws[s.name]))
    if is_e2e(fr):
        crc_sig = next(s for s in fr.signals if s.start_bit == 0 and s.size == 8)
        crc_name = crc_sig.name
        values[crc_name] = Decimal(0)
        pre = dbc_encode(fr, values)
        crc = e2e_p01_crc(int(fr.attributes["E2EDataId"]), pre)
        values[crc_name] = Decimal(crc)
        raws[crc_name] = crc
        out = dbc_encode(fr, values)
        if out[0] != crc:
            fail("%s: canmatrix did not place the CRC in byte 0" % fr.name)
        return bytes(out), values
    return bytes(dbc_encode(fr, values)), values


def check_message(fr, probe, rng, samples):
    modes = ["lo", "hi", "mid"] + ["rand"] * samples
    e2e = is_e2e(fr)
    for mode in modes:
        raws = {}
        for s in fr.signals:
            if e2e and s.name.endswith("_Counter"):
                raws[s.name] = rng.randint(0, 14) if mode == "rand" else {"lo": 0, "hi": 14, "mid": 7}[mode]
            else:
                raws[s.name] = choose_raw(s, rng, mode)
        exp, values = expected_bytes(fr, raws)
        fvals = {k: float(v) for k, v in values.items()}
        typed_in = {k: v for k, v in fvals.items() if not k.endswith("_Crc")}
        rep = probe({"op": "encode", "msg": fr.name, "path": "typed", "values": typed_in})
        if rep["hex"] != exp.hex().upper() or rep["status"] != "ok":
            fail("%s typed encode %s: C++ %s (%s) DBC %s" % (fr.name, typed_in, rep["hex"], rep["status"], exp.hex().upper()))
        rep = probe({"op": "encode", "msg": fr.name, "path": "generic", "values": fvals})
        if rep["hex"] != exp.hex().upper() or rep["status"] != "ok":
            fail("%s generic encode %s: C++ %s (%s) DBC %s" % (fr.name, fvals, rep["hex"], rep["status"], exp.hex().upper()))
        # decode canmatrix's bytes with the C++ typed decoder
        dec = fr.decode(bytearray(exp))
        rep = probe({"op": "decode", "msg": fr.name, "hex": exp.hex()})
        if rep["status"] != "ok":
            fail("%s decode %s: status %s" % (fr.name, exp.hex(), rep["status"]))
            continue
        for name, d in dec.items():
            if rep["raw"].get(name) != int(d.raw_value):
                fail("%s.%s raw C++ %s DBC %s" % (fr.name, name, rep["raw"].get(name), d.raw_value))
            if name.endswith("_Crc"):
                continue
            cv = rep["values"].get(name)
            if cv is None or not close(float(cv), float(d.phys_value)):
                fail("%s.%s value C++ %s DBC %s" % (fr.name, name, cv, d.phys_value))
        if e2e:  # any single bit flip is caught
            bit = rng.randrange(8 * fr.size)
            bad = bytearray(exp)
            bad[bit // 8] ^= 1 << (bit % 8)
            rep = probe({"op": "decode", "msg": fr.name, "hex": bad.hex()})
            if rep["status"] != "wrong_crc":
                fail("%s bit %d flipped: status %s" % (fr.name, bit, rep["status"]))
        rep = probe({"op": "decode", "msg": fr.name, "hex": exp.hex() + "00"})
        if rep["status"] != "wrong_dlc":
            fail("%s DLC+1: status %s" % (fr.name, rep["status"]))


def check_rounding_and_clamping(fr, probe, rng, samples):
    scaled = [s for s in fr.signals if Decimal(s.factor) != 1 or Decimal(s.offset) != 0]
    e2e = is_e2e(fr)
    for s in scaled:
        lo, hi, _, _ = raw_range(s)
        mn, mx = float(s.min), float(s.max)
        for i in range(samples):
            base = {t.name: choose_raw(t, rng, "mid") for t in fr.signals}
            if e2e:
                base[next(t.name for t in fr.signals if t.name.endswith("_Counter"))] = i % 15
            if i % 3 == 2:  # out of range → clamped to the nearer end
                span = mx - mn
                over = rng.random() < 0.5
                x = (mx + span * rng.uniform(0.001, 2.0)) if over else (mn - span * rng.uniform(0.001, 2.0))
                want_raw, want_status = (hi if over else lo), "clamped"
            else:  # off-grid in range → round half away from zero
                x = rng.uniform(mn, mx)
                q = (Decimal(x) - Decimal(s.offset)) / Decimal(s.factor)
                want_raw = int(q.to_integral_value(ROUND_HALF_UP))  # Decimal HALF_UP = half away from zero
                want_raw = min(max(want_raw, lo), hi)
                want_status = "ok"
            raws = dict(base)
            raws[s.name] = want_raw
            exp, values = expected_bytes(fr, raws)
            vals = {k: float(v) for k, v in values.items() if not k.endswith("_Crc")}
            vals[s.name] = x
            rep = probe({"op": "encode", "msg": fr.name, "path": "typed", "values": vals})
            if rep["hex"] != exp.hex().upper() or rep["status"] != want_status:
                fail("%s.%s = %r: C++ %s (%s) want %s (%s)" % (fr.name, s.name, x, rep["hex"], rep["status"],
                                                              exp.hex().upper(), want_status))


MOTOROLA_DBC = """VERSION ""
NS_ :
BS_:
BU_: A B
BO_ 291 MIXED: 8 A
 SG_ M1 : 7|12@0+ (1,0) [0|4095] "" B
 SG_ M2 : 11|9@0- (1,0) [-256|255] "" B
 SG_ M3 : 18|3@0+ (1,0) [0|7] "" B
 SG_ I1 : 24|8@1- (1,0) [-128|127] "" B
 SG_ M4 : 39|19@0- (1,0) [-262144|262143] "" B
 SG_ I3 : 48|5@1- (1,0) [-16|15] "" B
 SG_ I2 : 56|8@1+ (1,0) [0|255] "" B
"""
# DBC start bits as written above (canmatrix converts big-endian start bits internally). Layout: M1 = byte 0 +
# byte 1 bits 7..4, M2 = byte 1 bits 3..0 + byte 2 bits 7..3, M3 = byte 2 bits 2..0, I1 = byte 3,
# M4 = byte 4 + byte 5 + byte 6 bits 7..5, I3 = byte 6 bits 4..0, I2 = byte 7.
MOTOROLA_SPECS = [("M1", 7, 12, "big", False), ("M2", 11, 9, "big", True), ("M3", 18, 3, "big", False),
                  ("I1", 24, 8, "little", True), ("M4", 39, 19, "big", True), ("I3", 48, 5, "little", True),
                  ("I2", 56, 8, "little", False)]


def check_motorola(probe, rng, samples):
    db = import_canmatrix().loads_flat(MOTOROLA_DBC, "dbc")
    fr = db.frames[0]
    for _ in range(samples):
        raws = {}
        specs = []
        for name, start, length, order, signed in MOTOROLA_SPECS:
            lo, hi = (-(1 << (length - 1)), (1 << (length - 1)) - 1) if signed else (0, (1 << length) - 1)
            raws[name] = rng.choice([lo, hi, 0, rng.randint(lo, hi), rng.randint(lo, hi)])
            specs.append({"start_bit": start, "length": length, "byte_order": order, "signed": signed,
                          "raw": raws[name]})
        exp = bytes(dbc_encode(fr, {k: Decimal(v) for k, v in raws.items()}))
        rep = probe({"op": "pack_raw", "dlc": 8, "signals": specs})
        if rep["hex"] != exp.hex().upper():
            fail("motorola pack %s: C++ %s DBC %s" % (raws, rep["hex"], exp.hex().upper()))
        rep = probe({"op": "unpack_raw", "hex": exp.hex(), "signals": specs})
        if rep["raw"] != [raws[n] for n, *_ in MOTOROLA_SPECS]:
            fail("motorola unpack %s: C++ %s" % (raws, rep["raw"]))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dbc", required=True)
    ap.add_argument("--probe", required=True)
    ap.add_argument("--samples", type=int, default=300)
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args()
    try:
        import_canmatrix()
    except ImportError as e:
        print("SKIP: python3-canmatrix not importable (%s)" % e)
        return 77
    # The warning capture itself works: a DBC line canmatrix cannot parse is reported.
    _, broken = load_dbc(text=MOTOROLA_DBC.replace(" SG_ M3 : 18|3@0+", " SG_ M3 : 18|3@0x"))
    if not broken:
        fail("warning capture self-test: canmatrix reported nothing for a broken SG_ line")
    dbs, records = load_dbc(a.dbc)
    for r in records:
        fail("canmatrix while loading %s: %s" % (a.dbc, r))
    if len(dbs) != 1:
        fail("expected one bus in the DBC, got %s" % list(dbs))
    db = next(iter(dbs.values()))
    if crc8_calculate(b"123456789", 0, True) != 0x4B:
        fail("reference CRC-8 J1850 check value")
    check_dbc_sanity(db)

    probe = Probe(a.probe)
    check_tables(db, probe({"op": "table"}))
    rng = random.Random(a.seed)
    n_frames = 0
    for fr in db.frames:
        check_message(fr, probe, rng, a.samples)
        check_rounding_and_clamping(fr, probe, rng, max(30, a.samples // 5))
        n_frames += 1
    # CRC reference vs C++ over random payloads and all contract data IDs
    for fr in db.frames:
        if not is_e2e(fr):
            continue
        did = int(fr.attributes["E2EDataId"])
        for _ in range(200):
            pl = bytes(rng.randrange(256) for _ in range(fr.size))
            if probe({"op": "e2e_crc", "data_id": did, "hex": pl.hex()})["crc"] != e2e_p01_crc(did, pl):
                fail("e2e crc %04X %s" % (did, pl.hex()))
    check_motorola(probe, rng, a.samples)
    probe.close()
    if FAILURES:
        print("%d mismatches" % len(FAILURES))
        return 1
    print("OK: %d messages, %d signals, DBC == C++ tables; %d samples/message + range ends, rounding, clamping, "
          "CRC, Motorola cross-check" % (n_frames, sum(len(f.signals) for f in db.frames), a.samples))
    return 0


if __name__ == "__main__":
    sys.exit(main())
