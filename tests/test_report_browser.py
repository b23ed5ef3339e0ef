"""The report in a real browser: Debian's headless Chromium driven by Playwright.

Playwright's Python package ships its own driver; it is pointed at the system Chromium
(``/usr/bin/chromium``, which ``.ci/run`` installs), so nothing is downloaded.

Checks, on the committed default report (``tests/test_report.py`` checks that it is current)
and on a report of a scenario with a hostile name:

* the page loads from ``file://`` and renders: the screenshot is not blank (pixel variance);
* every ``<img>`` decoded (``decode()`` resolves, ``complete`` and ``naturalWidth > 0``) and
  is laid out at a visible size; a screenshot of the top of every section is not blank;
* no request left the machine: every request the page made is ``file:`` or ``data:``; this is
  checked with the report's Content-Security-Policy removed, so that the CSP cannot hide a
  stray reference;
* no JavaScript ran: no dialog opened, no exception, and the hostile scenario name is shown
  as text in the header;
* every figure is legible: within one figure no two text elements' bounding boxes overlap,
  and none runs outside the figure (a clipped label or caption); every HTML caption, table
  and preformatted block fits its box (nothing hidden behind a scroll bar or cut off).
"""

from __future__ import annotations

import base64
import html
import io
import re
import shutil
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[1]
REPORT = ROOT / "reports" / "kramer1967.html"
CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
        "--disable-component-update", "--disable-sync", "--no-first-run"]
WIDTH, HEIGHT = 1280, 900
OVERLAP_PX = 1.0  #: text boxes may touch; overlapping by more than this (both ways) fails
CLIP_PX = 0.5  #: a text box may reach this far past the figure's edge (antialiasing)

pytestmark = [pytest.mark.browser, pytest.mark.slow]


class Page:
    """A Playwright page with what it saw: requests, dialogs and script errors."""

    def __init__(self, page: Any) -> None:
        self.page = page
        self.requests: list[str] = []
        self.dialogs: list[str] = []
        self.errors: list[str] = []
        page.on("request", lambda r: self.requests.append(r.url))
        page.on("dialog", self._dialog)
        page.on("pageerror", lambda e: self.errors.append(str(e)))

    def _dialog(self, dialog: Any) -> None:
        self.dialogs.append(dialog.message)
        dialog.dismiss()

    def goto(self, url: str) -> None:
        self.requests.clear()
        self.page.goto(url, wait_until="load")

    def evaluate(self, expression: str) -> Any:
        return self.page.evaluate(expression)

    def screenshot(self, clip: dict[str, float] | None = None) -> bytes:
        if clip is None:
            shot: bytes = self.page.screenshot()
        else:
            shot = self.page.screenshot(clip=clip, full_page=True)
        return shot


@pytest.fixture(scope="module")
def browser() -> Iterator[Page]:
    from playwright.sync_api import sync_playwright  # the test extras install it

    if not Path(CHROMIUM).exists():
        pytest.fail(f"chromium not found at {CHROMIUM} (.ci/run installs it)")
    with sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        try:
            ctx = b.new_context(viewport={"width": WIDTH, "height": HEIGHT},
                                device_scale_factor=1, java_script_enabled=True)
            yield Page(ctx.new_page())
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

# Text of one SVG figure: the schematics' <text> elements, and matplotlib's text groups
# (``<g id="text_N">``, glyphs drawn as paths, the string in a leading comment).
TEXT_BOXES_JS = """(() => {
  const svg = document.querySelector('svg');
  const frame = svg.getBoundingClientRect();
  const items = Array.from(svg.querySelectorAll('text, g[id^="text_"]'))
    .filter(e => !e.parentElement.closest('text, g[id^="text_"]'));
  return {frame: [frame.left, frame.top, frame.right, frame.bottom],
          texts: items.map(e => {
            const r = e.getBoundingClientRect();
            let label = e.tagName === 'text' ? e.textContent : '';
            if (!label) {
              const c = Array.from(e.childNodes).find(n => n.nodeType === 8);
              label = c ? c.textContent.trim() : e.id;
            }
            return {label: label, box: [r.left, r.top, r.right, r.bottom]};
          }).filter(t => t.box[2] > t.box[0] && t.box[3] > t.box[1])};
})()"""

# HTML boxes whose content must not be cut off or hidden behind a scroll bar.
OVERFLOW_JS = """(() => {
  const out = [];
  const check = (sel, what) => document.querySelectorAll(sel).forEach(e => {
    if (e.scrollWidth > e.clientWidth + 1)
      out.push({what: what, text: e.textContent.trim().slice(0, 80),
                scroll: e.scrollWidth, client: e.clientWidth});
  });
  check('figcaption', 'caption');
  check('caption', 'table caption');
  check('pre', 'preformatted text');
  check('.tablewrap', 'table (columns hidden)');
  document.querySelectorAll('figure').forEach(f => {
    const img = f.querySelector('img');
    if (img && img.getBoundingClientRect().width + 1 < img.naturalWidth * 0.5)
      out.push({what: 'figure shrunk below half size', text: img.alt,
                scroll: img.naturalWidth, client: img.getBoundingClientRect().width});
  });
  return out;
})()"""


def _load(page: Page, path: Path) -> None:
    page.goto(path.resolve().as_uri())
    # every image decoded (decode() rejects for a broken image)
    decoded = page.evaluate(DECODE_JS)
    assert decoded and all(decoded), f"some images failed to decode: {decoded}"


def _figures(page: str) -> list[tuple[str, str]]:
    """(alt text, SVG source) of every figure of the report."""
    out = []
    for m in re.finditer(r'<img src="data:image/svg\+xml;base64,([^"]*)" alt="([^"]*)"', page):
        out.append((html.unescape(m.group(2)), base64.b64decode(m.group(1)).decode("utf-8")))
    return out


def _overlap(a: list[float], b: list[float]) -> float:
    """The smaller of the two overlaps (x and y) of boxes ``[left, top, right, bottom]``."""
    return min(min(a[2], b[2]) - max(a[0], b[0]), min(a[3], b[3]) - max(a[1], b[1]))


def text_problems(page: Page, svg: str) -> tuple[list[str], list[str], int]:
    """Overlapping and clipped text in one SVG figure, and how many text elements it has."""
    page.page.set_content(f'<!DOCTYPE html><html><body style="margin:0">{svg}</body></html>')
    got = page.evaluate(TEXT_BOXES_JS)
    frame, texts = got["frame"], got["texts"]
    overlaps = []
    for i, a in enumerate(texts):
        for b in texts[i + 1:]:
            if _overlap(a["box"], b["box"]) > OVERLAP_PX:
                overlaps.append(f"{a['label']!r} overlaps {b['label']!r}")
    clipped = [t["label"] for t in texts
               if t["box"][0] < frame[0] - CLIP_PX or t["box"][1] < frame[1] - CLIP_PX
               or t["box"][2] > frame[2] + CLIP_PX or t["box"][3] > frame[3] + CLIP_PX]
    return overlaps, clipped, len(texts)


def test_default_report_renders_offline(browser: Page, tmp_path: Path) -> None:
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

    urls = browser.requests
    assert urls, "the request log recorded nothing"
    outside = [u for u in urls if not u.startswith(("file:", "data:"))]
    assert not outside, f"requests left the machine: {outside}"

    assert not browser.errors and not browser.dialogs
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
        shot = browser.screenshot(clip={"x": x, "y": y, "width": w, "height": min(h, 900.0)})
        var, colours = _pixel_stats(shot)
        assert var > 50.0 and colours > 8, f"section {sid} looks blank ({var}, {colours})"


def test_report_boxes_fit(browser: Page) -> None:
    """Captions, tables and preformatted text fit their boxes at a 1280 px wide window."""
    _load(browser, REPORT)
    problems = browser.evaluate(OVERFLOW_JS)
    assert not problems, "content cut off or hidden:\n" + "\n".join(
        f"{p['what']}: {p['text']!r} ({p['scroll']} px in {p['client']} px)" for p in problems)


def test_figure_text_legible(browser: Page) -> None:
    """No two text elements of a figure overlap, and none runs past the figure's edge."""
    page = REPORT.read_text(encoding="utf-8")
    figures = _figures(page)
    assert len(figures) >= 3
    assert len(figures) == page.count("<img "), "every figure of the report is checked"
    report: list[str] = []
    for alt, svg in figures:
        overlaps, clipped, n = text_problems(browser, svg)
        assert n >= 5, f"{alt}: only {n} text elements found (is the SVG's text read?)"
        report += [f"{alt}: {o}" for o in overlaps]
        report += [f"{alt}: {c!r} runs past the figure's edge" for c in clipped]
    assert not report, f"{len(report)} text problems in {len(figures)} figures:\n" + "\n".join(
        report)


def test_hostile_scenario_name_is_text(browser: Page, tmp_path: Path) -> None:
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
    assert not browser.dialogs and not browser.errors
    outside = [u for u in browser.requests if not u.startswith(("file:", "data:"))]
    assert not outside, f"requests left the machine: {outside}"
    var, _ = _pixel_stats(browser.screenshot())
    assert var > 100.0
