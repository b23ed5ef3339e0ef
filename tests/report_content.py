"""The content of an HTML report, compared to the precision it is printed at.

Two builds of the report on different machines differ in the rounding of their numbers: a
figure's coordinates, the last printed digit of a table value, and -- for the impact models,
whose readings are chaotic -- their scores and fitted parameters by up to the score tolerance
the report prints beside them (``score_tolerance``; in the diagnosis text, candidates marked
``~``).  :func:`differences` lists what differs beyond that: the section structure (ids,
status, number of tables and figures), table keys, captions and headers, every text that is
not a number (wall-clock timings aside), and every number by more than one unit of its last
printed digit (or, in an impact model's row or line, by more than its score tolerance or
:data:`IMPACT_REL`).
"""

from __future__ import annotations

import re
from html.parser import HTMLParser

from shakerctl.analyses.diagnose.candidates import SCORE_TOL_IMPACT

NUMBER = re.compile(r"(?<![\w.])[-+\u2212]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?")
#: relative tolerance of an impact model's printed figures other than its score (measured:
#: fitted gaps and stiffnesses move by up to 0.5 % with the rounding of the machine)
IMPACT_REL = 0.03
IMPACT_MARK = "~"


class _Content(HTMLParser):
    """Sections, tables (key, caption, header, rows) and the text blocks of a report."""

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.sections: list[tuple[str, str, int, int]] = []
        self.tables: list[dict[str, object]] = []
        self.texts: list[str] = []
        self._open: list[list[object]] = []
        self._table: dict[str, object] | None = None
        self._row: list[str] | None = None
        self._cell: list[str] | None = None
        self._text: list[str] | None = None
        self._text_tags = 0
        self._timing = False

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        a = dict(attrs)
        if tag == "section" and "report" in (a.get("class") or ""):
            self._open.append([a.get("id") or "", a.get("data-status") or "", 0, 0])
        elif tag == "table":
            self._table = {"key": a.get("data-key", ""), "caption": "", "rows": [],
                           "fields": []}
            if self._open:
                self._open[-1][2] = int(self._open[-1][2]) + 1  # type: ignore[call-overload]
        elif tag == "img" and self._open:
            self._open[-1][3] = int(self._open[-1][3]) + 1  # type: ignore[call-overload]
        elif tag == "tr" and self._table is not None:
            self._row = []
        elif tag in ("td", "th", "caption") and self._table is not None:
            self._cell = []
            if tag == "th":
                fields = self._table["fields"]
                assert isinstance(fields, list)
                fields.append(a.get("data-field") or "")
        elif tag == "p" and "timing" in (a.get("class") or ""):
            self._timing = True  # wall-clock timings: not content
        elif tag in ("p", "pre", "li", "h1", "h2", "h3", "figcaption") and self._table is None:
            self._text_tags += 1
            if self._text is None:
                self._text = []

    def handle_endtag(self, tag: str) -> None:
        if tag == "p" and self._timing:
            self._timing = False
            return
        if tag == "section" and self._open:
            sid, status, nt, ni = self._open.pop()
            self.sections.append((str(sid), str(status), int(nt), int(ni)))  # type: ignore[call-overload]
        elif tag == "caption" and self._table is not None and self._cell is not None:
            self._table["caption"] = "".join(self._cell).strip()
            self._cell = None
        elif tag in ("td", "th") and self._cell is not None and self._row is not None:
            self._row.append("".join(self._cell).strip())
            self._cell = None
        elif tag == "tr" and self._row is not None and self._table is not None:
            rows = self._table["rows"]
            assert isinstance(rows, list)
            rows.append(self._row)
            self._row = None
        elif tag == "table" and self._table is not None:
            self.tables.append(self._table)
            self._table = None
        elif tag in ("p", "pre", "li", "h1", "h2", "h3", "figcaption") and self._text_tags:
            self._text_tags -= 1
            if self._text_tags == 0 and self._text is not None:
                self.texts.append("".join(self._text).strip())
                self._text = None

    def handle_data(self, data: str) -> None:
        if self._timing:
            return
        if self._cell is not None:
            self._cell.append(data)
        elif self._text is not None:
            self._text.append(data)


def parse(html: str) -> _Content:
    p = _Content()
    p.feed(html)
    p.close()
    return p


def _unit(token: str) -> float:
    """One unit of the last printed digit of a number as printed."""
    mant, _, exp = token.replace("\u2212", "-").lower().partition("e")
    decimals = len(mant.split(".")[1]) if "." in mant else 0
    return 10.0 ** (int(exp or 0) - decimals)


def _value(token: str) -> float:
    return float(token.replace("\u2212", "-"))


def compare_text(old: str, new: str, tol_abs: float = 0.0, tol_rel: float = 0.0) -> str | None:
    """``None`` if the two texts agree (see the module docstring), else what differs."""
    words_old, words_new = NUMBER.split(old), NUMBER.split(new)
    nums_old, nums_new = NUMBER.findall(old), NUMBER.findall(new)
    if words_old != words_new or len(nums_old) != len(nums_new):
        return f"text: {old[:160]!r} != {new[:160]!r}"
    for a, b in zip(nums_old, nums_new, strict=True):
        x, y = _value(a), _value(b)
        allowed = max(_unit(a), _unit(b), tol_abs, tol_rel * max(abs(x), abs(y)))
        if abs(x - y) > allowed * (1.0 + 1e-9):
            return f"number {a} != {b} (allowed +/-{allowed:g}) in {old[:160]!r}"
    return None


def _row_tolerance(fields: list[str], row: list[str]) -> tuple[float, float]:
    """An impact model's row: its printed score tolerance; other rows: none."""
    if "score_tolerance" in fields:
        cell = row[fields.index("score_tolerance")] if len(row) == len(fields) else ""
        try:
            tol = float(cell)
        except ValueError:
            tol = 0.0
        if tol >= 0.5:
            return tol, IMPACT_REL
    return 0.0, 0.0


def _text_lines(old: str, new: str) -> list[str]:
    """Differences of two text blocks line by line (an impact model's line, marked ``~``, and
    the indented lines under it get the impact tolerances)."""
    lo, ln = old.splitlines(), new.splitlines()
    if len(lo) != len(ln):
        return [f"text block of {len(lo)} lines != {len(ln)} lines: {old[:80]!r}"]
    out: list[str] = []
    impact = False
    for a, b in zip(lo, ln, strict=True):
        if not a.startswith("      "):  # not an indented line under a candidate
            first = a.split()[0] if a.strip() else ""
            impact = a.startswith("  ") and first.endswith(IMPACT_MARK)
        tol = (SCORE_TOL_IMPACT, IMPACT_REL) if impact else (0.0, 0.0)
        d = compare_text(a, b, *tol)
        if d:
            out.append(d)
    return out


def differences(old_html: str, new_html: str, limit: int = 10) -> list[str]:
    """What differs between two builds of the report beyond their printed precision."""
    old, new = parse(old_html), parse(new_html)
    out: list[str] = []
    if old.sections != new.sections:
        out.append(f"sections {old.sections} != {new.sections}")
    if [t["key"] for t in old.tables] != [t["key"] for t in new.tables]:
        out.append("table keys differ")
    for to, tn in zip(old.tables, new.tables, strict=False):
        rows_o, rows_n = to["rows"], tn["rows"]
        assert isinstance(rows_o, list) and isinstance(rows_n, list)
        if to["caption"] != tn["caption"] or len(rows_o) != len(rows_n):
            out.append(f"table {to['key']!r}: caption or row count differs")
            continue
        fields = to["fields"]
        assert isinstance(fields, list)
        for ro, rn in zip(rows_o, rows_n, strict=True):
            if len(ro) != len(rn):
                out.append(f"table {to['key']!r}: row {ro} has {len(rn)} cells")
                continue
            tol = _row_tolerance(fields, ro)
            for a, b in zip(ro, rn, strict=True):
                d = compare_text(a, b, *tol)
                if d:
                    out.append(f"table {to['key']!r}: {d}")
    if len(old.texts) != len(new.texts):
        out.append(f"{len(old.texts)} text blocks != {len(new.texts)}")
    for a, b in zip(old.texts, new.texts, strict=False):
        out.extend(_text_lines(a, b))
    return out[:limit]
