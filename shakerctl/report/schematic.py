"""A machine's schematic drawn from its network: bodies as boxes, elements as symbols.

The bodies stand in a column, in the order the elements reach them from the body the crank
drives from; each element has a lane of its own to the right of the column, joined to its
two bodies (or to the ground line under the lanes) and drawn as its symbol: a zig-zag spring,
a dashpot cup (with an arrow through it for the valve dashpot, the letter zeta for the
structural damping) or the crank's wheel.  A tag beside each symbol keys it to the legend
under the drawing, one line per body and element with its values, so no label is placed by
hand and nothing overlaps.  Deterministic SVG text (no fonts measured, no randomness).

References
----------
Kramer (1967), Fig. 11 and 14 (the thesis's lumped models, drawn here from their networks).
"""

from __future__ import annotations

from html import escape

from shakerctl.model.network import (
    GROUND,
    Body,
    CrankLink,
    Dashpot,
    Element,
    Network,
    Spring,
    StructuralDamping,
    ValveDashpot,
)

BOX_X, BOX_W, BOX_H, BOX_GAP = 20.0, 150.0, 56.0, 64.0
LANE_X0, LANE_DX = BOX_X + BOX_W + 44.0, 58.0
LEGEND_DY = 15.0
INK = "#333"


def body_order(net: Network) -> list[Body]:
    """The bodies in the order the elements reach them from the body the crank drives from
    (breadth first; bodies no element reaches after, in the network's order)."""
    by = {b.name: b for b in net.bodies}
    order = [net.crank.a]
    for name in order:
        for e in net.elements:
            for here, there in ((e.a, e.b), (e.b, e.a)):
                if here == name and there in by and there not in order:
                    order.append(there)
    order += [b.name for b in net.bodies if b.name not in order]
    return [by[n] for n in order]


def _tag(i: int) -> str:
    return f"e{i + 1}"


def element_words(e: Element, crank_throw_in: float) -> str:
    """An element in the legend: its kind and value."""
    if isinstance(e, CrankLink):
        return f"crank, u = R sin(wt), R = {crank_throw_in:g} in"
    if isinstance(e, Spring):
        k = ("the test's beam spring K" if e.stiffness_lb_in is None
             else f"k = {e.stiffness_lb_in:g} lb/in")
        return f"spring, {k}"
    if isinstance(e, ValveDashpot):
        return "valve dashpot, C(valve angle)"
    if isinstance(e, StructuralDamping):
        return f"structural damping, zeta = {e.damping_ratio:g}"
    assert isinstance(e, Dashpot)
    return f"dashpot, c = {e.damping_lb_s_in:g} lb-s/in"


def _zigzag(x: float, y0: float, y1: float) -> str:
    pts = [(x, y0), (x, y0 + 6.0)]
    n = 5
    seg = (y1 - y0 - 12.0) / (2 * n)
    for i in range(2 * n):
        pts.append((x + (9.0 if i % 2 == 0 else -9.0), y0 + 6.0 + seg * (i + 0.5)))
    pts += [(x, y1 - 6.0), (x, y1)]
    d = " ".join(f"{px:.1f},{py:.1f}" for px, py in pts)
    return f'<polyline class="spring" points="{d}" fill="none" stroke="{INK}" stroke-width="1.5"/>'


def _cup(x: float, y0: float, y1: float, kind: str) -> str:
    ym = (y0 + y1) / 2.0
    out = (f'<g class="{kind}"><line x1="{x}" y1="{y0}" x2="{x}" y2="{ym - 4}" stroke="{INK}" '
           f'stroke-width="1.5"/><polyline points="{x - 11},{ym - 11} {x - 11},{ym + 8} '
           f'{x + 11},{ym + 8} {x + 11},{ym - 11}" fill="none" stroke="{INK}" '
           f'stroke-width="1.5"/><line x1="{x - 8}" y1="{ym - 4}" x2="{x + 8}" y2="{ym - 4}" '
           f'stroke="{INK}" stroke-width="2.5"/><line x1="{x}" y1="{ym + 8}" x2="{x}" '
           f'y2="{y1}" stroke="{INK}" stroke-width="1.5"/>')
    if kind == "valve":
        out += (f'<line x1="{x - 16}" y1="{ym + 13}" x2="{x + 16}" y2="{ym - 15}" '
                f'stroke="#a33" stroke-width="1.5"/><polyline points="{x + 9},{ym - 14} '
                f'{x + 16},{ym - 15} {x + 14},{ym - 8}" fill="none" stroke="#a33" '
                f'stroke-width="1.5"/>')
    return out + "</g>"


def _wheel(x: float, y0: float, y1: float) -> str:
    ym = (y0 + y1) / 2.0
    return (f'<g class="crank"><line x1="{x}" y1="{y0}" x2="{x}" y2="{y1}" stroke="#a33" '
            f'stroke-width="2"/><circle cx="{x}" cy="{ym}" r="10" fill="#fff" stroke="#a33" '
            f'stroke-width="2"/><circle cx="{x}" cy="{ym}" r="2.5" fill="#a33"/></g>')


def _symbol(e: Element, x: float, y0: float, y1: float) -> str:
    if isinstance(e, CrankLink):
        return _wheel(x, y0, y1)
    if isinstance(e, Spring):
        return _zigzag(x, y0, y1)
    kind = ("valve" if isinstance(e, ValveDashpot) else
            "structural" if isinstance(e, StructuralDamping) else "dashpot")
    return _cup(x, y0, y1, kind)


def network_svg(net: Network) -> str:
    """The schematic of a machine's network as SVG text (see the module docstring).

    Parameters
    ----------
    net
        the machine's network (:class:`shakerctl.model.network.Network`).

    Returns
    -------
    str
        an ``<svg>`` document: one box per body (its name and mass; the beam body, whose
        displacement is the stroke, and the body carrying the added weight marked), one
        symbol and tag per element, and the legend.
    """
    bodies = body_order(net)
    top = {b.name: 30.0 + i * (BOX_H + BOX_GAP) for i, b in enumerate(bodies)}
    ground_y = 30.0 + len(bodies) * (BOX_H + BOX_GAP) - BOX_GAP + 40.0
    parts: list[str] = []
    for b in bodies:
        y = top[b.name]
        marks = [m for m, on in (("stroke", b.name == net.beam),
                                 ("blocks", b.carries_added_weight)) if on]
        parts.append(f'<rect class="body" x="{BOX_X}" y="{y}" width="{BOX_W}" '
                     f'height="{BOX_H}" rx="3" fill="#dbe8f5" stroke="#245" '
                     'stroke-width="1.5"/>')
        parts.append(f'<text x="{BOX_X + BOX_W / 2}" y="{y + 22}" text-anchor="middle" '
                     f'font-size="12" font-weight="bold">{escape(b.name[:18])}</text>')
        parts.append(f'<text x="{BOX_X + BOX_W / 2}" y="{y + 40}" text-anchor="middle" '
                     f'font-size="10">m = {b.mass_lb_s2_in:.4g}'
                     + (f" ({', '.join(marks)})" if marks else "") + "</text>")
    lanes = []
    for k, e in enumerate(net.elements):
        x = LANE_X0 + k * LANE_DX
        ys = []
        for end in (e.a, e.b):
            if end == GROUND:
                ys.append(ground_y)
                continue
            y = top[end] + 12.0 + 10.0 * (k % 4)
            parts.append(f'<line x1="{BOX_X + BOX_W}" y1="{y}" x2="{x}" y2="{y}" '
                         f'stroke="#888" stroke-width="1" stroke-dasharray="3,2"/>')
            parts.append(f'<circle cx="{x}" cy="{y}" r="2" fill="{INK}"/>')
            ys.append(y)
        y0, y1 = sorted(ys)
        parts.append(_symbol(e, x, y0, y1))
        parts.append(f'<text x="{x + 14}" y="{(y0 + y1) / 2 + 22}" font-size="10">'
                     f"{_tag(k)}</text>")
        lanes.append(x)
    to_ground = [x for x, e in zip(lanes, net.elements, strict=True) if GROUND in (e.a, e.b)]
    if to_ground:
        lo, hi = min(to_ground) - 20.0, max(to_ground) + 20.0
        parts.append(f'<line x1="{lo}" y1="{ground_y}" x2="{hi}" y2="{ground_y}" '
                     f'stroke="{INK}" stroke-width="2"/>')
        parts += [f'<line x1="{lo + i * 10}" y1="{ground_y}" x2="{lo + i * 10 - 8}" '
                  f'y2="{ground_y + 8}" stroke="{INK}" stroke-width="1"/>'
                  for i in range(int((hi - lo) / 10) + 1)]
    legend = [f"{b.name}: {b.label or 'body'}, {b.mass_lb_s2_in:g} lb-s^2/in" for b in bodies]
    legend += [f"{_tag(k)} {e.name}: {element_words(e, net.crank_throw_in)}, "
               f"{e.a} to {e.b}" for k, e in enumerate(net.elements)]
    y = ground_y + 34.0
    for line in legend:
        parts.append(f'<text x="{BOX_X}" y="{y}" font-size="10">{escape(line)}</text>')
        y += LEGEND_DY
    width = max(LANE_X0 + len(net.elements) * LANE_DX + 10.0,
                BOX_X + 6.0 * max(len(s) for s in legend) + 20.0)
    height = y + 6.0
    return (f'<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0f}" '
            f'height="{height:.0f}" viewBox="0 0 {width:.0f} {height:.0f}" '
            f'font-family="sans-serif"><rect width="{width:.0f}" height="{height:.0f}" '
            f'fill="#fff"/>{"".join(parts)}</svg>')
