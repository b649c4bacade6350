"""Headless Chromium (Selenium) against ``courtside demo`` / ``courtside serve``: the dashboard opened late
shows the server's totals (``/stats.json``) for the whole game, team colours agree between the dashboard,
the overlay and the viewers (3D and top view), the overlay's views render, show the running game clock, and
it fades out within 2 s of the server stopping (and back in); screenshots are taken and the browser console
has no errors.

``python -m pytest tests/browser -m slow`` runs the issue's 60-s case on a fresh demo.

Needs Debian's ``chromium`` + ``chromium-driver`` (scripts/system-deps.sh) and ``selenium`` (test extra);
skipped without them. Set ``COURTSIDE_SAVE_SCREENSHOTS=DIR`` to keep the PNGs (docs/img holds them).
"""

from __future__ import annotations

import json
import os
import shutil
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest
from selenium import webdriver
from selenium.common.exceptions import TimeoutException  # noqa: E402
from selenium.webdriver.chrome.options import Options  # noqa: E402
from selenium.webdriver.chrome.service import Service  # noqa: E402
from selenium.webdriver.common.by import By  # noqa: E402
from selenium.webdriver.support.ui import WebDriverWait  # noqa: E402

from tests.browser.helpers import save_screenshot, stop  # noqa: E402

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


def _demo(log: Path):
    """Start ``courtside demo --ground-truth`` (walkers) on free ports; returns (process, urls)."""
    port, dash = _free_port(), _free_port()
    with open(log, "wb") as out:
        proc = subprocess.Popen([sys.executable, "-m", "perception.cli", "demo", "--port", str(port),
                                 "--dashboard-port", str(dash), "--ground-truth", "--sim-backend", "walkers"],
                                stdout=out, stderr=subprocess.STDOUT)
    try:
        _wait_http(f"http://127.0.0.1:{port}/healthz", 60)
        started = time.monotonic()
        _wait_http(f"http://127.0.0.1:{dash}/_stcore/health", 90)
    except BaseException:
        stop(proc)
        raise
    return proc, {"http": f"http://127.0.0.1:{port}", "dashboard": f"http://127.0.0.1:{dash}/", "started": started}




@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    proc, urls = _demo(tmp_path_factory.mktemp("demo") / "demo.log")
    yield urls
    stop(proc)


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




def _body(drv) -> str:
    """The page's text (read in the page: Streamlit replaces elements under a held reference)."""
    return drv.execute_script("return document.body ? document.body.innerText : ''") or ""


def _get_json(url: str) -> dict:
    with urllib.request.urlopen(url, timeout=5) as r:
        return json.loads(r.read())


_READ_PAGE = """
const m = document.body.innerText.match(/server totals at frame (\\d+)/);
const grid = document.querySelector("[data-testid='stDataFrame'] table");
if (!m || !grid) return null;
const head = Array.from(grid.querySelectorAll("thead th")).map((th) => th.innerText.trim());
const rows = Array.from(grid.querySelectorAll("tbody tr")).map(
  (tr) => Array.from(tr.querySelectorAll("td")).map((td) => td.textContent.trim()));
const colours = Array.from(document.querySelectorAll("[data-testid='stTable'] tbody tr")).map(
  (tr) => Array.from(tr.querySelectorAll("td, th")).map((td) => td.textContent.trim()));
return {frame: parseInt(m[1], 10), head: head, rows: rows, teams: colours};
"""


def _same_frame(drv, stats_url: str, timeout: float = 40.0) -> tuple[dict, dict]:
    """The page (its grid's cells and team table) and the /stats.json document of the same Stats frame.

    The grid's accessible table can redraw a moment after the text above it, so a page counts once three
    reads 0.2 s apart agree."""
    docs: dict[int, dict] = {}
    deadline = time.monotonic() + timeout
    last, same = None, 0
    while time.monotonic() < deadline:
        doc = _get_json(stats_url)
        docs[doc["frame_id"]] = doc
        page = drv.execute_script(_READ_PAGE)
        same = same + 1 if page and page == last else 0
        last = page
        if same >= 2 and page["frame"] in docs and len(page["rows"]) == len(docs[page["frame"]]["players"]):
            return page, docs[page["frame"]]
        time.sleep(0.2)
    raise TimeoutError(f"the dashboard never showed a frame /stats.json had ({sorted(docs)[-3:]})")


def _check_late_dashboard(drv, demo: dict, delay_s: float, tmp_path: Path, shot: str | None) -> None:
    """Open the dashboard ``delay_s`` after the server started: every player's distance equals the
    server's /stats.json at the same Stats frame within 1 %, over the whole game."""
    time.sleep(max(0.0, demo["started"] + delay_s - time.monotonic()))
    opened = time.monotonic() - demo["started"]
    drv.get(demo["dashboard"])
    wait = WebDriverWait(drv, 90, poll_frequency=0.5)
    try:
        wait.until(lambda d: "server totals at frame" in _body(d))
    except TimeoutException:
        raise AssertionError(_body(drv)[-1500:]) from None
    page, doc = _same_frame(drv, demo["http"] + "/stats.json")
    assert "distance m" in page["head"], page["head"]
    col = page["head"].index("distance m")
    shown = {int(float(r[0])): float(r[col]) for r in page["rows"]}
    want = {p["player_id"]: p["distance_m"] for p in doc["players"]}
    assert sorted(shown) == sorted(want)
    for pid, d in want.items():
        assert shown[pid] == pytest.approx(d, rel=0.01), pid
    longest = max(p["playing_time_s"] for p in doc["players"])
    assert longest >= opened - 3.0, (longest, opened)  # the whole game, not only since the page opened
    kits = {t["team"]: t["colour"] for t in doc["teams"]}
    assert {int(r[0]): r[1] for r in page["teams"]} == kits  # team colours = the roster's kit colours
    if shot:
        drv.set_window_size(1600, 1350)  # the whole table and the team table in the picture
        time.sleep(2.0)
        save_screenshot(drv, tmp_path, shot)
        drv.set_window_size(1400, 1000)
    assert _errors(drv) == []


def test_dashboard_opened_late_shows_the_server_totals(demo, browser, tmp_path):
    _check_late_dashboard(browser, demo, 10.0, tmp_path, "dashboard.png")
    body = _body(browser)
    assert "Courtside" in body and "Game clock" in body and "Teams" in body and "Traceback" not in body
    court = [e for e in browser.find_elements(By.CSS_SELECTOR, "[data-testid='stRadio'] label") if e.text == "Court"]
    assert court, "no Court view in the view selector"
    court[0].click()
    WebDriverWait(browser, 60, poll_frequency=0.5).until(
        lambda d: d.find_elements(By.CSS_SELECTOR, ".js-plotly-plot .scatterlayer .trace"))
    time.sleep(1.5)
    save_screenshot(browser, tmp_path, "dashboard-court.png")
    assert _errors(browser) == []


@pytest.mark.slow
def test_dashboard_opened_60_s_late_shows_the_server_totals(browser, tmp_path):
    """The issue's case: a fresh dashboard opened 60 s after the server started (its own demo)."""
    proc, urls = _demo(tmp_path / "demo.log")
    try:
        _check_late_dashboard(browser, urls, 60.0, tmp_path, None)
    finally:
        stop(proc)


def _overlay_state(drv) -> tuple[str, float]:
    return drv.execute_script("return [document.body.dataset.state || '', "
                              "parseFloat(getComputedStyle(document.getElementById('root')).opacity)]")


def test_overlay_views_against_demo(demo, browser, tmp_path):
    doc = _get_json(demo["http"] + "/stats.json")
    team_of = {p["player_id"]: p for p in doc["players"]}
    browser.get(demo["http"] + "/overlay?player=1")
    wait = WebDriverWait(browser, 30, poll_frequency=0.2)
    wait.until(lambda d: _overlay_state(d) == ["live", 1.0])
    assert browser.find_element(By.ID, "num").text.startswith("#")
    float(browser.find_element(By.ID, "speed").text)
    int(browser.find_element(By.ID, "sprints").text)
    bg = browser.execute_script("return getComputedStyle(document.getElementById('who')).backgroundColor")
    rgb = tuple(int(team_of[1]["colour"][i:i + 2], 16) for i in (1, 3, 5))
    assert bg == f"rgb({rgb[0]}, {rgb[1]}, {rgb[2]})"  # the team's kit colour, as on the dashboard
    # the transparent graphics over a dark "video" backdrop in the screenshots
    browser.execute_cdp_cmd("Emulation.setDefaultBackgroundColorOverride", {"color": {"r": 40, "g": 60, "b": 40, "a": 1}})
    browser.set_window_size(1280, 360)
    time.sleep(0.6)
    assert save_screenshot(browser, tmp_path, "overlay.png").stat().st_size > 2_000
    browser.set_window_size(1920, 1080)
    for view, element in (("leaders", "board"), ("teams", "cmp")):
        browser.get(demo["http"] + f"/overlay?view={view}&units=kmh")
        wait.until(lambda d: _overlay_state(d) == ["live", 1.0])
        assert browser.find_element(By.ID, element).is_displayed()
        save_screenshot(browser, tmp_path, f"overlay-{view}.png")
    rows = browser.find_elements(By.CSS_SELECTOR, "#lines .line")
    assert len(rows) == 4 and "km/h" in rows[-1].text
    assert _errors(browser) == []


def test_overlay_shows_the_running_game_clock(demo, browser):
    """The demo's game clock (auto: the first quarter counting down) on the overlay, ticking between polls."""
    game = _get_json(demo["http"] + "/stats.json")["game_clock"]
    assert game is not None and game["label"] == "Q1" and game["running"] and game["counts_down"]
    browser.get(demo["http"] + "/overlay?view=clock")
    wait = WebDriverWait(browser, 30, poll_frequency=0.2)
    wait.until(lambda d: _overlay_state(d) == ["live", 1.0])
    assert browser.find_element(By.ID, "clock").is_displayed() and browser.find_element(By.ID, "per").text == "Q1"
    first = browser.find_element(By.ID, "time").text
    minutes, seconds = (int(v) for v in first.split(":"))
    shown = 60 * minutes + seconds
    want = _get_json(demo["http"] + "/stats.json")["game_clock"]["clock_s"]
    assert abs(shown - want) <= 2.5, (first, want)  # the page's clock is the server's (polls 0.5 s, Stats 1 s)
    wait.until(lambda d: d.find_element(By.ID, "time").text != first)  # counting down
    assert browser.execute_script("return document.body.dataset.clock") == "running"
    browser.get(demo["http"] + "/overlay?player=1&clock=0")
    wait.until(lambda d: _overlay_state(d) == ["live", 1.0])
    assert not browser.find_element(By.ID, "clock").is_displayed()
    assert _errors(browser) == []


_VIEWER_COLOURS = """
const c = window.courtside;
if (!c || !c.ready || !c.view.avatars || !c.view.avatars.labels) return null;
const out = {};
for (const [id, text] of c.view.avatars.labels.texts.entries()) out[id] = parseInt(text.split("|")[1], 10);
return out;
"""


def test_team_colours_match_across_viewers_overlay_and_dashboard(demo, browser):
    """Each player's colour in the 3D viewer (its label's kit bar), the top view and /stats.json (the colour the
    dashboard's team table and the overlay's lower thirds draw, asserted in the tests above) is one."""
    doc = _get_json(demo["http"] + "/stats.json")
    want = {p["player_id"]: int(p["colour"][1:], 16) for p in doc["players"]}
    assert len(set(want.values())) >= 2, want  # two teams, two kits
    browser.get(demo["http"] + "/")
    got = WebDriverWait(browser, 90, poll_frequency=0.5).until(
        lambda d: (c := d.execute_script(_VIEWER_COLOURS)) and len(c) >= len(want) and c)
    assert {int(k): v for k, v in got.items() if int(k) in want} == want
    browser.get(demo["http"] + "/top")
    top = WebDriverWait(browser, 30, poll_frequency=0.3).until(lambda d: d.execute_script(
        "return Object.keys(hello.roster).length ? Object.fromEntries(Object.entries(hello.roster)"
        ".map(([k, p]) => [k, p.kit])) : null"))
    assert {int(k): v for k, v in top.items() if int(k) in want} == want
    assert [e for e in _errors(browser) if "favicon.ico" not in e["message"]] == []  # /top links no icon


def _serve(port: int, log: Path) -> subprocess.Popen:
    with open(log, "ab") as out:
        proc = subprocess.Popen([sys.executable, "-m", "perception.cli", "serve", "--source", "sim", "--sim-backend",
                                 "walkers", "--port", str(port), "--units", "mps"], stdout=out, stderr=subprocess.STDOUT)
    _wait_http(f"http://127.0.0.1:{port}/healthz", 60)
    return proc


def test_overlay_fades_out_within_2_s_of_the_server_stopping_and_back_in(browser, tmp_path):
    port = _free_port()
    proc = _serve(port, tmp_path / "serve.log")
    try:
        browser.get(f"http://127.0.0.1:{port}/overlay?player=1")
        wait = WebDriverWait(browser, 30, poll_frequency=0.1)
        wait.until(lambda d: _overlay_state(d) == ["live", 1.0])
        assert browser.find_element(By.CSS_SELECTOR, ".u").text == "m/s"  # the server's --units, no ?units=
        t0 = time.monotonic()
        proc.terminate()  # the server stops (SIGTERM: it closes its listener and connections, then exits)
        WebDriverWait(browser, 5, poll_frequency=0.05).until(lambda d: _overlay_state(d)[1] <= 0.01)
        faded = time.monotonic() - t0
        stop(proc)
        print(f"overlay faded out {faded:.2f} s after the server stopped")
        assert faded <= 2.0, faded
        assert _overlay_state(browser)[0] == "down"
        assert "retrying" not in _body(browser)  # no debug text on air
        proc = _serve(port, tmp_path / "serve.log")
        wait.until(lambda d: _overlay_state(d) == ["live", 1.0])  # back when the data returns
    finally:
        stop(proc)
