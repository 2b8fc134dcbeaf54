"""DXF files for the laser (ezdxf): millimetres, layers CUT and ENGRAVE
(perforations on CUT), exact circles as CIRCLE, arcs as ARC, straight
loops as closed LWPOLYLINE. Deterministic: fixed header dates and GUIDs,
handles in creation order.
"""

import io
import math
from contextlib import contextmanager

import ezdxf
from ezdxf import units

CUT, ENGRAVE = "CUT", "ENGRAVE"


@contextmanager
def _fixed_metadata():
    # ezdxf stamps the creation/update time and random GUIDs unless told not to
    old = ezdxf.options.write_fixed_meta_data_for_testing
    ezdxf.options.write_fixed_meta_data_for_testing = True
    try:
        yield
    finally:
        ezdxf.options.write_fixed_meta_data_for_testing = old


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
        msp = doc.modelspace()
        for pl in stock.placements:
            paths = stock.paths[pl.part_id]
            for line in paths.engrave:
                if len(line) > 1:
                    msp.add_lwpolyline([_pt(p) for p in line], dxfattribs={"layer": ENGRAVE})
            for line in paths.perforate:
                if len(line) > 1:
                    msp.add_lwpolyline([_pt(p) for p in line], dxfattribs={"layer": CUT})
            for loop in paths.cut:
                _add_loop(msp, loop)
        buf = io.StringIO()
        doc.write(buf)
    return buf.getvalue()


def _add_loop(msp, loop):
    att = {"layer": CUT}
    if len(loop) == 1 and loop[0][0] == "circle":
        c, r = loop[0][1], loop[0][2]
        msp.add_circle(_pt(c), _r(r), dxfattribs=att)
        return
    if all(s[0] == "line" for s in loop):
        pts = [_pt(s[1]) for s in loop]
        msp.add_lwpolyline(pts, close=True, dxfattribs=att)
        return
    for s in loop:
        if s[0] == "line":
            msp.add_line(_pt(s[1]), _pt(s[2]), dxfattribs=att)
        elif s[0] == "arc":
            _, c, r, p0, p1, ccw = s
            a0 = math.degrees(math.atan2(p0[1] - c[1], p0[0] - c[0]))
            a1 = math.degrees(math.atan2(p1[1] - c[1], p1[0] - c[0]))
            if not ccw:            # DXF arcs run counter-clockwise
                a0, a1 = a1, a0
            msp.add_arc(_pt(c), _r(r), _r(a0 % 360.0), _r(a1 % 360.0), dxfattribs=att)
        else:
            msp.add_circle(_pt(s[1]), _r(s[2]), dxfattribs=att)
