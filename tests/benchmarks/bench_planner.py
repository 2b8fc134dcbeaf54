"""Planner benchmark: the worked examples, the built-in 3D examples (when
StackMold.core.examples is there), a scale series of random layered
instances, and the published method's depth-first search side by side.

    .venv/bin/python tests/benchmarks/bench_planner.py [--quick] [--time-limit S]

Prints tables; asserts nothing about time.
"""

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..")))

from StackMold.core import instances, planner, method_dfs, random_instances  # noqa: E402

try:
    from StackMold.core import verify as _verify
except ImportError:          # the verifier is optional here
    _verify = None


def n_elements(inst):
    return sum(len(l.elements) for l in inst.layers)


def run(name, inst, time_limit, dfs_limit):
    t = time.perf_counter()
    p = planner.plan(inst, time_limit=time_limit)
    ms = (time.perf_counter() - t) * 1000.0
    s = p.summary
    ok = "-"
    if _verify is not None:
        ok = "ok" if _verify.verify(p).ok else "INVALID"
    row = {
        "case": name, "layers": len(inst.layers), "elements": n_elements(inst),
        "materials": len(inst.used_materials()), "ms": ms, "states": s["states_explored"],
        "casts": s["casts"], "cures": s["cures"], "lb": s["lower_bound_casts"],
        "proven": "yes" if s["optimal"] else "no", "fallback": "yes" if s["fallback"] else "no",
        "valid": ok, "dfs_casts": "", "dfs_ms": "", "ratio": "",
    }
    if dfs_limit > 0:
        r = method_dfs.search(inst, time_limit=dfs_limit)
        row["dfs_casts"] = (str(r["casts"]) if r["casts"] is not None else "none") + ("" if r["finished"] else "*")
        row["dfs_ms"] = f"{r['ms']:.0f}"
        if r["casts"]:
            row["ratio"] = f"{s['casts'] / r['casts']:.2f}"
    return row


COLS = [("case", 22, "s"), ("layers", 6, "d"), ("elements", 8, "d"), ("materials", 9, "d"),
        ("ms", 9, ".1f"), ("states", 8, "d"), ("casts", 5, "d"), ("cures", 5, "d"), ("lb", 4, "d"),
        ("proven", 6, "s"), ("fallback", 8, "s"), ("valid", 7, "s"),
        ("dfs_casts", 9, "s"), ("dfs_ms", 7, "s"), ("ratio", 5, "s")]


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


if __name__ == "__main__":
    main()
