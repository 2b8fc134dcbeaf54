"""How long the plan verifier takes: a 40-layer, 150-element tower of two
materials with wavy shared boundaries and its valid two-cast plan, plus the
worked examples and, when the planner is there, its plans for them and for
two random 40-layer instances of about 150 elements.

    .venv/bin/python tests/benchmarks/bench_verify.py
"""

import math
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from shapely.geometry import Polygon, box  # noqa: E402

from StackMold.core import instances  # noqa: E402
from StackMold.core.materials import DEFAULT  # noqa: E402
from StackMold.core.model import Instance, Layer, Element, Plan  # noqa: E402
from StackMold.core.verify import verify  # noqa: E402

A, B = instances.A, instances.B


def wavy_tower(n_layers=40, short=10, width=12.0, depth=30.0, wiggle=1.5, points=60):
    """Columns A | B | A | B side by side, the same in every layer, split by
    wavy boundaries (so each element has ~2*points vertices). The last B
    column starts at layer `short`, standing on sheet short-1: 40 layers,
    150 elements by default."""
    cols = 4
    ys = [depth * i / (points - 1) for i in range(points)]

    def seam(c):
        if c in (0, cols):
            return [(c * width, y) for y in ys]
        return [(c * width + wiggle * math.sin(2 * math.pi * y / depth * (c + 1)), y) for y in ys]

    shapes = [Polygon(seam(c + 1) + seam(c)[::-1]) for c in range(cols)]
    layers, n = [], 0
    for k in range(n_layers):
        els = []
        for c in range(cols if k >= short else cols - 1):
            els.append(Element(f"e{n}", k, A if c % 2 == 0 else B, shapes[c]))
            n += 1
        layers.append(Layer(k, 3.0 * k, 3.0 * (k + 1), els))
    outline = box(-10, -10, cols * width + 10, depth + 10)
    return Instance(3.0, outline, {A: DEFAULT[A], B: DEFAULT[B]}, layers)


def two_cast_plan(inst):
    """Every sheet placed; B propped bottom-up; A in one batch; B props out
    top-down; B in one batch."""
    n = len(inst.layers)
    b = [e.id for e in inst.elements() if e.material == B]
    a = [e.id for e in inst.elements() if e.material == A]
    steps = [{"op": "add_sheets", "to": n}]
    steps += [{"op": "insert_prop", "element": e} for e in b]
    steps += [{"op": "cast", "material": A, "elements": a}, {"op": "cure"}]
    steps += [{"op": "remove_prop", "element": e} for e in reversed(b)]
    steps += [{"op": "cast", "material": B, "elements": b}, {"op": "cure"}, {"op": "demold"}]
    return Plan(inst, steps)


def timed(plan, repeat=5):
    times, res = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        res = verify(plan)
        times.append((time.perf_counter() - t0) * 1000)
    return res, times


def row(name, plan, repeat=5):
    res, times = timed(plan, repeat)
    inst = plan.instance
    n_el = sum(1 for _ in inst.elements())
    print(f"| {name} | {len(inst.layers)} | {n_el} | {len(plan.steps)} | {'valid' if res.ok else 'INVALID'} "
          f"| {min(times):.1f} | {statistics.median(times):.1f} |")
    if not res.ok:
        print(f"|   {res.describe()} |")


def main():
    print("## verify: whole-plan simulation (fresh geometry cache each run)\n")
    print("| case | layers | elements | steps | result | min ms | median ms |")
    print("|---|---|---|---|---|---|---|")
    row("four-layer-ab, 3-cast optimum", _four_optimum(), 20)
    tower = wavy_tower()
    row("wavy tower 40 x 150, two casts", two_cast_plan(tower))
    bad = two_cast_plan(wavy_tower())
    bad.steps.insert(len(bad.steps) - 1, {"op": "remove_sheets", "to": 0})
    row("same, lifting every sheet at the end", bad)
    try:
        from StackMold.core import planner
    except ImportError:
        planner = None
    if planner is not None:
        for name, make in sorted(instances.LAYERED_EXAMPLES.items()):
            try:
                plan = planner.plan(make(), time_limit=20.0)
            except Exception as exc:    # the planner may still be in the works
                print(f"| {name} (planner) | - | - | - | planner failed: {type(exc).__name__}: {exc} | - | - |")
                continue
            row(f"{name} (planner's plan)", plan, 10)
        try:
            from StackMold.core import random_instances
            for seed in (1, 2):
                inst = random_instances.sized(seed, 40, 3, 4)
                row(f"random sized({seed}, 40 layers, 3 materials) (planner's plan, 5 s)",
                    planner.plan(inst, time_limit=5.0))
        except ImportError:
            pass


def _four_optimum():
    A_, B_ = A, B
    s = [{"op": "add_sheets", "to": 1}, {"op": "cast", "material": A_, "elements": ["e0"]}, {"op": "cure"},
         {"op": "add_sheets", "to": 3}, {"op": "insert_prop", "element": "e1"},
         {"op": "insert_prop", "element": "e3"}, {"op": "cast", "material": B_, "elements": ["e2", "e4"]},
         {"op": "cure"}, {"op": "remove_prop", "element": "e3"}, {"op": "remove_prop", "element": "e1"},
         {"op": "add_sheets", "to": 4}, {"op": "cast", "material": A_, "elements": ["e1", "e3", "e5"]},
         {"op": "cure"}, {"op": "demold"}]
    return Plan(instances.four_layer_ab(), s)


if __name__ == "__main__":
    main()
