"""Loose island pieces standing in a liquid denser than the sheet
(castability.md rule 5), per cast, and the pins the planner adds:

    PYTHONPATH=/usr/lib/freecad-python3/lib .venv/bin/python tests/benchmarks/islands_pins.py [NAME...]

NAME: a built-in example (figurine, headset, turtle, vase) or a path to a
model file (sliced at 3 mm in resin_black). "floating" counts the pieces
that no sheet above and no pin holds (what a plan without pins leaves).
"""

import os
import sys
import time

from StackMold.core import examples, occupants, pipeline, verify


def layered(name):
    if name in examples.NAMES:
        return examples.layered(name), examples.get(name).options
    opts = pipeline.Options(sheet_thickness=3.0).checked()
    models = pipeline.load_parts([pipeline.PartSpec(name, "resin_black", os.path.basename(name))], opts)
    return pipeline.make_instance(models, [], [], opts), opts


def main(names):
    for name in names:
        lay, opts = layered(name)
        t0 = time.perf_counter()
        plan = pipeline.plan(lay.instance, opts)
        dt = time.perf_counter() - t0
        inst = plan.instance
        pins = inst.extra.get("pins") or []
        sim = verify.Simulator(inst)
        rows = []
        for i, s in enumerate(plan.steps):
            if s["op"] == "cast":
                m = inst.materials.get(s["material"])
                listed = [sim.g.index[e] for e in s["elements"]]
                dense = m is not None and m.density_g_per_ml > occupants.THRESHOLDS["sheet_density"]
                loose = occupants.floating_islands(sim.g, sim.H, listed, []) if dense else []
                rows.append(f"{s['material']} {s.get('volume_ml', 0):.1f} ml: {len(loose)} floating")
            sim.apply(s, i)
        plan.summary["rules"] = "mold-model/2"
        res = verify.verify(plan)
        bars = sum(1 for p in pins if p.get("anchor") == "bar")
        print(f"{os.path.basename(name)}: {plan.summary['casts']} casts, {len(pins)} pins ({bars} on hold-down bars), "
              f"planned in {dt:.2f} s; casts: {'; '.join(rows)}")
        print(f"  rule 5 with the pins: {'ok' if res.ok else res.describe()}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:] or list(examples.NAMES)))
