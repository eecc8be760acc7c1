"""The regions chapter run in a real JupyterLab, and its region slicer moved in Chromium.

The unit tests drive RegionSlicer from Python and the HTML book shows only its static
PNG; neither shows that the widget renders in JupyterLab and redraws when a reader
moves it. Here the chapter, at its CI sizes, runs in a JupyterLab server through the
Run menu, and the test moves the η slider and an axis dropdown and requires a new
image each time, with no widget error and no traceback on the page.
"""

import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

import pytest

from attainment_lite.booktools import chapters

from conftest import ROOT

REGIONS = ROOT / "book" / "regions.md"
SCREENSHOT = ROOT / "_build" / "screenshots" / "jupyterlab_regions.png"
CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
JUPYTER = Path(sys.executable).with_name("jupyter")  # this environment's, as build_book finds jupyter-book

SERVER_START_S = 60
RUN_ALL_S = 420  # the chapter takes about a minute under papermill; a loaded machine is slower
REDRAW_S = 10
IDLE_S = 60

#: JupyterLab's settings for the test: every cell attached to the page (the default windowing
#: leaves cells out of view unrendered) and no news or update checks (they would reach the network).
LAB_SETTINGS = {
    "@jupyterlab/notebook-extension/tracker.jupyterlab-settings": '{"windowingMode": "none"}',
    "@jupyterlab/apputils-extension/notification.jupyterlab-settings":
        '{"fetchNews": "false", "checkForUpdates": false}',
}

_KERNEL_IDLE = "() => document.querySelector('.jp-Notebook-ExecutionIndicator')?.dataset.status === 'idle'"
#: The indicator reads idle before a kernel is attached too ("No Kernel"): Run All would then ask for one.
_KERNEL_READY = """() => {
  const name = document.querySelector('.jp-KernelName')?.innerText.trim();
  return !!name && name !== 'No Kernel'
    && document.querySelector('.jp-Notebook-ExecutionIndicator')?.dataset.status === 'idle';
}"""

#: 'error' once a cell shows a traceback or a dialog opens (JupyterLab asking for a kernel, say),
#: 'done' once every non-empty code cell has run and the kernel is idle.
_RUN_STATE = """() => {
  if (document.querySelector('.jp-Dialog')) return 'error';
  const stderr = '.jp-OutputArea-output[data-mime-type="application/vnd.jupyter.stderr"]';
  if ([...document.querySelectorAll(stderr)].some(out => out.innerText.includes('Traceback'))) return 'error';
  const prompts = [...document.querySelectorAll('.jp-Notebook .jp-CodeCell')]
    .filter(cell => (cell.querySelector('.cm-content')?.innerText ?? '').trim() !== '')
    .map(cell => cell.querySelector('.jp-InputPrompt').innerText.trim());
  const idle = document.querySelector('.jp-Notebook-ExecutionIndicator')?.dataset.status === 'idle';
  return prompts.length > 0 && prompts.every(p => /^\\[\\d+\\]:$/.test(p)) && idle ? 'done' : false;
}"""

#: What must never be on the page: a widget that failed to render, an open dialog, a cell's traceback.
_PAGE_PROBLEMS = """() => {
  const problems = [];
  if (document.body.innerText.includes('Error displaying widget')) {
    problems.push('"Error displaying widget" is on the page');
  }
  // ipywidgets' stand-in for a view that failed to render ("Click to show javascript error.")
  for (const err of document.querySelectorAll('.jupyter-widgets-error-widget')) {
    problems.push('a widget failed to render: ' + err.innerText.replace(/\\s+/g, ' ').slice(0, 500));
  }
  const dialog = document.querySelector('.jp-Dialog');
  if (dialog) problems.push('JupyterLab shows a dialog: ' + dialog.innerText.replace(/\\s+/g, ' '));
  const stderr = '.jp-OutputArea-output[data-mime-type="application/vnd.jupyter.stderr"]';
  for (const out of document.querySelectorAll(stderr)) {
    if (out.innerText.includes('Traceback')) problems.push('a cell shows a traceback:\\n' + out.innerText.slice(-1500));
  }
  return problems;
}"""


def write_ci_notebook(directory):
    """Write the regions chapter as ``regions.ipynb`` with its CI sizes injected, as execute_chapter runs it."""
    import nbformat
    import papermill

    nb = chapters.read_chapter(REGIONS)
    source, target = directory / "regions.source.ipynb", directory / "regions.ipynb"
    nbformat.write(nb, str(source))
    # execute_chapter's papermill call, stopped before executing: the parameters cell and the injected one.
    papermill.execute_notebook(str(source), str(target), parameters=chapters.ci_parameters(nb),
                               kernel_name=nb.metadata["kernelspec"]["name"], prepare_only=True,
                               progress_bar=False, log_output=False)
    source.unlink()
    written = nbformat.read(str(target), as_version=4)
    assert written.metadata["kernelspec"]["name"] == "python3", "the notebook has no python3 kernel metadata"
    injected = [c for c in written.cells if "injected-parameters" in c.metadata.get("tags", [])]
    assert injected and "resolution = 30" in injected[0].source, "the CI sizes were not injected"
    return target


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class LabServer:
    """A JupyterLab subprocess serving ``root``; its kernels start in ``kernel_dir``."""

    def __init__(self, root, kernel_dir, workdir):
        self.port, self.token = _free_port(), secrets.token_hex(16)
        self.url = f"http://127.0.0.1:{self.port}"
        self.log = workdir / "jupyterlab.log"
        settings = workdir / "lab-settings"
        for name, text in LAB_SETTINGS.items():
            (settings / name).parent.mkdir(parents=True, exist_ok=True)
            (settings / name).write_text(text)
        cmd = [
            str(JUPYTER), "lab", "--no-browser", "--ip=127.0.0.1", f"--port={self.port}",
            f"--IdentityProvider.token={self.token}", f"--ServerApp.root_dir={root}",
            # The chapter runs from its own folder, as execute_chapter runs it.
            f"--MappingKernelManager.root_dir={kernel_dir}",
            "--LabApp.news_url=None", "--LabApp.check_for_updates_class=jupyterlab.NeverCheckForUpdate",
            f"--LabApp.user_settings_dir={settings}", f"--LabApp.workspaces_dir={workdir / 'workspaces'}",
        ]
        if os.geteuid() == 0:
            cmd.append("--allow-root")
        # Nothing read from or written to the user's Jupyter folders.
        env = {**os.environ, "JUPYTER_RUNTIME_DIR": str(workdir / "runtime"),
               "JUPYTER_CONFIG_DIR": str(workdir / "config")}
        self._log_fh = open(self.log, "w")
        # Its own session, so that teardown can end the server and the kernels it started together.
        self.proc = subprocess.Popen(cmd, stdout=self._log_fh, stderr=subprocess.STDOUT, env=env,
                                     start_new_session=True)

    def wait_ready(self, timeout_s=SERVER_START_S):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise AssertionError(f"JupyterLab exited with {self.proc.returncode} before answering:\n{self.tail()}")
            try:
                with urllib.request.urlopen(f"{self.url}/api/status?token={self.token}", timeout=5) as r:
                    if r.status == 200:
                        return
            except (urllib.error.URLError, ConnectionError, TimeoutError):
                pass
            time.sleep(0.5)
        raise AssertionError(f"JupyterLab did not answer /api/status within {timeout_s} s:\n{self.tail()}")

    def tail(self, lines=40) -> str:
        self._log_fh.flush()
        text = self.log.read_text(errors="replace").splitlines()
        return "--- JupyterLab log (tail) ---\n" + "\n".join(text[-lines:])

    def stop(self):
        if self.proc.poll() is None:
            self.proc.terminate()  # the server shuts its kernels down on SIGTERM
            try:
                self.proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait(timeout=10)
        self._log_fh.close()


@pytest.fixture
def lab(tmp_path):
    """JupyterLab serving a temporary folder that holds the chapter at its CI sizes."""
    root = tmp_path / "lab"
    root.mkdir()
    write_ci_notebook(root)
    server = LabServer(root, REGIONS.parent.resolve(), tmp_path)
    try:
        server.wait_ready()
        yield server
    finally:
        server.stop()


@pytest.mark.book
@pytest.mark.timeout(600)
def test_region_slicer_redraws_in_jupyterlab(lab):
    from playwright.sync_api import TimeoutError as PlaywrightTimeout
    from playwright.sync_api import expect, sync_playwright

    SCREENSHOT.parent.mkdir(parents=True, exist_ok=True)
    with sync_playwright() as pw:
        browser = pw.chromium.launch(
            executable_path=CHROMIUM,
            args=["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking"],
        )
        page = browser.new_page(viewport={"width": 1400, "height": 1000})
        js_errors = []
        page.on("pageerror", lambda exc: js_errors.append(f"JS error: {exc}"))
        page.on("console", lambda msg: msg.type == "error" and js_errors.append(f"console error: {msg.text}"))

        def context():
            js = "\n".join(e[:500] for e in js_errors[-5:])
            return f"\n{js}\n{lab.tail()}" if js else f"\n{lab.tail()}"

        def check_page(when):
            problems = page.evaluate(_PAGE_PROBLEMS)
            assert not problems, f"{when}: " + "\n".join(problems) + context()

        def wait_idle(when):
            try:
                page.wait_for_function(_KERNEL_IDLE, timeout=IDLE_S * 1000)
            except PlaywrightTimeout:
                raise AssertionError(f"the kernel did not go idle {when}" + context()) from None

        slicer = page.locator(".jp-OutputArea-output .widget-vbox:has(> img.widget-image)")
        image = slicer.locator(":scope > img.widget-image")
        slicer_cell = page.locator(".jp-CodeCell").filter(has_text="RegionSlicer(model")

        def image_src(when):
            """The slice's image URL, once the browser has decoded it."""
            try:
                page.wait_for_function("img => img.complete && img.naturalWidth > 0", arg=image.element_handle(),
                                       timeout=REDRAW_S * 1000)
            except PlaywrightTimeout:
                raise AssertionError(f"the slicer's image did not load {when}" + context()) from None
            return image.get_attribute("src")

        def wait_new_image(old_src, what):
            try:
                page.wait_for_function("([img, old]) => img.src !== old", arg=[image.element_handle(), old_src],
                                       timeout=REDRAW_S * 1000)
            except PlaywrightTimeout:
                raise AssertionError(f"the image did not change within {REDRAW_S} s after {what}"
                                     + context()) from None
            wait_idle(f"after {what}")
            check_page(f"after {what}")
            return image_src(f"after {what}")

        try:
            page.goto(f"{lab.url}/lab/tree/regions.ipynb?token={lab.token}")
            try:
                page.wait_for_selector(".jp-Notebook .jp-CodeCell", timeout=SERVER_START_S * 1000)
                page.wait_for_function(_KERNEL_READY, timeout=SERVER_START_S * 1000)
            except PlaywrightTimeout:
                raise AssertionError("JupyterLab did not open regions.ipynb with an idle kernel" + context()) from None

            page.locator(".lm-MenuBar-itemLabel", has_text="Run").first.click()
            page.get_by_role("menuitem", name="Run All Cells", exact=True).click()
            started = time.monotonic()
            try:
                state = page.wait_for_function(_RUN_STATE, timeout=RUN_ALL_S * 1000, polling=1000).json_value()
            except PlaywrightTimeout:
                raise AssertionError(f"the chapter did not finish running within {RUN_ALL_S} s" + context()) from None
            ran_s = time.monotonic() - started
            print(f"the chapter ran in JupyterLab in {ran_s:.0f} s")
            check_page(f"after Run All Cells ({ran_s:.0f} s)")
            assert state == "done", f"the chapter stopped with an error{context()}"

            if slicer.count() != 1:
                shown = slicer_cell.locator(".jp-OutputArea").all_inner_texts()
                raise AssertionError(f"expected one region slicer in the chapter's outputs, found {slicer.count()}; "
                                     f"the slicer's cell shows {shown}" + context())
            slicer.scroll_into_view_if_needed()
            src = image_src("after Run All Cells")
            assert src.startswith(("blob:", "data:")), f"the slicer's image has no blob or data URL: {src[:80]!r}"

            eta = slicer.locator(".widget-hslider").filter(has=page.locator(":scope > .widget-label", has_text="η"))
            assert eta.count() == 1, "the slicer has no η slider"
            before = eta.locator(".widget-readout").inner_text()
            eta.locator(".noUi-handle").focus()
            page.keyboard.press("ArrowRight")
            try:
                expect(eta.locator(".widget-readout")).not_to_have_text(before, timeout=REDRAW_S * 1000)
            except AssertionError:
                raise AssertionError(f"the η slider did not move on ArrowRight (its readout stayed {before})"
                                     + context()) from None
            after = eta.locator(".widget-readout").inner_text()
            src = wait_new_image(src, f"moving the η slider from {before} to {after}")

            x_axis = slicer.locator(".widget-dropdown").filter(
                has=page.locator(":scope > .widget-label", has_text="x axis"))
            assert x_axis.count() == 1, "the slicer has no 'x axis' dropdown"
            x_axis.locator("select").select_option("kd")
            src = wait_new_image(src, "choosing kd as the x axis (angle_deg before)")
            hidden = slicer.locator(".widget-vbox .widget-label").all_inner_texts()
            assert "angle_deg" in hidden and "kd" not in hidden, (
                f"with x = kd and y = kp the hidden controls should include angle_deg and not kd; they are {hidden}")
            check_page("at the end")
        finally:
            try:  # the slicer, or where it should be
                (slicer if slicer.count() == 1 else slicer_cell.first).scroll_into_view_if_needed(timeout=2000)
            except Exception:  # no such cell: the screenshot shows wherever the page is
                pass
            page.screenshot(path=str(SCREENSHOT))
            browser.close()
