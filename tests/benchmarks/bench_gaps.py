"""How far from optimal the planner's plans are on realistic instances
(tests/benchmarks/gap_instances.py): per instance and time limit, casts,
lower bound, gap (casts - bound), proven, time to the best plan
(summary best_found_ms), verified, and the machine's load average.

    .venv/bin/python tests/benchmarks/bench_gaps.py [--limits 1,10,60] [--only knot,bunny-cap]
        [--save FILE.json] [--compare FILE.json]

--save writes the rows as JSON; --compare adds the saved casts/bound/gap of
another run (e.g. an older version of the planner) per limit and sums the
gaps of both. Asserts nothing.
"""

import argparse
import json
import os
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parents[1]))

import gap_instances  # noqa: E402
from StackMold.core import planner, verify  # noqa: E402


def run(inst, limit):
    t0 = time.perf_counter()
    p = planner.plan(inst, time_limit=limit)
    wall = time.perf_counter() - t0
    s = p.summary
    best_ms = s.get("best_found_ms")
    return {"casts": s["casts"], "bound": s["lower_bound_casts"], "gap": s["casts"] - s["lower_bound_casts"],
            "proven": bool(s.get("proven", s["optimal"])), "best_s": None if best_ms is None else best_ms / 1000.0,
            "wall_s": round(wall, 2), "verified": bool(verify.verify(p).ok)}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--limits", default="1,10,60")
    ap.add_argument("--only", default="", help="comma-separated case names or prefixes")
    ap.add_argument("--save")
    ap.add_argument("--compare")
    a = ap.parse_args(argv)
    limits = [float(x) for x in a.limits.split(",") if x]
    names = list(gap_instances.CASES)
    if a.only:
        pre = [x for x in a.only.split(",") if x]
        names = [n for n in names if any(n == p or n.startswith(p + "-") or n == p for p in pre)]
    old = json.loads(Path(a.compare).read_text()) if a.compare else {}
    rows = {}
    sums = {L: [0, 0] for L in limits}
    head = ("| instance | layers | elements | materials | limit | casts | bound | gap | proven | best at | verified "
            "| load |")
    if old:
        head += " before: casts | bound | gap |"
    print(head)
    print("|" + "---|" * (head.count("|") - 1))
    for name, inst in gap_instances.instances(names):
        n = sum(len(l.elements) for l in inst.layers)
        for L in limits:
            r = run(inst, L)
            # the 1-minute load average after the run: the machine may be shared
            r.update(layers=len(inst.layers), elements=n, materials=len(inst.used_materials()),
                     load=round(os.getloadavg()[0], 1))
            rows.setdefault(name, {})[f"{L:g}"] = r
            best = "-" if r["best_s"] is None else f"{r['best_s']:.2f} s"
            line = (f"| {name} | {r['layers']} | {n} | {r['materials']} | {L:g} s | {r['casts']} | {r['bound']} "
                    f"| {r['gap']} | {'yes' if r['proven'] else 'no'} | {best} | {'yes' if r['verified'] else 'NO'} "
                    f"| {r['load']:.1f} |")
            sums[L][0] += r["gap"]
            o = old.get(name, {}).get(f"{L:g}")
            if old:
                if o:
                    line += f" {o['casts']} | {o['bound']} | {o['gap']} |"
                    sums[L][1] += o["gap"]
                else:
                    line += " - | - | - |"
            print(line, flush=True)
    for L in limits:
        s = f"sum of gaps at {L:g} s: {sums[L][0]}"
        if old:
            s += f" (before: {sums[L][1]})"
        print(s)
    if a.save:
        Path(a.save).write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
