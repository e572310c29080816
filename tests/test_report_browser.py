"""The HTML reports in a real browser: Chromium from the distribution, driven by Selenium.

Each page loads without a message in the browser's console, draws its SVG, and hovering shows
numbers equal to the netCDF's: a map cell's every variable, a task sample's residual capacity.
Skipped, saying what is missing, without selenium (the ``report`` extra) or without chromium and
chromedriver on the PATH (``apt-get install chromium chromium-driver``; .ci/run installs both).
"""

from __future__ import annotations

import argparse
import math
import shutil

import numpy as np
import pytest

pytest.importorskip("selenium", reason='the browser tests need selenium: pip install -e ".[report]"')
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
CHROMEDRIVER = shutil.which("chromedriver")
if CHROMIUM is None or CHROMEDRIVER is None:
    pytest.skip("the browser tests need chromium and chromedriver on the PATH (Debian: apt-get "
                "install chromium chromium-driver; .ci/run installs them)", allow_module_level=True)

from selenium import webdriver  # noqa: E402
from selenium.webdriver.chrome.service import Service  # noqa: E402
from selenium.webdriver.common.action_chains import ActionChains  # noqa: E402
from selenium.webdriver.common.by import By  # noqa: E402
from selenium.webdriver.support.ui import WebDriverWait  # noqa: E402

from limbsim.studies.maps import study as maps  # noqa: E402
from limbsim.cli import report as cli_report  # noqa: E402
from limbsim.cli import task as cli_task  # noqa: E402

WAIT_S = 20  # s: the longest a page may take to draw on a loaded two-core machine
TEXT_RTOL = 5e-6  # the tooltip's text rounds to 6 significant digits; data-value is exact
HOLDS = ("kind,label,duration_s,shoulder_deg,elbow_deg,wrist_deg,load_N\n"
         "hold,carry,60,0,90,0,80\nrest,pause,30,,,,\nhold,lift,60,10,70,0,60\n")
MYOARM_HOLDS = ("kind,duration_s,shoulder_elv_r_deg,elbow_flexion_r_deg,load_N\n"
                "hold,40,60,60,10\nrest,20,,,\nhold,40,60,60,10\n")
# Every number the tooltip shows: [data-var, data-label or null, data-value, its text]
SHOWN = """return Array.from(document.querySelectorAll('#tooltip td.num')).map(function (td) {
  return [td.getAttribute('data-var'), td.getAttribute('data-label'),
          td.getAttribute('data-value'), td.textContent]; });"""


def _cli(*argv: str) -> int:
    parser = argparse.ArgumentParser(prog="limbsim")
    sub = parser.add_subparsers(dest="command")
    cli_task.add_parser(sub)
    cli_report.add_parser(sub)
    args = parser.parse_args(list(argv))
    return args.func(args)


@pytest.fixture(scope="module")
def browser():
    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                "--window-size=1280,1000"):
        options.add_argument(arg)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(options=options, service=Service(CHROMEDRIVER))
    try:
        yield driver
    finally:
        driver.quit()


def _open(driver, path, kind: str) -> list[dict]:
    """Load the page, wait until its script has drawn, and return the console's messages."""
    driver.get(path.as_uri())
    WebDriverWait(driver, WAIT_S).until(
        lambda d: d.find_element(By.TAG_NAME, "body").get_attribute("data-drawn") == kind)
    return driver.get_log("browser")


def _as_float(text: str) -> float:
    return math.nan if text == "null" else float(text)


def _same(a: float, b: float) -> bool:
    return (math.isnan(a) and math.isnan(b)) or a == b


@pytest.fixture(scope="module", params=["strength", "effort"])
def map_page(request, tmp_path_factory):
    folder = tmp_path_factory.mktemp(request.param)
    extent = dict(x_m=(0.0, 0.4), z_m=(0.1, 0.6), workers=1, progress=False)
    ds = (maps.strength_map(0.1, **extent) if request.param == "strength"
          else maps.effort_map(19.6, 0.1, **extent))
    nc = maps.write_map(ds, folder / f"{request.param}.nc")
    assert _cli("report", str(nc)) == 0
    return folder / f"{request.param}.html", maps.read_map(nc)  # the numbers as read back


def test_a_console_error_is_seen(browser, tmp_path):
    """The check below can fail: a page whose script throws leaves a SEVERE message."""
    page = tmp_path / "broken.html"
    page.write_text("<!DOCTYPE html><html><body><script>throw new Error('on purpose');"
                    "</script></body></html>", encoding="utf-8")
    browser.get(page.as_uri())
    assert any(m["level"] == "SEVERE" and "on purpose" in m["message"]
               for m in browser.get_log("browser"))


def test_the_map_page_loads_without_console_messages_and_draws_every_cell(browser, map_page):
    page, ds = map_page
    assert _open(browser, page, "map") == []
    svg = browser.find_element(By.ID, "map-svg")
    assert svg.size["width"] > 100 and svg.size["height"] > 100
    cells = browser.find_elements(By.CSS_SELECTOR, "#map-svg rect.cell")
    assert len(cells) == ds.sizes["x"] * ds.sizes["z"]
    assert cells[0].size["width"] > 0 and cells[0].size["height"] > 0


def test_hovering_a_map_cell_shows_its_numbers_equal_to_the_netcdfs(browser, map_page):
    page, ds = map_page
    _open(browser, page, "map")
    held = np.argwhere(ds["status"].transpose("z", "x").values == 0)
    assert len(held) >= 2
    for iz, ix in (held[0], held[len(held) // 2]):
        rect = browser.find_element(By.CSS_SELECTOR, f'rect.cell[data-iz="{iz}"][data-ix="{ix}"]')
        ActionChains(browser).move_to_element(rect).perform()
        tip = browser.find_element(By.ID, "tooltip")
        WebDriverWait(browser, WAIT_S).until(
            lambda d, iz=iz, ix=ix: tip.is_displayed() and tip.get_attribute("data-iz") == str(iz)
            and tip.get_attribute("data-ix") == str(ix))
        shown = browser.execute_script(SHOWN)
        cell = ds.isel(z=int(iz), x=int(ix))
        expected = {("x", None): float(cell["x"]), ("z", None): float(cell["z"])}
        for name, da in cell.data_vars.items():
            if da.ndim == 0:
                expected[(name, None)] = float(da)
            else:
                (dim,) = da.dims
                for label, v in zip(ds[dim].values, da.values):
                    expected[(name, str(label))] = float(v)
        got = {(var, label): _as_float(value) for var, label, value, _ in shown}
        assert got.keys() == expected.keys()
        for key, value in expected.items():
            assert _same(got[key], value), (key, got[key], value)
        for var, label, value, text in shown:  # the text shows the same number, rounded
            v = _as_float(value)
            flagged = var in ds and "flag_meanings" in ds[var].attrs  # "ok (0)": its meaning
            if math.isfinite(v) and not flagged:
                assert float(text.split()[0]) == pytest.approx(v, rel=TEXT_RTOL), (var, text)
        assert "status ok (0)" in tip.text  # a flag shows its meaning


@pytest.fixture(scope="module", params=["paper arm", "myoarm"])
def task_page(request, tmp_path_factory):
    import xarray as xr  # noqa: PLC0415

    folder = tmp_path_factory.mktemp("task")
    if request.param == "myoarm":
        pytest.importorskip("myo_sim", reason='MyoSuite models need the myo extra: pip install '
                                              '-e ".[myo]" (myo-sim 0.2.3)')
        (folder / "task.csv").write_text(MYOARM_HOLDS, encoding="utf-8")
        model = ("--model", "myoarm", "--rest-multiplier", "shoulder=15")
    else:
        (folder / "task.csv").write_text(HOLDS, encoding="utf-8")
        model = ()
    nc = folder / "task.nc"
    assert _cli("task", "--holds", str(folder / "task.csv"), "--out", str(nc), *model) in (0, 2)
    assert _cli("report", str(nc)) == 0
    with xr.open_dataset(nc, engine="scipy") as ds:
        return folder / "task.html", ds.load()


def test_the_task_page_shows_the_fatigue_curve_and_its_values_on_hover(browser, task_page):
    page, ds = task_page
    assert _open(browser, page, "task") == []
    svg = browser.find_element(By.ID, "fatigue-svg")
    assert svg.size["width"] > 100 and svg.size["height"] > 100
    joints = [str(j) for j in ds["joint"].values]
    curves = browser.find_elements(By.CSS_SELECTOR, "#fatigue-svg polyline.capacity")
    assert sorted(c.get_attribute("data-joint") for c in curves) == sorted(joints)
    for curve in curves:
        assert len(curve.get_attribute("points").split()) == ds.sizes["time"]
        box = curve.rect
        assert box["width"] > 100 and box["height"] > 0  # drawn across, falling during holds
    assert len(browser.find_elements(By.CSS_SELECTOR, "#fatigue-svg rect.rest")) == 1
    overlay = browser.find_element(By.ID, "fatigue-overlay")
    ActionChains(browser).move_to_element(overlay).perform()
    tip = browser.find_element(By.ID, "tooltip")
    WebDriverWait(browser, WAIT_S).until(lambda d: tip.is_displayed())
    i = int(tip.get_attribute("data-index"))
    t = ds["time"].values
    assert abs(t[i] - t[-1] / 2) <= np.max(np.diff(t))  # the middle of the plot: mid-task
    shown = {(var, label): _as_float(value) for var, label, value, _ in
             browser.execute_script(SHOWN)}
    assert shown[("time_s", None)] == t[i]
    for k, joint in enumerate(joints):
        assert _same(shown[("residual_capacity", joint)],
                     float(ds["residual_capacity"].values[i, k]))
        assert _same(shown[("target_load_fraction", joint)],
                     float(ds["target_load_fraction"].values[i, k]))
    rows = browser.find_elements(By.CSS_SELECTOR, "#task-table tbody tr")
    assert len(rows) == ds.sizes["step"]
