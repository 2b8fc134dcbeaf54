"""How long a cancel can wait: the longest time between two progress
reports (the points where a stop is seen) in each stage of a build of the
built-in examples: loading, slicing, elements, planning, parts, the solids
the FreeCAD document shows (one per part), and the export.

    .venv/bin/python tests/benchmarks/bench_progress_gaps.py [--example NAME] [--thickness MM]

A gap is charged to the stage of the report that ends it; "start" is the
time from the stage's start to its first report.
"""

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from StackMold.core import examples, pipeline  # noqa: E402
from StackMold.core.progress import Progress  # noqa: E402


class Gaps(Progress):
    def __init__(self):
        self.name = ""
        self.last = time.perf_counter()
        self.worst = {}      # stage -> (seconds, reports)

    def stage(self, name, total=None):
        self.name = name
        self.worst.setdefault(name, [0.0, 0])

    def report(self, done, message=""):
        now = time.perf_counter()
        w = self.worst.setdefault(self.name, [0.0, 0])
        w[0] = max(w[0], now - self.last)
        w[1] += 1
        self.last = now
        return True


def run(name, thickness):
    ex = examples.get(name)
    opts = ex.options
    if thickness:
        from dataclasses import replace
        opts = replace(opts, sheet_thickness=thickness)
    opts = opts.checked()
    g = Gaps()
    t0 = time.perf_counter()
    models = pipeline.load_parts(ex.parts, opts, g)
    layered = pipeline.make_instance(models, ex.brushes, ex.components, opts, g)
    plan = pipeline.plan(layered.instance, opts, g)
    mold = pipeline.make_parts(plan, layered, opts, g)
    g.stage("shapes", total=len(mold.parts))        # as the FreeCAD document builds them (app/planner_object.compute)
    for i, p in enumerate(mold.parts):
        mold.brep(p)
        g.report(i + 1)
    with tempfile.TemporaryDirectory() as d:
        pipeline.write_outputs(mold, plan, opts, str(Path(d) / "out"), g, step=False)
    total = time.perf_counter() - t0
    print(f"{name} at {opts.sheet_thickness:g} mm: {len(layered.instance.layers)} layers, {len(mold.parts)} parts, "
          f"{total:.1f} s in all")
    for stage, (worst, n) in g.worst.items():
        print(f"  {stage:10s} longest gap {worst:6.2f} s over {n} reports")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--example", action="append")
    ap.add_argument("--thickness", type=float)
    a = ap.parse_args()
    for name in a.example or ["figurine", "headset"]:
        run(name, a.thickness)


if __name__ == "__main__":
    main()
