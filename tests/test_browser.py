"""The explorer as a user meets it: served by Voila, driven in headless Chromium by Playwright.

Chromium comes from Debian's package (Playwright's own browser download cannot work on the
reference machines). Where it is missing it is installed with apt-get when running as root,
as CI does; otherwise the test is skipped with the command that installs it. With CI=true it
never skips. ``make test-browser`` runs this file alone.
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

from flexarm import paths
from flexarm.files import atomic_path

CHROMIUM = "/usr/bin/chromium"
EXPLORER = paths.NOTEBOOKS / "07_explorer.ipynb"
# Flags for a closed network: no background connections, no first-run or component updates.
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]


def _install_chromium() -> str | None:
    """Return why Chromium is unavailable, or None once it is there."""
    if Path(CHROMIUM).exists():
        return None  # Debian's package; Playwright's own browser download cannot work here
    if os.geteuid() == 0 and shutil.which("apt-get"):
        env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
        subprocess.run(["apt-get", "update", "-qq"], check=True, env=env, capture_output=True)
        subprocess.run(
            ["apt-get", "install", "-y", "-qq", "chromium"], check=True, env=env, capture_output=True
        )
        return (
            None if Path(CHROMIUM).exists() else "apt-get installed chromium but /usr/bin/chromium is missing"
        )
    return "Chromium is missing: install it with `sudo apt-get install chromium` (Debian's package)"


@pytest.fixture(scope="module")
def chromium():
    why = _install_chromium()
    if why:
        if os.environ.get("CI") == "true":
            pytest.fail(why + " (CI=true: the browser test never skips)")
        pytest.skip(why)
    return CHROMIUM


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def explorer_url(chromium, tmp_path_factory):
    port = _free_port()
    voila = Path(sys.executable).with_name("voila")
    log_path = tmp_path_factory.mktemp("voila") / "voila.log"
    url = f"http://127.0.0.1:{port}/"
    with open(log_path, "wb") as log:
        server = subprocess.Popen(
            [str(voila), str(EXPLORER), "--no-browser", f"--port={port}", "--Voila.ip=127.0.0.1"],
            stdout=log,
            stderr=subprocess.STDOUT,
            cwd=paths.NOTEBOOKS,
        )
        try:
            deadline = time.monotonic() + 60
            while True:
                try:
                    urllib.request.urlopen(url, timeout=2).close()
                    break
                except OSError:
                    if server.poll() is not None or time.monotonic() > deadline:
                        raise RuntimeError(f"voila did not start: {log_path.read_text()[-2000:]}") from None
                    time.sleep(0.3)
            yield url
        finally:
            server.terminate()
            try:
                server.wait(timeout=10)
            except subprocess.TimeoutExpired:
                server.kill()
                server.wait()


def _metrics(page) -> dict[str, str]:
    return page.eval_on_selector_all(
        ".fa-metrics [data-name]", "els => Object.fromEntries(els.map(e => [e.dataset.name, e.innerText]))"
    )


#: The texts of the visible labels whose text overflows their box (drawn with an ellipsis).
_CUT_LABELS = """els => els.filter(e => e.offsetParent !== null && e.innerText.trim() !== ''
                               && e.scrollWidth > e.clientWidth + 1).map(e => e.innerText)"""
#: Per control, the lowest opacity its input, drop-down, slider track or readout is drawn with
#: (the product of the opacities from it up to the page).
_DRAWN_OPACITY = """els => els.map(el => Math.min(...Array.from(
    el.querySelectorAll("input, select, .noUi-target, .widget-readout"), e => {
        let o = 1;
        for (let n = e; n; n = n.parentElement) o *= parseFloat(getComputedStyle(n).opacity);
        return o;
    })))"""


def _plot_src(page) -> str:
    return page.locator("img.fa-plot").first.get_attribute("src")


def test_moving_the_payload_slider_changes_the_plot_and_the_numbers(explorer_url, chromium, tmp_path):
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium, args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport={"width": 1280, "height": 1000})
            page.goto(explorer_url, timeout=120_000)
            page.wait_for_selector(".fa-metrics [data-name='overshoot']", timeout=120_000)
            page.wait_for_selector("img.fa-plot", timeout=60_000)
            before_numbers, before_plot = _metrics(page), _plot_src(page)
            assert before_numbers["plant"]
            # every description in full (none cut to "torque amplitude (N ..."), and the controls
            # the PID plant does not use (the manual gains, the lab loop's) legible but dimmed
            assert page.eval_on_selector_all(".fa-explorer .widget-label, .fa-explorer .widget-label-basic",
                                             _CUT_LABELS) == []
            opacities = page.eval_on_selector_all(".fa-explorer .fa-disabled", _DRAWN_OPACITY)
            assert len(opacities) == 5 and all(0.6 <= o < 1.0 for o in opacities), opacities
            readout = page.locator(".fa-payload .widget-readout")
            readout.click()
            page.keyboard.press("Control+A")
            page.keyboard.type("80")
            page.keyboard.press("Enter")
            page.wait_for_function(
                "old => document.querySelector(\".fa-metrics [data-name='payload']\").innerText !== old",
                arg=before_numbers["payload"],
                timeout=60_000,
            )
            page.wait_for_function(
                "old => { const i = document.querySelector('img.fa-plot'); return i && i.src !== old; }",
                arg=before_plot,
                timeout=60_000,
            )
            after_numbers = _metrics(page)
            assert "80" in after_numbers["payload"]
            changed = [k for k in before_numbers if before_numbers[k] != after_numbers.get(k)]
            assert set(changed) - {"payload", "update_ms"}, f"only {changed} changed"
            shot = tmp_path / "explorer.png"
            page.locator(".fa-explorer").screenshot(path=str(shot))
            if os.environ.get("FLEXARM_SAVE_SCREENSHOT"):
                with atomic_path(paths.FIGURES / "explorer.png") as tmp:
                    shutil.copyfile(shot, tmp)
        finally:
            browser.close()
