#!/usr/bin/env python3
"""Compares check.mjs's reading of run.mcap with the run's other records (tools/mcap-check/mcap_e2e.sh).
   check.py RUN_DIR CHECK_JSON     exit 0 = consistent, 1 = a mismatch (each printed)."""
import csv
import json
import os
import re
import sys

run_dir, check_path = sys.argv[1], sys.argv[2]
chk = json.load(open(check_path))
ch = chk["channels"]
errors = []


def expect(what, got, want):
    if got != want:
        errors.append(f"{what}: run.mcap has {got}, expected {want}")


def count(topic):
    return ch.get(topic, {}).get("count", 0)


# Every message read back: indexed reader == stream reader == Statistics, per channel too.
expect("messages (indexed vs stream)", chk["messages"], chk["stream"]["messages"])
expect("messages (indexed vs Statistics)", chk["messages"], chk["statistics"]["message_count"])
for topic, c in ch.items():
    expect(f"{topic} count vs Statistics", c["count"], chk["statistics"]["channel_message_counts"].get(topic, 0))
expect("chunk indexes vs Statistics.chunk_count", chk["chunk_indexes"], chk["statistics"]["chunk_count"])
if chk["chunk_indexes"] < 1:
    errors.append("no chunk index")
if not chk["log_time_ordered"]:
    errors.append("messages not in log-time order")

# CAN: one /can/frames message per can.log line; one decoded message per frame of each DBC message.
frames = [l.split() for l in open(os.path.join(run_dir, "can.log")) if l.strip()]
expect("/can/frames vs can.log lines", count("/can/frames"), len(frames))
dbc = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "hil_io", "fin_actuator.dbc")
names = {int(m.group(1)): m.group(2) for m in re.finditer(r"^BO_ (\d+) (\w+):", open(dbc).read(), re.M)}
per_id = {}
for f in frames:
    per_id[int(f[2].split("#")[0], 16)] = per_id.get(int(f[2].split("#")[0], 16), 0) + 1
for can_id, name in names.items():
    expect(f"/can/signals/{name} vs can.log frames of id 0x{can_id:03X}", count(f"/can/signals/{name}"), per_id.get(can_id, 0))

# DDS samples: the bench's counts (timeseries.csv rows with truth / controller columns, status.json).
with open(os.path.join(run_dir, "timeseries.csv")) as fh:
    rows = list(csv.DictReader(l for l in fh if not l.startswith("#")))
expect("/timeseries vs timeseries.csv rows", count("/timeseries"), len(rows))
expect("/finhil/truth vs truth rows", count("/finhil/truth"), sum(1 for r in rows if r["theta_m_rad"] != ""))
expect("/finhil/telemetry vs controller rows", count("/finhil/telemetry"), sum(1 for r in rows if r["u_c_V"] != ""))
status = json.load(open(os.path.join(run_dir, "status.json")))
expect("/finhil/status vs status.json nodes", count("/finhil/status"), len(status["nodes"]))
expect("/finhil/result vs status.json results", count("/finhil/result"), len(status["results"]))
expect("/finhil/plan", count("/finhil/plan"), 1)
expect("/finhil/design", count("/finhil/design"), 1)

# Schemas present; the decoded values are the run's.
run = json.load(open(os.path.join(run_dir, "run.json")))
for topic, c in ch.items():
    if topic.startswith("/finhil/"):
        expect(f"{topic} encodings", (c["schema_encoding"], c["message_encoding"]), ("omgidl", "cdr"))
        if not c["schema"] or not c["schema"].startswith("finhil::msg::") or c["schema_bytes"] < 100:
            errors.append(f"{topic}: schema {c['schema']} ({c['schema_bytes']} bytes)")
    else:
        expect(f"{topic} encodings", (c["schema_encoding"], c["message_encoding"]), ("jsonschema", "json"))
    expect(f"{topic} time base", c["metadata"].get("time_base"), "simulated")
plan = ch["/finhil/plan"]["first"]
expect("decoded Plan.run_id", plan["run_id"], run["run_id"])
expect("decoded Plan.duration_s", plan["duration_s"], json.load(open(os.path.join(run_dir, "plan.json")))["duration_s"])
first_row = ch["/timeseries"]["first"]
expect("decoded first TruthSample.theta_m", ch["/finhil/truth"]["first"]["theta_m"], first_row["theta_m_rad"])
expect("decoded first TelemetrySample.u_c", ch["/finhil/telemetry"]["first"]["u_c"], first_row["u_c_V"])
expect("run.json mcap.bytes vs file size", run["mcap"]["bytes"], os.path.getsize(os.path.join(run_dir, "run.mcap")))
expect("run.json mcap.messages", run["mcap"]["messages"], chk["messages"])

if errors:
    print("\n".join("FAIL: " + e for e in errors))
    sys.exit(1)
print(f"run.mcap: {chk['messages']} messages on {len(ch)} channels, {chk['chunk_indexes']} chunks, "
      f"{len(frames)} CAN frames, {len(rows)} timeseries rows: consistent with the records")
