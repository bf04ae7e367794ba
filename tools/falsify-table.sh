#!/bin/sh
# The falsification table (docs/falsify.md): median over 10 seeds of `finhil bench falsify` on
# bench/falsify/tests/data/falsify_test.yaml, the bound / worst-peak ratio per robust controller, the in-process
# speed at -j 1 / -j 2 and the accuracy of the plant step against RK4 at 10 us.
# Usage: tools/falsify-table.sh [FINHIL] [WORKDIR]   (default build/bin/finhil, /tmp/finhil-falsify-table)
# Timing numbers depend on the machine's load; the script prints the load average beside them.
set -eu
FINHIL=${1:-build/bin/finhil}
W=${2:-/tmp/finhil-falsify-table}
SUITE=bench/falsify/tests/data/falsify_test.yaml
mkdir -p "$W"
# A private copy of the binary: a rebuild of build/bin/finhil during the (minutes long) run must not break it.
cp "$FINHIL" "$W/finhil.bin"
FINHIL="$W/finhil.bin"
# FALSIFY_TABLE_SECTIONS: which sections to run (default all: 12345).
export FALSIFY_TABLE_SECTIONS="${FALSIFY_TABLE_SECTIONS:-12345}"
exec /usr/bin/python3 - "$FINHIL" "$W" "$SUITE" <<'PY'
import csv, json, os, statistics, subprocess, sys, time

finhil, work, suite = sys.argv[1:4]
SEEDS = range(1, 11)

def falsify(scenario, search, budget, seed, objective="certificate", jobs=1, suite_file=suite):
    out = os.path.join(work, f"{scenario}-{search}-{objective}-b{budget}-s{seed}-j{jobs}")
    rc = subprocess.run([finhil, "bench", "falsify", suite_file, "--scenario", scenario, "--search", search,
                         "--budget", str(budget), "--seed", str(seed), "--objective", objective, "-j", str(jobs),
                         "--out", out, "-q"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    if rc.returncode not in (0, 1):
        sys.exit(f"falsify {scenario} failed ({rc.returncode}): {rc.stderr}")
    return json.load(open(os.path.join(out, "falsify.json")))

def first_at_or_below(j, level):
    for e in j["evaluations_list"]:
        b = e["best_so_far"]
        if b is not None and b <= level:
            return e["index"] + 1
    return None

def first_violation(j):
    return first_at_or_below(j, -1e-300) if j["falsified"] else None

med = statistics.median
print(f"# finhil bench falsify table; load average {os.getloadavg()}")

SEC = os.environ.get("FALSIFY_TABLE_SECTIONS", "12345")
# 1. cmaes vs random, default full-state design, certificate margin, box + 4-point U(t).
if "1" in SEC:
    rnd, cma_reach, cma200 = [], [], []
    for s in SEEDS:
        r = falsify("full_state_box_flow", "random", 200, s)
        c = falsify("full_state_box_flow", "cmaes", 200, s)
        level = r["worst"]["robustness"]
        rnd.append(level)
        cma200.append(c["worst"]["robustness"])
        n = first_at_or_below(c, level)
        cma_reach.append(n if n is not None else float("inf"))
    print("\n## cmaes vs random (full_state_box_flow, certificate margin, budget 200, 10 seeds)")
    print(f"random: median worst margin at 200 evaluations {med(rnd):.6f} (min {min(rnd):.6f}, max {max(rnd):.6f})")
    print(f"cmaes:  median worst margin at 200 evaluations {med(cma200):.6f} (min {min(cma200):.6f}, max {max(cma200):.6f})")
    print(f"cmaes:  evaluations to reach random's 200-evaluation worst margin (same seed): median {med(cma_reach)}, "
          f"per seed {cma_reach}")
    # NLopt: DIRECT-L is deterministic (the seed does not change it: one run); CRS2 is randomised (10 seeds).
    d = falsify("full_state_box_flow", "nlopt:GN_DIRECT_L", 200, 1)
    dl = d["worst"]["robustness"]
    reach = [first_at_or_below(d, level) for level in rnd]
    print(f"nlopt:GN_DIRECT_L: worst margin at 200 evaluations {dl:.6f} (deterministic); evaluations to reach each "
          f"seed's random 200-evaluation margin: {reach}")
    crs, crs_reach = [], []
    for s, level in zip(SEEDS, rnd):
        c = falsify("full_state_box_flow", "nlopt:GN_CRS2_LM", 200, s)
        crs.append(c["worst"]["robustness"])
        n = first_at_or_below(c, level)
        crs_reach.append(n if n is not None else float("inf"))
    print(f"nlopt:GN_CRS2_LM: median worst margin at 200 evaluations {med(crs):.6f} (min {min(crs):.6f}, max {max(crs):.6f}); "
          f"evaluations to reach random's margin: median {med(crs_reach)}, per seed {crs_reach}")

# 2. Seeded faulty controllers, criteria objective, budget 100.
if "2" in SEC:
    print("\n## Faulty controllers (criteria objective, budget 100, 10 seeds, cmaes)")
    for sc in ("k_halved_bound", "pid_vs_robust_rms"):
        runs = [falsify(sc, "cmaes", 100, s, "criteria") for s in SEEDS]
        fv = [first_violation(j) for j in runs]
        ok = sum(1 for x in fv if x is not None)
        print(f"{sc}: falsified in {ok}/10 seeds; evaluations to the first violation: median "
              f"{med([x for x in fv if x is not None]) if ok else 'n/a'}, per seed {fv}")

# 3. Certified bound / worst peak fin error, per robust controller (cmaes + vertices, both objectives).
if "3" in SEC:
    print("\n## Certified bound / worst peak fin error found (robust controllers; cmaes x3 seeds x2 objectives + vertices)")
    for sc in ("full_state_box_flow", "output_box_flow", "observer_box_flow", "full_state_motor_box_flow",
               "output_motor_box_flow", "observer_motor_box_flow"):
        peak, bound = 0.0, None
        probe = falsify(sc, "random", 1, 1, "criteria")
        certified = probe["certified_bound_fin_deg"] is not None
        objectives = ("certificate", "criteria") if certified else ("criteria",)
        for s in (1, 2, 3):
            for obj in objectives:
                j = falsify(sc, "cmaes", 100, s, obj)
                bound = j["certified_bound_fin_deg"]
                peak = max(peak, max(e["peak_fin_error_deg"] for e in j["evaluations_list"]))
        j = falsify(sc, "vertices", 64, 1, "criteria")
        peak = max(peak, max(e["peak_fin_error_deg"] for e in j["evaluations_list"]))
        if bound:
            print(f"{sc}: bound {bound:.4f} deg, worst peak {peak:.4f} deg, ratio {bound / peak:.3f}")
        else:
            print(f"{sc}: no sampled-data certificate in this build (design: certificate kind none), worst peak {peak:.4f} deg")

# 4. In-process speed (sim s per wall s of the whole search), random, budget 600, -j 1 and -j 2 (the machine is
#    shared: the load average is printed; a -j 2 speed-up needs two free cores).
if "4" in SEC:
    print(f"\n## In-process speed (random, budget 600, seeds 1-3; load average {os.getloadavg()})")
    for sc, what in (("full_state_box_flow", "RK4 20 us (card)"), ("full_state_box_flow_exp100", "exponential 100 us"),
                     ("full_state_box_flow_exp250", "exponential 250 us")):
        sp = {}
        for jobs in (1, 2):
            vals = [falsify(sc, "random", 600, s, jobs=jobs)["sim_s_per_wall_s"] for s in (1, 2, 3)]
            sp[jobs] = med(vals)
            print(f"{what}, -j {jobs}: {sp[jobs]:.1f} sim s per wall s (median of 3), {2.0 / sp[jobs] * 1e3:.2f} ms per 2 s run")
        print(f"{what}: speed-up -j 2 / -j 1: {sp[2] / sp[1]:.2f} (load average {os.getloadavg()})")
    # Two -j 1 searches as separate processes at the same time: does the machine give a second core at all?
    procs = [subprocess.Popen([finhil, "bench", "falsify", suite, "--scenario", "full_state_box_flow_exp250", "--search",
                               "random", "--budget", "600", "--seed", str(s), "--out", os.path.join(work, f"par{s}"), "-q"],
                              stdout=subprocess.DEVNULL) for s in (1, 2)]
    for p in procs:
        p.wait()
    vals = [json.load(open(os.path.join(work, f"par{s}", "falsify.json")))["sim_s_per_wall_s"] for s in (1, 2)]
    print(f"two -j 1 processes side by side (exponential 250 us): {vals[0]:.1f} + {vals[1]:.1f} sim s per wall s")

# 5. Accuracy of the plant step against RK4 at 10 us (paper scenario, robust_full_state, fin angle at every control
if "5" in SEC:
    #    instant), and the speed of each step choice (finhil loop run, wall time incl. the design).
    print("\n## Accuracy against RK4 at 10 us (paper scenario, robust_full_state, max |theta_L - theta_L_ref| over 2 s)")
    def loop(sets, name):
        out = os.path.join(work, f"loop-{name}.csv")
        t0 = time.perf_counter()
        subprocess.run([finhil, "loop", "run", "--controller", "robust_full_state", "--out", out] +
                       sum((["--set", s] for s in sets), []), check=True, stdout=subprocess.DEVNULL)
        wall = time.perf_counter() - t0
        rows = list(csv.DictReader(open(out)))
        return [float(r["theta_L_rad"]) for r in rows], wall
    ref, _ = loop(["dt=1e-5", "integrator=rk4", "pot.noise_sigma=0", "tach.noise_sigma=0"], "rk4-10us")
    for name, sets in (("rk4 20 us (card)", ["dt=2e-5", "integrator=rk4"]),
                       ("exponential 20 us", ["dt=2e-5", "integrator=exponential"]),
                       ("exponential 100 us", ["dt=1e-4", "integrator=exponential"]),
                       ("exponential 250 us", ["dt=2.5e-4", "integrator=exponential"])):
        th, wall = loop(sets + ["pot.noise_sigma=0", "tach.noise_sigma=0"], name.replace(" ", "_"))
        d = max(abs(a - b) for a, b in zip(th, ref))
        print(f"{name}: max fin-angle difference {d:.3e} rad; finhil loop run wall {wall:.3f} s (incl. design)")
PY
