"""Recompute time of the FreeCAD mold document (headless): the figurine
planned at 3 mm, then the sheet thickness changed and recomputed.

    .venv/bin/python tests/benchmarks/bench_freecad_recompute.py [figurine|headset|turtle|vase|featuretype]

Prints the wall time of each doc.recompute() with the planner's own stage
split (inputs = BREP text of the source parts; slice; plan; verify; parts =
mold solids; brep = their BREP text; children = document objects and
shapes) and the number of children. Target: < 3 s after a thickness change.
"""

import os
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, ROOT)
sys.path.insert(0, os.path.join(ROOT, "tests"))
import freecad_env  # noqa: E402

sys.path.append(freecad_env.probe()["lib"])

import FreeCAD  # noqa: E402

from StackMold.app import make, children  # noqa: E402


def row(label, planner, wall):
    res = planner.Proxy.result()
    t = res.timings if res is not None else {}
    n = sum(1 for o in planner.InList if children.is_mold_child(o))
    split = " ".join(f"{k}={v:.2f}" for k, v in t.items())
    print(f"{label:<28} {wall:6.2f} s   sheets={planner.SheetCount:3d} casts={planner.CastCount:3d} "
          f"children={n:4d}   {split}")


MODELS = os.path.join(ROOT, "tests", "data", "models")


def real_model_mold(doc):
    """featuretype.STEP scaled to 100 mm with the faces near one end brushed
    in a second material: a real exact model, 50 sheets at 2 mm."""
    import Part
    from StackMold.core import brushes
    from StackMold.core.occ import shapes
    path = os.path.join(MODELS, "featuretype.STEP")
    shape = Part.read(path)   # scale() keeps planes and cylinders exact (transformGeometry would not)
    bb = shape.BoundBox
    k = 100.0 / max(bb.XLength, bb.YLength, bb.ZLength)
    obj = doc.addObject("Part::Feature", "FeatureType")
    obj.Shape = shape.scale(k)
    # cast along the part's longest side: 100 mm tall, 50 sheets of 2 mm
    bb = obj.Shape.BoundBox
    axis = max((bb.XLength, (1, 0, 0)), (bb.YLength, (0, 1, 0)), (bb.ZLength, (0, 0, 1)))[1]
    planner = make.make_mold(doc, [(obj, "resin_white")], SheetThickness=2.0,
                             CastDirection=FreeCAD.Vector(*axis))
    def height(f):
        return f.CenterOfMass.dot(FreeCAD.Vector(*axis))
    top = max(height(f) for f in obj.Shape.Faces)
    faces = [f"Face{i + 1}" for i, f in enumerate(obj.Shape.Faces) if height(f) > top - 15]
    make.brush(planner, obj, faces, "silicone_red", depth=3.0)
    return planner


def main():
    name = sys.argv[1] if len(sys.argv) > 1 else "figurine"
    doc = FreeCAD.newDocument("Bench")
    t = time.perf_counter()
    if name == "featuretype":
        planner = real_model_mold(doc)
        t0 = 2.0
    else:
        planner = make.make_example_mold(doc, name)
        t0 = 3.0
    print(f"{name}: parts into the document in {time.perf_counter() - t:.2f} s")
    for label, change in ((f"first recompute ({t0:g} mm)", None),
                          (f"thickness {t0:g} -> 2.5 mm", ("SheetThickness", 2.5)),
                          (f"thickness 2.5 -> {t0:g} mm", ("SheetThickness", t0)),
                          ("kerf only (no re-slice)", ("Kerf", 0.15))):
        if change:
            setattr(planner, *change)
        t = time.perf_counter()
        doc.recompute()
        row(label, planner, time.perf_counter() - t)
        if planner.Status.startswith("Planning failed"):
            print("   ", planner.Status)
    FreeCAD.closeDocument(doc.Name)


if __name__ == "__main__":
    main()
