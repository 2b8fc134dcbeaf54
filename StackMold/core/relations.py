"""The relations between elements that the mold model's rules are made of,
computed once per instance with spatial indexes (shapely STRtree) so that the
cost grows about linearly with the number of elements.

Elements are numbered 0..n-1 in layer order (the instance's own order within
a layer); sets of elements are Python ints used as bit masks, which keeps the
planner's state checks to a few integer operations.

Relations (mold-model.md):
- touching: same layer, shared boundary longer than eps_len (boundaries
  within eps_len/2 count as shared, less the 2 x eps_len/2 a corner gains);
- stacked: layers k and k+1, overlap area > eps_area;
- outside(e, j): area(P_e - C_j) > eps_area, i.e. e overlaps sheet j's solid.
  From it: `sheet_support` (e rests on sheet k-1, or k = 0), `hb` (the lowest
  stack height that can never be lifted below once e is solid: 1 + the highest
  sheet under e that e overlaps) and `blocker(e)` (the first sheet above e
  that covers part of it: a prop in e can only be handled while H <= blocker;
  found lazily, only as far up as asked);
- above(e): elements of higher layers overlapping P_e (material left standing
  on a prop, or on an empty compartment);
- capped: elements e carrying an element of another material that rests on
  e alone (no sheet, no other element under it): e's cast has to come
  before that layer is placed, i.e. at a stack height <= layer(e) + 1.
"""

import numpy as np
import shapely
from shapely.geometry import Polygon
from shapely.ops import unary_union
from shapely.strtree import STRtree


def bits(mask):
    """Indices of the set bits of `mask`, ascending."""
    out = []
    while mask:
        low = mask & -mask
        out.append(low.bit_length() - 1)
        mask ^= low
    return out


class Relations:
    def __init__(self, instance):
        self.instance = instance
        self.eps_len = float(instance.eps_len)
        self.eps_area = float(instance.eps_area)
        els = list(instance.elements())
        self.elements = els
        self.n = n = len(els)
        self.n_layers = L = len(instance.layers)
        self.ids = [e.id for e in els]
        self.index = {e.id: i for i, e in enumerate(els)}
        self.layer = [e.layer for e in els]
        self.material = [e.material for e in els]
        self.polys = np.array([e.polygon for e in els], dtype=object)
        if n and shapely.get_precision(self.polys).any():
            # sliced sections carry a fixed precision grid, and GEOS overlays
            # on such geometries snap-round (several times slower): work on
            # floating-precision copies, as the verifier does
            self.polys = np.asarray(shapely.set_precision(self.polys, 0.0), dtype=object)
        self._area = np.asarray(shapely.area(self.polys), dtype=float) if n else np.zeros(0)
        self.area = [float(a) for a in self._area]
        self.materials = sorted(set(self.material))
        self.mat_mask = {m: 0 for m in self.materials}
        for i, m in enumerate(self.material):
            self.mat_mask[m] |= 1 << i
        self.layer_elems = [[] for _ in range(L)]
        for i, k in enumerate(self.layer):
            self.layer_elems[k].append(i)
        self.layer_mask = [sum(1 << i for i in idx) for idx in self.layer_elems]
        # below[H] = elements of layers < H
        self.below = [0] * (L + 1)
        for k in range(L):
            self.below[k + 1] = self.below[k] | self.layer_mask[k]
        self.full = self.below[L]
        self.thickness = [float(l.z1 - l.z0) for l in instance.layers]
        self.cavities = [unary_union(list(self.polys[idx])) if idx else Polygon()
                         for idx in self.layer_elems]
        for c in self.cavities:
            shapely.prepare(c)
        self._touching()
        self._stacked()
        self._sheet_relations()
        self._capped()
        self._tree = STRtree(self.polys) if n else None
        self._above = [None] * n
        self._pair = {}
        self._open_cache = {}

    # ---------------------------------------------------------- building

    def _touching(self):
        """Same-layer pairs sharing boundary longer than eps_len. Boundaries
        within tol = eps_len/2 of each other count as shared; the 2*tol that
        a mere corner contact gains that way is taken off."""
        n = self.n
        self.touch = [0] * n
        eps = self.eps_len
        tol = 0.5 * eps
        for idx in self.layer_elems:
            if len(idx) < 2:
                continue
            polys = self.polys[idx]
            tree = STRtree(polys)
            a, b = tree.query(polys, predicate="dwithin", distance=tol)
            keep = a < b
            a, b = a[keep], b[keep]
            if not len(a):
                continue
            ba = shapely.boundary(polys[a])
            bb = shapely.boundary(polys[b])
            shared = shapely.length(shapely.intersection(ba, bb))
            weak = np.nonzero(shared <= eps)[0]
            if len(weak):
                near = shapely.length(shapely.intersection(
                    ba[weak], shapely.buffer(bb[weak], tol, quad_segs=4))) - 2 * tol
                shared[weak] = np.maximum(shared[weak], near)
            # elements of a layer partition its cavity: an overlap (bad input)
            # matters only where the boundaries do not already touch
            over = np.zeros(len(a))
            weak = np.nonzero(shared <= eps)[0]
            if len(weak):
                over[weak] = shapely.area(shapely.intersection(polys[a[weak]], polys[b[weak]]))
            for ia, ib, s, o in zip(a, b, shared, over):
                if s > eps or o > self.eps_area:
                    i, j = idx[ia], idx[ib]
                    self.touch[i] |= 1 << j
                    self.touch[j] |= 1 << i

    def _stacked(self):
        n = self.n
        self.up = [0] * n     # stacked above (layer k+1)
        self.down = [0] * n   # stacked below (layer k-1)
        self.down_overlap = {}
        for k in range(self.n_layers - 1):
            lo, hi = self.layer_elems[k], self.layer_elems[k + 1]
            if not lo or not hi:
                continue
            tree = STRtree(self.polys[hi])
            a, b = tree.query(self.polys[lo], predicate="intersects")
            if not len(a):
                continue
            pa, pb = self.polys[lo][a], self.polys[hi][b]
            # where one covers the other the overlap is the smaller one's
            # area: a cheap predicate spares most intersections (columns)
            areas = np.empty(len(a))
            ab = shapely.covers(pa, pb)
            areas[ab] = self._area[hi][b[ab]]
            ba = ~ab & shapely.covers(pb, pa)
            areas[ba] = self._area[lo][a[ba]]
            rest = ~(ab | ba)
            if rest.any():
                areas[rest] = shapely.area(shapely.intersection(pa[rest], pb[rest]))
            for ia, ib, ar in zip(a, b, areas):
                if ar > self.eps_area:
                    i, j = lo[ia], hi[ib]
                    self.up[i] |= 1 << j
                    self.down[j] |= 1 << i
                    self.down_overlap[(j, i)] = float(ar)
        self.adj = [self.touch[i] | self.up[i] | self.down[i] for i in range(n)]

    def _outside(self, idx, j):
        """For elements `idx` (not of layer j): area(P - C_j) > eps_area."""
        polys = self.polys[idx]
        cav = self.cavities[j]
        if cav.is_empty:
            return np.asarray(shapely.area(polys) > self.eps_area)
        inside = shapely.covers(cav, polys)
        out = ~inside
        if out.any():
            sel = np.nonzero(out)[0]
            areas = shapely.area(shapely.difference(polys[sel], cav))
            out[sel] = areas > self.eps_area
        return out

    def _outside1(self, i, j):
        cav = self.cavities[j]
        P = self.polys[i]
        if cav.is_empty:
            return self.area[i] > self.eps_area
        return not cav.covers(P) and P.difference(cav).area > self.eps_area

    def _sheet_relations(self):
        n = self.n
        self.sheet_support = [self.layer[i] == 0 for i in range(n)]
        self.hb = [0] * n
        # the lowest sheet under each element that it overlaps, in layer
        # order: an element lying wholly on material of layer k-1 overlaps
        # no sheet lower than those elements do, so that bounds the scan
        # (and an element over a uniform column finds it in one test)
        out = np.zeros(n, dtype=bool)
        for k in range(1, self.n_layers):
            idx = self.layer_elems[k]
            if idx:
                out[idx] = self._outside(idx, k - 1)
        for i in range(n):
            k = self.layer[i]
            if k == 0:
                continue
            if out[i]:
                self.hb[i] = k
                self.sheet_support[i] = True
                continue
            floor = max((self.hb[d] for d in bits(self.down[i])), default=0)
            for j in range(floor - 1, -1, -1):
                if self._outside1(i, j):
                    self.hb[i] = j + 1
                    break
        # the first covering sheet above is found lazily (blocker_capped):
        # the planner only asks how far up a prop can be reached
        self._blk = [None] * n
        self._clear = [self.layer[i] + 1 for i in range(n)]

    def _capped(self):
        # capped: e carries an element u of another material that rests on
        # nothing but e (no sheet under it, no other element). u can only be
        # cast after e, and while e is cast u must be a prop standing on e,
        # which cannot hold it: e can only be cast before u's layer is placed.
        self.capped = 0
        for j in range(self.n):
            d = self.down[j]
            if d and not (d & (d - 1)) and not self.sheet_support[j]:
                e = d.bit_length() - 1
                if self.material[e] != self.material[j]:
                    self.capped |= 1 << e

    # ---------------------------------------------------------- queries

    def blocker_capped(self, i, cap):
        """min(blocker(i), cap): blocker(i) is the first sheet above element
        i that covers part of it (n_layers + 1 if none); sheets are only
        examined up to `cap`."""
        b = self._blk[i]
        if b is not None:
            return b if b < cap else cap
        j = self._clear[i]
        top = min(cap, self.n_layers)
        P = self.polys[i]
        while j < top:
            cav = self.cavities[j]
            if cav.is_empty or not cav.covers(P):
                if cav.is_empty or P.difference(cav).area > self.eps_area:
                    self._blk[i] = j
                    return j if j < cap else cap
            j += 1
        self._clear[i] = j
        if j >= self.n_layers:
            self._blk[i] = self.n_layers + 1
            return self.n_layers + 1 if self.n_layers + 1 < cap else cap
        return cap

    def blocker(self, i):
        return self.blocker_capped(i, self.n_layers + 2)


    def above(self, i, mask):
        """Elements of `mask` in higher layers overlapping P_i. Candidates
        come from the index (bounding boxes); exact overlaps are computed
        only for the candidates asked about, and cached."""
        cand = self._above[i]
        if cand is None:
            k = self.layer[i]
            cand = 0
            for c in self._tree.query(self.polys[i]):
                if self.layer[c] > k:
                    cand |= 1 << int(c)
            self._above[i] = cand
        c = cand & mask
        if not c:
            return 0
        out = 0
        todo = []
        pair = self._pair
        for j in bits(c):
            v = pair.get((i, j))
            if v is None:
                todo.append(j)
            elif v:
                out |= 1 << j
        if todo:
            areas = shapely.area(shapely.intersection(self.polys[i], self.polys[todo]))
            for j, a in zip(todo, areas):
                v = bool(a > self.eps_area)
                pair[(i, j)] = v
                if v:
                    out |= 1 << j
        return out

    def open_top(self, i, nonempty):
        """Is the top of element i not entirely covered by the non-empty
        elements (mask) of higher layers?"""
        cover = self.above(i, nonempty)
        if not cover:
            return True
        key = (i, cover)
        r = self._open_cache.get(key)
        if r is None:
            rest = self.polys[i].difference(unary_union(list(self.polys[bits(cover)])))
            r = rest.area > self.eps_area
            self._open_cache[key] = r
        return r

    # -- mold-model/2 rule 2 (and 3 under cured cover): see castability.py
    def set_castability(self, th):
        """Switch the pour-inlet test on (thresholds of castability.THRESHOLDS)."""
        self.min_inlet = float(th.get("min_inlet", 0.0) or 0.0)
        self.vent_reach = 0.5 * float(th.get("vent_spacing", 0.0) or 0.0)
        self._wide = {}
        self._body = {}
        self._pour = {}

    def pourable(self, comp, tops, nonempty, loose=0):
        """Can compartment `comp` (its elements `tops` in the top layer) be
        poured with the cured elements `nonempty` standing above: its open
        region holds a disc of min_inlet, or a sprue fits; and where cured
        material covers its top, the air reaches the opening? `loose`: the
        props of the cast (their tops are part of the face a pour stands on)."""
        if not getattr(self, "min_inlet", 0.0):
            return True
        from . import castability as cb
        cover = 0
        for t in bits(tops):
            cover |= self.above(t, nonempty)
        if not cover:
            for t in bits(tops):
                if self._is_wide(t):
                    return True
        k_top = self.layer[tops.bit_length() - 1]
        thin = not any(self._is_body(i) for i in bits(comp))
        # the face a wall is poured over depends on the props around it
        others_mask = self.layer_mask[k_top] & ~comp & ~loose if thin else 0
        key = (comp, cover, others_mask)
        r = self._pour.get(key)
        if r is not None:
            return r
        top = unary_union(list(self.polys[bits(tops)])) if tops & (tops - 1) else self.polys[tops.bit_length() - 1]
        cov = unary_union(list(self.polys[bits(cover)])) if cover else Polygon()
        opened = top.difference(cov) if cover else top
        r = cb.has_disc(opened, self.min_inlet)
        if not r and thin:
            others = list(self.polys[bits(others_mask)])
            free = self.instance.outline.difference(unary_union(others + ([cov] if cover else [])))
            r = cb.pour_spot(opened, free, self.min_inlet, True)
        esc = opened
        if not r:
            spot = cb.sprue_spot(self._sprue_candidates(comp, tops, cov), self.min_inlet)
            if spot is not None:
                r = True
                esc = esc.union(cb.disc(spot[1], self.min_inlet))
        if r and cover and self.vent_reach > 0:
            # cured material over the top cannot be vented: the air has to
            # reach the opening
            trapped = top.intersection(cov).difference(esc.buffer(self.vent_reach, quad_segs=16))
            r = trapped.area <= cb.VENT_AREA_TOL
        self._pour[key] = r
        return r

    def _is_wide(self, i):
        w = self._wide.get(i)
        if w is None:
            from . import castability as cb
            w = self._wide[i] = cb.has_disc(self.polys[i], self.min_inlet)
        return w

    def _is_body(self, i):
        w = self._body.get(i)
        if w is None:
            from . import castability as cb
            w = self._body[i] = cb.has_disc(self.polys[i], cb.WALL_FACTOR * self.min_inlet)
        return w

    def _sprue_candidates(self, comp, tops, cov):
        k_top = self.layer[tops.bit_length() - 1]
        out = []
        lows = sorted((i for i in bits(comp & ~tops) if self.layer[i] < k_top),
                      key=lambda i: (-self.layer[i], -self.area[i]))
        def blocked_of(i):
            def f():
                blocked = [cov] if not cov.is_empty else []
                for j in range(self.layer[i] + 1, min(k_top + 2, self.n_layers)):
                    blocked += [self.polys[x] for x in self.layer_elems[j]
                                if not (comp >> x) & 1 or j > k_top]
                return unary_union(blocked) if blocked else Polygon()
            return f
        for i in lows:
            if self._is_wide(i):
                out.append((self.layer[i], self.polys[i], blocked_of(i)))
        return out

    def components(self, mask, within=None):
        """Connected components (list of masks) of the elements of `mask`
        under touching/stacked adjacency restricted to `within` (default mask)."""
        within = mask if within is None else within
        comps = []
        left = mask
        adj = self.adj
        while left:
            low = left & -left
            comp = low
            frontier = low
            while frontier:
                f = frontier & -frontier
                frontier ^= f
                nb = adj[f.bit_length() - 1] & within & ~comp
                comp |= nb
                frontier |= nb
            comps.append(comp)
            left &= ~comp
        return comps

    def top_layer(self, mask):
        return self.layer[mask.bit_length() - 1] if mask else -1

    def hmin(self, solid):
        """Lowest stack height reachable with `solid` cured: sheets under
        solid material that overlaps them can never be lifted."""
        h = 0
        for i in bits(solid):
            if self.hb[i] > h:
                h = self.hb[i]
        return h

    def volume_ml(self, mask):
        return sum(self.area[i] * self.thickness[self.layer[i]] for i in bits(mask)) / 1000.0
