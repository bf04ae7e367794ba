#!/usr/bin/python3
"""Shards end to end (docs/scale-out.md): one suite run unsharded and as 4 shards in separate `finhil bench run`
processes, each shard configured through a different scheduler's variables (GitLab, GitHub matrix, Kubernetes
Indexed Job, Slurm array) with `--shard auto`. `finhil report merge` of the 4 gives the unsharded report (verdicts,
metrics, criteria, JUnit testcases); a missing shard and a duplicated one (Bazel's variables) are exit 2 naming
every run concerned; conflicting or malformed variables are exit 2 naming the variable and its value.
DDS domains 105-109 and CAN udp ports 45820-45839 only. Exit 0 pass, 1 fail, 77 skip (nodes not built)."""
import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET

HERE = os.path.dirname(os.path.abspath(__file__))
SUITE = os.path.join(HERE, "suites", "shards.yaml")
SCHEDULER_VARS = ("CI_NODE_INDEX", "CI_NODE_TOTAL", "FINHIL_SHARD_INDEX", "FINHIL_SHARD_TOTAL", "JOB_COMPLETION_INDEX",
                  "SLURM_ARRAY_TASK_ID", "SLURM_ARRAY_TASK_MIN", "SLURM_ARRAY_TASK_MAX", "SLURM_ARRAY_TASK_COUNT",
                  "SLURM_ARRAY_TASK_STEP", "TEST_SHARD_INDEX", "TEST_TOTAL_SHARDS", "TEST_SHARD_STATUS_FILE")
# Metrics of the wall clock (not of the simulated experiment): they differ between any two runs.
TIMING = re.compile(r"compute_ns|lateness|wall|rss|deadline_misses|bus_load|frames_per_s")

failures = []


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what, flush=True)
    if not cond:
        failures.append(what)


class Bench:
    def __init__(self, finhil, bindir):
        self.finhil, self.bindir = finhil, bindir

    def start(self, out, domain, port, env_vars, extra=()):
        env = {k: v for k, v in os.environ.items() if k not in SCHEDULER_VARS}
        env.update(env_vars)
        args = [self.finhil, "bench", "run", SUITE, "--out", out, "--domain", str(domain), "--can-port", str(port),
                "--bin-dir", self.bindir, "--progress", "plain", "--no-mcap"] + list(extra)
        return subprocess.Popen(args, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def finish(p):
    out, err = p.communicate(timeout=120)
    return p.returncode, out, err


def report(d):
    with open(os.path.join(d, "report.json")) as f:
        return json.load(f)


def experiment(run):
    """What must be identical between the unsharded and the merged report for one run."""
    metrics = {k: v for k, v in run.get("metrics", {}).items() if not TIMING.search(k)}
    criteria = [(c.get("name"), c.get("passed"), c.get("applicable"), c.get("value"), c.get("limit"))
                for c in run.get("criteria", []) if not TIMING.search(c.get("name", ""))]
    return {"verdict": run["verdict"], "expect": run["expect"], "met_expect": run["met_expect"],
            "controller": run["controller"], "content_id": run.get("content_id"), "metrics": metrics,
            "criteria": criteria, "stability": run.get("stability"), "reasons": run.get("reasons")}


def junit_cases(path):
    cases = {}
    for tc in ET.parse(path).getroot().iter("testcase"):
        status = [(c.tag, c.get("type"), c.get("message")) for c in tc if c.tag in ("failure", "error", "skipped")]
        cases[(tc.get("classname"), tc.get("name"))] = status
    return cases


def merge(finhil, dirs, out):
    p = subprocess.run([finhil, "report", "merge"] + dirs + ["--out", out], capture_output=True, text=True)
    return p.returncode, p.stdout + p.stderr


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--finhil", required=True)
    ap.add_argument("--bin-dir", default=None)
    a = ap.parse_args()
    bindir = a.bin_dir or os.path.dirname(a.finhil)
    if not all(os.access(os.path.join(bindir, n), os.X_OK) for n in ("finhil-plant", "finhil-controller")):
        print("SKIP: finhil-plant / finhil-controller not built in " + bindir)
        return 77
    bench = Bench(a.finhil, bindir)
    with tempfile.TemporaryDirectory(prefix="finhil-shards-") as tmp:
        full = os.path.join(tmp, "full")
        shards = {1: ({"CI_NODE_INDEX": "1", "CI_NODE_TOTAL": "4"}, "gitlab"),
                  2: ({"FINHIL_SHARD_INDEX": "2", "FINHIL_SHARD_TOTAL": "4"}, "github"),
                  3: ({"JOB_COMPLETION_INDEX": "2", "FINHIL_SHARD_TOTAL": "4"}, "kubernetes"),
                  4: ({"SLURM_ARRAY_TASK_ID": "13", "SLURM_ARRAY_TASK_MIN": "10", "SLURM_ARRAY_TASK_MAX": "13"}, "slurm")}
        dirs = {i: os.path.join(tmp, "shard-%d" % i) for i in shards}
        # The unsharded run and the 4 shards, all at once (each its own DDS domain and CAN port).
        procs = {0: bench.start(full, 109, 45824, {})}
        for i, (env, _) in shards.items():
            procs[i] = bench.start(dirs[i], 104 + i, 45819 + i, env, ["--shard", "auto"])
        res = {i: finish(p) for i, p in procs.items()}
        for i, (rc, _, err) in res.items():
            check(rc == 0, "%s: exit 0 (got %d)%s" % ("unsharded" if i == 0 else "shard %d/4" % i, rc,
                                                       "" if rc == 0 else ": " + err[-800:]))
        if failures:
            return 1
        ref = {r["run_id"]: r for r in report(full)["runs"]}
        check(len(ref) == 8, "unsharded: 8 runs (got %d)" % len(ref))
        owned = {}
        for i, (_, source) in shards.items():
            plan = json.load(open(os.path.join(dirs[i], "shard.json")))
            check(plan["shard"]["index"] == i and plan["shard"]["count"] == 4 and plan["shard"]["source"] == source,
                  "shard %d: shard.json says %d/%d from %s" % (i, plan["shard"]["index"], plan["shard"]["count"],
                                                               plan["shard"]["source"]))
            check(len(plan["runs"]) == 8, "shard %d: shard.json lists the whole plan" % i)
            check(os.path.isfile(os.path.join(dirs[i], "junit-shard-%d-of-4.xml" % i))
                  and not os.path.exists(os.path.join(dirs[i], "junit.xml")), "shard %d: junit-shard-%d-of-4.xml" % (i, i))
            owned[i] = [r["run_id"] for r in report(dirs[i])["runs"]]
            check(sorted(owned[i]) == sorted(r["run_id"] for r in plan["runs"] if r["shard"] == i),
                  "shard %d ran exactly its planned runs %s" % (i, owned[i]))
            check(f"from {' '.join(f'{k}={v}' for k, v in shards[i][0].items())}" in res[i][2],
                  "shard %d: the bench names where the shard came from" % i)
        every = sorted(x for v in owned.values() for x in v)
        check(every == sorted(ref), "the shards together ran every run once")
        # Content IDs: the plan of every shard agrees with the unsharded run's (same plan, same build).
        check(all(r.get("content_id") for r in ref.values()), "every run has a content ID")

        merged = os.path.join(tmp, "merged")
        rc, text = merge(a.finhil, [dirs[i] for i in (3, 1, 4, 2)], merged)
        check(rc == res[0][0], "merge of the 4 shards: exit %d like the unsharded run (got %d: %s)" % (res[0][0], rc, text[-600:]))
        if rc in (0, 1):
            m = {r["run_id"]: r for r in report(merged)["runs"]}
            check(sorted(m) == sorted(ref), "merged report has the unsharded report's runs")
            for rid in ref:
                if rid in m:
                    check(experiment(m[rid]) == experiment(ref[rid]), "run %s: verdict, metrics, criteria identical" % rid)
            check(report(merged)["summary"] == report(full)["summary"], "summary identical")
            check(junit_cases(os.path.join(merged, "junit.xml")) == junit_cases(os.path.join(full, "junit.xml")),
                  "JUnit testcases (names, failures, messages) identical")

        # A missing shard: every run of it named.
        rc, text = merge(a.finhil, [dirs[1], dirs[2], dirs[4]], os.path.join(tmp, "m-missing"))
        check(rc == 2, "merge without shard 3: exit 2 (got %d)" % rc)
        for rid in owned[3]:
            check(("missing run shards/" in text) and (rid + " (test") in text, "missing run %s named" % rid)
        check(not os.path.exists(os.path.join(tmp, "m-missing", "report.json")), "no report from an incomplete merge")

        # A duplicated shard: shard 4 again, from Bazel's variables (which also get the status file touched).
        status = os.path.join(tmp, "bazel-status")
        dup = os.path.join(tmp, "shard-4-bazel")
        rc4, _, err4 = finish(bench.start(dup, 105, 45825, {"TEST_SHARD_INDEX": "3", "TEST_TOTAL_SHARDS": "4",
                                                            "TEST_SHARD_STATUS_FILE": status}, ["--shard", "auto"]))
        check(rc4 == 0, "shard 4/4 from Bazel's variables: exit 0" + ("" if rc4 == 0 else " (got %d: %s)" % (rc4, err4[-400:])))
        check(os.path.isfile(status), "Bazel: TEST_SHARD_STATUS_FILE touched")
        check(sorted(r["run_id"] for r in report(dup)["runs"]) == sorted(owned[4]), "Bazel's shard 4 = Slurm's shard 4")
        rc, text = merge(a.finhil, [dirs[1], dirs[2], dirs[3], dirs[4], dup], os.path.join(tmp, "m-dup"))
        check(rc == 2 and "shard 4/4 given twice" in text, "merge with shard 4 twice: exit 2, the shard named (got %d)" % rc)
        for rid in owned[4]:
            check(re.search(r"duplicate run shards/[a-z_]+/%s \(shard 4/4\) in 2 inputs" % re.escape(rid), text) is not None,
                  "duplicate run %s named" % rid)

        # Conflicting and malformed variables: exit 2 before anything runs, naming the variable and value.
        for env, named in (({"CI_NODE_INDEX": "1", "CI_NODE_TOTAL": "4", "FINHIL_SHARD_INDEX": "2",
                             "FINHIL_SHARD_TOTAL": "4"}, ["CI_NODE_INDEX=1", "FINHIL_SHARD_INDEX=2"]),
                           ({"JOB_COMPLETION_INDEX": "x", "FINHIL_SHARD_TOTAL": "4"}, ["JOB_COMPLETION_INDEX='x'"]),
                           ({}, ["--shard auto: no scheduler variables"])):
            out = os.path.join(tmp, "bad")
            rc, _, err = finish(bench.start(out, 106, 45826, env, ["--shard", "auto"]))
            check(rc == 2 and all(n in err for n in named) and not os.path.exists(out),
                  "%s: exit 2 naming %s, nothing run (got %d: %s)" % (env or "no variables", named, rc, err.strip()[-300:]))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
