#!/usr/bin/python3
"""Independent check of the reporter: margin, entry time, V/c, the certified bound, the measurement-noise
assumption and tracking-error numbers recomputed with NumPy from timeseries.csv + design.json + plan.json
alone, compared with `finhil report --format json`.

Definitions (docs/reports.md): x~ = [θ_m − θ_mᵈ, ω_m − ω_mᵈ] (truth) or from the measured columns (velocity
from the tachometer, else a central difference over ±h samples, h = max(1, round(0.005 s / median dt)));
V = x~ᵀ M x~ with the certificate's M; margin = 1 − max_{t ≥ T_settle} sqrt(V / c); entry time = time of the
first sample after the last sample with V > c; bound_motor_deg = sqrt(c (M⁻¹)₁₁) in degrees; noise_theta_m =
max |y_theta_m_rad − theta_m_rad| against quantisation + noise_bound.
"""
import argparse
import csv
import json
import math
import os
import subprocess
import sys
import tempfile

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import synth_runs  # noqa: E402


def load_csv(path):
    with open(path, newline="") as f:
        rd = csv.reader(f)
        header = next(rd)
        data = [[float(c) if c.strip() != "" else np.nan for c in row] for row in rd if row]
    arr = np.array(data, dtype=float)
    return {name: arr[:, i] for i, name in enumerate(header)}


def independent(run_dir):
    ts = load_csv(os.path.join(run_dir, "timeseries.csv"))
    design = json.load(open(os.path.join(run_dir, "design.json")))
    plan = json.load(open(os.path.join(run_dir, "plan.json")))
    run = json.load(open(os.path.join(run_dir, "run.json")))
    t = ts["t_s"]
    Ts = plan["settle_time_s"]
    if run["truth"]:
        x1 = ts["theta_m_rad"] - ts["theta_d_m_rad"]
        x2 = ts["omega_m_radps"] - ts["omega_d_m_radps"]
    else:
        y = ts["y_theta_m_rad"]
        dt = np.median(np.diff(t))
        h = max(1, int(round(0.005 / dt)))
        n = len(t)
        idx = np.arange(n)
        lo = np.maximum(idx - h, 0)
        hi = np.minimum(idx + h, n - 1)
        deriv = (y[hi] - y[lo]) / (t[hi] - t[lo])
        tach = ts.get("y_omega_m_radps", np.full(n, np.nan))
        w = np.where(np.isnan(tach), deriv, tach)
        x1 = y - ts["theta_d_m_rad"]
        x2 = w - ts["omega_d_m_radps"]
    X = np.stack([x1, x2], axis=1)
    cert = design["certificate"]
    M = np.array(cert["M"])
    c = cert["c"]
    V = np.einsum("ij,jk,ik->i", X, M, X)
    after = t >= Ts
    q = V / c
    margin = 1.0 - np.sqrt(np.max(q[after]))
    outside = np.nonzero(V > c)[0]
    if len(outside) == 0:
        entry = t[0]
    elif outside[-1] == len(t) - 1:
        entry = None
    else:
        entry = t[outside[-1] + 1]
    gear = -design["plant"]["c1"] * design["plant"]["I_eq"]
    if run["truth"]:
        fin_err = ts["theta_L_rad"] - gear * ts["theta_d_m_rad"]
    else:
        fin_err = gear * x1
    fe = np.degrees(fin_err[after])
    out = {"margin": margin, "entry_time_s": entry, "rms_fin_error_deg": math.sqrt(np.mean(fe ** 2)),
           "peak_fin_error_deg": np.max(np.abs(fe)), "V_over_c_max": float(np.max(q[after])),
           "bound_motor_deg": math.degrees(math.sqrt(c * np.linalg.inv(M)[0, 0]))}
    if run["truth"]:
        out["noise_theta_m"] = float(np.nanmax(np.abs(ts["y_theta_m_rad"] - ts["theta_m_rad"])))
    return out


def reported(r):
    got = {"margin": r["stability"]["margin"], "entry_time_s": r["stability"]["entry_time_s"],
           "rms_fin_error_deg": r["metrics"]["rms_fin_error_deg"], "peak_fin_error_deg": r["metrics"]["peak_fin_error_deg"],
           "V_over_c_max": r["stability"]["V_over_c_max"], "bound_motor_deg": r["certificate"]["bound_motor_deg"]}
    for a in r["assumptions"]:
        if a["name"] == "noise_theta_m":
            got["noise_theta_m"] = a["value"]
    return got


def close(a, b, rtol=1e-9, atol=1e-12):
    if a is None or b is None:
        return a is None and b is None
    return abs(a - b) <= atol + rtol * max(abs(a), abs(b))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--finhil", required=True)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="finhil-indep-") as tmp:
        suite = os.path.join(tmp, "suite")
        cases = {
            "truth": dict(truth=True),
            "truth_late": dict(truth=True, v_bound_scale=0.5, run_id="r2", seed=2),  # leaves after settle
            "measured_tach": dict(truth=False, tach=True, run_id="r3", seed=3),
            "measured_deriv": dict(truth=False, tach=False, run_id="r4", seed=4, v_bound_scale=3.0),
            "c_scaled": dict(truth=True, c_value=2.5, run_id="r5", seed=5),  # M and c scaled: the same set
            # pot noise (sigma 2e-4) beyond the declared bound 1e-4: outside the certificate, not a failure
            "noise_out": dict(truth=True, run_id="r6", seed=6, noise_bound=(1e-4, 1.0)),
        }
        for name, kw in cases.items():
            synth_runs.make_run(os.path.join(suite, name), scenario=name, **kw)
        out = os.path.join(tmp, "out")
        p = subprocess.run([args.finhil, "report", suite, "--out", out, "--format", "json"], capture_output=True, text=True)
        if p.returncode not in (0, 1):
            print(p.stdout, p.stderr)
            print("FAIL: finhil report exit", p.returncode)
            return 1
        rep = json.load(open(os.path.join(out, "report.json")))
        by_scn = {r["scenario"]: r for r in rep["runs"]}
        bad = 0
        for name in cases:
            ref = independent(os.path.join(suite, name))
            r = by_scn[name]
            got = reported(r)
            for k in ref:
                ok = close(ref[k], got[k])
                print("%-16s %-20s numpy=%-24r finhil=%-24r %s" % (name, k, ref[k], got[k], "ok" if ok else "MISMATCH"))
                bad += 0 if ok else 1
        # The cases are not trivial: one margin is negative, one is positive, one run is measured.
        if not (by_scn["truth"]["stability"]["margin"] > 0 and by_scn["truth_late"]["stability"]["margin"] < 0):
            print("FAIL: synthetic cases do not cover both margin signs")
            bad += 1
        noise = {a["name"]: a for a in by_scn["noise_out"]["assumptions"]}["noise_theta_m"]
        if not (noise["held"] is False and by_scn["noise_out"]["verdict"] == "OUTSIDE_CERTIFICATE"
                and noise["value"] > noise["limit"]):
            print("FAIL: noise beyond the declared bound not reported as OUTSIDE_CERTIFICATE:", noise)
            bad += 1
        if by_scn["truth"]["assumptions_status"] == "violated" or by_scn["truth"]["verdict"] != "PASS":
            print("FAIL: the nominal synthetic run is not a PASS with its assumptions kept")
            bad += 1
        if by_scn["measured_deriv"]["state_note"] != "measured, not true state":
            print("FAIL: measured run not labelled 'measured, not true state'")
            bad += 1
        print("independent check:", "OK" if bad == 0 else "%d mismatches" % bad)
        return 0 if bad == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
