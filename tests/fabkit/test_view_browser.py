"""`fabkit view` in a real browser: headless Chromium (the system's package) driven by playwright.

Each test starts the command line's viewer on a free port, opens its page, moves the fold slider
with the mouse, reads back through the page that the state the server pushed changed, checks
that the page logged no console error, and checks screenshots at 0% and 70% by pixel statistics:
not blank, the folded sheet's warm paper visible. The static page (`--export`) is opened with
every network request refused. Skips, saying why, without viser, playwright or chromium.

Screenshots are written under pytest's tmp_path (``--basetemp DIR`` keeps them in DIR).
"""

from __future__ import annotations

import importlib.util
import json
import queue
import re
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

FABKIT = str(Path(sys.executable).with_name("fabkit"))
CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
CHROMIUM_ARGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
]
VIEWPORT = {"width": 1200, "height": 800}
SCENE = (slice(170, 740), slice(0, 850))
"""Rows and columns of a screenshot that show the 3D scene only (below the software-rendering
notice, left of the control panel, above the axes gizmo)."""
TIMEOUT_MS = 60_000

pytestmark = [
    pytest.mark.skipif(importlib.util.find_spec("viser") is None,
                       reason="the extra `view` (viser) is not installed"),
    pytest.mark.skipif(importlib.util.find_spec("playwright") is None,
                       reason="playwright is not installed (pip install playwright)"),
    pytest.mark.skipif(not Path(CHROMIUM).exists(),
                       reason="no chromium (Debian: apt-get install -y chromium; .ci/run installs it)"),
]


@pytest.fixture(scope="module")
def browser():
    from playwright.sync_api import Error, sync_playwright

    with sync_playwright() as p:
        try:
            b = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS, timeout=TIMEOUT_MS)
        except Error as err:  # a chromium that cannot start here (missing libraries ...)
            pytest.skip(f"chromium does not start: {str(err).splitlines()[0]}")
        yield b
        b.close()


class Served:
    """A running ``fabkit view`` process and its URL."""

    def __init__(self, args: list[str], cwd: Path) -> None:
        from fabkit.view.server import free_port

        self.proc = subprocess.Popen(
            [FABKIT, "view", *args, "--no-browser", "--port", str(free_port())],
            cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        )
        lines: queue.Queue[str] = queue.Queue()
        threading.Thread(target=lambda: [lines.put(x) for x in self.proc.stdout], daemon=True).start()
        deadline = time.monotonic() + 90
        self.line = ""
        while time.monotonic() < deadline and self.proc.poll() is None:
            try:
                self.line = lines.get(timeout=0.5)
            except queue.Empty:
                continue
            if "serving" in self.line:
                break
        found = re.search(r"serving (http://\S+)", self.line)
        if not found:
            self.stop()
            raise AssertionError(f"fabkit view did not start: {self.line!r} {self.proc.stderr.read()}")
        self.url = found.group(1)

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=10)


def _pixels(png: bytes) -> np.ndarray:
    import io

    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=np.int16)[SCENE]


def _paper(rgb: np.ndarray) -> float:
    """Share of pixels of the folded sheet's warm paper (red well above blue, not white)."""
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    return float(((r - b > 20) & (r > 110) & (g > 80)).mean())


def _check_picture(rgb: np.ndarray, what: str) -> None:
    grey = rgb.mean(axis=2)
    assert grey.std() > 4.0, f"{what}: the scene is blank (grey std {grey.std():.2f})"
    assert (grey < 235).mean() > 0.01, f"{what}: nothing drawn ({(grey < 235).mean():.4f} of pixels)"
    paper = _paper(rgb)
    assert paper > 0.004, f"{what}: the sheet is not visible ({paper:.4f} of pixels paper-coloured)"


def _readout(page) -> str:  # noqa: ANN001
    return page.get_by_text("state:").inner_text()


def _percent(text: str) -> float:
    return float(re.search(r"state: ([\d.]+)%", text).group(1))


def _height(text: str) -> float:
    return float(re.search(r"height ([\d.]+)", text).group(1))


def _settled_screenshot(page, path: Path, differs_from: np.ndarray | None = None):  # noqa: ANN001, ANN201
    """A screenshot once the scene is drawn (and differs from ``differs_from``), within the timeout."""
    deadline = time.monotonic() + 40
    while True:
        png = page.screenshot(path=str(path))
        rgb = _pixels(png)
        drawn = _paper(rgb) > 0.004 and (differs_from is None or np.abs(rgb - differs_from).mean() > 0.5)
        if drawn or time.monotonic() > deadline:
            return rgb
        page.wait_for_timeout(300)


def _open(browser, url: str):  # noqa: ANN001, ANN202
    page = browser.new_page(viewport=VIEWPORT)
    errors: list[str] = []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.set_default_timeout(TIMEOUT_MS)
    page.goto(url)
    return page, errors


def _drive_slider(browser, served: Served, shots: Path, name: str,  # noqa: ANN001, ANN201
                  panels: bool = False):
    """Open the viewer, screenshot at 0%, click the slider at 70% of its track, screenshot (and with
    ``panels`` switch on the thick panels and the collision check); the readouts at 0% and 70%."""
    page, errors = _open(browser, served.url)
    try:
        page.get_by_text("state:").wait_for()
        flat = _readout(page)
        rgb0 = _settled_screenshot(page, shots / f"{name}-0.png")
        track = page.locator(".mantine-Slider-track").first.bounding_box()
        page.mouse.click(track["x"] + 0.7 * track["width"], track["y"] + 0.5 * track["height"])
        page.wait_for_function(
            "t => [...document.querySelectorAll('*')].some(e => e.childElementCount === 0 && "
            "e.textContent.startsWith('state:') && e.textContent !== t)", arg=flat,
        )
        page.wait_for_timeout(300)
        folded = _readout(page)
        rgb70 = _settled_screenshot(page, shots / f"{name}-70.png", differs_from=rgb0)
        _check_picture(rgb0, f"{name} at 0%")
        _check_picture(rgb70, f"{name} at 70%")
        assert np.abs(rgb70 - rgb0).mean() > 0.5, "the picture did not change when the slider moved"
        if panels:  # the FOLD button downloads the state shown; the thick panels; the collision check
            with page.expect_download() as download:
                page.get_by_role("button", name="FOLD").click()
            saved = shots / download.value.suggested_filename
            download.value.save_as(saved)
            from fabkit.io import read

            assert abs(read(saved).final.percent - _percent(folded)) < 1e-6
            page.get_by_role("checkbox", name="thick panels").check()
            thick = _settled_screenshot(page, shots / f"{name}-70-panels.png", differs_from=rgb70)
            _check_picture(thick, f"{name} thick panels at 70%")
            assert np.abs(thick - rgb70).mean() > 0.5, "the thick panels did not appear"
            page.get_by_role("checkbox", name="collisions").check()
            page.get_by_text("first collision at").wait_for()
        assert not errors, f"console errors: {errors}"
        return flat, folded
    finally:
        page.close()


def test_miura_slider_folds_the_sheet(browser, tmp_path):
    from fabkit.io import write
    from fabkit.patterns import miura

    write(tmp_path / "miura.fold", miura(rows=4, cols=6))
    served = Served(["miura.fold", "--frames", "20"], tmp_path)
    try:
        assert "rigid model" in served.line
        flat, folded = _drive_slider(browser, served, tmp_path, "miura", panels=True)
    finally:
        served.stop()
    assert _percent(flat) == 0.0 and _height(flat) == 0.0
    assert abs(_percent(folded) - 70.0) < 2.0, folded
    assert _height(folded) > 10.0, folded  # a 4 x 6 Miura-ori of 20 mm panels rises tens of mm at 70%


def test_soft_folded_sheet_slider(browser, tmp_path):
    fold_map = {
        "boundary": [[0, 0], [160, 0], [160, 100], [0, 100]],
        "folds": [{"points": [[70, 0], [90, 50], [70, 100]], "magnitude": -110, "sharpness": 0.6}],
        "max_width": 18, "resolution": 7,
    }
    (tmp_path / "map.json").write_text(json.dumps(fold_map))
    done = subprocess.run([FABKIT, "softfold", "map.json", "-o", "soft.fold"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    served = Served(["soft.fold"], tmp_path)
    try:
        assert "frames of the file" in served.line
        flat, folded = _drive_slider(browser, served, tmp_path, "softfold")
    finally:
        served.stop()
    assert _percent(flat) == 0.0 and _height(flat) == 0.0
    assert _height(folded) > 5.0, folded


def test_static_page_plays_without_network(browser, tmp_path):
    from fabkit.io import write
    from fabkit.patterns import miura

    write(tmp_path / "miura.fold", miura(rows=3, cols=4))
    done = subprocess.run([FABKIT, "view", "miura.fold", "--percent", "80", "--export", "page.html"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    page = browser.new_page(viewport=VIEWPORT)
    errors: list[str] = []
    refused: list[str] = []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(str(e)))

    def route(r) -> None:  # noqa: ANN001
        if r.request.url.startswith(("file:", "data:", "blob:")):
            r.continue_()
        else:
            refused.append(r.request.url)
            r.abort()

    page.route("**/*", route)
    try:
        page.goto((tmp_path / "page.html").as_uri())
        rgb = _settled_screenshot(page, tmp_path / "static.png")
        _check_picture(rgb, "static page")
        page.wait_for_timeout(1500)  # it plays: the sheet moves
        later = _settled_screenshot(page, tmp_path / "static-later.png", differs_from=rgb)
        assert np.abs(later - rgb).mean() > 0.5, "the static page does not play the motion"
    finally:
        page.close()
    assert not refused, f"the static page asked the network for {refused}"
    assert not errors, f"console errors: {errors}"
