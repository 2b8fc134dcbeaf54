"""Castability rules 1-3 of `mold-model/2` (castability.md): feature size,
pour inlets (and sprues), vents.

Three users:
- layering regularises each layer's material regions at `min_feature`
  before elements are formed (`regularise_layer`);
- the planner asks whether a compartment can be poured (`has_inlet`,
  `sprue_spot`) and, once the steps are written, `annotate` puts on the plan
  what the checks need: sprues, vents, the thresholds used, small casts;
- the verifier calls `check` with the state before every cast, from its own
  simulation, and gets the first broken rule (or None), the checks it could
  not do and notes for the maker.

Everything here is plain shapely in the mold frame, in mm; no FreeCAD.
"""

import math

import shapely
from shapely.geometry import Point, Polygon, MultiPolygon
from shapely.ops import unary_union, polylabel, nearest_points

from .model import linked_groups, polygons

RULES_2 = "mold-model/2"
RULES_1 = "mold-model/1"

# The defaults of every castability threshold (castability.md), declared once.
THRESHOLDS = {
    "min_feature": 1.0,       # mm: narrower parts cannot be cut or filled
    "min_batch_ml": 1.0,      # ml: smallest batch worth mixing
    "min_inlet": 4.0,         # mm: diameter of the disc the pour opening must hold
    "vent_spacing": 20.0,     # mm: no covered ceiling point farther than half this from a vent
    "sheet_density": 0.6,     # g/ml: plywood
    "stock_tolerance": 0.05,  # fraction of the sheet thickness
    "print_clearance": 0.2,   # mm per side
    "prop_fit": 0.05,         # mm per side
}

# A disc of the inlet's diameter "fits" when the region eroded by its radius
# less this is not empty: polygons carry rounding of about a micrometre.
FIT_TOL = 1e-3
# Ceiling left unvented below this area (mm^2) is rounding, not a trapped bubble.
VENT_AREA_TOL = 0.05
MITRE = {"join_style": "mitre", "mitre_limit": 5.0}
# The polygon grid (mm) layering snaps every set operation to (layering.GRID).
SNAP_GRID = 1e-6


def _gave_back(result, geom):
    """Is `result`, geom eroded and dilated (or dilated and eroded) by the
    same distance, geom again vertex for vertex once rounded to the polygon
    grid? Where nothing is narrower than the distance the buffers give back
    the sections' own vertices a few 1e-12 mm off: on the grid they are the
    same again, and this test is far cheaper than the overlay it saves."""
    a = shapely.set_precision(result, SNAP_GRID, mode="pointwise")
    return bool(shapely.equals_exact(shapely.normalize(_mp(a)), shapely.normalize(_mp(geom)), 0.0))


def thresholds(source=None):
    """THRESHOLDS overridden by an Options (attributes) or a dict."""
    out = dict(THRESHOLDS)
    if source is None:
        return out
    for k in out:
        v = source.get(k) if isinstance(source, dict) else getattr(source, k, None)
        if isinstance(v, (int, float)) and not isinstance(v, bool) and v == v:
            out[k] = float(v)
    return out


_polys = polygons


def _mp(geom):
    """Polygons only, as one MultiPolygon (overlays may return collections)."""
    return geom if isinstance(geom, MultiPolygon) else MultiPolygon(_polys(geom))


def _union(geoms):
    geoms = [g for g in geoms if g is not None and not g.is_empty]
    return unary_union(geoms) if geoms else Polygon()


# ------------------------------------------------------------ rule 1: size

def opening(geom, width):
    """Morphological opening by width/2 (mitre joins keep square corners
    exact), never larger than geom."""
    if width <= 0 or geom.is_empty:
        return geom
    r = 0.5 * width - FIT_TOL     # a part exactly min_feature wide stays
    g = geom.buffer(-r, **MITRE)
    if g.is_empty:
        return g
    g = g.buffer(r, **MITRE)
    # nothing narrower than width (most sections): the opening is geom
    # itself (the same object: regularise_layer relies on it)
    out = geom if _gave_back(g, geom) else g.intersection(geom)
    # a mitre corner of the dilation can reach across a narrow gap into
    # another part of geom; what it leaves there, cut off from the rest,
    # is a sliver and no part of an opening (every piece of one holds a
    # square of side 2r): such pieces go
    pieces = _polys(out)
    if any(p.area < 4.0 * width * width for p in pieces):
        keep = [p for p in pieces if p.area >= 4.0 * width * width or not p.buffer(-0.9 * r, **MITRE).is_empty]
        if len(keep) < len(pieces):
            return MultiPolygon(keep)
    return out


def closing(geom, width):
    """Morphological closing by width/2, never smaller than geom."""
    if width <= 0 or geom.is_empty:
        return geom
    r = 0.5 * width
    g = geom.buffer(r, **MITRE).buffer(-r, **MITRE)
    # no gap narrower than width (most sections): the closing is geom
    # itself (the same object: regularise_layer relies on it)
    return geom if _gave_back(g, geom) else g.union(geom)


def narrow(poly, width):
    """Rule 1's test: the polygon opened by width/2 loses more than 1 % of
    its area (it has parts narrower than width)."""
    a = poly.area
    if width <= 0 or a <= 0:
        return False
    # a little under the regularisation's own width: what it kept passes
    return opening(poly, width - 4 * FIT_TOL).area < 0.99 * a


def narrow_sheet(piece, width):
    """Rule 1 for a sheet piece: the opening takes off a connected part of
    more than width x width (1 % of a frame piece would hide a slit)."""
    if width <= 0 or piece.area <= 0:
        return False
    lost = piece.difference(opening(piece, width - 4 * FIT_TOL))
    return any(p.area > width * width for p in _polys(lost))


def _farthest(piece, boundary):
    """Largest distance of piece's vertices from `boundary` (a line)."""
    pts = shapely.points(shapely.get_coordinates(piece))
    if len(pts) == 0 or boundary.is_empty:
        return 0.0, None
    d = shapely.distance(pts, boundary)
    i = int(d.argmax())
    return float(d[i]), pts[i]


def regularise_layer(regions, width, eps_area, grid=None, record=None):
    """[(material, geometry)] of one layer -> (new regions, change) where the
    cavity has been opened (object parts narrower than `width` vanish) and
    closed (sheet slivers between close object parts become object, given
    to the neighbouring material), and each material region opened (its
    slivers go to the neighbour they share most boundary with). `change`:
    (largest distance in mm a changed piece reaches from the new boundary,
    (x, y) there), or (0, None). `record` (a list) gets the changed pieces."""
    if width <= 0 or not regions:
        return regions, (0.0, None)
    regions = [(m, g) for m, g in regions if not g.is_empty]
    if not regions:
        return regions, (0.0, None)

    def fix(g):
        g = g if g.is_valid else shapely.make_valid(g)
        if grid:
            g = shapely.set_precision(g, grid)
        return MultiPolygon(_polys(g)) if not isinstance(g, MultiPolygon) else g

    def significant(geom):
        # pieces of a difference beyond floating noise
        return [p for p in _polys(geom) if p.area > eps_area]

    cav = regions[0][1] if len(regions) == 1 else _union([g for _, g in regions])
    opened = opening(cav, width)
    reg = closing(opened, width)
    # a sheet island smaller than (2 min_feature)^2 is too small to cut, place
    # or pin (it would float up in a dense cast): the object fills it
    tiny = [Polygon(r) for p in _polys(reg) for r in p.interiors if Polygon(r).area < (2.0 * width) ** 2]
    if tiny:
        reg = _union([reg] + tiny)
    # opened lies in cav and in reg: when the opening and the closing moved
    # less area than a significant piece holds, neither difference has one
    # (most layers: nothing narrow), and the two overlays are skipped
    if cav.area - opened.area <= eps_area and reg.area - opened.area <= eps_area:
        removed, added = [], []
    else:
        # an opening or closing that gave back its input (the same object,
        # see opening and closing) took nothing away or added nothing: the
        # closing never shrinks, the opening never grows, so one overlay goes
        removed = [] if opened is cav else significant(cav.difference(reg))
        added = [] if reg is opened else significant(reg.difference(cav))
    regs = {m: _mp(g) for m, g in regions}
    changed = []
    if removed:
        gone = _union(removed)
        regs = {m: _mp(g.difference(gone)) for m, g in regs.items()}
        changed += removed
    for piece in added:
        # a filled sheet sliver joins the material it borders most
        m = next(iter(regs)) if len(regs) == 1 else \
            max(regs, key=lambda mm: piece.buffer(1e-6).intersection(regs[mm].boundary).length)
        regs[m] = _mp(regs[m].union(piece))
        changed.append(piece)
    if len(regs) > 1:
        for m in sorted(regs):
            g = regs[m]
            if g.is_empty:
                continue
            og = opening(g, width)
            slivers = significant(g.difference(og)) if g.area - og.area > eps_area else []
            for piece in slivers:
                grown = piece.buffer(1e-6)
                best, shared = None, 1e-6
                for other, og in regs.items():
                    if other == m or og.is_empty:
                        continue
                    s = grown.intersection(og.boundary).length
                    if s > shared:
                        best, shared = other, s
                if best is None:
                    continue        # alone in the cavity: the cavity opening kept it
                regs[m] = _mp(regs[m].difference(piece))
                regs[best] = _mp(regs[best].union(piece))
                changed.append(piece)
    if not changed:
        return regions, (0.0, None)
    if record is not None:
        record.extend(changed)
    out = [(m, fix(g)) for m, g in sorted(regs.items())]
    out = [(m, g) for m, g in out if not g.is_empty]
    # the change, as the deviation measures it: how far the old surface (the
    # material boundaries) lies from the new one, where pieces changed
    def outline(regs):
        lines = [g.boundary for _, g in regs]
        return lines[0] if len(lines) == 1 else _union(lines)    # one region: no noding needed
    old_b, new_b = outline(regions), outline(out)
    worst, at = 0.0, None
    for piece in changed:
        near = old_b.intersection(piece.buffer(1e-4))
        if near.is_empty:
            continue
        near = shapely.segmentize(near, 0.25)
        if new_b.is_empty:
            d, p = math.sqrt(piece.area), piece.representative_point()
        else:
            d, p = _farthest(near, new_b)
        if p is not None and d >= worst:
            worst, at = d, p
    xy = (float(at.x), float(at.y)) if at is not None else None
    if xy is None:
        xy = tuple(changed[0].representative_point().coords[0])
    return out, (worst, xy)


def align_interfaces(all_regions, tol, eps_area, grid=None, width=0.0, record=None):
    """Per layer [(material, geometry)] -> (regions, area moved). Where the
    boundary between two materials in a layer lies within `tol` of the
    same boundary in the layer below (sections of different parts meet
    there, each simplified on its own), the sliver between them takes the
    material below it: a wall over its core stays a wall, instead of each
    overhanging the other by a few hundredths of a millimetre, which would
    chain their casts layer by layer. Only slivers narrower than 2 tol that
    join a piece of the material below move, and only when that leaves no
    new piece in the layer and no piece narrower than `width`."""
    if tol <= 0 or len(all_regions) < 2:
        return all_regions, 0.0

    def fix(g):
        g = g if g.is_valid else shapely.make_valid(g)
        if grid:
            g = shapely.set_precision(g, grid)
        return _mp(g)

    out = [list(all_regions[0])]
    moved = 0.0
    for k in range(1, len(all_regions)):
        regs = {m: _mp(g) for m, g in all_regions[k] if not g.is_empty}
        below = {m: _mp(g) for m, g in out[k - 1] if not g.is_empty}
        if len(regs) < 2:
            out.append(list(all_regions[k]))
            continue
        changed = False
        for m in sorted(regs):
            for m2 in sorted(below):
                if m2 == m or m2 not in regs:
                    continue
                over = regs[m].intersection(below[m2])
                if over.area <= eps_area:
                    continue
                move = []
                for p in _polys(over):
                    if p.area <= eps_area or not p.buffer(-tol, **MITRE).is_empty:
                        continue
                    # a sliver along the boundary shares a good part of its outline with m2
                    if p.buffer(1e-6).intersection(regs[m2].boundary).length < 0.25 * p.length:
                        continue
                    move.append(p)
                if not move:
                    continue
                mv = _union(move)
                new_m = fix(regs[m].difference(mv))
                new_m2 = fix(_union([regs[m2], mv]))
                if len(_polys(new_m2)) > len(_polys(regs[m2])) or len(_polys(new_m)) > len(_polys(regs[m])) \
                        or any(p.area <= eps_area for p in _polys(new_m) + _polys(new_m2)):
                    continue        # it would leave a loose sliver: keep the layer as it is
                if width > 0 and any(narrow(p, width) for p in _polys(new_m)) and \
                        not any(narrow(p, width) for p in _polys(regs[m])):
                    continue        # the strip it loses would make it too thin to cut
                regs[m], regs[m2] = new_m, new_m2
                moved += mv.area
                changed = True
                if record is not None:
                    record.append((k, mv))
        out.append([(m, g) for m, g in sorted(regs.items()) if not g.is_empty] if changed else list(all_regions[k]))
    return out, moved


# ------------------------------------------------------------ rule 2: inlet

def has_disc(region, diameter):
    """Does `region` contain a disc of this diameter?"""
    if region is None or region.is_empty:
        return False
    if diameter <= 0:
        return region.area > 0
    r = 0.5 * diameter - FIT_TOL
    if r <= 0:
        return True
    # the test below erodes by a 32-gon of radius r: no region of less area holds it
    if region.area < 16.0 * r * r * math.sin(math.pi / 16.0):
        return False
    # a whole disc around a point of the region fits in the 32-gon's test too
    # (most compartments: no erosion needed)
    for p in _polys(region):
        if p.area >= 3.0 * r * r and p.boundary.distance(p.representative_point()) >= r:
            return True
    return not region.buffer(-r, quad_segs=8).is_empty


def pour_spot(opened, free, diameter, thin=False):
    """Rule 2's test: a disc of `diameter` fits in the free top face of the
    stack (`free`: the outline less everything standing at or above the top
    of sheet H-1 and less the other cavities of layer H-1) and reaches into
    the open region, so a nozzle or cup stands over the opening. When the
    open region itself holds the disc this is the contract's test; a narrow
    opening in a bare sheet face is poured over the face only when the
    whole compartment is that thin (`thin`: no element of it holds the disc,
    a thin wall): a wide body under a narrow slit needs a sprue."""
    if opened is None or opened.is_empty:
        return False
    if has_disc(opened, diameter):
        return True
    if not thin or free is None or free.is_empty or diameter <= 0:
        return False
    r = 0.5 * diameter - FIT_TOL
    centres = free.buffer(-r, quad_segs=8)
    if centres.is_empty:
        return False
    # the disc must overlap the opening, not just touch it
    return centres.intersects(opened.buffer(r - 0.05, quad_segs=8))


def widest_opening(region):
    """Diameter of the largest disc in `region` (pole of inaccessibility)."""
    best = 0.0
    for p in _polys(region):
        c = polylabel(p, tolerance=0.02) if p.area > 0 else None
        if c is not None:
            best = max(best, 2 * p.exterior.distance(c) if not p.interiors
                       else 2 * p.boundary.distance(c))
    return best


def disc(xy, diameter):
    return Point(float(xy[0]), float(xy[1])).buffer(0.5 * float(diameter), quad_segs=16)


def sprue_spot(candidates, diameter):
    """A centre for a sprue of this diameter: candidates [(layer, region,
    blocked)] from the highest layer down, `region` the part of a
    compartment element the sprue may reach, `blocked` what its disc must
    not touch on the way up (or a function giving it). -> (layer, (x, y)) or None."""
    r = 0.5 * diameter
    for k, region, blocked in candidates:
        room = region.buffer(-r, quad_segs=8)
        if room.is_empty:
            continue
        if callable(blocked):
            blocked = blocked()        # built only for an element the sprue fits in
        if blocked is not None and not blocked.is_empty:
            room = room.difference(blocked.buffer(r + FIT_TOL, quad_segs=8))
        best = max(_polys(room), key=lambda p: p.area, default=None)
        if best is None or best.area <= 0:
            continue
        c = polylabel(best, tolerance=0.02)
        if not best.contains(c):
            c = best.representative_point()
        return k, (round(c.x, 4), round(c.y, 4))
    return None


# ------------------------------------------------------------ plan state

def history(plan):
    """[(step index, step, H before, status before {id: status})] of the
    casts of the plan (sheets and statuses as the steps say)."""
    state = {e.id: "empty" for e in plan.instance.elements()}
    h = 0
    out = []
    for i, step in enumerate(plan.steps):
        op = step.get("op")
        if op == "cast":
            out.append((i, step, h, dict(state)))
            for eid in step.get("elements", []):
                state[eid] = "liquid"
        elif op in ("add_sheets", "remove_sheets"):
            h = int(step.get("to", h))
        elif op == "insert_prop":
            state[step["element"]] = "prop"
        elif op == "remove_prop":
            state[step["element"]] = "empty"
        elif op == "cure":
            for eid, s in state.items():
                if s == "liquid":
                    state[eid] = "solid"
    return out


def occupant_cover(plan, cast_index, layer):
    """Union of the footprints, in layers >= `layer`, of the occupants placed
    before step `cast_index` and not removed since, with what they hold above
    the stack (holder tops, lips, hold-down bars: `extra["above"]`)."""
    from .occupants import _parse
    inst = plan.instance
    occs = list(getattr(inst, "occupants", []) or [])
    if not occs:
        return Polygon()
    placed = {}
    for i, s in enumerate(plan.steps[:cast_index]):
        op = s.get("op", "")
        if op.startswith("insert_") and op != "insert_prop":
            placed[s.get("id")] = True
        elif op.startswith("remove_") and op not in ("remove_prop", "remove_sheets"):
            placed.pop(s.get("id"), None)
    polys = []
    for o in occs:
        oid = getattr(o, "id", None) if not isinstance(o, dict) else o.get("id")
        if oid not in placed:
            continue
        fps = getattr(o, "footprints", None) if not isinstance(o, dict) else o.get("footprints")
        for k, fp in (fps or {}).items():
            try:
                kk = int(k)
            except (TypeError, ValueError):
                continue
            if kk >= layer and hasattr(fp, "is_empty") and not fp.is_empty:
                polys.append(fp)
        above = (getattr(o, "extra", None) or {}).get("above") if not isinstance(o, dict) else o.get("above")
        if above:
            polys.append(_parse(above))
    return _union(polys)


class _Cast:
    """One cast's geometry from the state before it: compartments, what
    covers the top, open regions, ceilings."""

    def __init__(self, ctx, index, step, H, status):
        self.ctx, self.index, self.step, self.H, self.status = ctx, index, step, H, status
        self.listed = [e for e in step.get("elements", []) if e in ctx.emap]
        self.listed_set = set(self.listed)
        n = ctx.n_layers
        top = min(H, n) - 1
        self.top = top
        cov = [ctx.emap[i].polygon for i, st in status.items()
               if st in ("prop", "solid", "liquid") and ctx.emap[i].layer >= H]
        occ = occupant_cover(ctx.plan, index, top)
        self.cover = _union(cov + ([occ] if not occ.is_empty else []))
        self.solid_above = _union([ctx.emap[i].polygon for i, st in status.items()
                                   if st in ("solid", "liquid") and ctx.emap[i].layer >= H]
                                  + ([occ] if not occ.is_empty else []))

    def compartments(self):
        """[[element id]]: connected parts of the listed elements (touching
        in a layer, overlapping between neighbouring layers)."""
        ctx = self.ctx
        ids = self.listed
        polys = [ctx.emap[i].polygon for i in ids]
        layer = [ctx.emap[i].layer for i in ids]
        tol = 0.5 * ctx.eps_len

        def links():
            for a in range(len(ids)):
                for b in range(a + 1, len(ids)):
                    d = abs(layer[a] - layer[b])
                    if d > 1 or polys[a].distance(polys[b]) > tol:
                        continue
                    if d == 0:
                        linked = polys[a].boundary.intersection(polys[b].buffer(tol)).length > ctx.eps_len
                    else:
                        linked = polys[a].intersection(polys[b]).area > ctx.eps_area
                    if linked:
                        yield a, b
        groups = [[ids[a] for a in g] for g in linked_groups(len(ids), links())]
        return sorted(groups, key=lambda g: g[0])

    def open_region(self, comp):
        ctx = self.ctx
        tops = [ctx.emap[i].polygon for i in comp if ctx.emap[i].layer == self.top]
        region = _union(tops)
        return region.difference(self.cover) if not self.cover.is_empty else region

    def free_face(self, comp):
        """The top face of the stack a pour may stand on: the outline less
        what stands at or above the top of sheet H-1 and less the other
        cavities of layer H-1 (props there are flush with the sheet: a pour
        may stand on them)."""
        ctx = self.ctx
        comp_set = set(comp)
        others = [x.polygon for x in ctx.inst.layers[self.top].elements
                  if x.id not in comp_set and self.status.get(x.id) != "prop"] \
            if 0 <= self.top < ctx.n_layers else []
        return ctx.inst.outline.difference(_union(others + [self.cover]))

    def sprue_candidates(self, comp):
        """For `sprue_spot`: the compartment's elements below the top layer,
        highest first, with what a sprue from each must not touch."""
        ctx = self.ctx
        comp_set = set(comp)
        out = []
        lows = sorted((i for i in comp if ctx.emap[i].layer < self.top),
                      key=lambda i: (-ctx.emap[i].layer, -ctx.emap[i].polygon.area))
        for i in lows:
            e = ctx.emap[i]
            blocked = [self.cover]
            for j in range(e.layer + 1, self.top + 2):
                if j >= ctx.n_layers:
                    continue
                blocked += [x.polygon for x in ctx.inst.layers[j].elements
                            if x.id not in comp_set or j > self.top]
            out.append((e.layer, e.polygon, _union(blocked)))
        return out

    def ceilings(self, comp):
        """[(element id, covered ceiling, where the air escapes, pipe blocked)]
        of the compartment's elements."""
        ctx = self.ctx
        out = []
        for i in comp:
            e = ctx.emap[i]
            k = e.layer
            if k < self.top:
                same = [x.polygon for x in ctx.inst.layers[k + 1].elements if x.id in self.listed_set]
                escape = _union(same).intersection(e.polygon) if same else Polygon()
                ceiling = e.polygon.difference(escape) if not escape.is_empty else e.polygon
                # a vent pipe may pass sheets, props and the same pour, not other cavities
                blocked = []
                for j in range(k + 1, self.top + 1):
                    blocked += [x.polygon for x in ctx.inst.layers[j].elements
                                if x.id not in self.listed_set and self.status.get(x.id) != "prop"]
                blocked.append(self.solid_above)
            else:
                ceiling = e.polygon.intersection(self.cover) if not self.cover.is_empty else Polygon()
                escape = self.open_region(comp)
                blocked = [self.solid_above]
            out.append((i, ceiling, escape, _union(blocked)))
        return out


# A compartment is a wall (poured over the face of its opening) when no
# element of it holds a disc of this many times min_inlet: a body wider than
# that under a narrow opening would have to fill through a slit.
WALL_FACTOR = 2.0


def thin_compartment(ctx, comp, diameter):
    """No element of the compartment holds a disc of WALL_FACTOR x
    `diameter`: a wall, however long, not a body."""
    return not any(has_disc(ctx.emap[i].polygon, WALL_FACTOR * diameter) for i in comp)


class _Context:
    def __init__(self, plan, th):
        self.plan = plan
        self.inst = plan.instance
        self.th = th
        self.emap = self.inst.element_map()
        self.n_layers = len(self.inst.layers)
        self.eps_len = float(self.inst.eps_len)
        self.eps_area = float(self.inst.eps_area)
        self.t = float(self.inst.sheet_thickness)

    def ml(self, ids, spillage):
        return sum(self.emap[i].polygon.area for i in ids) * self.t / 1000.0 * (1.0 + spillage)


def _sprue_list(plan):
    v = (plan.extra or {}).get("sprues")
    return v if isinstance(v, list) else []


def _vent_list(plan):
    v = (plan.extra or {}).get("vents")
    return v if isinstance(v, list) else None


# ------------------------------------------------------------ planner side

def place_vents(cast, comp, th, diameter, sprue_discs=()):
    """Vents for one compartment: one in every covered ceiling piece the
    air cannot leave sideways, then more until no covered ceiling point is
    farther than vent_spacing/2 from a vent or from where the air escapes.
    -> ([(element id, (x, y))], [element id that could not be vented])."""
    reach = 0.5 * th["vent_spacing"]
    r = 0.5 * diameter
    vents, failed = [], []
    for eid, ceiling, escape, blocked in cast.ceilings(comp):
        if ceiling.is_empty or ceiling.area <= VENT_AREA_TOL:
            continue
        esc = _union([escape] + [d for d in sprue_discs])
        need = ceiling.difference(esc.buffer(reach, quad_segs=16)) if not esc.is_empty else ceiling
        allowed = ceiling.difference(blocked.buffer(r, quad_segs=8)) if not blocked.is_empty else ceiling
        roomy = allowed.buffer(-r, quad_segs=8)
        for _ in range(500):
            pieces = [p for p in _polys(need) if p.area > VENT_AREA_TOL]
            if not pieces:
                break
            piece = max(pieces, key=lambda p: p.area)
            target = polylabel(piece, tolerance=0.05)
            if not piece.contains(target):
                target = piece.representative_point()
            spot = None
            for room in (roomy, allowed):
                if room.is_empty:
                    continue
                c = target if room.contains(target) else nearest_points(room, target)[0]
                if c.distance(target) < reach * 0.9:
                    spot = c
                    break
            if spot is None:
                failed.append(eid)
                need = need.difference(piece)
                continue
            vents.append((eid, (round(spot.x, 4), round(spot.y, 4))))
            need = need.difference(Point(spot.x, spot.y).buffer(reach, quad_segs=16))
        # a ceiling piece the air cannot leave sideways is a local maximum: it
        # gets a vent of its own even when an opening is within reach
        mine = [Point(xy) for e2, xy in vents if e2 == eid]
        for piece in _polys(ceiling):
            if piece.area <= VENT_AREA_TOL or (not esc.is_empty and piece.distance(esc) <= FIT_TOL):
                continue
            if any(piece.buffer(FIT_TOL).contains(p) for p in mine):
                continue
            room = piece.intersection(roomy) if not roomy.is_empty else Polygon()
            room = room if not room.is_empty else piece.intersection(allowed)
            cand = max(_polys(room), key=lambda g: g.area, default=None)
            if cand is None:
                failed.append(eid)
                continue
            c = polylabel(cand, tolerance=0.05)
            c = c if cand.contains(c) else cand.representative_point()
            vents.append((eid, (round(c.x, 4), round(c.y, 4))))
    return vents, failed


def annotate(plan, th, vent_diameter=3.0, spillage=0.15):
    """Put on the plan what mold-model/2's checks need: sprues where a
    compartment has no inlet, vents, the thresholds used, small casts.
    Returns [(step index, what is wrong)] for rules the plan still breaks
    (the planner found nothing better)."""
    ctx = _Context(plan, th)
    sprues, vents, small, problems = [], [], [], []
    thin = [e.id for e in plan.instance.elements() if narrow(e.polygon, th["min_feature"])]
    if thin:
        problems.append((None, f"elements narrower than min_feature {th['min_feature']:g} mm: "
                               f"{', '.join(thin[:6])}{'...' if len(thin) > 6 else ''} (the instance was not "
                               f"regularised)"))
    for index, step, H, status in history(plan):
        cast = _Cast(ctx, index, step, H, status)
        ml = ctx.ml(cast.listed, spillage)
        if ml < th["min_batch_ml"]:
            small.append({"step": index, "ml": round(ml, 3)})
        for comp in cast.compartments():
            discs = []
            if not pour_spot(cast.open_region(comp), cast.free_face(comp), th["min_inlet"],
                             thin_compartment(ctx, comp, th["min_inlet"])):
                spot = sprue_spot(cast.sprue_candidates(comp), th["min_inlet"])
                if spot is None:
                    problems.append((index, f"a compartment of {', '.join(comp[:4])} has no pour inlet of "
                                            f"{th['min_inlet']:g} mm and no sprue fits"))
                else:
                    k, xy = spot
                    sprues.append({"id": f"sp{len(sprues) + 1}", "cast": index, "xy": list(xy),
                                   "diameter": th["min_inlet"], "layers": [k + 1, cast.top]})
                    discs.append(disc(xy, th["min_inlet"]))
            vs, failed = place_vents(cast, comp, th, vent_diameter, discs)
            for eid, xy in vs:
                e = ctx.emap[eid]
                first = e.layer + 1
                vents.append({"cast": index, "element": eid, "xy": list(xy), "diameter": vent_diameter,
                              "layers": [first, max(first, cast.top)]})
            for eid in failed:
                problems.append((index, f"the ceiling of {eid} cannot be vented within "
                                        f"{th['vent_spacing'] / 2:g} mm"))
    plan.extra["sprues"] = sprues
    plan.extra["vents"] = vents
    # the plan claims mold-model/2 only when it keeps every rule of it
    plan.summary["rules"] = RULES_2 if not problems else RULES_1
    plan.summary["castability"] = dict(th)
    plan.summary["sprues"] = len(sprues)
    reg = (plan.instance.extra or {}).get("regularisation")
    if isinstance(reg, dict):
        plan.summary["regularisation_mm"] = reg.get("max_mm")
    if small:
        plan.summary["small_casts"] = small
    if problems:
        plan.summary["castability_problems"] = [(f"step {i + 1}: " if i is not None else "") + w
                                                for i, w in problems]
    return problems


# ------------------------------------------------------------ verifier side

def _is_v2(plan):
    s = plan.summary or {}
    return s.get("rules") == RULES_2


def check(plan, geometry=None, before=None):
    """Rules 1-3 on a plan the mold-model/1 simulation accepted.
    `before`: {step index: (H, [status per element in instance order])}
    from the verifier's own simulation (else replayed from the steps).
    -> (problem or None, skipped [str], notes [str]); problem is
    (step index or None, op, reason)."""
    skipped, notes = [], []
    if not _is_v2(plan):
        why = (plan.summary or {}).get("castability_problems")
        why = f" (its planner found: {'; '.join(str(w) for w in why[:3])})" if isinstance(why, list) and why else ""
        return None, [f"castability rules 1-3: the plan claims {RULES_1}, not {RULES_2}{why}"], []
    th = thresholds((plan.summary or {}).get("castability") if isinstance(
        (plan.summary or {}).get("castability"), dict) else None)
    ctx = _Context(plan, th)
    els = list(plan.instance.elements())
    casts = history(plan)
    if before:
        fixed = []
        for index, step, H, status in casts:
            b = before.get(index)
            if b is not None:
                H, sts = b
                status = {e.id: s for e, s in zip(els, sts)}
            fixed.append((index, step, H, status))
        casts = fixed
    spill = 0.15
    # rule 1: feature size
    w = th["min_feature"]
    for e in els:
        if narrow(e.polygon, w):
            return (None, "instance",
                    f"rule 1 (feature size, {RULES_2}): element {e.id} (layer {e.layer}, {e.material}) has parts "
                    f"narrower than min_feature {w:g} mm ({e.polygon.area - opening(e.polygon, w).area:.3g} mm² of "
                    f"its {e.polygon.area:.3g} mm²): regularise the sections at min_feature before planning"), \
                skipped, notes
    inst = plan.instance
    for k in range(ctx.n_layers):
        sheet = geometry.sheet(k) if geometry is not None else inst.sheet(k)
        for piece in _polys(sheet):
            if narrow_sheet(piece, w):
                c = piece.representative_point()
                return (None, "instance",
                        f"rule 1 (feature size, {RULES_2}): a piece of sheet {k} near ({c.x:.1f}, {c.y:.1f}) has "
                        f"parts narrower than min_feature {w:g} mm: the laser cannot cut it; regularise the "
                        f"sections at min_feature (sheet slivers between object parts become object)"), \
                    skipped, notes
    for index, step, H, status in casts:
        ids = [i for i in step.get("elements", []) if i in ctx.emap]
        ml = ctx.ml(ids, spill)
        if ml < th["min_batch_ml"]:
            notes.append(f"step {index + 1}: the cast of {step.get('material')} is {ml:.3g} ml, below the minimum "
                         f"batch of {th['min_batch_ml']:g} ml: mix the minimum batch")
            if ids and all(ctx.ml([i], spill) < th["min_batch_ml"] and narrow(ctx.emap[i].polygon, w) for i in ids):
                return (index, "cast", f"rule 1 (feature size, {RULES_2}): the cast of {step.get('material')} "
                                       f"fills only slivers ({', '.join(ids[:6])}): regularisation failed"), \
                    skipped, notes
    # rule 2: inlets and sprues
    by_cast = {}
    for s in _sprue_list(plan):
        if isinstance(s, dict):
            by_cast.setdefault(s.get("cast"), []).append(s)
    cast_at = {index: (step, H, status) for index, step, H, status in casts}
    for c in by_cast:
        if c not in cast_at:
            return (None, "sprues", f"rule 2 (pour inlet, {RULES_2}): a sprue serves step {c!r}, "
                                    f"which is not a cast"), skipped, notes
    vents = _vent_list(plan)
    if vents is None:
        skipped.append("rule 3 (vents): the plan lists no vents")
    vents_by_cast = {}
    for v in vents or []:
        if isinstance(v, dict):
            vents_by_cast.setdefault(v.get("cast"), []).append(v)
    for index, step, H, status in casts:
        cast = _Cast(ctx, index, step, H, status)
        sprue_discs = []
        for comp in cast.compartments():
            opened = cast.open_region(comp)
            ok = pour_spot(opened, cast.free_face(comp), th["min_inlet"],
                           thin_compartment(ctx, comp, th["min_inlet"]))
            for s in by_cast.get(index, []):
                why = _sprue_problem(ctx, cast, comp, s, th)
                if why is None:
                    ok = True
                    sprue_discs.append(disc(s["xy"], s["diameter"]))
            if not ok:
                wide = widest_opening(opened)
                return (index, "cast",
                        f"rule 2 (pour inlet, {RULES_2}): the compartment of {', '.join(comp[:6])} "
                        f"({step.get('material')}) opens at the top of sheet {cast.top} only "
                        f"{wide:.2f} mm wide, with no room around for a {th['min_inlet']:g} mm (min_inlet) pour, and "
                        f"no sprue reaches it: pour it at another stack height, or declare a sprue"), skipped, notes
            if vents is not None:
                why = _vent_problem(ctx, cast, comp, vents_by_cast.get(index, []), sprue_discs, th)
                if why:
                    return (index, "cast", f"rule 3 (vents, {RULES_2}): {why}"), skipped, notes
    return None, skipped, notes


def _sprue_problem(ctx, cast, comp, s, th):
    """Why sprue s does not serve compartment comp (None if it does)."""
    try:
        xy = (float(s["xy"][0]), float(s["xy"][1]))
        d = float(s["diameter"])
        first, last = int(s["layers"][0]), int(s["layers"][1])
    except (KeyError, TypeError, ValueError, IndexError):
        return "malformed"
    if d < th["min_inlet"] - FIT_TOL:
        return "too narrow"
    if last != cast.top or first < 1 or first > last:
        return "does not reach the top of the stack"
    hole = disc(xy, d).buffer(-FIT_TOL)
    comp_set = set(comp)
    bottom = [ctx.emap[i] for i in comp if ctx.emap[i].layer == first - 1]
    if not any(e.polygon.buffer(FIT_TOL).contains(hole) for e in bottom):
        return "does not reach the compartment"
    for j in range(first, min(last + 2, ctx.n_layers)):
        for x in ctx.inst.layers[j].elements:
            if (x.id not in comp_set or j > last) and x.polygon.intersects(hole) \
                    and x.polygon.intersection(hole).area > ctx.eps_area:
                return f"opens into {x.id}"
    if not cast.cover.is_empty and cast.cover.intersection(hole).area > ctx.eps_area:
        return "covered"
    return None


def _vent_problem(ctx, cast, comp, vents, sprue_discs, th):
    reach = 0.5 * th["vent_spacing"] * (1 + 1e-3) + FIT_TOL
    for eid, ceiling, escape, blocked in cast.ceilings(comp):
        if ceiling.is_empty or ceiling.area <= VENT_AREA_TOL:
            continue
        mine = []
        for v in vents:
            try:
                p = Point(float(v["xy"][0]), float(v["xy"][1]))
            except (KeyError, TypeError, ValueError, IndexError):
                continue
            if not ceiling.buffer(FIT_TOL).contains(p):
                continue
            if not blocked.is_empty and blocked.buffer(-FIT_TOL).contains(p):
                continue              # the pipe would open into another cavity or cured material
            mine.append(p)
        esc = _union([escape] + list(sprue_discs))
        for piece in _polys(ceiling):
            if piece.area <= VENT_AREA_TOL or (not esc.is_empty and piece.distance(esc) <= 2 * FIT_TOL):
                continue
            if not any(piece.buffer(FIT_TOL).contains(p) for p in mine):
                p = piece.representative_point()
                return (f"the ceiling of {eid} (layer {ctx.emap[eid].layer}) has a high point near "
                        f"({p.x:.1f}, {p.y:.1f}) that no vent reaches and the air cannot leave sideways: "
                        f"add a vent there")
        reached = [p.buffer(reach, quad_segs=32) for p in mine]
        if not esc.is_empty:
            reached.append(esc.buffer(reach, quad_segs=32))
        left = ceiling.difference(_union(reached)) if reached else ceiling
        bad = [p for p in _polys(left) if p.area > VENT_AREA_TOL]
        if bad:
            p = max(bad, key=lambda g: g.area).representative_point()
            return (f"the ceiling of {eid} (layer {ctx.emap[eid].layer}) has {sum(g.area for g in bad):.3g} mm² "
                    f"farther than {th['vent_spacing'] / 2:g} mm from any vent or opening (e.g. at "
                    f"{p.x:.1f}, {p.y:.1f}): trapped air; add a vent there")
    return None


# ------------------------------------------------------------ minimum batch

def merge_small_casts(rel, phases, th, spillage=0.15, end=None, build=None):
    """Rule 1's minimum batch on the planner's cast sequence: casts below
    `min_batch_ml` joined to another cast of their material where the
    sequence stays valid (batches.merge_small_casts), within a fifth of the
    time left before `end`."""
    import time
    from . import batches
    deadline = None
    if end is not None:
        now = time.perf_counter()
        deadline = now + 0.2 * max(0.0, end - now)
    return batches.merge_small_casts(rel, phases, float(th.get("min_batch_ml", 0.0) or 0.0), spillage,
                                     deadline, build)
