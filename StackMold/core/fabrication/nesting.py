"""Laser paths of the parts and their placement on bed-sized stock sheets.

Each laser part gives its cut loops (kerf-compensated: the beam runs
kerf/2 outside the material, so outlines grow and holes shrink; straight
profiles are offset in shapely with mitred corners and round holes kept
as circles, profiles with other curved edges by OCCT with arcs where the
beam rounds a corner), its perforation dashes and its engraving lines,
computed once per part and moved onto the bed for the SVG, DXF and report. Parts are nested on their
bounding boxes by a deterministic first-fit-decreasing shelf packing with
90-degree rotation: tallest parts first, each into the first shelf of the
first stock sheet where it fits.
"""

import math
from dataclasses import dataclass, field

from shapely.geometry import Polygon
from shapely.geometry.polygon import orient

from ..errors import ParameterError
from ..segments import arc_sweep, loop_gaps
from .. import occ

S = occ.lazy("solids")


@dataclass
class LaserPaths:
    """In the part's flat frame. A loop is a list of segments:
    ('line', p0, p1), ('arc', c, r, p0, p1, ccw), ('circle', c, r).
    Polylines are lists of points."""
    cut: list = field(default_factory=list)
    perforate: list = field(default_factory=list)
    engrave: list = field(default_factory=list)
    bounds: tuple = (0.0, 0.0, 0.0, 0.0)
    face: str = "top"      # the face engraved; "bottom": the part is cut face down (mirrored)


@dataclass
class Placement:
    part_id: str
    stock: int          # index of the stock sheet, from 0
    x: float            # lower-left corner of the part's box on the bed
    y: float
    rotated: bool       # turned 90 degrees counter-clockwise
    width: float        # box size as placed
    height: float
    dx: float = 0.0     # the part's flat frame onto the bed: turn (if rotated), then shift by (dx, dy)
    dy: float = 0.0


@dataclass
class StockSheet:
    index: int
    width: float
    height: float
    placements: list = field(default_factory=list)
    paths: dict = field(default_factory=dict)    # part id -> LaserPaths on the bed

    @property
    def used_area(self):
        return sum(p.width * p.height for p in self.placements)


def _loop_area(loop):
    """Signed area of a loop (arcs by their chord plus segment)."""
    a = 0.0
    for s in loop:
        if s[0] == "circle":
            return math.pi * s[2] ** 2
        p0, p1 = (s[1], s[2]) if s[0] == "line" else (s[3], s[4])
        a += p0[0] * p1[1] - p1[0] * p0[1]
        if s[0] == "arc":
            sweep = arc_sweep(s)
            seg = 0.5 * s[2] ** 2 * (sweep - math.sin(sweep))
            a += 2 * seg if s[5] else -2 * seg
    return 0.5 * a


def _ring_loop(coords):
    pts = list(coords)
    return [("line", tuple(pts[i]), tuple(pts[i + 1])) for i in range(len(pts) - 1)]


def _straight_face_loops(face, d):
    """Kerf loops of a face whose edges are all straight (round holes
    allowed), by shapely: mitred corners, which leave the same material as
    the beam rounding them and keep a mesh section's contour free of
    hundreds of tiny arcs. None when the face has curved edges."""
    rings = S.straight_rings(face)
    if rings is None:
        return None
    outer, holes, circles = rings
    return _straight_loops(Polygon(outer, holes), circles, d)


def _straight_loops(poly, circles, d):
    """Kerf loops of a straight-edged polygon with round holes [(c, r)]."""
    if not poly.is_valid:
        return None
    # the mitre never reaches further than 2 d from a corner (bevelled
    # beyond): the beam still stays d clear of the material
    g = poly.buffer(d, join_style=2, mitre_limit=2.0) if d > 0 else poly
    loops = []
    for pg in ([g] if isinstance(g, Polygon) else list(getattr(g, "geoms", []))):
        pg = orient(pg, 1.0)
        loops.append(_ring_loop(pg.exterior.coords))
        loops.extend(_ring_loop(r.coords) for r in pg.interiors)
    # a round hole shrinks on its own (holes are disjoint) and stays a circle
    loops.extend([("circle", c, r - d)] for c, r in circles if r - d > 1e-6)
    return loops, g.bounds


def part_paths(part, kerf):
    """LaserPaths of a laser part in its flat frame."""
    prof = part.profile
    d = kerf / 2.0
    minx, miny, maxx, maxy = prof.geom.bounds
    bounds = [minx - d, miny - d, maxx + d, maxy + d]
    loops = None
    if prof.flat is not None:
        loops = []
        for g, cs in prof.flat.pieces:
            straight = _straight_loops(g, [((x, y), r) for x, y, r in cs], d)
            if straight is None:
                loops = None
                break
            loops.extend(straight[0])
            b = straight[1]
            bounds = [min(bounds[0], b[0]), min(bounds[1], b[1]), max(bounds[2], b[2]), max(bounds[3], b[3])]
    elif prof.face is not None:
        loops = []
        for f in S.faces_of(prof.face):
            straight = _straight_face_loops(f, d)
            if straight is not None:
                loops.extend(straight[0])
                b = straight[1]
                bounds = [min(bounds[0], b[0]), min(bounds[1], b[1]), max(bounds[2], b[2]), max(bounds[3], b[3])]
                continue
            rest, round_holes = S.without_round_holes(f)
            wires = S.offset_face_wires(rest, d)
            if wires is None:
                loops = None
                break
            got = [segs for segs in (S.wire_segments(w) for w in wires) if segs]
            if not _offset_follows(rest, got, d):
                # OCCT's offset can drop edges (a corner rounded to exactly the
                # offset distance collapses) and leave an arc closed by a chord:
                # cut the polygon rather than a piece of the part
                loops = None
                break
            loops.extend(got)
            # material grows by d: a round hole shrinks on its own, a circle
            loops.extend([("circle", c, r - d)] for c, r in round_holes if r - d > 1e-6)
    if loops is None:
        geom = prof.geom.buffer(d, join_style=1, quad_segs=8) if d > 0 else prof.geom
        loops = []
        polys = [geom] if isinstance(geom, Polygon) else list(getattr(geom, "geoms", []))
        for g in polys:
            loops.append(_ring_loop(g.exterior.coords))
            loops.extend(_ring_loop(r.coords) for r in g.interiors)
    # holes first, the outline last: the part stays put until its holes are cut
    loops.sort(key=lambda lp: abs(_loop_area(lp)))
    paths = LaserPaths(loops, [list(ln.coords) for ln in prof.perforate],
                       [list(ln.coords) for ln in prof.engrave], tuple(bounds))
    if (getattr(part, "extra", None) or {}).get("engraved_face") == "bottom":
        paths = mirrored(paths)
    return paths


def _mx(p):
    return (-p[0], p[1])


def mirrored(paths):
    """The paths of a part cut face down: mirrored in x, so the face the
    laser engraves is the part's bottom face once it is turned over."""
    def ms(s):
        if s[0] == "line":
            return ("line", _mx(s[1]), _mx(s[2]))
        if s[0] == "arc":
            return ("arc", _mx(s[1]), s[2], _mx(s[3]), _mx(s[4]), not s[5])
        return ("circle", _mx(s[1]), s[2])
    # a mirrored loop runs the other way round: reversed, it keeps its sense
    def ml(lp):
        out = []
        for s in reversed([ms(x) for x in lp]):
            if s[0] == "line":
                out.append(("line", s[2], s[1]))
            elif s[0] == "arc":
                out.append(("arc", s[1], s[2], s[4], s[3], not s[5]))
            else:
                out.append(s)
        return out
    b = paths.bounds
    return LaserPaths([ml(lp) for lp in paths.cut], [[_mx(p) for p in pl] for pl in paths.perforate],
                      [[_mx(p) for p in pl] for pl in paths.engrave], (-b[2], b[1], -b[0], b[3]), "bottom")


def _offset_follows(face, loops, d):
    """Whether the offset loops of `face` are closed and bound its area
    grown by d along its outline (within a 0.1 mm band and 0.5 %)."""
    if not loops or any(loop_gaps(lp, 1e-3) for lp in loops):
        return False
    areas = sorted((abs(_loop_area(lp)) for lp in loops), reverse=True)
    got = areas[0] - sum(areas[1:])
    per = S.perimeter(face)
    want = S.area(face) + d * per
    return abs(got - want) <= 0.1 * per + 0.005 * abs(want) + 1e-3


def _transform(paths, rotated, dx, dy):
    def tp(p):
        x, y = (-p[1], p[0]) if rotated else (p[0], p[1])
        return (x + dx, y + dy)

    def ts(s):
        if s[0] == "line":
            return ("line", tp(s[1]), tp(s[2]))
        if s[0] == "arc":
            return ("arc", tp(s[1]), s[2], tp(s[3]), tp(s[4]), s[5])
        return ("circle", tp(s[1]), s[2])

    return LaserPaths([[ts(s) for s in lp] for lp in paths.cut],
                      [[tp(p) for p in pl] for pl in paths.perforate],
                      [[tp(p) for p in pl] for pl in paths.engrave], face=paths.face)


def nest(parts, kerf, bed, spacing):
    """Place the laser parts on as few stock sheets as the shelf packing
    finds. -> [StockSheet] with every part's paths on its bed."""
    W, H = float(bed[0]), float(bed[1])
    if W <= 2 * spacing or H <= 2 * spacing:
        raise ParameterError(f"laser bed {W:g} x {H:g} mm is too small", "give the bed size in mm, e.g. 600x400")
    items = []
    for part in parts:
        pp = part_paths(part, kerf)
        w = pp.bounds[2] - pp.bounds[0]
        h = pp.bounds[3] - pp.bounds[1]
        items.append((part, pp, w, h))
    items.sort(key=lambda it: (-round(max(it[2], it[3]), 3), -round(min(it[2], it[3]), 3), it[0].id))
    uw, uh = W - 2 * spacing, H - 2 * spacing
    sheets = []      # [StockSheet], each with shelves [y, height, x_cursor]
    shelves = []
    for part, pp, w, h in items:
        orients = [(False, w, h), (True, h, w)]
        if not any(ow <= uw + 1e-9 and oh <= uh + 1e-9 for _, ow, oh in orients):
            raise ParameterError(
                f"part {part.label} ({w:.0f} x {h:.0f} mm) does not fit the laser bed ({W:g} x {H:g} mm)",
                "give a larger bed (--bed), or a smaller margin or model")
        spot = None
        for si, sh in enumerate(shelves):
            for shelf in sh:
                # prefer the orientation that fits the shelf with the least height waste
                fits = [(shelf[1] - oh, rot, ow, oh) for rot, ow, oh in orients
                         if oh <= shelf[1] + 1e-9 and shelf[2] + ow <= uw + 1e-9]
                if fits:
                    fits.sort(key=lambda f: (round(f[0], 6), f[1]))
                    _, rot, ow, oh = fits[0]
                    spot = (si, shelf, rot, ow, oh)
                    break
            if spot:
                break
        if spot is None:
            # a new shelf: lay the part flat (lowest height) where it fits
            flat = sorted(orients, key=lambda o: (round(o[2], 6), o[0]))
            for si, sh in enumerate(shelves):
                top = sum(s[1] + spacing for s in sh)
                for rot, ow, oh in flat:
                    if ow <= uw + 1e-9 and top + oh <= uh + 1e-9:
                        shelf = [top, oh, 0.0]
                        sh.append(shelf)
                        spot = (si, shelf, rot, ow, oh)
                        break
                if spot:
                    break
        if spot is None:
            sheets.append(StockSheet(len(sheets), W, H))
            shelves.append([])
            for rot, ow, oh in sorted(orients, key=lambda o: (round(o[2], 6), o[0])):
                if ow <= uw + 1e-9 and oh <= uh + 1e-9:
                    shelf = [0.0, oh, 0.0]
                    shelves[-1].append(shelf)
                    spot = (len(sheets) - 1, shelf, rot, ow, oh)
                    break
        si, shelf, rot, ow, oh = spot
        x, y = spacing + shelf[2], spacing + shelf[0]
        shelf[2] += ow + spacing
        minx, miny, maxx, maxy = pp.bounds
        if rot:
            # (x, y) -> (-y, x): the box's lower-left becomes (-maxy, minx)
            dx, dy = x + maxy, y - minx
        else:
            dx, dy = x - minx, y - miny
        stock = sheets[si]
        stock.placements.append(Placement(part.id, si, x, y, rot, ow, oh, dx, dy))
        stock.paths[part.id] = _transform(pp, rot, dx, dy)
    return sheets


def cut_length(paths):
    """mm of cutting (loops and perforations) and of engraving."""
    cut = 0.0
    for lp in paths.cut:
        for s in lp:
            if s[0] == "line":
                cut += math.dist(s[1], s[2])
            elif s[0] == "arc":
                cut += s[2] * arc_sweep(s)
            else:
                cut += 2 * math.pi * s[2]
    for pl in paths.perforate:
        cut += sum(math.dist(pl[i], pl[i + 1]) for i in range(len(pl) - 1))
    eng = 0.0
    for pl in paths.engrave:
        eng += sum(math.dist(pl[i], pl[i + 1]) for i in range(len(pl) - 1))
    return cut, eng
