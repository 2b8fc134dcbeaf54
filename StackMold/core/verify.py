"""The plan verifier: simulates a plan step by step under the mold model
(mold-model.md, rules `mold-model/1`) and says whether a mold maker could
follow it, and if not, at which step and why.

It is deliberately written apart from the planner: it recomputes every
relation (touch, stacked, covered, sheet overlaps, islands) from the element
polygons with shapely, so that planner and verifier hold each other to the
rules. State is the number of placed sheets H and a status per element.
"""

import sys
from dataclasses import dataclass, field
from typing import Optional

import shapely
from shapely.geometry import Polygon, MultiPolygon, box
from shapely.ops import unary_union
from shapely.prepared import prep
from shapely.strtree import STRtree
from shapely.validation import explain_validity

from .errors import StackMoldError
from .model import Instance, Plan, RULES, RULES_1
from . import occupants as _occ

EMPTY, PROP, LIQUID, SOLID = "empty", "prop", "liquid", "solid"
STATUSES = (EMPTY, PROP, LIQUID, SOLID)

SHEET_OPS = ("add_sheets", "remove_sheets")
PROP_OPS = ("insert_prop", "remove_prop")
BOOKING_OPS = ("insert_component", "insert_fixture")
OPS = SHEET_OPS + PROP_OPS + ("cast", "cure") + BOOKING_OPS + ("demold",) + tuple(o for o in _occ.OPS if o not in BOOKING_OPS)
OPS = OPS + ("seal",)      # rule 8 barrier coats (core/compat.py)

# Summary keys a plan may state; each must equal what its steps give.
SUMMARY_COUNTS = ("casts", "cures", "sheet_ops", "prop_ops", "steps")


@dataclass
class VerifyResult:
    ok: bool
    step: Optional[int] = None      # index into plan.steps; None when ok or global
    op: str = ""
    reason: str = ""
    counts: dict = field(default_factory=dict)
    rules: str = RULES_1              # the rule set the plan was checked under
    skipped: list = field(default_factory=list)   # mold-model/2 checks not done, and why
    notes: list = field(default_factory=list)     # legal but worth telling the maker (small batches)

    def __bool__(self):
        return self.ok

    def describe(self):
        """One sentence for the mold maker (steps counted from 1)."""
        if self.ok:
            c = self.counts
            return (f"valid under {self.rules}: {c.get('casts', 0)} casts, {c.get('cures', 0)} cures, "
                    f"{c.get('sheet_ops', 0)} sheet ops, {c.get('prop_ops', 0)} prop ops "
                    f"in {c.get('steps', 0)} steps")
        if self.step is None:
            return f"invalid ({self.op}): {self.reason}"
        return (f"invalid at step {self.step + 1} of {self.counts.get('steps', '?')} "
                f"(steps[{self.step}], {self.op}): {self.reason}")


def count_steps(steps):
    """The counts of the objective, from the steps themselves."""
    ops = [s.get("op") for s in steps if isinstance(s, dict)]
    return {
        "casts": ops.count("cast"),
        "cures": ops.count("cure"),
        "sheet_ops": sum(ops.count(o) for o in SHEET_OPS),
        "prop_ops": sum(ops.count(o) for o in PROP_OPS),
        "steps": len(steps),
    }


def _area_str(a):
    return f"{a:.3g} mm²"


def _floating(geom):
    """The same geometry without a fixed precision grid: the verifier's
    own operations (the shrunk bands above all) must not snap to the grid
    another stage worked on."""
    try:
        if shapely.get_precision(geom) != 0:
            return shapely.set_precision(geom, 0.0)
    except (TypeError, shapely.errors.ShapelyError):
        pass
    return geom


def _pieces(geom):
    if geom.is_empty:
        return []
    if isinstance(geom, Polygon):
        return [geom]
    if isinstance(geom, MultiPolygon):
        return list(geom.geoms)
    return [g for g in getattr(geom, "geoms", []) if isinstance(g, Polygon) and not g.is_empty]


class _Geometry:
    """Per-element and per-layer geometry of one instance, with every
    relation the rules need computed on demand and cached."""

    def __init__(self, inst: Instance):
        self.inst = inst
        self.eps_len = float(inst.eps_len)
        self.eps_area = float(inst.eps_area)
        # boundaries closer than this count as shared (elements of one layer
        # come from one section, but may carry rounding)
        self.tol = 0.5 * self.eps_len
        self.outline = _floating(inst.outline)
        self.n_layers = len(inst.layers)
        self.els = []
        self.layer = []
        self.index = {}
        self.by_layer = []
        for k, layer in enumerate(inst.layers):
            row = []
            for e in layer.elements:
                i = len(self.els)
                self.els.append(e)
                self.layer.append(k)
                self.index.setdefault(e.id, i)
                row.append(i)
            self.by_layer.append(row)
        self.polys = [_floating(e.polygon) for e in self.els]
        self.areas = [p.area for p in self.polys]
        self.dissolvable = [inst.is_dissolvable(e.material) for e in self.els]
        self.tree = STRtree(self.polys) if self.polys else None
        self._near = {}
        self._shrunk = {}
        self._cavity_prep = {}
        self._overlap = {}
        self._touch = {}
        self._outside = {}
        self._on_sheet = {}
        self._cavity = {}
        self._sheet = {}
        self._sheet_prep = {}
        self._object = {}
        self._adj = None

    # -- layer regions
    def cavity(self, k):
        """C_k, the union of every element of layer k."""
        if k not in self._cavity:
            polys = [self.polys[i] for i in self.by_layer[k]] if 0 <= k < self.n_layers else []
            self._cavity[k] = unary_union(polys) if polys else Polygon()
        return self._cavity[k]

    def object_region(self, k):
        """O_k, the non-dissolvable elements of layer k."""
        if k not in self._object:
            polys = ([self.polys[i] for i in self.by_layer[k] if not self.dissolvable[i]]
                     if 0 <= k < self.n_layers else [])
            self._object[k] = unary_union(polys) if polys else Polygon()
        return self._object[k]

    def sheet(self, k):
        """S_k = R - C_k, the laser-cut sheet of layer k."""
        if k not in self._sheet:
            self._sheet[k] = self.outline.difference(self.cavity(k))
            self._sheet_prep[k] = prep(self._sheet[k])
        return self._sheet[k]

    def cavity_prepared(self, k):
        if k not in self._cavity_prep:
            self._cavity_prep[k] = prep(self.cavity(k))
        return self._cavity_prep[k]

    # -- element relations
    def shrunk(self, i):
        """Element i pulled in by a band of area at most eps_area/2: whatever
        misses it overlaps element i by no more than that, which settles
        most touching pairs without an overlay. -> (geometry, prepared)"""
        if i not in self._shrunk:
            p = self.polys[i]
            d = self.eps_area / (2.0 * p.length) if p.length > 0 else 0.0
            g = p.buffer(-d) if d > 0 else p      # no tolerance: every overlap counts
            if g.is_empty or p.area - g.area > 0.75 * self.eps_area:
                g = p      # a band wider than promised: give up the shortcut for this element
            self._shrunk[i] = (g, prep(g))
        return self._shrunk[i]

    def near(self, i):
        """Elements whose bounding boxes come within `tol` of element i's."""
        if i not in self._near:
            if self.tree is None:
                return []
            minx, miny, maxx, maxy = self.polys[i].bounds
            t = self.tol
            cand = self.tree.query(box(minx - t, miny - t, maxx + t, maxy + t))
            self._near[i] = sorted(int(j) for j in cand if int(j) != i)
        return self._near[i]

    def overlap(self, i, j):
        """area(P_i ∩ P_j); overlaps up to eps_area/2 may come back as 0."""
        key = (i, j) if i < j else (j, i)
        if key not in self._overlap:
            a, b = self.polys[key[0]], self.polys[key[1]]
            if not self.shrunk(key[0])[1].intersects(b):
                self._overlap[key] = 0.0
            else:
                self._overlap[key] = a.intersection(b).area
        return self._overlap[key]

    def touch_length(self, i, j):
        """Length of boundary that elements i and j share. Boundaries closer
        than the tolerance count as shared; the 2*tol that a mere corner
        contact would gain that way is taken off."""
        key = (i, j) if i < j else (j, i)
        if key not in self._touch:
            a, b = self.polys[i], self.polys[j]
            length = 0.0
            if a.distance(b) <= self.tol:
                ba, bb = a.boundary, b.boundary
                length = ba.intersection(bb).length
                if length <= self.eps_len:
                    near = ba.intersection(bb.buffer(self.tol, quad_segs=4)).length - 2 * self.tol
                    length = max(length, near)
            self._touch[key] = length
        return self._touch[key]

    def outside_cavity(self, i, k):
        """area(P_i - C_k): how much of element i a placed sheet k covers."""
        key = (i, k)
        if key not in self._outside:
            c = self.cavity(k)
            p = self.polys[i]
            if c.is_empty:
                self._outside[key] = p.area
            elif self.cavity_prepared(k).contains(self.shrunk(i)[0]):
                self._outside[key] = 0.0      # at most the band, eps_area/2
            else:
                self._outside[key] = p.difference(c).area
        return self._outside[key]

    def on_sheet(self, i, k):
        """area(P_i ∩ S_k): how much of element i lies over (or under) sheet k's solid."""
        key = (i, k)
        if key not in self._on_sheet:
            s = self.sheet(k)
            p = self.polys[i]
            if not self._sheet_prep[k].intersects(self.shrunk(i)[0]):
                self._on_sheet[key] = 0.0     # at most the band, eps_area/2
            else:
                self._on_sheet[key] = p.intersection(s).area
        return self._on_sheet[key]

    def adjacency(self):
        """Edges of the cast graph: touching elements of one layer, stacked
        elements of neighbouring layers."""
        if self._adj is None:
            adj = [[] for _ in self.els]
            for i in range(len(self.els)):
                for j in self.near(i):
                    if j < i:
                        continue
                    d = abs(self.layer[i] - self.layer[j])
                    if d == 0:
                        linked = (self.touch_length(i, j) > self.eps_len
                                  or self.overlap(i, j) > self.eps_area)
                    elif d == 1:
                        linked = self.overlap(i, j) > self.eps_area
                    else:
                        linked = False
                    if linked:
                        adj[i].append(j)
                        adj[j].append(i)
            self._adj = adj
        return self._adj

    def island_pieces(self, k):
        """Pieces of sheet k that do not touch the outline's border: they are
        enclosed by the object and can only come out upwards."""
        r = self.outline.exterior
        out = []
        for piece in _pieces(self.sheet(k)):
            if piece.area <= self.eps_area:
                continue
            if piece.distance(r) > self.eps_len:
                out.append(piece)
        return out


class Simulator:
    """The mold state under the rules. `apply(step)` returns None and
    changes the state if the step is legal, else returns why it is not and
    leaves the state as it was."""

    def __init__(self, instance: Instance, geometry: Optional[_Geometry] = None):
        self.g = geometry or _Geometry(instance)
        self.H = 0
        self.status = [EMPTY] * len(self.g.els)
        self.cast_at = {}          # element index -> step index of its cast
        self.ended_at = None       # step index of demold
        self.components = {c.id: c for c in instance.components}

    # -- state, by element id (for callers and tests)
    def state(self):
        return {e.id: self.status[i] for i, e in enumerate(self.g.els)}

    def set_state(self, sheets=None, statuses=None):
        """Put the mold in a given state (for exploring a rule on its own)."""
        if sheets is not None:
            if not 0 <= sheets <= self.g.n_layers:
                raise ValueError(f"sheets must be within 0..{self.g.n_layers}")
            self.H = int(sheets)
        for eid, st in (statuses or {}).items():
            if st not in STATUSES:
                raise ValueError(f"unknown status {st!r}")
            self.status[self.g.index[eid]] = st

    # -- naming, in the mold maker's words
    def _el(self, i):
        e = self.g.els[i]
        label = e.extra.get("label") if isinstance(e.extra, dict) else None
        return f"{e.id} '{label}'" if isinstance(label, str) and label else e.id

    def _full(self, i, with_status=False):
        e = self.g.els[i]
        s = f", {self.status[i]}" if with_status else ""
        return f"{self._el(i)} (layer {self.g.layer[i]}, {e.material}{s})"

    def _names(self, idxs, limit=6, full=False):
        idxs = list(idxs)
        names = [self._full(i, True) if full else self._el(i) for i in idxs[:limit]]
        if len(idxs) > limit:
            return ", ".join(names) + f" and {len(idxs) - limit} more"
        if len(names) <= 1:
            return "".join(names)
        return ", ".join(names[:-1]) + " and " + names[-1]

    def _sheets_text(self):
        if self.H == 0:
            return "no sheet is placed"
        if self.H == 1:
            return "only sheet 0 is placed"
        return f"sheets 0..{self.H - 1} are placed"

    # -- structure of one step: well formed, refers to things that exist
    def structure_problem(self, step):
        if not isinstance(step, dict):
            return "a step must be an object with an 'op'"
        op = step.get("op")
        if not isinstance(op, str):
            return "the step has no 'op'"
        if op not in OPS:
            return f"unknown operation '{op}' (the mold model knows {', '.join(OPS)})"
        if _occ.handles(self, step):     # fixtures, inserts, pins (occupants.py)
            return _occ.sim_structure(self, step)
        if op in SHEET_OPS:
            to = step.get("to")
            if isinstance(to, float) and to.is_integer():
                to = int(to)       # 3.0 from a hand-edited file means 3
            if isinstance(to, bool) or not isinstance(to, int):
                return f"{op} needs 'to', the whole number of sheets in the box afterwards"
        elif op in PROP_OPS:
            eid = step.get("element")
            if not isinstance(eid, str):
                return f"{op} needs 'element', the id of the element the prop fills"
            if eid not in self.g.index:
                return self._unknown_element(eid)
        elif op == "cast":
            if not isinstance(step.get("material"), str):
                return "cast needs 'material', the material poured"
            els = step.get("elements")
            if not isinstance(els, list) or not all(isinstance(x, str) for x in els):
                return "cast needs 'elements', the list of element ids it fills"
            for eid in els:
                if eid not in self.g.index:
                    return self._unknown_element(eid)
        elif op in BOOKING_OPS:
            cid = step.get("id")
            if not isinstance(cid, str):
                return f"{op} needs 'id', the component's id"
            if cid not in self.components:
                return (f"plan refers to component {cid} which is not declared in this instance's "
                        f"components: is the plan for another instance?")
        return None

    @staticmethod
    def _unknown_element(eid):
        return (f"plan refers to element {eid} which is not in this instance: "
                f"is the plan for another instance?")

    # -- one step
    def apply(self, step, index=None):
        problem = self.structure_problem(step)
        if problem:
            return problem
        op = step["op"]
        if self.ended_at is not None:
            return (f"the plan already ended with demold at step {self.ended_at + 1}: "
                    f"nothing can follow demold")
        if op not in ("cast", "cure"):
            liquid = [i for i, s in enumerate(self.status) if s == LIQUID]
            if liquid:
                cast = self.cast_at.get(liquid[0])
                when = f" from the cast at step {cast + 1}" if cast is not None else ""
                verb = "is" if len(liquid) == 1 else "are"
                return (f"{self._names(liquid)} {verb} still liquid{when}: "
                        f"cure before {op.replace('_', ' ')} (only another cast or a cure may follow a cast)")
        if _occ.handles(self, step):
            return _occ.sim_apply(self, step, index)
        return getattr(self, "_" + op)(step, index)

    def _add_sheets(self, step, index):
        K, H, g = int(step["to"]), self.H, self.g
        if K <= H:
            return f"add_sheets to {K} adds nothing: {self._sheets_text()} (H = {H})"
        if K > g.n_layers:
            return f"add_sheets to {K}: the mold has only {g.n_layers} sheets (0..{g.n_layers - 1})"
        for j in range(H, K):
            for i in range(len(g.els)):
                if g.layer[i] > j and self.status[i] != EMPTY:
                    a = g.on_sheet(i, j)
                    if a > g.eps_area:
                        return (f"sheet {j} cannot be placed: {self._full(i, True)} stands where sheet {j} "
                                f"is solid ({_area_str(a)}); the sheet would have to pass through it")
            why = _occ.sim_sheet(self, j, False)
            if why:
                return why
        self.H = K
        return None

    def _remove_sheets(self, step, index):
        K, H, g = int(step["to"]), self.H, self.g
        if K >= H:
            return f"remove_sheets to {K} lifts nothing: {self._sheets_text()} (H = {H})"
        if K < 0:
            return f"remove_sheets to {K}: cannot go below 0 sheets"
        for j in range(H - 1, K - 1, -1):     # lifted top first
            for i in range(len(g.els)):
                if g.layer[i] > j and self.status[i] != EMPTY:
                    a = g.on_sheet(i, j)
                    if a > g.eps_area:
                        what = "a prop" if self.status[i] == PROP else "cured material"
                        return (f"sheet {j} cannot be lifted: {self._full(i, True)} rests on it "
                                f"({_area_str(a)} of {what} over sheet {j}'s solid)")
            why = _occ.sim_sheet(self, j, True)
            if why:
                return why
        self.H = K
        return None

    def _blocked_above(self, i):
        """What keeps a prop from going into or out of element i: placed
        sheets over it without a hole, and material standing on it."""
        g, k = self.g, self.g.layer[i]
        standing = [j for j in g.near(i)
                    if g.layer[j] > k and self.status[j] != EMPTY and g.overlap(i, j) > g.eps_area]
        sheets = [(j, a) for j in range(k + 1, self.H)
                  for a in [g.outside_cavity(i, j)] if a > g.eps_area]
        why = []
        if standing:
            # name what sits right on it first, then what is further up
            direct = [j for j in standing if g.layer[j] == k + 1]
            higher = [j for j in standing if g.layer[j] > k + 1]
            first = direct or higher
            verb = "stands" if len(first) == 1 else "stand"
            text = f"{self._names(first, full=True)} {verb} {'on' if direct else 'over'} it"
            if direct and higher:
                text += f", with {self._names(higher, full=True)} above"
            why.append(text)
        if sheets:
            j, a = sheets[0]
            why.append(f"sheet {j} is placed over it without a hole ({_area_str(a)} of "
                       f"{self._el(i)} lies under sheet {j}'s solid)")
        return why

    def _insert_prop(self, step, index):
        g = self.g
        i = g.index[step["element"]]
        k = g.layer[i]
        if self.status[i] != EMPTY:
            return f"{self._full(i)} is {self.status[i]}, not empty: a prop can only fill an empty compartment"
        if k >= self.H:
            return (f"prop {self._el(i)} (layer {k}) has no sheet to sit in: {self._sheets_text()}; "
                    f"add sheets up to {k + 1} first")
        why = self._blocked_above(i) + _occ.sim_blocking(self, i, True)
        if k > 0:
            held = g.on_sheet(i, k - 1) > g.eps_area or any(
                g.layer[j] == k - 1 and self.status[j] in (PROP, SOLID) and g.overlap(i, j) > g.eps_area
                for j in g.near(i))
            if not held:
                under = [j for j in g.near(i) if g.layer[j] == k - 1 and g.overlap(i, j) > g.eps_area]
                if under:
                    kinds = sorted({self.status[j] for j in under})
                    why.append(f"it is not supported: it hangs over the {'/'.join(kinds)} compartment"
                               f"{'s' if len(under) > 1 else ''} {self._names(under)} of layer {k - 1}"
                               f" (a loose piece over an empty cavity falls in)")
                else:
                    why.append(f"it is not supported: nothing of layer {k - 1} holds it up")
        if len(why) == 1 and why[0].startswith("it is not supported: "):
            return f"prop {self._el(i)} (layer {k}) is not supported: " + why[0][len("it is not supported: "):]
        if why:
            return f"prop {self._el(i)} (layer {k}) cannot be inserted: " + "; and ".join(why)
        self.status[i] = PROP
        return None

    def _remove_prop(self, step, index):
        g = self.g
        i = g.index[step["element"]]
        k = g.layer[i]
        if self.status[i] != PROP:
            return f"{self._full(i)} holds no prop (it is {self.status[i]}): there is nothing to pull out"
        why = self._blocked_above(i) + _occ.sim_blocking(self, i, False)
        if why:
            return f"prop {self._el(i)} (layer {k}) cannot be pulled out: " + "; and ".join(why)
        self.status[i] = EMPTY
        return None

    def _cast(self, step, index):
        g = self.g
        mat = step["material"]
        ids = step["elements"]
        if not ids:
            return f"the cast of {mat} lists no elements"
        listed = []
        for eid in ids:
            i = g.index[eid]
            if i in listed:
                return f"the cast of {mat} lists {eid} twice"
            listed.append(i)
        for i in listed:
            st = self.status[i]
            if st == LIQUID:
                cast = self.cast_at.get(i)
                when = f" (cast at step {cast + 1})" if cast is not None else ""
                return (f"{self._el(i)} (layer {g.layer[i]}) is already liquid {g.els[i].material}{when}: "
                        f"casting {mat} into it would mix with it")
            if st == PROP:
                return f"{self._full(i)} holds a prop: pull the prop out before casting into it"
            if st == SOLID:
                return f"{self._full(i)} is already cast and cured"
        for i in listed:
            e = g.els[i]
            if e.material != mat:
                return (f"{self._full(i)} is {e.material}, not {mat}: a cast pours one material "
                        f"into elements of that material only")
        for i in listed:
            if g.layer[i] >= self.H:
                return (f"{self._full(i)} is above the placed sheets ({self._sheets_text()}): "
                        f"add sheets up to {g.layer[i] + 1} before casting into it")
        # the graph G: elements in layers < H that are empty or liquid
        adj = g.adjacency()
        in_g = [g.layer[i] < self.H and self.status[i] in (EMPTY, LIQUID) for i in range(len(g.els))]
        listed_set = set(listed)
        seen = set()
        for start in listed:
            if start in seen:
                continue
            comp = [start]
            seen.add(start)
            via = {}
            q = 0
            while q < len(comp):
                a = comp[q]
                q += 1
                for b in adj[a]:
                    if in_g[b] and b not in seen:
                        seen.add(b)
                        via[b] = a
                        comp.append(b)
            extra = [b for b in comp if b not in listed_set]
            if extra:
                return self._leak_reason(mat, listed, comp, extra, via)
            top = [b for b in comp if g.layer[b] == self.H - 1]
            if not top or not any(self._open_top(b) for b in top):
                return self._closed_reason(mat, comp, top)
        problem = _occ.sim_cast(self, listed, mat)     # occupants locked in, floating islands
        if problem:
            return problem
        for i in listed:
            self.status[i] = LIQUID
            self.cast_at[i] = index
        return None

    def _relation(self, a, b):
        la, lb = self.g.layer[a], self.g.layer[b]
        if la == lb:
            return "touches"
        return "stands on" if la > lb else "lies under"

    def _leak_reason(self, mat, listed, comp, extra, via):
        g = self.g
        liquid = [b for b in extra if self.status[b] == LIQUID]
        what = f"the cast of {mat} into {self._names(listed)}"
        if liquid:
            b = liquid[0]
            cast = self.cast_at.get(b)
            when = f" (cast at step {cast + 1})" if cast is not None else ""
            return (f"{what} would mix with the liquid {g.els[b].material} in {self._full(b)}{when}: "
                    f"their compartments are open to each other")
        b = next(x for x in comp if x in via and x not in listed)   # first reached from a listed element
        a = via[b]
        return (f"{what} would leak into {self._names(extra, full=True)}: "
                f"{self._el(a)} {self._relation(a, b)} {self._el(b)}, whose compartment is empty and open "
                f"(fill it with a prop, or cast it in the same batch if it is {mat})")

    def _open_top(self, i):
        """Some of element i's top is not covered by material standing above
        the placed sheets (props or cured elements of layers >= H)."""
        g = self.g
        rest = g.polys[i]
        cover = _occ.sim_cover(self, g.layer[i])       # placed fixtures, inserts, bars
        if not cover.is_empty:
            rest = rest.difference(cover)
        for j in g.near(i):
            if g.layer[j] >= self.H and self.status[j] != EMPTY and g.overlap(i, j) > 0:
                rest = rest.difference(g.polys[j])
                if rest.area <= g.eps_area:
                    return False
        return rest.area > g.eps_area

    def _closed_reason(self, mat, comp, top):
        g = self.g
        head = f"the cast of {mat} into {self._names(comp)} cannot be poured"
        if not top:
            highest = max(g.layer[b] for b in comp)
            return (f"{head}: its compartment reaches only layer {highest}, and sheet {highest + 1} closes it "
                    f"at the top; pour it with its top layer at the top of the stack (remove_sheets to "
                    f"{highest + 1}), or together with the empty elements above it")
        covering = sorted({j for b in top for j in g.near(b)
                           if g.layer[j] >= self.H and self.status[j] != EMPTY and g.overlap(b, j) > g.eps_area})
        if not covering:
            return (f"{head}: the top of {self._names(top)} (layer {self.H - 1}) is entirely covered by the placed "
                    f"fixtures or inserts, so the liquid has no opening to be poured in")
        return (f"{head}: the top of {self._names(top)} (layer {self.H - 1}) is entirely covered by "
                f"{self._names(covering, full=True)} standing above it, so the liquid has no opening to be "
                f"poured in")

    def _cure(self, step, index):
        liquid = [i for i, s in enumerate(self.status) if s == LIQUID]
        if not liquid:
            return "nothing is liquid: there is nothing to cure"
        for i in liquid:
            self.status[i] = SOLID
        return None

    def _booking(self, step, index):
        c = self.components[step["id"]]
        first, last = c.layers[0], c.layers[-1]
        if last >= self.H:
            return (f"component {c.id} ({c.kind}) spans layers {first}..{last} but {self._sheets_text()}: "
                    f"add sheets up to {last + 1} before placing it")
        return None

    _insert_component = _booking
    _insert_fixture = _booking

    def _seal(self, step, index):
        from . import compat
        solid = {self.g.els[i].material for i, s in enumerate(self.status) if s == SOLID}
        return compat.seal_problem(self.g.inst, step, solid)

    def _demold(self, step, index):
        g = self.g
        left = {st: [i for i, s in enumerate(self.status) if s == st] for st in (PROP, EMPTY)}
        why = []
        if left[PROP]:
            verb = "holds a prop" if len(left[PROP]) == 1 else "hold props"
            why.append(f"{self._names(left[PROP])} still {verb}: pull them out and cast those compartments")
        if left[EMPTY]:
            verb = "is" if len(left[EMPTY]) == 1 else "are"
            why.append(f"{self._names(left[EMPTY])} {verb} still empty: never cast")
        if why:
            return "cannot demold before every element is cast and cured: " + "; ".join(why)
        for k in range(g.n_layers):
            for piece in g.island_pieces(k):
                for j in range(k + 1, g.n_layers):
                    o = g.object_region(j)
                    if o.is_empty:
                        continue
                    a = piece.intersection(o).area
                    if a > g.eps_area:
                        over = [x for x in g.by_layer[j] if not g.dissolvable[x]
                                and g.polys[x].intersection(piece).area > g.eps_area]
                        around = [x for x in g.by_layer[k] if g.polys[x].distance(piece) <= g.eps_len]
                        p = piece.representative_point()
                        return (f"a piece of sheet {k} ({_area_str(piece.area)} near x={p.x:.1f}, y={p.y:.1f}), "
                                f"enclosed by {self._names(around) or 'the object'}, is trapped under "
                                f"{self._names(over)} (layer {j}, {_area_str(a)}): it cannot be lifted out; "
                                f"that region must be cast in a dissolvable material instead")
        self.ended_at = index
        return None


def instance_problem(g: _Geometry):
    """What makes an instance unfit to plan on at all (ids, layers,
    elements outside the outline or overlapping in one layer)."""
    seen = {}
    for i, e in enumerate(g.els):
        if e.id in seen:
            return f"element id {e.id} is used twice (layers {g.layer[seen[e.id]]} and {g.layer[i]})"
        seen[e.id] = i
        if e.layer != g.layer[i]:
            return f"element {e.id} says it is in layer {e.layer} but is listed in layer {g.layer[i]}"
    if g.outline.is_empty:
        return "the sheet outline is empty"
    from .validate import layer_problem   # heights vs thickness: files can be edited by hand
    problem = layer_problem(g.inst)
    if problem:
        return problem
    if not g.els:
        return "the instance has no elements: there is nothing to cast"
    for i, p in enumerate(g.polys):
        if p.is_empty:
            return f"element {g.els[i].id} (layer {g.layer[i]}) has an empty polygon"
        if not p.is_valid:
            return (f"element {g.els[i].id} (layer {g.layer[i]}) has an invalid polygon "
                    f"({explain_validity(p)})")
        out = p.difference(g.outline).area
        if out > g.eps_area:
            return (f"element {g.els[i].id} (layer {g.layer[i]}) reaches {_area_str(out)} outside the "
                    f"sheet outline: every element must lie inside the outline")
    for i in range(len(g.els)):
        for j in g.near(i):
            if j > i and g.layer[j] == g.layer[i]:
                a = g.overlap(i, j)
                if a > g.eps_area:
                    return (f"elements {g.els[i].id} and {g.els[j].id} of layer {g.layer[i]} overlap by "
                            f"{_area_str(a)}: the elements of a layer must not overlap")
    return None


def verify(plan: Plan) -> VerifyResult:
    """Simulate `plan` under mold-model/1, then check castability rules of
    mold-model/2 (core/castability.py) where the plan claims them or
    carries their data; `skipped` says which were not checked."""
    steps = list(plan.steps or [])
    counts = count_steps(steps)

    def fail(i, op, reason):
        return VerifyResult(False, i, op, reason, counts)

    g = _Geometry(plan.instance)
    problem = instance_problem(g)
    if problem:
        return fail(None, "instance", problem)
    sim = Simulator(plan.instance, g)
    sim.rules = (plan.summary or {}).get("rules")
    sim.castability = (plan.summary or {}).get("castability")
    # malformed steps and references to another instance make the plan
    # meaningless as a whole: report those before simulating anything
    for i, s in enumerate(steps):
        problem = sim.structure_problem(s)
        if not problem and isinstance(s, dict):
            from .validate import step_problem
            problem = step_problem(s)
        if problem:
            op = s.get("op") if isinstance(s, dict) and isinstance(s.get("op"), str) else "?"
            return fail(i, op, problem)
    before_cast = {}     # mold-model/2 checks read the state before each cast
    for i, s in enumerate(steps):
        if s.get("op") == "cast":
            before_cast[i] = (sim.H, list(sim.status))
        reason = sim.apply(s, i)
        if reason:
            return fail(i, s["op"], reason)
    sm = plan.summary or {}
    if sm.get("rules") == "mold-model/2" or "seals" in sm or any(s.get("op") == "seal" for s in steps):
        from . import compat      # rule 8: a cast against a cured inhibitor needs a seal
        found = compat.contact_problem(plan)
        if found:
            return fail(found[0], "cast", found[1])
    if sim.ended_at is None:
        left = [x for x, st in enumerate(sim.status) if st != SOLID]
        if left:
            tail = f": {sim._names(left)} {'is' if len(left) == 1 else 'are'} not cast and cured yet"
        else:
            tail = ": every element is cured, add a final demold step"
        return fail(None, "demold", "the plan does not end with demold" + tail)
    summary = plan.summary or {}
    from .validate import summary_problem
    problem = summary_problem(summary, counts["casts"]) if isinstance(summary, dict) else None
    if problem:
        return fail(None, "summary", problem)
    for key in SUMMARY_COUNTS:
        if key in summary:
            v = summary[key]
            if isinstance(v, bool) or not isinstance(v, int) or v != counts[key]:
                return fail(None, "summary",
                            f"the plan's summary states {key} = {v!r} but its steps give {counts[key]}: "
                            f"the summary was not written from these steps")
    from . import castability
    problem, skipped, notes = castability.check(plan, g, before_cast)
    rules = RULES if summary.get("rules") == RULES else RULES_1
    if problem:
        return VerifyResult(False, problem[0], problem[1], problem[2], counts, rules, skipped, notes)
    return VerifyResult(True, None, "", "", counts, rules, skipped, notes)


def replay(plan: Plan):
    """The mold state after each step, for step players and manuals:
    [{"step": i, "op": op, "sheets": H, "status": {id: status}}], up to the
    last legal step (a refused step ends the list)."""
    sim = Simulator(plan.instance)
    out = []
    for i, s in enumerate(plan.steps):
        if sim.apply(s, i) is not None:
            break
        out.append({"step": i, "op": s["op"], "sheets": sim.H, "status": sim.state()})
    return out


def verify_file(path):
    """-> (exit code, text): 0 valid (with counts), 1 invalid (step, op,
    why), 2 when the file cannot be read as a plan."""
    from . import planfile
    try:
        obj = planfile.read(path)
    except StackMoldError as exc:
        return 2, f"{path}: cannot read the plan: {exc}"
    except Exception as exc:      # a reader fault must still not end in a traceback
        return 2, f"{path}: cannot read the plan ({type(exc).__name__}: {exc})"
    if not isinstance(obj, Plan):
        return 2, (f"{path}: this is a layered instance (no 'steps'), not a plan; "
                   f"plan it first with `stackmold plan {path} --json PLAN`")
    res = verify(obj)
    tail = "".join(f"\n  not checked: {w}" for w in res.skipped) + "".join(f"\n  note: {w}" for w in res.notes)
    if res.ok:
        return 0, f"{path}: {res.describe()}{tail}"
    return 1, f"{path}: {res.describe()}{tail}"


def main(argv=None):
    """`python -m StackMold.core.verify PLAN.json...`: prints one line per
    plan, returns the worst exit code."""
    args = list(sys.argv[1:] if argv is None else argv)
    if not args or any(a in ("-h", "--help") for a in args):
        print("usage: verify PLAN.json [PLAN.json ...]\n"
              "exit 0 if every plan is valid, 1 if one is invalid, 2 if one cannot be read")
        return 0 if args else 2
    worst = 0
    for path in args:
        code, text = verify_file(path)
        print(text, file=sys.stdout if code == 0 else sys.stderr)
        worst = max(worst, code)
    return worst


if __name__ == "__main__":
    sys.exit(main())
