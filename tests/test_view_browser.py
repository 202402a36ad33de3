"""Live view (issue 17) in a real browser: Debian's headless Chromium + chromedriver, driven by Selenium.

A short embedded mission flies through the real CLI (`aerograsp run ... --view 127.0.0.1:0`); the test
reads the URL and the control token from its console, loads the page and asserts on what the page
drew (`window.aerograspView.stats`). The replay test draws a finished log (`aerograsp view`).
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[1]
SHORT = ROOT / "tests" / "data" / "missions" / "e2e_short.yaml"
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
CHROMEDRIVER = shutil.which("chromedriver")

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(CHROMIUM is None or CHROMEDRIVER is None,
                       reason="needs Debian's chromium and chromium-driver (installed by .ci/run)"),
]
webdriver = pytest.importorskip("selenium.webdriver")
FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--window-size=1400,1000")


@pytest.fixture(name="browser")
def fixture_browser(tmp_path: Path) -> Iterator[Any]:
    from selenium.webdriver.chrome.service import Service

    opts = webdriver.ChromeOptions()
    for flag in FLAGS:
        opts.add_argument(flag)
    opts.add_argument(f"--user-data-dir={tempfile.mkdtemp(prefix='chromium-', dir=tmp_path)}")
    opts.binary_location = str(CHROMIUM)
    driver = webdriver.Chrome(options=opts, service=Service(str(CHROMEDRIVER)))
    driver.set_page_load_timeout(30)
    try:
        yield driver
    finally:
        driver.quit()


class _Cli:
    """`python -m gcs ...` with its console read line by line (URL and token)."""

    def __init__(self, *args: str) -> None:
        env = {**os.environ, "PYTHONUNBUFFERED": "1"}
        self.proc = subprocess.Popen([sys.executable, "-m", "gcs", *args], cwd=ROOT, env=env, text=True,
                                     stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
        self.lines: list[str] = []

    def wait_for(self, pattern: str, timeout_s: float = 120.0) -> re.Match[str]:
        deadline = time.monotonic() + timeout_s
        assert self.proc.stdout is not None
        while time.monotonic() < deadline:
            line = self.proc.stdout.readline()
            if not line:
                break
            self.lines.append(line)
            m = re.search(pattern, line)
            if m:
                return m
        raise AssertionError(f"no {pattern!r} in the console:\n{''.join(self.lines)[-3000:]}")

    def finish(self, timeout_s: float = 300.0) -> int:
        out, _ = self.proc.communicate(timeout=timeout_s)
        self.lines.append(out or "")
        return self.proc.returncode

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.communicate()


def _stats(driver: Any) -> dict[str, Any]:
    return driver.execute_script("return window.aerograspView.stats")


def _until(driver: Any, check: Callable[[dict[str, Any]], bool], what: str, timeout_s: float = 120.0) -> dict[str, Any]:
    deadline = time.monotonic() + timeout_s
    stats: dict[str, Any] = {}
    while time.monotonic() < deadline:
        stats = _stats(driver)
        if check(stats):
            return stats
        time.sleep(0.1)
    raise AssertionError(f"page never showed {what}: {stats}")


def _assert_autopilot_words(driver: Any, stats: dict[str, Any]) -> None:
    """The event list shows the autopilot's STATUSTEXT (the simulator's auto-disarm after landing) and
    the mode changes the GCS made."""
    from selenium.webdriver.common.by import By

    texts = [li.get_attribute("textContent") for li in driver.find_elements(By.CSS_SELECTOR, "#events li.statustext")]
    modes = [li.get_attribute("textContent") for li in driver.find_elements(By.CSS_SELECTOR, "#events li.mode")]
    assert stats["autopilotTexts"] == len(texts) > 0, texts
    assert any(re.search(r"autopilot \[INFO\] Disarmed", t) for t in texts), texts
    assert any(re.search(r"mode AUTO_LOITER \u2192 OFFBOARD by gcs$", t) for t in modes), modes


def _fly_with_view(tmp_path: Path, *extra: str) -> tuple[_Cli, str, str, Path, Path]:
    log_dir, summary = tmp_path / "log", tmp_path / "summary.json"
    cli = _Cli("run", str(SHORT), "--view", "127.0.0.1:0", "--log-dir", str(log_dir), "--summary", str(summary),
               "--no-plots", *extra)
    url = cli.wait_for(r"live view: (http://127\.0\.0\.1:\d+/)").group(1)
    token = cli.wait_for(r"live view control token: (\S+)").group(1)
    return cli, url, token, log_dir, summary


def test_that_the_page_follows_a_flight_and_a_replay_draws_the_whole_path(browser: Any, tmp_path: Path) -> None:
    cli, url, token, log_dir, summary_file = _fly_with_view(tmp_path)
    try:
        browser.get(url)
        first = _until(browser, lambda s: s["connected"] and s["vehicle"] is not None, "the vehicle")
        assert first["obstaclesDrawn"] == 1  # e2e_short's one MPC ellipse (the crate)
        assert first["solidsDrawn"] == 1  # and the simulator's box for it
        moved = _until(browser, lambda s: s["vehicle"] is not None and
                       abs(s["vehicle"][0] - first["vehicle"][0]) + abs(s["vehicle"][1] - first["vehicle"][1]) > 0.5,
                       "the vehicle marker move")
        assert moved["pathPoints"] > first["pathPoints"]
        _until(browser, lambda s: s["predictedPoints"] > 0, "the MPC horizon")
        mid = _until(browser, lambda s: s["contactForcePoints"] > 5, "force points after contact")
        browser.save_screenshot(str(log_dir / "live_view.png"))
        assert mid["frames"] > 0, "no camera frame reached the page"
        rc = cli.finish()
    finally:
        cli.kill()
    assert rc == 0, "".join(cli.lines)[-3000:]
    assert (log_dir / "live_view.png").stat().st_size > 10_000
    end = _until(browser, lambda s: s["done"], "the end of the flight", timeout_s=10)
    assert end["phase"] == "done"
    _assert_autopilot_words(browser, end)
    summary = json.loads(summary_file.read_text())
    assert summary["success"]

    # the same log, replayed: the whole path is drawn, from the signal table
    from gcs.flightlog.signals import read_signals

    rows = len(read_signals(log_dir / "signals.csv")["t_s"])
    view = _Cli("view", str(log_dir), "--speed", "50", "--listen", "127.0.0.1:0")
    try:
        replay_url = view.wait_for(r"live view: (http://127\.0\.0\.1:\d+/)").group(1)
        browser.get(replay_url)
        done = _until(browser, lambda s: s["done"], "the replay's end", timeout_s=60)
        browser.save_screenshot(str(log_dir / "replay_view.png"))
    finally:
        view.kill()
    assert done["pathPoints"] >= rows / 5 * 0.95  # 100 Hz rows at the feed's 20 Hz history
    assert done["phase"] == "done" and done["obstaclesDrawn"] == 1
    _assert_autopilot_words(browser, done)  # from events.jsonl


def test_that_land_needs_the_token_and_then_lands_with_an_operator_abort(browser: Any, tmp_path: Path) -> None:
    from selenium.webdriver.common.by import By

    cli, url, token, log_dir, summary_file = _fly_with_view(tmp_path)
    try:
        browser.get(url)
        _until(browser, lambda s: s["phase"] == "approach", "the approach")
        land = browser.find_element(By.ID, "btn-land")
        assert not land.is_enabled()  # read-only without a token
        refused = browser.execute_async_script(
            "const done = arguments[arguments.length - 1]; window.aerograspView.control('land', '').then(done);")
        assert refused["status"] == 403
        browser.find_element(By.ID, "token").send_keys("not-the-token")
        browser.execute_script("window.aerograspView.stats.lastControl = null;")
        land.click()
        clicked = _until(browser, lambda s: s["lastControl"] is not None, "the refusal", timeout_s=10)
        assert clicked["lastControl"]["status"] == 403
        assert "token" in browser.find_element(By.ID, "control-msg").text
        box = browser.find_element(By.ID, "token")
        box.clear()
        box.send_keys(token)
        land.click()
        _until(browser, lambda s: s["lastControl"]["status"] == 200, "the accepted LAND", timeout_s=10)
        _until(browser, lambda s: s["phase"] in ("abort_land", "aborted"), "the abort", timeout_s=30)
        rc = cli.finish()
    finally:
        cli.kill()
    summary = json.loads(summary_file.read_text())
    assert rc == 1, "".join(cli.lines)[-3000:]
    assert summary["abort_kind"] == "operator"
    assert "operator" in summary["aborted_reason"]
    assert [p["name"] for p in summary["phases"]][-2:] == ["abort_land", "aborted"]
    assert summary["armed_at_end"] is False  # it landed and disarmed
