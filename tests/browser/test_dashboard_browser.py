"""Headless Chromium (Selenium) against ``courtside demo``: the dashboard and the overlay page render,
screenshots are taken and the browser console has no errors.

Needs Debian's ``chromium`` + ``chromium-driver`` (scripts/system-deps.sh) and ``selenium`` (test extra);
skipped without them. Set ``COURTSIDE_SAVE_SCREENSHOTS=DIR`` to keep the PNGs (docs/img holds them).
"""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest

webdriver = pytest.importorskip("selenium.webdriver")
from selenium.webdriver.chrome.options import Options  # noqa: E402
from selenium.webdriver.chrome.service import Service  # noqa: E402
from selenium.webdriver.common.by import By  # noqa: E402
from selenium.webdriver.support.ui import WebDriverWait  # noqa: E402

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
DRIVER = shutil.which("chromedriver") or "/usr/bin/chromedriver"
pytestmark = pytest.mark.skipif(not (os.path.exists(CHROMIUM) and os.path.exists(DRIVER)),
                                reason="needs Debian chromium + chromium-driver (scripts/system-deps.sh)")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_http(url: str, timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            with urllib.request.urlopen(url, timeout=2) as r:
                if r.status == 200:
                    return
        except OSError:
            time.sleep(0.3)
    raise TimeoutError(f"{url} did not answer in {timeout} s")


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    port, dash = _free_port(), _free_port()
    log = tmp_path_factory.mktemp("demo") / "demo.log"
    with open(log, "wb") as out:
        proc = subprocess.Popen([sys.executable, "-m", "perception.cli", "demo", "--port", str(port),
                                 "--dashboard-port", str(dash), "--ground-truth", "--sim-backend", "walkers"],
                                stdout=out, stderr=subprocess.STDOUT)
    try:
        _wait_http(f"http://127.0.0.1:{port}/healthz", 60)
        _wait_http(f"http://127.0.0.1:{dash}/_stcore/health", 90)
        yield {"http": f"http://127.0.0.1:{port}", "dashboard": f"http://127.0.0.1:{dash}/"}
    finally:
        proc.terminate()
        try:
            proc.wait(15)
        except subprocess.TimeoutExpired:
            proc.kill()


@pytest.fixture
def browser(tmp_path):
    opts = Options()
    opts.binary_location = CHROMIUM
    for flag in ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync",
                 "--disable-dev-shm-usage", f"--user-data-dir={tmp_path / 'profile'}", "--window-size=1400,1000"):
        opts.add_argument(flag)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    drv = webdriver.Chrome(service=Service(DRIVER), options=opts)
    drv.set_page_load_timeout(60)
    yield drv
    drv.quit()


def _errors(drv) -> list[dict]:
    return [e for e in drv.get_log("browser") if e.get("level") == "SEVERE"]


def _save(drv, tmp_path: Path, name: str) -> Path:
    path = tmp_path / name
    drv.save_screenshot(str(path))
    keep = os.environ.get("COURTSIDE_SAVE_SCREENSHOTS")
    if keep:
        Path(keep).mkdir(parents=True, exist_ok=True)
        shutil.copy(path, Path(keep) / name)
    return path


def test_dashboard_live_against_demo(demo, browser, tmp_path):
    browser.get(demo["dashboard"])
    wait = WebDriverWait(browser, 90, poll_frequency=0.5)
    wait.until(lambda d: "Live: game" in d.find_element(By.TAG_NAME, "body").text)
    wait.until(lambda d: d.find_elements(By.CSS_SELECTOR, "[data-testid='stDataFrame']"))
    time.sleep(1.5)  # let the grid and a refresh draw
    body = browser.find_element(By.TAG_NAME, "body").text
    assert "Courtside" in body and "Players" in body and "Traceback" not in body
    shot = _save(browser, tmp_path, "dashboard.png")
    assert shot.stat().st_size > 10_000
    court = [e for e in browser.find_elements(By.CSS_SELECTOR, "[data-testid='stRadio'] label") if e.text == "Court"]
    assert court, "no Court view in the view selector"
    court[0].click()
    wait.until(lambda d: d.find_elements(By.CSS_SELECTOR, ".js-plotly-plot .scatterlayer .trace"))
    time.sleep(1.5)
    _save(browser, tmp_path, "dashboard-court.png")
    assert _errors(browser) == []


def test_overlay_against_demo(demo, browser, tmp_path):
    browser.get(demo["http"] + "/overlay?player=1")
    wait = WebDriverWait(browser, 30, poll_frequency=0.3)
    wait.until(lambda d: d.execute_script("return document.body.dataset.ready") == "1")
    assert browser.find_element(By.ID, "num").text.startswith("#")
    float(browser.find_element(By.ID, "speed").text)
    int(browser.find_element(By.ID, "sprints").text)
    # show the transparent lower-third over a dark "video" backdrop in the screenshot
    browser.execute_cdp_cmd("Emulation.setDefaultBackgroundColorOverride", {"color": {"r": 40, "g": 60, "b": 40, "a": 1}})
    browser.set_window_size(1280, 360)
    time.sleep(0.5)
    shot = _save(browser, tmp_path, "overlay.png")
    assert shot.stat().st_size > 2_000
    assert _errors(browser) == []
