"""Lower bounds on the number of casts of any valid plan (mold-model.md),
stronger than the search's own (planner.Search.lower_bound).

Every bound here is a bound for the mold model's operations themselves
(tests/core/exhaustive.py is written straight from them), so it holds for
any plan, the planner's included, castability rules or not. The facts
they are built from (each proven where it is defined):

- a cast pours whole groups of empty elements of one material at one stack
  height H, and each group reaches layer H - 1 (its "top");
- window(e) = [layer(e), reach(e)]: the top of e's cast lies in it
  (reach: the top layer of e's same-material group; a capped element's
  cast ends at its own layer);
- stacking: an element is cast with or after everything it stands on;
  in a later cast when the materials differ or the windows do not meet;
- hmin: once e is cured the stack never comes below hb(e), so every later
  cast's top is >= hb(e) - 1: an element whose reach is below that has to
  be cast before e.

From them: a per-material longest-chain bound over these precedences
(`chain_bound`), a per-material bound from the windows (`window_bound`),
and the LP/MIP relaxation of a cast-slot model solved with HiGHS
(`mip_bound`). `root_bound` combines them within a time limit.
"""

import time

from .relations import bits


class Structure:
    """The precedences and windows of the elements of `rem` (all elements
    not cured), from relations `rel`.

    reach(e) bounds the top layer of e's cast. A cast pours whole groups
    of empty elements (a same-material group touching an element of
    another material, or an empty one of its own, below the stack would
    be one group with it): e's group at its cast lies inside e's cast, so
    it is connected, of e's material, and holds no element that has to be
    cast strictly before or strictly after e (`before`, `after`), nor one
    whose window ends below e's layer; the group reaches the cast's top.
    So the top is at most the top layer of e's component in what is
    left; a capped element's top is its own layer (relations.py). The
    windows and the precedences tighten one another, so both are
    recomputed a few rounds (each round sound given the last)."""

    ROUNDS = 4

    def __init__(self, rel, rem=None):
        self.rel = rel
        rem = rel.full if rem is None else rem
        self.rem = rem
        self.elems = bits(rem)
        layer = rel.layer
        self.lo = {e: layer[e] for e in self.elems}
        reach = {}
        for m in rel.materials:
            for c in rel.components(rel.mat_mask[m] & rem):
                t = rel.top_layer(c)
                for e in bits(c):
                    reach[e] = t
        for e in bits(rel.capped & rem):
            reach[e] = layer[e]
        self.reach = reach
        for _ in range(self.ROUNDS):
            self._orders()
            if not self._tighten():
                break
        self._orders()

    def strict_down(self, d, e):
        """d stacked under e: must e come in a later cast than d? Same cast
        needs one material and a common top in both windows."""
        rel = self.rel
        return rel.material[d] != rel.material[e] or self.reach[d] < self.lo[e]

    def _orders(self):
        """before[e] / after[e]: elements that have to be cast strictly
        before / after e, closed under the precedences of `chain_bound`."""
        rel = self.rel
        L = rel.n_layers
        rem, down, up, hb, layer, reach = self.rem, rel.down, rel.up, rel.hb, rel.layer, self.reach
        before = {}
        by_reach = [0] * (L + 1)
        prefix = [0] * (L + 1)
        cur = -1
        for e in self.elems:
            if layer[e] != cur:
                run = 0
                for r in range(L + 1):
                    run |= by_reach[r]
                    prefix[r] = run
                cur = layer[e]
            b = prefix[hb[e] - 2] if hb[e] >= 2 else 0
            for d in bits(down[e] & rem):
                b |= before[d]
                if self.strict_down(d, e):
                    b |= 1 << d
            before[e] = b
            by_reach[reach[e]] |= b | (1 << e)
        after = {}
        by_hb = [0] * (L + 2)
        suffix = [0] * (L + 3)
        cur = None
        for e in reversed(self.elems):
            if layer[e] != cur:
                run = 0
                for h in range(L + 1, -1, -1):
                    run |= by_hb[h]
                    suffix[h] = run
                cur = layer[e]
            a = suffix[reach[e] + 2] if reach[e] + 2 <= L + 1 else 0
            for f in bits(up[e] & rem):
                a |= after[f]
                if self.strict_down(e, f):
                    a |= 1 << f
            after[e] = a
            by_hb[hb[e]] |= a | (1 << e)
        self.before, self.after = before, after

    def _tighten(self):
        rel = self.rel
        L = rel.n_layers
        reach, layer = self.reach, rel.layer
        # ends_below[k]: elements whose window ends below layer k
        ends_below = [0] * (L + 1)
        for e in self.elems:
            if reach[e] + 1 <= L:
                ends_below[reach[e] + 1] |= 1 << e
        for k in range(1, L + 1):
            ends_below[k] |= ends_below[k - 1]
        changed = False
        new = dict(reach)
        for e in self.elems:
            if reach[e] == layer[e]:
                continue
            cand = (rel.mat_mask[rel.material[e]] & self.rem & ~self.before[e] & ~self.after[e]
                    & ~ends_below[layer[e]]) | (1 << e)
            comp = rel.components(1 << e, within=cand)[0]
            t = rel.top_layer(comp)
            if t < reach[e]:
                new[e] = t
                changed = True
        self.reach = new
        return changed


def chain_bound(rel, st=None):
    """Per material m, the most casts of m that one chain of precedences
    forces, summed over the materials.

    Precedences (c(x) = index of x's cast): for d stacked under e,
    c(d) <= c(e) (e cannot stand liquid on an empty element: that one is
    in e's group and so in e's cast, or a prop that could never come out),
    and c(d) < c(e) when they cannot share a cast (`strict_down`). For any
    cured e every later cast's top is >= hb(e) - 1 (the sheets under cured
    material that overlaps them can never be lifted), and e's own cast's
    top is >= layer(e) >= hb(e) - 1; so an f with reach(f) < hb(e) - 1
    has c(f) < c(e). Along a chain of these, each strict step into an
    element of m starts a cast of m later than every cast before it in the
    chain, so the chain's elements of m lie in at least (1 if it starts
    with m) + (strict steps into m) different casts of m. Casts of
    different materials are different casts: the sum over materials of
    each material's longest chain is a bound."""
    st = st or Structure(rel)
    mats = [m for m in rel.materials if rel.mat_mask[m] & st.rem]
    idx = {m: j for j, m in enumerate(mats)}
    M = len(mats)
    L = rel.n_layers
    rem = st.rem
    reach, layer, hb, down = st.reach, rel.layer, rel.hb, rel.down
    g = {}
    best = [0] * M
    # by_reach[r]: elementwise max of g over the elements done with reach r
    by_reach = [[0] * M for _ in range(L + 1)]
    # prefix[r]: the same over reach <= r, rebuilt per layer (hb
    # predecessors are all in layers below the one being done)
    done_layer = -1
    prefix = [[0] * M for _ in range(L + 1)]
    for e in st.elems:
        k = layer[e]
        if k != done_layer:
            run = [0] * M
            for r in range(L + 1):
                row = by_reach[r]
                run = [a if a > b else b for a, b in zip(run, row)]
                prefix[r] = run
            done_layer = k
        me = idx[rel.material[e]]
        vals = [0] * M
        vals[me] = 1
        # hb predecessors: reach(f) < hb(e) - 1, i.e. reach <= hb(e) - 2
        r = hb[e] - 2
        if r >= 0:
            row = prefix[r]
            for m in range(M):
                v = row[m] + (1 if m == me else 0)
                if v > vals[m]:
                    vals[m] = v
        for p in bits(down[e] & rem):
            gp = g[p]
            inc = 1 if st.strict_down(p, e) else 0
            for m in range(M):
                v = gp[m] + (inc if m == me else 0)
                if v > vals[m]:
                    vals[m] = v
        g[e] = vals
        row = by_reach[reach[e]]
        for m in range(M):
            if vals[m] > row[m]:
                row[m] = vals[m]
            if vals[m] > best[m]:
                best[m] = vals[m]
    return sum(best), dict(zip(mats, best))


def window_bound(rel, st=None):
    """Per material, the fewest points that hit every window of its
    elements, summed: each element's cast has one top, inside its window,
    and one cast has one top, so the casts of m give a set of tops that
    hits every window of m (greedy by right end is the exact minimum for
    intervals). Generalises "groups with different top layers need
    different casts" (a group's top element has a one-layer window)."""
    st = st or Structure(rel)
    out = {}
    for m in rel.materials:
        iv = sorted(((st.reach[e], st.lo[e]) for e in bits(rel.mat_mask[m] & st.rem)))
        count, last = 0, None
        for r, lo in iv:
            if last is None or lo > last:
                count += 1
                last = r
        if iv:
            out[m] = count
    return sum(out.values()), out


def combined_bound(rel, st=None):
    """Per material the larger of the chain and window bounds, summed
    (both bound the casts of that material)."""
    st = st or Structure(rel)
    _, ch = chain_bound(rel, st)
    _, wi = window_bound(rel, st)
    return sum(max(ch.get(m, 0), wi.get(m, 0)) for m in set(ch) | set(wi))


# ---------------------------------------------------------------- slot model

def _edges(rel, st):
    """The precedences of `chain_bound` as (pred, succ, strict) pairs,
    hb ones included (all strict)."""
    out = []
    rem = st.rem
    for e in st.elems:
        for d in bits(rel.down[e] & rem):
            out.append((d, e, st.strict_down(d, e)))
    return out


def slot_windows(rel, st, K):
    """(est, lst): the first and last of K cast slots (1-based) each
    element can be in, from the longest strict chains below and above it
    (`chain_bound`'s precedences, every material counted)."""
    L = rel.n_layers
    reach, hb, layer = st.reach, rel.hb, rel.layer
    down_e = {e: [] for e in st.elems}
    up_e = {e: [] for e in st.elems}
    for d, e, s in _edges(rel, st):
        down_e[e].append((d, s))
        up_e[d].append((e, s))
    est = {}
    by_reach = [0] * (L + 1)
    prefix = [0] * (L + 1)
    cur = -1
    for e in st.elems:
        if layer[e] != cur:
            run = 0
            for r in range(L + 1):
                run = max(run, by_reach[r])
                prefix[r] = run
            cur = layer[e]
        v = 1
        if hb[e] - 2 >= 0:
            v = max(v, prefix[hb[e] - 2] + 1)
        for d, s in down_e[e]:
            v = max(v, est[d] + (1 if s else 0))
        est[e] = v
        by_reach[reach[e]] = max(by_reach[reach[e]], v)
    # tails: the longest chain from e upwards, hb successors being the
    # elements e' with hb(e') - 2 >= reach(e)
    tail = {}
    by_hb = [0] * (L + 2)
    suffix = [0] * (L + 3)
    cur = None
    for e in reversed(st.elems):
        if layer[e] != cur:
            run = 0
            for h in range(L + 1, -1, -1):
                run = max(run, by_hb[h])
                suffix[h] = run
            cur = layer[e]
        v = 1
        h = reach[e] + 2
        if h <= L + 1:
            v = max(v, suffix[h] + 1)
        for f, s in up_e[e]:
            v = max(v, tail[f] + (1 if s else 0))
        tail[e] = v
        by_hb[hb[e]] = max(by_hb[hb[e]], v)
    lst = {e: K - tail[e] + 1 for e in st.elems}
    return est, lst, max(est.values(), default=0)


def slot_model(rel, st, K):
    """The cast-slot relaxation with K slots, as (c, constraints, integrality,
    bounds, nvars) for scipy.optimize.milp, or None when no assignment can
    exist (some element has no slot)."""
    import numpy as np
    from scipy.sparse import coo_matrix
    from scipy.optimize import LinearConstraint, Bounds

    est, lst, _ = slot_windows(rel, st, K)
    if any(est[e] > lst[e] for e in st.elems):
        return None
    L = rel.n_layers
    mats = [m for m in rel.materials if rel.mat_mask[m] & st.rem]
    nv = 0
    X = {}
    for e in st.elems:
        for k in range(est[e], lst[e] + 1):
            X[e, k] = nv
            nv += 1
    Y = {}
    for m in mats:
        for k in range(1, K + 1):
            Y[m, k] = nv
            nv += 1
    Z = {}
    for t in range(L):
        for k in range(1, K + 1):
            Z[t, k] = nv
            nv += 1
    U = {}
    for k in range(1, K + 1):
        U[k] = nv
        nv += 1
    rows, cols, vals, lo, hi = [], [], [], [], []
    r = 0

    def add(entries, a, b):
        nonlocal r
        for j, v in entries:
            rows.append(r)
            cols.append(j)
            vals.append(v)
        lo.append(a)
        hi.append(b)
        r += 1

    inf = np.inf
    # every element in exactly one cast
    for e in st.elems:
        add([(X[e, k], 1.0) for k in range(est[e], lst[e] + 1)], 1.0, 1.0)
    for e in st.elems:
        m = rel.material[e]
        win = range(st.lo[e], st.reach[e] + 1)
        for k in range(est[e], lst[e] + 1):
            # a cast has e's material and a top inside e's window
            add([(X[e, k], 1.0), (Y[m, k], -1.0)], -inf, 0.0)
            add([(X[e, k], 1.0)] + [(Z[t, k], -1.0) for t in win], -inf, 0.0)
    for k in range(1, K + 1):
        add([(Y[m, k], 1.0) for m in mats] + [(U[k], -1.0)], -inf, 0.0)
        add([(Z[t, k], 1.0) for t in range(L)] + [(U[k], -1.0)], -inf, 0.0)
        if k < K:
            add([(U[k + 1], 1.0), (U[k], -1.0)], -inf, 0.0)

    def cum(e, k):
        return [(X[e, j], 1.0) for j in range(est[e], min(k, lst[e]) + 1)]

    # stacking: e cured by slot k only if d is by k (k - 1 when strict)
    for d, e, s in _edges(rel, st):
        for k in range(est[e], lst[e]):
            add(cum(e, k) + [(j, -v) for j, v in cum(d, k - (1 if s else 0))], -inf, 0.0)
    # hmin: once e is cured, no later cast has its top below hb(e) - 1
    for e in st.elems:
        h = rel.hb[e] - 1
        if h <= 0:
            continue
        for k in range(est[e] + 1, K + 1):
            add([(Z[t, k], 1.0) for t in range(h)] + cum(e, k - 1), -inf, 1.0)
    A = coo_matrix((vals, (rows, cols)), shape=(r, nv)).tocsr()
    c = np.zeros(nv)
    for k in range(1, K + 1):
        c[U[k]] = 1.0
    return c, LinearConstraint(A, lo, hi), np.ones(nv), Bounds(0, 1), nv


def mip_bound(rel, K, time_limit=1.0, st=None, lp_only=False):
    """A bound from the cast-slot relaxation with K slots: any plan with
    at most K casts gives a solution of it (cast i in slot i, the slots
    after the last unused), so: if it has no solution every plan needs
    K + 1 casts or more; else every plan needs at least ceil(its proven
    dual bound) (plans with more than K casts need more anyway).

    The relaxation keeps, of the mold model: one material and one top
    layer per cast, each element's top within its window, the stacking
    precedences and the hmin rule (a cast after e has its top >=
    hb(e) - 1); props, sheets over props and pour inlets are left out.
    Returns (bound or None if nothing proven, status text)."""
    import math
    from scipy.optimize import milp, linprog
    st = st or Structure(rel)
    if not st.elems:
        return 0, "empty"
    mod = slot_model(rel, st, K)
    if mod is None:
        return K + 1, "no slots"
    c, cons, integ, bnds, nv = mod
    if lp_only:
        res = linprog(c, A_ub=None, A_eq=None, bounds=(0, 1), method="highs",
                      options={"time_limit": max(0.01, time_limit)}, integrality=None,
                      ) if False else None
    opts = {"time_limit": max(0.01, time_limit), "presolve": True, "disp": False}
    res = milp(c, constraints=[cons], integrality=None if lp_only else integ, bounds=bnds, options=opts)
    if res.status == 2:          # infeasible
        return K + 1, "infeasible"
    dual = getattr(res, "mip_dual_bound", None)
    if lp_only:
        dual = res.fun if res.status == 0 else None
    if dual is None or not math.isfinite(dual):
        return None, res.message
    return int(math.ceil(dual - 1e-6)), res.message
