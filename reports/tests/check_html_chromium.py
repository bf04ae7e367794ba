#!/usr/bin/python3
"""The HTML report in headless Chromium (Debian `chromium`): a screenshot that is not trivial (many colours,
a real share of non-background pixels) and a DOM dump showing the plots rendered (every plot figure has a
trace path with length > 0, counted by the report's own script) and the expected titles.
Exit 77 (skip) when chromium is not installed. Runs chromium inside tools/netns/confine.sh --capture when
network namespaces are available (fails if anything left loopback)."""
import argparse
import os
import re
import shutil
import struct
import subprocess
import sys
import tempfile
import zlib

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import synth_runs  # noqa: E402

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
TITLES = ["Suite summary", "Controller comparison on the same scenario", "Fin angle: reference vs actual",
          "Tracking error with certified band", "Tracking error (no certificate)", "Control input u_c",
          "Lyapunov function V(t) vs bound: V/c, limit 1", "Uncertainty |e|/rho, limit 1", "declared, not derived",
          "certificate assumption", "measured, not true state"]


def png_pixels(path):
    data = open(path, "rb").read()
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        raise ValueError("not a PNG")
    pos, idat, w = 8, b"", None
    while pos < len(data):
        (ln,) = struct.unpack(">I", data[pos:pos + 4])
        typ = data[pos + 4:pos + 8]
        body = data[pos + 8:pos + 8 + ln]
        if typ == b"IHDR":
            w, h, depth, ctype = struct.unpack(">IIBB", body[:10])
        elif typ == b"IDAT":
            idat += body
        pos += 12 + ln
    if depth != 8 or ctype not in (2, 6):
        raise ValueError("unsupported PNG (depth %d, colour type %d)" % (depth, ctype))
    bpp = 3 if ctype == 2 else 4
    raw = zlib.decompress(idat)
    stride = w * bpp
    rows, prev, i = [], bytearray(stride), 0
    for _ in range(h):
        f = raw[i]; line = bytearray(raw[i + 1:i + 1 + stride]); i += 1 + stride
        for x in range(stride):
            a = line[x - bpp] if x >= bpp else 0
            b = prev[x]
            c = prev[x - bpp] if x >= bpp else 0
            if f == 1: line[x] = (line[x] + a) & 255
            elif f == 2: line[x] = (line[x] + b) & 255
            elif f == 3: line[x] = (line[x] + ((a + b) >> 1)) & 255
            elif f == 4:
                p = a + b - c; pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[x] = (line[x] + (a if pa <= pb and pa <= pc else (b if pb <= pc else c))) & 255
        rows.append(bytes(line)); prev = line
    return w, h, bpp, rows


def run_chromium(args, timeout=90):
    base = ["chromium", "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
            "--disable-background-networking", "--disable-component-update", "--disable-sync",
            # Chromium still resolves Google hosts at start-up despite the flags above (seen on lan0 in the
            # confinement capture): no name resolution at all, and any proxy use goes to a dead loopback port.
            "--host-resolver-rules=MAP * ~NOTFOUND", "--proxy-server=socks5://127.0.0.1:9",
            "--proxy-bypass-list=<-loopback>", "--no-pings", "--disable-domain-reliability",
            "--disable-client-side-phishing-detection", "--disable-default-apps", "--disable-extensions",
            "--disable-breakpad", "--disable-features=OptimizationHints,MediaRouter,Translate,AutofillServerCommunication",
            "--user-data-dir=" + tempfile.mkdtemp(prefix="finhil-chromium-")]
    confine = os.path.join(REPO, "tools", "netns", "confine.sh")
    if os.path.exists(confine):
        p = subprocess.run([confine, "--capture", "--"] + base + args, capture_output=True, timeout=timeout)
        if p.returncode == 3:
            raise SystemExit("FAIL: chromium sent packets off loopback:\n" + p.stderr.decode(errors="replace"))
        if p.returncode != 77:
            return p
    return subprocess.run(base + args, capture_output=True, timeout=timeout)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--finhil", required=True)
    ap.add_argument("--keep", help="copy report.html and the screenshot here")
    args = ap.parse_args()
    if shutil.which("chromium") is None:
        print("SKIP: chromium not installed (apt-get install chromium)")
        return 77
    with tempfile.TemporaryDirectory(prefix="finhil-html-") as tmp:
        suite = os.path.join(tmp, "out", "paper")
        for i, (ctrl, kind, k, origin) in enumerate([("pid", "none", (15.0, 0.5), "derived"),
                                                      ("robust_full_state", "sampled_ellipsoid", (40.0, 1.2), "derived"),
                                                      ("robust_output", "sampled_ellipsoid", (30.0, 0.8), "declared")]):
            synth_runs.make_run(os.path.join(suite, "fig-sine", ctrl), run_id=ctrl, suite="paper", scenario="fig-sine-" + ctrl,
                                controller=ctrl, cert_kind=kind, k=k, seed=10 + i, origin=origin)
        synth_runs.make_run(os.path.join(suite, "external", "r1"), run_id="ext1", suite="paper", scenario="external",
                            truth=False, tach=False, seed=20)
        synth_runs.make_run(os.path.join(suite, "broken", "r1"), run_id="err1", suite="paper", scenario="broken",
                            outcome="error", seed=21)
        out = os.path.join(tmp, "report")
        p = subprocess.run([args.finhil, "report", os.path.join(tmp, "out"), "--out", out, "--format", "html,json"],
                           capture_output=True, text=True)
        if p.returncode not in (0, 1):
            print(p.stdout, p.stderr)
            return 1
        html = os.path.join(out, "report.html")
        src = open(html, encoding="utf-8").read()
        if re.search(r"""(src|href)\s*=\s*["']?(https?:|//)""", src):
            print("FAIL: the report references the network")
            return 1
        if src.count("http") != src.count("http://www.w3.org/2000/svg"):  # the SVG namespace name, nothing fetched
            print("FAIL: the report names a URL other than the SVG namespace")
            return 1
        png = os.path.join(tmp, "shot.png")
        # One browser start for both: the screenshot and the DOM after the page's script ran.
        d = run_chromium(["--hide-scrollbars", "--window-size=1400,2400", "--screenshot=" + png, "--dump-dom",
                          "file://" + html])
        if not os.path.exists(png):
            print("FAIL: chromium wrote no screenshot")
            return 1
        w, h, bpp, rows = png_pixels(png)
        bg = rows[0][:3]
        colours, non_bg, total = set(), 0, 0
        for y in range(0, h, 3):
            r = rows[y]
            for x in range(0, w * bpp, 3 * bpp):
                px = r[x:x + 3]
                colours.add(px)
                total += 1
                non_bg += px != bg
        frac = non_bg / total
        print("screenshot %dx%d: %d distinct colours, %.1f%% non-background" % (w, h, len(colours), 100 * frac))
        ok = True
        if len(colours) < 50 or frac < 0.03:
            print("FAIL: screenshot looks trivial")
            ok = False
        dom = d.stdout.decode("utf-8", errors="replace")
        m_total = re.search(r'data-plots-total="(\d+)"', dom)
        m_ok = re.search(r'data-plots-rendered="(\d+)"', dom)
        if not (m_total and m_ok):
            print("FAIL: the report's script did not run (no data-plots-* on <body>)")
            print(dom[:2000])
            return 1
        n_total, n_ok = int(m_total.group(1)), int(m_ok.group(1))
        m_int = re.search(r'data-plots-interactive="(\d+)"', dom)
        n_int = int(m_int.group(1)) if m_int else -1
        print("plots: %d figures, %d rendered, %d interactive" % (n_total, n_ok, n_int))
        # With Debian's libjs-dygraphs every plot is an interactive chart (a checkbox per series), else static SVG.
        if os.path.isfile("/usr/share/javascript/dygraphs/dygraph.min.js"):
            if n_int != n_total or 'data-interactive-error="' in dom:
                print("FAIL: not every plot became an interactive chart")
                ok = False
            if len(re.findall(r'<input type="checkbox"[^>]*data-series=', dom)) < n_total:
                print("FAIL: fewer series checkboxes than plots")
                ok = False
        # 4 runs with series × (3 or 4 plots) + 3 comparison plots.
        if n_total < 15 or n_ok != n_total:
            print("FAIL: not every plot rendered")
            ok = False
        paths = re.findall(r'<path class="trace"[^>]* d="M[^"]{200,}"', dom)
        if len(paths) < n_total:
            print("FAIL: too few non-empty SVG trace paths in the DOM (%d)" % len(paths))
            ok = False
        for t in TITLES:
            if t not in dom:
                print("FAIL: title %r not in the rendered DOM" % t)
                ok = False
        # The PID has no certificate: no "certified band" anywhere in its section; the certified runs have one.
        sections = {}
        for sec in dom.split('<section class="run"')[1:]:
            m = re.search(r"— (\w+) <span class=\"badge", sec)
            if m:
                sections[m.group(1)] = sec
        pid = [v for k2, v in sections.items() if k2 == "pid"]
        if not pid or "certified band" in pid[0] or "Tracking error (no certificate)" not in pid[0]:
            print("FAIL: the PID section has a certified band (or no plain error plot)")
            ok = False
        for ctrl in ("robust_full_state", "robust_output"):
            if ctrl not in sections or "Tracking error with certified band" not in sections[ctrl]:
                print("FAIL: run %s has no certified band plot" % ctrl)
                ok = False
        if args.keep:
            os.makedirs(args.keep, exist_ok=True)
            shutil.copy(html, args.keep)
            shutil.copy(png, args.keep)
        print("html in chromium:", "OK" if ok else "FAILED")
        return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
