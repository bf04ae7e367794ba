#!/usr/bin/python3
"""End-to-end test of `finhil plant simulate` (run by CTest as finhil_plant_simulate_cli)."""
import argparse
import csv
import math
import os
import subprocess
import sys

ap = argparse.ArgumentParser()
ap.add_argument("--finhil", required=True)
ap.add_argument("--work", required=True)
args = ap.parse_args()
os.makedirs(args.work, exist_ok=True)
CARD = "config/plant/reference_fin.yaml"
failures = []


def check(cond, what):
    if not cond:
        failures.append(what)
        print("FAIL:", what)


def write(name, text):
    path = os.path.join(args.work, name)
    with open(path, "w") as f:
        f.write(text)
    return path


def run(*extra):
    return subprocess.run([args.finhil, "plant", "simulate", "--plant", CARD, *extra], capture_output=True, text=True)


def read(path):
    with open(path) as f:
        return list(csv.DictReader(f))


# 1. A sine command: one output row per input row, every column present.
rows = ["t,u_c"] + [f"{k * 0.001},{5 * math.sin(2 * math.pi * 5 * k * 0.001):.9f}" for k in range(301)]
u_sine = write("sine.csv", "\n".join(rows) + "\n")
out1 = os.path.join(args.work, "sine_out.csv")
r = run("--input", u_sine, "--out", out1, "--set", "pot.noise_sigma=0.002", "--set", "tach.noise_sigma=0.01",
        "--seed", "7")
check(r.returncode == 0, f"sine run exit {r.returncode}: {r.stderr}")
data = read(out1)
cols = ["t_s", "theta_m_rad", "omega_m_radps", "i_a_A", "theta_L_rad", "T_L_Nm", "u_c_V", "u_V", "pot_counts",
        "pot_angle_rad", "tach_counts", "tach_omega_m_radps"]
check(all(c in data[0] for c in cols), f"columns missing: {list(data[0].keys())}")
check(len(data) == 301, f"{len(data)} rows, want 301")
check(abs(float(data[-1]["t_s"]) - 0.3) < 1e-12, "last t")
check(max(abs(float(d["theta_L_rad"])) for d in data) > 0.01, "the fin moved")
check(all(abs(float(d["theta_L_rad"]) - 0.01 * float(d["theta_m_rad"])) < 1e-15 for d in data), "theta_L = K1K2 theta_m")
# 2. Reproducible by seed, bit for bit; another seed differs.
out2 = os.path.join(args.work, "sine_out2.csv")
run("--input", u_sine, "--out", out2, "--set", "pot.noise_sigma=0.002", "--set", "tach.noise_sigma=0.01", "--seed", "7")
out3 = os.path.join(args.work, "sine_out3.csv")
run("--input", u_sine, "--out", out3, "--set", "pot.noise_sigma=0.002", "--set", "tach.noise_sigma=0.01", "--seed", "8")
check(open(out1).read() == open(out2).read(), "same seed, different output")
check(open(out1).read() != open(out3).read(), "different seed, same output")

# 3. Physics through the CLI: L = 0, no load, a 2 V step → eq. (12) first-order response (1e-6 relative).
u_step = write("step.csv", "t,u_c\n0,2\n0.01,2\n0.02,2\n0.03,2\n")
out4 = os.path.join(args.work, "step_out.csv")
r = run("--input", u_step, "--out", out4, "--set", "L=0", "--set", "load.d1=0", "--set", "load.d2=0",
        "--out-dt", "0.001")
check(r.returncode == 0, f"step run exit {r.returncode}: {r.stderr}")
d4 = read(out4)
check(len(d4) == 31, f"--out-dt rows {len(d4)}")
I_eq = 1.42e-5 + 2e-6 + 1e-5 * 0.01 + 5.02e-3 * 1e-4
tau = I_eq * 0.299 / (0.0302 * 0.0302)
w_ss = 2.4 * 2 / 0.0302
err = max(abs(float(d["omega_m_radps"]) - w_ss * (1 - math.exp(-float(d["t_s"]) / tau))) for d in d4) / w_ss
check(err < 1e-6, f"eq.(12) step error {err}")
# --set changes the run (U → 0 removes the load).
out5 = os.path.join(args.work, "sine_u0.csv")
run("--input", u_sine, "--out", out5, "--set", "load.U=0")
check(all(float(d["T_L_Nm"]) == 0.0 for d in read(out5)), "load.U=0 gives T_L = 0")

# 4. Bad input → exit 2 with a clear message.
bad = {
    "missing file": (os.path.join(args.work, "nope.csv"), "cannot open"),
    "bad header": (write("h.csv", "time,volts\n0,1\n1,1\n"), "must name the columns 't'"),
    "not a number": (write("n.csv", "t,u_c\n0,1\n0.1,abc\n"), ":3: column 'u_c': 'abc'"),
    "t not increasing": (write("d.csv", "t,u_c\n0,1\n0.1,1\n0.1,2\n"), "does not increase"),
    "short row": (write("s.csv", "t,u_c\n0,1\n0.1\n"), "expected at least 2 columns"),
    "one row": (write("o.csv", "t,u_c\n0,1\n"), "at least two data rows"),
}
for name, (path, frag) in bad.items():
    r = run("--input", path, "--out", os.path.join(args.work, "bad_out.csv"))
    check(r.returncode == 2, f"{name}: exit {r.returncode}, want 2")
    check(frag in r.stderr, f"{name}: '{frag}' not in stderr: {r.stderr!r}")
r = run("--input", u_sine, "--out", os.path.join(args.work, "x.csv"), "--set", "R_c=-1")
check(r.returncode == 2 and "key 'R_c'" in r.stderr, f"bad --set: {r.returncode} {r.stderr!r}")
r = subprocess.run([args.finhil, "plant", "simulate", "--plant", "/nonexistent.yaml", "--input", u_sine, "--out",
                    os.path.join(args.work, "x.csv")], capture_output=True, text=True)
check(r.returncode == 2 and "/nonexistent.yaml" in r.stderr, f"bad card: {r.returncode} {r.stderr!r}")

print("OK" if not failures else f"{len(failures)} failure(s)")
sys.exit(1 if failures else 0)
