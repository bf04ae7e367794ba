#!/usr/bin/python3
"""The HTML report a `finhil bench run` produced, in headless Chromium (reusing the reporter's test helpers):
screenshot not trivial, every plot rendered, the paper plots' titles present. Exit 77 without chromium."""
import os
import re
import shutil
import sys
import tempfile

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(REPO, "reports", "tests"))
import check_html_chromium as chk  # noqa: E402

TITLES = ["Suite summary", "Controller comparison on the same scenario", "Fin angle: reference vs actual",
          "Tracking error with certified band", "Control input u_c", "Lyapunov function V(t) vs bound"]


def main():
    html = sys.argv[1]
    if shutil.which("chromium") is None:
        print("SKIP: chromium not installed")
        return 77
    src = open(html, encoding="utf-8").read()
    if re.search(r"""(src|href)\s*=\s*["']?(https?:|//)""", src):
        print("FAIL: the report references the network")
        return 1
    with tempfile.TemporaryDirectory(prefix="finhil-orch-html-") as tmp:
        png = os.path.join(tmp, "shot.png")
        d = chk.run_chromium(["--hide-scrollbars", "--window-size=1400,2400", "--screenshot=" + png, "--dump-dom",
                              "file://" + os.path.abspath(html)])
        if not os.path.exists(png):
            print("FAIL: no screenshot")
            return 1
        w, h, bpp, rows = chk.png_pixels(png)
        bg = rows[0][:3]
        colours, non_bg, total = set(), 0, 0
        for y in range(0, h, 3):
            for x in range(0, w * bpp, 3 * bpp):
                px = rows[y][x:x + 3]
                colours.add(px)
                total += 1
                non_bg += px != bg
        print("screenshot %dx%d: %d colours, %.1f%% non-background" % (w, h, len(colours), 100.0 * non_bg / total))
        ok = len(colours) >= 50 and non_bg / total >= 0.03
        dom = d.stdout.decode("utf-8", errors="replace")
        mt, mo = re.search(r'data-plots-total="(\d+)"', dom), re.search(r'data-plots-rendered="(\d+)"', dom)
        if not (mt and mo):
            print("FAIL: the report's script did not run")
            return 1
        print("plots: %s total, %s rendered" % (mt.group(1), mo.group(1)))
        # 4 paper runs x 3-4 plots + the comparison view
        ok = ok and int(mt.group(1)) >= 12 and mt.group(1) == mo.group(1)
        for t in TITLES:
            if t not in dom:
                print("FAIL: title %r missing" % t)
                ok = False
        for run in ["paper_pid", "paper_robust_output", "paper_robust_observer", "paper_robust_full_state"]:
            if run not in dom:
                print("FAIL: run %s not in the report" % run)
                ok = False
        print("bench HTML in chromium:", "OK" if ok else "FAILED")
        return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
