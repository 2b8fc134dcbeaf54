"""SVG files for the laser: real millimetres (width/height in mm and a
matching viewBox), cut and engrave in separate groups and colours, hairline
strokes, arcs as SVG arc commands and circles as <circle>.

Output is deterministic text: fixed number formatting, parts in placement
order, no timestamps.
"""

import math
from html import escape

from ..errors import ParameterError
from ..segments import arc_sweep

# Colour conventions of common laser software. Cut and engrave are told
# apart by stroke colour; the stroke width is the hairline the software
# treats as a vector line.
PRESETS = {
    "default": {"cut": "#ff0000", "engrave": "#0000ff", "stroke": 0.01},
    # LightBurn makes one layer per palette colour: 02 red = cut, 01 blue = engrave
    "lightburn": {"cut": "#ff0000", "engrave": "#0000ff", "stroke": 0.01},
    # Epilog's driver vector-cuts hairlines of 0.001 in; raster-free vector engrave in blue
    "epilog": {"cut": "#ff0000", "engrave": "#0000ff", "stroke": 0.0254},
    # Glowforge splits steps by colour; black cut, blue score
    "glowforge": {"cut": "#000000", "engrave": "#0000ff", "stroke": 0.1},
    # Trotec Ruby / JobControl: red cut, blue engrave (vector), 0.01 mm hairline
    "trotec": {"cut": "#ff0000", "engrave": "#0000ff", "stroke": 0.01},
}


def preset(name):
    try:
        return PRESETS[name]
    except KeyError:
        raise ParameterError(f"unknown laser preset '{name}'",
                             "use one of: " + ", ".join(sorted(PRESETS))) from None


def num(x):
    """Fixed formatting: 4 decimals, no trailing zeros, no '-0'."""
    s = f"{x:.4f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


class _Flip:
    """Mold y goes up, SVG y goes down."""

    def __init__(self, height):
        self.h = height

    def p(self, pt):
        return f"{num(pt[0])} {num(self.h - pt[1])}"


def loop_d(loop, fl):
    """SVG path data of one closed loop of line/arc segments."""
    if not loop:
        return ""
    first = loop[0]
    start = first[1] if first[0] == "line" else first[3]
    out = [f"M {fl.p(start)}"]
    for s in loop:
        if s[0] == "line":
            out.append(f"L {fl.p(s[2])}")
        else:
            sweep = arc_sweep(s)
            large = 1 if sweep > math.pi else 0
            # ccw in the y-up frame is clockwise once y is flipped
            flag = 0 if s[5] else 1
            out.append(f"A {num(s[2])} {num(s[2])} 0 {large} {flag} {fl.p(s[4])}")
    out.append("Z")
    return " ".join(out)


def polyline_d(pts, fl):
    return "M " + fl.p(pts[0]) + "".join(f" L {fl.p(p)}" for p in pts[1:])


def part_elements(pid, paths, fl):
    """(cut elements, engrave elements) of one part, as SVG text lines."""
    cut, eng = [], []
    loops = [lp for lp in paths.cut if not (len(lp) == 1 and lp[0][0] == "circle")]
    holes = 0
    for lp in paths.cut:
        if len(lp) == 1 and lp[0][0] == "circle":
            c, r = lp[0][1], lp[0][2]
            holes += 1
            cut.append(f'<circle id="{escape(pid)}-circle{holes}" cx="{num(c[0])}" cy="{num(fl.h - c[1])}" r="{num(r)}"/>')
    if loops:
        cut.append(f'<path id="{escape(pid)}" d="{" ".join(loop_d(lp, fl) for lp in loops)}"/>')
    if paths.perforate:
        cut.append(f'<path id="{escape(pid)}-perforation" d="'
                   + " ".join(polyline_d(pl, fl) for pl in paths.perforate if len(pl) > 1) + '"/>')
    if paths.engrave:
        # which face of the part in the mold carries it (bottom: cut face down)
        eng.append(f'<path id="{escape(pid)}-engrave" data-face="{paths.face}" d="'
                   + " ".join(polyline_d(pl, fl) for pl in paths.engrave if len(pl) > 1) + '"/>')
    # circles of a hole come before the outline so the piece stays put
    return cut, eng


def stock_svg(stock, preset_name="default", title=""):
    pr = preset(preset_name)
    fl = _Flip(stock.height)
    cut, eng = [], []
    for pl in stock.placements:
        c, e = part_elements(pl.part_id, stock.paths[pl.part_id], fl)
        cut.extend(c)
        eng.extend(e)
    sw = num(pr["stroke"])
    lines = ['<?xml version="1.0" encoding="UTF-8"?>',
             f'<svg xmlns="http://www.w3.org/2000/svg" version="1.1" width="{num(stock.width)}mm" '
             f'height="{num(stock.height)}mm" viewBox="0 0 {num(stock.width)} {num(stock.height)}">']
    if title:
        lines.append(f"<title>{escape(title)}</title>")
    # engrave first: the parts are still held by the stock while engraving
    lines.append(f'<g id="engrave" fill="none" stroke="{pr["engrave"]}" stroke-width="{sw}">')
    lines += eng
    lines.append("</g>")
    lines.append(f'<g id="cut" fill="none" stroke="{pr["cut"]}" stroke-width="{sw}">')
    lines += cut
    lines.append("</g>")
    lines.append("</svg>")
    return "\n".join(lines) + "\n"


def drawing_svg(items, width_px=None, pad=4.0, stroke=0.3, title="", real_mm=False):
    """A small self-contained drawing (manual, catalog): items are
    (shapely geometry, fill, stroke colour, opacity) plus optional
    ('text', x, y, size, string) entries. Units are mm, scaled to fit."""
    geoms = [it for it in items if it[0] != "text"]
    if not geoms:
        return ""
    xs0, ys0, xs1, ys1 = [], [], [], []
    for g, *_ in geoms:
        if g is None or g.is_empty:
            continue
        b = g.bounds
        xs0.append(b[0]); ys0.append(b[1]); xs1.append(b[2]); ys1.append(b[3])
    for it in items:
        if it[0] == "text":
            xs0.append(it[1]); ys0.append(it[2]); xs1.append(it[1]); ys1.append(it[2] + it[3])
    minx, miny, maxx, maxy = min(xs0) - pad, min(ys0) - pad, max(xs1) + pad, max(ys1) + pad
    w, h = maxx - minx, maxy - miny
    fl = _Flip(maxy + miny)
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="{num(minx)} {num(miny)} {num(w)} {num(h)}"'
           + (f' width="{int(width_px)}"' if width_px else "")
           + (f' width="{num(w)}mm" height="{num(h)}mm"' if real_mm else "") + ' class="drawing">']
    if title:
        out.append(f"<title>{escape(title)}</title>")
    for it in items:
        if it[0] == "text":
            _, x, y, size, text = it[:5]
            out.append(f'<text x="{num(x)}" y="{num(fl.h - y)}" font-size="{num(size)}" '
                       f'font-family="sans-serif">{escape(str(text))}</text>')
            continue
        g, fill, color, opacity = it[:4]
        cls = f' class="{escape(it[4])}"' if len(it) > 4 and it[4] else ""
        d = geom_d(g, fl)
        if not d:
            continue
        out.append(f'<path{cls} d="{d}" fill="{fill}" fill-opacity="{num(opacity)}" '
                   f'stroke="{color}" stroke-width="{num(stroke)}" fill-rule="evenodd"/>')
    out.append("</svg>")
    return "\n".join(out)


def geom_d(g, fl):
    from shapely.geometry import Polygon, LineString
    if g is None or g.is_empty:
        return ""
    if isinstance(g, Polygon):
        parts = []
        for ring in [g.exterior] + list(g.interiors):
            pts = list(ring.coords)
            parts.append("M " + fl.p(pts[0]) + "".join(f" L {fl.p(p)}" for p in pts[1:-1]) + " Z")
        return " ".join(parts)
    if isinstance(g, LineString):
        return polyline_d(list(g.coords), fl)
    return " ".join(filter(None, (geom_d(x, fl) for x in getattr(g, "geoms", []))))
