#!/usr/bin/python3
"""Conformance test of a fin-actuator ECU against docs/actuator-contract.md (what a vendor runs before joining
the bench). Talks to the actuator through python-can: any interface (socketcan can0 on the real bench,
udp_multicast for the stand-in). Independent of finhil's C++ code.

  # real hardware (1 Mbit/s classic CAN on can0):
  /usr/bin/python3 tools/standin_actuator/conformance.py --interface socketcan --channel can0
  # the stand-in, inside a loopback-only network namespace:
  tools/netns/confine.sh -- bash tools/standin_actuator/tests/conformance_test.sh /usr/bin/python3

Checks (section numbers of docs/actuator-contract.md §Conformance): C1 heartbeat, C2 status while disabled,
C3 sensor frames and rates, C4 no SYNC/foreign ids, C5 E2E-invalid commands rejected, C6 enable, C7 sign and
response, C8 disable, C9 watchdog → Fault, C10 Fault latched / reset, C11 POT/TACH agreement during the C7
motion (catches a stuck pot), C12 Pot_Counts vs Pot_Angle under the declared calibration, C13 ACT_APPLIED echoes the
applied command and the application latency is within --latency-bound-s (a late drive fails). Exit 0 all passed, 1 a check failed,
2 bad arguments, 77 python-can/numpy/canmatrix missing.
"""
import argparse
import json
import math
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
try:
    import can
    from standin_actuator import (DEFAULT_DBC, ID_AMP, ID_APPLIED, ID_HB_ACT, ID_POT, ID_STATUS, ID_SYNC, ID_TACH,
                                  E2eReceiver, load_layouts)
except ImportError as e:  # pragma: no cover
    print(f"conformance: SKIP: {e}", file=sys.stderr)
    sys.exit(77)

STATES = ["Boot", "Disabled", "Enabled", "Fault"]


class Tester:
    def __init__(self, a):
        self.a = a
        self.L = load_layouts(a.dbc)
        kw = dict(interface=a.interface, channel=a.channel)
        if a.interface == "udp_multicast":
            kw.update(port=a.port, hop_limit=1)
        self.bus = can.Bus(**kw)
        self.amp_ctr = 0
        self.amp_tick = 0
        self.sent = {}  # (Amp_Tick, Amp_Counter) -> CLOCK_REALTIME send time of the latest such command
        self.rx = {ID_POT: E2eReceiver(self.L["POT"]), ID_TACH: E2eReceiver(self.L["TACH"]),
                   ID_STATUS: E2eReceiver(self.L["ACT_STATUS"]), ID_APPLIED: E2eReceiver(self.L["ACT_APPLIED"])}
        self.results = []
        self.last_status = None
        self.last_pot = None
        self.last_tach = None

    # ---------------------------------------------------------------- bus helpers
    def amp(self, enable, u_c=0.0, reset=False, corrupt=False):
        l = self.L["AMP_CMD"]
        data = l.pack({"Amp_Enable": float(enable), "Amp_FaultReset": float(reset), "Amp_Tick": float(self.amp_tick),
                       "Amp_Uc": u_c}, self.amp_ctr)
        if corrupt:
            data[0] ^= 0xA5
        else:
            self.sent[(self.amp_tick, self.amp_ctr)] = time.time()
        self.amp_ctr = (self.amp_ctr + 1) % 15
        self.amp_tick = (self.amp_tick + 1) % 65536
        self.bus.send(can.Message(arbitration_id=ID_AMP, data=bytes(data), is_extended_id=False))

    def pump(self, seconds, amp=None, until=None):
        """Receive for `seconds`; send amp() every 1 ms when given ((enable, u_c[, reset, corrupt]) or a
        function of t); stop early when until(frames) is true. Returns the list of (t, id, dlc, data, decoded)."""
        out = []
        t0 = time.monotonic()
        next_send = t0
        while True:
            now = time.monotonic()
            t = now - t0
            if t >= seconds:
                break
            if amp is not None and now >= next_send:
                args = amp(t) if callable(amp) else amp
                if args is not None:
                    self.amp(*args)
                next_send += 0.001
            m = self.bus.recv(timeout=0.0005)
            if m is None or m.is_extended_id:
                continue
            cid = m.arbitration_id
            if cid == ID_AMP:
                continue  # our own command looped back
            dec = None
            if cid in self.rx:
                dec = self.rx[cid].check(bytes(m.data))
                if cid == ID_STATUS and dec is not None:
                    self.last_status = dec
                if cid == ID_POT and dec is not None:
                    self.last_pot = dec
                if cid == ID_TACH and dec is not None:
                    self.last_tach = dec
            out.append((t, cid, len(m.data), bytes(m.data), dec, m.timestamp))
            if until is not None and until(out):
                break
        return out

    def check(self, cid, name, ok, detail):
        self.results.append(dict(id=cid, check=name, passed=bool(ok), detail=detail))
        print(f"  {'PASS' if ok else 'FAIL'}  {cid:<4} {name}: {detail}", flush=True)
        return ok

    def state(self):
        return None if self.last_status is None else int(self.last_status["St_State"])

    # ---------------------------------------------------------------- the checks
    def run(self):
        a = self.a
        print(f"conformance: {a.interface} {a.channel} — listening {a.listen_s:g} s with no command", flush=True)
        frames = self.pump(a.listen_s)
        by_id = {}
        for f in frames:
            by_id.setdefault(f[1], []).append(f)
        T = a.listen_s

        # C1 heartbeat
        hb = by_id.get(ID_HB_ACT, [])
        hb_ok = [f for f in hb if f[2] == 1 and (f[3][0] & 0x7F) == 0x05]
        rate = len(hb) / T
        self.check("C1", "heartbeat 0x701 DLC 1, NMT Operational (0x05), 10 Hz ±30 %",
                   len(hb) > 0 and len(hb_ok) >= len(hb) - 1 and abs(rate - 10.0) <= 3.0,
                   f"{len(hb)} frames ({rate:.1f} Hz), {len(hb_ok)} operational")

        # C2 status while disabled
        st = by_id.get(ID_STATUS, [])
        st_ok = [f for f in st if f[4] is not None]
        rate = len(st) / T
        states = sorted({int(f[4]["St_State"]) for f in st_ok})
        self.check("C2", "ACT_STATUS 0x381 valid E2E, >= 100 Hz ×0.8, St_State Disabled before any command",
                   len(st) > 0 and len(st_ok) == len(st) and rate >= 80.0 and states == [1],
                   f"{len(st)} frames ({rate:.1f} Hz), {len(st) - len(st_ok)} E2E errors, states "
                   f"{[STATES[s] if s < 4 else s for s in states]}")

        # C3 sensors
        for cid, name, rate_nom, need in ((ID_POT, "POT 0x181", a.pot_rate_hz, True),
                                          (ID_TACH, "TACH 0x281", a.tach_rate_hz, a.tach)):
            fs = by_id.get(cid, [])
            if not need:
                self.check("C3", f"{name} absent (no tachometer declared)", len(fs) == 0, f"{len(fs)} frames")
                continue
            good = [f for f in fs if f[4] is not None]
            rate = len(fs) / T
            gaps = [b[0] - a_[0] for a_, b in zip(fs, fs[1:])]
            max_gap = max(gaps) if gaps else float("inf")
            tick_key = "Pot_Tick" if cid == ID_POT else "Tach_Tick"
            ticks = [int(f[4][tick_key]) for f in good]
            span = sum((b - a_) % 65536 for a_, b in zip(ticks, ticks[1:]))
            tick_rate = span / (good[-1][0] - good[0][0]) if len(good) > 1 and good[-1][0] > good[0][0] else 0.0
            flags = sum(1 for f in good if any(f[4][k] for k in f[4] if k.endswith(("_Fault", "_ClipLow", "_ClipHigh"))))
            self.check("C3", f"{name} valid E2E, rate {rate_nom:g} Hz ±20 %, tick advances at the sample rate, no flags",
                       len(fs) > 0 and len(good) == len(fs) and abs(rate - rate_nom) <= 0.2 * rate_nom
                       and abs(tick_rate - rate_nom) <= 0.1 * rate_nom and flags == 0,
                       f"{len(fs)} frames ({rate:.0f} Hz), max gap {max_gap * 1e3:.1f} ms, tick rate {tick_rate:.0f}/s, "
                       f"{len(fs) - len(good)} E2E errors, {flags} flagged")
            if cid == ID_POT and good:
                ang = [f[4]["Pot_Angle"] for f in good]
                lo, hi = math.radians(a.pot_min_deg), math.radians(a.pot_max_deg)
                self.check("C3", "POT angle within the declared potentiometer range",
                           all(lo - 1e-3 <= x <= hi + 1e-3 for x in ang),
                           f"{min(ang):.4f} .. {max(ang):.4f} rad (range {lo:.4f} .. {hi:.4f})")

        # C4 no SYNC, no foreign ids from the actuator
        foreign = sorted({cid for cid in by_id
                          if cid not in (ID_POT, ID_TACH, ID_STATUS, ID_APPLIED, ID_HB_ACT, 0x702, 0x703, 0x704)})
        self.check("C4", "no SYNC 0x080 in real time and no ids outside the contract",
                   ID_SYNC not in by_id and not foreign, f"foreign ids {[hex(x) for x in foreign]}")

        # C5 E2E-invalid commands are rejected (bad CRC must not enable)
        cnt0 = int(self.last_status["St_E2eErrorCount"]) if self.last_status else 0
        self.pump(0.1, amp=(True, 0.0, False, True))
        cnt1 = int(self.last_status["St_E2eErrorCount"]) if self.last_status else 0
        self.check("C5", "AMP_CMD with a bad CRC is ignored (stays Disabled) and counted in St_E2eErrorCount",
                   self.state() == 1 and cnt1 > cnt0, f"state {STATES[self.state()] if self.state() is not None else None}, "
                                                        f"St_E2eErrorCount {cnt0} → {cnt1}")

        # C6 enable
        t_en = self.time_to(lambda: self.state() == 2, amp=(True, 0.0), limit=0.2)
        self.check("C6", "Amp_Enable = 1 → St_State Enabled within 20 ms (status sent on change)",
                   t_en is not None and t_en <= 0.02 + a.slack_s, f"{'never' if t_en is None else f'{t_en * 1e3:.1f} ms'}")

        # C7 sign convention and response: +u_c moves the fin positive
        th0 = self.last_pot["Pot_Angle"] if self.last_pot else 0.0
        moving = self.pump(a.response_s, amp=(True, a.response_uc))
        th1 = self.last_pot["Pot_Angle"] if self.last_pot else 0.0
        w1 = self.last_tach["Tach_Speed"] if (self.last_tach and a.tach) else None
        self.pump(a.response_s, amp=(True, -a.response_uc))
        th2 = self.last_pot["Pot_Angle"] if self.last_pot else 0.0
        self.check("C7", f"u_c = +{a.response_uc:g} V for {a.response_s:g} s raises θ_L (and ω_m > 0); −u_c lowers it",
                   th1 > th0 + 1e-3 and th2 < th1 - 1e-3 and (w1 is None or w1 > 0.0),
                   f"θ_L {th0:.4f} → {th1:.4f} → {th2:.4f} rad" + ("" if w1 is None else f", ω_m {w1:.1f} rad/s"))

        self.check_plausibility(moving)
        self.check_latency(moving)

        # C8 disable
        t_dis = self.time_to(lambda: self.state() == 1, amp=(False, 0.0), limit=0.2)
        self.check("C8", "Amp_Enable = 0 → St_State Disabled within 20 ms",
                   t_dis is not None and t_dis <= 0.02 + a.slack_s, f"{'never' if t_dis is None else f'{t_dis * 1e3:.1f} ms'}")

        # C9 watchdog: enable, then silence
        self.time_to(lambda: self.state() == 2, amp=(True, 0.0), limit=0.2)
        self.pump(0.05, amp=(True, 0.0))
        t_wd = self.time_to(lambda: self.state() == 3, amp=None, limit=1.0)
        wd_flags = self.last_status is not None and self.last_status["St_WatchdogTripped"] and self.last_status["St_SafeState"]
        self.check("C9", f"no AMP_CMD → Fault with St_WatchdogTripped + St_SafeState within watchdog ({a.watchdog_s:g} s) + 20 ms",
                   t_wd is not None and t_wd <= a.watchdog_s + 0.02 + a.slack_s and wd_flags,
                   f"{'never' if t_wd is None else f'{t_wd * 1e3:.1f} ms'}, flags {'set' if wd_flags else 'missing'}")

        # C10 fault latched; reset needs Amp_Enable = 0 + Amp_FaultReset = 1
        self.pump(0.1, amp=(True, 0.0))
        latched = self.state() == 3
        t_rst = self.time_to(lambda: self.state() == 1, amp=(False, 0.0, True), limit=0.2)
        self.check("C10", "Fault stays latched under Amp_Enable = 1; Enable 0 + FaultReset 1 → Disabled",
                   latched and t_rst is not None, f"latched {latched}, reset {'never' if t_rst is None else f'{t_rst * 1e3:.1f} ms'}")
        self.pump(0.05, amp=(False, 0.0))
        self.bus.shutdown()
        failed = [r for r in self.results if not r["passed"]]
        print(f"conformance: {len(self.results) - len(failed)}/{len(self.results)} checks passed", flush=True)
        if a.json:
            with open(a.json, "w") as f:
                json.dump(dict(results=self.results, passed=not failed), f, indent=1)
        return 0 if not failed else 1

    def check_plausibility(self, frames):
        """C11: during C7's +u_c motion POT and TACH agree (TACH × gear integrated over the sample ticks vs the
        POT's change: a stuck pot or a wrong tachometer fails). C12: Pot_Counts under the declared calibration
        (--pot-bits, --pot-min/max-deg, --pot-offset-deg) gives Pot_Angle within 2 LSB + 0.05°."""
        a = self.a
        pots = [f[4] for f in frames if f[1] == ID_POT and f[4] is not None]
        tachs = [f[4] for f in frames if f[1] == ID_TACH and f[4] is not None]
        lsb = math.radians(a.pot_max_deg - a.pot_min_deg) / ((1 << a.pot_bits) - 1)
        if a.tach and len(pots) >= 2 and len(tachs) >= 2:
            integral, last = 0.0, None
            for d in tachs:
                tick = int(d["Tach_Tick"])
                if last is not None:
                    dt = ((tick - last) % 65536) / a.tach_rate_hz
                    if dt <= 0.02:
                        integral += d["Tach_Speed"] * a.gear * dt
                last = tick
            dpot = pots[-1]["Pot_Angle"] - pots[0]["Pot_Angle"]
            bound = max(math.radians(2.0), 0.2 * abs(integral))
            stuck = abs(integral) > math.radians(1.0) and abs(dpot) <= lsb
            self.check("C11", "POT and TACH agree during the C7 motion (ΔPot_Angle vs ∫Tach_Speed·gear dt; a stuck POT fails)",
                       not stuck and abs(dpot - integral) <= bound,
                       f"ΔPot_Angle {math.degrees(dpot):.2f}°, TACH × gear {math.degrees(integral):.2f}° (bound "
                       f"{math.degrees(bound):.2f}°){', POT stuck within 1 LSB' if stuck else ''}")
        elif not a.tach:
            self.check("C11", "POT/TACH agreement", True, "no tachometer: not applicable")
        else:
            self.check("C11", "POT and TACH agree during the C7 motion", False, f"{len(pots)} POT, {len(tachs)} TACH frames")
        worst = 0.0
        for d in pots:
            x = int(d["Pot_Counts"]) / ((1 << a.pot_bits) - 1)
            ang = math.radians(a.pot_min_deg + x * (a.pot_max_deg - a.pot_min_deg) + a.pot_offset_deg)
            worst = max(worst, abs(ang - d["Pot_Angle"]))
        bound = 2 * lsb + math.radians(0.05)
        self.check("C12", f"Pot_Counts under the declared calibration ({a.pot_bits} bit, offset {a.pot_offset_deg:g}°) "
                   "gives Pot_Angle", bool(pots) and worst <= bound,
                   f"worst difference {math.degrees(worst):.3f}° (bound {math.degrees(bound):.3f}°), {len(pots)} frames")

    def check_latency(self, frames):
        """C13: during C7's +u_c motion (a command every 1 ms, Amp_Tick +1 each) ACT_APPLIED comes with every POT
        (valid E2E, Ap_Valid and Ap_Enable set while Enabled) and echoes the commands sent; the application
        latency of command X is (receive time of the first ACT_APPLIED echoing X − its Ap_Age) − X's send time,
        both kernel CLOCK_REALTIME stamps. Its median and 99th percentile must be within --latency-bound-s."""
        a = self.a
        ap = [f for f in frames if f[1] == ID_APPLIED]
        pots = sum(1 for f in frames if f[1] == ID_POT)
        good = [f for f in ap if f[4] is not None]
        enabled = sum(1 for f in good if f[4]["Ap_Valid"] >= 0.5 and f[4]["Ap_Enable"] >= 0.5)
        lat, seen = [], set()
        for f in good:
            d = f[4]
            key = (int(d["Ap_CmdTick"]), int(d["Ap_CmdCounter"]))
            if d["Ap_Valid"] < 0.5 or key in seen or key not in self.sent:
                continue
            seen.add(key)
            lat.append(f[5] - d["Ap_Age"] - self.sent[key])
        lat.sort()
        pct = (lambda q: lat[min(len(lat) - 1, int(q * len(lat)))]) if lat else (lambda q: float("nan"))
        p50, p99 = pct(0.5), pct(0.99)
        ok = (len(ap) > 0 and len(good) == len(ap) and len(ap) >= 0.8 * pots and enabled >= 0.9 * len(good)
              and len(lat) >= 0.5 * len(good) and p50 <= a.latency_bound_s and p99 <= a.latency_bound_s + a.slack_s)
        self.check("C13", f"ACT_APPLIED 0x481 with every POT echoes the applied AMP_CMD; application latency p50 <= "
                   f"{a.latency_bound_s * 1e3:g} ms, p99 <= {(a.latency_bound_s + a.slack_s) * 1e3:g} ms", ok,
                   f"{len(ap)} frames for {pots} POT, {len(ap) - len(good)} E2E errors, {enabled} enabled; {len(lat)} "
                   f"commands echoed, loop latency p50 {p50 * 1e3:.2f} ms, p99 {p99 * 1e3:.2f} ms, max "
                   f"{(lat[-1] if lat else float('nan')) * 1e3:.2f} ms")

    def time_to(self, cond, amp, limit):
        t0 = time.monotonic()
        if cond():
            return 0.0
        self.pump(limit, amp=amp, until=lambda _frames: cond())
        return time.monotonic() - t0 if cond() else None


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--interface", default="udp_multicast", help="python-can interface (socketcan, udp_multicast, …)")
    ap.add_argument("--channel", default="239.74.163.2", help="can0, or the udp_multicast group")
    ap.add_argument("--port", type=int, default=43113, help="udp_multicast port")
    ap.add_argument("--dbc", default=DEFAULT_DBC)
    ap.add_argument("--listen-s", type=float, default=1.0)
    ap.add_argument("--pot-rate-hz", type=float, default=1000.0)
    ap.add_argument("--tach-rate-hz", type=float, default=1000.0)
    ap.add_argument("--no-tach", dest="tach", action="store_false", help="the actuator has no tachometer")
    ap.add_argument("--pot-min-deg", type=float, default=-35.0)
    ap.add_argument("--pot-max-deg", type=float, default=35.0)
    ap.add_argument("--pot-bits", type=int, default=12, help="declared potentiometer ADC bits (C12)")
    ap.add_argument("--pot-offset-deg", type=float, default=0.0, help="declared potentiometer offset (C12)")
    ap.add_argument("--gear", type=float, default=0.01, help="fin angle per motor angle (C11)")
    ap.add_argument("--watchdog-s", type=float, default=0.05, help="the actuator's declared watchdog time")
    ap.add_argument("--response-uc", type=float, default=0.5, help="test command for C7 [V]")
    ap.add_argument("--response-s", type=float, default=0.15)
    ap.add_argument("--slack-s", type=float, default=0.01, help="scheduling slack added to every time bound")
    ap.add_argument("--latency-bound-s", type=float, default=0.001,
                    help="C13: AMP_CMD on the bus → applied (the contract: within 1 ms of reception)")
    ap.add_argument("--json", help="write the results here")
    a = ap.parse_args()
    return Tester(a).run()


if __name__ == "__main__":
    sys.exit(main())
