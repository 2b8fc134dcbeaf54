"""The planner: the fewest-cast valid buildup of a layered instance.

The search works on cast phases. A phase casts a set X of elements of one
material; everything it needs follows from X and the cured set S before it:
the stack height H is X's top layer + 1 (every compartment fills to the brim
of the top placed sheet), the props are X's empty neighbours in layers < H
plus, where a prop would hang over an empty compartment, props under it that
hold it up. A phase is feasible when every prop can go in (nothing cured over
it, the sheets over it can be lifted) and can come out again after the cast
(no cured material over it, sheet covering it still liftable), and each
compartment of X has an open top. Because sheet and prop moves are
reversible while nothing is liquid, which phases can follow depends only on
S: the search runs over cured sets, and the sheet and prop moves between
phases are worked out afterwards (fewest sheet chunks, props kept where they
can stay).

Search: anytime depth-first branch and bound from the layer-by-layer
baseline (always valid), branches ordered largest castable set first, cured
sets memoised, branches that strand an element (the stack can no longer come
down to any compartment it could be poured in, or to a capped element's
layer) left out, bound = casts so far + a per-material bound on the elements
left (stacking chains m / m' / m and m on a capped m, different top layers;
one more where one cast per material would have to start with a pour that
is impossible now); from BOUND_ORDER_FROM elements left, the branches
with the lowest bound go first. Up to COMPLETE_UP_TO elements every
castable set is a branch, so a finished search
proves the cast count minimal. Beyond, a greedy descent (the largest
castable sets per material and height, near the lowest empty layer) runs a
few dozen layers at a time, each chunk from everything below it cured, so a
dead end or a slow chunk costs only that chunk (it goes layer by layer).
Then stretches of the best sequence are re-planned exactly (any shorter way
between the same two cured sets keeps the rest valid).

Then casts at the same stack height whose compartments never touch are
grouped under one cure, and the sheet and prop moves are written out.

The clock starts at plan()'s entry: relations, search and step writing
share the time limit, the search stopping early enough for the rest.
"""

import time

from . import progress as _progress
from .model import Plan, RULES
from .relations import Relations, bits
from . import occupants as _occupants
from . import castability as _castability
from . import bounds as _bounds

# Down-closed candidate sets per material and state beyond which a state's
# branches are the heuristic ones (the search then proves nothing by itself).
COMPLETE_CAP = 400
# Up to this many elements every castable set is a branch of the search
# over the whole instance, and it gets most of the time (it often finishes).
COMPLETE_UP_TO = 150
RISKY_LAST = True
# From this many elements left to cast, a state's branches are ordered by
# their lower bound first (below, checking them lazily is cheaper).
BOUND_ORDER_FROM = 24
# Large instances: the first descent only looks this many layers above the
# lowest empty one (casts rarely gain from reaching further, and the
# candidates far above cost most of the time).
DIVE_HORIZON = 16


class _Timeout(Exception):
    pass


def _popcount(x):
    return bin(x).count("1")


class Phase:
    """One cast batch: material, elements (mask), stack height, props (mask),
    and the lowest stack height once it is cured."""
    __slots__ = ("material", "X", "H", "props", "hmin")

    def __init__(self, material, X, H, props, hmin):
        self.material = material
        self.X = X
        self.H = H
        self.props = props
        self.hmin = hmin


class Search:
    def __init__(self, rel, deadline, progress=_progress.NULL, complete=True):
        self.rel = rel
        self.deadline = deadline
        self.progress = progress
        self.complete = complete          # enumerate every castable set when small enough
        self.exhaustive = complete        # stays True while no branch was left out
        self.states = 0
        self.lb_cache = {}
        self.seen = {}
        self.best = None                  # list of Phase
        self.best_casts = None
        self.timed_out = False
        self._tick = 0
        self.cancelled = False            # the user asked to stop
        self.soft = None                  # stop here already once the incumbent was beaten
        # how many props deep a hanging prop may be held up (unlimited
        # where the search has to be complete)
        self.support_depth = None if complete else 4
        self.improved = False
        # layers above the lowest empty one that casts may reach (None: all)
        self.horizon = None
        self._closed_cache = {}
        # a proven bound (bounds.py): a plan with this many casts ends the search
        self.target = None

    # ------------------------------------------------------------ bound

    def lower_bound(self, S, goal=None):
        """Sum over materials of a bound on that material's casts: the
        longest chain of its blocks forced by stacking (an element can only
        be cast once everything it stands on is cured, so m under m' under m
        needs two casts of m, and so does m on a capped m, whose cast ends
        at its own layer), or the number of different top layers its
        casts are bound to (those of its groups of empty elements and of its
        capped elements), whichever is larger."""
        rel = self.rel
        goal = rel.full if goal is None else goal
        rem = goal & ~S
        key = (S, goal)
        r = self.lb_cache.get(key)
        if r is not None:
            return r
        mats = [m for m in rel.materials if rel.mat_mask[m] & rem]
        idx = {m: j for j, m in enumerate(mats)}
        M = len(mats)
        best = [0] * M
        g = {}
        down, material, capped = rel.down, rel.material, rel.capped
        for e in bits(rem):
            me = idx[material[e]]
            vals = [0] * M
            vals[me] = 1
            for p in bits(down[e] & rem):
                gp = g[p]
                mp = idx[material[p]]
                # a new cast of e's material after p's: p is of another
                # material, or capped (its cast ends at its own layer)
                new = mp != me or (capped >> p) & 1
                for m in range(M):
                    v = gp[m] + (1 if (m == me and new) else 0)
                    if v > vals[m]:
                        vals[m] = v
            g[e] = vals
            for m in range(M):
                if vals[m] > best[m]:
                    best[m] = vals[m]
        # a cast's compartments all fill to the same brim, so same-material
        # groups of empty elements with different top layers need
        # different casts
        for m in mats:
            tops = {rel.top_layer(c) for c in rel.components(rel.mat_mask[m] & rem)}
            # so does a capped element (relations.py): its cast's stack is
            # at most one above it, so that cast's top layer is its own
            cap = rel.capped & rel.mat_mask[m] & rem
            if cap:
                tops.update(rel.layer[e] for e in bits(cap))
            j = idx[m]
            if len(tops) > best[j]:
                best[j] = len(tops)
        r = sum(best)
        if goal == rel.full and M and max(best) == 1 and not self._one_cast_each_starts(S, rem, mats):
            r += 1
        self.lb_cache[key] = r
        return r

    def _one_cast_each_starts(self, S, rem, mats):
        """Could a plan cast each material left exactly once? Then each of
        those casts pours all of its material's empty elements, and the
        first of them is poured right after S: one of them must be
        castable now. (Only where every element left has to be cured, so
        no cast can take in more than its material's elements.)"""
        rel = self.rel
        h = rel.hmin(S)
        for m in mats:
            ph, _ = self.phase(S, rel.mat_mask[m] & rem, h, m)
            if ph is not None:
                return True
        return False

    # ------------------------------------------------------------ phases

    def phase(self, S, X, hminS, material):
        """(Phase, None) if X can be cast after S; else (None, cut) where
        cut is a top layer worth trying instead (-1: none lower helps)."""
        rel = self.rel
        top = rel.top_layer(X)
        H = top + 1
        if H < hminS:
            return None, -1
        SX = S | X
        hmin2 = hminS
        hb = rel.hb
        for x in bits(X):
            if hb[x] > hmin2:
                hmin2 = hb[x]
        # every compartment fills to the brim of the top placed sheet
        top_mask = rel.layer_mask[top]
        for c in rel.components(X):
            tops = c & top_mask
            if not tops:
                return None, top - 1
            if not any(rel.open_top(t, S) for t in bits(tops)):
                return None, top - 1
        adj = rel.adj
        nb = 0
        for x in bits(X):
            nb |= adj[x]
        nb &= rel.below[H] & ~SX
        fail = None
        layer = rel.layer
        blk = rel.blocker_capped
        for f in bits(nb):
            if rel.above(f, SX) or blk(f, hmin2) < hmin2:
                fail = layer[f] if fail is None else min(fail, layer[f])
        if fail is not None:
            return None, fail - 1
        props = nb
        memo = {}
        umemo = {}
        limit = self.support_depth

        def usable(g):
            # a prop that can go in now and come out after this cast
            r = umemo.get(g)
            if r is None:
                r = umemo[g] = not rel.above(g, SX) and blk(g, hmin2) >= hmin2
            return r

        def supportable(g, depth=0):
            r = memo.get(g)
            if r is None:
                if rel.sheet_support[g] or rel.down[g] & (S | props):
                    r = True
                elif limit is not None and depth >= limit:
                    return False        # not remembered: a shorter way may reach it
                else:
                    r = any(usable(h) and supportable(h, depth + 1) for h in bits(rel.down[g] & ~SX))
                memo[g] = r
            return r

        def hold(f):
            nonlocal props
            if rel.sheet_support[f] or rel.down[f] & (S | props):
                return True
            cand = sorted(bits(rel.down[f] & ~SX),
                          key=lambda g: (-rel.down_overlap.get((f, g), 0.0), g))
            for g in cand:
                if usable(g) and supportable(g):
                    props |= 1 << g
                    return hold(g)
            return False

        for f in bits(nb):
            if not hold(f):
                fail = layer[f] if fail is None else min(fail, layer[f])
        if fail is not None:
            return None, fail - 1
        # mold-model/2 rule 2: a pour inlet (or sprue) for every compartment
        for c in rel.components(X):
            if not rel.pourable(c, c & top_mask, S, props):
                return None, top - 1
        return Phase(material, X, H, props, hmin2), None

    def _closed_sets(self, ready, cap):
        """Every non-empty down-closed subset of `ready` (stacking order),
        or None beyond `cap`."""
        key = (ready, cap)
        if key in self._closed_cache:
            # they depend on `ready` alone: casting another material leaves
            # a material's ready set as it was
            return self._closed_cache[key]
        if len(self._closed_cache) > 4096:
            self._closed_cache.clear()      # bounded memory on long searches
        out = self._closed_cache[key] = self._closed_sets_of(ready, cap)
        return out

    def _closed_sets_of(self, ready, cap):
        rel = self.rel
        down, up = rel.down, rel.up
        # the down-closed sets of parts not stacked on one another combine
        # freely: count each stacking-connected part on its own, so that an
        # oversized product is known before anything is enumerated
        parts = []
        left = ready
        while left:
            low = left & -left
            comp = frontier = low
            while frontier:
                f = frontier & -frontier
                frontier ^= f
                i = f.bit_length() - 1
                nb = (down[i] | up[i]) & ready & ~comp
                comp |= nb
                frontier |= nb
            parts.append(comp)
            left &= ~comp
        per = []
        total = 1
        for comp in parts:
            order = bits(comp)
            if self._count_closed(comp, order, cap + 2) > cap + 1:
                return None
            sets = []           # every down-closed subset of comp, the empty one included

            def rec(i, X):
                if len(sets) > cap + 1:
                    return
                if i == len(order):
                    sets.append(X)
                    return
                e = order[i]
                rec(i + 1, X)
                if not (down[e] & comp & ~X):
                    rec(i + 1, X | (1 << e))

            rec(0, 0)
            total *= len(sets)
            if len(sets) > cap + 1 or total - 1 > cap:
                return None
            per.append(sets)
        out = [0]
        for sets in per:
            out = [a | b for a in out for b in sets]
        return [X for X in out if X]

    def _count_closed(self, comp, order, limit):
        """How many down-closed subsets `comp` has (the empty one included),
        counted up to `limit`. Whether an element may join depends only on
        the elements of its own and the layer below, so the count of the
        rest is remembered per (position, those elements chosen)."""
        rel = self.rel
        down, layer, below = rel.down, rel.layer, rel.below
        memo = {}
        n = len(order)

        def count(i, X):
            if i == n:
                return 1
            k = layer[order[i]]
            key = (i, X & ~below[k - 1] if k > 0 else X)
            r = memo.get(key)
            if r is None:
                e = order[i]
                r = count(i + 1, X)
                if r < limit and not (down[e] & comp & ~X):
                    r += count(i + 1, X | (1 << e))
                if r > limit:
                    r = limit
                memo[key] = r
            return r

        return count(0, 0)

    def _ready(self, S, m, allowed):
        """Empty elements of m whose stacked-below elements are cured or
        themselves ready of m (nothing else can ever be under a cast)."""
        rel = self.rel
        E = rel.mat_mask[m] & allowed & ~S
        ready = 0
        for e in bits(E):
            if not (rel.down[e] & ~(S | ready)):
                ready |= 1 << e
        return ready

    def moves(self, S, hminS, allowed, last_material, goal=None):
        """Castable sets after S, best first; none that strands an element
        (S itself is not stranded)."""
        rel = self.rel
        goal = allowed if goal is None else goal
        if self.horizon is not None:
            # only elements within `horizon` layers of the lowest empty one
            rest = goal & ~S
            if rest:
                low = rel.layer[(rest & -rest).bit_length() - 1]
                allowed &= rel.below[min(rel.n_layers, low + self.horizon)]
        complete_sets = []  # (material, every down-closed set of its ready elements)
        partial = []        # (material, ready) whose branches are the heuristic ones
        for m in rel.materials:
            ready = self._ready(S, m, allowed)
            if not ready:
                continue
            sets = None
            if self.complete:
                sets = self._closed_sets(ready, COMPLETE_CAP)
                if sets is None:
                    self.exhaustive = False
            if sets is not None:
                complete_sets.append((m, sets))
            else:
                partial.append((m, ready))
        if not partial:
            return self._lazy_moves(S, hminS, complete_sets, last_material, goal)
        found = {}
        for m, sets in complete_sets:
            for X in sets:
                ph, _ = self.phase(S, X, hminS, m)
                if ph:
                    found[X] = ph
        for m, ready in partial:
            for ph in self._heuristic(S, hminS, m, ready):
                found.setdefault(ph.X, ph)

        def keep(cands):
            out = []
            for p in cands:
                # the stack rising strands anything; else only X's material splits
                mats = None if p.hmin > hminS else (p.material,)
                if not self.stranded(S | p.X, p.hmin, goal, mats):
                    out.append(p)
            return out

        out = keep(found.values())
        if not out and partial:
            # every large set leads into a dead end: try every cut height
            # (down to one layer at a time) before giving the state up
            more = {}
            for m, ready in partial:
                for ph in self._heuristic(S, hminS, m, ready, per_group=rel.n_layers + 1):
                    if ph.X not in found:
                        more.setdefault(ph.X, ph)
            out = keep(more.values())
        # casts that lift the lowest reachable stack above the lowest empty
        # layer go last: they are what leads into dead ends
        def risky(p):
            if not RISKY_LAST:
                return False
            rest = goal & ~(S | p.X)
            return bool(rest) and p.hmin > rel.layer[(rest & -rest).bit_length() - 1] + 1

        out.sort(key=lambda p: (risky(p), -_popcount(p.X), p.material != last_material, p.X))
        return out

    def _lazy_moves(self, S, hminS, complete_sets, last_material, goal):
        """The castable sets of `moves` when every material's sets are all
        enumerated: ordered as there on what the set alone tells (its
        size, material, and the lowest stack once it is cured), and
        checked one at a time as the search takes them, so a branch cut by
        the bound costs no phase checks for the sets it never reaches."""
        rel = self.rel
        hb = rel.hb
        cands = []
        for m, sets in complete_sets:
            for X in sets:
                h = hminS
                for x in bits(X):
                    if hb[x] > h:
                        h = hb[x]
                risky = False
                if RISKY_LAST:
                    rest = goal & ~(S | X)
                    risky = bool(rest) and h > rel.layer[(rest & -rest).bit_length() - 1] + 1
                cands.append((risky, -_popcount(X), m != last_material, X, m))
        cands.sort()

        def castable():
            for _, _, _, X, m in cands:
                ph, _ = self.phase(S, X, hminS, m)
                if ph is None:
                    continue
                mats = None if ph.hmin > hminS else (ph.material,)
                if not self.stranded(S | ph.X, ph.hmin, goal, mats):
                    yield ph

        if _popcount(goal & ~S) < BOUND_ORDER_FROM:
            return castable()
        # with more left, the branches whose bound stays lowest go first
        # (in the order above among equals): the first dive then mostly
        # meets the bound, and checking every branch up front pays for it
        return iter(sorted(castable(), key=lambda p: self.lower_bound(S | p.X, goal)))

    def _heuristic(self, S, hminS, m, ready, per_group=3):
        """Large castable sets of m: each stacked group of ready elements cut
        at the highest layers where it can be cast (up to `per_group` cuts),
        and the cuts of one height merged."""
        rel = self.rel
        by_h = {}
        for Q in rel.components(ready):
            h = rel.top_layer(Q)
            low = rel.layer[(Q & -Q).bit_length() - 1]
            got_cuts = 0
            while h >= low and got_cuts < per_group:
                part = Q & rel.below[h + 1]
                pieces = [c for c in rel.components(part) if c & rel.layer_mask[h]]
                if not pieces:
                    h -= 1
                    continue
                X = 0
                for c in pieces:
                    X |= c
                ph, cut = self.phase(S, X, hminS, m)
                if ph:
                    by_h.setdefault(h, []).append(ph)
                    got_cuts += 1
                    h -= 1
                    continue
                if len(pieces) > 1:
                    got = [p for p in (self.phase(S, c, hminS, m)[0] for c in pieces) if p]
                    if got:
                        by_h.setdefault(h, []).extend(got)
                        got_cuts += 1
                if cut < 0:
                    break
                h = min(h - 1, cut)
        out = []
        for h in sorted(by_h, reverse=True):
            phs = by_h[h]
            if len(phs) > 1:
                X = 0
                for p in phs:
                    X |= p.X
                ph, _ = self.phase(S, X, hminS, m)
                if ph:
                    out.append(ph)
            out.extend(phs)
        return out

    def stranded(self, S, hmin, goal, materials=None):
        """Some empty element can never be cast: the stack can no longer
        come down to the top of any compartment it could be poured in
        (a same-material group of empty elements reaching up far enough),
        or a capped element (relations.py) lies too low."""
        if hmin <= 1:
            return False
        rel = self.rel
        need = rel.below[hmin - 1]     # tops below layer hmin-1 are too low
        # a capped element has to be cast at a stack height <= its layer + 1
        if rel.capped & need & goal & ~S:
            return True
        for m in (rel.materials if materials is None else materials):
            E = rel.mat_mask[m] & goal & ~S
            low = E & need
            while low:
                b = low & -low
                comp = rel.components(b, within=E)[0]
                if rel.top_layer(comp) < hmin - 1:
                    return True
                low &= ~comp
        return False

    # ------------------------------------------------------------ search

    def _check_time(self):
        self._tick += 1
        now = time.perf_counter()
        if now > self.deadline or (self.soft is not None and now > self.soft and self.improved):
            self.timed_out = True
            raise _Timeout()
        if self._tick % 256 == 0 and self.progress.report(self.states, "planning") is False:
            self.timed_out = self.cancelled = True
            raise _Timeout()

    def run(self, S0=0, goal=None, allowed=None, incumbent=None):
        """Depth-first branch and bound from cured set S0 until every
        element of `goal` is cured, casting only elements of `allowed`.
        Returns True when the search finished (the answer is proven
        within its branches)."""
        rel = self.rel
        goal = rel.full if goal is None else goal
        allowed = goal if allowed is None else allowed
        if incumbent is not None:
            self.best = list(incumbent)
            self.best_casts = len(incumbent)
        path = []

        def dfs(S, g, hmin, last, hint):
            # hint: an upper bound of the lower bound at S (the parent's:
            # curing more never raises it), so the bound is only computed
            # where it can prune
            self.states += 1
            self._check_time()
            if not (goal & ~S):
                if self.best_casts is None or g < self.best_casts:
                    self.best_casts = g
                    self.best = list(path)
                    self.improved = True
                    if self.target is not None and g <= self.target:
                        raise _Timeout()        # proven minimal: nothing to gain
                return
            lb, exact = hint, False
            if self.best_casts is not None and g + lb >= self.best_casts:
                lb, exact = self.lower_bound(S, goal), True
                if g + lb >= self.best_casts:
                    return
            key = S
            prev = self.seen.get(key)
            if prev is not None and prev <= g:
                return
            self.seen[key] = g
            for ph in self.moves(S, hmin, allowed, last, goal):
                path.append(ph)
                dfs(S | ph.X, g + 1, ph.hmin, ph.material, lb)
                path.pop()
                if self.best_casts is not None and g + lb >= self.best_casts:
                    if not exact:
                        lb, exact = self.lower_bound(S, goal), True
                    if g + lb >= self.best_casts:
                        return

        import sys
        old = sys.getrecursionlimit()
        sys.setrecursionlimit(max(old, 4 * rel.n + 1000))
        try:
            h0 = rel.hmin(S0)
            if not self.stranded(S0, h0, goal):
                dfs(S0, 0, h0, None, self.lower_bound(S0, goal))
            return True
        except _Timeout:
            return False
        finally:
            sys.setrecursionlimit(old)


# ---------------------------------------------------------------- baseline

def baseline(rel):
    """Layer by layer: H = k+1, one cast per material of layer k, the other
    materials' elements that touch it propped. Always valid."""
    return layer_by_layer(rel, 0, 0, rel.n_layers)


def layer_by_layer(rel, S, lo, hi):
    """The baseline's casts for layers lo..hi-1, everything of S cured."""
    s = Search(rel, float("inf"), complete=False)
    hmin = rel.hmin(S)
    out = []
    for k in range(lo, hi):
        for m in rel.materials:
            X = rel.layer_mask[k] & rel.mat_mask[m] & ~S
            if not X:
                continue
            ph, _ = s.phase(S, X, hmin, m)
            if ph is None:
                # degenerate geometry (slivers below eps): keep the order,
                # prop every other element of the layer
                others = rel.layer_mask[k] & ~S & ~X
                ph = Phase(m, X, k + 1, others, max(hmin, max(rel.hb[x] for x in bits(X))))
            out.append(ph)
            S |= X
            hmin = ph.hmin
    return out


def chunk_size(rel):
    """Layers per chunk of the greedy descent: about 100 elements."""
    per_layer = max(1.0, rel.n / max(1, rel.n_layers))
    return max(4, min(rel.n_layers, int(round(100.0 / per_layer))))


def chunked_dive(rel, deadline, size, progress=_progress.NULL):
    """A greedy descent (largest castable sets first, DIVE_HORIZON) over
    `size` layers at a time, each chunk started from everything below it
    cured: a dead end or a slow chunk costs only that chunk, which then
    goes layer by layer. Returns (phases, states, chunks that went layer
    by layer, cancelled)."""
    out = []
    S = 0
    k = 0
    states = 0
    fell = 0
    cancelled = False
    while k < rel.n_layers:
        hi = min(rel.n_layers, k + size)
        goal = rel.below[hi]
        now = time.perf_counter()
        left = max(1, -(-(rel.n_layers - k) // size))
        # a chunk may use twice its share: most take far less
        share = min(deadline, now + 2.0 * max(0.0, deadline - now) / left)
        got = None
        if not cancelled and now < deadline:
            s = Search(rel, share, progress, complete=False)
            s.horizon = DIVE_HORIZON
            s.soft = 0.0
            s.run(S0=S, goal=goal, allowed=goal)
            states += s.states
            cancelled = s.cancelled
            got = s.best
        if got is None:
            got = layer_by_layer(rel, S, k, hi)
            fell += 1
        out.extend(got)
        for ph in got:
            S |= ph.X
        k = hi
    return out, states, fell, cancelled


def improve(rel, phases, deadline, progress=_progress.NULL, seed=0, segment=8, sub_time=0.25):
    """Re-plan stretches of a valid cast sequence: the casts i..j-1 take
    the cured set from S_i to S_j; any shorter way between the same two
    cured sets keeps the rest valid (what can follow depends only on the
    cured set). Each stretch is searched exactly, with every castable set
    as a branch. Returns (phases, states explored)."""
    import random
    rng = random.Random(seed)
    phases = list(phases)
    states = 0
    start = 0
    gained_in_sweep = False
    seg = segment
    while time.perf_counter() < deadline and len(phases) > 1:
        if start >= len(phases) - 1:
            # a sweep done: after one without gain look at longer stretches
            if not gained_in_sweep:
                if seg >= len(phases):
                    break       # the whole sequence was searched at once
                seg += max(2, seg // 2)
            gained_in_sweep = False
            start = rng.randrange(0, max(1, min(seg // 2, len(phases) - 1)))
            continue
        cum = [0]
        for ph in phases:
            cum.append(cum[-1] | ph.X)
        i = start
        j = min(len(phases), i + seg)
        s = Search(rel, min(deadline, time.perf_counter() + sub_time), progress, complete=True)
        s.run(S0=cum[i], goal=cum[j], allowed=cum[j] & ~cum[i], incumbent=phases[i:j])
        states += s.states
        if s.best_casts < j - i:
            phases = phases[:i] + s.best + phases[j:]
            gained_in_sweep = True
            continue
        if s.cancelled or (s.timed_out and time.perf_counter() >= deadline):
            break
        start += max(1, seg // 2)
    return phases, states


# ---------------------------------------------------------------- cures

def group_cures(rel, phases, deadline=None, lookahead=8):
    """Casts at the same stack height whose compartments never touch share
    one cure: both stand liquid in one prop setup. A later cast is pulled
    forward into a group when the casts it jumps over stay castable; one
    of the group's own material is poured in the same cast (one cast
    fewer). Returns [[members (Phase per cast)], joint Phase] in order."""
    s = Search(rel, float("inf"), complete=False)
    phases = list(phases)
    groups = []
    S = 0
    hmin = 0
    i = 0
    while i < len(phases):
        ph = phases[i]
        members = [ph]
        joint = ph
        U = ph.X
        near = 0
        for x in bits(U):
            near |= rel.adj[x]
        j = i + 1
        while j < len(phases) and j <= i + lookahead:
            if deadline is not None and time.perf_counter() > deadline and j > i + 1:
                break
            q = phases[j]
            if q.H != joint.H or (near & q.X):
                j += 1
                continue
            merged, _ = s.phase(S, U | q.X, hmin, None)
            if merged is None or merged.H != joint.H:
                j += 1
                continue
            # the casts jumped over must still be castable with q already cured
            Sm, hm = S | U | q.X, merged.hmin
            redo = []
            for r in phases[i + 1:j]:
                rp, _ = s.phase(Sm, r.X, hm, r.material)
                if rp is None:
                    break
                redo.append(rp)
                Sm |= r.X
                hm = rp.hmin
            if len(redo) != j - i - 1:
                j += 1
                continue
            same = next((k for k, mm in enumerate(members) if mm.material == q.material), None)
            if same is not None:
                mm = members[same]
                members[same] = Phase(mm.material, mm.X | q.X, mm.H, merged.props, merged.hmin)
            else:
                members.append(q)
            joint = merged
            U |= q.X
            for x in bits(q.X):
                near |= rel.adj[x]
            phases = phases[:i + 1] + redo + phases[j + 1:]
        groups.append([members, joint])
        S |= U
        hmin = joint.hmin
        i += 1
    return groups


# ---------------------------------------------------------------- steps

class _Builder:
    """Turns cast groups into steps: sheet and prop moves between casts."""

    def __init__(self, rel):
        self.rel = rel
        self.H = 0
        self.props = 0
        self.S = 0
        self.steps = []
        inst = rel.instance
        # components with a real fixture are placed as occupants (occupants.py)
        self.occ = _occupants.Scheduler(inst)
        fixed = {o.component for o in getattr(inst, "occupants", []) or [] if o.component}
        self.pending_components = sorted((c for c in inst.components if c.id not in fixed),
                                         key=lambda c: (c.layers[0], c.id))
        self.touched_layers = set()

    def _blk(self, p, cap):
        return self.rel.blocker_capped(p, cap)

    def transition(self, H_to, P_to):
        rel = self.rel
        layer = rel.layer
        keep = self.props & P_to
        # props that have to come out: unwanted ones, and kept ones in the
        # way of a prop going in or out beneath them
        while True:
            rem = self.props & ~keep
            new = P_to & ~keep
            changed = rem | new
            L = min(self.H, H_to)
            for p in bits(changed):
                L = self._blk(p, L)
            drop = 0
            for p in bits(keep):
                if layer[p] >= L:
                    drop |= 1 << p
            for p in bits(changed):
                drop |= rel.above(p, keep)
            if not drop:
                break
            keep &= ~drop
        rem = self.props & ~keep
        new = P_to & ~keep
        # lift, pulling props out on the way down (top first)
        while True:
            progressed = True
            while progressed:
                progressed = False
                for p in sorted(bits(rem), key=lambda q: (-layer[q], q)):
                    if layer[p] < self.H <= self._blk(p, self.H) and not rel.above(p, self.props):
                        self.steps.append({"op": "remove_prop", "element": rel.ids[p]})
                        self.props &= ~(1 << p)
                        rem &= ~(1 << p)
                        progressed = True
            if self.H <= L and not rem:
                break
            T = L
            for p in bits(rem):
                T = max(T, layer[p] + 1)
            if T >= self.H:
                raise RuntimeError("a prop cannot be pulled out")
            self.steps.append({"op": "remove_sheets", "to": T})
            self.H = T
        # build up, putting props in at the highest stack that still reaches them
        pending = new
        while True:
            ins = [p for p in bits(pending) if layer[p] < self.H <= self._blk(p, self.H)]
            ins.sort(key=lambda p: (layer[p], p))
            for p in ins:
                held = rel.sheet_support[p] or (rel.down[p] & (self.S | self.props))
                if not held:
                    continue
                self.steps.append({"op": "insert_prop", "element": rel.ids[p]})
                self.props |= 1 << p
                pending &= ~(1 << p)
            if self.H >= H_to and not pending:
                break
            T = H_to
            for p in bits(pending):
                T = self._blk(p, T)
            if T <= self.H:
                raise RuntimeError("prop cannot be placed")
            self.steps.append({"op": "add_sheets", "to": T})
            self.H = T
        if self.H != H_to:
            raise RuntimeError("stack height mismatch")

    def book_components(self, X):
        rel = self.rel
        touched = {rel.layer[x] for x in bits(X)}
        left = []
        for c in self.pending_components:
            first, last = c.layers[0], c.layers[-1]
            hit = any(first <= k <= last for k in touched) or any(
                first <= k <= last for k in self.touched_layers)
            if hit and last < self.H:
                self.steps.append({"op": "insert_component", "id": c.id})
            else:
                left.append(c)
        self.pending_components = left
        self.touched_layers |= touched

    def cast_group(self, members, joint):
        rel = self.rel
        self.steps += self.occ.removals()
        h0, n0 = self.H, len(self.steps)
        self.transition(joint.H, joint.props)
        U = 0
        for ph in members:
            U |= ph.X
        self.book_components(U)
        self.steps += self.occ.before_cast([rel.ids[i] for i in bits(U)], self.H, [ph.material for ph in members],
                                           self.steps, n0, h0)
        minutes = 0.0
        for ph in members:
            ids = [rel.ids[i] for i in bits(ph.X)]
            self.steps.append({"op": "cast", "material": ph.material, "elements": ids,
                               "volume_ml": round(rel.volume_ml(ph.X), 6)})
            mat = rel.instance.materials.get(ph.material)
            minutes = max(minutes, float(mat.cure_minutes) if mat else 0.0)
        self.steps.append({"op": "cure", "minutes": int(minutes) if minutes == int(minutes) else minutes})
        self.S |= U
        self.occ.after_cure([rel.ids[i] for i in bits(U)])

    def finish(self):
        if self.props:
            self.transition(self.H, 0)
        for c in self.pending_components:
            if c.layers[-1] >= self.H:
                self.steps.append({"op": "add_sheets", "to": c.layers[-1] + 1})
                self.H = c.layers[-1] + 1
            self.steps.append({"op": "insert_component", "id": c.id})
        self.pending_components = []
        self.steps += self.occ.leftover()
        if self.occ.pins:
            self.rel.instance.extra["pins"] = self.occ.pins     # the plan file's `pins`
        else:
            self.rel.instance.extra.pop("pins", None)
        self.steps.append({"op": "demold"})
        return self.steps


def build_steps(rel, groups):
    b = _Builder(rel)
    for members, joint in groups:
        b.cast_group(members, joint)
    return b.finish()


# ---------------------------------------------------------------- entry

def _write_reserve(rel, T):
    """Time kept back for grouping the cures and writing the steps: about
    linear in the element count (the step builder's geometric queries
    are mostly new ones: up to ~5 ms per hundred elements on a busy
    machine)."""
    return min(0.15 * T, 0.01 + 8e-5 * rel.n)


def plan(instance, time_limit=10.0, progress=_progress.NULL, seed=0, castability=None,
         vent_diameter=3.0, spillage=0.15, annotate=True, relations=None):
    """-> model.Plan: the fewest-cast buildup found within `time_limit`
    seconds (proven minimal when summary.optimal), never "no plan".
    The clock starts here: building the relations, the search and writing
    the steps all come out of the same budget. `relations`: the instance's
    Relations when the caller has built them already (the planner sets
    their castability thresholds)."""
    t0 = time.perf_counter()
    T = max(0.0, float(time_limit))
    end = t0 + T
    progress.stage("planning")
    rel = relations if relations is not None else Relations(instance)
    th = _castability.thresholds(castability)
    rel.set_castability(th)
    # the search stops early enough for grouping the cures and writing the steps
    deadline = end - _write_reserve(rel, T)
    lb0 = Search(rel, deadline).lower_bound(0)
    progress.report(0, "relations")     # a stop is seen here too; the search honours it
    note = ""
    fallback = False
    optimal = False
    states = 0
    complete = rel.n <= COMPLETE_UP_TO
    cancelled = False
    from . import lns as _lns
    found_at = time.perf_counter()       # when the plan kept was found

    def left():
        return deadline - time.perf_counter()

    if complete or not rel.n:
        base = baseline(rel)
        best = base
    else:
        base = None
        best = None
    # the cheap proven bounds (bounds.py) now; the slot-model MIP only if
    # the first search and a short proof attempt leave a gap (it costs half
    # a second of SciPy import alone, and most plans are settled without it)
    lb0, _ = _bounds.root_bound(rel, lb0, 0.0, upper=len(base) if base else None)
    mip_time = min(2.0, 0.1 * T, max(0.0, left()))

    def stronger_bound(upper):
        got, _ = _bounds.root_bound(rel, lb0, min(mip_time, max(0.0, left())), upper=upper,
                                    step_limit=max(0.25, 0.06 * T))
        return got

    if rel.n and (best is None or len(best) > lb0):
        if complete:
            # the whole instance first: proves the optimum on small and
            # medium instances; the MIP's time comes out of its share
            s = _lns.BudgetSearch(rel, time.perf_counter() + max(0.0, _lns.first_search_time(left()) - mip_time),
                                  progress, complete=True)
            s.target = lb0
            finished = s.run(incumbent=base)
            states += s.states
            cancelled = s.cancelled
            if s.best_casts < len(base):
                best = s.best
                found_at = s.found_at
            elif not finished:
                fallback = True
                note = "layer-by-layer plan: the search found nothing better in time"
            optimal = finished and s.exhaustive
        else:
            # large: a greedy descent a few dozen layers at a time (always
            # completes, a chunk out of time goes layer by layer), then the
            # time goes to re-planning stretches of it exactly
            size = chunk_size(rel)
            best, st, fell, cancelled = chunked_dive(
                rel, time.perf_counter() + 0.6 * max(0.0, left()), size, progress)
            states += st
            found_at = time.perf_counter()
            if fell:
                fallback = True
                note = f"{fell} of {-(-rel.n_layers // size)} stretches of {size} layers planned layer by layer"
        if not optimal and not cancelled and len(best) > lb0 and left() > 0:
            # then, until the time is up (or the bound is met), re-plan
            # windows of the best sequence (core/lns.py) and try to prove
            # it optimal by the whole search again with a tighter bound
            better, st, at, optimal, cancelled, lb0 = _lns.improve_until(
                rel, best, deadline, lb0, seed, progress, stronger_bound=stronger_bound)
            states += st
            if len(better) < len(best):
                best = better
                found_at = at
                if fallback and complete:
                    fallback, note = False, ""
                elif fallback:
                    note += "; then windows of casts were re-planned"
    best = _castability.merge_small_casts(rel, best, th, spillage, end, lambda ph: build_steps(rel, group_cures(rel, ph, end)))
    try:
        groups = group_cures(rel, best, end)
        steps = build_steps(rel, groups)
    except RuntimeError as exc:
        # a sheet or prop move the phases promised but the step builder could
        # not realise: keep the always-valid layer-by-layer plan instead
        if base is None:
            base = baseline(rel)
        best, fallback, optimal = base, True, False
        found_at = time.perf_counter()
        note = f"layer-by-layer plan (internal: {exc})"
        steps = build_steps(rel, group_cures(rel, base, end))
    casts = sum(1 for st in steps if st["op"] == "cast")
    if casts <= lb0:
        optimal = True
    # a finished search proves the cast count itself: that is the bound then
    lb_plan = casts if optimal else min(lb0, casts)
    search_ms = (time.perf_counter() - t0) * 1000.0
    summary = {
        "casts": casts,
        "cures": sum(1 for st in steps if st["op"] == "cure"),
        "sheet_ops": sum(1 for st in steps if st["op"] in ("add_sheets", "remove_sheets")),
        "prop_ops": sum(1 for st in steps if st["op"] in ("insert_prop", "remove_prop")),
        "lower_bound_casts": lb_plan,
        "optimal": bool(optimal),
        "search_ms": round(search_ms, 1),
        "states_explored": states,
        "rules": RULES,
        "fallback": fallback,
        "gap": casts - lb_plan,
        "proven": bool(optimal),
    }
    summary["best_found_ms"] = round((found_at - t0) * 1000.0, 1)
    if note:
        summary["note"] = note
    from . import compat      # rule 8: seal steps on interfaces that inhibit a cure
    # seals first: sprues and vents name their casts by step index
    out = compat.with_seals(Plan(instance, steps, summary))
    summary = out.summary
    # mold-model/2: sprues, vents, thresholds and small casts on the plan
    # (annotate=False: the same steps without sprues and vents, for ranking many candidates)
    if annotate and _castability.annotate(out, th, vent_diameter=vent_diameter, spillage=spillage):
        # no plan keeps every castability rule: this one is a mold-model/1 fallback
        summary["optimal"] = False
        summary["note"] = (summary.get("note", "") + "; " if summary.get("note") else "") + \
            "no plan found that keeps every mold-model/2 rule (see castability_problems)"
    progress.report(states, "planned")
    return out
