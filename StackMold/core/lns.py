"""Large-neighbourhood search over valid cast sequences (the planner's
upper bound on large instances).

The planner's branch and bound proves small instances optimal, but on
large ones its depth-first search spends the time in the deep end of the
tree and often returns its first descent. This search starts from any
valid cast sequence and only ever moves to valid ones:

- window: fix the casts before i and from j on, and re-plan casts i..j-1
  exactly (every castable set a branch) between the same two cured sets
  S_i and S_j: what can follow a cast depends only on the cured set, so
  any shorter way between them keeps the rest valid;
- pull: the same with some later casts' elements added to the window's
  goal (cast earlier, with the window's casts), the later casts shrunk
  by them and checked again one by one;
- merge: two casts of one material poured as one, at the first one's
  place or the second one's, the casts between them checked again;
- shift / dissolve: an element or a compartment of a (small) cast poured
  with a nearby cast of its material; a cast left empty is gone, and a
  move that leaves as many casts but more uneven sizes is taken as a step
  sideways (small casts then empty more easily);
- region: ruin and recreate: a connected region of a few layers (and
  what stands on it) taken out and put back element by element;
- restart: everything after cast i re-planned by a greedy descent with
  another horizon (a fresh start for the tail).

A changed sequence is taken only when every one of its casts passes the
planner's own phase check (Search.phase) from the cured set before it,
with nothing cast over an empty compartment; `replay` does that check.
Window sizes, positions and moves are drawn from a random generator
seeded with the plan's seed, and every sub-search is bounded by a number
of explored states rather than by the clock, so the same seed gives the
same plan whenever the deadline does not cut the search short. The
incumbent is kept throughout (anytime); a run stops at the deadline,
after `max_rounds` rounds, after PATIENCE re-planned windows without a
gain, or when the sequence reaches the lower bound.

improve_until() is the planner's improvement phase: a sweep of exact
stretch re-plans (planner.improve), then LNS runs with other seeds and
attempts to prove the incumbent optimal (the whole search again, with
more castable sets per state if a finished one left some out), until the
deadline, the lower bound or a proof.
"""

import random
import time

from . import progress as _progress
from . import planner as _planner
from .relations import bits


# rounds without a gain after which windows are back to the smallest
LEVEL_MAX = 12
# re-planned windows in a row without a gain after which a run gives up
# (the planner then starts another from elsewhere)
PATIENCE = 40


class BudgetSearch(_planner.Search):
    """The planner's search, stopped after `max_states` explored states as
    well as at the deadline (so that its answer does not depend on the
    machine's speed), and remembering when it last found a better
    sequence."""

    def __init__(self, rel, deadline, progress=_progress.NULL, complete=True, max_states=None, cap=None):
        self.found_at = None
        super().__init__(rel, deadline, progress, complete)
        self.max_states = max_states
        self.cap = cap                # castable sets per material beyond which branches are heuristic

    def _closed_sets(self, ready, cap):
        return super()._closed_sets(ready, cap if self.cap is None else self.cap)

    def share(self, phases, bounds):
        """Use caches of phase checks and bounds shared with other searches
        on the same instance (the LNS re-plans overlapping windows again
        and again)."""
        self._phases = phases
        self.lb_cache = bounds
        return self

    _phases = None

    def phase(self, S, X, hminS, material):
        c = self._phases
        if c is None:
            return super().phase(S, X, hminS, material)
        # hminS is rel.hmin(S) on every path of the search; the prop
        # support depth is part of the answer
        key = (S, X, hminS, material, self.support_depth)
        r = c.get(key)
        if r is None:
            if len(c) > 100000:
                c.clear()           # bounded memory on long runs
            r = c[key] = super().phase(S, X, hminS, material)
        return r

    # Search.run sets `improved` exactly when it finds a better sequence
    @property
    def improved(self):
        return self._improved

    @improved.setter
    def improved(self, v):
        self._improved = v
        if v:
            self.found_at = time.perf_counter()

    def _check_time(self):
        if self.max_states is not None and self.states > self.max_states:
            self.timed_out = True
            raise _planner._Timeout()
        super()._check_time()


def cured_before(phases):
    """cum[i]: the cured set before cast i (cum[len] = everything cast)."""
    cum = [0]
    for ph in phases:
        cum.append(cum[-1] | ph.X)
    return cum


def replay(rel, checker, casts, S=0):
    """The phases of the casts (material, elements mask) in this order from
    cured set S, or None when one of them cannot be cast there (something
    under it still empty, or the planner's phase check refuses it)."""
    out = []
    hmin = rel.hmin(S)
    down = rel.down
    for m, X in casts:
        if not X:
            continue
        if X & ~rel.mat_mask[m] or X & S:
            return None
        SX = S | X
        for x in bits(X):
            if down[x] & ~SX:
                return None
        ph, _ = checker.phase(S, X, hmin, m)
        if ph is None:
            return None
        out.append(ph)
        S = SX
        hmin = ph.hmin
    return out


def is_valid(rel, phases, goal=None):
    """Does the sequence cast every element of `goal` exactly once, each
    cast passing the planner's phase check from the cured set before it?"""
    goal = rel.full if goal is None else goal
    seen = 0
    for ph in phases:
        if seen & ph.X:
            return False
        seen |= ph.X
    if seen != goal:
        return False
    checker = _planner.Search(rel, float("inf"), complete=True)
    return replay(rel, checker, [(ph.material, ph.X) for ph in phases]) is not None


class LNS:
    """State of one large-neighbourhood search (see the module docstring)."""

    def __init__(self, rel, phases, deadline, lower_bound=0, seed=0, progress=_progress.NULL,
                 max_rounds=None, window_states=3000, cheap_per_round=300,
                 caches=None, patience=None):
        self.rel = rel
        self.deadline = deadline
        self.lb = lower_bound
        self.rng = random.Random(seed)
        self.progress = progress
        self.max_rounds = max_rounds
        self.window_states = window_states
        # cheap rounds (elements moved between casts, a cast shared out)
        # per round that re-plans a window
        self.cheap_per_round = cheap_per_round
        # phase checks with unlimited prop support, as the complete search
        self.phase_cache, self.bound_cache = caches or ({}, {})
        # re-planned windows in a row without a gain after which run() returns
        self.patience = PATIENCE if patience is None else patience
        self.checker = BudgetSearch(rel, float("inf"), complete=True).share(self.phase_cache, self.bound_cache)
        again = replay(rel, self.checker, [(ph.material, ph.X) for ph in phases])
        self.best = list(phases) if again is None else again
        self.valid = again is not None
        self.states = 0
        self.rounds = 0
        self.found_at = None
        self.cancelled = False
        self.accepted = {}            # move name -> sequences it shortened

    # ------------------------------------------------------------ moves

    def _sub(self, deadline, states, complete=True):
        s = BudgetSearch(self.rel, min(self.deadline, deadline), self.progress, complete=complete,
                         max_states=states)
        return s.share(self.phase_cache, self.bound_cache)

    def window(self, seq, i, j, states):
        """Casts i..j-1 re-planned exactly between S_i and S_j."""
        cum = cured_before(seq)
        s = self._sub(self.deadline, states)
        s.run(S0=cum[i], goal=cum[j], allowed=cum[j] & ~cum[i], incumbent=seq[i:j])
        self.states += s.states
        self.cancelled = self.cancelled or s.cancelled
        if s.best_casts < j - i:
            return seq[:i] + s.best + seq[j:]
        return None

    def pull(self, seq, i, j, states):
        """Casts i..j-1 re-planned with the elements of a later cast of one
        of the window's materials that can join them, in at most as many
        casts; the casts after the window shrunk and checked again."""
        rel = self.rel
        if j >= len(seq):
            return None
        cum = cured_before(seq)
        mats = {ph.material for ph in seq[i:j]}
        later = [k for k in range(j, min(len(seq), j + 8)) if seq[k].material in mats]
        if not later:
            return None
        k = self.rng.choice(later)
        P = seq[k].X
        # only the part of it whose stacked-below elements the window can cure
        ready = 0
        base = cum[j]
        for x in sorted(bits(P), key=lambda e: rel.layer[e]):
            if not (rel.down[x] & ~(base | ready)):
                ready |= 1 << x
        if not ready:
            return None
        goal = cum[j] | ready
        s = self._sub(self.deadline, states)
        s.best_casts = j - i + 1      # only ways with at most j - i casts count
        s.best = None
        s.run(S0=cum[i], goal=goal, allowed=goal & ~cum[i])
        self.states += s.states
        self.cancelled = self.cancelled or s.cancelled
        if s.best is None:
            return None
        tail = replay(rel, self.checker, [(ph.material, ph.X & ~ready) for ph in seq[j:]], goal)
        if tail is None:
            return None
        return seq[:i] + s.best + tail

    def merge(self, seq, a, b):
        """Casts a and b (one material) poured as one, at a or at b."""
        rel = self.rel
        cum = cured_before(seq)
        m = seq[a].material
        U = seq[a].X | seq[b].X
        mid = [(ph.material, ph.X) for ph in seq[a + 1:b]]
        for order in ([(m, U)] + mid, mid + [(m, U)]):
            got = replay(rel, self.checker, order, cum[a])
            if got is not None:
                return seq[:a] + got + seq[b + 1:]
        return None

    def dissolve(self, seq, c):
        """Cast c taken apart: each of its compartments (connected parts)
        poured with another cast of its material instead, the nearest that
        keeps the whole sequence valid. Returns (sequence, whether cast c
        is gone), or None when no part found another cast."""
        rel = self.rel
        m = seq[c].material
        casts = [(ph.material, ph.X) for ph in seq]
        moved = False
        for part in rel.components(seq[c].X):
            others = [d for d in range(len(casts)) if d != c and casts[d][0] == m and casts[d][1]]
            others.sort(key=lambda d: (abs(d - c), d))
            for d in others[:6]:
                trial = list(casts)
                trial[d] = (m, trial[d][1] | part)
                trial[c] = (m, trial[c][1] & ~part)
                lo = min(c, d)
                S = 0
                for _, X in trial[:lo]:
                    S |= X
                got = replay(rel, self.checker, trial[lo:], S)
                if got is not None:
                    casts = trial
                    moved = True
                    break
        if not moved:
            return None
        cum = 0
        head = []
        for k, ph in enumerate(seq):
            if casts[k] != (ph.material, ph.X):
                break
            head.append(ph)
            cum |= ph.X
        tail = replay(rel, self.checker, casts[len(head):], cum)
        return head + tail, not casts[c][1]

    def shift(self, seq, c, part, d):
        """Elements `part` of cast c poured with cast d (same material)
        instead; the sequence from the earlier of the two checked again.
        Returns the new sequence (cast c dropped when it is left empty)
        or None."""
        casts = [(ph.material, ph.X) for ph in seq]
        m = casts[c][0]
        casts[d] = (m, casts[d][1] | part)
        casts[c] = (m, casts[c][1] & ~part)
        lo = min(c, d)
        S = 0
        for ph in seq[:lo]:
            S |= ph.X
        got = replay(self.rel, self.checker, casts[lo:], S)
        if got is None:
            return None
        return seq[:lo] + got

    def region(self, seq, states):
        """Ruin and recreate: the elements of one connected region of a few
        layers (touching or stacked) taken out of their casts, then put
        back one at a time, lowest first, into the first cast of their
        material that keeps the sequence valid (the casts that touch them
        tried first); the ones that fit nowhere planned after the rest by
        the exact search. Returns the new sequence or None."""
        rel = self.rel
        rng = self.rng
        n = len(seq)
        k0 = rng.randrange(0, rel.n_layers)
        k1 = min(rel.n_layers, k0 + rng.randint(2, 6))
        band = rel.below[k1] & ~rel.below[k0]
        if not band:
            return None
        seed_el = rng.choice(bits(band))
        R = 1 << seed_el
        frontier = R
        while frontier:
            f = frontier & -frontier
            frontier ^= f
            i = f.bit_length() - 1
            nb = (rel.adj[i] | rel.down[i] | rel.up[i]) & band & ~R
            R |= nb
            frontier |= nb
        # and everything stacked on it (nothing may be cast over an empty
        # compartment): up to the top, but no more than a few dozen
        frontier = R
        while frontier:
            f = frontier & -frontier
            frontier ^= f
            nb = rel.up[f.bit_length() - 1] & ~R
            R |= nb
            frontier |= nb
        if bin(R).count("1") > 40:
            return None
        casts = [(ph.material, ph.X & ~R) for ph in seq]
        casts = [c for c in casts if c[1]]
        if replay(rel, self.checker, casts) is None:
            return None
        left = []
        for x in sorted(bits(R), key=lambda e: (rel.layer[e], e)):
            m = rel.material[x]
            near = 0
            for y in bits(rel.adj[x] | rel.down[x] | rel.up[x]):
                near |= 1 << y
            cand = [p for p in range(len(casts)) if casts[p][0] == m]
            cand.sort(key=lambda p: (not (casts[p][1] & near), p))
            placed = False
            for p in cand[:8]:
                trial = list(casts)
                trial[p] = (m, trial[p][1] | (1 << x))
                if replay(rel, self.checker, trial) is not None:
                    casts = trial
                    placed = True
                    break
            if not placed:
                left.append(x)
        if len(casts) + (1 if left else 0) > n:
            return None
        got = replay(rel, self.checker, casts)
        if got is None:
            return None
        if left:
            S = rel.full
            for x in left:
                S &= ~(1 << x)
            sub = self._sub(self.deadline, states)
            sub.best_casts = n - len(got) + 1
            sub.best = None
            sub.run(S0=S, goal=rel.full, allowed=rel.full & ~S)
            self.states += sub.states
            if sub.best is None:
                return None
            got = got + sub.best
        return got

    def restart(self, seq, i, states):
        """Everything after cast i by a greedy descent (another horizon and
        order of the branches)."""
        rel = self.rel
        cum = cured_before(seq)
        s = self._sub(self.deadline, states, complete=False)
        s.horizon = self.rng.choice((4, 6, 8, 12, 16, None))
        s.soft = 0.0                  # the first descent that beats the tail
        s.run(S0=cum[i], goal=rel.full, allowed=rel.full, incumbent=seq[i:])
        self.states += s.states
        self.cancelled = self.cancelled or s.cancelled
        if s.best_casts < len(seq) - i:
            return seq[:i] + s.best
        return None

    # ------------------------------------------------------------ loop

    def _pairs(self, seq, span):
        out = []
        for a in range(len(seq)):
            for b in range(a + 1, min(len(seq), a + span + 1)):
                if seq[a].material == seq[b].material:
                    out.append((a, b))
        return out

    def _sideways(self, seq, c):
        """An element or a compartment of cast c moved to a nearby cast of
        its material. Returns a shorter sequence, or None; a sequence as
        long whose casts are more uneven (the small ones then empty more
        easily) becomes the incumbent as a step sideways."""
        rng = self.rng
        n = len(seq)
        m = seq[c].material
        near = [d for d in range(max(0, c - 6), min(n, c + 7)) if d != c and seq[d].material == m]
        if not near:
            return None
        d = rng.choice(near)
        X = seq[c].X
        if rng.random() < 0.5:
            part = 1 << rng.choice(bits(X))
        else:
            part = rng.choice(self.rel.components(X))
        got = self.shift(seq, c, part, d)
        if got is None:
            return None
        if len(got) < n:
            return got
        a, b = _spread(got), _spread(seq)
        if a > b or (a == b and rng.random() < 0.3):
            self.best = got
        return None

    def run(self):
        rng = self.rng
        if not self.valid:
            return self.best
        level = 0
        idle = 0
        while len(self.best) > self.lb and not self.cancelled and idle < self.patience:
            if self.max_rounds is not None and self.rounds >= self.max_rounds:
                break
            if time.perf_counter() >= self.deadline:
                break
            self.rounds += 1
            if self.rounds % (self.cheap_per_round + 1):
                cheap_round = True
            else:
                cheap_round = False
            if len(self.bound_cache) > 100000:
                self.bound_cache.clear()
            seq = self.best
            n = len(seq)
            if n < 2:
                break
            # wider windows and more states after rounds without a gain
            wmax = min(n, 6 + 2 * level)
            states = self.window_states * (1 + level // 2)
            # the small casts are the easiest to empty
            sizes = sorted(range(n), key=lambda k: (bin(seq[k].X).count("1"), k))
            small = sizes[min(n - 1, int(rng.random() ** 2 * n))]
            r = rng.random()
            name = None
            new = None
            cheap = False
            if cheap_round and r < 0.4:
                name, new, cheap = "shift", self._sideways(seq, small), True
            elif cheap_round and r < 0.8:
                got = self.region(seq, self.window_states)
                cheap = True
                if got is not None:
                    name, new = "region", got
                    if len(got) == n and (_spread(got) > _spread(seq) or rng.random() < 0.3):
                        self.best = got
            elif cheap_round:
                got = self.dissolve(seq, small)
                cheap = True
                if got is not None:
                    name, new = "dissolve", got[0]
                    if len(new) == n and rng.random() < 0.5:
                        self.best = new       # same count, other shape: a step sideways
            else:
                r = rng.random()
                if r < 0.45:
                    w = rng.randint(min(3, n), wmax)
                    i = rng.randrange(0, n - w + 1)
                    name, new = "window", self.window(seq, i, i + w, states)
                elif r < 0.65:
                    w = rng.randint(min(2, n), max(2, min(n, wmax // 2)))
                    i = rng.randrange(0, n - w + 1)
                    name, new = "pull", self.pull(seq, i, i + w, states)
                elif r < 0.9:
                    pairs = self._pairs(seq, 4 + level)
                    if pairs:
                        a, b = rng.choice(pairs)
                        name, new = "merge", self.merge(seq, a, b)
                        if new is None and b - a <= wmax:
                            name, new = "merge-window", self.window(seq, a, b + 1, states)
                else:
                    i = rng.randrange(0, n)
                    name, new = "restart", self.restart(seq, i, states)
            if new is not None and len(new) < n:
                self.best = new
                self.found_at = time.perf_counter()
                self.accepted[name] = self.accepted.get(name, 0) + 1
                level = max(0, level - 2)
                idle = 0
            elif not cheap:
                idle += 1
                level += 1
                if level > LEVEL_MAX:
                    level = 0         # back to small windows: the others changed meanwhile
        return self.best


# proof attempts: the whole instance searched again with every castable
# set a branch up to this many per material and state (the planner's own
# COMPLETE_CAP first; a finished search that still left sets out tries
# the next)
PROOF_CAPS = (None, 4000, 20000)


def first_search_time(left):
    """Seconds of `left` for the planner's first whole-instance search:
    most of a short budget (on small and medium instances it finishes, and
    proves the optimum, in well under a second), but only a quarter of a
    long one beyond half a second: where it has not finished by then it
    seldom gains, and the improvement phase, which searches the whole
    instance again with a tighter incumbent, makes better use of it."""
    left = max(0.0, left)
    return min(0.75 * left, 0.5 + 0.25 * left)


def improve_until(rel, phases, deadline, lower_bound=0, seed=0, progress=_progress.NULL, stronger_bound=None):
    """The planner's improvement phase: LNS runs and attempts to prove the
    incumbent optimal by a complete search take turns until the deadline,
    a proof, or the lower bound. A run that stalls (PATIENCE re-planned
    windows without a gain) hands over to a proof attempt, and the next
    run starts with another seed, from the incumbent or (every other
    turn) from `phases` again: different descents end in different
    local optima.

    `stronger_bound(upper)`, when given, is asked once, after the sweep and
    a short proof attempt have not settled the count, for a better proven
    lower bound (the slot-model MIP: too slow to run on every plan).

    Returns (phases, states explored, when the best was found (perf_counter)
    or None, proven optimal, cancelled, the lower bound)."""
    best = list(phases)
    states = 0
    found = None
    # first a systematic sweep of exact stretch re-plans (planner.improve,
    # valid by construction): on a first descent it gains most, and fast
    swept, st = _planner.improve(rel, best, deadline, progress, seed=seed)
    states += st
    if len(swept) < len(best):
        best, found = swept, time.perf_counter()
    if len(best) <= lower_bound or time.perf_counter() >= deadline:
        return best, states, found, False, False, lower_bound
    first = LNS(rel, best, deadline, lower_bound, seed, progress)
    if not first.valid:
        return best, states, found, False, False, lower_bound
    optimal = False
    cancelled = False
    tried = set()           # (casts, cap) whose proof attempt ran out of time or proved nothing

    def prove(share, once):
        """Proof attempts at the incumbent's cast count, each cap in turn,
        with `share` of the time left each: (proven, cancelled). `once`: an
        attempt that runs out of time is not tried again at that count."""
        nonlocal best, found, states
        for cap in PROOF_CAPS:
            key = (len(best), cap)
            now = time.perf_counter()
            if key in tried or now >= deadline or len(best) <= lower_bound:
                continue
            if once:
                tried.add(key)
            s = BudgetSearch(rel, min(deadline, now + share * (deadline - now)), progress, complete=True, cap=cap)
            s.share(first.phase_cache, first.bound_cache)
            s.target = lower_bound    # a plan at the bound ends it (where Search has a target)
            finished = s.run(incumbent=best)
            states += s.states
            if s.cancelled:
                return False, True
            if s.best_casts < len(best):
                best, found = s.best, s.found_at
            if finished and s.exhaustive:
                return True, False
            if not finished:
                return False, False     # a larger cap would be slower still
            tried.add(key)              # finished, capped: proved nothing at this cap
        return False, False

    # a short proof attempt first: where the first search only missed the
    # proof because of its cap, a larger one often settles it in
    # milliseconds, and the improvement runs would spend the budget for nothing
    optimal, cancelled = prove(0.05, once=False)
    if not optimal and not cancelled and stronger_bound is not None and len(best) > lower_bound:
        lower_bound = max(lower_bound, min(len(best), stronger_bound(len(best))))
        first.lb = lower_bound
    turn = 0
    run = first
    while not optimal and not cancelled and len(best) > lower_bound and time.perf_counter() < deadline:
        if run is None:
            start = phases if turn % 2 else best
            run = LNS(rel, start, deadline, lower_bound, seed * 7919 + turn, progress,
                      caches=(first.phase_cache, first.bound_cache))
        run.run()
        states += run.states
        cancelled = run.cancelled
        if len(run.best) < len(best):
            best, found = run.best, run.found_at
        run = None
        turn += 1
        if not cancelled:
            optimal, cancelled = prove(0.4, once=True)
    return best, states, found, optimal, cancelled, lower_bound


def _spread(seq):
    """Sum of squared cast sizes: larger when the elements gather in fewer,
    larger casts."""
    return sum(bin(ph.X).count("1") ** 2 for ph in seq)


def search(rel, phases, deadline, lower_bound=0, seed=0, progress=_progress.NULL, max_rounds=None):
    """-> (phases, states explored, time the best was found or None,
    cancelled): the LNS from a valid sequence `phases` (returned unchanged
    when it is not valid)."""
    s = LNS(rel, phases, deadline, lower_bound, seed, progress, max_rounds)
    out = s.run()
    return out, s.states, s.found_at, s.cancelled
