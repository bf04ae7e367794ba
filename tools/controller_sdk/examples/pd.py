#!/usr/bin/python3
"""Example controller for finhil's bench, written with the Python controller SDK: PD on the fin angle plus the
reference's feed-forward, from the autopilot's FIN_CMD and the actuator's POT/TACH frames.

    u_c = (alpha_d - a1 * omega_d) / b + Kp (theta_d - theta_L) + Kd (omega_d - omega_L)      [fin side]

with the actuator's nominal fin-side model theta_L'' = a1 theta_L' + b u_c (reference card: a1 = -181.5 1/s,
b = b1 * gear = 144.3 rad/s^2/V) and closed-loop poles at omega_n = 300 rad/s, zeta = 0.8 (5 % of the 1 kHz
sample rate). In real time the command takes effect about one period later (m.delay_s): the PD compares the
fin and the reference predicted to that instant. |u_c| <= 6 V: at standstill i_a = K_a u_c / R = 2.4 * 6 / 0.3 = 48 A, below the actuator's 60 A
over-current interlock (a real-time run that starts while the reference already moves asks for a velocity
step). Without a tachometer frame the fin rate is the difference of two potentiometer angles.

Run (inside a loopback-only namespace, see tools/controller_sdk/finhil_controller_sdk.py):
    /usr/bin/python3 tools/controller_sdk/examples/pd.py --port 43113
then  finhil bench run scenarios/paper.yaml --controller-profile config/controllers/python_pd.yaml
"""
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
import finhil_controller_sdk as sdk  # noqa: E402

A1, B = -181.54, 144.27          # nominal fin-side model of the reference card
WN, ZETA = 300.0, 0.8
KP = WN * WN / B                 # 624 V/rad
KD = (2.0 * ZETA * WN + A1) / B  # 2.07 V s/rad
U_MAX = 6.0                      # [V] keeps the start-up current below the over-current interlock
state = {"prev": None}


def reset(m, r):
    state["prev"] = None


def update(m, r):
    """One control tick: Measurement m, Reference r (SI, fin side) -> u_c [V]."""
    if m.omega_L is not None and m.tach_valid:
        rate = m.omega_L
    else:  # no tachometer: difference the potentiometer
        prev = state["prev"]
        rate = 0.0 if prev is None else (m.theta_L - prev) / m.period_s
    state["prev"] = m.theta_L
    # the command takes effect m.delay_s later (0 in lockstep, ~1 period in real time): compare where the fin
    # and the reference will be by then
    d = m.delay_s
    theta, theta_d, omega_d = m.theta_L + rate * d, r.theta_L + r.omega_L * d, r.omega_L + r.alpha_L * d
    u_ff = (r.alpha_L - A1 * omega_d) / B
    u = u_ff + KP * (theta_d - theta) + KD * (omega_d - rate)
    return max(-U_MAX, min(U_MAX, u))


if __name__ == "__main__":
    sys.exit(sdk.main(update, reset, description="finhil example PD controller (Python SDK)"))
