"""Benchmark: what the live view costs a mission (issue 17 asks for < 5 % of the mission's wall time).

Flies the same mission (lockstep, same seed, so the same flight) through the real CLI three ways,
interleaved over `--repeats` rounds: without `--view`; with `--view` and nobody watching; with
`--view` and a headless Chromium showing the page the whole flight (it shares the machine's cores
with the mission, as an operator's browser on the ground-station laptop would). Reports the
summary's `wall_time_s` (median per variant) and the ratio to the run without the view.

    .venv/bin/python benchmarks/view_cost.py [--mission FILE] [--repeats N] [--seed N]
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--window-size=1400,1000")


def _browser(tmp: Path) -> Any:
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    opts = webdriver.ChromeOptions()
    for f in FLAGS:
        opts.add_argument(f)
    opts.add_argument(f"--user-data-dir={tempfile.mkdtemp(dir=tmp)}")
    opts.binary_location = shutil.which("chromium") or "chromium"
    return webdriver.Chrome(options=opts, service=Service(shutil.which("chromedriver") or "chromedriver"))


def _run(mission: Path, tmp: Path, seed: int, variant: str, k: int, browser: Any) -> dict[str, Any]:
    log_dir, summary = tmp / f"{variant}-{k}", tmp / f"{variant}-{k}.json"
    cmd = [sys.executable, "-m", "gcs", "run", str(mission), "--seed", str(seed), "--no-plots",
           "--log-dir", str(log_dir), "--summary", str(summary)]
    if variant != "no view":
        cmd += ["--view", "127.0.0.1:0"]
    t0 = time.monotonic()
    proc = subprocess.Popen(cmd, cwd=ROOT, text=True, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"})
    assert proc.stdout is not None
    stats = None
    if variant == "view + browser":
        for line in proc.stdout:
            m = re.search(r"live view: (http://\S+/)", line)
            if m:
                browser.get(m.group(1))
                break
    out = proc.stdout.read()
    proc.wait()
    if variant == "view + browser":
        stats = browser.execute_script("return window.aerograspView.stats")
    s = json.loads(summary.read_text())
    return {"rc": proc.returncode, "wall_s": float(s["wall_time_s"]), "process_s": time.monotonic() - t0,
            "mission_s": float(s["mission_time_s"]), "stats": stats, "tail": out[-500:]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mission", type=Path, default=ROOT / "missions" / "parking_garage.yaml")
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    variants = ("no view", "view, no browser", "view + browser")
    results: dict[str, list[dict[str, Any]]] = {v: [] for v in variants}
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        browser = _browser(tmp)
        try:
            for k in range(args.repeats):
                for v in variants:
                    r = _run(args.mission, tmp, args.seed, v, k, browser)
                    if r["rc"] not in (0, 1):
                        raise SystemExit(f"{v}: exit {r['rc']}\n{r['tail']}")
                    results[v].append(r)
                    print(f"  round {k + 1} {v:<17} wall {r['wall_s']:6.2f} s  (mission {r['mission_s']:.1f} s)", flush=True)
        finally:
            browser.quit()
    base = statistics.median(r["wall_s"] for r in results["no view"])
    print(f"\n{args.mission.name}, lockstep, seed {args.seed}, {args.repeats} round(s), median wall time of the flight")
    print(f"{'variant':<18} {'wall [s]':>9} {'ratio':>7}")
    for v in variants:
        w = statistics.median(r["wall_s"] for r in results[v])
        print(f"{v:<18} {w:9.2f} {w / base:7.3f}")
    last = results["view + browser"][-1]["stats"]
    if last:
        print(f"browser drew {last['pathPoints']} path points, {last['frames']} camera frames, "
              f"{last['ticks']} snapshots, {last['mapDraws']} map redraws")


if __name__ == "__main__":
    main()
