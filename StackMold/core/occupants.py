"""Occupants: what is placed in the box besides sheets and props, and the
loose sheet pieces that must be kept from floating (castability.md,
rules 4 and 5).

- A *fixture* (a printed holder with its component), a printed *insert* and
  a *pin* are solids in the mold frame with a footprint per layer
  (`model.Occupant`). Each is placed by a step (`insert_fixture`,
  `insert_insert`, `insert_pin`) and stays until demold unless a
  `remove_*` step takes it out. Placing one needs the sheets of its layers
  in the box, nothing solid or propped where it goes (bar the pocket it
  shares with its cast) and something to rest on; while placed it covers
  the compartments under it (no pouring through it) and blocks props and
  sheets over it like cured material.
- An *island* is a sheet piece enclosed by the object. Standing in a liquid
  denser than the sheet it floats up unless a held piece of the sheet above
  overlaps it or a pin holds it to a held piece or the base plate.

The verifier calls the `sim_*` functions from its Simulator (one line per
hook); the planner calls `Scheduler` to emit the steps at the right time.
Plain shapely; no FreeCAD, no OCP.
"""

import math

import shapely.wkt
from shapely.geometry import Point, Polygon, MultiPolygon
from shapely.ops import unary_union

from .castability import THRESHOLDS
from .model import Occupant, polygons

PLACE_OPS = {"insert_fixture": "fixture", "insert_insert": "insert", "insert_pin": "pin"}
REMOVE_OPS = {"remove_fixture": "fixture", "remove_insert": "insert", "remove_pin": "pin"}
OPS = tuple(PLACE_OPS) + tuple(REMOVE_OPS)
# sheet pieces narrower than this around a pin hole do not hold it
PIN_DIAMETER = 2.0            # mm, steel dowel (small-part catalog)
PIN_MARGIN = 1.0              # mm of sheet left around the hole
THIN_PIN_DIAMETER = 1.0       # mm, steel wire pin for islands too small for the dowel
THIN_PIN_MARGIN = 0.5         # mm
BASE_DEPTH = 3.0              # mm a pin reaches into the base plate


def threshold(source, name):
    """A castability threshold from options, a dict of thresholds or the defaults."""
    v = source.get(name) if isinstance(source, dict) else getattr(source, name, None)
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else THRESHOLDS[name]


def _empty():
    return Polygon()


def _union(geoms):
    geoms = [g for g in geoms if g is not None and not g.is_empty]
    return unary_union(geoms) if geoms else _empty()


def _parse(text):
    try:
        return shapely.wkt.loads(text) if isinstance(text, str) else _empty()
    except Exception:
        return _empty()


def pockets(o):
    """layer -> the part of the occupant's footprint it is designed to share
    with the cast (the component's body, an insert's whole footprint)."""
    if o.kind == "insert":
        return dict(o.footprints)
    if o.kind == "pin":
        return {}
    raw = o.extra.get("pockets") or {}
    return {int(k): _parse(v) for k, v in raw.items()}


def pin_occupants(pins, n_layers):
    """The plan's `pins` list as occupants (a disc in every layer it crosses)."""
    out = []
    for p in pins or []:
        try:
            a, b = int(p["layers"][0]), int(p["layers"][-1])
            x, y = float(p["xy"][0]), float(p["xy"][1])
            r = 0.5 * float(p["diameter"])
        except (KeyError, IndexError, TypeError, ValueError):
            continue
        disc = Point(x, y).buffer(r, 32)
        fps = {k: disc for k in range(max(a, 0), min(b, n_layers - 1) + 1)}
        extra = {"pin": p}
        if p.get("bar"):
            extra["above"] = p["bar"]      # the hold-down bar lies over the top sheet
        out.append(Occupant(str(p.get("id")), "pin", fps, None, extra))
    return out


def all_occupants(instance):
    """Fixtures and inserts of the instance and its pins, by id."""
    occ = {o.id: o for o in getattr(instance, "occupants", []) or []}
    for o in pin_occupants(instance.extra.get("pins"), len(instance.layers)):
        occ.setdefault(o.id, o)
    return occ


def passage(o, j):
    """What sheet j must leave open for the occupant: every footprint at
    or below layer j (it is lowered into place from above)."""
    return _union([fp for k, fp in o.footprints.items() if k <= j])


# ------------------------------------------------------------ verifier

class _State:
    def __init__(self, sim):
        self.all = all_occupants(sim.g.inst)
        self.by_component = {o.component: o for o in self.all.values() if o.component}
        self.placed = {}          # id -> step index
        self.placed_H = {}        # id -> sheets in the box when it went in
        self.sim = sim


def _st(sim):
    st = getattr(sim, "_occupants", None)
    if st is None:
        st = _State(sim)
        sim._occupants = st
    return st


def _area(a):
    return f"{a:.1f} mm²" if a >= 0.1 else f"{a:.3f} mm²"


def _occupant_of_step(sim, step):
    st = _st(sim)
    oid = step.get("id")
    if not isinstance(oid, str):
        return None        # a malformed id: the structure check names it
    return st.all.get(oid) or (st.by_component.get(oid) if step.get("op") in ("insert_component", "insert_fixture")
                               else None)


def handles(sim, step):
    """True when the occupant rules decide this step (an occupant op, or a
    component booking whose component has a real fixture)."""
    op = step.get("op")
    if op in ("insert_component", "insert_fixture"):     # a booked component without a fixture: verify.py
        return _occupant_of_step(sim, step) is not None
    return op in OPS


def sim_structure(sim, step):
    op = step.get("op")
    oid = step.get("id")
    if not isinstance(oid, str):
        return f"{op} needs 'id', the {op.split('_', 1)[1]}'s id"
    o = _occupant_of_step(sim, step)
    if o is None:
        return (f"plan refers to {op.split('_', 1)[1]} {oid} which is not among this plan's occupants "
                f"or pins: is the plan for another instance?")
    want = PLACE_OPS.get(op) or REMOVE_OPS.get(op)
    if want and o.kind != want:
        return f"{op} names {oid}, which is a {o.kind}: use {op.split('_')[0]}_{o.kind}"
    return None


def sim_apply(sim, step, index):
    o = _occupant_of_step(sim, step)
    if step["op"].startswith("remove_"):
        return _remove(sim, o, index)
    return _place(sim, o, index)


def _what(o):
    if o.kind == "fixture":
        return f"fixture {o.id}" + (f" (component {o.component})" if o.component else "")
    return f"{o.kind} {o.id}"


def _place(sim, o, index):
    st, g = _st(sim), sim.g
    if o.id in st.placed:
        return f"{_what(o)} is already placed (step {st.placed[o.id] + 1})"
    first, last = o.layers
    # its layers above the stack (last >= H) stand on the top sheet; the
    # sheets come down around it later, through their cut-outs
    if first >= sim.H or (o.kind == "pin" and last >= sim.H):
        return (f"{_what(o)} crosses layers {first}..{last} but {sim._sheets_text()}: "
                f"add sheets up to {last + 1} before placing it")
    pk = pockets(o)
    for k, fp in sorted(o.footprints.items()):
        for i in g.by_layer[k] if 0 <= k < g.n_layers else []:
            a = g.polys[i].intersection(fp).area
            if a <= g.eps_area:
                continue
            if sim.status[i] != "empty":
                return (f"{_what(o)} collides with {sim._full(i, True)} in layer {k} ({_area(a)}): "
                        f"place it before that compartment is filled, or after the prop is out")
            outside = g.polys[i].intersection(fp).difference(pk.get(k, _empty())).area
            if outside > g.eps_area:
                return (f"{_what(o)} reaches {_area(outside)} into {sim._full(i)} beyond its pocket: "
                        f"the cast would lock it in; make its holder clear the cavity")
        # what stands above its footprint keeps it from being lowered in
        for i in range(len(g.els)):
            if g.layer[i] > k and sim.status[i] != "empty":
                a = g.polys[i].intersection(fp).area
                if a > g.eps_area:
                    return (f"{_what(o)} cannot be lowered into layer {k}: {sim._full(i, True)} stands over "
                            f"its place ({_area(a)})")
        for pid in st.placed:
            q = st.all[pid]
            for kk, qfp in q.footprints.items():
                if kk < k:
                    continue
                a = qfp.intersection(fp).area
                if a > g.eps_area:
                    if kk == k:
                        return f"{_what(o)} collides with {_what(q)} in layer {k} ({_area(a)})"
                    return (f"{_what(o)} cannot be lowered into layer {k}: {_what(q)} is placed over its "
                            f"place (layer {kk}, {_area(a)}); place the lower one first")
    for j in range(last + 1, min(sim.H, g.n_layers)):
        shut = _union(list(o.footprints.values())).difference(g.cavity(j)).area
        if shut > g.eps_area:
            return (f"{_what(o)} cannot be lowered into place: sheet {j} above it is already in the box and "
                    f"covers {_area(shut)} of its way down; place it before adding sheet {j}")
    if not _supported(sim, o):
        return (f"{_what(o)} is not supported: nothing under layer {first} holds it up (no sheet, cured "
                f"material or placed part below its footprint); rest it on a sheet")
    st.placed[o.id] = index
    st.placed_H[o.id] = sim.H
    return None


def _supported(sim, o):
    """It rests somewhere: on the base plate, or a footprint of some layer
    k lies over sheet k-1's solid, cured or propped material of layer k-1
    or another placed occupant (a holder over the top sheet rests on it)."""
    if o.kind == "pin":
        return True           # a pin's anchor is checked by the island rule
    g, st = sim.g, _st(sim)
    layered = dict(o.footprints)
    if o.extra.get("above"):
        layered[g.n_layers] = _parse(o.extra["above"])
    for k, fp in layered.items():
        if k == 0:
            return True
        below = k - 1
        held = [g.sheet(below).difference(passage(o, below))]
        held += [g.polys[i] for i in g.by_layer[below] if sim.status[i] in ("solid", "prop")]
        held += [st.all[p].footprints[below] for p in st.placed if below in st.all[p].footprints]
        if fp.intersection(_union(held)).area > g.eps_area:
            return True
    return False


def _remove(sim, o, index):
    st, g = _st(sim), sim.g
    if o.id not in st.placed:
        return f"{_what(o)} is not placed: there is nothing to take out"
    pk = pockets(o)
    for k, fp in o.footprints.items():
        free = fp.difference(pk.get(k, _empty()))
        for i in range(len(g.els)):
            if sim.status[i] == "empty" or g.layer[i] < k:
                continue
            region = fp if g.layer[i] > o.layers[1] else free
            a = g.polys[i].intersection(region).area
            if a > g.eps_area:
                return (f"{_what(o)} cannot be taken out: {sim._full(i, True)} holds it "
                        f"({_area(a)} over its layer-{k} footprint)")
    del st.placed[o.id]
    return None


def sim_cover(sim, k):
    """Union of the footprints, in layers >= k, of the placed occupants."""
    st = _st(sim)
    if not st.placed:
        return _empty()
    return _union([fp for p in st.placed for kk, fp in st.all[p].footprints.items() if kk >= k] +
                  [_parse(st.all[p].extra.get("above")) for p in st.placed if st.all[p].extra.get("above")])


def covered_by_occupants(state_or_plan, layer):
    """What placed fixtures and inserts cover over the compartments of
    `layer`: a Simulator (its placed occupants) or, for a plan, every
    occupant of the plan (upper bound)."""
    if hasattr(state_or_plan, "g") and hasattr(state_or_plan, "status"):
        return sim_cover(state_or_plan, layer)
    inst = getattr(state_or_plan, "instance", state_or_plan)
    return _union([fp for o in getattr(inst, "occupants", []) or [] for k, fp in o.footprints.items()
                   if k >= layer])


def sim_blocking(sim, i, inserting):
    """Why a prop cannot go into / come out of element i because of an
    occupant: one standing over it, or (inserting) one in the compartment."""
    st, g = _st(sim), sim.g
    k = g.layer[i]
    why = []
    for pid in st.placed:
        o = st.all[pid]
        for kk, fp in o.footprints.items():
            if kk > k or (inserting and kk == k):
                a = g.polys[i].intersection(fp).area
                if a > g.eps_area:
                    where = "stands over it" if kk > k else "stands in its compartment"
                    why.append(f"{_what(o)} {where} ({_area(a)} in layer {kk})")
                    break
    return why


def sim_sheet(sim, j, lifting):
    """Why sheet j cannot be lifted (or lowered) past the placed occupants:
    one resting on it, or wider above it than its cut-out."""
    st, g = _st(sim), sim.g
    for pid in st.placed:
        o = st.all[pid]
        if not lifting and o.extra.get("above") and j >= st.placed_H.get(pid, g.n_layers):
            return (f"sheet {j} cannot be placed: {_what(o)} lies on top of the stack "
                    f"(placed with {st.placed_H[pid]} sheets); take it out first")
        solid = g.sheet(j).difference(passage(o, j))
        for k, fp in o.footprints.items():
            if k > j:
                a = fp.intersection(solid).area
                if a > g.eps_area:
                    verb = "lifted" if lifting else "placed"
                    return (f"sheet {j} cannot be {verb}: {_what(o)} rests on it ({_area(a)} of its layer-{k} "
                            f"footprint over sheet {j}'s solid); take it out first")
    return None


def sim_cast(sim, listed, mat):
    """Occupant and island problems of a cast (None when fine): the cast
    must not lock an occupant in beyond its pocket, and no loose island
    piece may stand in a liquid denser than the sheet (rule 5)."""
    st, g = _st(sim), sim.g
    for pid in st.placed:
        o = st.all[pid]
        pk = pockets(o)
        for i in listed:
            k = g.layer[i]
            if k in o.footprints:
                a = g.polys[i].intersection(o.footprints[k]).difference(pk.get(k, _empty())).area
                if a > g.eps_area:
                    return (f"the cast of {mat} would lock {_what(o)} in: it reaches {_area(a)} into "
                            f"{sim._full(i)} beyond its pocket")
    if not _islands_apply(sim):
        return None
    m = g.inst.materials.get(mat)
    density = float(getattr(m, "density_g_per_ml", 1.1) if m else 1.1)
    limit = threshold(getattr(sim, "castability", None) or {}, "sheet_density")
    if density <= limit:
        return None
    for k, piece in floating_islands(g, sim.H, listed, placed_pins(sim)):
        p = piece.representative_point()
        return (f"a loose island of sheet {k} ({_area(piece.area)} near x={p.x:.1f}, y={p.y:.1f}) stands in the "
                f"liquid {mat} ({density:g} g/ml, denser than the sheet's {limit:g} g/ml) and would float up: "
                f"pin it to the base plate or a held piece, or hold it by the sheet above")
    return None


def _islands_apply(sim):
    rules = getattr(sim, "rules", None)
    return rules == "mold-model/2" or bool(sim.g.inst.extra.get("pins"))


def placed_pins(sim):
    st = _st(sim)
    return [st.all[p].extra["pin"] for p in st.placed if st.all[p].kind == "pin"]


def skipped(sim):
    """Checks of this module the plan gave no data for."""
    if _islands_apply(sim):
        return []
    return ["rule 5 (islands): a mold-model/1 plan without pins; loose islands were not checked"]


# ------------------------------------------------------------ islands

_pieces = polygons


class _Sheets:
    """Sheet pieces per layer (R - C_k), islands marked, for one instance."""

    def __init__(self, g):
        self.g = g
        self._pieces = {}

    def pieces(self, k):
        if k not in self._pieces:
            g = self.g
            r = g.outline.exterior
            out = []
            for p in _pieces(g.sheet(k)):
                if p.area > g.eps_area:
                    out.append((p, p.distance(r) > g.eps_len))
            self._pieces[k] = out
        return self._pieces[k]


def _sheets(g):
    s = getattr(g, "_occ_sheets", None)
    if s is None:
        s = _Sheets(g)
        g._occ_sheets = s
    return s


def _pinned(sheets, k, piece, pins):
    for p in pins:
        a, b = int(p["layers"][0]), int(p["layers"][-1])
        if not a <= k <= b:
            continue
        pt = Point(float(p["xy"][0]), float(p["xy"][1]))
        if not piece.contains(pt):
            continue
        if a == 0 or p.get("anchor") == "bar":
            return True        # into the base plate, or hanging from a bar clamped to the frame
        for end in (a, b):
            for q, island in sheets.pieces(end):
                if not island and q.contains(pt):
                    return True
    return False


def _held(sheets, k, piece, H, pins, depth=0):
    """A non-island piece is held by the brackets; an island by a pin or by
    a held piece of the placed sheet above overlapping it."""
    if _pinned(sheets, k, piece, pins):
        return True
    if k + 1 >= H or depth > 64:
        return False
    g = sheets.g
    for q, island in sheets.pieces(k + 1):
        if q.intersection(piece).area > g.eps_area:
            if not island or _held(sheets, k + 1, q, H, pins, depth + 1):
                return True
    return False


def floating_islands(g, H, listed, pins):
    """[(layer, piece)] of placed island pieces touching the liquid of
    element indices `listed` and neither pinned nor held from above."""
    sheets = _sheets(g)
    out = []
    liquid = {}
    for i in listed:
        liquid.setdefault(g.layer[i], []).append(g.polys[i])
    for k in range(min(H, g.n_layers) - 1, -1, -1):
        near = liquid.get(k, []) + liquid.get(k - 1, [])
        if not near:
            continue
        for piece, island in sheets.pieces(k):
            if not island:
                continue
            if not any(piece.distance(e) <= g.eps_len for e in liquid.get(k, [])) and \
                    not any(piece.intersection(e).area > g.eps_area for e in liquid.get(k - 1, [])):
                continue
            if not _held(sheets, k, piece, H, pins):
                out.append((k, piece))
    return out


def make_pin(g, k, piece, pin_id, diameter=None, thickness=None, H=None, liquid=(), others=()):
    """The pin that holds island `piece` of sheet k: the catalog's steel
    dowel, or the thin one for a piece too small to take it; None when
    neither goes in (see _one_pin). `others`: pins already placed, whose
    holes the new one must keep clear of in every sheet both cross."""
    sizes = [(diameter, PIN_MARGIN)] if diameter else [(PIN_DIAMETER, PIN_MARGIN), (THIN_PIN_DIAMETER, THIN_PIN_MARGIN)]
    for d, margin in sizes:
        pin = _one_pin(g, k, piece, pin_id, d, margin, thickness, H, liquid, others)
        if pin is not None:
            return pin
    return None


def _keep_clear(region, j, r, others):
    """`region` (where the new pin's axis may go in sheet j) less the
    neighbourhood of every other pin through sheet j: two holes side by
    side need a web of sheet between them."""
    for p in others:
        a, b = int(p["layers"][0]), int(p["layers"][-1])
        if a <= j <= b:
            region = region.difference(Point(float(p["xy"][0]), float(p["xy"][1])).buffer(
                r + 0.5 * float(p["diameter"]) + PIN_MARGIN, 16))
    return region


def _one_pin(g, k, piece, pin_id, diameter, margin, thickness=None, H=None, liquid=(), others=()):
    """A pin down through island `piece` of sheet k and the sheet pieces
    under it into a held piece or the base plate. When its column meets a
    cavity first and sheet k is the top of the stack (H = k + 1), the pin
    hangs from a hold-down bar laid over the top sheet from the pin to the
    nearest frame edge, clamped there. None when neither works."""
    sheets = _sheets(g)
    r = 0.5 * diameter + margin
    region = _keep_clear(piece.buffer(-r), k, 0.5 * diameter, others)
    if region.is_empty:
        return None
    j = k - 1
    anchor = None
    while j >= 0:
        nxt = None
        for q, island in sheets.pieces(j):
            cand = _keep_clear(region.intersection(q.buffer(-r)), j, 0.5 * diameter, others)
            if cand.area > 1e-6:
                nxt = (cand, island)
                break
        if nxt is None:
            # a cavity under it: a pin there would stand in the cast
            return _bar_pin(g, k, j + 1, region, pin_id, diameter, thickness, H, liquid)
        region = nxt[0]
        if not nxt[1]:
            anchor = j
            break
        j -= 1
    first = 0 if anchor is None else anchor
    pt = _inner_point(region)
    t = float(thickness or g.inst.sheet_thickness)
    length = (k - first + 1) * t + (BASE_DEPTH if anchor is None else 0.0)
    return {"id": pin_id, "diameter": diameter, "length": round(length, 3),
            "pieces": list(range(first, k + 1)), "layers": [first, k],
            "xy": [round(pt.x, 4), round(pt.y, 4)], "anchor": "base plate" if anchor is None else f"sheet {anchor}"}


BAR_WIDTH = 8.0    # mm, hold-down bar over the top sheet


BAR_DIRECTIONS = 24   # ways a bar may run from its pin to the frame


def _bar_pin(g, k, first, region, pin_id, diameter, thickness, H, liquid=()):
    """The hold-down bar runs from the pin to the frame over the top sheet.
    It must not close the pour: of the ways to the frame (the nearest edge
    and BAR_DIRECTIONS rays) it takes the one covering the least of the
    cast's compartments in the top layer, then the shortest, and none that
    leaves a compartment there without a pour opening (`liquid`: their
    polygons)."""
    from shapely.geometry import LineString
    from shapely.ops import nearest_points
    from .castability import THRESHOLDS, has_disc
    if H is None or k != H - 1:
        return None
    pt = _inner_point(region)
    ends = [nearest_points(pt, g.outline.exterior)[1]]
    far = 2.0 * max(g.outline.bounds[2] - g.outline.bounds[0], g.outline.bounds[3] - g.outline.bounds[1])
    for a in range(BAR_DIRECTIONS):
        ang = 2 * math.pi * a / BAR_DIRECTIONS
        ray = LineString([(pt.x, pt.y), (pt.x + far * math.cos(ang), pt.y + far * math.sin(ang))])
        hit = ray.intersection(g.outline.exterior)
        if not hit.is_empty:
            ends.append(nearest_points(pt, hit)[1])
    tops = [p for p in liquid if not p.is_empty]
    best = None
    for end in ends:
        bar = LineString([(pt.x, pt.y), (end.x, end.y)]).buffer(0.5 * BAR_WIDTH, cap_style=2, join_style=2)
        bar = bar.union(pt.buffer(0.5 * BAR_WIDTH, 16)).intersection(g.outline)
        covered = sum(bar.intersection(p).area for p in tops)
        def closes(p):
            left = p.difference(bar)
            if has_disc(p, THRESHOLDS["min_inlet"]):
                return not has_disc(left, THRESHOLDS["min_inlet"])
            return left.area < 0.5 * p.area      # a thin wall keeps most of its top open
        if any(closes(p) for p in tops):
            continue     # it would close a compartment's opening
        key = (round(covered, 3), pt.distance(end))
        if best is None or key < best[0]:
            best = (key, bar)
    if best is None:
        return None
    bar = best[1]
    t = float(thickness or g.inst.sheet_thickness)
    return {"id": pin_id, "diameter": diameter, "length": round((k - first + 1) * t + t, 3),
            "pieces": list(range(first, k + 1)), "layers": [first, k],
            "xy": [round(pt.x, 4), round(pt.y, 4)], "anchor": "bar",
            "bar": shapely.wkt.dumps(bar, rounding_precision=4)}


def _inner_point(region):
    from shapely.ops import polylabel
    best = max(_pieces(region), key=lambda p: p.area)
    try:
        return polylabel(best, tolerance=0.05)
    except Exception:
        return best.representative_point()


# ------------------------------------------------------------ planner

def _place_in(built, start, h0, step, need):
    """Put `step` into the steps `built[start:]` (which begin with h0
    sheets) where the stack first has `need` sheets, splitting the
    add_sheets that passes it. False if the stack never passes `need`."""
    H = h0
    for i in range(start, len(built)):
        s = built[i]
        op = s.get("op")
        if op == "add_sheets":
            to = int(s["to"])
            if H <= need < to:
                if H == need:
                    built.insert(i, step)
                else:
                    built[i:i + 1] = [{"op": "add_sheets", "to": need}, step, {"op": "add_sheets", "to": to}]
                return True
            H = to
        elif op == "remove_sheets":
            H = int(s["to"])
    return False


class Scheduler:
    """When the planner's steps place and take out occupants: each fixture
    and insert right before the first cast that fills its pocket, taken out
    when the next casts begin once every pocket compartment is cured; pins
    before the first cast whose liquid would float an island."""

    def __init__(self, instance):
        from .verify import _Geometry
        self.inst = instance
        self.g = _Geometry(instance)
        self.pending = [o for o in getattr(instance, "occupants", []) or [] if o.kind != "pin"]
        self.placed = []
        self.pins = []
        self.cured = set()

    def _pocket_elements(self, o):
        g = self.g
        out = set()
        for k, fp in pockets(o).items():
            for i in g.by_layer[k] if 0 <= k < g.n_layers else []:
                if g.polys[i].intersection(fp).area > g.eps_area:
                    out.add(g.els[i].id)
        return out

    def removals(self):
        """remove_* steps for occupants whose pockets are all cured."""
        steps = []
        keep = []
        for o in self.placed:
            lifts_off = o.kind != "fixture" or o.extra.get("removable")
            if lifts_off and self._pocket_elements(o) <= self.cured:
                steps.append({"op": f"remove_{o.kind}", "id": o.id})
            else:
                keep.append(o)
        self.placed = keep
        return steps

    def before_cast(self, ids, H, materials, built=None, start=0, h0=0):
        """Steps to put in right before a cast group of element ids `ids`
        (H sheets placed). A fixture or insert goes in as soon as the
        sheets of its layers are in during the transition `built[start:]`
        (from h0 sheets): an add_sheets past its top is split around it,
        so that no sheet above lies over its place yet."""
        steps = []
        ids = set(ids)
        left, now = [], []
        for o in self.pending:
            if self._pocket_elements(o) & ids:
                now.append(o)
                self.placed.append(o)
            else:
                left.append(o)
        self.pending = left
        # lowest first: nothing placed may stand over the place of the next
        for o in sorted(now, key=lambda x: (x.layers[0], x.id)):
            step = {"op": f"insert_{o.kind}", "id": o.id}
            if built is None or not _place_in(built, start, h0, step, o.layers[1] + 1):
                steps.append(step)
        dense = any(float(getattr(self.inst.materials.get(m), "density_g_per_ml", 1.1))
                    > THRESHOLDS["sheet_density"] for m in materials)
        if dense:
            listed = [self.g.index[x] for x in ids if x in self.g.index]
            while True:
                floating = floating_islands(self.g, H, listed, self._standing_pins())
                if not floating:
                    break
                k, piece = floating[0]
                pin = make_pin(self.g, k, piece, f"pin_{len(self.pins) + 1}", H=H,
                               liquid=[self.g.polys[i] for i in listed if self.g.layer[i] == H - 1],
                               others=self._standing_pins())
                if pin is None:
                    break            # nothing holds it: the verifier names it
                self.pins.append(pin)
                steps.append({"op": "insert_pin", "id": pin["id"]})
                if pin.get("anchor") == "bar":
                    self.placed += pin_occupants([pin], self.g.n_layers)   # taken out after the cure
        return steps

    def _standing_pins(self):
        """Pins in the mold now: every pin into the base plate or a held
        piece stays; a bar's pin is out again after its cure."""
        bar_in = {o.id for o in self.placed if o.kind == "pin"}
        return [p for p in self.pins if p.get("anchor") != "bar" or p["id"] in bar_in]

    def after_cure(self, ids):
        self.cured |= set(ids)

    def leftover(self):
        """Occupants never placed (no cast fills their pocket): placed at the
        end so the plan still says where they go."""
        steps = [{"op": f"insert_{o.kind}", "id": o.id} for o in self.pending]
        self.placed += self.pending
        self.pending = []
        return steps



# ------------------------------------------------------------ making occupants

def _wkt(g):
    from .planfile import wkt
    return wkt(g)


def _inlet_left(instance, geo, min_inlet):
    """None, or (element id, layer) whose top the holder leaves without a
    pour opening of `min_inlet`: the highest compartment the component
    reaches into, when nothing of it continues above."""
    if not geo.pockets:
        return None
    kt = max(geo.pockets)
    layer = instance.layers[kt]
    above = instance.layers[kt + 1].elements if kt + 1 < len(instance.layers) else []
    cover = _union([fp for k, fp in geo.footprints.items() if k >= kt] +
                   ([geo.above[0]] if geo.above is not None else []))
    for e in layer.elements:
        if e.polygon.intersection(geo.pockets[kt]).area <= instance.eps_area:
            continue
        if any(a.material == e.material and a.polygon.intersection(e.polygon).area > instance.eps_area
               for a in above):
            continue          # its compartment goes on up: poured from above
        open_ = e.polygon.difference(cover)
        if open_.is_empty or open_.buffer(-0.5 * min_inlet).is_empty:
            return e.id, kt
    return None


def fixture_occupant(spec, instance, fixture_id, min_inlet=None, clearance=None):
    """The Occupant of ComponentSpec `spec`'s fixture in `instance`. The
    holder keeps its cast a pour opening of `min_inlet`: a thinner wall is
    tried, else the component is refused with the reason."""
    from .errors import ParameterError
    from .fabrication import fixtures
    min_inlet = THRESHOLDS["min_inlet"] if min_inlet is None else float(min_inlet)
    clearance = THRESHOLDS["print_clearance"] if clearance is None else float(clearance)
    bad = None
    for wall in (fixtures.WALL, 1.2):
        geo = fixtures.geometry(spec, instance, wall, clearance)
        bad = _inlet_left(instance, geo, min_inlet)
        if bad is None:
            break
    mats = sorted({e.material for k, pk in geo.pockets.items() for e in instance.layers[k].elements
                   if e.polygon.intersection(pk).area > instance.eps_area})
    if len(mats) > 1:
        # cast one after the other: the first cast would need a prop where the component goes
        raise ParameterError(f"component '{spec.id}' sits across the boundary between {' and '.join(mats)}, "
                             f"which are cast separately: its fixture cannot go in while the other side is propped",
                             "move it into one material, clear of the boundary by half its width")
    if bad is not None:
        raise ParameterError(
            f"component '{spec.id}': its holder covers the top of {bad[0]} (layer {bad[1]}), leaving no pour "
            f"opening of {min_inlet:g} mm for the cast around it",
            "place the component on a side face (axis level), or where the top is wider than "
            f"its holder plus {min_inlet:g} mm")
    extra = {"pockets": {str(k): _wkt(v) for k, v in sorted(geo.pockets.items())},
             "wall": wall, "clearance": clearance, "removable": bool(geo.removable),
             "point": [round(float(x), 6) for x in spec.point],
             "normal": [round(float(x), 6) for x in spec.normal]}
    if geo.above is not None:
        extra["above"] = _wkt(geo.above[0])
    return Occupant(fixture_id, "fixture", dict(geo.footprints), spec.id, extra)


# ------------------------------------------------------------ words

def _sheets_words(a, b):
    from .fabrication.labels import sheet_label
    return f"sheet {sheet_label(a)}" if a == b else f"sheets {sheet_label(a)}-{sheet_label(b)}"


def describe_step(step, instance):
    """One line for an occupant step, in the mold maker's words."""
    op, oid = step.get("op"), step.get("id")
    o = all_occupants(instance).get(oid)
    if o is None:
        return f"{op.replace('_', ' ')} {oid}"
    a, b = o.layers
    if op in REMOVE_OPS:
        return f"Lift {_what(o)} out of the stack"
    if o.kind == "fixture":
        rest = f"; it rests on {_sheets_words(a - 1, a - 1)}" if a > 0 else ""
        return (f"Press component {o.component} into printed fixture {o.id} and set the fixture into its "
                f"cut-outs in {_sheets_words(a, b)}{rest}")
    if o.kind == "insert":
        lip = ", its lip on the top sheet" if o.extra.get("above") else ""
        return f"Set printed insert {o.id} into the compartments of {_sheets_words(a, b)}{lip}"
    p = o.extra.get("pin", {})
    head = f"Push pin {o.id} (steel, {p.get('diameter', PIN_DIAMETER):g} x {p.get('length', 0):g} mm) down " \
           f"through the loose pieces of {_sheets_words(a, b)}"
    if p.get("anchor") == "bar":
        bar = _parse(p.get("bar"))
        x0, y0, x1, y1 = bar.bounds if not bar.is_empty else (0, 0, 0, 0)
        return (f"{head}, hanging from a hold-down bar (a {BAR_WIDTH:g} x {max(x1 - x0, y1 - y0):.0f} mm strip of "
                f"sheet with a hole for the pin) laid on the top sheet out to the frame edge and clamped there")
    return f"{head} into the {p.get('anchor', 'base plate')}"
