#!/usr/bin/python3
"""Runs every case of manifest.tsv through each finhil command that reads it and checks the contract for bad
input: exit code 2; the error names the expected key or flag (suites: also FILE:LINE:COL); no --out created;
no node started (the node executables are a tracer that records any start); each command within the budget
(CPU time, wall time, peak RSS). Prints one JSON summary line; exit 0 when every case holds.

  run_cases.py FINHIL WORKDIR [--only REGEX] [--domain D] [--can-port P]
"""
import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
CPU_BUDGET_S = 2.0     # per command: user + system time
WALL_BUDGET_S = 5.0    # per command: generous for a loaded 2-core machine (a hang is caught at once)
RSS_BUDGET_MB = 200.0  # per command: peak resident set


def commands(kind, path, args, env_has_domain, common, out):
    """The commands that read this case: (label, argv) without the finhil executable."""
    good = os.path.join(HERE, "suites", "good.yaml")
    run = ["bench", "run"]
    tail = ["--out", out] + common(env_has_domain, args)
    if kind == "suite":
        return [("scenario check", ["scenario", "check", path]), ("scenario expand", ["scenario", "expand", path]),
                ("bench run", run + [path] + tail)]
    if kind == "card":
        suite = path[: -len(".yaml")] + ".suite.yaml"
        return [("design", ["design", "--plant", path, "--controller", "pid"]),
                ("scenario check", ["scenario", "check", suite]), ("bench run", run + [suite] + tail)]
    if kind == "actuator":
        return [("actuator check", ["actuator", "check", path]),
                ("bench run", run + [good, "--actuator", path] + tail)]
    if kind == "dds":
        return [("bench run", run + [good, "--dds-profile", path] + tail)]
    return [("bench run", run + [good] + args + tail)]


def run_one(argv, env):
    t0 = time.monotonic()
    p = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, env=env)
    try:
        output, _ = p.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        p.kill()
        output, _ = p.communicate()
        return {"rc": None, "out": output.decode(errors="replace"), "wall": 30.0, "cpu": 0.0, "rss_mb": 0.0}
    wall = time.monotonic() - t0
    return {"rc": p.returncode, "out": output.decode(errors="replace"), "wall": wall}


def run_measured(argv, env):
    """Like run_one, with the child's own rusage (os.wait4)."""
    t0 = time.monotonic()
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:
        os.close(r)
        os.dup2(w, 1)
        os.dup2(w, 2)
        devnull = os.open(os.devnull, os.O_RDONLY)
        os.dup2(devnull, 0)
        try:
            os.execve(argv[0], argv, env)
        finally:
            os._exit(127)
    os.close(w)
    chunks = []
    deadline = t0 + 30.0
    import select
    killed = False
    while True:
        timeout = deadline - time.monotonic()
        if timeout <= 0 and not killed:
            os.kill(pid, 9)
            killed = True
        ready, _, _ = select.select([r], [], [], max(0.05, timeout))
        if ready:
            b = os.read(r, 65536)
            if not b:
                break
            chunks.append(b)
    os.close(r)
    _, status, ru = os.wait4(pid, 0)
    wall = time.monotonic() - t0
    rc = os.waitstatus_to_exitcode(status) if not killed else None
    return {"rc": rc, "out": b"".join(chunks).decode(errors="replace"), "wall": wall,
            "cpu": ru.ru_utime + ru.ru_stime, "rss_mb": ru.ru_maxrss / 1024.0}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("finhil")
    ap.add_argument("workdir")
    ap.add_argument("--only", default="")
    ap.add_argument("--domain", default="110")
    ap.add_argument("--can-port", default="45840")
    a = ap.parse_args()
    finhil = os.path.abspath(a.finhil)
    work = os.path.abspath(a.workdir)
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    started = os.path.join(work, "nodes-started")
    tracer = os.path.join(work, "node-tracer.sh")
    with open(tracer, "w") as f:  # any node start is recorded, and the "node" exits at once
        f.write('#!/bin/sh\necho "$0 $*" >> %s\nexit 1\n' % started)
    os.chmod(tracer, 0o755)

    def common(env_has_domain, args):
        c = ["--plant-exe", tracer, "--controller-exe", tracer, "--progress", "plain", "--startup-timeout", "1"]
        if not env_has_domain and "--domain" not in args:
            c += ["--domain", a.domain]
        if "--can-port" not in args:
            c += ["--can-port", a.can_port]
        if "--startup-timeout" in args:
            c = [x for i, x in enumerate(c) if x != "--startup-timeout" and (i == 0 or c[i - 1] != "--startup-timeout")]
        return c

    cases = []
    with open(os.path.join(HERE, "manifest.tsv")) as f:
        for line in f:
            if line.startswith("#") or not line.strip():
                continue
            name, kind, file, args, env, want = line.rstrip("\n").split("\t")
            if a.only and not re.search(a.only, name):
                continue
            cases.append((name, kind, file, args, env, want))
    failures = []
    tried = rejected = crashes = hangs = 0
    worst = {"cpu": 0.0, "wall": 0.0, "rss_mb": 0.0}
    kinds = {}
    for name, kind, file, args, env, want in cases:
        path = os.path.join(HERE, file) if file != "-" else ""
        extra = args.split() if args != "-" else []
        e = dict(os.environ)
        e.pop("FINHIL_DDS_DOMAIN", None)
        e.pop("FINHIL_DDS_PROFILE", None)
        for k in ("CI_NODE_INDEX", "CI_NODE_TOTAL", "SLURM_ARRAY_TASK_ID", "SLURM_ARRAY_TASK_COUNT"):
            e.pop(k, None)
        if env != "-":
            for kv in env.split():
                k, v = kv.split("=", 1)
                e[k] = v
        kinds[kind] = kinds.get(kind, 0) + 1
        case_ok = True
        for i, (label, argv) in enumerate(commands(kind, path, extra, "FINHIL_DDS_DOMAIN" in e, common,
                                                   os.path.join(work, "out-%s-%d" % (name, 0)))):
            out = os.path.join(work, "out-%s-%d" % (name, 0))
            tried += 1
            r = run_measured([finhil] + argv, e)
            problems = []
            if r["rc"] is None:
                hangs += 1
                problems.append("hang (killed after 30 s)")
            elif r["rc"] < 0 or r["rc"] > 2:
                crashes += 1
                problems.append("crash or abort (exit %s)" % r["rc"])
            elif r["rc"] != 2:
                problems.append("exit %d, expected 2" % r["rc"])
            if want not in r["out"]:
                problems.append("the error does not name '%s'" % want)
            if kind == "suite" and label.startswith("scenario") and not re.search(r"\S+\.(yaml|csv):\d+:\d+:", r["out"]):
                problems.append("no FILE:LINE:COL")
            if os.path.exists(out):
                problems.append("--out was created")
                shutil.rmtree(out, ignore_errors=True)
            if os.path.exists(started):
                problems.append("a node was started: " + open(started).read().strip())
                os.remove(started)
            if r.get("cpu", 0.0) > CPU_BUDGET_S:
                problems.append("cpu %.2f s > %.1f s" % (r["cpu"], CPU_BUDGET_S))
            if r["wall"] > WALL_BUDGET_S:
                problems.append("wall %.2f s > %.1f s" % (r["wall"], WALL_BUDGET_S))
            if r.get("rss_mb", 0.0) > RSS_BUDGET_MB:
                problems.append("peak RSS %.0f MB > %.0f MB" % (r["rss_mb"], RSS_BUDGET_MB))
            for k in worst:
                worst[k] = max(worst[k], r.get(k, 0.0))
            if problems:
                case_ok = False
                failures.append("%s [%s]: %s\n    finhil %s\n    %s" % (
                    name, label, "; ".join(problems), " ".join(argv), r["out"].strip().replace("\n", "\n    ")[:800]))
            elif r["rc"] == 2:
                rejected += 1
        del case_ok
    for f_ in failures:
        print("FAIL " + f_)
    print(json.dumps({"cases": len(cases), "by_kind": kinds, "commands": tried, "rejected": rejected,
                      "crashes": crashes, "hangs": hangs, "failures": len(failures),
                      "worst_cpu_s": round(worst["cpu"], 3), "worst_wall_s": round(worst["wall"], 3),
                      "worst_rss_mb": round(worst["rss_mb"], 1)}))
    return 0 if not failures else 1


if __name__ == "__main__":
    sys.exit(main())
