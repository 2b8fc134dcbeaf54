"""Recompute time of the FreeCAD mold document (headless): the figurine
planned at 3 mm, then the sheet thickness changed and recomputed.

    .venv/bin/python tests/benchmarks/bench_freecad_recompute.py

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
sys.path.append("/usr/lib/freecad-python3/lib")

import FreeCAD  # noqa: E402

from StackMold.app import make, children  # noqa: E402


def row(label, planner, wall):
    res = planner.Proxy.result()
    t = res.timings if res is not None else {}
    n = sum(1 for o in planner.InList if children.is_mold_child(o))
    split = " ".join(f"{k}={v:.2f}" for k, v in t.items())
    print(f"{label:<28} {wall:6.2f} s   sheets={planner.SheetCount:3d} casts={planner.CastCount:3d} "
          f"children={n:4d}   {split}")


def main():
    name = sys.argv[1] if len(sys.argv) > 1 else "figurine"
    doc = FreeCAD.newDocument("Bench")
    t = time.perf_counter()
    planner = make.make_example_mold(doc, name)
    print(f"{name}: parts into the document in {time.perf_counter() - t:.2f} s")
    for label, change in (("first recompute (3 mm)", None),
                          ("thickness 3 -> 2 mm", ("SheetThickness", 2.0)),
                          ("thickness 2 -> 3 mm", ("SheetThickness", 3.0)),
                          ("thickness 3 -> 4 mm", ("SheetThickness", 4.0)),
                          ("kerf only (no re-slice)", ("Kerf", 0.15)),
                          ("thickness 4 -> 3 mm", ("SheetThickness", 3.0))):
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
