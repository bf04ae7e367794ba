#!/usr/bin/python3
"""finhil controller SDK (Python): write `def update(measurement, reference) -> u_c`, the SDK does the rest of
docs/controller-contract.md — the controller side of finhil's CAN contract, the mirror image of
tools/standin_actuator/ (which is the actuator side).

Deliberately independent of finhil's C++ code: python-can (interface udp_multicast, Debian python3-can) and
canmatrix only to read the signal layout out of hil_io/fin_actuator.dbc; packing, the AUTOSAR E2E profile 1
CRC/counter and the contract are implemented here from the written documents.

What the SDK does for you (docs/controller-contract.md):
  * heartbeat HB_CONTROLLER 0x702 (NMT Operational) at 10 Hz, always;
  * receives POT 0x181, TACH 0x281, ACT_STATUS 0x381, HB_ACTUATOR 0x701, FIN_CMD 0x102 (E2E-checked) and SYNC;
  * never sends AMP_CMD with Amp_Enable = 1 before a run has started and the pre-run checks passed (actuator
    heartbeat Operational, fresh POT, ACT_STATUS not Fault — Fault is left with Amp_Enable = 0 +
    Amp_FaultReset = 1 first);
  * lockstep (the actuator/emulator sends SYNC): on SYNC(k) it computes u_k from the frames of tick k (they
    precede SYNC(k)) and answers AMP_CMD with Amp_Tick = k at once — the bench's deadline is the profile's
    lockstep.answer_deadline_s;
  * real time (no SYNC): its own clock at --period-s, phase-locked to the sensor stream: a period's command
    is computed when its POT arrives (or --rt-wait-s after the period without one, from the old frames); it
    uses the latest POT/TACH/FIN_CMD and echoes the POT tick in Amp_Tick;
  * sensor loss (no valid POT for --sensor-timeout-s, virtual time in lockstep): |u_c| ramps linearly to 0 over
    --ramp-s with the amplifier enabled, then Amp_Enable = 0 until the next run;
  * end of a run (no frames for --idle-s): one AMP_CMD with Amp_Enable = 0, back to idle; serves the next run.

Misbehaviour switches for the bench's fault tests (T = seconds after the run's start; virtual time k*T in
lockstep, so the same tick every time):
  stop-answering@T     send no AMP_CMD from T on (keep the heartbeat)
  bad-crc@T            corrupt the E2E CRC of every AMP_CMD from T on
  late@T=S             in lockstep, answer tick T/T_period S seconds late (once); in real time stall S seconds
  enable-early         send AMP_CMD with Amp_Enable = 1 while idle (the bench's pre-run check must refuse)
  no-heartbeat         never send HB_CONTROLLER (the bench's pre-run check must refuse)
  drive@T=V            command u_c = V from T on, whatever update() says (drives the fin into its end stop)

Run it inside a network namespace whose only multicast route is loopback (python-can joins its group on the
default-route interface): tools/netns/confine.sh -- /usr/bin/python3 tools/controller_sdk/examples/pd.py
"""
import argparse
import json
import math
import os
import signal
import sys
import time

try:
    import can
    import canmatrix.formats
except ImportError as e:  # pragma: no cover
    print(f"controller_sdk: SKIP: missing module: {e}", file=sys.stderr)
    sys.exit(77)

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
DEFAULT_DBC = os.path.join(REPO, "hil_io", "fin_actuator.dbc")

ID_SYNC, ID_AMP, ID_FIN_CMD, ID_POT, ID_TACH, ID_STATUS = 0x080, 0x101, 0x102, 0x181, 0x281, 0x381
ID_HB_ACT, ID_HB_CTL = 0x701, 0x702
NMT_OPERATIONAL, NMT_STOPPED = 0x05, 0x04
ST_BOOT, ST_DISABLED, ST_ENABLED, ST_FAULT = 0, 1, 2, 3


# ------------------------------------------------------------------------------------------------ E2E + packing
sys.path.insert(0, os.path.join(REPO, "tools", "python"))
from finhil_contract import Layout, e2e_p01_crc, load_layouts  # noqa: E402,F401  (CRC, E2E profile 1, DBC layouts)



class E2eReceiver:
    """Receiver-side profile-1 check of one message: DLC, CRC, counter 0..14, delta 1..3 (REPEATED and
    WRONG_SEQUENCE rejected, the sequence re-anchors)."""

    def __init__(self, layout, max_delta=3, stale_s=0.1):
        self.l, self.max_delta, self.last, self.stale_s = layout, max_delta, None, stale_s
        self.last_t = None
        self.errors = 0

    def reset(self):
        self.last = None

    def check(self, data, now=None):
        if now is not None and self.last_t is not None and now - self.last_t > self.stale_s:
            self.last = None  # STALE: the next valid frame starts a new sequence (INITIAL)
        if len(data) != self.l.dlc or e2e_p01_crc(self.l.data_id, data) != data[0] or (data[1] & 0x0F) == 15:
            self.errors += 1
            return None
        ctr = data[1] & 0x0F
        if self.last is not None:
            delta = (ctr - self.last) % 15
            if delta == 0 or delta > self.max_delta:
                self.errors += 1
                self.last = ctr if delta else self.last
                return None
        self.last = ctr
        self.last_t = now
        return self.l.unpack(data)


# ------------------------------------------------------------------------------------------------ the user's view
class Measurement:
    """What the actuator reported for this control tick (SI; fin side and motor side)."""
    __slots__ = ("t", "tick", "theta_L", "theta_m", "omega_m", "omega_L", "pot_valid", "tach_valid", "period_s",
                 "delay_s")

    def __init__(self):
        self.t = 0.0              # controller time [s]: k*T in lockstep, since the run's start in real time
        self.tick = 0             # the POT tick this measurement comes from
        self.theta_L = 0.0        # fin angle (Pot_Angle) [rad]
        self.theta_m = 0.0        # motor angle theta_L / gear [rad]
        self.omega_m = None       # motor speed (Tach_Speed) [rad/s], None without a fresh tachometer frame
        self.omega_L = None       # fin rate gear * omega_m [rad/s]
        self.pot_valid = False    # a fresh, valid POT of this tick (no fault/clip flags)
        self.tach_valid = False
        self.period_s = 1e-3
        self.delay_s = 0.0        # until the command takes effect: 0 in lockstep (applied over [t_k, t_k+1)),
        #                           about one period in real time (the actuator applies it at its next cycle)


class Reference:
    """The autopilot's command of this tick (FIN_CMD), fin side and motor side."""
    __slots__ = ("theta_L", "omega_L", "alpha_L", "theta_m", "omega_m", "alpha_m", "tick", "valid")

    def __init__(self):
        self.theta_L = self.omega_L = self.alpha_L = 0.0   # fin angle, rate, acceleration (differenced rate)
        self.theta_m = self.omega_m = self.alpha_m = 0.0   # the same / gear
        self.tick = 0
        self.valid = False                                 # a FIN_CMD was received for this run


# ------------------------------------------------------------------------------------------------ the contract
class ControllerNode:
    def __init__(self, a, layouts, update, reset):
        self.a, self.L, self.update_fn, self.reset_fn = a, layouts, update, reset
        self.bus = can.Bus(interface="udp_multicast", channel=a.group, port=a.port, hop_limit=1)
        self.rx = {ID_POT: E2eReceiver(layouts["POT"]), ID_TACH: E2eReceiver(layouts["TACH"]),
                   ID_STATUS: E2eReceiver(layouts["ACT_STATUS"]), ID_FIN_CMD: E2eReceiver(layouts["FIN_CMD"]),
                   ID_SYNC: E2eReceiver(layouts["SYNC"])}
        self.amp = layouts["AMP_CMD"]
        self.amp_ctr = 0
        self.mis = [self.parse_mis(m) for m in a.misbehave]
        self.summary = dict(runs=0, lockstep_ticks=0, realtime_cycles=0, amp_frames=0, enable_frames=0,
                            ramp_downs=0, e2e_errors=0, fault_resets=0, events=[])
        self.idle()
        self.hb_next = 0.0

    @staticmethod
    def parse_mis(text):
        kind, _, rest = text.partition("@")
        t, _, val = rest.partition("=")
        if kind not in ("stop-answering", "bad-crc", "late", "enable-early", "no-heartbeat", "drive"):
            raise SystemExit(f"controller_sdk: unknown misbehaviour '{kind}'")
        return dict(kind=kind, t=float(t) if t else 0.0, value=float(val) if val else None, done=False)

    def mis_active(self, kind, t):
        return any(m["kind"] == kind and t >= m["t"] for m in self.mis)

    def event(self, name, **kw):
        e = dict(t_wall=round(time.monotonic(), 6), event=name, **kw)
        self.summary["events"].append(e)
        if self.a.verbose:
            print("controller_sdk:", json.dumps(e), file=sys.stderr, flush=True)

    # -- state
    def idle(self):
        self.mode = None            # None (idle) | "lockstep" | "realtime"
        self.enabled = False        # we command Amp_Enable = 1
        self.ramp = None            # (t_start, u_start) while ramping down
        self.stopped = False        # after a ramp-down: Amp_Enable = 0 until the next run
        self.pot = self.tach = self.fin = self.status = None
        self.pot_t = self.tach_t = self.fin_t = None   # time (controller clock) the frame was received
        self.hb_act = None
        self.last_u = 0.0
        self.t0 = None
        self.k_last = -1
        self.rt_last_tick = -1
        self.last_rx = time.monotonic()
        self.pot_seen_wall = []
        self.prev_fin = None
        for r in self.rx.values():
            r.reset()

    def send(self, can_id, data):
        try:
            self.bus.send(can.Message(arbitration_id=can_id, data=bytes(data), is_extended_id=False))
        except can.CanError as e:  # pragma: no cover
            print(f"controller_sdk: send failed: {e}", file=sys.stderr)

    def send_amp(self, t, enable, u_c, tick, fault_reset=False):
        if self.mis_active("stop-answering", t) and self.mode is not None:
            return
        data = self.amp.pack({"Amp_Enable": 1.0 if enable else 0.0, "Amp_FaultReset": 1.0 if fault_reset else 0.0,
                              "Amp_Tick": float(tick & 0xFFFF), "Amp_Uc": u_c if enable else 0.0}, self.amp_ctr)
        self.amp_ctr = (self.amp_ctr + 1) % 15
        if self.mode is not None and self.mis_active("bad-crc", t):
            data[0] ^= 0x5A
        self.send(ID_AMP, data)
        self.summary["amp_frames"] += 1
        if enable:
            self.summary["enable_frames"] += 1

    # -- frames in
    def on_frame(self, m, now):
        if m.is_extended_id or m.is_remote_frame or m.is_error_frame:
            return None
        cid = m.arbitration_id
        if cid == ID_HB_ACT and len(m.data) == 1:
            self.hb_act = m.data[0] & 0x7F
            return None
        r = self.rx.get(cid)
        if r is None:
            return None  # our own AMP_CMD / heartbeat looped back, other nodes' heartbeats
        v = r.check(bytes(m.data), now)
        if v is None:
            self.summary["e2e_errors"] += 1
            return None
        self.last_rx = now
        if cid == ID_POT:
            self.pot = v
            self.pot_seen_wall.append(now)
        elif cid == ID_TACH:
            self.tach = v
        elif cid == ID_STATUS:
            self.status = v
        elif cid == ID_FIN_CMD:
            self.fin = v
        elif cid == ID_SYNC:
            return int(v["Sync_Tick"]), v["Sync_Period"]
        return None

    # -- one control step
    def measure(self, t, k, lockstep):
        a = self.a
        ms, ref = Measurement(), Reference()
        ms.t, ms.period_s = t, a.period_s
        ms.delay_s = 0.0 if lockstep else a.period_s
        p = self.pot
        if p is not None and (not lockstep or int(p["Pot_Tick"]) == (k & 0xFFFF)):
            ms.tick = int(p["Pot_Tick"])
            ms.theta_L = p["Pot_Angle"]
            ms.theta_m = ms.theta_L / a.gear
            ms.pot_valid = not (p["Pot_Fault"] or p["Pot_ClipLow"] or p["Pot_ClipHigh"])
        elif p is not None:
            ms.tick, ms.theta_L = int(p["Pot_Tick"]), p["Pot_Angle"]
            ms.theta_m = ms.theta_L / a.gear
        q = self.tach
        if q is not None and (not lockstep or int(q["Tach_Tick"]) == (k & 0xFFFF)):
            ms.omega_m = q["Tach_Speed"]
            ms.omega_L = ms.omega_m * a.gear
            ms.tach_valid = not (q["Tach_Fault"] or q["Tach_ClipLow"] or q["Tach_ClipHigh"])
        f = self.fin
        if f is not None:
            ref.valid, ref.tick = True, int(f["Fc_Tick"])
            ref.theta_L = f["Fc_Angle"]
            ref.omega_L = f["Fc_Rate"] if f["Fc_RateValid"] else 0.0
            if self.prev_fin is not None:
                dt = ((ref.tick - self.prev_fin[0]) & 0xFFFF) * a.period_s
                if dt > 0:
                    ref.alpha_L = (ref.omega_L - self.prev_fin[1]) / dt
                else:
                    ref.alpha_L = self.prev_fin[2]
            self.prev_fin = (ref.tick, ref.omega_L, ref.alpha_L)
            # a FIN_CMD older than the measurement (real time: FIN_CMD(k) may follow POT(k)): extrapolate it
            lag = ((ms.tick - ref.tick) & 0xFFFF) * a.period_s if p is not None else 0.0
            if 0.0 < lag <= 0.01:
                ref.theta_L += ref.omega_L * lag + 0.5 * ref.alpha_L * lag * lag
                ref.omega_L += ref.alpha_L * lag
            ref.theta_m, ref.omega_m, ref.alpha_m = ref.theta_L / a.gear, ref.omega_L / a.gear, ref.alpha_L / a.gear
        return ms, ref

    def prerun_ok(self):
        """The actuator is there and ready: heartbeat Operational, a POT, ACT_STATUS not Boot."""
        return (self.hb_act == NMT_OPERATIONAL and self.pot is not None and self.status is not None
                and int(self.status["St_State"]) != ST_BOOT)

    def control(self, t, k, tick_echo, lockstep):
        """Compute and send the command of this tick (enable sequence, ramp-down, the user's update)."""
        a = self.a
        ms, ref = self.measure(t, k, lockstep)
        fresh = self.pot_t is not None and t - self.pot_t <= a.sensor_timeout_s
        if self.stopped:
            self.send_amp(t, False, 0.0, tick_echo)
            return
        if not self.enabled:
            if not self.prerun_ok():
                self.send_amp(t, False, 0.0, tick_echo)
                return
            if int(self.status["St_State"]) == ST_FAULT:
                self.summary["fault_resets"] += 1
                self.event("fault_reset", tick=k)
                self.send_amp(t, False, 0.0, tick_echo, fault_reset=True)
                return
            self.enabled = True
            self.event("enable", tick=k, mode=self.mode)
            if self.reset_fn:
                self.reset_fn(ms, ref)
        if not fresh and self.ramp is None:
            self.ramp = (t, self.last_u)
            self.summary["ramp_downs"] += 1
            self.event("sensor_loss_ramp_down", tick=k, t=t, u_start=self.last_u)
        if self.ramp is not None:
            t_r, u0 = self.ramp
            frac = 1.0 - (t - t_r) / a.ramp_s
            if frac <= 0.0:
                self.stopped, self.enabled = True, False
                self.event("disabled_after_ramp", tick=k)
                self.send_amp(t, False, 0.0, tick_echo)
                return
            u = u0 * frac
        else:
            u = float(self.update_fn(ms, ref))
            if not math.isfinite(u):
                u = 0.0
            for m in self.mis:
                if m["kind"] == "drive" and t >= m["t"]:
                    u = m["value"] if m["value"] is not None else 4.0
        u = max(-a.u_c_max, min(a.u_c_max, u))
        self.last_u = u
        self.send_amp(t, True, u, tick_echo)

    # -- main loop
    def heartbeat(self, now):
        if now >= self.hb_next:
            self.hb_next = now + 0.1
            if not self.mis_active("no-heartbeat", 0.0):
                self.send(ID_HB_CTL, bytes([NMT_OPERATIONAL]))
            if self.mode is None and self.mis_active("enable-early", 0.0):
                self.send_amp(0.0, True, 0.0, 0)

    def end_run(self, why, send_disable=True):
        if self.mode is not None:
            if send_disable:  # leave the actuator Disabled (echoes the last tick: answers no new tick)
                self.send_amp(0.0, False, 0.0, max(self.k_last, 0) if self.mode == "lockstep" else 0)
            self.event("run_end", why=why, mode=self.mode)
        keep = (self.pot, self.tach, self.fin, self.status, self.hb_act)
        self.idle()
        if not send_disable:  # a new run started: its first frames (before SYNC(0)) are already consumed
            self.pot, self.tach, self.fin, self.status, self.hb_act = keep

    def run(self):
        a = self.a
        stop = {"flag": False}
        signal.signal(signal.SIGTERM, lambda *_: stop.__setitem__("flag", True))
        signal.signal(signal.SIGINT, lambda *_: stop.__setitem__("flag", True))
        print(f"controller_sdk: on udp_multicast {a.group}:{a.port}, period {a.period_s:g} s, gear {a.gear:g}",
              file=sys.stderr, flush=True)
        started = time.monotonic()
        ready_written = False
        next_cycle = None
        while not stop["flag"]:
            now = time.monotonic()
            if a.duration > 0 and now - started >= a.duration:
                break
            self.heartbeat(now)
            if not ready_written and a.ready_file and now - started >= 0.25:
                with open(a.ready_file + ".tmp", "w") as fh:
                    fh.write("ready\n")
                os.replace(a.ready_file + ".tmp", a.ready_file)
                ready_written = True
            timeout = min(0.02, max(0.0, self.hb_next - now))
            if self.mode == "realtime" and next_cycle is not None:
                timeout = max(0.0, min(timeout, next_cycle - now))
            msg = self.bus.recv(timeout=timeout)
            now = time.monotonic()
            if msg is not None:
                sync = self.on_frame(msg, now)
                if self.mode == "realtime" and msg.arbitration_id == ID_POT and self.pot is not None:
                    self.pot_t = now - self.t0
                if sync is not None:
                    k, _period = sync
                    if self.mode != "lockstep" or k == 0 or k < self.k_last:
                        if self.mode is not None:  # never answer the new run's tick with a stale disable
                            self.end_run("new lockstep run", send_disable=False)
                        self.mode, self.t0, self.k_last = "lockstep", now, -1
                        self.summary["runs"] += 1
                        self.event("run_start", mode="lockstep", tick=k)
                    self.k_last = k
                    t = k * a.period_s
                    if self.pot is not None and int(self.pot["Pot_Tick"]) == (k & 0xFFFF):
                        self.pot_t = t
                    for m in self.mis:
                        if m["kind"] == "late" and not m["done"] and t >= m["t"]:
                            m["done"] = True
                            self.event("late_answer", tick=k, delay_s=m["value"] or 1.0)
                            time.sleep(m["value"] or 1.0)
                    self.control(t, k, k, lockstep=True)
                    self.summary["lockstep_ticks"] += 1
                    continue
            # real time: detect a run (POT flowing, no SYNC), then cycle on our own clock
            if self.mode is None:
                self.pot_seen_wall = [x for x in self.pot_seen_wall if now - x < 0.05]
                if len(self.pot_seen_wall) >= a.rt_start_frames and now - self.last_rx < 0.01:
                    self.mode, self.t0 = "realtime", now
                    self.pot_t = 0.0
                    next_cycle = now
                    self.summary["runs"] += 1
                    self.event("run_start", mode="realtime")
                continue
            if self.mode == "lockstep":
                if now - self.last_rx > a.idle_s:
                    self.end_run("no frames for %.2f s" % a.idle_s)
                continue
            # realtime
            if now - self.last_rx > a.idle_s and (self.stopped or not self.enabled):
                self.end_run("no frames for %.2f s" % a.idle_s)
                next_cycle = None
                continue
            # Phase-locked to the sensor stream (as finhil-controller's rt_phase/rt_wait): a period's command is
            # computed as soon as its POT frame arrives; without one it is computed late, from the old frames.
            # after a stall, frames queue up: read what is already there (bounded) and answer the newest POT
            # once, instead of a burst of answers computed from old frames
            for _ in range(64):
                m2 = self.bus.recv(timeout=0.0)
                if m2 is None:
                    break
                self.on_frame(m2, now)
                if m2.arbitration_id == ID_POT and self.pot is not None:
                    self.pot_t = now - self.t0
            new_pot = self.pot is not None and int(self.pot["Pot_Tick"]) != self.rt_last_tick
            if new_pot or now >= next_cycle + a.rt_wait_s:
                t = now - self.t0
                for m in self.mis:
                    if m["kind"] == "late" and not m["done"] and t >= m["t"]:
                        m["done"] = True
                        self.event("late_answer", t=t, delay_s=m["value"] or 1.0)
                        time.sleep(m["value"] or 1.0)
                k = int(self.pot["Pot_Tick"]) if self.pot is not None else 0
                self.rt_last_tick = k
                self.control(t, k, k, lockstep=False)
                self.summary["realtime_cycles"] += 1
                next_cycle = now + a.period_s
        self.end_run("shutdown")
        self.send(ID_HB_CTL, bytes([NMT_STOPPED]))
        self.bus.shutdown()
        if a.summary:
            with open(a.summary + ".tmp", "w") as f:
                json.dump(self.summary, f, indent=1)
            os.replace(a.summary + ".tmp", a.summary)
        s = self.summary
        print("controller_sdk: done: %d runs, %d lockstep ticks, %d real-time cycles, %d AMP_CMD, %d ramp-downs"
              % (s["runs"], s["lockstep_ticks"], s["realtime_cycles"], s["amp_frames"], s["ramp_downs"]),
              file=sys.stderr)


def argument_parser(description=None):
    ap = argparse.ArgumentParser(description=description or __doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    ap.add_argument("--group", default="239.74.163.2", help="udp_multicast group (python-can channel)")
    ap.add_argument("--port", type=int, default=43113, help="the bench's bus (slot 0: --can-port)")
    ap.add_argument("--dbc", default=DEFAULT_DBC)
    ap.add_argument("--gear", type=float, default=0.01, help="theta_L / theta_m of the actuator (K1 K2)")
    ap.add_argument("--period-s", type=float, default=1e-3, help="control period (real time: own clock)")
    ap.add_argument("--u-c-max", type=float, default=10.0, help="command limit [V]")
    ap.add_argument("--sensor-timeout-s", type=float, default=0.05, help="no valid POT this long -> ramp down")
    ap.add_argument("--ramp-s", type=float, default=0.05, help="ramp-down time")
    ap.add_argument("--rt-wait-s", type=float, default=3e-4,
                    help="real time: compute this long after the period's deadline even without a new POT")
    ap.add_argument("--idle-s", type=float, default=0.5, help="no frames this long -> the run is over")
    ap.add_argument("--rt-start-frames", type=int, default=3,
                    help="real time: this many POT frames without SYNC (within 50 ms) start a real-time run")
    ap.add_argument("--duration", type=float, default=0.0, help="exit after this many seconds (0: until SIGTERM)")
    ap.add_argument("--misbehave", action="append", default=[], help="kind@T[=value] (see above); repeatable")
    ap.add_argument("--summary", help="write a JSON summary here at exit")
    ap.add_argument("--ready-file", help="create this file once the heartbeat is on the bus")
    ap.add_argument("--fifo", type=int, default=0, metavar="PRIO", help="SCHED_FIFO priority if permitted")
    ap.add_argument("--verbose", action="store_true")
    ap.add_argument("--self-test", action="store_true", help="check packing/CRC against canmatrix and exit")
    return ap


def self_test(layouts, dbc):
    db = next(iter(canmatrix.formats.loadp(dbc).values()))
    n = 0
    for f in db.frames:
        l = layouts[f.name]
        for i in range(50):
            vals, raws = {}, {}
            for sig in f.signals:
                if sig.name in (l.crc_sig, l.ctr_sig):
                    continue
                _st, _sz, _sg, factor, offset, lo, hi = l.sig[sig.name]
                rlo, rhi = round((lo - offset) / factor), round((hi - offset) / factor)
                raw = rlo + (i * 7919 + len(sig.name) * 104729) % (rhi - rlo + 1)
                vals[sig.name], raws[sig.name] = raw * factor + offset, raw
            ctr = i % 15
            ours = l.pack(vals, ctr)
            if l.ctr_sig:
                raws[l.ctr_sig] = ctr
            if l.crc_sig:
                raws[l.crc_sig] = 0
            theirs = bytearray(f.encode({s.name: raws.get(s.name, 0) for s in f.signals}))
            if l.data_id is not None:
                theirs[0] = e2e_p01_crc(l.data_id, theirs)
            if bytes(ours) != bytes(theirs):
                print(f"controller_sdk self-test: {f.name}: {ours.hex()} != {theirs.hex()}", file=sys.stderr)
                return 1
            n += 1
    print(f"controller_sdk self-test: {n} frames packed identically to canmatrix (FIN_CMD, AMP_CMD, …), CRC ok")
    return 0


def main(update, reset=None, argv=None, description=None, extra_args=None):
    """Entry point of a controller script: parses the SDK's options (plus `extra_args(parser)`), returns the
    parsed namespace to `reset`/`update` through their closures if needed, and runs until SIGTERM."""
    ap = argument_parser(description)
    if extra_args:
        extra_args(ap)
    a = ap.parse_args(argv)
    layouts = load_layouts(a.dbc)
    if a.self_test:
        return self_test(layouts, a.dbc)
    if a.fifo > 0:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(a.fifo))
        except (PermissionError, OSError) as e:
            print(f"controller_sdk: SCHED_FIFO {a.fifo} not permitted ({e})", file=sys.stderr)
    global ARGS
    ARGS = a
    ControllerNode(a, layouts, update, reset).run()
    return 0


ARGS = None  # the parsed options, for controllers that need them (gear, period)
