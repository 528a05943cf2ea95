"""The batch HTML report (cosim.batch.report) in a real browser: headless Chromium (Debian's
`chromium` package; .ci/run installs it) driven over the DevTools protocol loads report.html,
reports no console error, and shows the distributions plot (a screenshot that is not blank).

Skipped, with the reason, when no Chromium is installed."""

import base64
import contextlib
import io
import json
import math
import shutil
import subprocess
import time

import pytest

from cosim.batch.regression import DEFAULT_RULES, Thresholds, compare
from cosim.batch.report import write_report
from cosim.batch.space import parse_variant_space
from cosim.batch.table import build_table

CHROMIUM = next((b for b in ("chromium", "chromium-browser") if shutil.which(b)), None)
pytestmark = pytest.mark.skipif(
    CHROMIUM is None,
    reason="no Chromium installed (Debian: apt-get install chromium; .ci/run installs it)",
)
SPACE = parse_variant_space({"friction": {"uniform": [0.5, 1.0]}}, "t")


def _table(values, status=None, errors=None):
    n = len(next(iter(values.values())))
    rows = []
    for i in range(n):
        r = {
            "variant": i,
            "scenario": "s",
            "status": (status or ["ok"] * n)[i],
            "error": (errors or [""] * n)[i],
            "friction": 0.5 + 0.05 * i,
        }
        r.update({k: v[i] for k, v in values.items()})
        rows.append(r)
    return build_table(rows, SPACE)


def _report(folder):
    """A report of 10 variants against a baseline, with a failed run and failed checks."""
    n = 10
    new = _table(
        {
            "a_lat_max": [1.0 + 0.2 * i for i in range(n)],
            "min_dist_vru": [3.0 - 0.2 * i for i in range(n)],
            "jerk_max": [2.0 + math.sin(i) for i in range(n)],
            "collisions": [0] * (n - 1) + [1],
        },
        status=["ok"] * (n - 1) + ["error"],
        errors=[""] * (n - 1) + ["SimulationError: SUMO did not start"],
    )
    base = _table(
        {
            "a_lat_max": [1.0] * n,
            "min_dist_vru": [3.0] * n,
            "jerk_max": [2.0] * n,
            "collisions": [0] * n,
        }
    )
    checks = compare(new, Thresholds(DEFAULT_RULES, base, "b"), ["friction"])
    folder.mkdir(parents=True)
    return write_report(
        new, checks, ["friction"], folder, title="batch t", fmt="html", baseline=base
    )


class Browser:
    """Headless Chromium and one page, over the DevTools protocol (a flat session)."""

    def __init__(self, profile):
        from websockets.sync.client import connect

        self.proc = subprocess.Popen(
            [
                CHROMIUM,
                "--headless=new",
                "--no-sandbox",  # CI runs as root
                "--disable-gpu",
                "--no-first-run",
                "--remote-debugging-port=0",
                f"--user-data-dir={profile}",
                "--window-size=1400,1000",
                "about:blank",
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
        )
        url = None
        deadline = time.monotonic() + 60
        while url is None and time.monotonic() < deadline:
            line = self.proc.stderr.readline()
            if not line and self.proc.poll() is not None:
                raise RuntimeError(f"chromium exited with {self.proc.returncode}")
            if line.startswith("DevTools listening on "):
                url = line.split(" on ", 1)[1].strip()
        assert url, "chromium did not print its DevTools address"
        self._stack = contextlib.ExitStack()
        self.ws = self._stack.enter_context(connect(url, max_size=None, open_timeout=30))
        self.n = 0
        self.events = []
        target = self.call("Target.createTarget", url="about:blank")["targetId"]
        self.session = self.call("Target.attachToTarget", targetId=target, flatten=True)[
            "sessionId"
        ]
        for domain in ("Page", "Runtime", "Log"):
            self.call(f"{domain}.enable", session=True)

    def call(self, method, session=False, **params):
        self.n += 1
        msg = {"id": self.n, "method": method, "params": params}
        if session:
            msg["sessionId"] = self.session
        self.ws.send(json.dumps(msg))
        while True:
            reply = json.loads(self.ws.recv(timeout=60))
            if reply.get("id") == self.n:
                assert "error" not in reply, reply
                return reply["result"]
            self.events.append(reply)

    def wait_for(self, method, timeout=60):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            for e in self.events:
                if e.get("method") == method:
                    return e
            try:
                self.events.append(json.loads(self.ws.recv(timeout=1)))
            except TimeoutError:
                pass
        raise AssertionError(f"no {method} within {timeout} s")

    def console_errors(self):
        out = []
        for e in self.events:
            m, p = e.get("method"), e.get("params", {})
            if m == "Runtime.consoleAPICalled" and p.get("type") in ("error", "assert"):
                out.append(" ".join(str(a.get("value", a.get("description"))) for a in p["args"]))
            elif m == "Runtime.exceptionThrown":
                out.append(p["exceptionDetails"].get("text", "exception"))
            elif m == "Log.entryAdded" and p["entry"]["level"] == "error":
                out.append(p["entry"]["text"])
        return out

    def open(self, path):
        self.call("Page.navigate", session=True, url=path.resolve().as_uri())
        self.wait_for("Page.loadEventFired")
        time.sleep(0.5)  # late console messages
        try:
            while True:
                self.events.append(json.loads(self.ws.recv(timeout=0.5)))
        except TimeoutError:
            pass

    def evaluate(self, expression):
        res = self.call("Runtime.evaluate", session=True, expression=expression, returnByValue=True)
        return res["result"]["value"]

    def screenshot(self, clip=None):
        params = {"format": "png", "captureBeyondViewport": True}
        if clip is not None:
            params["clip"] = {**clip, "scale": 1}
        data = self.call("Page.captureScreenshot", session=True, **params)["data"]
        return base64.b64decode(data)

    def close(self):
        try:
            self._stack.close()
        finally:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()


@pytest.fixture
def browser(tmp_path):
    b = Browser(tmp_path / "profile")
    yield b
    b.close()


def _ink(png: bytes) -> tuple[float, float, float]:
    """(share of pixels that are not near-white, grey-level standard deviation, share of the
    histograms' blue (matplotlib's tab:blue at alpha 0.7)) of a PNG."""
    import numpy as np
    from PIL import Image

    rgb = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=float)
    grey = rgb.mean(axis=2)
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    blue = (b > 150) & (b - r > 60) & (b - g > 20)
    return float((grey < 230).mean()), float(grey.std()), float(blue.mean())


@pytest.mark.slow
def test_batch_report_renders_in_chromium_with_its_plots(tmp_path, browser):
    report = _report(tmp_path / "batch")
    browser.open(report)
    assert browser.console_errors() == []
    assert browser.evaluate("document.title") == "batch t"
    imgs = browser.evaluate(
        "[...document.images].map(i => ({src: i.getAttribute('src'), ok: i.complete && "
        "i.naturalWidth > 0, w: i.naturalWidth, h: i.naturalHeight, "
        "r: (b => ({x: b.x + scrollX, y: b.y + scrollY, width: b.width, height: b.height}))"
        "(i.getBoundingClientRect())}))"
    )
    assert [i["src"] for i in imgs] == ["distributions.png"]
    assert imgs[0]["ok"] and imgs[0]["w"] > 300 and imgs[0]["h"] > 200
    tables = browser.evaluate("document.querySelectorAll('table').length")
    assert tables >= 4  # header, metrics, regressions, failed runs, worst variants
    page = browser.screenshot()
    (tmp_path / "report.png").write_bytes(page)
    plot = browser.screenshot(clip=imgs[0]["r"])
    (tmp_path / "plot.png").write_bytes(plot)
    ink, spread, blue = _ink(plot)
    # axes, labels and the blue bars of the histograms: a blank or missing image is all white
    # (ink 0, spread 0, no blue)
    assert ink > 0.02 and spread > 20.0 and blue > 0.005, (ink, spread, blue)
    assert _ink(page)[2] > 0.001  # the plot is on the page's screenshot too


@pytest.mark.slow
def test_a_broken_report_shows_as_a_console_error(tmp_path, browser):
    """The check above can fail: the same report without its plot file logs an error."""
    report = _report(tmp_path / "batch")
    (report.parent / "distributions.png").unlink()
    browser.open(report)
    errors = browser.console_errors()
    assert errors and any("ERR_FILE_NOT_FOUND" in e or "Failed to load" in e for e in errors)
