"""How tight the planner's lower bound is, against the brute-force
reference (tests/core/exhaustive.py) on random tiny instances:

    .venv/bin/python tests/benchmarks/bench_bound.py [--count N] [--seed S]

Prints how many instances had the bound equal to the optimum, how many
times the planner's cast count differed from the optimum (should be 0) and
how many times the bound exceeded it (should be 0: the bound would be
wrong). Asserts nothing.
"""

import argparse
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.abspath(os.path.join(HERE, "..", "..")))
sys.path.insert(0, os.path.abspath(os.path.join(HERE, "..", "core")))

from StackMold.core import planner, random_instances  # noqa: E402
from StackMold.core.relations import Relations  # noqa: E402
import exhaustive  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--count", type=int, default=400)
    ap.add_argument("--seed", type=int, default=5000)
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    seed, checked, tight, over, wrong = 0, 0, 0, [], []
    while checked < a.count:
        s = a.seed + seed
        inst = random_instances.random_instance(seed=s, layers=2 + seed % 4, grid=(1 + seed % 3, 2 + (seed // 3) % 2),
                                                materials=2 + seed % 3, fill=0.8)
        seed += 1
        n = sum(len(l.elements) for l in inst.layers)
        if not 3 <= n <= 9:
            continue
        opt = exhaustive.min_casts(inst)
        lb = planner.Search(Relations(inst), float("inf")).lower_bound(0)
        casts = planner.plan(inst, time_limit=5.0).summary["casts"]
        checked += 1
        tight += lb == opt
        if lb > opt:
            over.append(s)
        if casts != opt:
            wrong.append(s)
    print(f"{checked} random instances of 3-9 elements (seeds from {a.seed}), {time.perf_counter() - t0:.0f} s")
    print(f"- bound equal to the optimum: {tight} ({100.0 * tight / checked:.1f}%)")
    print(f"- bound above the optimum: {len(over)}" + (f" (seeds {over[:10]})" if over else ""))
    print(f"- planner's casts not the optimum: {len(wrong)}" + (f" (seeds {wrong[:10]})" if wrong else ""))


if __name__ == "__main__":
    main()
