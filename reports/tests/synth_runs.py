"""Synthetic finhil run directories (docs/records.md) for the reporter's tests.

A closed tracking-error loop  x~' = (A - B K) x~ + B e(t)  is integrated with NumPy (RK4, 1 kHz) around a
sine reference, with a bounded "true uncertainty" e(t), so the records look like a real run: a transient,
then an ultimately bounded error. The design's certificate is a sampled_ellipsoid E = {x~' M x~ <= c} (the
contract of design.json) with every assumption stated. Deterministic for a given seed. Only the standard
library and NumPy.
"""
import json
import math
import os

import numpy as np

GEAR = 0.01
COLS = ["t_s", "theta_d_m_rad", "omega_d_m_radps", "alpha_d_m_radps2", "u_c_V", "y_theta_m_rad",
        "y_omega_m_radps", "xhat1_rad", "xhat2_radps", "mu_au", "p_V", "rho_V", "compute_ns", "theta_m_rad",
        "omega_m_radps", "i_a_A", "theta_L_rad", "omega_L_radps", "T_L_Nm", "u_V", "u_c_applied_V",
        "U_mps", "e_true_V", "saturated", "at_end_stop", "safe_state", "flags"]


def lyap(Abar, Q):
    """Solve Abar' P + P Abar = -Q (2x2) with a Kronecker system."""
    n = Abar.shape[0]
    M = np.kron(np.eye(n), Abar.T) + np.kron(Abar.T, np.eye(n))
    p = np.linalg.solve(M, -Q.reshape(-1, order="F"))
    P = p.reshape(n, n, order="F")
    return 0.5 * (P + P.T)


def _write(path, text):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w") as f:
        f.write(text)


def fmt(v):
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return ""
    return "%.17g" % v


def make_run(run_dir, *, run_id="r1", suite="synth", scenario="sine", controller="robust_full_state",
             k=(40.0, 1.2), e_amp=1.5, rho=2.0, truth=True, tach=True, duration=3.0, settle=1.5,
             v_bound_scale=1.0, seed=1, cert_kind="sampled_ellipsoid", expect="pass", criteria=None,
             outcome="completed", noise=2e-4, spike=None, c_value=1.0, origin="derived", noise_bound=None,
             reason=None):
    rng = np.random.default_rng(seed)
    a1, b1 = -20.0, 200.0
    A = np.array([[0.0, 1.0], [0.0, a1]])
    B = np.array([0.0, b1])
    K = np.array(k)
    Abar = A - np.outer(B, K)
    Q = np.diag([10.0, 0.1])
    P = lyap(Abar, Q)
    dt = 1e-3
    n = int(round(duration / dt)) + 1
    t = np.arange(n) * dt
    thd = 1.0 * np.sin(2 * np.pi * 0.5 * t)
    omd = 1.0 * 2 * np.pi * 0.5 * np.cos(2 * np.pi * 0.5 * t)
    e = e_amp * np.sin(2 * np.pi * 1.3 * t + 0.3) * (1 + 0.2 * np.cos(2 * np.pi * 0.2 * t)) / 1.2
    if spike is not None:  # (t0, t1, value): uncertainty excursion
        e = np.where((t >= spike[0]) & (t < spike[1]), spike[2], e)
    x = np.zeros((n, 2))
    x[0] = [0.3, 0.0]

    def f(xx, ee):
        return Abar @ xx + B * ee

    for i in range(n - 1):
        k1 = f(x[i], e[i]); k2 = f(x[i] + 0.5 * dt * k1, e[i]); k3 = f(x[i] + 0.5 * dt * k2, e[i])
        k4 = f(x[i] + dt * k3, e[i])
        x[i + 1] = x[i] + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    theta = thd + x[:, 0]
    omega = omd + x[:, 1]
    u = np.clip(-(x @ K), -9.0, 9.0)  # within u_c_max = 10 V: saturation-free, as the certificate assumes
    # Certified region: a level set chosen from the run's own steady state times a scale, so that entry
    # happens mid-run (the reporter does not care where V_bound comes from; it is the design's number).
    Vs = np.einsum("ij,jk,ik->i", x, P, x)
    V_bound = float(np.max(Vs[t >= settle]) * 1.25 * v_bound_scale)
    y = theta + rng.normal(0.0, noise, n)
    yw = omega + rng.normal(0.0, 50 * noise, n)
    rows = []
    for i in range(n):
        r = {c: float("nan") for c in COLS}
        r.update(t_s=t[i], theta_d_m_rad=thd[i], omega_d_m_radps=omd[i], alpha_d_m_radps2=0.0, u_c_V=u[i],
                 y_theta_m_rad=y[i], y_omega_m_radps=yw[i] if tach else float("nan"), compute_ns=1500.0 + i % 13,
                 flags=0.0)
        if controller != "pid":
            r.update(rho_V=rho, mu_au=0.0, p_V=0.0)
        if controller == "robust_observer":
            r.update(xhat1_rad=theta[i] + 1e-4 * math.sin(7 * t[i]), xhat2_radps=omega[i])
        if truth:
            r.update(theta_m_rad=theta[i], omega_m_radps=omega[i], theta_L_rad=GEAR * theta[i],
                     omega_L_radps=GEAR * omega[i], u_V=2.4 * u[i], u_c_applied_V=u[i], U_mps=15.0,
                     e_true_V=e[i], saturated=1.0 if abs(u[i]) >= 10 else 0.0, at_end_stop=0.0, safe_state=0.0)
        rows.append(r)
    lines = [",".join(COLS)] + [",".join(fmt(r[c]) for c in COLS) for r in rows]
    _write(os.path.join(run_dir, "timeseries.csv"), "\n".join(lines) + "\n")
    # E = {x~' P x~ <= V_bound} written as {x~' M x~ <= c}, M = P c / V_bound.
    M = P * (c_value / V_bound)
    nb = noise_bound if noise_bound is not None else (10 * noise, 500 * noise)  # 10 sigma: never exceeded
    cert = {"kind": cert_kind}
    if cert_kind == "sampled_ellipsoid":
        cert.update({
            "method": "zoh_sampled_invariant_ellipsoid", "origin": origin,
            "state": ["theta_m_err_rad", "omega_m_err_radps"], "M": M.tolist(), "c": c_value,
            "intersample_peak_fin_deg": 0.01, "entry_time_s": None,
            "inductance": {"exists": True, "bound_fin_deg": 0.5, "bound_motor_deg": 50.0, "note": "synthetic"},
            "assumptions": {"T_s": dt, "rho_max": rho, "delta": 0.0, "delta_feedforward": 0.0, "delta_rho": 0.0,
                            "quantisation": {"theta_m_rad": 0.0, "omega_m_radps": 0.0},
                            "noise_bound": {"theta_m_rad": nb[0], "omega_m_radps": nb[1]},
                            "u_c_max_V": 10.0, "saturation_free": True,
                            "box": {"d1_min": 0.03, "d1_max": 0.12, "U_min": 5.0, "U_max": 20.0},
                            "no_can_loss": True, "no_stale_samples": True},
            "note": "synthetic certificate"})
    elif cert_kind in ("lyapunov_ball", "output_ball"):  # retired kinds (the reporter must reject them)
        cert.update({"V_bound": V_bound, "R": 0.1})
    design = {"controller": controller, "plant": {"I_eq": 0.5, "a1": a1, "b1": b1, "c1": -GEAR / 0.5},
              "A": A.tolist(), "B": B.tolist(), "K": K.tolist(), "Q": Q.tolist(), "P": P.tolist(),
              "uses_tachometer": bool(tach), "certificate": cert}
    if controller == "pid":
        design = {"controller": "pid", "plant": {"I_eq": 0.5, "a1": a1, "b1": b1, "c1": -GEAR / 0.5},
                  "certificate": {"kind": "none"}}
    plan = {"run_id": run_id, "suite": suite, "scenario": scenario, "seed": seed, "duration_s": duration,
            "settle_time_s": settle, "control_period_s": dt, "controller": {"name": controller, "params": []},
            "reference": {"kind": "REF_SINE", "axis": "AXIS_MOTOR", "amplitude_rad": 1.0, "frequency_hz": 0.5},
            "expect": expect, "criteria": criteria if criteria is not None else {"rms_fin_error_deg_max": 0.5}}
    status = {"nodes": [{"node_name": "plant", "role": "ROLE_PLANT", "cycles": n, "deadline_misses": 0,
                         "lateness_p50_us": 3.0, "lateness_p99_us": 9.0, "lateness_max_us": 20.0, "can_tx": 2 * n,
                         "can_rx": n, "can_errors": 0, "e2e_errors": 0, "watchdog_trips": 0, "rss_mib": 12.0},
                        {"node_name": "controller", "role": "ROLE_CONTROLLER", "cycles": n, "deadline_misses": 0,
                         "lateness_p50_us": 4.0, "lateness_p99_us": 11.0, "lateness_max_us": 25.0, "can_tx": n,
                         "can_rx": 2 * n, "can_errors": 0, "e2e_errors": 0, "watchdog_trips": 0, "rss_mib": 10.0}],
              "bus": {"load_percent": 28.0, "load_percent_max": 35.0, "frames_per_s": 3000.0},
              "stop_reasons": []}
    run = {"run_id": run_id, "suite": suite, "scenario": scenario, "outcome": outcome,
           "reason": reason if reason is not None else ("" if outcome == "completed" else "controller node lost liveliness"),
           "wall_s": 0.8,
           "actuator": "emulator" if truth else "external", "truth": bool(truth)}
    for name, obj in (("plan.json", plan), ("design.json", design), ("status.json", status), ("run.json", run)):
        _write(os.path.join(run_dir, name), json.dumps(obj, indent=1))
    return {"P": P, "V_bound": V_bound, "M": M, "c": c_value}
