"""The cast-direction advisor against planning the 26 grid directions one by
one, on every public model and built-in example, with one material and
with a second one brushed on the top 30 %.

Per case it prints the advisor's time (2 processes, bound pruning,
screening), the same with 1 process (the pool's speed-up) and without
pruning (the pruning's speed-up), the exhaustive reference (2 processes,
every candidate planned and evaluated fully: no pruning, no screening), the
26 grid directions planned one by one with the ordinary pipeline, both best
cast counts (the advisor must never have more), and whether the advisor's
ranking is the exhaustive one: the same best, and its planned candidates in
the same order.

    .venv/bin/python tests/benchmarks/bench_orient.py              # every model and example
    .venv/bin/python tests/benchmarks/bench_orient.py bunny        # some (names or file stems)
    .venv/bin/python tests/benchmarks/bench_orient.py --target     # the time target only: bunny, 1 material,
                                                                   # the 26 grid directions (then all 32 candidates)

Models smaller than 60 mm are scaled to 100 mm (mesh files carry no units),
as bench_real_models does (the bunny x1000: about 155 mm); each model is cast in its own up direction
(bench_real_models.UP: the bunny is Y-up), which is also a candidate.
"""

import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from StackMold.core import orient, pipeline, examples  # noqa: E402
from StackMold.core import brushes as selectors  # noqa: E402
from StackMold.core.errors import StackMoldError  # noqa: E402
from StackMold.core.pipeline import Brush  # noqa: E402
import bench_real_models as real  # noqa: E402

MODELS = ROOT / "tests" / "data" / "models"
SKIP = {"soup"}                      # a triangle soup: refused on load, nothing to orient
TIME_LIMIT = 2.0                     # s, the planner's per candidate (the advisor's default cap)
TARGET_S = 5.0
SCALES = {"bunny": 1000.0}           # the bunny at about 155 mm, as in the advisor's earlier figures


def cases():
    """(name, [Model], Options, given direction or None)"""
    for f in sorted(MODELS.glob("*")):
        if f.suffix.lower() not in (".stl", ".ply", ".step") or f.stem in SKIP:
            continue
        try:
            opts, models = real.prepare(f, TIME_LIMIT)
            if f.stem in SCALES:
                opts = opts.with_(scale=SCALES[f.stem])
                models = pipeline.load_parts([pipeline.PartSpec(str(f), "resin_black")], opts)
        except StackMoldError as exc:
            yield f.stem, None, str(exc), None
            continue
        yield f.stem, models, opts.with_(rotation=None), opts.direction
    for name in examples.NAMES:
        ex = examples.get(name)
        opts = ex.options.with_(time_limit=min(ex.options.time_limit, TIME_LIMIT))
        try:
            models = pipeline.load_parts(list(ex.parts), opts)
        except StackMoldError as exc:
            yield name, None, str(exc), None
            continue
        yield name, models, opts, None


def one_by_one(models, brushes, opts):
    """The 26 grid directions planned one at a time with the ordinary
    pipeline: (fewest casts, seconds)."""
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


def _id(e):
    return tuple(round(x, 6) for x in e.direction), e.thickness


def same_ranking(adv, ref):
    """'yes', or where the advisor's ranking leaves the exhaustive one: the
    best must be the same candidate, and the candidates the advisor planned
    must come in the same order as in the exhaustive ranking."""
    if _id(adv.best) != _id(ref.best):
        return "no: best differs"
    planned = [_id(e) for e in adv.evaluations if e.planned]
    order = [k for k in (_id(e) for e in ref.evaluations) if k in set(planned)]
    for n, (a, b) in enumerate(zip(planned, order), 1):
        if a != b:
            return f"no: #{n} differs"
    return "yes" if len(planned) == len(order) else "no: candidates differ"


def run(name, models, opts, given, mats, brushes, full=True, kinds=None):
    adv = orient.advise(models, brushes, options=opts, jobs=2, given=given, kinds=kinds)
    row = dict(model=name, mats=mats, cands=len(adv.evaluations), advisor_s=adv.seconds, pruned=adv.pruned,
               casts=adv.best.casts, best=",".join(f"{x:+.2f}" for x in adv.best.direction))
    if not full:
        ref = orient.advise(models, brushes, options=opts, jobs=2, given=given, prune=False, screen=False,
                            kinds=kinds)
        row.update(exhaustive_s=ref.seconds, same=same_ranking(adv, ref))
        return row
    one = orient.advise(models, brushes, options=opts, jobs=1, given=given)
    noprune = orient.advise(models, brushes, options=opts, jobs=2, given=given, prune=False)
    ref = orient.advise(models, brushes, options=opts, jobs=2, given=given, prune=False, screen=False)
    grid_best, grid_s = one_by_one(models, orient.resolve_brushes(models, brushes), opts)
    row.update(one_s=one.seconds, noprune_s=noprune.seconds, exhaustive_s=ref.seconds, grid_s=grid_s,
               grid_best=grid_best, same=same_ranking(adv, ref))
    return row


HEAD = (f"{'model':14} {'mats':>4} {'cands':>5} {'advisor s':>9} {'1 proc s':>8} {'no prune s':>10} "
        f"{'exhaust s':>9} {'pool x':>6} {'prune x':>7} {'screen x':>8} {'pruned':>6} {'grid 1-by-1 s':>13} "
        f"{'casts':>5} {'grid best':>9}  same ranking  best direction")


def line(r):
    if "one_s" not in r:
        return (f"{r['model']:14} {r['mats']:>4} {r['cands']:>5} {r['advisor_s']:>9.2f} {'':>8} {'':>10} "
                f"{r['exhaustive_s']:>9.2f} {'':>6} {'':>7} {r['exhaustive_s'] / r['advisor_s']:>8.2f} "
                f"{r['pruned']:>6} {'':>13} {r['casts']:>5} {'':>9}  {r['same']:12}  {r['best']}")
    return (f"{r['model']:14} {r['mats']:>4} {r['cands']:>5} {r['advisor_s']:>9.2f} {r['one_s']:>8.2f} "
            f"{r['noprune_s']:>10.2f} {r['exhaustive_s']:>9.2f} {r['one_s'] / r['advisor_s']:>6.2f} "
            f"{r['noprune_s'] / r['advisor_s']:>7.2f} {r['exhaustive_s'] / r['advisor_s']:>8.2f} "
            f"{r['pruned']:>6} {r['grid_s']:>13.2f} {r['casts']:>5} {r['grid_best']!s:>9}  {r['same']:12}  "
            f"{r['best']}")


def main(argv):
    target = "--target" in argv
    only = {a for a in argv if not a.startswith("-")} or ({"bunny"} if target else set())
    print(f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}; {os.cpu_count()} cores", flush=True)
    print(HEAD, flush=True)
    for name, models, opts, given in cases():
        if only and name not in only:
            continue
        if models is None:
            print(f"{name:14} cannot load: {opts}", flush=True)
            continue
        paints = ((1, []),) if target else ((1, []), (2, [Brush(0, selectors.parse("top:30"), "silicone_red", 2.0)]))
        for mats, brushes in paints:
            # the target: the 26 grid directions (the bunny's own up is one of them);
            # then, for comparison, every default candidate (the grid and the principal axes)
            for kinds in (("grid",), None) if target else (None,):
                try:
                    r = run(name, models, opts, given, mats, brushes, full=not target, kinds=kinds)
                except StackMoldError as exc:
                    print(f"{name:14} {mats:>4} no mold: {exc}", flush=True)
                    continue
                print(line(r), flush=True)
                if target:
                    what = "the 26 grid directions" if kinds else f"all {r['cands']} default candidates"
                    verdict = f"({'met' if r['advisor_s'] <= TARGET_S else 'not met'}), " if kinds else "(not the target), "
                    print(f"{what}: {r['advisor_s']:.2f} s against {TARGET_S:g} s {verdict}"
                          f"ranking as exhaustive: {r['same']}", flush=True)
    print(f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
