#!/usr/bin/python3
"""`finhil report`, `finhil report merge` and `finhil report diff` end to end: exit codes (0 all met, 1 some not, 2 bad input),
the four output files, recursive discovery of run dirs, merge of two shards into one report."""
import argparse
import json
import os
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import synth_runs  # noqa: E402

failures = []


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what)
    if not cond:
        failures.append(what)


def run(finhil, *args):
    return subprocess.run([finhil] + list(args), capture_output=True, text=True)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--finhil", required=True)
    f = ap.parse_args().finhil
    with tempfile.TemporaryDirectory(prefix="finhil-cli-") as tmp:
        good = os.path.join(tmp, "good")
        synth_runs.make_run(os.path.join(good, "s", "a", "r1"), run_id="r1", scenario="a")
        synth_runs.make_run(os.path.join(good, "s", "b", "r2"), run_id="r2", scenario="b", expect="fail",
                            criteria={"rms_fin_error_deg_max": 1e-6})
        p = run(f, "report", good, "--out", os.path.join(tmp, "o1"))
        check(p.returncode == 0, "all runs met expect → exit 0 (got %d: %s)" % (p.returncode, p.stderr.strip()))
        for name in ("junit.xml", "report.json", "report.html", "summary.md"):
            check(os.path.isfile(os.path.join(tmp, "o1", name)), "wrote " + name)
        check(not [n for n in os.listdir(os.path.join(tmp, "o1")) if ".tmp." in n], "no temporary files left")
        # Default output dir: the single RUN_DIR.
        p = run(f, "report", good, "--format", "md")
        check(p.returncode == 0 and os.path.isfile(os.path.join(good, "summary.md")), "default --out is the RUN_DIR")
        # A run that does not meet its expect → 1.
        bad = os.path.join(tmp, "bad")
        synth_runs.make_run(os.path.join(bad, "r3"), run_id="r3", scenario="c", criteria={"peak_fin_error_deg_max": 1e-6})
        p = run(f, "report", bad, "--out", os.path.join(tmp, "o2"), "--format", "junit,json")
        check(p.returncode == 1, "a run not meeting expect → exit 1 (got %d)" % p.returncode)
        j = json.load(open(os.path.join(tmp, "o2", "report.json")))
        check(j["runs"][0]["verdict"] == "FAIL" and not j["runs"][0]["met_expect"], "FAIL recorded in JSON")
        check(not os.path.exists(os.path.join(tmp, "o2", "report.html")), "--format restricts the outputs")
        import xml.etree.ElementTree as ET
        root = ET.parse(os.path.join(tmp, "o2", "junit.xml")).getroot()
        fails = root.findall(".//testcase/failure")
        check(root.get("failures") == "1" and len(fails) == 1 and "peak_fin_error_deg_max" in fails[0].get("message"),
              "JUnit parses and names the failed criterion")
        # Bad input → 2.
        p = run(f, "report", os.path.join(tmp, "nope"), "--out", os.path.join(tmp, "o3"))
        check(p.returncode == 2 and "not a directory" in p.stderr, "missing RUN_DIR → exit 2 with message")
        p = run(f, "report", good, "--out", os.path.join(tmp, "o3"), "--format", "pdf")
        check(p.returncode == 2 and "pdf" in p.stderr, "unknown format → exit 2")
        empty = os.path.join(tmp, "empty"); os.makedirs(empty)
        p = run(f, "report", empty, "--out", os.path.join(tmp, "o3"))
        check(p.returncode == 2, "no runs → exit 2")
        mal = os.path.join(tmp, "mal")
        synth_runs.make_run(os.path.join(mal, "r4"), run_id="r4")
        with open(os.path.join(mal, "r4", "timeseries.csv"), "a") as fh:
            fh.write("9,1,2,oops\n")
        p = run(f, "report", mal, "--out", os.path.join(tmp, "o4"))
        check(p.returncode == 2 and "timeseries.csv:3003:" in p.stderr, "malformed CSV → exit 2, file:line:col (%s)" % p.stderr.strip()[:200])
        # A design.json with a retired certificate kind is a malformed record: exit 2, naming file, key, value.
        old = os.path.join(tmp, "old")
        synth_runs.make_run(os.path.join(old, "r5"), run_id="r5", cert_kind="lyapunov_ball")
        p = run(f, "report", old, "--out", os.path.join(tmp, "o5"), "--format", "json")
        check(p.returncode == 2 and "design.json: key 'certificate.kind': \"lyapunov_ball\"" in p.stderr,
              "retired certificate kind → exit 2 naming file/key/value (%s)" % p.stderr.strip()[:200])
        # expect: error — a design refused at design time is an ERROR, and that is what the suite expected.
        rej = os.path.join(tmp, "rej")
        synth_runs.make_run(os.path.join(rej, "r6"), run_id="r6", expect="error", outcome="rejected",
                            reason="design refused: gamma below the bound of eq. (44)")
        p = run(f, "report", rej, "--out", os.path.join(tmp, "o6"), "--format", "json,junit")
        j = json.load(open(os.path.join(tmp, "o6", "report.json")))["runs"][0]
        check(p.returncode == 0 and j["verdict"] == "ERROR" and j["met_expect"]
              and j["reasons"][0] == "run rejected: design refused: gamma below the bound of eq. (44)",
              "expect: error met by a rejected run → exit 0 (got %d, %s)" % (p.returncode, j["reasons"][:1]))
        root = ET.parse(os.path.join(tmp, "o6", "junit.xml")).getroot()
        check(root.get("errors") == "0" and not root.findall(".//testcase/error"), "an expected ERROR is a passing testcase")
        synth_runs.make_run(os.path.join(rej, "r7"), run_id="r7", scenario="ok", expect="error")
        p = run(f, "report", os.path.join(rej, "r7"), "--out", os.path.join(tmp, "o7"), "--format", "json")
        check(p.returncode == 1, "expect: error not met by a completed PASS → exit 1 (got %d)" % p.returncode)
        # Merge two shards.
        s0, s1 = os.path.join(tmp, "shard0"), os.path.join(tmp, "shard1")
        synth_runs.make_run(os.path.join(s0, "s", "a", "r1"), run_id="r1", scenario="a")
        synth_runs.make_run(os.path.join(s1, "s", "b", "r2"), run_id="r2", scenario="b", controller="pid", cert_kind="none")
        check(run(f, "report", s0, "--format", "json").returncode == 0, "shard 0 report")
        check(run(f, "report", s1, "--format", "json").returncode == 0, "shard 1 report")
        p = run(f, "report", "merge", s0, s1, "--out", os.path.join(tmp, "merged"))
        check(p.returncode == 0, "merge → exit 0 (got %d: %s)" % (p.returncode, p.stderr.strip()))
        m = json.load(open(os.path.join(tmp, "merged", "report.json")))
        check(sorted(r["run_id"] for r in m["runs"]) == ["r1", "r2"] and m["summary"]["runs"] == 2, "merged report has both shards' runs")
        junit = open(os.path.join(tmp, "merged", "junit.xml")).read()
        check(junit.count("<testcase ") == 2, "merged JUnit has one testcase per run")
        p = run(f, "report", "merge", s0, os.path.join(tmp, "nope"), "--out", os.path.join(tmp, "m2"))
        check(p.returncode == 2, "merge with a missing shard → exit 2")
        p = run(f, "report", "merge", s0)
        check(p.returncode == 2, "merge without --out → exit 2")
        # Baseline diff: the same tree → exit 0; a candidate where a passing run fails → exit 1, worse first.
        p = run(f, "report", "diff", good, os.path.join(tmp, "o1", "report.json"))
        check(p.returncode == 0 and "0 worse" in p.stdout, "diff of a report with itself → exit 0 (got %d: %s)" % (p.returncode, p.stderr.strip()))
        worse = os.path.join(tmp, "worse")
        synth_runs.make_run(os.path.join(worse, "s", "a", "r1"), run_id="r1", scenario="a", criteria={"peak_fin_error_deg_max": 1e-6})
        synth_runs.make_run(os.path.join(worse, "s", "b", "r2"), run_id="r2", scenario="b", expect="fail",
                            criteria={"rms_fin_error_deg_max": 1e-6})
        p = run(f, "report", "diff", good, worse, "--out", os.path.join(tmp, "d1"), "--json")
        check(p.returncode == 1, "diff with a worsened verdict → exit 1 (got %d: %s)" % (p.returncode, p.stderr.strip()))
        d = json.loads(p.stdout) if p.stdout.strip().startswith("{") else {}
        check(d.get("summary", {}).get("verdict_worse") == 1 and d["runs"][0]["change"] == "worse",
              "diff JSON lists the worsened run first")
        for name in ("diff.md", "diff.json", "report.html"):
            check(os.path.isfile(os.path.join(tmp, "d1", name)), "diff wrote " + name)
        check("Baseline comparison" in open(os.path.join(tmp, "d1", "report.html")).read(), "diff HTML has the comparison section")
        p = run(f, "report", "diff", good, os.path.join(tmp, "nope"))
        check(p.returncode == 2, "diff with a missing candidate → exit 2 (got %d)" % p.returncode)
    print("cli:", "OK" if not failures else "%d failures" % len(failures))
    return 0 if not failures else 1


if __name__ == "__main__":
    sys.exit(main())
