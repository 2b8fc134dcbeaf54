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


def loop_points(loop, max_step=math.radians(5)):
    """The loop as a closed list of points, arcs sampled every `max_step`
    radians at most (its chord error stays below r * max_step^2 / 8)."""
    pts = []
    for s in loop:
        if s[0] == "circle":
            c, r = s[1], s[2]
            n = max(16, int(math.ceil(2 * math.pi / max_step)))
            return [(c[0] + r * math.cos(2 * math.pi * i / n), c[1] + r * math.sin(2 * math.pi * i / n))
                    for i in range(n)] + [(c[0] + r, c[1])]
        if s[0] == "line":
            pts.append(tuple(s[1]))
            continue
        _, c, r, p0, p1, ccw = s
        sweep = arc_sweep(s)
        a0 = math.atan2(p0[1] - c[1], p0[0] - c[0])
        n = max(1, int(math.ceil(sweep / max_step)))
        sign = 1 if ccw else -1
        pts.append(tuple(p0))
        pts.extend((c[0] + r * math.cos(a0 + sign * sweep * i / n), c[1] + r * math.sin(a0 + sign * sweep * i / n))
                   for i in range(1, n))
    if pts:
        pts.append(pts[0])
    return pts


def loop_gaps(loop, tol=1e-3):
    """Where a loop does not join up: [(end of one segment, start of the
    next)] farther apart than `tol` mm (a laser follows a contour that
    is one closed path; a gap is a chord the cutter closes on its own)."""
    if len(loop) == 1 and loop[0][0] == "circle":
        return []

    def ends(s):
        return (s[1], s[2]) if s[0] == "line" else (s[3], s[4])

    out = []
    for i, s in enumerate(loop):
        a = ends(s)[1]
        b = ends(loop[(i + 1) % len(loop)])[0]
        if math.dist(a, b) > tol:
            out.append((a, b))
    return out


def loops_region(loops):
    """The region a set of closed cut loops bounds (even-odd: a loop inside
    another is a hole), as a shapely geometry."""
    from shapely.geometry import Polygon
    region = None
    for lp in loops:
        pts = loop_points(lp)
        if len(pts) < 4:
            continue
        g = Polygon(pts).buffer(0)
        if g.is_empty:
            continue
        region = g if region is None else region.symmetric_difference(g)
    return region if region is not None else Polygon()
