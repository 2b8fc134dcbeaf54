"""The cast-direction advisor against planning the 26 grid directions one by
one, on the public models and the built-in examples, with one material and
with a second one brushed on the top 30 %: advisor time (2 processes, bound
pruning), the same with 1 process and without pruning, the one-by-one time,
and both best cast counts (the advisor must never have more).

    .venv/bin/python tests/benchmarks/bench_orient.py            # every model
    .venv/bin/python tests/benchmarks/bench_orient.py bunny      # one (name or file stem)
"""

import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from StackMold.core import orient, pipeline, examples  # noqa: E402
from StackMold.core import brushes as selectors  # noqa: E402
from StackMold.core.errors import StackMoldError  # noqa: E402
from StackMold.core.pipeline import Brush, Options, PartSpec  # noqa: E402

MODELS = ROOT / "tests" / "data" / "models"
SCALES = {"bunny": 1000.0, "suzanne": 40.0, "busted": 1.0}   # to about 100 mm (meshes carry no units)


def cases(only):
    for f in sorted(MODELS.glob("*")) if MODELS.is_dir() else []:
        if f.suffix.lower() not in (".stl", ".ply", ".step") or f.stem == "soup":
            continue
        yield f.stem, [PartSpec(str(f), "resin_black", f.stem)], Options(repair=True, scale=SCALES.get(f.stem, 1.0))
    for name in examples.NAMES:
        ex = examples.get(name)
        yield name, list(ex.parts), ex.options


def one_by_one(models, brushes, opts):
    best, t0 = None, time.perf_counter()
    for g in orient.grid_directions():
        o = opts.with_(direction=tuple(float(x) for x in g), rotation=None, time_limit=min(opts.time_limit, 2.0))
        try:
            p = pipeline.plan(pipeline.make_instance(models, brushes, options=o).instance, o)
        except StackMoldError:
            continue
        c = p.summary["casts"]
        best = c if best is None else min(best, c)
    return best, time.perf_counter() - t0


def main(argv):
    only = set(argv)
    print(f"{'model':16} {'mats':>4} {'cands':>5} {'advisor s':>9} {'1 proc s':>8} {'no prune s':>10} "
          f"{'pruned':>6} {'grid 1-by-1 s':>13} {'advisor casts':>13} {'grid best':>9}  best direction")
    for name, parts, opts in cases(only):
        if only and name not in only:
            continue
        try:
            models = pipeline.load_parts(parts, opts)
        except StackMoldError as exc:
            print(f"{name:16} cannot load: {exc}")
            continue
        for mats, brushes in ((1, []), (2, [Brush(0, selectors.parse("top:30"), "silicone_red", 2.0)])):
            try:
                adv = orient.advise(models, brushes, options=opts, jobs=2)
                one = orient.advise(models, brushes, options=opts, jobs=1)
                full = orient.advise(models, brushes, options=opts, jobs=2, prune=False)
            except StackMoldError as exc:
                print(f"{name:16} {mats:>4} no mold: {exc}")
                continue
            grid_best, grid_s = one_by_one(models, orient.resolve_brushes(models, brushes), opts)
            b = adv.best
            d = ",".join(f"{x:+.2f}" for x in b.direction)
            print(f"{name:16} {mats:>4} {len(adv.evaluations):>5} {adv.seconds:>9.2f} {one.seconds:>8.2f} "
                  f"{full.seconds:>10.2f} {adv.pruned:>6} {grid_s:>13.2f} {b.casts:>13} {grid_best!s:>9}  {d}"
                  f"{'' if full.best.casts == b.casts else '  (exhaustive: %d)' % full.best.casts}",
                  flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
