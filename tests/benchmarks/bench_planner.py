"""Planner benchmark: the worked examples, the built-in 3D examples (when
StackMold.core.examples is there), a scale series of random layered
instances, and the published method's depth-first search side by side.

    .venv/bin/python tests/benchmarks/bench_planner.py [--quick] [--time-limit S]

Prints tables; asserts nothing about time. Columns beyond the planner's
own: the method DFS's casts (* = did not finish) and time, the cast ratio
planner/DFS, rel_ms (building the rule relations, which both searches do
first), speedup (DFS ms / planner ms) and ceiling (DFS ms / rel_ms: the
most any planner built on those relations could gain over that DFS run).
"""

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..")))

from StackMold.core import instances, planner, method_dfs, random_instances  # noqa: E402
from StackMold.core.relations import Relations  # noqa: E402

try:
    from StackMold.core import verify as _verify
except ImportError:          # the verifier is optional here
    _verify = None


def n_elements(inst):
    return sum(len(l.elements) for l in inst.layers)


def best_of(fn, budget=0.3, most=5):
    """(result, fastest ms) of up to `most` runs while they take < budget s:
    the few-millisecond cases are otherwise mostly noise."""
    times, out = [], None
    while len(times) < most:
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
        if sum(times) > budget:
            break
    return out, min(times) * 1000.0


def run(name, inst, time_limit, dfs_limit):
    p, ms = best_of(lambda: planner.plan(inst, time_limit=time_limit))
    s = p.summary
    ok = "-"
    if _verify is not None:
        ok = "ok" if _verify.verify(p).ok else "INVALID"
    row = {
        "case": name, "layers": len(inst.layers), "elements": n_elements(inst),
        "materials": len(inst.used_materials()), "ms": ms, "states": s["states_explored"],
        "casts": s["casts"], "cures": s["cures"], "lb": s["lower_bound_casts"],
        "proven": "yes" if s["optimal"] else "no", "fallback": "yes" if s["fallback"] else "no",
        "valid": ok, "dfs_casts": "", "dfs_ms": "", "ratio": "", "rel_ms": "", "speedup": "", "ceiling": "",
    }
    if dfs_limit > 0:
        r = method_dfs.search(inst, time_limit=dfs_limit)
        for _ in range(4 if r["finished"] and r["ms"] < 100 else 0):
            again = method_dfs.search(inst, time_limit=dfs_limit)
            r["ms"] = min(r["ms"], again["ms"])
        row["dfs_casts"] = (str(r["casts"]) if r["casts"] is not None else "none") + ("" if r["finished"] else "*")
        row["dfs_ms"] = f"{r['ms']:.0f}" if r["ms"] >= 10 else f"{r['ms']:.1f}"
        if r["casts"]:
            row["ratio"] = f"{s['casts'] / r['casts']:.2f}"
        # both searches first build the same rule relations; the DFS can be
        # no more than dfs_ms / rel_ms times slower than any planner
        _, rel_ms = best_of(lambda: Relations(inst))
        row["rel_ms"] = f"{rel_ms:.1f}"
        row["speedup"] = ("" if r["finished"] else ">") + f"{r['ms'] / ms:.1f}"   # > : the DFS gave up
        c = r["ms"] / rel_ms
        row["ceiling"] = f"{c:.1f}" if c < 20 else f"{c:.0f}"
        row["_finished"] = r["finished"]
        row["_dfs_ms"] = r["ms"]
        row["_dfs_casts"] = r["casts"]
    return row


COLS = [("case", 22, "s"), ("layers", 6, "d"), ("elements", 8, "d"), ("materials", 9, "d"),
        ("ms", 9, ".1f"), ("states", 8, "d"), ("casts", 5, "d"), ("cures", 5, "d"), ("lb", 4, "d"),
        ("proven", 6, "s"), ("fallback", 8, "s"), ("valid", 7, "s"),
        ("dfs_casts", 9, "s"), ("dfs_ms", 7, "s"), ("ratio", 5, "s"), ("rel_ms", 6, "s"),
        ("speedup", 7, "s"), ("ceiling", 7, "s")]


def table(rows, title):
    print(f"\n## {title}\n")
    print(" ".join(f"{c:>{w}}" for c, w, _ in COLS))
    for r in rows:
        print(" ".join(f"{format(r[c], f):>{w}}" for c, w, f in COLS))
    sys.stdout.flush()


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="fewer and smaller cases")
    ap.add_argument("--time-limit", type=float, default=10.0)
    ap.add_argument("--dfs-limit", type=float, default=5.0, help="time for the method's DFS (0 = off)")
    a = ap.parse_args(argv)

    print("planner: time limit %.1f s; method DFS: %.1f s (* = did not finish)" % (a.time_limit, a.dfs_limit))
    rows = [run(name, f(), a.time_limit, a.dfs_limit) for name, f in sorted(instances.LAYERED_EXAMPLES.items())]
    table(rows, "worked examples")
    every = list(rows)

    try:
        from StackMold.core import examples
    except ImportError:
        examples = None
    if examples is not None and hasattr(examples, "layered"):
        rows = []
        for name in examples.NAMES:
            try:
                inst = examples.layered(name).instance
            except Exception as exc:   # a broken example should not hide the others
                print(f"example {name}: {type(exc).__name__}: {exc}")
                continue
            rows.append(run(name, inst, a.time_limit, a.dfs_limit))
        table(rows, "built-in 3D examples")
        every += rows

    series = [(10, 2), (15, 3), (20, 2), (25, 3), (40, 4), (50, 4), (100, 4), (100, 6), (150, 5), (200, 6)]
    if a.quick:
        series = [(10, 2), (25, 3), (100, 4)]
    rows = []
    for layers, mats in series:
        inst = random_instances.sized(layers * 7 + mats, layers, mats, elements_per_layer=4)
        limit = 1.0 if layers >= 100 else a.time_limit
        dfs = a.dfs_limit if layers <= 50 else 0.0
        rows.append(run(f"random {layers}x{mats}", inst, limit, dfs))
    table(rows, "scale series (random layered instances, ~4 elements per layer; 1 s limit from 100 layers)")
    every += rows

    if not a.quick and a.dfs_limit > 0:
        # small instances, where the method's DFS often finishes
        rows = []
        for layers in (4, 5, 6, 7, 8):
            for mats in (2, 3):
                for seed in range(4):
                    inst = random_instances.sized(seed * 101 + layers * 7 + mats, layers, mats, elements_per_layer=4)
                    rows.append(run(f"small {layers}x{mats} #{seed}", inst, a.time_limit, a.dfs_limit))
        table(rows, "small random instances (~4 elements per layer)")
        every += rows
    summary(every)


def summary(rows):
    """The planner against the method's DFS wherever the DFS finished."""
    done = [r for r in rows if r.get("_finished") and r.get("_dfs_casts") is not None]
    if not done:
        return
    fast = [r for r in done if r["_dfs_ms"] >= 10 * r["ms"]]
    more = [r["case"] for r in done if r["casts"] > r["_dfs_casts"]]
    fewer = sum(1 for r in done if r["casts"] < r["_dfs_casts"])
    slow = [r for r in done if r not in fast]
    print(f"\n## planner vs the method's DFS where the DFS finished ({len(done)} cases)\n")
    print(f"- at least 10x faster: {len(fast)} of {len(done)}")
    if slow:
        print(f"- under 10x: {len(slow)}, the DFS taking {min(r['_dfs_ms'] for r in slow):.1f}-"
              f"{max(r['_dfs_ms'] for r in slow):.1f} ms there; "
              f"{sum(1 for r in slow if float(r['ceiling']) < 10)} of them have a ceiling under 10 "
              "(the DFS's whole run is less than 10 times the rule relations both build first)")
    if fast:
        print(f"- the fastest DFS run among the 10x cases: {min(r['_dfs_ms'] for r in fast):.1f} ms")
    print(f"- more casts than the DFS: {', '.join(more) if more else 'never'}; fewer: {fewer} cases "
          "(the method casts one connected group cut at one layer at a time)")


if __name__ == "__main__":
    main()
