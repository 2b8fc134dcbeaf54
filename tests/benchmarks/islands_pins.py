"""Loose island pieces standing in a liquid denser than the sheet
(castability.md rule 5), per cast, and the pins the planner adds:

    PYTHONPATH=/usr/lib/freecad-python3/lib .venv/bin/python tests/benchmarks/islands_pins.py [NAME...]

NAME: a built-in example (figurine, headset, turtle, vase), featuretype100
(the public featuretype.STEP at 100 mm, 2 mm sheets) or a path to a model
file (sliced at 3 mm in resin_black). "floating" counts the pieces
that no sheet above and no pin holds (what a plan without pins leaves).
"""

import os
import sys
import time

from StackMold.core import examples, occupants, pipeline, verify


def featuretype100():
    """featuretype.STEP scaled to 100 mm, cast along its longest side, 2 mm
    sheets (as in bench_freecad_recompute, without the brush)."""
    from OCP.gp import gp_Trsf, gp_Pnt
    from OCP.BRepBuilderAPI import BRepBuilderAPI_Transform
    from StackMold.core.occ import shapes, solids as S
    shape = shapes.read_shape("/work/shared/models/featuretype.STEP")
    b = S.bbox(shape)
    size = [b[3] - b[0], b[4] - b[1], b[5] - b[2]]
    tr = gp_Trsf()
    tr.SetScale(gp_Pnt(0, 0, 0), 100.0 / max(size))
    shape = BRepBuilderAPI_Transform(shape, tr, True).Shape()
    axis = [(1, 0, 0), (0, 1, 0), (0, 0, 1)][size.index(max(size))]
    opts = pipeline.Options(sheet_thickness=2.0, direction=axis).checked()
    models = pipeline.load_parts([pipeline.PartSpec(shape, "resin_white", "featuretype")], opts)
    return pipeline.make_instance(models, [], [], opts), opts


def layered(name):
    if name == "featuretype100":
        return featuretype100()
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
