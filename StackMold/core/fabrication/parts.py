"""Every physical part of the mold as an exact solid in the mold frame,
with the flat profile the laser cuts (or None for printed/cast parts).

Sheets S_k = R - C_k (minus vents, sprues, bracket slots, fixture
cut-outs with their print clearance and the key corner), one part per
piece, engraved on the face that touches no cast; props (element shrunk
by prop_fit, with a hook hole when they sit deep); dissolvable fills;
brackets (C-clamps sized to each cast's stack, with a wedge that takes up
the stock tolerance); the finger-jointed alignment box with its key post;
fixtures for embedded components.

Profiles live in the part's own flat frame: sheets and props in mold xy,
vertical plates (box walls, brackets) in their plate coordinates. The
exact OCP face is kept next to the shapely geometry so arcs stay arcs.
A part with only straight edges and round holes (every part cut from mesh
sections) keeps that as a FlatFace instead, and its face and solid are made
from it on first use: the laser files need no OCCT, FreeCAD and STEP get
the same exact solid.
"""

import math
from dataclasses import dataclass, field

import shapely
from shapely.geometry import Polygon, LineString, Point, box
from shapely.ops import unary_union, polylabel
from shapely.prepared import prep

from ..errors import StackMoldError
from ..model import polygons
from ..progress import NULL, Cancelled
from .. import occ
from . import labels as L
from .fixtures import make_fixture

S = occ.lazy("solids")

KIND_COLORS = {
    "sheet": "#c8a878", "prop": "#9aa0a8", "bracket": "#7a5a3a", "box_base": "#d9c9a3",
    "box_wall": "#d9c9a3", "fixture": "#3a9a4a", "insert": "#5a7ac0",
    "wedge": "#7a5a3a", "box_key": "#d9c9a3",
    "pin": "#a0a4a8", "bar": "#c8a878",      # bright steel; the bar is sheet stock
}
LABEL_HEIGHTS = (5.0, 3.5, 2.5, 1.5)   # mm, tried largest first
SMALL_TEXT = 1.8                       # mm, the second engraved line on sheets
HOOK = 6.0                             # mm, bracket jaw reach beyond its stem
JAW = 5.0                              # mm, bracket jaw height
PERFORATION = (3.0, 2.0)               # mm cut, mm bridge


class FlatFace:
    """A planar region bounded by straight edges, with round holes: pieces
    [(shapely Polygon, [(x, y, r) holes])]. As exact as the OCP face made
    from it, which is built only when asked for."""
    __slots__ = ("pieces", "_face")

    def __init__(self, pieces):
        self.pieces = [(g, [tuple(c) for c in circles]) for g, circles in pieces]
        self._face = None

    @classmethod
    def of(cls, geom, circles=()):
        """The pieces of a shapely geometry, each round hole (x, y, r) in
        the piece around its centre."""
        pieces = [(g, []) for g in _polys(geom)]
        for x, y, r in circles:
            home = next((cs for g, cs in pieces if g.contains(Point(x, y))), None)
            if home is None:
                raise ValueError(f"round hole at ({x:g}, {y:g}) lies in no piece")
            home.append((x, y, r))
        return cls(pieces)

    @property
    def area(self):
        return sum(g.area - sum(math.pi * r * r for _, _, r in cs) for g, cs in self.pieces)

    def face(self):
        if self._face is None:
            fs = [S.polygon_face(g, circles=cs) for g, cs in self.pieces]
            self._face = fs[0] if len(fs) == 1 else S.compound(fs)
        return self._face


def _face(f):
    """The OCP face of an OCP face or a FlatFace."""
    return f.face() if isinstance(f, FlatFace) else f


class Deferred:
    """A solid to build on first use: fn(*args), fn a function of occ.solids
    named by a string (naming it does not load OCP) or any callable;
    FlatFace arguments become their OCP faces."""
    __slots__ = ("fn", "args")

    def __init__(self, fn, *args):
        self.fn, self.args = fn, args

    def build(self):
        fn = getattr(S, self.fn) if isinstance(self.fn, str) else self.fn
        return fn(*(_face(a) for a in self.args))


class Profile:
    """What the laser sees: the region to cut out (shapely, flat frame),
    its exact face (an OCP face, or a FlatFace when every edge is straight
    bar round holes), and lines to engrave or perforate."""

    def __init__(self, geom, face=None, engrave=None, perforate=None, thickness=3.0):
        self.geom = geom
        self._face = face
        self.engrave = list(engrave or [])
        self.perforate = list(perforate or [])
        self.thickness = thickness

    @property
    def flat(self):
        """The FlatFace, or None when the face has curved edges."""
        return self._face if isinstance(self._face, FlatFace) else None

    @property
    def face(self):
        """The OCP face (built from the FlatFace on first use)."""
        return _face(self._face)

    @property
    def exact(self):
        return self._face is not None


class MoldPart:
    def __init__(self, id, kind, label, layer, material, color, shape, profile=None, extra=None):
        self.id = id
        self.kind = kind          # sheet prop bracket box_base box_wall fixture insert dissolvable
        self.label = label
        self.layer = layer
        self.material = material
        self.color = color
        self._shape = shape       # OCP TopoDS_Shape in the mold frame, or a Deferred one
        self.profile = profile
        self.extra = dict(extra or {})

    def __repr__(self):
        return f"MoldPart({self.id!r}, {self.kind!r})"

    @property
    def shape(self):
        if isinstance(self._shape, Deferred):
            self._shape = self._shape.build()
        return self._shape

    @property
    def name(self):
        return L.part_name(self)

    @property
    def laser(self):
        return self.profile is not None

    @property
    def small(self):
        return bool(self.extra.get("small"))


@dataclass
class Mold:
    parts: list
    thickness: float
    outline: object
    casts: list = field(default_factory=list)      # one dict per cast (see _casts)
    vents: list = field(default_factory=list)
    stack_heights: list = field(default_factory=list)
    fixtures: dict = field(default_factory=dict)   # component id -> Fixture
    warnings: list = field(default_factory=list)
    history: list = field(default_factory=list)    # StackState per plan step
    _brep: dict = field(default_factory=dict, repr=False)

    def part(self, pid):
        for p in self.parts:
            if p.id == pid:
                return p
        raise KeyError(pid)

    def by_kind(self, *kinds):
        return [p for p in self.parts if p.kind in kinds]

    def laser_parts(self):
        return [p for p in self.parts if p.profile is not None]

    def print_parts(self):
        return [p for p in self.parts if p.kind in ("fixture", "insert")]

    def sheets_of_layer(self, k):
        return [p for p in self.parts if p.kind == "sheet" and p.layer == k]

    def brep(self, part):
        """BREP text of the part's solid (what FreeCAD's Part feature loads)."""
        if isinstance(part, str):
            part = self.part(part)
        if part.id not in self._brep:
            self._brep[part.id] = S.brep_text(part.shape)
        return self._brep[part.id]


# ------------------------------------------------------------ plan replay

@dataclass
class StackState:
    index: int
    step: dict
    h_before: int
    h_after: int
    before: dict      # element id -> empty | prop | liquid | solid
    after: dict


def stack_history(plan):
    """The stack height and every element's state around each step."""
    state = {e.id: "empty" for e in plan.instance.elements()}
    h = 0
    out = []
    for i, step in enumerate(plan.steps):
        before, hb = dict(state), h
        op = step.get("op")
        if op in ("add_sheets", "remove_sheets"):
            h = int(step.get("to", h))
        elif op == "insert_prop":
            state[step["element"]] = "prop"
        elif op == "remove_prop":
            state[step["element"]] = "empty"
        elif op == "cast":
            for eid in step.get("elements", []):
                state[eid] = "liquid"
        elif op == "cure":
            for eid, s in state.items():
                if s == "liquid":
                    state[eid] = "solid"
        out.append(StackState(i, step, hb, h, before, dict(state)))
    return out


# ----------------------------------------------------------------- helpers

_polys = polygons


def _lines(geom):
    if geom is None or geom.is_empty:
        return []
    if isinstance(geom, LineString):
        return [geom]
    out = []
    for g in getattr(geom, "geoms", []):
        out.extend(_lines(g))
    return out


def place_label(region, text, heights=LABEL_HEIGHTS, pad=0.8, prefer=None):
    """Engraving strokes of `text` inside `region` (largest height that
    fits) and the box it takes, or (None, None) when nothing fits.
    Tries the preferred point, the pole of inaccessibility of the largest
    pieces, then a scan of the region, lowest row first."""
    import numpy as np
    if region is None or region.is_empty:
        return None, None
    inner = region.buffer(-pad, join_style=2)
    if inner.is_empty:
        return None, None
    shapely.prepare(inner)
    pieces = sorted(_polys(inner), key=lambda g: -g.area)
    minx, miny, maxx, maxy = inner.bounds
    for h in heights:
        w, _ = L.text_size(text, h)
        if maxx - minx < w or maxy - miny < h:
            continue
        xs, ys = [], []
        if prefer is not None:
            xs.append(prefer[0] - w / 2)
            ys.append(prefer[1] - h / 2)
        for g in pieces[:3]:
            if g.area < w * h:
                continue
            c = polylabel(g, tolerance=max(0.1, h / 4))
            xs.append(c.x - w / 2)
            ys.append(c.y - h / 2)
        # the few preferred spots first: they usually fit, and the scan
        # below (up to 1600 boxes) would pick the same one
        for x, y in zip(xs, ys):
            b = box(x, y, x + w, y + h)
            if inner.contains(b):
                return L.text_strokes(text, h, x, y), b
        step = max(h / 2, (maxx - minx) / 40, (maxy - miny) / 40)
        gx = np.arange(minx, maxx - w + 1e-9, step)
        gy = np.arange(miny, maxy - h + 1e-9, step)
        if len(gx) and len(gy):
            yy, xx = np.meshgrid(gy, gx, indexing="ij")
            xs = np.concatenate([np.asarray(xs, float), xx.ravel()])
            ys = np.concatenate([np.asarray(ys, float), yy.ravel()])
        else:
            xs, ys = np.asarray(xs, float), np.asarray(ys, float)
        if not len(xs):
            continue
        boxes = shapely.box(xs, ys, xs + w, ys + h)
        ok = np.flatnonzero(shapely.contains(inner, boxes))
        if len(ok):
            i = int(ok[0])
            x, y = float(xs[i]), float(ys[i])
            return L.text_strokes(text, h, x, y), box(x, y, x + w, y + h)
    return None, None


def _grid_lines(piece, spacing, keep_out):
    """Break-away lines of the frame piece: a grid clipped to the piece,
    clear of its edges, slots, vents and label."""
    if spacing <= 0:
        return []
    area = piece.buffer(-1.0, join_style=2)
    if keep_out is not None and not keep_out.is_empty:
        area = area.difference(keep_out)
    if area.is_empty:
        return []
    minx, miny, maxx, maxy = piece.bounds
    lines = []
    x = math.floor(minx / spacing + 1) * spacing
    while x < maxx:
        lines.append(LineString([(x, miny - 1), (x, maxy + 1)]))
        x += spacing
    y = math.floor(miny / spacing + 1) * spacing
    while y < maxy:
        lines.append(LineString([(minx - 1, y), (maxx + 1, y)]))
        y += spacing
    out = []
    for ln in lines:
        out.extend(s for s in _lines(ln.intersection(area)) if s.length > 2.0)
    return out


def _dashes(lines, cut, gap):
    out = []
    for ln in lines:
        d = 0.0
        while d < ln.length:
            e = min(d + cut, ln.length)
            if e - d > 0.2:
                from shapely.ops import substring
                out.append(substring(ln, d, e))
            d = e + gap
    return out


def _faces_with_vents(pieces, vent_polys, vent_circles, partial=False):
    """FlatFaces of the shapely pieces with every vent, a hole of its own
    in a piece, as an exact circle. None when a vent merged with another
    boundary (the boolean cut then shapes it), unless `partial`: then that
    vent stays the 64-gon it is in the polygon, 0.002 mm off the circle
    for a 3 mm vent, well inside the chordal tolerance of mesh sections."""
    if len(vent_polys) != len(vent_circles):
        return None
    found = 0
    faces = []
    for g in pieces:
        rings, circles = [], []
        interiors = list(g.interiors)
        for i, ring in enumerate(interiors):
            hole = Polygon(ring)
            hit = None
            for vp, (x, y, r) in zip(vent_polys, vent_circles):
                if abs(hole.area - vp.area) <= 1e-6 * vp.area and \
                        hole.centroid.distance(Point(x, y)) < 1e-6 and hole.symmetric_difference(vp).area < 1e-6 * vp.area:
                    # the true circle bulges past its 64-gon: it must stay
                    # clear of the piece's other rings
                    c = Point(x, y)
                    others = [g.exterior] + interiors[:i] + interiors[i + 1:]
                    if all(c.distance(other) > r + VENT_CLEAR for other in others):
                        hit = (x, y, r)
                    break
            if hit is None:
                rings.append(ring)
            else:
                circles.append(hit)
        found += len(circles)
        faces.append(FlatFace([(Polygon(g.exterior, rings), circles)]))
    return faces if partial or found == len(vent_circles) else None


def _same_piece(face, geom_pieces, used):
    """The shapely piece that matches the OCP face (bbox and area)."""
    b = S.bbox(face)
    a = S.area(face)
    best, best_d = None, None
    for i, g in enumerate(geom_pieces):
        if i in used:
            continue
        gb = g.bounds
        d = abs(gb[0] - b[0]) + abs(gb[1] - b[1]) + abs(gb[2] - b[3]) + abs(gb[3] - b[4])
        d += abs(g.area - a) / max(a, 1.0)
        if best_d is None or d < best_d:
            best, best_d = i, d
    return best, best_d


def _element_face(e):
    """The element's exact OCP face, or a FlatFace of its polygon."""
    if e.brep:
        faces = S.faces_from_brep(e.brep)
        if faces:
            return faces[0] if len(faces) == 1 else S.compound(faces)
    return FlatFace.of(_untouched(e.polygon))


def _cavity_faces(layer, min_feature=0.5):
    """Faces to cut out of the outline for layer's cavity, and whether any
    of them is exact (curved edges kept).

    Straight-edged elements are as exact as their polygons, so they are
    merged in shapely; curved faces are kept as they are. Polygon elements
    filling a hole of a curved face (a dissolvable fill inside the object)
    close that hole instead of being cut against the curve: the near-
    coincident edges of a curve and its chords are slow and leave slivers.
    """
    curved, polygonal = [], []
    have_brep = any(e.brep for e in layer.elements)
    if have_brep:
        for e in layer.elements:
            fs = S.faces_from_brep(e.brep) if e.brep else []
            if fs and not all(S.is_polygonal(f) for f in fs):
                curved.extend(fs)
            else:
                polygonal.append(e.polygon)
    elif layer.cavity_brep:
        fs = S.faces_from_brep(layer.cavity_brep)
        if fs:
            return fs, not all(S.is_polygonal(f) for f in fs), []
        polygonal = [e.polygon for e in layer.elements]
    else:
        polygonal = [e.polygon for e in layer.elements]
    if not curved:
        u = unary_union(polygonal) if polygonal else Polygon()
        return [S.polygon_face(g) for g in _polys(u)], False, []
    poly_union = unary_union(polygonal) if polygonal else Polygon()
    filled, islands, tools = [], [], []
    for f in curved:
        inners = S.inner_wires(f)
        keep = []
        for w in inners:
            pts = S.wire_points(w, 0.05)
            ring = Polygon(pts) if len(pts) >= 3 else Polygon()
            if not ring.is_valid:
                ring = ring.buffer(0)
            if (not ring.is_empty and not poly_union.is_empty
                    and ring.intersection(poly_union).area > 0.01 * ring.area):
                filled.append(ring)
                # what the fill leaves of the hole is sheet again (an island)
                islands += [g for g in _polys(ring.difference(poly_union)) if not _sliver(g, min_feature)]
            else:
                keep.append(w)
        tools.append(S.face_from_wires(f, S.outer_wire(f), keep) if len(keep) < len(inners) else f)
    if filled:
        cover = unary_union(filled).buffer(0.1, join_style=2)
        polygonal = [g for g in polygonal if not cover.contains(g)]
    if polygonal:
        tools += [S.polygon_face(g) for g in _polys(unary_union(polygonal))]
    return tools, True, [S.polygon_face(g) for g in islands]


def _check(progress, done, message):
    if progress.report(done, message) is False:
        raise Cancelled(message)


# --------------------------------------------------------------- the build

class _Builder:
    def __init__(self, plan, layered, options, progress):
        self.plan = plan
        self.inst = plan.instance
        self.layered = layered
        self.o = options
        self.progress = progress or NULL
        self.t = float(self.inst.sheet_thickness)
        self.R = self.inst.outline
        self.emap = self.inst.element_map()
        self.cav = [self.inst.cavity(k) for k in range(len(self.inst.layers))]
        self.warnings = []
        self.history = stack_history(plan)
        self.sheet_holes = {k: [] for k in range(len(self.inst.layers))}    # shapely
        self.sheet_hole_circles = {k: [] for k in range(len(self.inst.layers))}   # (x, y, r)
        self.prop_vents = {}         # element id -> [(x, y)]
        self.vents = []

    # -- vents ---------------------------------------------------------
    def _vents(self):
        o, inst = self.o, self.inst
        planned = (self.plan.extra or {}).get("vents")
        if isinstance(planned, list):
            return self._planned_vents(planned)     # mold-model/2: the plan places them (rule 3)
        r = o.vent_diameter / 2
        n = len(inst.layers)
        seen = set()
        cast_no = 0
        for st in self.history:
            if st.step.get("op") != "cast":
                continue
            cast_no += 1
            h = st.h_before
            listed = set(st.step.get("elements", []))
            for eid in st.step.get("elements", []):
                e = self.emap.get(eid)
                if e is None or e.layer + 1 >= min(h, n):
                    continue
                k = e.layer
                filled = [x.polygon for x in inst.layers[k + 1].elements
                          if st.before.get(x.id) in ("prop", "solid")]
                open_above = self.cav[k + 1].difference(unary_union(filled)) if filled else self.cav[k + 1]
                ceiling = e.polygon.difference(open_above)
                for piece in sorted(_polys(ceiling), key=lambda g: (round(g.bounds[1], 3), round(g.bounds[0], 3))):
                    if piece.area <= max(inst.eps_area, 0.05):
                        continue
                    pt = polylabel(piece, tolerance=0.05)
                    # a ceiling narrower than the vent is a rim along the
                    # opening above: the air slips out there, and a hole
                    # would cut into the compartment's wall
                    if piece.boundary.distance(pt) < r:
                        continue
                    key = (round(pt.x, 3), round(pt.y, 3), k)
                    if key in seen:
                        continue
                    seen.add(key)
                    self._vent_pipe(cast_no, e, pt, h, listed, st.before, r)

    def _vent_pipe(self, cast_no, e, pt, h, listed, state, r):
        through, blocked = [], None
        for j in range(e.layer + 1, min(h, len(self.inst.layers))):
            if not self.cav[j].contains(pt):
                through.append(("sheet", j))
                continue
            hit = next((x for x in self.inst.layers[j].elements if x.polygon.contains(pt)), None)
            if hit is None:
                through.append(("sheet", j))     # on a cavity edge: treat as sheet
                continue
            s = state.get(hit.id)
            if s == "prop":
                through.append(("prop", hit.id))
                continue
            if hit.id in listed:
                break                            # opens into the same pour
            blocked = hit.id
            break
        vent = {"cast": cast_no, "element": e.id, "layer": e.layer,
                "x": round(pt.x, 4), "y": round(pt.y, 4), "diameter": self.o.vent_diameter,
                "through": [f"{a}:{b}" for a, b in through]}
        if blocked:
            vent["blocked_by"] = blocked
            self.warnings.append(f"vent over {e.id} (cast {cast_no}) would open into {blocked}; "
                                 f"drill it by hand after that cast or reorient the model")
            self.vents.append(vent)
            return
        self.vents.append(vent)
        circle = Point(pt.x, pt.y).buffer(r, quad_segs=16)
        for kind, ref in through:
            if kind == "sheet":
                self.sheet_holes[ref].append(circle)
                self.sheet_hole_circles[ref].append((pt.x, pt.y, r))
            else:
                self.prop_vents.setdefault(ref, []).append((pt.x, pt.y))

    def _planned_vents(self, planned):
        """The plan's vents (castability rule 3): a pipe through every sheet
        and prop above its ceiling, and through props left standing on top."""
        casts = {}
        for st in self.history:
            if st.step.get("op") == "cast":
                casts[st.index] = len(casts) + 1
        n = len(self.inst.layers)
        for v in planned:
            st = self.history[v["cast"]] if 0 <= v.get("cast", -1) < len(self.history) else None
            e = self.emap.get(v.get("element"))
            if st is None or e is None or st.index not in casts:
                continue
            pt = Point(float(v["xy"][0]), float(v["xy"][1]))
            r = float(v.get("diameter", self.o.vent_diameter)) / 2
            self._vent_pipe(casts[st.index], e, pt, st.h_before, set(st.step.get("elements", [])), st.before, r)
            for j in range(max(st.h_before, e.layer + 1), n):
                hit = next((x for x in self.inst.layers[j].elements if x.polygon.contains(pt)), None)
                if hit is None or st.before.get(hit.id) != "prop":
                    break
                self.prop_vents.setdefault(hit.id, []).append((pt.x, pt.y))

    # -- sprues (rule 2) ------------------------------------------------
    def _sprues(self):
        """Pour holes the plan declares (`sprues`: id, cast, xy, diameter,
        layers [first, last]): a round hole in every sheet they cross, or
        in the prop standing there at that cast; the pour fills them and
        they are trimmed at demold like the vents."""
        # a plan read back from its file keeps unknown top-level keys on the instance
        sprues = ((getattr(self.plan, "extra", None) or {}).get("sprues")
                  or (getattr(self.inst, "extra", None) or {}).get("sprues") or [])
        self.sprues = []
        for sp in sprues:
            try:
                x, y = (float(v) for v in sp["xy"])
                r = float(sp["diameter"]) / 2
                first, last = (int(v) for v in sp["layers"])
            except (KeyError, TypeError, ValueError):
                raise StackMoldError(f"sprue {sp.get('id', '?') if isinstance(sp, dict) else sp!r} lacks xy, "
                                     "diameter or layers", "plan the instance again") from None
            ci = sp.get("cast")      # the index of its cast in the plan's steps
            state = (self.history[ci].before if isinstance(ci, int) and 0 <= ci < len(self.history)
                     and self.history[ci].step.get("op") == "cast" else {})
            pt = Point(x, y)
            circle = pt.buffer(r, quad_segs=16)
            for k in range(max(0, first), min(last, len(self.inst.layers) - 1) + 1):
                hit = next((e for e in self.inst.layers[k].elements if e.polygon.contains(pt)), None)
                if hit is not None and state.get(hit.id) == "prop":
                    self.prop_vents.setdefault(hit.id, []).append((x, y))
                elif not self.cav[k].contains(pt):
                    self.sheet_holes[k].append(circle)
                    self.sheet_hole_circles[k].append((x, y, r))
            self.sprues.append(dict(sp))

    # -- bracket slots -------------------------------------------------
    def _slots(self):
        o, t = self.o, self.t
        minx, miny, maxx, maxy = self.R.bounds
        foot = unary_union([c for c in self.cav if not c.is_empty])
        fminx, fminy, fmaxx, fmaxy = foot.bounds if not foot.is_empty else (minx, miny, maxx, maxy)
        # brackets stay clear of the model, the vents and the fixtures' cut-outs
        taken = [foot.buffer(1.0, join_style=2)]
        taken += [c.buffer(1.0) for holes in self.sheet_holes.values() for c in holes]
        taken += [c.buffer(1.0, join_style=2) for cs in self.cutouts.values() for c in cs]
        keep = self.R.buffer(-0.8, join_style=2).difference(unary_union(taken))
        pkeep = prep(keep)
        w = o.bracket_width
        clr = o.clearance
        slot_len = w + HOOK + clr
        span = slot_len + HOOK            # slot plus the jaw resting beyond it
        self.slots = []
        sides = [  # name, start, along, inward, length, gap to the model
            ("bottom", (minx, miny), (1, 0), (0, 1), maxx - minx, fminy - miny),
            ("right", (maxx, miny), (0, 1), (-1, 0), maxy - miny, maxx - fmaxx),
            ("top", (maxx, maxy), (-1, 0), (0, -1), maxx - minx, maxy - fmaxy),
            ("left", (minx, maxy), (0, -1), (1, 0), maxy - miny, fminx - minx),
        ]
        for name, start, u, nin, length, gap in sides:
            if gap < t + clr + 2.0:
                self.warnings.append(f"no room for brackets on the {name} side ({gap:.1f} mm of margin); "
                                     f"give a margin of at least {t + clr + 3:.0f} mm")
                continue
            count = max(1, int(math.ceil(length / 100.0)))
            inset = min(gap / 2, max(t, 5.0))
            for i in range(count):
                mid = length * (i + 0.5) / count
                a = mid - span / 2
                if a < 2.0 or a + span > length - 2.0:
                    continue
                cx = start[0] + u[0] * a + nin[0] * inset
                cy = start[1] + u[1] * a + nin[1] * inset
                ex, ey = cx + u[0] * slot_len, cy + u[1] * slot_len
                half = (t + clr) / 2
                corners = [(cx + nin[0] * s * half, cy + nin[1] * s * half) for s in (-1, 1)]
                rect = Polygon([corners[0], corners[1],
                                (corners[1][0] + u[0] * slot_len, corners[1][1] + u[1] * slot_len),
                                (corners[0][0] + u[0] * slot_len, corners[0][1] + u[1] * slot_len)])
                rect = Polygon(rect.exterior.coords) if rect.is_valid else rect.buffer(0)
                jaw_end = (cx + u[0] * span, cy + u[1] * span)
                reach = LineString([(cx, cy), jaw_end]).buffer(half, cap_style=2)
                if not pkeep.contains(reach):
                    self.warnings.append(f"bracket {len(self.slots) + 1} on the {name} side left out: "
                                         f"the model comes too close to the outline there")
                    continue
                self.slots.append({"side": name, "start": (cx, cy), "u": u, "inward": nin,
                                   "rect": rect, "room": length - a - 2.0})
        if not self.slots:
            self.warnings.append("the mold has no brackets; clamp the stack by hand")
        self.slot_geom = unary_union([s["rect"] for s in self.slots]) if self.slots else Polygon()

    # -- fixtures ------------------------------------------------------
    def _fixtures(self):
        self.fixtures = {}
        self.cutouts = {k: [] for k in range(len(self.inst.layers))}
        specs = {c.id: c for c in (self.layered.components if self.layered else [])}
        planned = {c.id for c in self.inst.components}
        for cid in sorted(set(specs) | planned):
            spec = specs.get(cid)
            if spec is None:
                self.warnings.append(f"component {cid} has no placement (point, normal); "
                                     "its fixture is not made")
                continue
            fx = make_fixture(spec, self.inst, L.fixture_id(cid))
            self.fixtures[cid] = fx
            booked = next((tuple(c.layers) for c in self.inst.components if c.id == cid), None)
            if booked is not None and booked != tuple(fx.layers):
                # the plan inserts the component when its booked layers are placed
                self.warnings.append(
                    f"component {cid}: the plan books layers {booked[0] + 1}-{booked[1] + 1}, its fixture "
                    f"crosses layers {fx.layers[0] + 1}-{fx.layers[1] + 1}")
            pc = _threshold(self.o, "print_clearance")     # rule 7: printed parts need play
            for k, poly in fx.cutouts.items():
                self.cutouts[k].append(poly.buffer(pc, join_style=2) if pc > 0 else poly)
        self._pin_holes()

    def _pin_holes(self):
        """Each pin of the plan (castability rule 5) is a hole in every
        sheet piece it crosses and, anchored in the base, in the base plate."""
        self.pins = list(self.inst.extra.get("pins") or [])
        self.base_pin_holes = []
        for pin in self.pins:
            disc = Point(float(pin["xy"][0]), float(pin["xy"][1])).buffer(0.5 * float(pin["diameter"]), 16)
            a, b = int(pin["layers"][0]), int(pin["layers"][-1])
            for k in range(max(a, 0), min(b, len(self.inst.layers) - 1) + 1):
                self.cutouts[k].append(disc)
            if pin.get("anchor") == "base plate":
                self.base_pin_holes.append(disc)

    # -- sheets --------------------------------------------------------
    def _sheets(self, parts):
        o, t, inst = self.o, self.t, self.inst
        n = len(inst.layers)
        self.key = _key_corner(self.R, unary_union(self.cav))
        for k, layer in enumerate(inst.layers):
            holes = self.sheet_holes[k] + self.cutouts[k] + ([self.key] if self.key is not None else [])
            plain = self.R.difference(self.cav[k])
            geom = plain
            extra_holes = unary_union(holes + [self.slot_geom]) if (holes or self.slots) else Polygon()
            if not extra_holes.is_empty:
                geom = geom.difference(extra_holes)
            geom = _untouched(geom)
            holes_area = plain.area - geom.area
            # the solid has true circles: count a vent wholly in the sheet as pi r^2
            for c in self.sheet_holes[k]:
                if c.within(plain):
                    holes_area += math.pi * (o.vent_diameter / 2) ** 2 - c.area
            pieces = [g for g in _polys(geom) if not _sliver(g, o.min_feature)]
            has_brep = bool(layer.cavity_brep) or any(e.brep for e in layer.elements)
            faces, exact, islands = _cavity_faces(layer, o.min_feature) if has_brep else (None, False, [])
            # straight cavity edges: the polygons are the profile, bar the
            # vents, which become true circles without a boolean
            fast = None if exact or islands else \
                _faces_with_vents(pieces, self.sheet_holes[k], self.sheet_hole_circles[k], partial=not has_brep)
            face_pieces = []
            try:
                if fast is not None:
                    face_pieces = fast
                else:
                    if faces is None:
                        faces, exact, islands = _cavity_faces(layer, o.min_feature)
                    r_face = S.polygon_face(self.R)
                    hole_tools = [S.circle_face(x, y, r) for x, y, r in self.sheet_hole_circles[k]] + \
                        [S.polygon_face(sl["rect"]) for sl in self.slots] + \
                        [S.polygon_face(c) for c in self.cutouts[k]] + \
                        ([S.polygon_face(self.key)] if self.key is not None else [])
                    if islands:
                        res = S.compound(S.faces_of(S.cut(r_face, faces)) + islands)
                        res = S.cut(res, hole_tools)
                    else:
                        res = S.cut(r_face, faces + hole_tools)
                    res = S.unify(res)
                    # slivers between an exact edge and its polygon neighbour are
                    # thinner than anything the laser can cut: they are cavity
                    face_pieces = [f for f in S.faces_of(res) if not _sliver_face(f, o.min_feature)]
            except Exception:
                face_pieces = []
            matched = {}
            if fast is not None:
                matched = dict(enumerate(fast))      # made from the pieces, in their order
            elif len(face_pieces) == len(pieces):
                used = set()
                for f in face_pieces:
                    i, d = _same_piece(f, pieces, used)
                    if i is None or d > 0.5 + 2 * o.chordal_tolerance:
                        matched = {}
                        break
                    used.add(i)
                    matched[i] = f
            if not matched and pieces:
                if face_pieces:
                    self.warnings.append(f"sheet {L.sheet_label(k)}: exact profile did not match "
                                         "its polygon; cut from the polygon")
                exact = False
            border = self.R.exterior
            order = sorted(range(len(pieces)), key=lambda i: (
                0 if pieces[i].distance(border) < 1e-6 else 1, -round(pieces[i].area, 3) if
                pieces[i].distance(border) < 1e-6 else 0,
                round(pieces[i].bounds[1], 3), round(pieces[i].bounds[0], 3)))
            for num, i in enumerate(order):
                piece = pieces[i]
                face = matched.get(i)
                if face is None:
                    face = FlatFace.of(piece)
                frame = piece.distance(border) < 1e-6
                label = L.sheet_label(k, num)
                # rule 6: engrave only where this face touches no cast
                above = self.cav[k + 1] if k + 1 < n else None
                below = self.cav[k - 1] if k > 0 else None
                side, free = L.engraving_face(piece, above, below)
                strokes, lbox = place_label(free, label)
                engrave = list(_face_strokes(strokes, lbox, side) or [])
                keep_out = lbox.buffer(1.0) if lbox is not None else None
                if strokes and num == 0:
                    small = f"Z{layer.z0:g}-{layer.z1:g}"
                    s2, b2 = place_label(free.difference(lbox.buffer(0.8)), small, heights=(SMALL_TEXT,))
                    if s2:
                        engrave += _face_strokes(s2, b2, side)
                        keep_out = keep_out.union(b2.buffer(1.0))
                perforate = []
                if frame and o.grid_mode != "off":
                    cast_side = piece.difference(free if o.grid_mode == "engrave" else
                                                 L.through_free(piece, above, below))
                    avoid = [g for g in (keep_out, None if extra_holes.is_empty else extra_holes.buffer(1.0),
                                         None if cast_side.is_empty else cast_side) if g is not None]
                    ko = unary_union(avoid) if avoid else None
                    grid = _grid_lines(piece, o.grid_spacing, ko)
                    if o.grid_mode == "perforate":
                        perforate = _dashes(grid, *PERFORATION)
                    else:
                        engrave += grid
                solid = Deferred("prism", face, layer.z0, layer.z1 - layer.z0)
                parts.append(MoldPart(
                    L.sheet_id(k, num), "sheet", label, k, None, KIND_COLORS["sheet"], solid,
                    Profile(piece, face, engrave, perforate, layer.z1 - layer.z0),
                    {"piece": num, "frame": frame, "small": strokes is None,
                     "engraved_face": side if (engrave or perforate) else None,
                     "holes_area": holes_area if num == 0 else 0.0,
                     "exact": bool(exact and i in matched)}))
            _check(self.progress, k + 1, f"sheet {k + 1}/{n}")

    # -- props ---------------------------------------------------------
    def _props(self, parts):
        o = self.o
        used = []
        for st in self.history:
            if st.step.get("op") == "insert_prop" and st.step.get("element") not in used:
                used.append(st.step.get("element"))
        for eid in used:
            e = self.emap.get(eid)
            if e is None:
                raise StackMoldError(f"the plan inserts a prop for unknown element '{eid}'",
                                     "plan the instance again")
            layer = self.inst.layers[e.layer]
            # rule 7: the prop slides into its compartment with prop_fit per
            # side; the laser path lies kerf/2 outside it (nesting)
            shrink = _threshold(o, "prop_fit")
            geom = _untouched(e.polygon.buffer(-shrink, join_style=2) if shrink > 0 else e.polygon)
            if geom.is_empty:
                # a sliver narrower than its fit: cut as drawn, the beam
                # takes what it takes (the slicer has warned about it)
                self.warnings.append(f"prop {L.prop_label(eid)} is narrower than twice its fit ({shrink:g} mm) and is "
                                     "cut without clearance; block that sliver by hand if it burns away")
                shrink = 0.0
                geom = _untouched(e.polygon)
            vents = list(self.prop_vents.get(eid, []))
            n_vents = len(vents)
            pull, depth = _pull(self, e, geom, vents)
            if pull is not None:
                vents.append(pull)      # a hook hole, cut like a vent
            r = o.vent_diameter / 2
            vent_geom = unary_union([Point(x, y).buffer(r, quad_segs=16) for x, y in vents]) if vents else None
            face, exact = (None, False) if e.brep else (_flat_prop(geom, vents, r), False)
            if e.brep:
                face, exact = _element_face(e), True
                if shrink > 0:
                    fs = S.faces_of(_face(face))
                    off = _shrunk_face(fs[0], shrink) if len(fs) == 1 else None
                    face = off if off is not None else S.polygon_face(_largest(geom))
                    exact = exact and off is not None
                if vents:
                    face = S.cut(_face(face), [S.circle_face(x, y, r) for x, y in vents])
                    fs = S.faces_of(face)
                    face = fs[0] if len(fs) == 1 else S.compound(fs)
                if not S.faces_of(_face(face)):
                    face = None
            if vent_geom is not None:
                geom = geom.difference(vent_geom)
            label = L.prop_label(eid)
            # rule 6: the label faces a sheet or the air, never the cast
            n = len(self.inst.layers)
            side, free = L.engraving_face(geom, self.cav[e.layer + 1] if e.layer + 1 < n else None,
                                          self.cav[e.layer - 1] if e.layer > 0 else None)
            strokes, lbox = place_label(free, label)
            strokes = _face_strokes(strokes, lbox, side)
            m = self.inst.materials.get(e.material)
            solid = Deferred("prism", face, layer.z0, layer.z1 - layer.z0) if face is not None else \
                Deferred(_empty_shape)
            parts.append(MoldPart(
                L.prop_id(eid), "prop", label, e.layer, e.material, KIND_COLORS["prop"], solid,
                Profile(geom, face, list(strokes or []), [], layer.z1 - layer.z0),
                {"element": eid, "small": strokes is None, "exact": exact,
                 "engraved_face": side if strokes else None,
                 "vents": n_vents, "blocks": m.name if m else e.material,
                 "depth_mm": round(depth, 3), "pull": _pull_note(pull, depth, self.t)}))

    # -- dissolvable fills ---------------------------------------------
    def _dissolvable(self, parts):
        for e in self.inst.elements():
            if not self.inst.is_dissolvable(e.material):
                continue
            layer = self.inst.layers[e.layer]
            face = _element_face(e)
            solid = Deferred("prism", face, layer.z0, layer.z1 - layer.z0)
            m = self.inst.materials[e.material]
            area = face.area if isinstance(face, FlatFace) else S.area(face)
            vol = area * (layer.z1 - layer.z0)    # a prism: no need to integrate
            parts.append(MoldPart(
                L.dissolvable_id(e.id), "dissolvable", e.id, e.layer, e.material, m.color, solid, None,
                {"element": e.id, "volume_mm3": vol, "volume_ml": vol / 1000.0}))

    # -- brackets ------------------------------------------------------
    def _brackets(self, parts):
        o, t = self.o, self.t
        inst = self.inst
        z_base = inst.layers[0].z0
        heights = sorted({st.h_before for st in self.history if st.step.get("op") == "cast"})
        heights = [h for h in heights if 0 < h <= len(inst.layers)]
        self.stack_heights = heights
        w, clr = o.bracket_width, o.clearance
        tol = _threshold(o, "stock_tolerance")
        for h in heights:
            z_top = inst.layers[h - 1].z1
            # rule 7: real stock is t +- tol; the top jaw stands clear by the
            # whole range and a wedge driven under it takes up what is left
            grip = z_top - (z_base - t)
            jaw_y = z_top + tol * grip + WEDGE_THIN
            for i, s in enumerate(self.slots):
                x_stem = HOOK + clr / 2
                wedge = _wedge(grip, tol, s.get("room", 1e9) - x_stem - w)
                if wedge is None:
                    self.warnings.append(f"bracket {L.bracket_label(h, i)} has no room along the edge for its wedge: "
                                         "shim its top jaw with card until the stack is tight")
                    wedge = {"var": tol * grip, "h0": WEDGE_THIN, "jaw": HOOK, "grip_min": grip + tol * grip,
                             "grip_max": grip + tol * grip}
                y0, y1 = z_base - t - JAW, jaw_y + JAW
                x_tip = x_stem + w + wedge["jaw"]
                prof = unary_union([box(x_stem, y0, x_stem + w, y1),
                                    box(x_stem + w - 0.001, y0, x_stem + w + HOOK, z_base - t),
                                    box(x_stem + w - 0.001, jaw_y, x_tip, y1)])
                prof = _largest(prof.simplify(0.0005))
                face = FlatFace.of(prof)
                u = (float(s["u"][0]), float(s["u"][1]), 0.0)
                v = (0.0, 0.0, 1.0)
                nrm = (u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0])
                cx, cy = s["start"]
                origin = (cx - nrm[0] * t / 2, cy - nrm[1] * t / 2, 0.0)
                solid = Deferred("plate", face, t, origin, u, v)
                label = L.bracket_label(h, i)
                strokes, _ = place_label(box(x_stem, y0 + JAW + t, x_stem + w, z_top), label)
                if strokes is None:
                    strokes, _ = place_label(prof, label)
                parts.append(MoldPart(
                    L.bracket_id(h, i), "bracket", label, None, None, KIND_COLORS["bracket"], solid,
                    Profile(prof, face, list(strokes or []), [], t),
                    {"stack_height": h, "side": s["side"], "small": strokes is None,
                     "grip_mm": round(z_top - (z_base - t), 6),
                     "grip_min_mm": round(wedge["grip_min"], 6), "grip_max_mm": round(wedge["grip_max"], 6)}))
                if "length" not in wedge:
                    continue
                # the wedge, drawn where it sits on a stack of nominal stock
                xs = x_tip - wedge["length"] * wedge["var"] / (wedge["h1"] - wedge["h0"])
                wp = Polygon([(xs, z_top), (xs + wedge["length"], z_top),
                              (xs + wedge["length"], z_top + wedge["h1"]), (xs, z_top + wedge["h0"])])
                wid = "W" + L.bracket_id(h, i)[1:]
                ws, _ = place_label(wp, wid, heights=(2.5, 1.5))
                parts.append(MoldPart(
                    wid, "wedge", wid, None, None, KIND_COLORS["bracket"],
                    Deferred("plate", FlatFace.of(wp), t, origin, u, v),
                    Profile(wp, FlatFace.of(wp), list(ws or []), [], t),
                    {"stack_height": h, "bracket": L.bracket_id(h, i), "small": ws is None,
                     "thin_mm": wedge["h0"], "thick_mm": wedge["h1"], "length_mm": wedge["length"]}))

    # -- alignment box -------------------------------------------------
    def _box(self, parts):
        o, t, inst = self.o, self.t, self.inst
        c = o.clearance
        minx, miny, maxx, maxy = self.R.bounds
        X0, Y0, X1, Y1 = minx - c - t, miny - c - t, maxx + c + t, maxy + c + t
        z_base = inst.layers[0].z0
        zb, zt = z_base - t - JAW - 1.0, inst.layers[-1].z1   # walls stand below the raised base
        finger = max(3 * t, 10.0)
        slabs = {
            "base": (X0, Y0, z_base - t, X1, Y1, z_base),
            "front": (X0, Y0, zb, X1, Y0 + t, zt),
            "back": (X0, Y1 - t, zb, X1, Y1, zt),
            "left": (X0, Y0, zb, X0 + t, Y1, zt),
            "right": (X1 - t, Y0, zb, X1, Y1, zt),
        }
        cells = []
        for wall, ya, yb in (("front", Y0, Y0 + t), ("back", Y1 - t, Y1)):
            for i, (a, b) in enumerate(_fingers(X0 + t, X1 - t, finger)):
                cells.append(((a, ya, z_base - t, b, yb, z_base), "base" if i % 2 == 0 else wall))
        for wall, xa, xb in (("left", X0, X0 + t), ("right", X1 - t, X1)):
            for i, (a, b) in enumerate(_fingers(Y0 + t, Y1 - t, finger)):
                cells.append(((xa, a, z_base - t, xb, b, z_base), "base" if i % 2 == 0 else wall))
        for wx, xa, xb in (("left", X0, X0 + t), ("right", X1 - t, X1)):
            for wy, ya, yb in (("front", Y0, Y0 + t), ("back", Y1 - t, Y1)):
                for i, (a, b) in enumerate(_fingers(zb, zt, finger, avoid=(z_base - t, z_base))):
                    cells.append(((xa, ya, a, xb, yb, b), wy if i % 2 == 0 else wx))
        # each plate: the world axes of its profile, its plane, and the face
        # it grows from (the side that meets the stack or the base)
        frames = {
            "base": ((0, 1), "xy", z_base, -t),
            "front": ((0, 2), "xz", Y0, t),
            "back": ((0, 2), "xz", Y1, -t),
            "left": ((1, 2), "yz", X0, t),
            "right": ((1, 2), "yz", X1, -t),
        }
        # rule 7: a post in the keyed corner; a sheet fits past it one way only
        # 0.5 mm off the walls: an edge of the base's hole on the line where
        # its finger joints end would pinch the plate
        kx, ky = X0 + t + 0.5, Y0 + t + 0.5
        kw = min(KEY_POST[0], KEY - 2.5 - t - c)
        key_post = box(kx, ky, kx + kw, ky + t) if (getattr(self, "key", None) is not None
                                                    and kw >= 2.0) else None
        for panel in L.BOX_PANELS:
            sl = slabs[panel]
            (ia, ib), plane, at, thick = frames[panel]
            rect = box(sl[ia], sl[ib], sl[ia + 3], sl[ib + 3])
            lost = []
            for cb, owner in cells:
                if owner == panel:
                    continue
                if all(min(cb[j + 3], sl[j + 3]) - max(cb[j], sl[j]) > 1e-9 for j in range(3)):
                    lost.append(box(cb[ia], cb[ib], cb[ia + 3], cb[ib + 3]))
            prof = rect.difference(unary_union(lost)) if lost else rect
            if panel == "base" and self.slots:
                prof = prof.difference(self.slot_geom)
            if panel == "base" and getattr(self, "base_pin_holes", None):
                prof = prof.difference(unary_union(self.base_pin_holes))     # pins anchor here
            if panel == "base" and key_post is not None:
                prof = prof.difference(key_post)      # the key post stands through the base
            # on a micrometre grid: a finger cell a rounding error inside the
            # edge would be a hole touching the outline, an invalid face
            prof = _largest(shapely.set_precision(prof, 1e-6))
            solid = Deferred(_axis_plate, prof, plane, at, thick)
            face = FlatFace.of(prof)     # the flat profile the laser cuts
            label = L.box_label(panel)
            inner = prof.buffer(-t - 1.0, join_style=2)
            if panel == "base" and not inner.is_empty:
                # rule 6: the first cast stands on the base: label it beside the cavity
                free = inner.difference(self.cav[0].buffer(L.ENGRAVE_MARGIN))
                inner = free if not free.is_empty else inner
            strokes, _ = place_label(inner if not inner.is_empty else prof, label)
            parts.append(MoldPart(
                L.box_id(panel), "box_base" if panel == "base" else "box_wall", label, None, None,
                KIND_COLORS["box_base" if panel == "base" else "box_wall"], solid,
                Profile(prof, face, list(strokes or []), [], t),
                {"panel": panel, "small": strokes is None}))
        if key_post is not None:
            prof = box(kx, z_base - t, kx + kw, zt)
            strokes, _ = place_label(prof, "KEY", heights=(2.5, 1.5))
            parts.append(MoldPart(
                "BOX_KEY", "box_key", "KEY", None, None, KIND_COLORS["box_wall"],
                Deferred(_axis_plate, prof, "xz", ky, t),
                Profile(prof, FlatFace.of(prof), list(strokes or []), [], t),
                {"small": strokes is None, "corner": "front left"}))
        self.box_inner = (X1 - X0 - 2 * t, Y1 - Y0 - 2 * t, zt - z_base)

    # -- fixture parts -------------------------------------------------
    def _fixture_parts(self, parts):
        for cid in sorted(self.fixtures):
            fx = self.fixtures[cid]
            parts.append(MoldPart(
                fx.id, "fixture", L.fixture_label(cid), fx.layers[0], None, KIND_COLORS["fixture"],
                fx.shape, None,
                {"component": cid, "kind": fx.kind, "layers": list(fx.layers), "dims": dict(fx.dims),
                 "volume_mm3": S.volume(fx.shape)}))

    # -- pins and hold-down bars (castability rule 5) -------------------
    def _pin_parts(self, parts):
        """Each pin of the plan as a steel cylinder at its place (bought:
        in the catalog, not cut), and each hold-down bar a pin hangs from
        as a laser part of sheet stock lying on the top sheet."""
        inst, t = self.inst, self.t
        n = len(inst.layers)
        for pin in getattr(self, "pins", []) or []:
            try:
                a, b = int(pin["layers"][0]), int(pin["layers"][-1])
                x, y = float(pin["xy"][0]), float(pin["xy"][1])
                d, length = float(pin["diameter"]), float(pin["length"])
            except (KeyError, IndexError, TypeError, ValueError):
                self.warnings.append(f"pin {pin.get('id')!r} of the plan is malformed; it is not made")
                continue
            if not (0 <= a <= b < n):
                self.warnings.append(f"pin {pin.get('id')} crosses layers {a}-{b} of {n}; it is not made")
                continue
            bar = pin.get("anchor") == "bar"
            top = inst.layers[b].z1 + (t if bar else 0.0)    # through the bar, flush with its top
            z0 = top - length
            pid = L.pin_part_id(pin["id"])
            parts.append(MoldPart(
                pid, "pin", str(pin["id"]), a, None, KIND_COLORS["pin"],
                Deferred("cylinder_solid", (x, y, z0), (0.0, 0.0, 1.0), 0.5 * d, length), None,
                {"pin": pin["id"], "diameter_mm": d, "length_mm": length, "xy": [x, y], "z0": z0,
                 "anchor": pin.get("anchor"), "layers": [a, b]}))
            if bar:
                part = self._bar_part(pin, b, x, y, d)
                if part is not None:
                    parts.append(part)

    def _bar_part(self, pin, k, x, y, d):
        from shapely import wkt as _wkt
        t, inst = self.t, self.inst
        try:
            strip = _wkt.loads(pin["bar"])
        except Exception:
            self.warnings.append(f"pin {pin['id']}: its hold-down bar in the plan cannot be read; it is not cut")
            return None
        strip = _largest(shapely.set_precision(strip.intersection(self.R), 1e-6))
        hole = (x, y, 0.5 * d)
        geom = strip.difference(Point(x, y).buffer(0.5 * d, 16))
        try:
            face = FlatFace.of(strip, [hole])
        except ValueError:
            self.warnings.append(f"pin {pin['id']}: its hole lies outside its hold-down bar; the bar is not cut")
            return None
        # it rests on the frame of the top sheet (a held piece, outside every
        # cavity) and is clamped or weighted there against what floats
        frame = unary_union([g for g in _polys(self.R.difference(self.cav[k]))
                             if g.distance(self.R.exterior) <= 1e-6])
        rest = strip.intersection(frame).area if not frame.is_empty else 0.0
        from .. import occupants as _occ
        width = _occ.BAR_WIDTH
        if rest < width * width - 1e-6:
            self.warnings.append(f"hold-down bar {L.bar_label(pin['id'])} rests on only {rest:.0f} mm2 of the top "
                                 f"sheet's frame: clamp it with care")
        lift = self._uplift(pin, x, y)
        own = geom.area * t / 1000.0 * _threshold(self.o, "sheet_density")
        hold_g = max(0.0, 2.0 * lift - own)
        label = L.bar_label(pin["id"])
        free = geom.difference(Point(x, y).buffer(0.5 * d + 1.5, 16))
        strokes, lbox = place_label(free, label)
        z = inst.layers[k].z1
        return MoldPart(
            L.bar_id(pin["id"]), "bar", label, k, None, KIND_COLORS["bar"],
            Deferred("prism", face, z, t), Profile(geom, face, list(strokes or []), [], t),
            {"pin": pin["id"], "small": strokes is None, "engraved_face": "top" if strokes else None,
             "rests_mm2": round(rest, 1), "hold_g": round(hold_g), "uplift_g": round(lift, 1),
             "length_mm": round(max(strip.bounds[2] - strip.bounds[0], strip.bounds[3] - strip.bounds[1]), 1)})

    def _uplift(self, pin, x, y):
        """Grams the loose pieces the pin holds would lift in the densest
        liquid of the plan (buoyancy less their weight)."""
        t, inst = self.t, self.inst
        dens = max((float(getattr(m, "density_g_per_ml", 1.0) or 1.0) for m in inst.materials.values()),
                   default=1.0)
        sheet = _threshold(self.o, "sheet_density")
        pt = Point(x, y)
        vol = 0.0
        for k in range(int(pin["layers"][0]), int(pin["layers"][-1]) + 1):
            for g in _polys(self.R.difference(self.cav[k])):
                if g.contains(pt) and g.distance(self.R.exterior) > 1e-6:
                    vol += g.area * t / 1000.0
        return max(0.0, vol * (dens - sheet))

    # -- cast summaries ------------------------------------------------
    def _casts(self):
        out = []
        n = 0
        for st in self.history:
            if st.step.get("op") != "cast":
                continue
            n += 1
            mat = self.inst.materials.get(st.step.get("material"))
            vol = 0.0
            for eid in st.step.get("elements", []):
                e = self.emap.get(eid)
                if e is not None:
                    lay = self.inst.layers[e.layer]
                    vol += e.polygon.area * (lay.z1 - lay.z0)
            vent_vol = sum(math.pi * (self.o.vent_diameter / 2) ** 2 * self.t * len(v["through"])
                           for v in self.vents if v["cast"] == n and "blocked_by" not in v)
            ml = (vol + vent_vol) / 1000.0
            mix_ml = ml * (1.0 + self.o.spillage)
            dens = mat.density_g_per_ml if mat else 1.0
            out.append({
                "cast": n, "step": st.index, "material": st.step.get("material"),
                "elements": list(st.step.get("elements", [])), "stack_height": st.h_before,
                "layers": sorted({self.emap[e].layer for e in st.step.get("elements", []) if e in self.emap}),
                "volume_ml": ml, "mix_ml": mix_ml, "mix_g": mix_ml * dens,
                "pot_life_minutes": mat.pot_life_minutes if mat else None,
                "cure_minutes": mat.cure_minutes if mat else None,
                "vents": sum(1 for v in self.vents if v["cast"] == n),
            })
        return out

    def build(self):
        p = self.progress
        n = len(self.inst.layers)
        p.stage("parts", total=n)
        self._vents()
        self._sprues()
        self._fixtures()
        self._slots()
        parts = []
        self._sheets(parts)
        self._props(parts)
        self._dissolvable(parts)
        self._brackets(parts)
        self._box(parts)
        self._fixture_parts(parts)
        self._pin_parts(parts)
        ids = [x.id for x in parts]
        if len(set(ids)) != len(ids):
            dup = sorted({i for i in ids if ids.count(i) > 1})
            raise StackMoldError(f"two mold parts would share the id(s) {', '.join(dup)}",
                                 "rename the elements so their ids are unique")
        warnings = list(self.layered.warnings if self.layered else []) + self.warnings
        mold = Mold(parts, self.t, self.R, self._casts(), self.vents, self.stack_heights,
                    self.fixtures, warnings, self.history)
        mold.pins = getattr(self, "pins", [])      # bought steel pins, for the catalog and manual
        return mold


PINCH = 1e-4     # mm
VENT_CLEAR = 0.01  # mm, a round vent hole from any other edge of its piece


def _untouched(geom):
    """`geom` opened by PINCH mm (shrunk, then grown back with mitred
    corners, which puts every straight edge back where it was): rings
    that touch, or pass within a rounding error of each other or of
    themselves (two holes meeting at a point, a hole pinched in two) are
    valid for shapely but make an invalid OCCT face, and the opening pulls
    them apart. Material that thin is not there for the laser anyway."""
    if geom.is_empty:
        return geom
    return geom.buffer(-PINCH, join_style=2).buffer(PINCH, join_style=2)


KEY = 10.0        # mm, legs of the corner cut that keys every sheet into the box
KEY_POST = (5.0, 3.0)   # mm, the post standing in that corner of the box (x, y)


WEDGE_TAPER = 8.0    # length per mm of rise: about 7 degrees, a wedge that stays put once driven
WEDGE_THIN = 1.5     # mm, the wedge's thin end


def _wedge(grip, tol, room=1e9):
    """The wedge of a bracket gripping a stack of nominal height `grip`
    whose real height is grip * (1 +- tol): its thin and thick ends, its
    length, the top jaw's reach that lets it in without meeting the stem,
    and the stack heights it clamps. `room`: mm along the edge beyond the
    stem that jaw and wedge may take; None when a wedge steeper than 1:2
    would be needed to fit."""
    var = tol * grip
    h0 = WEDGE_THIN
    h1 = h0 + 2 * var + 0.5
    d = h1 - h0
    length = min(max(15.0, WEDGE_TAPER * d), (room - 2.0) / (1.0 + var / d))
    if length < 2.0 * d or length < 8.0:
        return None
    jaw = max(HOOK, length * (2 * var) / d + 2.0)
    # the jaw stands h0 + var above the nominal stack: on the tallest stack
    # the thin end just enters; driven until it meets the stem, the wedge
    # fills h0 + rise under the jaw tip, for the lowest
    rise = min(h1 - h0, (h1 - h0) * jaw / length)
    return {"var": var, "h0": h0, "h1": h1, "length": length, "jaw": jaw,
            "grip_min": grip + var - rise, "grip_max": grip + var}


def _threshold(o, name):
    from ..castability import THRESHOLDS
    return float(getattr(o, name, THRESHOLDS[name]))


def _key_corner(R, cavity):
    """The triangle cut off the outline's lower-left corner of every sheet:
    a post in that corner of the box then lets a sheet in one way only
    (turned 180 degrees, or face down without being cut mirrored, its
    uncut corner meets the post). None when the corner is not free."""
    minx, miny, _, _ = R.bounds
    tri = Polygon([(minx - 1.0, miny - 1.0), (minx + KEY, miny - 1.0), (minx - 1.0, miny + KEY)])
    cut = tri.intersection(R)
    if cut.is_empty or cut.area < 1.0 or (cavity is not None and not cavity.is_empty
                                          and cut.buffer(1.0).intersects(cavity)):
        return None
    return tri


def _pull(builder, e, geom, vents):
    """(hook hole (x, y) or None, depth): a prop whose top lies deeper than
    its own thickness below the top of the stack when it comes out gets a
    hook hole, where the layer below is sheet (no cast can rise into it)
    and clear of its vents and edges."""
    inst, t = builder.inst, builder.t
    layer = inst.layers[e.layer]
    heights = [st.h_before for st in builder.history
               if st.step.get("op") == "remove_prop" and st.step.get("element") == e.id]
    depth = max((inst.layers[h - 1].z1 - layer.z1 for h in heights if 0 < h <= len(inst.layers)), default=0.0)
    if depth <= (layer.z1 - layer.z0) + 1e-6:
        return None, depth
    r = builder.o.vent_diameter / 2
    spot = geom.buffer(-(r + 1.0), join_style=2)
    # what is liquid right below the prop while it is in would rise into the hole
    below = [builder.emap[x].polygon for st in builder.history
             if st.step.get("op") == "cast" and st.before.get(e.id) == "prop"
             for x in st.step.get("elements", []) if x in builder.emap and builder.emap[x].layer == e.layer - 1]
    if below:
        spot = spot.difference(unary_union(below).buffer(r + 1.0))
    for x, y in vents:
        spot = spot.difference(Point(x, y).buffer(2 * r + 1.0))
    if spot.is_empty:
        return None, depth
    c = polylabel(_largest(spot), tolerance=0.1)
    return (round(c.x, 4), round(c.y, 4)), depth


def _pull_note(pull, depth, t):
    if depth <= t + 1e-6:
        return ""
    if pull is not None:
        return (f"It sits {depth:.0f} mm deep: lift it out with a wire hook through its hook hole "
                f"(at {pull[0]:.1f}, {pull[1]:.1f}).")
    return (f"It sits {depth:.0f} mm deep: fold a strip of tape over its top face as a pull tab before it goes in.")


def _shrunk_face(f, d):
    """The exact face shrunk by d, checked by its area (the outline moved
    in by d): first with sharp inner corners, since a corner rounded to
    exactly the beam's offset collapses when the laser path grows it back
    (turtle P_e29 was cut as an arc and a chord), then rounded. None when
    OCCT gets neither right."""
    per = S.perimeter(f)
    want = S.area(f) - d * per
    for sharp in (True, False):
        off = S.offset_face(f, -d, sharp=sharp)
        if off is not None and abs(S.area(off) - want) <= 0.1 * per + 0.005 * abs(want):
            return off
    return None


def _face_strokes(strokes, lbox, side):
    """Label strokes for the face `side`: mirrored in their box for the
    bottom face (the part is cut face down, see nesting)."""
    if not strokes:
        return strokes
    return L.mirrored_strokes(strokes, lbox) if side == "bottom" else strokes


def _axis_plate(prof, plane, at, thick):
    return S.axis_plate(prof, plane, at, thick)[0]


def _empty_shape():
    return S.compound([])


def _flat_prop(geom, vents, r):
    """FlatFace of a straight-edged prop: each vent wholly inside it and
    clear of every other vent is a true circle; one that overlaps another
    or runs off the prop's edge stays the 64-gon the laser outline has
    there (0.002 mm off the circle for a 3 mm vent). None if nothing is
    left of the prop."""
    clear = 2 * r + VENT_CLEAR
    round_ = [(x, y) for i, (x, y) in enumerate(vents)
              if all(j == i or math.hypot(x - u, y - v) > clear for j, (u, v) in enumerate(vents))]
    pieces = [[g, []] for g in _polys(geom)]
    for x, y in list(round_):
        disc = Point(x, y).buffer(r + VENT_CLEAR, quad_segs=16)
        home = next((pc for pc in pieces if pc[0].contains(disc)), None)
        if home is None:
            round_.remove((x, y))
        else:
            home[1].append((x, y, r))
    cut = [Point(x, y).buffer(r, quad_segs=16) for x, y in vents if (x, y) not in round_]
    if cut:
        # the others are cut from the polygon, and the circles placed again
        rest = _untouched(geom.difference(unary_union(cut)))
        circles = [c for _, cs in pieces for c in cs]
        pieces = [[g, [c for c in circles if g.contains(Point(c[0], c[1]))]] for g in _polys(rest)]
    if not pieces:
        return None
    return FlatFace([(g, cs) for g, cs in pieces])


def _sliver(g, min_feature):
    """Thinner than the laser can cut: twice the area over the perimeter
    (the width of a long strip) below half the smallest feature."""
    return g.length <= 0 or 2.0 * g.area / g.length < 0.5 * min_feature


def _sliver_face(f, min_feature):
    a = S.area(f)
    per = S.perimeter(f)
    return per <= 0 or 2.0 * a / per < 0.5 * min_feature


def _fingers(a, b, size, avoid=(), gap=0.5):
    """[a, b] split into an odd number of equal fingers of about `size`,
    no finger end within `gap` of the values in `avoid` (there another
    joint meets the edge, and coinciding corners would pinch the plate)."""
    n = max(3, int(round((b - a) / size)))
    if n % 2 == 0:
        n += 1
    for _ in range(50):
        step = (b - a) / n
        ends = [a + i * step for i in range(1, n)]
        if not any(abs(e - v) < gap for e in ends for v in avoid):
            break
        n += 2
    step = (b - a) / n
    return [(a + i * step, a + (i + 1) * step) for i in range(n)]


def _largest(geom):
    ps = _polys(geom)
    if not ps:
        return Polygon()
    return max(ps, key=lambda g: g.area)


def make_parts(plan, layered=None, options=None, progress=NULL):
    """-> Mold: every part of the mold for `plan` (layered: the 3D side of
    the instance, for fixtures; may be None for a plan read from JSON)."""
    if options is None:
        from ..options import Options
        options = Options()
    if not plan.instance.layers:
        raise StackMoldError("the plan has no layers", "slice a model first")
    check_options(options)
    return _Builder(plan, layered, options, progress).build()


GRID_MODES = ("engrave", "perforate", "off")


def check_options(o):
    """The fabrication parameters a user can get wrong, each with a fix."""
    from ..errors import ParameterError
    if o.grid_mode not in GRID_MODES:
        raise ParameterError(f"grid mode '{o.grid_mode}' is not known", "use engrave, perforate or off")
    for name, v in (("vent diameter", o.vent_diameter), ("bracket width", o.bracket_width),
                    ("grid spacing", o.grid_spacing)):
        if not (isinstance(v, (int, float)) and v == v) or v <= 0:
            raise ParameterError(f"{name} {v} mm is not positive", f"give the {name} in mm, e.g. 3")
    try:
        bw, bh = (float(x) for x in o.bed)
    except (TypeError, ValueError):
        raise ParameterError(f"laser bed {o.bed!r} is not a size", "give it as width x height in mm, e.g. 600x400") from None
    if bw <= 0 or bh <= 0:
        raise ParameterError(f"laser bed {bw:g} x {bh:g} mm is not a size", "give it in mm, e.g. 600x400")
    if o.part_spacing < 0 or o.spillage < 0:
        raise ParameterError("part spacing and spillage cannot be negative", "use 0 to switch them off")
    if o.kerf >= 2.0:
        raise ParameterError(f"kerf {o.kerf} mm is wider than any laser cuts",
                             "give the kerf in mm, typically 0.1-0.3 (0 = off)")
