"""The report in a real browser: headless Chromium driven over the DevTools protocol.

No extra Python package: Chromium is started with ``--remote-debugging-pipe`` and spoken to
over file descriptors 3 (commands in) and 4 (replies out), NUL-separated JSON messages.

Checks, on the committed default report (``tests/test_report.py`` checks that it is current)
and on a report of a scenario with a hostile name:

* the page loads from ``file://`` and renders: the screenshot is not blank (pixel variance);
* every ``<img>`` decoded (``decode()`` resolves, ``complete`` and ``naturalWidth > 0``) and
  is laid out at a visible size; a screenshot of the top of every section is not blank;
* no request left the machine: every request the page made (recorded with ``Network``
  events) is ``file:`` or ``data:``; this is checked with the report's Content-Security-Policy
  removed, so that the CSP cannot hide a stray reference;
* no JavaScript ran: no dialog opened, no exception, and the hostile scenario name is shown
  as text in the header.
"""

from __future__ import annotations

import base64
import io
import json
import os
import re
import select
import shutil
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[1]
REPORT = ROOT / "reports" / "kramer1967.html"
CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--disable-extensions", "--disable-dev-shm-usage", "--hide-scrollbars",
         "--mute-audio", "--remote-debugging-pipe"]

pytestmark = [pytest.mark.browser, pytest.mark.slow]


class Browser:
    """Minimal DevTools-protocol client over ``--remote-debugging-pipe``."""

    def __init__(self, timeout_s: float = 60.0) -> None:
        if not Path(CHROMIUM).exists():
            pytest.fail(f"chromium not found at {CHROMIUM} (.ci/run installs it)")
        self.timeout_s = timeout_s
        self.profile = tempfile.mkdtemp(prefix="shakerctl-chromium-")
        cmd_r, self._cmd_w = os.pipe()  # we write commands, chromium reads fd 3
        self._out_r, out_w = os.pipe()  # chromium writes fd 4, we read

        def child_fds() -> None:  # runs in the child: fd 3 = commands, fd 4 = replies
            a, b = os.dup(cmd_r), os.dup(out_w)  # above 4, so that dup2 cannot clobber
            os.dup2(a, 3)
            os.dup2(b, 4)

        self.proc = subprocess.Popen(
            [CHROMIUM, *FLAGS, f"--user-data-dir={self.profile}", "about:blank"],
            pass_fds=(3, 4), preexec_fn=child_fds,
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        os.close(cmd_r)
        os.close(out_w)
        self._buf = b""
        self._next_id = 0
        self.events: list[dict[str, Any]] = []
        self.session: str | None = None

    def _read_message(self, deadline: float) -> dict[str, Any]:
        while b"\0" not in self._buf:
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError("no reply from chromium")
            ready, _, _ = select.select([self._out_r], [], [], left)
            if ready:
                chunk = os.read(self._out_r, 1 << 20)
                if not chunk:
                    raise RuntimeError("chromium closed the DevTools pipe")
                self._buf += chunk
        raw, self._buf = self._buf.split(b"\0", 1)
        msg: dict[str, Any] = json.loads(raw)
        return msg

    def send(self, method: str, params: dict[str, Any] | None = None,
             session: bool = True) -> dict[str, Any]:
        self._next_id += 1
        msg: dict[str, Any] = {"id": self._next_id, "method": method, "params": params or {}}
        if session and self.session is not None:
            msg["sessionId"] = self.session
        os.write(self._cmd_w, json.dumps(msg).encode() + b"\0")
        deadline = time.monotonic() + self.timeout_s
        while True:
            reply = self._read_message(deadline)
            if reply.get("id") == self._next_id:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                result: dict[str, Any] = reply.get("result", {})
                return result
            if "method" in reply:
                self.events.append(reply)

    def wait_event(self, method: str) -> dict[str, Any]:
        for ev in self.events:
            if ev["method"] == method:
                return ev
        deadline = time.monotonic() + self.timeout_s
        while True:
            ev = self._read_message(deadline)
            if "method" in ev:
                self.events.append(ev)
                if ev["method"] == method:
                    return ev

    def open_page(self, width: int = 1280, height: int = 900) -> None:
        targets = self.send("Target.getTargets", session=False)["targetInfos"]
        page = next(t for t in targets if t["type"] == "page")
        self.session = self.send("Target.attachToTarget",
                                 {"targetId": page["targetId"], "flatten": True},
                                 session=False)["sessionId"]
        for domain in ("Page", "Network", "Runtime", "Log"):
            self.send(f"{domain}.enable")
        self.send("Emulation.setDeviceMetricsOverride",
                  {"width": width, "height": height, "deviceScaleFactor": 1, "mobile": False})

    def navigate(self, url: str) -> None:
        self.events.clear()
        self.send("Page.navigate", {"url": url})
        self.wait_event("Page.loadEventFired")

    def evaluate(self, expression: str) -> Any:
        r = self.send("Runtime.evaluate", {"expression": expression, "returnByValue": True,
                                           "awaitPromise": True})
        if "exceptionDetails" in r:
            raise RuntimeError(f"evaluation failed: {r['exceptionDetails']}")
        return r["result"].get("value")

    def screenshot(self, clip: dict[str, float] | None = None) -> bytes:
        params: dict[str, Any] = {"format": "png"}
        if clip is not None:
            params.update(clip=clip, captureBeyondViewport=True)
        r = self.send("Page.captureScreenshot", params)
        return base64.b64decode(r["data"])

    def close(self) -> None:
        try:
            self.send("Browser.close", session=False)
        except Exception:
            pass
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        for fd in (self._cmd_w, self._out_r):
            try:
                os.close(fd)
            except OSError:
                pass
        shutil.rmtree(self.profile, ignore_errors=True)


@pytest.fixture(scope="module")
def browser() -> Any:
    b = Browser()
    try:
        b.open_page()
        yield b
    finally:
        b.close()


def _without_csp(html: str) -> str:
    out, n = re.subn(r'<meta http-equiv="Content-Security-Policy"[^>]*>', "", html)
    assert n == 1, "the report should carry exactly one CSP meta tag"
    return out


def _pixel_stats(png: bytes) -> tuple[float, int]:
    from PIL import Image, ImageStat

    img = Image.open(io.BytesIO(png)).convert("L")
    stat = ImageStat.Stat(img)
    return float(stat.var[0]), sum(1 for count in img.histogram() if count)


IMAGES_JS = """(() => {
  const imgs = Array.from(document.images);
  return imgs.map(i => ({ok: i.complete && i.naturalWidth > 0 && i.naturalHeight > 0,
                         w: i.naturalWidth, h: i.naturalHeight, alt: i.alt,
                         section: (i.closest('section.report') || {}).id || '',
                         scheme: i.src.split(':')[0]}));
})()"""

DECODE_JS = """Promise.all(Array.from(document.images).map(
  i => i.decode().then(() => true, () => false)))"""


def _load(browser: Browser, path: Path) -> None:
    browser.navigate(path.resolve().as_uri())
    # every image decoded (decode() rejects for a broken image)
    decoded = browser.evaluate(DECODE_JS)
    assert decoded and all(decoded), f"some images failed to decode: {decoded}"


def _requests(browser: Browser) -> list[str]:
    return [ev["params"]["request"]["url"] for ev in browser.events
            if ev["method"] == "Network.requestWillBeSent"]


def test_default_report_renders_offline(browser: Browser, tmp_path: Path) -> None:
    assert REPORT.is_file(), "reports/kramer1967.html is not committed"
    page = tmp_path / "report_nocsp.html"
    page.write_text(_without_csp(REPORT.read_text(encoding="utf-8")), encoding="utf-8")
    _load(browser, page)

    images = browser.evaluate(IMAGES_JS)
    assert len(images) >= 3
    broken = [i for i in images if not i["ok"]]
    assert not broken, f"broken images: {broken}"
    assert {i["scheme"] for i in images} == {"data"}
    assert "models" in {i["section"] for i in images}

    urls = _requests(browser)
    assert urls, "the network log recorded nothing (is Network enabled?)"
    outside = [u for u in urls if not u.startswith(("file:", "data:"))]
    assert not outside, f"requests left the machine: {outside}"

    assert not [e for e in browser.events if e["method"] in (
        "Runtime.exceptionThrown", "Page.javascriptDialogOpening")]
    sections = browser.evaluate(
        "Array.from(document.querySelectorAll('section.report')).map(s => s.id)")
    assert {"models", "sweeps", "thesis", "measured", "diagnosis", "schedule"} <= set(sections)
    height = browser.evaluate("document.documentElement.scrollHeight")
    assert height > 2000

    png = browser.screenshot()
    var, colours = _pixel_stats(png)
    assert var > 100.0 and colours > 16, f"screenshot looks blank: var={var}, {colours} levels"
    (tmp_path / "screenshot.png").write_bytes(png)

    # every figure is laid out at a visible size
    sizes = browser.evaluate("Array.from(document.images).map(i => "
                             "[i.getBoundingClientRect().width, i.getBoundingClientRect().height])")
    assert all(w > 100 and h > 100 for w, h in sizes), sizes
    # every section renders something: a screenshot of its top is not blank
    rects = browser.evaluate("""Array.from(document.querySelectorAll('section.report')).map(s => {
        const r = s.getBoundingClientRect();
        return [s.id, r.left + window.scrollX, r.top + window.scrollY, r.width, r.height]; })""")
    for sid, x, y, w, h in rects:
        shot = browser.screenshot(clip={"x": x, "y": y, "width": w, "height": min(h, 900.0),
                                        "scale": 1})
        var, colours = _pixel_stats(shot)
        assert var > 50.0 and colours > 8, f"section {sid} looks blank ({var}, {colours})"


def test_hostile_scenario_name_is_text(browser: Browser, tmp_path: Path) -> None:
    from shakerctl.report import build_report

    src = (ROOT / "scenarios" / "kramer1967.toml").read_text(encoding="utf-8")
    name = "<script>alert(1)</script>"
    text = re.sub(r'^name = ".*"$', f'name = "{name}"', src, count=1, flags=re.M)
    text = re.sub(r'^notes = ".*"$', 'notes = "<img src=x onerror=alert(2)>"', text,
                  count=1, flags=re.M)
    data_dir = (ROOT / "scenarios" / "data").as_posix()
    text = text.replace('"data/', f'"{data_dir}/')
    scn = tmp_path / "hostile.toml"
    scn.write_text(text, encoding="utf-8")
    out = tmp_path / "hostile.html"
    build_report(scn, out_path=out, sections=["models"])
    page = tmp_path / "hostile_nocsp.html"
    page.write_text(_without_csp(out.read_text(encoding="utf-8")), encoding="utf-8")
    _load(browser, page)
    assert browser.evaluate("document.getElementById('scenario-name').textContent") == name
    assert browser.evaluate("document.scripts.length") == 0
    assert browser.evaluate("document.querySelectorAll('img[src=\"x\"]').length") == 0
    assert not [e for e in browser.events if e["method"] == "Page.javascriptDialogOpening"]
    outside = [u for u in _requests(browser) if not u.startswith(("file:", "data:"))]
    assert not outside, f"requests left the machine: {outside}"
    var, _ = _pixel_stats(browser.screenshot())
    assert var > 100.0
