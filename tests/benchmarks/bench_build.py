"""Time the fabrication stages: exact parts, nesting, laser export, STEP,
manual; sheets per second (target >= 20); growth with the sheet
thickness (6, 3, 1.5 mm) on a built-in 3D example. With --step also the
whole of write_outputs, as `stackmold build` runs it (the STEP file is
written in a forked child while the laser files and the manual are).

    .venv/bin/python tests/benchmarks/bench_build.py [example ...] [--step]
"""

import os
import sys
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))

from StackMold.core import examples, planner                       # noqa: E402
from StackMold.core.pipeline import Options                        # noqa: E402
from StackMold.core.fabrication import parts, nesting, svg, dxf, manual, report, outputs   # noqa: E402
from StackMold.core.occ import export                              # noqa: E402


def run(name, t, with_step):
    o = examples.get(name).options.with_(sheet_thickness=t)
    t0 = time.perf_counter()
    lay = examples.layered(name, o)
    t_slice = time.perf_counter() - t0
    t0 = time.perf_counter()
    plan = planner.plan(lay.instance, time_limit=10.0)
    t_plan = time.perf_counter() - t0

    t0 = time.perf_counter()
    mold = parts.make_parts(plan, lay, o)
    t_parts = time.perf_counter() - t0

    t0 = time.perf_counter()
    stocks = nesting.nest(mold.laser_parts(), o.kerf, o.bed, o.part_spacing)
    t_nest = time.perf_counter() - t0

    t0 = time.perf_counter()
    size = 0
    for st in stocks:
        size += len(svg.stock_svg(st, o.laser_preset)) + len(dxf.stock_dxf(st))
    t_laser = time.perf_counter() - t0

    t_step = t_out = float("nan")
    if with_step:
        with tempfile.TemporaryDirectory() as d:
            t0 = time.perf_counter()
            export.write_step([(p.id, p.shape, p.color) for p in mold.parts], os.path.join(d, "mold.step"))
            t_step = time.perf_counter() - t0
            t0 = time.perf_counter()
            outputs.write_outputs(mold, plan, o, os.path.join(d, "out"))
            t_out = time.perf_counter() - t0

    t0 = time.perf_counter()
    rep = report.build_report(mold, plan, o, stocks, [])
    placements = {pl.part_id: pl for st in stocks for pl in st.placements}
    html = manual.manual_html(mold, plan, o, stocks, rep, manual.catalog_svg(mold), placements)
    t_manual = time.perf_counter() - t0

    n = len(plan.instance.layers)
    pieces = len(mold.by_kind("sheet"))
    print(f"{name:10s} t={t:4.1f} mm  layers {n:3d}  sheet pieces {pieces:3d}  parts {len(mold.parts):4d}  "
          f"casts {plan.count('cast')}  stock sheets {len(stocks)}")
    print(f"   slice {t_slice:6.2f} s  plan {t_plan:6.2f} s  | parts {t_parts:6.2f} s  "
          f"({n / t_parts:6.1f} sheets/s, {pieces / t_parts:6.1f} pieces/s)  nest {t_nest:5.2f} s  laser files {t_laser:5.2f} s "
          f"({size / 1e6:.1f} MB)  step {t_step:5.2f} s  manual {t_manual:5.2f} s ({len(html) / 1e3:.0f} kB)  "
          f"write_outputs {t_out:5.2f} s")
    return n / t_parts


def main(argv):
    with_step = "--step" in argv
    names = [a for a in argv if not a.startswith("--")] or ["figurine"]
    for name in names:
        rates = [run(name, t, with_step) for t in (6.0, 3.0, 1.5)]
        ok = min(rates) >= 20.0
        print(f"{name}: slowest {min(rates):.1f} sheets/s ({'meets' if ok else 'below'} the 20 sheets/s target)")


if __name__ == "__main__":
    main(sys.argv[1:])
