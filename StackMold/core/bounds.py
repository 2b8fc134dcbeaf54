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

- props: an empty element next to a cast is a prop, and has to come out
  again: not possible once the stack is held above the sheet over it.

From them: a per-material longest-chain bound over these precedences
(`chain_bound`), a per-material bound from the windows (`window_bound`),
and a cast-slot relaxation (one material and one top per cast, the
precedences, hmin, props) solved as a MIP with SciPy's HiGHS
(`mip_bound`): only what HiGHS proves is used (no solution with K
slots, or its optimum). `root_bound` combines them within a time limit.

Independent parts of an instance are not bounded separately and summed:
casts of different parts can share a cure and a pour (one cast), so
such a sum is no bound.
"""

import sys
import time

from .relations import bits


class Structure:
    """The precedences and windows of the elements of `rem` (all elements
    not cured), from relations `rel`.

    reach(e) bounds the top layer of e's cast. A cast pours whole
    connected groups of the empty elements below the stack (props are
    not empty), each of one material and reaching the stack's top layer.
    So e's group at its cast lies inside e's cast: it is connected, of
    e's material, and holds no element that has to be cast strictly
    before or strictly after e (`before`, `after`), nor one whose window
    ends below e's layer; and it reaches the cast's top.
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


class _TooSlow(Exception):
    pass


def slot_model(rel, st, K, deadline=None, props=True):
    """The cast-slot relaxation with K slots, as (c, constraints,
    integrality, bounds) for scipy.optimize.milp, or None when no
    assignment can exist (some element has no slot). Variables: x[e,k]
    (e in slot k, binary), y[m,k] (slot k casts m), z[t,k] (slot k's top
    is layer t), u[k] (slot k used); continuous running sums
    F[e,k] = sum x[e,1..k] and G[t,k] = sum z[0..t-1,k] keep every
    precedence row at a few entries. Raises _TooSlow past `deadline`."""
    import numpy as np
    from scipy.sparse import coo_matrix
    from scipy.optimize import LinearConstraint, Bounds

    est, lst, _ = slot_windows(rel, st, K)
    if any(est[e] > lst[e] for e in st.elems):
        return None
    L = rel.n_layers
    mats = [m for m in rel.materials if rel.mat_mask[m] & st.rem]
    nv = 0
    integ = []

    def var(binary):
        nonlocal nv
        nv += 1
        integ.append(1 if binary else 0)
        return nv - 1

    X, F = {}, {}
    for e in st.elems:
        for k in range(est[e], lst[e] + 1):
            X[e, k] = var(True)
        for k in range(est[e], lst[e]):
            F[e, k] = var(False)        # F[e, k] for k >= lst[e] is 1, below est[e] 0
    Y = {(m, k): var(True) for m in mats for k in range(1, K + 1)}
    Z = {(t, k): var(True) for t in range(L) for k in range(1, K + 1)}
    G = {(t, k): var(False) for t in range(1, L) for k in range(1, K + 1)}   # G[0,k] = 0, G[L,k] = used
    U = {k: var(True) for k in range(1, K + 1)}
    rows, cols, vals, lo, hi = [], [], [], [], []
    r = 0
    inf = np.inf

    def add(entries, a, b):
        nonlocal r
        const = 0.0
        for j, v in entries:
            if j is None:
                continue
            if isinstance(j, tuple):        # a constant term
                const += v
                continue
            rows.append(r)
            cols.append(j)
            vals.append(v)
        lo.append(a - const)
        hi.append(b - const)
        r += 1

    ONE = ("1",)

    def Fterm(e, k, coef):
        """coef * F[e, k] as an entry (variable or constant)."""
        if k < est[e]:
            return (None, 0.0)
        if k >= lst[e]:
            return (ONE, coef)
        return (F[e, k], coef)

    def Gterm(t, k, coef):
        if t <= 0:
            return (None, 0.0)
        if t >= L:
            return (U[k], coef)
        return (G[t, k], coef)

    def check():
        if deadline is not None and time.perf_counter() > deadline:
            raise _TooSlow()

    for e in st.elems:
        m = rel.material[e]
        add([(X[e, k], 1.0) for k in range(est[e], lst[e] + 1)], 1.0, 1.0)
        for k in range(est[e], lst[e]):
            # F[e,k] = F[e,k-1] + x[e,k]
            add([(F[e, k], 1.0), (X[e, k], -1.0), Fterm(e, k - 1, -1.0)], 0.0, 0.0)
        for k in range(est[e], lst[e] + 1):
            # a cast has e's material and a top inside e's window
            add([(X[e, k], 1.0), (Y[m, k], -1.0)], -inf, 0.0)
            add([(X[e, k], 1.0), Gterm(st.reach[e] + 1, k, -1.0), Gterm(st.lo[e], k, 1.0)], -inf, 0.0)
        check()
    for k in range(1, K + 1):
        add([(Y[m, k], 1.0) for m in mats] + [(U[k], -1.0)], -inf, 0.0)
        # G[t,k] = z[0..t-1,k]: G[t+1] = G[t] + z[t]
        for t in range(L):
            add([Gterm(t + 1, k, 1.0), Gterm(t, k, -1.0), (Z[t, k], -1.0)], 0.0, 0.0)
        if k < K:
            add([(U[k + 1], 1.0), (U[k], -1.0)], -inf, 0.0)
    check()
    # stacking: e cured by slot k only if d is by k (by k - 1 when strict)
    for d, e, sflag in _edges(rel, st):
        sh = 1 if sflag else 0
        for k in range(est[e], lst[e]):
            add([Fterm(e, k, 1.0), Fterm(d, k - sh, -1.0)], -inf, 0.0)
        check()
    # hmin: once e is cured, no later cast has its top below hb(e) - 1
    for e in st.elems:
        h = rel.hb[e] - 1
        if h <= 0:
            continue
        for k in range(est[e] + 1, K + 1):
            add([Gterm(h, k, 1.0), Fterm(e, k - 1, 1.0)], -inf, 1.0)
    if props:
        _prop_rows(rel, st, K, est, lst, var, add, Fterm, Gterm, X, U, check)
    A = coo_matrix((vals, (rows, cols)), shape=(r, nv)).tocsr()
    c = np.zeros(nv)
    for k in range(1, K + 1):
        c[U[k]] = 1.0
    return c, LinearConstraint(A, lo, hi), np.asarray(integ), Bounds(0, 1)


def _prop_rows(rel, st, K, est, lst, var, add, Fterm, Gterm, X, U, check):
    """Props have to come out again. An empty element p next to a cast
    (touching it, or stacked on it below the stack's top) is a prop in
    that cast (else it would be part of the poured group). Taking it out
    later needs the stack at most blocker(p) high (the first sheet over
    it), but once f is cured the stack never comes below hb(f): so while
    anything with hb > blocker(p) is cured by the end of the cast, p
    cannot be such a prop: it is cured before (or, of the same material,
    in the same cast). W[h,k] >= F[f,k] for hb(f) >= h is "the stack
    cannot come below h after slot k"."""
    import numpy as np
    inf = np.inf
    L = rel.n_layers
    hb, layer, material = rel.hb, rel.layer, rel.material
    top_hb = max((hb[e] for e in st.elems), default=0)
    W = {}
    for h in range(top_hb, 0, -1):
        for k in range(1, K + 1):
            W[h, k] = var(False)
            if h < top_hb:
                add([(W[h, k], 1.0), (W[h + 1, k], -1.0)], 0.0, inf)
            for f in st.elems:
                if hb[f] == h:
                    add([(W[h, k], 1.0), Fterm(f, k, -1.0)], 0.0, inf)
    check()
    rem = st.rem
    for e in st.elems:
        pairs = [(p, False) for p in bits(rel.touch[e] & rem)] + [(p, True) for p in bits(rel.up[e] & rem)]
        for p, above in pairs:
            h = rel.blocker(p) + 1
            if h > top_hb:
                continue
            same = material[p] == material[e]
            for k in range(est[e], lst[e] + 1):
                row = [(X[e, k], 1.0), (W[h, k], 1.0), Fterm(p, k - 1, -1.0)]
                if same and (p, k) in X:
                    row.append((X[p, k], -1.0))
                if above:
                    # only while p lies below the stack: top >= layer(p)
                    row += [(U[k], 1.0), Gterm(layer[p], k, -1.0)]
                    add(row, -inf, 2.0)
                else:
                    add(row, -inf, 1.0)
        check()


def mip_bound(rel, K, time_limit=1.0, st=None, props=True):
    """A bound from the cast-slot relaxation with K slots: any plan with
    at most K casts gives a solution of it (cast i in slot i, the slots
    after the last unused), so: if it has no solution every plan needs
    K + 1 casts or more; else every plan needs at least ceil(its proven
    dual bound) (plans with more than K casts need more anyway).

    The relaxation keeps, of the mold model: one material and one top
    layer per cast, each element's top within its window, the stacking
    precedences and the hmin rule (a cast after e has its top >=
    hb(e) - 1); props, sheets over props and pour inlets are left out.
    Returns (bound or None when nothing was proven in time, status)."""
    import math
    from scipy.optimize import milp
    st = st or Structure(rel)
    if not st.elems:
        return 0, "empty"
    t0 = time.perf_counter()
    try:
        mod = slot_model(rel, st, K, deadline=t0 + 0.5 * time_limit, props=props)
    except _TooSlow:
        return None, "too large"
    if mod is None:
        return K + 1, "infeasible"
    c, cons, integ, bnds = mod
    left = time_limit - (time.perf_counter() - t0)
    if left < 0.05:
        return None, "time limit"
    # HiGHS looks at the clock now and then only: it overruns a little
    opts = {"time_limit": max(0.02, 0.7 * left - 0.03), "presolve": True, "disp": False}
    res = milp(c, constraints=[cons], integrality=integ, bounds=bnds, options=opts)
    if res.status == 2:
        return K + 1, "infeasible"
    if res.status == 0:
        return int(math.ceil(res.fun - 1e-6)), "optimal"
    dual = getattr(res, "mip_dual_bound", None)
    if dual is None or not math.isfinite(dual):
        return None, "time limit"
    return int(math.ceil(dual - 1e-6)), "time limit"


# Below this many elements the search proves the optimum faster than the
# slot model is built.
MIP_FROM = 13
# With less time than this (seconds) the slot model is only tried once
# scipy.optimize is loaded already.
IMPORT_FROM = 1.0
# With less time than this the slot model rarely proves anything (one
# attempt takes 0.1 to 1 s on the realistic instances): the time is better
# spent on the search.
MIP_TIME = 0.5


def root_bound(rel, known=0, time_limit=1.0, upper=None, step_limit=None):
    """The best bound on the casts of a whole plan within `time_limit`
    seconds: `known` (a bound proven elsewhere), the chain and window
    bounds, then the slot relaxation with K slots for K = bound, bound + 1,
    bound + 3, ... while it has no solution (each proves K + 1 casts),
    until one has a solution (its optimum is the relaxation's), never at or
    above `upper` (a valid plan's casts: nothing above it can be
    proven). `step_limit`: seconds per slot model at most (the last one,
    which has a solution, proves nothing: it should not take the whole
    time). Returns (bound, info) with info the parts and the time."""
    t0 = time.perf_counter()
    end = t0 + max(0.0, float(time_limit))
    info = {"known": known}
    if not rel.n:
        return known, info
    st = Structure(rel)
    _, ch = chain_bound(rel, st)
    _, wi = window_bound(rel, st)
    comb = sum(max(ch.get(m, 0), wi.get(m, 0)) for m in set(ch) | set(wi))
    info["combined"] = comb
    lb = max(known, comb)
    # loading scipy.optimize takes about half a second the first time
    ready = "scipy.optimize" in sys.modules or time_limit >= IMPORT_FROM
    if rel.n >= MIP_FROM and ready and time_limit >= MIP_TIME and (upper is None or lb < upper):
        # K slots without a solution proves K + 1 (and so does any K' < K):
        # K grows by 1, 2, 4... while there is none. Once there is one, its
        # optimum is the relaxation's own (every solution fits in K slots)
        step = 1
        K = lb
        while time.perf_counter() < end - 0.02:
            if upper is not None and K >= upper:
                K = upper - 1
                if K < lb:
                    break
            got, status = mip_bound(rel, K, min(end - time.perf_counter(),
                                                step_limit or time_limit), st)
            info.setdefault("slot_model", []).append((K, status))
            if got is not None:
                lb = max(lb, got)
            if status != "infeasible":
                break
            K = lb + step - 1
            step *= 2
    if upper is not None:
        lb = min(lb, upper)         # never above a plan that exists
    info["bound"] = lb
    info["ms"] = round(1000.0 * (time.perf_counter() - t0), 1)
    return lb, info
