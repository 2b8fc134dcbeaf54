"""Outline segments as plain tuples, shared by the OCCT side (which makes
them from exact edges) and the laser writers (which draw them):
("line", p0, p1), ("arc", center, r, p0, p1, ccw), ("circle", center, r)."""

import math


def arc_sweep(s):
    """Positive sweep angle (radians) of an arc segment in its direction."""
    _, c, r, p0, p1, ccw = s
    a0 = math.atan2(p0[1] - c[1], p0[0] - c[0])
    a1 = math.atan2(p1[1] - c[1], p1[0] - c[0])
    d = (a1 - a0) if ccw else (a0 - a1)
    while d <= 1e-12:
        d += 2 * math.pi
    return d
