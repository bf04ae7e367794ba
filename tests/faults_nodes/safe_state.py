#!/usr/bin/python3
"""What a passive bus listener saw of a node fault: the safe-state timeline of one run from a candump log.

Usage: safe_state.py CAN_LOG [--after-realtime-ns NS]
Prints one JSON object (times in ms; log timestamps are CLOCK_REALTIME seconds):
  last_amp_ms          the controller's last AMP_CMD (0x101), relative to --after (or the log's first frame)
  last_amp_enabled_ms  its last AMP_CMD with Amp_Enable = 1
  first_disable_ms     its first AMP_CMD with Amp_Enable = 0 after --after (the end of its ramp-down)
  fault_ms             the plant's first ACT_STATUS (0x381) with St_State = Fault after --after
  amp_to_fault_ms      last AMP_CMD -> that Fault frame (the plant's own watchdog / peer-loss detection)
  off_ms               the first ACT_STATUS after --after saying Disabled or Fault (output off)
  last_status_state    St_State of the plant's last ACT_STATUS (Boot, Disabled, Enabled, Fault)
  status_after_fault   ACT_STATUS frames from the fault frame on; hb_after_fault: heartbeats after it
  last_hb_state        the plant's last heartbeat (Operational, Stopped, ...); last_plant_frame_ms
"""
import json
import sys

STATES = {0: "Boot", 1: "Disabled", 2: "Enabled", 3: "Fault"}
NMT = {0x00: "BootUp", 0x04: "Stopped", 0x05: "Operational", 0x7F: "PreOperational"}
PLANT_IDS = {0x181, 0x281, 0x381, 0x701, 0x080, 0x102}


def main(argv):
    path = argv[1]
    after = None
    if len(argv) > 3 and argv[2] == "--after-realtime-ns":
        after = int(argv[3]) / 1e9
    frames = []
    for line in open(path):
        parts = line.split()
        if len(parts) != 3 or "#" not in parts[2]:
            continue
        cid, data = parts[2].split("#", 1)
        frames.append((float(parts[0].strip("()")), int(cid, 16), bytes.fromhex(data) if data and data[0] != "R" else b""))
    if not frames:
        print(json.dumps({"error": "no frames in " + path}))
        return 1
    t0 = after if after is not None else frames[0][0]
    ms = lambda t: None if t is None else round((t - t0) * 1e3, 3)
    amp = [(t, d) for t, i, d in frames if i == 0x101 and len(d) >= 2]
    enabled = [t for t, d in amp if d[1] & 0x10]
    last_amp = amp[-1][0] if amp else None
    first_disable = next((t for t, d in amp if not d[1] & 0x10 and t >= t0), None)
    status = [(t, d[1] >> 4) for t, i, d in frames if i == 0x381 and len(d) == 8]
    fault = next((t for t, s in status if s == 3 and t >= t0), None)
    off = next((t for t, s in status if s in (1, 3) and t >= t0), None)
    # the watchdog's Fault frame answers the last AMP_CMD before it
    amp_before_fault = max((t for t, _ in amp if fault is not None and t <= fault), default=None)
    hb = [(t, d[0] & 0x7F) for t, i, d in frames if i == 0x701 and len(d) == 1]
    plant = [t for t, i, _ in frames if i in PLANT_IDS]
    out = {
        "frames": len(frames),
        "last_amp_ms": ms(last_amp),
        "last_amp_enabled_ms": ms(enabled[-1]) if enabled else None,
        "first_disable_ms": ms(first_disable),
        "fault_ms": ms(fault),
        "amp_to_fault_ms": None if fault is None or amp_before_fault is None else round((fault - amp_before_fault) * 1e3, 3),
        "off_ms": ms(off),
        "last_status_state": STATES.get(status[-1][1], str(status[-1][1])) if status else None,
        "status_after_fault": sum(1 for t, _ in status if fault is not None and t >= fault),
        "hb_after_fault": sum(1 for t, _ in hb if fault is not None and t >= fault),
        "last_hb_state": NMT.get(hb[-1][1], hex(hb[-1][1])) if hb else None,
        "last_plant_frame_ms": ms(plant[-1]) if plant else None,
    }
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
