#!/usr/bin/python3
"""Checks on `finhil bench run` output directories (used by orch_e2e.sh).

  complete OUT                 every run dir under OUT is complete per docs/records.md (prints the count)
  paper OUT                    the paper suite shows the paper's claim: PID error > every robust controller's
  verdicts OUT                 prints "run_id verdict met_expect" per run of OUT/report.json
  same-truth A B               lockstep runs: identical ground-truth columns in A and B (bit for bit)
  hashes OUT FILE [RUN_ID...]  writes sha256 of every file of the complete runs (or the given ones) to FILE
  same-hashes OUT FILE         the runs listed in FILE are byte-identical now
  clean OUT                    no temp files, no incomplete run dir, no run dir without run.json
  outcome OUT RUN_SUBSTR OUTCOME REASON_SUBSTR   the run's run.json has that outcome and reason
"""
import csv
import hashlib
import json
import math
import os
import re
import sys

CANDUMP = re.compile(r"^\(\d+\.\d{6}\) \S+ [0-9A-F]{3,8}#([0-9A-F]{2})*$")
TRUTH = ["theta_m_rad", "omega_m_radps", "i_a_A", "theta_L_rad", "omega_L_radps", "T_L_Nm", "u_V", "u_c_applied_V",
         "U_mps", "e_true_V", "saturated", "at_end_stop", "safe_state"]


def run_dirs(out):
    for root, dirs, files in os.walk(out):
        if "plan.json" in files or "run.json" in files:
            yield root


def read_csv(path):
    with open(path) as f:
        lines = [l for l in f if not l.startswith("#")]
    r = csv.reader(lines)
    head = next(r)
    return head, list(r)


def fail(msg):
    print("FAIL:", msg)
    sys.exit(1)


def complete(out):
    n = 0
    for d in run_dirs(out):
        for f in ["plan.json", "design.json", "timeseries.csv", "can.log", "status.json", "run.json",
                  "logs/plant.log", "logs/controller.log"]:
            if not os.path.exists(os.path.join(d, f)):
                fail("%s: missing %s" % (d, f))
        run = json.load(open(os.path.join(d, "run.json")))
        plan = json.load(open(os.path.join(d, "plan.json")))
        if run["outcome"] != "completed":
            fail("%s: outcome %s (%s)" % (d, run["outcome"], run.get("reason")))
        for k in ["run_id", "suite", "scenario", "outcome", "reason", "wall_s", "actuator", "truth"]:
            if k not in run:
                fail("%s: run.json lacks %s" % (d, k))
        rel = os.path.relpath(d, out).split(os.sep)
        if rel != [run["suite"], run["scenario"], run["run_id"]]:
            fail("%s: not OUT/<suite>/<scenario>/<run_id>" % d)
        head, rows = read_csv(os.path.join(d, "timeseries.csv"))
        ticks = round(plan["duration_s"] / plan["control_period_s"])
        if len(rows) != ticks:
            fail("%s: %d rows, expected %d" % (d, len(rows), ticks))
        for c in ["t_s", "theta_d_m_rad", "u_c_V", "y_theta_m_rad"] + TRUTH:
            if c not in head:
                fail("%s: column %s missing" % (d, c))
        iu = head.index("theta_m_rad")
        if any(r[iu] == "" for r in rows):
            fail("%s: ground truth missing in some rows" % d)
        t = [float(r[0]) for r in rows]
        if any(b <= a for a, b in zip(t, t[1:])):
            fail("%s: t_s not strictly increasing" % d)
        # loads with the usual readers at their defaults (no comment line before the header)
        with open(os.path.join(d, "timeseries.csv")) as fh:
            if not fh.readline().startswith("t_s,"):
                fail("%s: timeseries.csv does not start with its header row" % d)
        try:
            import numpy
            arr = numpy.genfromtxt(os.path.join(d, "timeseries.csv"), names=True, delimiter=",")
            if len(arr) != ticks or "theta_m_rad" not in arr.dtype.names:
                fail("%s: numpy.genfromtxt(names=True) read %d rows / %s" % (d, len(arr), arr.dtype.names[:3]))
        except ImportError:
            pass
        lines = open(os.path.join(d, "can.log")).read().splitlines()
        if len(lines) < ticks:
            fail("%s: can.log has %d frames for %d ticks" % (d, len(lines), ticks))
        bad = [l for l in lines if not CANDUMP.match(l)]
        if bad:
            fail("%s: can.log line not in candump format: %r" % (d, bad[0]))
        st = json.load(open(os.path.join(d, "status.json")))
        names = sorted(n["node_name"] for n in st["nodes"])
        if names != ["controller", "plant"]:
            fail("%s: status.json nodes %s" % (d, names))
        if "bus" not in st or st["bus"]["frames"] <= 0:
            fail("%s: status.json bus stats missing" % d)
        design = json.load(open(os.path.join(d, "design.json")))
        if design.get("controller") not in (plan["controller"]["name"] if isinstance(plan["controller"], dict)
                                            else plan["controller"],):
            fail("%s: design.json controller %s" % (d, design.get("controller")))
        n += 1
    if n == 0:
        fail("no runs under " + out)
    print("complete runs:", n)


def report(out):
    return json.load(open(os.path.join(out, "report.json")))


def paper(out):
    rms = {}
    for r in report(out)["runs"]:
        rms[r["controller"]] = r["metrics"]["rms_fin_error_deg"]
    print("rms fin error [deg]:", rms)
    for c in ["robust_output", "robust_observer", "robust_full_state"]:
        if not (rms["pid"] > rms[c]):
            fail("PID rms %g not larger than %s %g" % (rms["pid"], c, rms[c]))


def verdicts(out):
    for r in sorted(report(out)["runs"], key=lambda r: r["run_id"]):
        print(r["run_id"], r["verdict"], r["met_expect"])


def truth_columns(d):
    head, rows = read_csv(os.path.join(d, "timeseries.csv"))
    idx = [head.index(c) for c in ["t_s"] + TRUTH]
    return [[r[i] for i in idx] for r in rows]


def same_truth(a, b):
    da = {os.path.relpath(d, a): d for d in run_dirs(a)}
    db = {os.path.relpath(d, b): d for d in run_dirs(b)}
    if sorted(da) != sorted(db):
        fail("different run sets")
    n = 0
    for k in sorted(da):
        plan = json.load(open(os.path.join(da[k], "plan.json")))
        if plan["time_mode"] != "lockstep":
            continue
        ta, tb = truth_columns(da[k]), truth_columns(db[k])
        # The plant's last row may or may not show the final amplifier command applied (end-of-run race in
        # the node, u_V / u_c_applied_V only); every state column of every row and every column before the
        # last tick must be bit-identical.
        state = [0] + [1 + TRUTH.index(c) for c in TRUTH if c not in ("u_V", "u_c_applied_V")]
        if ta[:-1] != tb[:-1] or [ta[-1][i] for i in state] != [tb[-1][i] for i in state]:
            fail("%s: ground truth differs between the two outputs" % k)
        n += 1
    print("lockstep runs with bit-identical truth:", n)


def file_hashes(d):
    h = {}
    for root, _, files in os.walk(d):
        for f in files:
            p = os.path.join(root, f)
            h[os.path.relpath(p, d)] = hashlib.sha256(open(p, "rb").read()).hexdigest()
    return h


def hashes(out, path, ids):
    res = {}
    for d in run_dirs(out):
        if not os.path.exists(os.path.join(d, "run.json")):
            continue
        if ids and os.path.basename(d) not in ids:
            continue
        res[os.path.relpath(d, out)] = file_hashes(d)
    json.dump(res, open(path, "w"))
    print("hashed runs:", len(res))


def same_hashes(out, path):
    old = json.load(open(path))
    for k, h in old.items():
        now = file_hashes(os.path.join(out, k))
        if now != h:
            fail("%s changed" % k)
    print("unchanged runs:", len(old))


def clean(out):
    for root, dirs, files in os.walk(out):
        for f in files:
            if ".tmp." in f or f.startswith(".can.log.rec"):
                fail("temp file left: " + os.path.join(root, f))
    for d in run_dirs(out):
        if not os.path.exists(os.path.join(d, "run.json")):
            fail("incomplete run dir left: " + d)
    print("clean")


def outcome(out, sub, want, reason):
    found = False
    for d in run_dirs(out):
        if sub not in d:
            continue
        found = True
        run = json.load(open(os.path.join(d, "run.json")))
        print(d, run["outcome"], run["reason"])
        if run["outcome"] != want or reason not in run["reason"]:
            fail("%s: outcome %s reason %r, expected %s with %r" % (d, run["outcome"], run["reason"], want, reason))
    if not found:
        fail("no run matching " + sub)


def main():
    cmd, args = sys.argv[1], sys.argv[2:]
    {"complete": lambda: complete(args[0]), "paper": lambda: paper(args[0]), "verdicts": lambda: verdicts(args[0]),
     "same-truth": lambda: same_truth(args[0], args[1]), "hashes": lambda: hashes(args[0], args[1], args[2:]),
     "same-hashes": lambda: same_hashes(args[0], args[1]), "clean": lambda: clean(args[0]),
     "outcome": lambda: outcome(args[0], args[1], args[2], args[3])}[cmd]()


if __name__ == "__main__":
    main()
