"""Figures for the HTML report: matplotlib -> deterministic SVG -> ``data:`` URI (the machines'
schematics: :mod:`.schematic`).

Every figure is embedded as ``<img src="data:image/svg+xml;base64,...">``:

* self-contained (no file, no network), and an ``<img>`` lets a browser say whether it decoded;
* an SVG inside ``<img>`` runs no script and its element ids cannot collide with another figure's;
* deterministic: a fixed ``svg.hashsalt`` and no ``Date`` in the metadata, so that the same
  results give byte-identical SVG (the committed report can be checked for being current).

The figures plotted here draw only numbers taken from the analyses' result objects (their
``summary()``) or from the model core; they compute nothing of their own.
"""

from __future__ import annotations

import base64
import io
from collections.abc import Sequence
from typing import Any

import matplotlib
import matplotlib.pyplot as plt
from matplotlib.figure import Figure

SVG_HASHSALT = "shakerctl-report"

_RC: dict[str, Any] = {
    "svg.hashsalt": SVG_HASHSALT,
    "svg.fonttype": "path",  # glyphs as paths: no font needed where the report is opened
    "path.simplify": True,
}


def figure_svg(fig: Figure) -> str:
    """The figure as SVG text, deterministic (fixed hash salt, no date, no version stamp);
    the figure's own size (its constrained layout fills it: no second drawing to crop it)."""
    buf = io.StringIO()
    with matplotlib.rc_context(_RC):  # type: ignore[arg-type]
        fig.savefig(buf, format="svg", metadata={"Date": None, "Creator": None})
    plt.close(fig)
    return buf.getvalue()


def svg_data_uri(svg: str) -> str:
    return "data:image/svg+xml;base64," + base64.b64encode(svg.encode("utf-8")).decode("ascii")


def figure_uri(fig: Figure) -> str:
    """``data:`` URI of a matplotlib figure (closes the figure)."""
    return svg_data_uri(figure_svg(fig))


def new_figure(ncols: int = 1, nrows: int = 1, width: float = 7.0,
               height: float = 3.6) -> tuple[Figure, Any]:
    fig = Figure(figsize=(width, height), layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False)
    return fig, axes


def _legend_below(fig: Figure, ax: Any, ncols: int = 3) -> None:
    """The axes' legend under the plot, off the data."""
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        fig.legend(handles, labels, loc="outside lower center", ncols=ncols, fontsize=7,
                   frameon=False)


def residual_figure(panels: Sequence[dict[str, Any]], title: str) -> Figure:
    """Residual scatter panels with the measurement resolution drawn as a band.

    Each panel: ``x`` (values), ``y`` (residuals, measured minus model), ``xlabel``,
    ``ylabel``, optional ``band`` (half-width of the resolution band, same unit as ``y``),
    ``groups`` (a label per point, one colour per label).  The panels share one legend, under
    them; a y label that is longer than the panel is broken over two lines.
    """
    fig, axes = new_figure(ncols=len(panels), width=3.9 * len(panels), height=3.9)
    for ax, panel in zip(axes[0], panels, strict=True):
        xs, ys = list(panel["x"]), list(panel["y"])
        groups = list(panel.get("groups") or ["" for _ in xs])
        labels = sorted(set(groups), key=str)
        for lab in labels:
            px = [x for x, g, y in zip(xs, groups, ys, strict=True) if g == lab and y is not None]
            py = [y for g, y in zip(groups, ys, strict=True) if g == lab and y is not None]
            ax.plot(px, py, "o", ms=4, label=str(lab) if lab != "" else None)
        band = panel.get("band")
        if band:
            ax.axhspan(-band, band, color="0.85", zorder=0,
                       label=panel.get("band_label", "measurement resolution"))
        ax.axhline(0.0, color="0.3", lw=0.8)
        ax.set_xlabel(panel["xlabel"])
        ax.set_ylabel(_two_lines(panel["ylabel"]))
        ax.grid(True, alpha=0.3)
    _legend_below(fig, axes[0][0], ncols=4)
    fig.suptitle(title, fontsize=10)
    return fig


def _two_lines(label: str, width: int = 28) -> str:
    """``label`` broken at the space nearest its middle when longer than ``width``."""
    if len(label) <= width or " " not in label:
        return label
    mid = len(label) // 2
    cut = min((i for i, c in enumerate(label) if c == " "), key=lambda i: abs(i - mid))
    return label[:cut] + "\n" + label[cut + 1:]


def line_figure(series: Sequence[dict[str, Any]], xlabel: str, ylabel: str, title: str,
                secondary: Sequence[dict[str, Any]] = (), ylabel2: str = "") -> Figure:
    """Lines against a common x; optional second y axis (e.g. valve angle against time).

    The legend sits under the plot, off the data.
    """
    fig, axes = new_figure(width=7.0, height=4.0)
    ax = axes[0][0]
    for s in series:
        ax.plot(s["x"], s["y"], s.get("style", "-"), label=s["label"], lw=s.get("lw", 1.4))
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    handles, labels = ax.get_legend_handles_labels()
    if secondary:
        ax2 = ax.twinx()
        for s in secondary:
            ax2.plot(s["x"], s["y"], s.get("style", "--"), color=s.get("color", "tab:gray"),
                     label=s["label"], lw=1.2)
        ax2.set_ylabel(ylabel2)
        h2, l2 = ax2.get_legend_handles_labels()
        handles, labels = handles + h2, labels + l2
    if handles:
        fig.legend(handles, labels, loc="outside lower center", ncols=3, fontsize=7,
                   frameon=False)
    ax.set_title(title, fontsize=10)
    return fig


# --- Bode families ---------------------------------------------------------------------------

COINCIDE_REL = 0.01
"""Curves whose strokes differ by less than this (relative, at every frequency) are drawn as
one curve, labelled with every member."""


def merge_coincident(curves: Sequence[tuple[str, Any, Any]],
                     rel: float = COINCIDE_REL) -> list[tuple[list[str], Any, Any]]:
    """Group curves ``(label, stroke, phase)`` that coincide within ``rel`` everywhere.

    Returns ``(labels, stroke, phase)`` per group, in the order of each group's first curve.
    """
    import numpy as np

    groups: list[tuple[list[str], Any, Any]] = []
    for label, mag, ph in curves:
        m = np.asarray(mag, dtype=float)
        for labels, gm, _ in groups:
            g = np.asarray(gm, dtype=float)
            ok = np.isfinite(m) & np.isfinite(g)
            if np.any(ok) and np.all(np.abs(m[ok] - g[ok]) <= rel * np.abs(g[ok])):
                labels.append(label)
                break
        else:
            groups.append(([label], mag, ph))
    return groups


def merged_label(labels: Sequence[str]) -> str:
    """One legend entry for coincident curves: ``70, 80, 90 deg (C = 28.5)`` where the labels
    differ only in their first word, else the labels joined by ``=``."""
    if len(labels) == 1:
        return labels[0]
    heads = [lab.split(" ", 1) for lab in labels]
    if all(len(h) == 2 and h[1] == heads[0][1] for h in heads):
        return ", ".join(h[0] for h in heads) + " " + heads[0][1]
    return " = ".join(labels)


def _plain_log_axis(ax: Any, values: Any) -> None:
    """Log scale over more than a decade; otherwise linear, with plain tick numbers."""
    import numpy as np

    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v) & (v > 0)]
    if v.size and np.max(v) / np.min(v) > 10.0:
        ax.set_yscale("log")
        from matplotlib.ticker import FuncFormatter, NullFormatter

        ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _pos: f"{v:g}"))
        ax.yaxis.set_minor_formatter(NullFormatter())


def bode_figure(freq_cpm: Any, curves: Sequence[tuple[str, Any, Any]], title: str,
                legend_title: str = "", closed: Sequence[str] = ()) -> tuple[Figure, str]:
    """Bode family: stroke and phase against crank speed, one curve per setting.

    Curves that coincide (:func:`merge_coincident`) are drawn once, with every member in its
    legend entry; where every member is a curve of ``closed`` (labels of valve angles at or
    past the valve's closure) the legend and the note say that they coincide because the valve
    is closed.  A phase that is the same flat line for every curve gets no panel of its own;
    the returned note says so (and which curves were merged), for the caption.
    """
    import numpy as np

    groups = merge_coincident(curves)
    phases = np.array([np.asarray(ph, dtype=float) for _, _, ph in groups])
    finite = phases[np.isfinite(phases)]
    flat = finite.size > 0 and float(np.ptp(finite)) < 1.0
    fig = Figure(figsize=(9.5, 4.0 if flat else 6.4), layout="constrained")
    if flat:
        ax_m = fig.subplots(1, 1)
        ax_p = None
    else:
        ax_m, ax_p = fig.subplots(2, 1, sharex=True)
    from matplotlib import colormaps

    cmap = colormaps["viridis"]
    colours = [cmap(x) for x in np.linspace(0.0, 0.9, max(len(groups), 1))]
    shut = set(closed)

    def entry(labels: list[str]) -> str:
        text = merged_label(labels)
        if len(labels) > 1 and all(lab in shut for lab in labels):
            head, _, rest = text.partition(" deg")
            return f"{head} deg: closed{rest}"
        return text

    for n, (labels, mag, ph) in enumerate(groups):
        label = entry(labels)
        ax_m.plot(freq_cpm, mag, color=colours[n], label=label, lw=1.4)
        if ax_p is not None:
            ax_p.plot(freq_cpm, ph, color=colours[n], lw=1.4)
    _plain_log_axis(ax_m, np.concatenate([np.asarray(m, dtype=float).ravel()
                                          for _, m, _ in groups]))
    ax_m.set_ylabel("stroke, peak-to-peak (in)")
    last = ax_m
    if ax_p is not None:
        ax_p.set_ylabel("phase, beam vs crank (deg)")
        ax_p.set_yticks([-180, -90, 0, 90, 180])
        last = ax_p
    last.set_xlabel("crank speed (cpm)")
    for ax in (ax_m, ax_p):
        if ax is not None:
            ax.grid(True, which="both", alpha=0.3)
    ax_m.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0),
                title=legend_title or None, title_fontsize=7)
    fig.suptitle(title, fontsize=10)
    notes = []
    for labels, _, _ in groups:
        if len(labels) < 2:
            continue
        if all(lab in shut for lab in labels):
            head = merged_label(labels).partition(" deg")[0]
            notes.append(f"{head} deg coincide: the valve is closed, so these angles give "
                         "one curve.")
        else:
            notes.append("Within 1 % of each other at every speed, drawn as one curve: "
                         f"{merged_label(labels)}.")
    if flat:
        notes.append(f"The phase is {float(np.median(finite)):.0f} deg for every curve over "
                     "this range, so it has no panel.")
    return fig, " ".join(notes)


def plain_log_ticks(ax: Any) -> None:
    """Plain numbers (``0.2``, not ``2 x 10^-1``) on a log y axis, at 1, 2 and 5 of each
    decade."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    if ax.get_yscale() == "log":
        ax.yaxis.set_major_locator(LogLocator(base=10.0, subs=(1.0, 2.0, 5.0)))
        ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _pos: f"{v:g}"))
        ax.yaxis.set_minor_formatter(NullFormatter())


def legends_off_data(fig: Figure, rename: dict[str, str] | None = None) -> Figure:
    """Each axes' legend moved outside its plot, to the right (off the data), its entries
    renamed by ``rename`` (e.g. an effect's name in words).  When the panels of a row have the
    same entries, the row keeps one legend, beside its last panel."""
    rename = rename or {}
    rows: dict[tuple[float, float], list[tuple[Any, Any, list[str]]]] = {}
    for ax in fig.axes:
        legend = ax.get_legend()
        if legend is not None:
            handles, labels = ax.get_legend_handles_labels()
            legend.remove()
            pos = ax.get_position()
            rows.setdefault((round(pos.y0, 3), round(pos.y1, 3)), []).append(
                (ax, handles, labels))
    for row in rows.values():
        row.sort(key=lambda r: r[0].get_position().x0)
        if all(r[2] == row[0][2] for r in row):
            row = row[-1:]
        for ax, handles, labels in row:
            ax.legend(handles, [rename.get(lab, lab) for lab in labels], fontsize=7,
                      loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)
    return fig
