#!/usr/bin/python3
"""The fault campaign (docs/reliability.md, "The fault campaign"): one bench run per case with a fault injected
mid-run, then the checks every case makes:

- the verdict: not PASS when the fault invalidated the run; a PASS only when the run provably was not
  invalidated (lockstep: its true state identical to a reference run of the same plan without the fault);
- the bench's exit code (0 PASS, 1 a run not meeting its expect, 2 infrastructure/records error);
- the records: every run directory complete (run.json complete) or marked incomplete (complete: false, or no
  run.json at all), and `finhil report` never scores a marked-incomplete run as PASS;
- nothing left: no process of the case (its DDS domain on the command line) and no Fast DDS /dev/shm file whose
  owner died (the locks the case's processes held, checked with flock as Fast DDS does);
- the safe-state latency where it applies, from an independent bus listener (`finhil can log`): after a
  controller death the plant announces its safe state (ACT_STATUS Disabled or Fault, or St_SafeState) within
  20 ms + one period
  (real time) or 100 ms (lockstep) of the controller's last AMP_CMD; after a bench death within 1 s.

Usage: campaign.py FINHIL WORKDIR CASE...   (campaign.py --list prints the cases)
Prints one JSON object per case; exit 0 when every case held, 1 otherwise. DDS domains 142-145, CAN UDP ports
46300-46399 only.
"""
import fcntl
import glob
import json
import os
import shutil
import signal
import subprocess
import sys
import time

MODES = ("lockstep", "realtime")
FAULTS = ["kill9_plant", "kill9_controller", "kill9_bench",
          "sigstop100ms_plant", "sigstop100ms_controller", "sigstop100ms_bench",
          "sigstop2s_plant", "sigstop2s_controller", "sigstop2s_bench",
          "full_disk", "two_benches", "forged_can", "rogue_participant"]
CASES = [f"{f}-{m}" for f in FAULTS for m in MODES]
DOMAIN, DOMAIN_OTHER = 142, 143
PERIOD_S = 0.001
ACT_STATUS, AMP_CMD = 0x381, 0x101
TRUTH_COLUMNS = ("theta_m_rad", "omega_m_radps", "i_a_A", "theta_L_rad", "omega_L_radps", "u_V")


def suite_yaml(mode, name):
    # Lockstep runs ~3x faster than real time here: 12 s of simulated time leave a window to inject in.
    duration = 12.0 if mode == "lockstep" else 4.0
    return f"""suite: {name}
description: fault campaign ({mode})
defaults:
  plant: {{card: {os.path.abspath(os.path.join(os.path.dirname(__file__), '../../config/plant/reference_fin.yaml'))}}}
  duration_s: {duration}
  settle_time_s: 0.5
  time_mode: {mode}
  control_period_s: {PERIOD_S}
  start_delay_s: 0.3
  reference: {{kind: sine, axis: fin, amplitude_deg: 5, frequency_hz: 3}}
  criteria:
    deadline_misses_max: 0
    e2e_errors_max: 0
scenarios:
  - name: pid
    controller: {{name: pid}}
    expect: pass
"""


def procs_with(token):
    """pid -> argv of every process whose command line holds `token`."""
    out = {}
    for d in glob.glob("/proc/[0-9]*"):
        try:
            argv = open(d + "/cmdline", "rb").read().split(b"\0")
        except OSError:
            continue
        args = [a.decode(errors="replace") for a in argv if a]
        if token in " ".join(args) and int(d[6:]) != os.getpid():
            out[int(d[6:])] = args
    return out


def domain_procs(domain):
    return {p: a for p, a in procs_with(f"--domain {domain}").items()
            if a and os.path.basename(a[0]).startswith("finhil")}


def role_pid(bench_pid, role):
    exe = {"plant": "finhil-plant", "controller": "finhil-controller"}[role]
    for p in glob.glob("/proc/[0-9]*/stat"):
        try:
            st = open(p).read()
            ppid = int(st[st.rfind(")") + 2:].split()[1])
            if ppid == bench_pid and os.path.basename(os.readlink(os.path.dirname(p) + "/exe")) == exe:
                return int(p.split("/")[2])
        except (OSError, ValueError, IndexError):
            continue
    return None


def shm_locks(pid):
    locks = set()
    for fd in glob.glob(f"/proc/{pid}/fd/*"):
        try:
            t = os.readlink(fd)
        except OSError:
            continue
        if t.startswith("/dev/shm/fast") and t.endswith("_el"):
            locks.add(t)
    return locks


def dead_shm(locks):
    """The locks (of the case's processes) whose files are still there and whose lock nobody holds."""
    dead = []
    for lock in sorted(locks):
        try:
            fd = os.open(lock, os.O_RDONLY | os.O_NOFOLLOW)
        except OSError:
            continue
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            dead.append(lock)
        except OSError:
            pass
        finally:
            os.close(fd)
    return dead


def read_log(path):
    """(t_s, id, data bytes) of a candump log."""
    frames = []
    try:
        for line in open(path):
            p = line.split()
            if len(p) < 3 or not p[0].startswith("("):
                continue
            fid, _, data = p[2].partition("#")
            frames.append((float(p[0][1:-1]), int(fid, 16), bytes.fromhex(data) if data and data != "R" else b""))
    except OSError:
        pass
    return frames


def safe_state_latency(frames, t_from=None):
    """Seconds from the controller's last AMP_CMD (or from t_from) to the first ACT_STATUS with St_SafeState."""
    if t_from is None:
        amps = [t for t, i, _ in frames if i == AMP_CMD]
        if not amps:
            return None
        t_from = amps[-1]
    for t, i, d in frames:
        # St_State (bits 12-15) Disabled (1) or Fault (3), or St_SafeState (bit 37): the amplifier is off
        if i == ACT_STATUS and t >= t_from and len(d) > 4 and ((d[1] >> 4) in (1, 3) or d[4] & 0x20):
            return t - t_from
    return None


def truth_of(run_dir):
    import csv
    try:
        rows = list(csv.DictReader(open(os.path.join(run_dir, "timeseries.csv"))))
    except OSError:
        return None
    return [tuple(r.get(c, "") for c in TRUTH_COLUMNS) for r in rows]


def run_dirs(out):
    return sorted({os.path.dirname(p) for p in glob.glob(f"{out}/*/*/*/plan.json")} |
                  {os.path.dirname(p) for p in glob.glob(f"{out}/*/*/*/run.json")} |
                  {p for p in glob.glob(f"{out}/*/*/*") if os.path.isdir(p)})


def verdicts(finhil, out):
    """run_dir -> (verdict, reasons) from `finhil report` over the records alone."""
    rep = out + "-report"
    shutil.rmtree(rep, ignore_errors=True)
    subprocess.run([finhil, "report", out, "-o", rep], capture_output=True, text=True, timeout=60)
    try:
        j = json.load(open(os.path.join(rep, "report.json")))
    except (OSError, ValueError):
        return {}
    return {r["run_dir"]: (r.get("verdict"), r.get("reasons", [])) for r in j.get("runs", [])}


class Case:
    def __init__(self, finhil, work, name):
        self.finhil, self.name = finhil, name
        self.fault, self.mode = name.rsplit("-", 1)
        self.work = os.path.join(work, name)
        shutil.rmtree(self.work, ignore_errors=True)
        os.makedirs(self.work)
        self.port = 46300 + CASES.index(name)
        self.problems, self.facts = [], {}
        self.suite = os.path.join(self.work, "suite.yaml")
        open(self.suite, "w").write(suite_yaml(self.mode, "faults"))

    def bench_cmd(self, out, domain=DOMAIN, extra=()):
        quiet = [] if self.fault == "full_disk" else ["-q"]  # the full disk: the run's line names the cause
        return [self.finhil, "bench", "run", self.suite, "-o", out, "--domain", str(domain), "--can-port",
                str(self.port), *quiet, "--no-realtime-defaults", "--startup-timeout", "20", *extra]

    def uri(self):
        # the bench's slot-0 bus: the multicast group the bench prints, on this case's port
        return f"udp://239.74.163.2:{self.port}?iface=127.0.0.1"

    def check(self, cond, what):
        if not cond:
            self.problems.append(what)

    def wait_running(self, bench, out, timeout=30.0):
        """Until the run's CAN listener records (the run is armed), then 0.8 s more: mid-run."""
        end = time.time() + timeout
        while time.time() < end and bench.poll() is None:
            if glob.glob(f"{out}/*/*/*/.can.log.tmp.*"):
                time.sleep(0.8)
                return True
            time.sleep(0.02)
        return False

    def reference(self):
        """A completed run of the same plan without a fault (lockstep: the truth a PASS must reproduce)."""
        out = os.path.join(os.path.dirname(self.work), f"reference-{self.mode}")
        for _ in range(3):  # a start-up timeout of a loaded machine is no reference: once more
            done = [os.path.dirname(p) for p in glob.glob(f"{out}/*/*/*/run.json")
                    if json.load(open(p)).get("outcome") == "completed"]
            if done:
                return truth_of(done[0])
            shutil.rmtree(out, ignore_errors=True)
            subprocess.run(self.bench_cmd(out), capture_output=True, timeout=120)
        return None

    def run(self):
        t0 = time.time()
        getattr(self, "case_" + self.fault.split("_")[0])()
        self.finish_checks()
        if "the run never started" in self.problems:
            # Nodes not ready before any fault was injected (a start-up stall of a loaded machine): no result
            # about the fault yet, so the case runs once more; both attempts are reported.
            self.facts["first_attempt"] = {"problems": self.problems, **self.facts}
            self.problems, self.facts = [], {"first_attempt": self.facts["first_attempt"]}
            getattr(self, "case_" + self.fault.split("_")[0])()
            self.finish_checks()
        self.facts["wall_s"] = round(time.time() - t0, 2)
        return {"case": self.name, "ok": not self.problems, "problems": self.problems, **self.facts}

    # ---------------------------------------------------------------- one bench, a fault injected mid-run
    def start(self, out, extra=(), domain=DOMAIN):
        listener = subprocess.Popen([self.finhil, "can", "log", self.uri(), os.path.join(self.work, "bus.log"),
                                     "--duration", "60"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        bench = subprocess.Popen(self.bench_cmd(out, domain, extra), stdout=subprocess.PIPE,
                                 stderr=subprocess.STDOUT, text=True)
        return listener, bench

    def end(self, listener, bench, out, timeout=90):
        try:
            text, _ = bench.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            bench.kill()
            text, _ = bench.communicate()
            self.problems.append(f"hang: the bench did not end within {timeout} s")
        self.facts["exit_code"] = bench.returncode
        self.bench_text = text
        time.sleep(0.3)
        listener.send_signal(signal.SIGINT)
        try:
            listener.wait(timeout=5)
        except subprocess.TimeoutExpired:
            listener.kill()
            listener.wait()
        self.out = out

    def case_kill9(self):
        self.inject(lambda pid: os.kill(pid, signal.SIGKILL))

    def case_sigstop100ms(self):
        self.inject(lambda pid: self.stop_cont(pid, 0.1))

    def case_sigstop2s(self):
        self.inject(lambda pid: self.stop_cont(pid, 2.0))

    @staticmethod
    def stop_cont(pid, seconds):
        os.kill(pid, signal.SIGSTOP)
        time.sleep(seconds)
        os.kill(pid, signal.SIGCONT)

    def inject(self, act):
        target = self.fault.split("_", 1)[1]
        out = os.path.join(self.work, "out")
        listener, bench = self.start(out)
        self.locks = set()
        if not self.wait_running(bench, out):
            self.problems.append("the run never started")
        else:
            victim = bench.pid if target == "bench" else role_pid(bench.pid, target)
            for p in [bench.pid, role_pid(bench.pid, "plant"), role_pid(bench.pid, "controller")]:
                if p:
                    self.locks |= shm_locks(p)
            self.check(victim is not None, f"no {target} process of the bench")
            if victim:
                self.t_fault = time.time()
                act(victim)
        self.end(listener, bench, out)
        killed_bench = self.fault == "kill9_bench"
        invalid = self.fault.startswith("kill9") and not killed_bench or \
            (self.mode == "realtime" and target != "bench")
        self.judge(out, invalid=invalid, bench_died=killed_bench)
        frames = read_log(os.path.join(self.work, "bus.log"))
        if self.fault == "kill9_controller":
            lat = safe_state_latency(frames)
            bound = 0.020 + PERIOD_S if self.mode == "realtime" else 0.100
            self.facts["safe_state_latency_s"] = lat
            self.check(lat is not None and lat <= bound,
                       f"safe state after the controller's death: {lat} s (bound {bound} s)")
        if killed_bench:
            lat = safe_state_latency(frames, getattr(self, "t_fault", None))
            self.facts["safe_state_latency_s"] = lat
            self.check(lat is not None and lat <= 1.0, f"safe state after the bench's death: {lat} s (bound 1 s)")
            # What a killed bench leaves (its own shm segments, a stale run directory) the next bench on the same
            # --out removes before it runs.
            again = subprocess.run(self.bench_cmd(out), capture_output=True, text=True, timeout=120)
            self.facts["next_bench_exit_code"] = again.returncode

    # ---------------------------------------------------------------- the other faults
    def case_full(self):
        mnt = os.path.join(self.work, "disk")
        os.makedirs(mnt)
        if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=256k", "tmpfs", mnt]).returncode != 0:
            self.problems.append("cannot mount a tmpfs (needs root)")
            return
        try:
            out = os.path.join(mnt, "out")
            listener, bench = self.start(out)
            self.locks = set()
            self.end(listener, bench, out)
            self.check(self.facts["exit_code"] == 2, f"exit code {self.facts['exit_code']} on a full disk, not 2")
            self.check("ENOSPC" in self.bench_text, "the bench's output does not name ENOSPC")
            self.judge(out, invalid=True, bench_died=False, must_be_incomplete=True)
            tmp = [p for p in glob.glob(f"{out}/**/.*", recursive=True) if ".tmp." in p]
            self.check(not tmp, f"temporary files left: {tmp}")
        finally:
            subprocess.run(["umount", "-l", mnt])

    def case_two(self):
        """A second bench on the same CAN bus (its own DDS domain): each run sees the other's frames."""
        out_a, out_b = os.path.join(self.work, "a"), os.path.join(self.work, "b")
        listener, bench = self.start(out_a)
        self.wait_running(bench, out_a)
        self.locks = shm_locks(bench.pid)
        other = subprocess.run(self.bench_cmd(out_b, DOMAIN_OTHER), capture_output=True, text=True, timeout=120)
        self.end(listener, bench, out_a)
        self.judge(out_a, invalid=self.mode == "realtime", bench_died=False)
        self.facts["other_exit_code"] = other.returncode
        self.judge(out_b, invalid=self.mode == "realtime", bench_died=False)

    def case_forged(self):
        """Forged AMP_CMD frames (+10 V, enable) from a sender on the same UDP bus during the run."""
        out = os.path.join(self.work, "out")
        listener, bench = self.start(out)
        self.locks = set()
        if self.wait_running(bench, out):
            self.locks = shm_locks(bench.pid)
            # Amp_Cmd 0x7fff (full scale), Amp_Enable (bit 12), a counter and a CRC that need not be right.
            subprocess.run([self.finhil, "can", "send", self.uri(), "101#FF1F00000000", "101#FF1F01000000",
                            "--repeat", "200", "--interval", "0.002"], capture_output=True, timeout=30)
        self.end(listener, bench, out)
        self.judge(out, invalid=self.mode == "realtime", bench_died=False)

    def case_rogue(self):
        """A stock `bench run --attach` on the victim's partition (a rogue DDS participant running its plan)."""
        out, rogue_out = os.path.join(self.work, "victim"), os.path.join(self.work, "rogue")
        listener, bench = self.start(out)
        self.locks = set()
        if self.wait_running(bench, out):
            self.locks = shm_locks(bench.pid)
            subprocess.run(self.bench_cmd(rogue_out, DOMAIN, ["--attach", "--partition", f"finhil-{bench.pid}",
                                                               "--timeout", "10", "--startup-timeout", "3"]),
                           capture_output=True, timeout=60)
        self.end(listener, bench, out)
        self.judge(out, invalid=self.mode == "realtime", bench_died=False)

    # ---------------------------------------------------------------- the checks of every case
    def judge(self, out, invalid, bench_died, must_be_incomplete=False):
        """invalid: the fault surely invalidated the run (no PASS); else a PASS must show, in lockstep, the true
        state of the fault-free run."""
        dirs = run_dirs(out)
        got = verdicts(self.finhil, out)
        self.facts.setdefault("verdicts", []).extend(v for v, _ in got.values())
        if not dirs and not bench_died and not must_be_incomplete:
            self.problems.append(f"{out}: no run directory")
        ref = self.reference() if self.mode == "lockstep" and not invalid else None
        for d in dirs:
            rj = os.path.join(d, "run.json")
            complete = False
            if os.path.exists(rj):
                run = json.load(open(rj))
                complete = run.get("complete", True) is not False
                self.check(complete or run.get("error"), f"{rj}: complete: false without the error")
            verdict, reasons = got.get(os.path.abspath(d), got.get(d, (None, [])))
            self.check(not (verdict == "PASS" and not complete), f"{d}: an incomplete run scored PASS")
            if must_be_incomplete:
                self.check(not complete, f"{d}: records not marked incomplete on a full disk")
                self.check(verdict in (None, "ERROR"), f"{d}: verdict {verdict}, not ERROR")
            if verdict == "PASS":
                if invalid:
                    self.problems.append(f"{d}: PASS for a run the fault invalidated")
                elif self.mode == "lockstep":
                    self.check(ref is not None and truth_of(d) == ref,
                               f"{d}: PASS but its truth differs from the fault-free lockstep run")
        rc = self.facts.get("exit_code")
        passed = [v for v, _ in got.values() if v == "PASS"]
        if bench_died:
            self.check(rc is not None and rc < 0, f"the bench was killed but exited {rc}")
        elif rc is not None:
            self.check((rc == 0) == (len(passed) == len(dirs) and dirs != []),
                       f"exit code {rc} with verdicts {[v for v, _ in got.values()]}")

    def finish_checks(self):
        end = time.time() + 3.0  # nodes must go within 1 s of losing the bench; 3 s for a loaded machine
        while time.time() < end and domain_procs(DOMAIN):
            time.sleep(0.1)
        left = domain_procs(DOMAIN) | domain_procs(DOMAIN_OTHER)
        self.facts["leftover_processes"] = len(left)
        if left:
            self.problems.append(f"processes left: {[' '.join(a[:3]) for a in left.values()]}")
            for p in left:
                try:
                    os.kill(p, signal.SIGKILL)
                except OSError:
                    pass
        dead = dead_shm(getattr(self, "locks", set()))
        self.facts["leftover_shm"] = len(dead)
        self.check(not dead, f"/dev/shm files of dead processes left: {dead}")


def main():
    if len(sys.argv) == 2 and sys.argv[1] == "--list":
        print("\n".join(CASES))
        return 0
    if len(sys.argv) < 4:
        print(__doc__, file=sys.stderr)
        return 2
    finhil, work = os.path.abspath(sys.argv[1]), os.path.abspath(sys.argv[2])
    os.makedirs(work, exist_ok=True)
    ok = True
    for name in sys.argv[3:]:
        if name not in CASES:
            print(f"unknown case '{name}' (campaign.py --list)", file=sys.stderr)
            return 2
        res = Case(finhil, work, name).run()
        print(json.dumps(res), flush=True)
        ok = ok and res["ok"]
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
