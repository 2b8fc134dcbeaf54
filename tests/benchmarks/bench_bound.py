"""How tight the lower bounds on the cast count are, against the
brute-force reference (tests/core/exhaustive.py) on random tiny instances,
and what each costs on the realistic instances of the gap benchmark:

    .venv/bin/python tests/benchmarks/bench_bound.py [--count N] [--seed S] [--hard]
    .venv/bin/python tests/benchmarks/bench_bound.py --gaps [--time 1.0] [--only knot,bunny-three]

Tiny instances: per bound (the search's own, core/bounds.py's chain,
window, combined and slot-model bounds and root_bound), how many equal the
optimum and how many exceed it (should be 0: the bound would be wrong),
and how many times the planner's cast count differed from the optimum
(should be 0). --hard draws taller, sparser instances (more overhangs).
--gaps: per realistic instance the bounds and the time they take, next to
the casts saved in tests/benchmarks/gap_baseline_10s.json. Asserts nothing.
"""

import argparse
import json
import os
import random
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.abspath(os.path.join(HERE, "..", "..")))
sys.path.insert(0, os.path.abspath(os.path.join(HERE, "..", "core")))
sys.path.insert(0, HERE)

from StackMold.core import bounds, planner, random_instances  # noqa: E402
from StackMold.core.relations import Relations  # noqa: E402

NAMES = ("search", "chain", "window", "combined", "slot model", "root")


def _all_bounds(rel, opt):
    st = bounds.Structure(rel)
    return {"search": planner.Search(rel, float("inf")).lower_bound(0),
            "chain": bounds.chain_bound(rel, st)[0],
            "window": bounds.window_bound(rel, st)[0],
            "combined": bounds.combined_bound(rel, st),
            "slot model": bounds.mip_bound(rel, opt + 2, 5.0, st)[0],
            "root": bounds.root_bound(rel, planner.Search(rel, float("inf")).lower_bound(0), 5.0)[0]}


def tiny(a):
    import exhaustive
    t0 = time.perf_counter()
    seed, checked, wrong = 0, 0, []
    tight = {k: 0 for k in NAMES}
    over = {k: [] for k in NAMES}
    while checked < a.count:
        s = a.seed + seed
        seed += 1
        if a.hard:
            r = random.Random(s - 1)
            inst = random_instances.random_instance(
                seed=s, layers=r.randint(3, 7), grid=(r.randint(1, 3), r.randint(2, 3)),
                materials=r.randint(2, 3), fill=r.uniform(0.4, 0.9), coherence=r.uniform(0.3, 0.9),
                dissolvable=r.random() < 0.5)
            lo, hi = 4, 10
        else:
            inst = random_instances.random_instance(seed=s, layers=2 + (s - a.seed) % 4,
                                                    grid=(1 + (s - a.seed) % 3, 2 + ((s - a.seed) // 3) % 2),
                                                    materials=2 + (s - a.seed) % 3, fill=0.8)
            lo, hi = 3, 9
        n = sum(len(l.elements) for l in inst.layers)
        if not lo <= n <= hi:
            continue
        try:
            opt = exhaustive.min_casts(inst)
        except RuntimeError:
            continue        # too large for the brute force
        got = _all_bounds(Relations(inst), opt)
        casts = planner.plan(inst, time_limit=5.0).summary["casts"]
        checked += 1
        for k, v in got.items():
            if v is None:
                continue
            tight[k] += v == opt
            if v > opt:
                over[k].append(s)
        if casts != opt:
            wrong.append(s)
    print(f"{checked} random {'tall sparse ' if a.hard else ''}instances of {lo}-{hi} elements "
          f"(seeds from {a.seed}), {time.perf_counter() - t0:.0f} s")
    print("| bound | equal to the optimum | above the optimum |")
    print("|---|---|---|")
    for k in NAMES:
        print(f"| {k} | {tight[k]} ({100.0 * tight[k] / checked:.1f}%) | {len(over[k])}"
              + (f" (seeds {over[k][:10]})" if over[k] else "") + " |")
    print(f"planner's casts not the optimum: {len(wrong)}" + (f" (seeds {wrong[:10]})" if wrong else ""))


def gaps(a):
    import gap_instances
    base = json.load(open(os.path.join(HERE, "gap_baseline_10s.json")))
    names = list(gap_instances.CASES)
    if a.only:
        pre = [x for x in a.only.split(",") if x]
        names = [n for n in names if any(n == p or n.startswith(p + "-") for p in pre)]
    import scipy.optimize  # noqa: F401  (loaded once, as in a long session)
    print(f"| instance | elements | casts at 10 s (today) | search bound | combined | root ({a.time:g} s) "
          f"| combined ms | root ms | slot models |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name, inst in gap_instances.instances(names):
        rel = Relations(inst)
        old = planner.Search(rel, float("inf")).lower_bound(0)
        t = time.perf_counter()
        comb = bounds.combined_bound(rel)
        tc = 1000.0 * (time.perf_counter() - t)
        lb, info = bounds.root_bound(rel, old, a.time, step_limit=max(0.25, 0.6 * a.time))  # as planner.plan: 0.1 T and 0.06 T
        b = base.get(name, {}).get("10", {})
        print(f"| {name} | {rel.n} | {b.get('casts', '-')} | {old} | {comb} | {lb} | {tc:.0f} | {info['ms']:.0f} "
              f"| {' '.join(f'{k}:{s}' for k, s in info.get('slot_model', []))} |", flush=True)


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--count", type=int, default=400)
    ap.add_argument("--seed", type=int, default=5000)
    ap.add_argument("--hard", action="store_true")
    ap.add_argument("--gaps", action="store_true")
    ap.add_argument("--time", type=float, default=1.0)
    ap.add_argument("--only", default="")
    a = ap.parse_args(argv)
    if a.gaps:
        gaps(a)
    else:
        tiny(a)


if __name__ == "__main__":
    main()
