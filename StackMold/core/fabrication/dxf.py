"""DXF files for the laser (ezdxf): millimetres, layers CUT and ENGRAVE
(perforations on CUT), exact circles as CIRCLE, every other contour one
closed LWPOLYLINE with its arcs as exact bulges. Deterministic: fixed
header dates and GUIDs, handles in creation order.
"""

import io
import math
from contextlib import contextmanager

import ezdxf
from ezdxf import units

from ..segments import arc_sweep

CUT, ENGRAVE = "CUT", "ENGRAVE"
# engraving of parts cut face down (mirrored): it ends up on their bottom face
ENGRAVE_BOTTOM = "ENGRAVE_BOTTOM"
APPID = "STACKMOLD"     # each entity's XDATA names its part, for the read-back


@contextmanager
def _fixed_metadata():
    # ezdxf stamps the creation/update time and random GUIDs unless told not to
    old = ezdxf.options.write_fixed_meta_data_for_testing
    ezdxf.options.write_fixed_meta_data_for_testing = True
    try:
        yield
    finally:
        ezdxf.options.write_fixed_meta_data_for_testing = old


def _fixed_classes(doc):
    """Register the CLASS entries in a fixed order: ezdxf adds the ones for
    the entity types in use from a set, whose order changes with Python's
    hash seed from run to run."""
    from ezdxf.sections.classes import REQUIRED_CLASSES, REQ_R2004
    for name in REQUIRED_CLASSES.get(doc.dxfversion, REQ_R2004):
        doc.classes.add_class(name)
    for name in sorted(doc.entitydb.dxf_types_in_use()):
        doc.classes.add_class(name)


def _r(x):
    x = round(float(x), 6)
    return 0.0 if x == 0 else x


def _pt(p):
    return (_r(p[0]), _r(p[1]))


def stock_dxf(stock):
    """DXF text of one stock sheet."""
    with _fixed_metadata():
        doc = ezdxf.new("R2010", setup=False)
        doc.units = units.MM
        doc.header["$INSUNITS"] = units.MM
        doc.header["$MEASUREMENT"] = 1
        doc.layers.add(CUT, color=1)        # red
        doc.layers.add(ENGRAVE, color=5)    # blue
        doc.layers.add(ENGRAVE_BOTTOM, color=4)   # cyan: the part's bottom face
        doc.appids.add(APPID)
        msp = doc.modelspace()
        for pl in stock.placements:
            paths = stock.paths[pl.part_id]
            tag = [(1000, pl.part_id)]
            eng_layer = ENGRAVE_BOTTOM if getattr(paths, "face", "top") == "bottom" else ENGRAVE
            for line in paths.engrave:
                if len(line) > 1:
                    msp.add_lwpolyline([_pt(p) for p in line], dxfattribs={"layer": eng_layer}).set_xdata(APPID, tag)
            for line in paths.perforate:
                if len(line) > 1:
                    msp.add_lwpolyline([_pt(p) for p in line], dxfattribs={"layer": CUT}).set_xdata(
                        APPID, tag + [(1000, "perforation")])
            for loop in paths.cut:
                for e in _add_loop(msp, loop):
                    e.set_xdata(APPID, tag)
        _fixed_classes(doc)
        buf = io.StringIO()
        doc.write(buf)
    return buf.getvalue()


def _add_loop(msp, loop):
    """-> the entities added."""
    att = {"layer": CUT}
    if len(loop) == 1 and loop[0][0] == "circle":
        c, r = loop[0][1], loop[0][2]
        return [msp.add_circle(_pt(c), _r(r), dxfattribs=att)]
    added = []
    if any(s[0] == "circle" for s in loop):     # not a contour: each circle on its own
        for s in loop:
            if s[0] == "circle":
                added.append(msp.add_circle(_pt(s[1]), _r(s[2]), dxfattribs=att))
        loop = [s for s in loop if s[0] != "circle"]
        if not loop:
            return added
    # one closed polyline per contour, arcs as bulges: a laser program
    # then follows the contour without lifting, and the file stays small
    pts = []
    for s in loop:
        if s[0] == "line":
            pts.append(_pt(s[1]) + (0.0,))
        else:
            _, c, r, p0, p1, ccw = s
            sweep = arc_sweep(s)
            # a bulge grows without bound towards a full turn: halve big arcs
            n = 2 if sweep > math.pi else 1
            a0 = math.atan2(p0[1] - c[1], p0[0] - c[0])
            b = math.tan(sweep / n / 4.0) * (1 if ccw else -1)
            for i in range(n):
                a = a0 + (sweep * i / n) * (1 if ccw else -1)
                q = p0 if i == 0 else (c[0] + r * math.cos(a), c[1] + r * math.sin(a))
                pts.append(_pt(q) + (_r(b),))
    return added + [msp.add_lwpolyline(pts, format="xyb", close=True, dxfattribs=att)]
