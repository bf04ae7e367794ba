#!/usr/bin/python3
"""Sensor -> amplifier latency from a candump log (bus timestamps): for every POT frame of tick k (0x181), the
first AMP_CMD (0x101) answering tick k (Amp_Tick = k). Prints JSON: pairs, unanswered, p50/p90/p99/max [us].
Usage: rt_latency.py can.log [more.log ...]   (logs are pooled)"""
import json
import re
import sys

LINE = re.compile(r"^\((\d+\.\d+)\)\s+\S+\s+([0-9A-Fa-f]+)#([0-9A-Fa-f]*)")


def pairs(path):
    pot = {}  # tick -> time of its POT frame (the latest one of that tick value)
    out, answered = [], set()
    for line in open(path):
        m = LINE.match(line)
        if not m:
            continue
        t, cid, data = float(m.group(1)), int(m.group(2), 16), bytes.fromhex(m.group(3))
        if len(data) < 4:
            continue
        tick = data[2] | (data[3] << 8)
        if cid == 0x181:
            pot[tick] = t
            answered.discard(tick)
        elif cid == 0x101 and tick in pot and tick not in answered:
            out.append((t - pot[tick]) * 1e6)
            answered.add(tick)
    return out, len(pot)


def pct(v, q):
    if not v:
        return None
    s = sorted(v)
    return round(s[min(len(s) - 1, max(0, int(-(-q * len(s) // 1)) - 1))], 1)


def main():
    lat, pots = [], 0
    for p in sys.argv[1:]:
        a, n = pairs(p)
        lat += a
        pots += n
    print(json.dumps({"pairs": len(lat), "p50_us": pct(lat, 0.5), "p90_us": pct(lat, 0.9), "p99_us": pct(lat, 0.99),
                      "max_us": round(max(lat), 1) if lat else None,
                      "over_500us": sum(1 for x in lat if x > 500.0)}))


if __name__ == "__main__":
    main()
