#!/bin/sh
# `finhil scenario check/expand`: shipped suites pass (exit 0), a bad suite exits 2 with file:line:col and
# nothing expanded; expand --json prints one plan per run.
set -u
FINHIL="$1"
fail() { echo "FAIL: $*"; exit 1; }
out=$("$FINHIL" scenario check scenarios/paper.yaml scenarios/robustness.yaml) || fail "shipped suites rejected: $out"
echo "$out" | grep -q "suite 'paper', 4 scenarios, 4 runs" || fail "paper summary: $out"
n=$("$FINHIL" scenario expand scenarios/paper.yaml scenarios/robustness.yaml --json | /usr/bin/python3 -c 'import json,sys; print(len(json.load(sys.stdin)))') || fail "expand --json"
[ "$n" = 24 ] || fail "expected 24 plans, got $n"
err=$("$FINHIL" scenario expand bench/tests/schema_bad/unknown_key.yaml --json 2>&1 >/tmp/finhil_scn_cli_$$.out); rc=$?
printed=$(cat /tmp/finhil_scn_cli_$$.out); rm -f /tmp/finhil_scn_cli_$$.out
[ "$rc" = 2 ] || fail "bad suite: exit $rc, expected 2"
[ -z "$printed" ] || fail "bad suite printed plans: $printed"
echo "$err" | grep -q "unknown_key.yaml:3:5: scenarios\[0\](a).duraton_s: got 'duraton_s'" || fail "message: $err"
echo "$err" | grep -q "did you mean 'duration_s'" || fail "no suggestion: $err"
"$FINHIL" scenario check /nonexistent/suite.yaml >/dev/null 2>&1; rc=$?
[ "$rc" = 2 ] || fail "missing suite: exit $rc"
echo "ok"
