#!/usr/bin/python3
"""Stand-in real fin actuator for finhil's bench (contract: docs/actuator-contract.md).

Deliberately independent of finhil's C++ code: python-can (udp_multicast interface, Debian python3-can), NumPy,
and canmatrix only to read the signal layout out of hil_io/fin_actuator.dbc; packing, AUTOSAR E2E profile 1
CRC/counter, the state machine, the watchdog and the physics are implemented here from the written contract.

Physics (its own model and parameters, inside the reference card's uncertainty box but not equal to it):
DC motor with quasi-static armature current (L neglected: a 2nd-order model), viscous + Coulomb friction,
100:1 gear, fin inertia lumped at the motor, hydrodynamic load T_L = (d1 th + d2 th^3) 1/2 rho A U^2 (d1, d2, U
inside the box), elastic end stops at +-30 deg. RK4, 2 sub-steps per 1 ms tick.

Run inside a network namespace whose only multicast route is loopback (python-can joins on the default-route
interface):  tools/netns/confine.sh -- /usr/bin/python3 tools/standin_actuator/standin_actuator.py ...

Misbehaviour switches for the safety tests (T = seconds after the first AMP_CMD with Amp_Enable = 1, or
"@start" / absolute "@+T" after program start):
  stop-sending@T          stop sending every frame (sensors, status, heartbeat); keep listening
  out-of-range-angle@T[=DEG]   report Pot_Angle = DEG (default 60: outside the +-35 deg potentiometer)
  bad-crc@T               corrupt the E2E CRC of every POT/TACH/ACT_STATUS frame
  no-heartbeat[@T]        stop the heartbeat (default from the start)
  enabled-at-start        report St_State = Enabled before any AMP_CMD (a broken ECU; pre-run must refuse)
  stuck-pot@T             freeze Pot_Counts/Pot_Angle at their value at T while the fin moves on
  clipped-tach@T          set Tach_ClipHigh on every TACH frame (a tach at its rail)
  latched-fault           boot into Fault with St_WatchdogTripped (a fault left over from an earlier run);
                          Amp_Enable = 0 + Amp_FaultReset = 1 leaves it, as the contract says
  late-apply@T[=S]        apply every AMP_CMD received from T on S seconds (default 0.005) after its reception
                          (ACT_APPLIED reports the late application truthfully, as a real late drive would)
Commands are applied when they arrive (the loop waits on the socket between its ticks), not at the next tick;
ACT_APPLIED (0x481) echoes the applied command's Amp_Tick/Amp_Counter and its age after every POT.
Sensor calibration parameters (--param): pot_bits (ADC bits, default 12), pot_mount_offset_deg (the pot is
mounted this far off: Pot_Counts read theta_L + offset, Pot_Angle is corrected by the ECU's calibration).
The summary JSON (--summary) records when each misbehaviour started and when the amplifier was disabled
(by an AMP_CMD with Amp_Enable = 0 or by this actuator's own watchdog), so a test can check the bound.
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
    import numpy as np
    import canmatrix.formats
except ImportError as e:  # pragma: no cover
    print(f"standin: SKIP: missing module: {e}", file=sys.stderr)
    sys.exit(77)

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
DEFAULT_DBC = os.path.join(REPO, "hil_io", "fin_actuator.dbc")

# ------------------------------------------------------------------------------------------------ contract
ID_SYNC, ID_AMP, ID_POT, ID_TACH, ID_STATUS, ID_APPLIED = 0x080, 0x101, 0x181, 0x281, 0x381, 0x481
ID_HB_ACT = 0x701
NMT_BOOTUP, NMT_STOPPED, NMT_OPERATIONAL = 0x00, 0x04, 0x05
ST_BOOT, ST_DISABLED, ST_ENABLED, ST_FAULT = 0, 1, 2, 3


sys.path.insert(0, os.path.join(REPO, "tools", "python"))
from finhil_contract import Layout, e2e_p01_crc, load_layouts  # noqa: E402,F401  (CRC, E2E profile 1, DBC layouts)



class E2eReceiver:
    """Receiver-side profile-1 check of one message: CRC, counter 0..14, delta 1..3 accepted."""

    def __init__(self, layout, max_delta=3):
        self.l, self.max_delta, self.last = layout, max_delta, None
        self.errors = 0

    def check(self, data):
        if len(data) != self.l.dlc:
            self.errors += 1
            return None
        if e2e_p01_crc(self.l.data_id, data) != data[0]:
            self.errors += 1
            return None
        ctr = data[1] & 0x0F
        if ctr == 15:
            self.errors += 1
            return None
        if self.last is not None:
            delta = (ctr - self.last) % 15
            if delta == 0:
                self.errors += 1
                return None
            if delta > self.max_delta:
                self.errors += 1
                self.last = ctr  # re-anchor
                return None
        self.last = ctr
        return self.l.unpack(data)


# ------------------------------------------------------------------------------------------------ physics
DEFAULT_PARAMS = dict(
    # electrical / amplifier (reference card: R 0.299, Kt = Ke 0.0302, Ka 2.4, u_c_max 10 V, 24 V)
    R=0.33, Kt=0.0290, Ke=0.0290, Ka=2.4, u_c_max=10.0, V_supply=24.0, i_max=60.0,
    # mechanics: motor-side equivalent inertia (card: I_eq = 1.68e-5), friction, gear 100:1, end stops
    J=1.85e-5, b_v=2.0e-6, T_c=2.0e-4, w_s=0.5, gear=0.01, theta_L_stop=math.radians(30.0),
    k_stop=1.0e5, c_stop=20.0,
    # hydrodynamics: eq. 14 with d1, d2, U inside the card's box (d1 0.0378..0.1134, d2 -1.0065..-0.3355, U 10..20)
    d1=0.090, d2=-0.80, rho=1025.0, A=0.02, U=14.0,
    # sensors: pot 12 bit over +-35 deg at the fin, tach 3 V/krpm +-10 V 12 bit signed
    pot_min=math.radians(-35.0), pot_max=math.radians(35.0), pot_bits=12, pot_noise=5e-5,
    tach_v_per_krpm=3.0, tach_range_v=10.0, tach_bits=12, tach_noise_v=0.002,
    theta_L0=0.0, pot_mount_offset_deg=0.0,
)


class Plant:
    def __init__(self, p, rng):
        self.p, self.rng = p, rng
        self.th = p["theta_L0"] / p["gear"]  # motor angle
        self.w = 0.0
        self.i = 0.0
        self.saturated = False
        self.end_stop = 0  # -1, 0, +1
        self.q = 0.5 * p["rho"] * p["A"] * p["U"] ** 2

    def _accel(self, th, w, u, enabled):
        """(dω/dt, i_a) at motor angle th, speed w, amplifier voltage u."""
        p = self.p
        gear = p["gear"]
        if enabled:
            i = (u - p["Ke"] * w) / p["R"]
            i = -p["i_max"] if i < -p["i_max"] else (p["i_max"] if i > p["i_max"] else i)
        else:
            i = -p["Ke"] * w / p["R"]  # amplifier off = braking (0 V across the motor, contract §6)
        thL, wL = gear * th, gear * w
        T_L = (p["d1"] * thL + p["d2"] * thL * thL * thL) * self.q
        lim = p["theta_L_stop"]
        if thL > lim:
            T_L += p["k_stop"] * (thL - lim) + p["c_stop"] * wL
        elif thL < -lim:
            T_L += p["k_stop"] * (thL + lim) + p["c_stop"] * wL
        T_f = p["b_v"] * w + p["T_c"] * math.tanh(w / p["w_s"])
        return (p["Kt"] * i - T_f - gear * T_L) / p["J"], i

    def step(self, u_c, enabled, dt, substeps=2):
        p = self.p
        self.q = 0.5 * p["rho"] * p["A"] * p["U"] ** 2
        uc = max(-p["u_c_max"], min(p["u_c_max"], u_c)) if enabled else 0.0
        u = max(-p["V_supply"], min(p["V_supply"], p["Ka"] * uc)) if enabled else 0.0
        self.saturated = enabled and (abs(u_c) > p["u_c_max"] or abs(p["Ka"] * uc) > p["V_supply"])
        h = dt / substeps
        th, w = self.th, self.w
        f = self._accel
        for _ in range(substeps):
            a1, _ = f(th, w, u, enabled)
            w2 = w + 0.5 * h * a1
            a2, _ = f(th + 0.5 * h * w, w2, u, enabled)
            w3 = w + 0.5 * h * a2
            a3, _ = f(th + 0.5 * h * w2, w3, u, enabled)
            w4 = w + h * a3
            a4, _ = f(th + h * w3, w4, u, enabled)
            th += h / 6.0 * (w + 2 * w2 + 2 * w3 + w4)
            w += h / 6.0 * (a1 + 2 * a2 + 2 * a3 + a4)
        self.th, self.w = th, w
        self.i = f(th, w, u, enabled)[1]
        thL = p["gear"] * th
        self.end_stop = 1 if thL >= p["theta_L_stop"] else (-1 if thL <= -p["theta_L_stop"] else 0)

    def pot(self, noise):
        """(counts, calibrated fin angle, clip_low, clip_high) of a 12-bit potentiometer on the fin."""
        p = self.p
        off = math.radians(p["pot_mount_offset_deg"])
        thL = p["gear"] * self.th + noise + off  # the wiper reads the mounting offset too
        full = (1 << int(p["pot_bits"])) - 1
        x = (thL - p["pot_min"]) / (p["pot_max"] - p["pot_min"]) * full
        counts = int(min(max(round(x), 0), full))
        angle = p["pot_min"] + counts / full * (p["pot_max"] - p["pot_min"]) - off  # the ECU's calibration
        return counts, angle, counts == 0, counts == full

    def tach(self, noise_v):
        p = self.p
        v = self.w * 60.0 / (2 * math.pi) / 1000.0 * p["tach_v_per_krpm"] + noise_v
        full = (1 << (p["tach_bits"] - 1)) - 1
        counts = int(min(max(round(v / p["tach_range_v"] * full), -full - 1), full))
        speed = counts / full * p["tach_range_v"] / p["tach_v_per_krpm"] * 1000.0 * 2 * math.pi / 60.0
        return counts, speed, counts <= -full - 1, counts >= full


# ------------------------------------------------------------------------------------------------ actuator
def parse_misbehave(items):
    out = []
    for it in items:
        for part in it.split(","):
            part = part.strip()
            if not part:
                continue
            kind, _, rest = part.partition("@")
            when, _, value = rest.partition("=")
            if kind not in ("stop-sending", "out-of-range-angle", "bad-crc", "no-heartbeat", "enabled-at-start",
                            "stuck-pot", "clipped-tach", "latched-fault", "late-apply"):
                raise SystemExit(f"standin: unknown misbehaviour '{kind}'")
            absolute = when.startswith("+") or when == "start"
            t = 0.0 if when in ("", "start") else float(when.lstrip("+"))
            if kind in ("no-heartbeat", "enabled-at-start", "latched-fault") and when == "":
                absolute = True
            out.append(dict(kind=kind, t=t, absolute=absolute, value=float(value) if value else None,
                            active=False, t_start=None))
    return out


class Actuator:
    def __init__(self, a, layouts, params):
        self.a, self.L, self.p = a, layouts, params
        self.rng = np.random.default_rng(a.seed)
        self.plant = Plant(params, self.rng)
        self.bus = can.Bus(interface="udp_multicast", channel=a.group, port=a.port, hop_limit=1)
        self.amp_rx = E2eReceiver(layouts["AMP_CMD"])
        self.ctr = {ID_POT: 0, ID_TACH: 0, ID_STATUS: 0, ID_APPLIED: 0}
        self.state = ST_BOOT
        self.enable_cmd, self.u_c, self.amp_tick = False, 0.0, 0
        self.last_amp_t = None
        self.e2e_error_count, self.e2e_seen = 0, False
        self.watchdog_tripped, self.watchdog_trips = False, 0
        self.mis = parse_misbehave(a.misbehave)
        self.t0 = time.monotonic()
        self.t_first_enable = None
        self.events = []
        self.summary = dict(amp_frames=0, amp_enable_frames=0, enabled_time_s=0.0, max_abs_fin_angle_rad=0.0,
                            watchdog_trips=0, frames_sent=0, fault_resets=0)
        self.true_angle_sum, self.true_angle_sq, self.true_angle_n = 0.0, 0.0, 0
        self.stuck_pot = None  # (counts, angle) frozen by stuck-pot
        self.last_enable1_t = None
        self.first_disable_after_mis = None
        self.last_status = None
        self.t_plant = 0.0      # the plant is integrated up to this time (s after start)
        self.pending = []       # late-apply: (due_s, t_rx, command) in arrival order
        self.applied = None     # the command the output follows: dict(tick, counter, enable, t_s)
        self.noise_pot = self.rng.normal(0.0, params["pot_noise"], 65536) if params["pot_noise"] > 0 else None
        self.noise_tach = self.rng.normal(0.0, params["tach_noise_v"], 65536) if params["tach_noise_v"] > 0 else None

    # -- misbehaviour bookkeeping
    def active(self, kind):
        return any(m["active"] for m in self.mis if m["kind"] == kind)

    def update_misbehaviour(self, t):
        for m in self.mis:
            if m["active"]:
                continue
            if m["absolute"]:
                due = t >= m["t"]
            else:
                due = self.t_first_enable is not None and t >= self.t_first_enable + m["t"]
            if due:
                m["active"], m["t_start"] = True, t
                self.event(t, "misbehave", kind=m["kind"])

    def event(self, t, name, **kw):
        e = dict(t_s=round(t, 6), event=name, **kw)
        self.events.append(e)
        if self.a.verbose:
            print("standin:", json.dumps(e), file=sys.stderr, flush=True)

    # -- bus
    def send(self, can_id, data):
        if self.active("stop-sending"):
            return
        try:
            self.bus.send(can.Message(arbitration_id=can_id, data=bytes(data), is_extended_id=False))
            self.summary["frames_sent"] += 1
        except can.CanError as e:  # pragma: no cover
            print(f"standin: send failed: {e}", file=sys.stderr)

    def send_e2e(self, name, values):
        l = self.L[name]
        data = l.pack(values, self.ctr[l.id])
        self.ctr[l.id] = (self.ctr[l.id] + 1) % 15
        if self.active("bad-crc"):
            data[0] ^= 0x5A
        self.send(l.id, data)

    def receive(self, timeout=0.0):
        """Every queued AMP_CMD (waiting up to timeout for the first), each applied at its arrival (late-apply:
        S later, see apply_due). Returns whether a frame arrived."""
        got = False
        while True:
            m = self.bus.recv(timeout=timeout)
            timeout = 0.0
            if m is None:
                return got
            got = True
            if m.is_extended_id or m.is_remote_frame or m.arbitration_id != ID_AMP:
                continue  # own frames come back over multicast loopback; heartbeats of others are not needed
            t = time.monotonic() - self.t0
            v = self.amp_rx.check(bytes(m.data))
            if v is None:
                self.e2e_error_count = min(255, self.e2e_error_count + 1)
                self.e2e_seen = True
                continue
            self.summary["amp_frames"] += 1
            self.last_amp_t = t
            cmd = (v["Amp_Enable"] >= 0.5, v["Amp_FaultReset"] >= 0.5, v["Amp_Uc"], int(v["Amp_Tick"]),
                   int(v["Amp_Counter"]))
            late = next((m_ for m_ in self.mis if m_["active"] and m_["kind"] == "late-apply"), None)
            if late is not None:
                self.pending.append((t + (late["value"] if late["value"] is not None else 0.005), cmd))
            else:
                self.apply(t, cmd)

    def apply_due(self, t):
        """late-apply: the commands whose time has come, in arrival order, each at its due time."""
        while self.pending and self.pending[0][0] <= t:
            due, cmd = self.pending.pop(0)
            self.apply(due, cmd)

    def next_due(self):
        return self.pending[0][0] if self.pending else None

    def apply(self, t, cmd):
        """The command takes effect at t: the plant runs up to t on the previous command first."""
        self.advance(t)
        enable, reset, u_c, tick, counter = cmd
        self.on_amp(t, enable, reset, u_c, tick)
        if self.state in (ST_DISABLED, ST_ENABLED):
            self.applied = dict(tick=tick, counter=counter, enable=enable, t_s=t)

    def advance(self, t):
        """Integrate the plant from t_plant to t with the command in force (at most 10 ms at once)."""
        dt = t - self.t_plant
        if dt <= 0.0:
            return
        enabled = self.state == ST_ENABLED
        self.plant.step(self.u_c, enabled, min(dt, 0.01))
        if enabled:
            self.summary["enabled_time_s"] += dt
        self.t_plant = t

    def applied_values(self, tick, t):
        """ACT_APPLIED: the command the output follows (none in Boot and Fault) and its age at t."""
        a = self.applied if self.state in (ST_DISABLED, ST_ENABLED) else None
        if a is None:
            return {"Ap_Valid": 0.0, "Ap_Enable": 0.0, "Ap_Tick": float(tick & 0xFFFF), "Ap_CmdTick": 0.0,
                    "Ap_CmdCounter": 0.0, "Ap_Age": 0.0}
        return {"Ap_Valid": 1.0, "Ap_Enable": float(a["enable"]), "Ap_Tick": float(tick & 0xFFFF),
                "Ap_CmdTick": float(a["tick"]), "Ap_CmdCounter": float(a["counter"]), "Ap_Age": max(0.0, t - a["t_s"])}

    def on_amp(self, t, enable, reset, u_c, tick):
        self.amp_tick = tick
        if enable:
            self.summary["amp_enable_frames"] += 1
            self.last_enable1_t = t
        if self.state == ST_FAULT:
            if reset and not enable:
                self.summary["fault_resets"] += 1
                self.set_state(t, ST_DISABLED, "fault reset")
                self.watchdog_tripped = False
            return
        if self.state == ST_BOOT:
            return
        if enable and self.state == ST_DISABLED:
            self.set_state(t, ST_ENABLED, "Amp_Enable = 1")
            if self.t_first_enable is None:
                self.t_first_enable = t
        elif not enable and self.state == ST_ENABLED:
            self.set_state(t, ST_DISABLED, "Amp_Enable = 0")
            self.note_disable(t, "amp_cmd")
        self.enable_cmd, self.u_c = enable, u_c

    def note_disable(self, t, how):
        if self.first_disable_after_mis is None and any(m["active"] for m in self.mis):
            self.first_disable_after_mis = dict(t_s=t, by=how)

    def set_state(self, t, s, why):
        if s != self.state:
            self.event(t, "state", state=["Boot", "Disabled", "Enabled", "Fault"][s], why=why)
            self.state = s

    # -- frames
    def status_values(self, tick):
        return {
            "St_State": float(ST_ENABLED if self.active("enabled-at-start") and self.state == ST_DISABLED else self.state),
            "St_Tick": float(tick & 0xFFFF),
            "St_AmpSaturated": float(self.plant.saturated),
            "St_OverCurrent": float(abs(self.plant.i) >= self.p["i_max"] - 1e-9),
            "St_WatchdogTripped": float(self.watchdog_tripped),
            "St_EndStopNeg": float(self.plant.end_stop < 0),
            "St_EndStopPos": float(self.plant.end_stop > 0),
            "St_SafeState": float(self.state == ST_FAULT),
            "St_E2eErrorSeen": float(self.e2e_seen),
            "St_SensorFault": 0.0,
            "St_E2eErrorCount": float(self.e2e_error_count),
            "St_Current": self.plant.i,
        }

    def run(self):
        a, p = self.a, self.p
        T = 1.0 / a.rate_hz
        boot_s = 0.2
        next_t = self.t0
        hb_next = 0.0
        st_next = 0.0
        stop = {"flag": False}
        signal.signal(signal.SIGTERM, lambda *_: stop.__setitem__("flag", True))
        signal.signal(signal.SIGINT, lambda *_: stop.__setitem__("flag", True))
        # boot-up heartbeat (CANopen boot-up message)
        self.send(ID_HB_ACT, bytes([NMT_BOOTUP]))
        print(f"standin: on udp_multicast {a.group}:{a.port}, {a.rate_hz:g} Hz, watchdog {a.watchdog_s:g} s",
              file=sys.stderr, flush=True)
        while not stop["flag"]:
            now = time.monotonic()
            t = now - self.t0
            if a.duration > 0 and t >= a.duration:
                break
            if now < next_t:
                # between ticks: wait on the socket (an AMP_CMD is applied when it arrives) or a late command's time
                due = self.next_due()
                until = next_t if due is None else min(next_t, self.t0 + due)
                if until > now:
                    self.receive(timeout=min(until - now, 0.002))
                self.apply_due(time.monotonic() - self.t0)
                continue
            k = int((now - self.t0) / T)  # sample tick: index of the nominal sampling instant
            next_t = self.t0 + (k + 1) * T
            self.update_misbehaviour(t)
            self.receive()
            self.apply_due(t)
            if self.state == ST_BOOT and t >= boot_s:
                if self.active("latched-fault"):
                    self.set_state(t, ST_FAULT, "latched fault from an earlier run")
                    self.watchdog_tripped = True
                else:
                    self.set_state(t, ST_DISABLED, "boot complete")
                if a.ready_file:
                    with open(a.ready_file + ".tmp", "w") as fh:
                        fh.write(f"{t:.6f}\n")
                    os.replace(a.ready_file + ".tmp", a.ready_file)
            # own watchdog (armed while Enabled)
            if self.state == ST_ENABLED and self.last_amp_t is not None and t - self.last_amp_t > a.watchdog_s:
                self.set_state(t, ST_FAULT, "watchdog: no valid AMP_CMD for %.3f s" % (t - self.last_amp_t))
                self.watchdog_tripped = True
                self.summary["watchdog_trips"] += 1
                self.note_disable(t, "watchdog")
            enabled = self.state == ST_ENABLED
            self.advance(t)
            if enabled:
                thL_true = p["gear"] * self.plant.th
                self.true_angle_sum += thL_true
                self.true_angle_sq += thL_true * thL_true
                self.true_angle_n += 1
            thL = p["gear"] * self.plant.th
            self.summary["max_abs_fin_angle_rad"] = max(self.summary["max_abs_fin_angle_rad"], abs(thL))
            if self.state != ST_BOOT:
                kk = k & 0xFFFF
                counts, angle, clo, chi = self.plant.pot(self.noise_pot[k & 0xFFFF] if self.noise_pot is not None else 0.0)
                for m in self.mis:
                    if m["active"] and m["kind"] == "out-of-range-angle":
                        angle = math.radians(m["value"] if m["value"] is not None else 60.0)
                if self.active("stuck-pot"):
                    if self.stuck_pot is None:
                        self.stuck_pot = (counts, angle)
                    counts, angle = self.stuck_pot
                self.send_e2e("POT", {"Pot_Fault": 0.0, "Pot_ClipLow": float(clo), "Pot_ClipHigh": float(chi),
                                      "Pot_Emulated": 0.0, "Pot_Tick": float(kk), "Pot_Counts": float(counts),
                                      "Pot_Angle": angle})
                if not a.no_tach:
                    tc, sp, tlo, thi = self.plant.tach(self.noise_tach[k & 0xFFFF] if self.noise_tach is not None else 0.0)
                    thi = thi or self.active("clipped-tach")
                    self.send_e2e("TACH", {"Tach_Fault": 0.0, "Tach_ClipLow": float(tlo), "Tach_ClipHigh": float(thi),
                                           "Tach_Emulated": 0.0, "Tach_Tick": float(kk), "Tach_Counts": float(tc),
                                           "Tach_Speed": sp})
                self.send_e2e("ACT_APPLIED", self.applied_values(kk, t))
                sv = self.status_values(k)
                key = tuple(v for n, v in sv.items() if n not in ("St_Tick", "St_Current"))
                if t >= st_next or key != self.last_status:
                    self.send_e2e("ACT_STATUS", sv)
                    self.e2e_seen = False
                    self.last_status = key
                    st_next = t + 1.0 / a.status_rate_hz
            if t >= hb_next:
                hb_next = t + 1.0 / a.heartbeat_rate_hz
                if not self.active("no-heartbeat"):
                    self.send(ID_HB_ACT, bytes([NMT_OPERATIONAL if self.state != ST_BOOT else NMT_BOOTUP]))
        self.finish()

    def finish(self):
        # leave the bus in a defined state: amplifier off, NMT Stopped
        t = time.monotonic() - self.t0
        if self.state == ST_ENABLED:
            self.set_state(t, ST_DISABLED, "shutdown")
        for m in self.mis:
            m["active"] = m["active"] and m["kind"] != "stop-sending"
        self.send(ID_HB_ACT, bytes([NMT_STOPPED]))
        self.bus.shutdown()
        s = self.summary
        s["t_first_enable_s"] = self.t_first_enable
        s["last_enable1_rx_s"] = self.last_enable1_t
        s["misbehave"] = [dict(kind=m["kind"], t_s=m["t_start"], value=m["value"]) for m in self.mis]
        first = min((m["t_start"] for m in self.mis if m["t_start"] is not None), default=None)
        s["misbehave_start_s"] = first
        s["disable_after_misbehave"] = self.first_disable_after_mis
        if first is not None and self.first_disable_after_mis is not None:
            s["disable_latency_s"] = self.first_disable_after_mis["t_s"] - first
        s["final_state"] = ["Boot", "Disabled", "Enabled", "Fault"][self.state]
        if self.true_angle_n > 0:  # the true fin angle while enabled (the bench has no ground truth here)
            mean = self.true_angle_sum / self.true_angle_n
            s["true_fin_angle_mean_deg"] = math.degrees(mean)
            s["true_fin_angle_rms_deg"] = math.degrees(math.sqrt(self.true_angle_sq / self.true_angle_n))
        s["amp_e2e_errors"] = self.amp_rx.errors
        s["events"] = self.events
        s["params"] = {k: v for k, v in self.p.items()}
        if self.a.summary:
            tmp = self.a.summary + ".tmp"
            with open(tmp, "w") as f:
                json.dump(s, f, indent=1)
            os.replace(tmp, self.a.summary)
        print("standin: done: %d AMP_CMD, enabled %.3f s, %d watchdog trips, state %s" %
              (s["amp_frames"], s["enabled_time_s"], s["watchdog_trips"], s["final_state"]), file=sys.stderr)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    ap.add_argument("--group", default="239.74.163.2", help="udp_multicast group (python-can channel)")
    ap.add_argument("--port", type=int, default=43113)
    ap.add_argument("--dbc", default=DEFAULT_DBC)
    ap.add_argument("--rate-hz", type=float, default=1000.0, help="POT/TACH sample rate")
    ap.add_argument("--status-rate-hz", type=float, default=100.0)
    ap.add_argument("--heartbeat-rate-hz", type=float, default=10.0)
    ap.add_argument("--watchdog-s", type=float, default=0.05, help="AMP_CMD watchdog while Enabled")
    ap.add_argument("--no-tach", action="store_true", help="an actuator without tachometer (no TACH frames)")
    ap.add_argument("--param", action="append", default=[], metavar="KEY=VALUE", help="override a physics parameter")
    ap.add_argument("--seed", type=int, default=6)
    ap.add_argument("--duration", type=float, default=0.0, help="exit after this many seconds (0: until SIGTERM)")
    ap.add_argument("--misbehave", action="append", default=[], help="kind@T[=value] (see above); repeatable")
    ap.add_argument("--summary", help="write a JSON summary here at exit")
    ap.add_argument("--ready-file", help="create this file once boot is complete and POT/TACH/ACT_STATUS flow "
                    "(scripts wait on it instead of guessing how long a loaded machine needs to start Python)")
    ap.add_argument("--verbose", action="store_true")
    ap.add_argument("--fifo", type=int, default=0, metavar="PRIO",
                    help="run with SCHED_FIFO at this priority if permitted (the loop sleeps between ticks)")
    ap.add_argument("--self-test", action="store_true", help="check packing/CRC against canmatrix and exit")
    a = ap.parse_args(argv)
    layouts = load_layouts(a.dbc)
    if a.self_test:
        return self_test(layouts)
    params = dict(DEFAULT_PARAMS)
    for kv in a.param:
        k, _, v = kv.partition("=")
        if k not in params:
            raise SystemExit(f"standin: unknown parameter '{k}' (known: {', '.join(sorted(params))})")
        params[k] = float(v)
    if a.fifo > 0:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(a.fifo))
        except (PermissionError, OSError) as e:
            print(f"standin: SCHED_FIFO {a.fifo} not permitted ({e}); running SCHED_OTHER", file=sys.stderr)
    Actuator(a, layouts, params).run()
    return 0


def self_test(layouts):
    """Our packer vs. canmatrix's encoder on seeded random values; our CRC on the AUTOSAR check value."""
    db = next(iter(canmatrix.formats.loadp(DEFAULT_DBC).values()))
    rng = np.random.default_rng(1)
    n = 0
    for f in db.frames:
        l = layouts[f.name]
        for _ in range(200):
            vals, cm_vals = {}, {}
            for sig in f.signals:
                start, size, signed, factor, offset, lo, hi = l.sig[sig.name]
                if sig.name in (l.crc_sig, l.ctr_sig):
                    continue
                raw_lo, raw_hi = round((lo - offset) / factor), round((hi - offset) / factor)
                raw = int(rng.integers(raw_lo, raw_hi + 1))
                vals[sig.name] = raw * factor + offset
                cm_vals[sig.name] = raw  # Frame.encode packs raw values (canmatrix: phys2raw is separate)
            ctr = int(rng.integers(0, 15))
            ours = l.pack(vals, ctr)
            if l.ctr_sig:
                cm_vals[l.ctr_sig] = ctr
            if l.crc_sig:
                cm_vals[l.crc_sig] = 0
            theirs = bytearray(f.encode({k: cm_vals.get(k, 0) for k in (s.name for s in f.signals)}))
            if l.data_id is not None:
                theirs[0] = e2e_p01_crc(l.data_id, theirs)
            if bytes(ours) != bytes(theirs):
                print(f"standin self-test: {f.name} mismatch {ours.hex()} != {theirs.hex()} for {vals}", file=sys.stderr)
                return 1
            back = l.unpack(ours)
            for k, v in vals.items():
                if abs(back[k] - v) > 1e-9 * max(1.0, abs(v)):
                    print(f"standin self-test: {f.name}.{k} {back[k]} != {v}", file=sys.stderr)
                    return 1
            if l.data_id is not None:
                bad = bytearray(ours)
                bad[-1] ^= 0x01
                if E2eReceiver(l).check(bytes(bad)) is not None:
                    print(f"standin self-test: {f.name}: a flipped bit passed the E2E check", file=sys.stderr)
                    return 1
            n += 1
    print(f"standin self-test: {n} frames packed identically to canmatrix, CRC check value 0x4B ok")
    return 0


if __name__ == "__main__":
    sys.exit(main())
