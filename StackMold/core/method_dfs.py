"""The published method's search, for comparison in benchmarks only.

A depth-first search over cast sequences of same-material collections
(computeAllInstructions): at each step every collection that can be cast
next is tried (castCollectionOfElements: place the sheets up to its top
layer, prop its empty neighbours, cast, cure), then every prop it needed
must come out again (tryToRemoveProp), else the branch is dead. A
collection is one connected group of empty elements of one material,
resting on cured material, cut at one of its layers. Branches are ordered
by the method's heuristics: same material as the previous cast first, then
collections that reach across more layers, then larger ones. No lower bound
and no memory of visited states: only the branch's own cast count is
compared with the best sequence so far.

Validity of each step reuses the planner's rule checks (relations.py and
planner.Search.phase), so the comparison is between search strategies under
the same rules.
"""

import sys
import time

from .relations import Relations, bits
from .planner import Search, _Timeout


def _collections(search, S, hmin):
    rel = search.rel
    out = []
    for m in rel.materials:
        ready = search._ready(S, m, rel.full)
        for Q in rel.components(ready):
            low = rel.layer[(Q & -Q).bit_length() - 1]
            for h in range(rel.top_layer(Q), low - 1, -1):
                part = Q & rel.below[h + 1]
                for c in rel.components(part):
                    if not (c & rel.layer_mask[h]):
                        continue
                    ph, _ = search.phase(S, c, hmin, m)   # cast it, and pull every prop out again
                    if ph is not None:
                        out.append(ph)
    return out


def search(instance, time_limit=10.0):
    """-> dict(casts (None if no sequence found in time), finished,
    states, ms, sequence (list of lists of element ids))."""
    t0 = time.perf_counter()
    rel = Relations(instance)
    s = Search(rel, t0 + time_limit, complete=False)
    best = {"casts": None, "seq": None}
    path = []
    states = [0]

    def dfs(S, g, hmin, last):
        states[0] += 1
        if time.perf_counter() > s.deadline:
            raise _Timeout()
        if S == rel.full:
            if best["casts"] is None or g < best["casts"]:
                best["casts"] = g
                best["seq"] = list(path)
            return
        if best["casts"] is not None and g + 1 >= best["casts"]:
            return
        layers = lambda p: len({rel.layer[i] for i in bits(p.X)})
        cands = _collections(s, S, hmin)
        cands.sort(key=lambda p: (p.material != last, -layers(p), -bin(p.X).count("1"), p.X))
        for ph in cands:
            path.append(ph)
            dfs(S | ph.X, g + 1, ph.hmin, ph.material)
            path.pop()

    old = sys.getrecursionlimit()
    sys.setrecursionlimit(max(old, 4 * rel.n + 1000))
    finished = True
    try:
        dfs(0, 0, 0, None)
    except _Timeout:
        finished = False
    finally:
        sys.setrecursionlimit(old)
    seq = None
    if best["seq"] is not None:
        seq = [[rel.ids[i] for i in bits(p.X)] for p in best["seq"]]
    return {"casts": best["casts"], "finished": finished, "states": states[0],
            "ms": (time.perf_counter() - t0) * 1000.0, "sequence": seq}
