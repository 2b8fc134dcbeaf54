"""Brute-force reference for tiny instances: the fewest casts over every
sequence of single operations of the mold model (mold-model.md), found by a
0-1 breadth-first search over full mold states (stack height and the status
of every element). Written straight from the operations table, apart from
the planner's own relations, so that the two can be compared.

A cast is followed by its cure at once: a compartment left liquid only
forbids more (no other operation while liquid, nothing may join it), so
curing at once never needs more casts.
"""

from collections import deque
from itertools import combinations

from shapely.ops import unary_union

EMPTY, PROP, SOLID = 0, 1, 2


class Reference:
    def __init__(self, inst):
        self.inst = inst
        self.els = list(inst.elements())
        self.n = len(self.els)
        self.L = len(inst.layers)
        ea, el = inst.eps_area, inst.eps_len
        self.ea = ea
        self.layer = [e.layer for e in self.els]
        self.mat = [e.material for e in self.els]
        P = [e.polygon for e in self.els]
        self.P = P
        cav = [unary_union([e.polygon for e in l.elements]) for l in inst.layers]
        self.cav = cav
        n = self.n
        self.overlap = [[P[i].intersection(P[j]).area > ea if i != j else False for j in range(n)]
                        for i in range(n)]
        tol = 0.5 * el

        def touch(a, b):
            ba, bb = a.boundary, b.boundary
            s = ba.intersection(bb).length
            if s <= el and a.distance(b) <= tol:
                s = max(s, ba.intersection(bb.buffer(tol, quad_segs=4)).length - 2 * tol)
            return s > el

        self.adj = [[j for j in range(n) if j != i and (
            (self.layer[i] == self.layer[j] and (touch(P[i], P[j]) or self.overlap[i][j]))
            or (abs(self.layer[i] - self.layer[j]) == 1 and self.overlap[i][j]))] for i in range(n)]
        # on_sheet[i][j]: element i overlaps sheet j's solid
        self.on_sheet = [[(P[i].difference(cav[j]).area > ea) for j in range(self.L)] for i in range(n)]

    # -- rules
    def sheet_ok(self, j, st):
        """Sheet j can be placed or lifted: nothing non-empty above it over its solid."""
        return not any(st[i] != EMPTY and self.layer[i] > j and self.on_sheet[i][j] for i in range(self.n))

    def free_above(self, e, H, st):
        k = self.layer[e]
        if any(self.on_sheet[e][j] for j in range(k + 1, H)):
            return False
        return not any(st[i] != EMPTY and self.layer[i] > k and self.overlap[e][i] for i in range(self.n))

    def supported(self, e, st):
        k = self.layer[e]
        if k == 0 or self.on_sheet[e][k - 1]:
            return True
        return any(self.layer[i] == k - 1 and st[i] in (PROP, SOLID) and self.overlap[e][i]
                   for i in range(self.n))

    def open_top(self, e, H, st):
        cover = [self.P[i] for i in range(self.n)
                 if self.layer[i] >= H and st[i] != EMPTY and self.overlap[e][i]]
        if not cover:
            return True
        return self.P[e].difference(unary_union(cover)).area > self.ea

    def castable_components(self, H, st):
        """Components of G (empty elements of layers < H, touching or stacked)
        that are of one material and have an open top in layer H-1."""
        ing = [self.layer[i] < H and st[i] == EMPTY for i in range(self.n)]
        seen = set()
        out = []
        for s in range(self.n):
            if not ing[s] or s in seen:
                continue
            comp = [s]
            seen.add(s)
            q = 0
            while q < len(comp):
                a = comp[q]
                q += 1
                for b in self.adj[a]:
                    if ing[b] and b not in seen:
                        seen.add(b)
                        comp.append(b)
            mats = {self.mat[i] for i in comp}
            if len(mats) != 1:
                continue
            tops = [i for i in comp if self.layer[i] == H - 1]
            if tops and any(self.open_top(t, H, st) for t in tops):
                out.append((self.mat[comp[0]], frozenset(comp)))
        return out

    def neighbours(self, state):
        """(cost, next state) for every legal operation."""
        H, st = state
        out = []
        if H < self.L and self.sheet_ok(H, st):
            out.append((0, (H + 1, st)))
        if H > 0 and self.sheet_ok(H - 1, st):
            out.append((0, (H - 1, st)))
        for e in range(self.n):
            if st[e] == EMPTY and self.layer[e] < H and self.free_above(e, H, st) and self.supported(e, st):
                out.append((0, (H, st[:e] + (PROP,) + st[e + 1:])))
            elif st[e] == PROP and self.free_above(e, H, st):
                out.append((0, (H, st[:e] + (EMPTY,) + st[e + 1:])))
        comps = self.castable_components(H, st) if H > 0 else []
        by_mat = {}
        for m, c in comps:
            by_mat.setdefault(m, []).append(c)
        for m, cs in by_mat.items():
            for r in range(1, len(cs) + 1):
                for pick in combinations(cs, r):
                    X = set().union(*pick)
                    out.append((1, (H, tuple(SOLID if i in X else s for i, s in enumerate(st)))))
        return out

    def min_casts(self, limit_states=200000):
        start = (0, (EMPTY,) * self.n)
        goal = (SOLID,) * self.n
        dist = {start: 0}
        dq = deque([start])
        while dq:
            s = dq.popleft()
            d = dist[s]
            if s[1] == goal:
                return d
            if len(dist) > limit_states:
                raise RuntimeError("instance too large for the brute force")
            for c, t in self.neighbours(s):
                nd = d + c
                if nd < dist.get(t, 1 << 30):
                    dist[t] = nd
                    if c == 0:
                        dq.appendleft(t)
                    else:
                        dq.append(t)
        return None


def min_casts(inst):
    """Fewest casts of any valid plan, or None if no plan exists."""
    return Reference(inst).min_casts()
