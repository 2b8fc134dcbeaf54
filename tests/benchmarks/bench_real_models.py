"""Every public model of tests/data/models through the pipeline (load_parts ->
make_instance -> plan -> verify) at 3 mm sheets: as one material, with a
second material brushed on (a top cap), and with a third (a bottom band
too). Models smaller than 60 mm are scaled to 100 mm (mesh files carry no
units); meshes are repaired where they need it. Then the peak memory of a
100k-triangle torus sliced at 1 mm and planned (and built), in a fresh
interpreter so that nothing else counts in its peak.

    .venv/bin/python tests/benchmarks/bench_real_models.py [--time-limit S] [--no-memory] [--build]

Prints one row per model and case: layers, elements, materials, plan time,
casts, lower bound, proven optimal, whether it took at most 10 s; or the
error a user would see. Asserts nothing.
"""

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from StackMold.core import brushes, pipeline  # noqa: E402
from StackMold.core.errors import StackMoldError  # noqa: E402
from StackMold.core.pipeline import Brush, Options, PartSpec  # noqa: E402

MODELS = ROOT / "tests" / "data" / "models"
TARGET_S = 10.0
MIN_SIZE, SIZE = 60.0, 100.0     # mm: smaller models are scaled to SIZE
UP = {"bunny.ply": (0.0, 1.0, 0.0)}   # the scan is Y-up; the rest are Z-up

CASES = {
    "1 material": [],
    "2 materials": [("top:30", "silicone_red")],
    "3 materials": [("top:30", "silicone_red"), ("bottom:20", "silicone_blue")],
}


def model_files():
    return sorted(p for p in MODELS.iterdir() if p.suffix.lower() != ".md") if MODELS.is_dir() else []


def extent(model):
    if model.kind == "mesh":
        return float(np.ptp(model.mesh.vertices, axis=0).max())
    from StackMold.core.occ import shapes
    lo, hi = shapes.bounds(model.shape)
    return float(max(np.asarray(hi) - np.asarray(lo)))


def prepare(path, time_limit, repair=True):
    """(options, [Model]) for a model file: repaired, scaled into 60-150 mm.
    Raises StackMoldError as the CLI would show it."""
    opts = Options(repair=repair, time_limit=time_limit, direction=UP.get(path.name, (0.0, 0.0, 1.0)))
    parts = pipeline.load_parts([PartSpec(str(path), "resin_black")], opts)
    size = extent(parts[0])
    if parts[0].kind == "mesh" and size < MIN_SIZE:
        opts = opts.with_(scale=SIZE / size)
        parts = pipeline.load_parts([PartSpec(str(path), "resin_black")], opts)
    return opts, parts


def run_case(parts, opts, paint):
    """One plan: dict of its numbers."""
    t0 = time.perf_counter()
    bs = [Brush(0, brushes.parse(sel), mat, 2.0) for sel, mat in paint]
    layered = pipeline.make_instance(parts, bs, (), opts)
    t1 = time.perf_counter()
    plan = pipeline.plan(layered.instance, opts)
    t2 = time.perf_counter()
    result = pipeline.verify(plan)
    inst = layered.instance
    s = plan.summary
    return {
        "layers": len(inst.layers),
        "elements": sum(len(l.elements) for l in inst.layers),
        "materials": len(inst.materials),
        "slice_s": t1 - t0,
        "plan_s": t2 - t1,
        "total_s": time.perf_counter() - t0,
        "casts": s["casts"],
        "lower_bound": s["lower_bound_casts"],
        "proven": s["optimal"],
        "verified": bool(result.ok),
    }


def model_table(time_limit):
    rows = ["| model | case | layers | elements | materials | slice | plan | casts | lower bound | proven "
            "| verified | within 10 s |",
            "|---|---|---:|---:|---:|---:|---:|---:|---:|---|---|---|"]
    for path in model_files():
        try:
            opts, parts = prepare(path, time_limit)
        except StackMoldError as exc:
            rows.append(f"| {path.name} | - | error: {exc} |")
            continue
        note = f" (x{opts.scale:.3g})" if opts.scale != 1.0 else ""
        for case, paint in CASES.items():
            try:
                r = run_case(parts, opts, paint)
            except StackMoldError as exc:
                rows.append(f"| {path.name}{note} | {case} | error: {exc} |")
                continue
            rows.append(f"| {path.name}{note} | {case} | {r['layers']} | {r['elements']} | {r['materials']} "
                        f"| {r['slice_s']:.2f} s | {r['plan_s']:.2f} s | {r['casts']} | {r['lower_bound']} "
                        f"| {'yes' if r['proven'] else 'no'} | {'yes' if r['verified'] else 'NO'} "
                        f"| {'yes' if r['total_s'] <= TARGET_S else 'no'} ({r['total_s']:.1f} s) |")
        print("\n".join(rows[-len(CASES):]) if len(rows) > 2 else "", file=sys.stderr, flush=True)
    return "\n".join(rows)


def torus(n_major=250, n_minor=200, R=40.0, r=15.0):
    """A closed torus of 2 * n_major * n_minor triangles (100k by default)."""
    u = np.linspace(0, 2 * np.pi, n_major, endpoint=False)
    v = np.linspace(0, 2 * np.pi, n_minor, endpoint=False)
    uu, vv = np.meshgrid(u, v, indexing="ij")
    V = np.stack([(R + r * np.cos(vv)) * np.cos(uu), (R + r * np.cos(vv)) * np.sin(uu), r * np.sin(vv)], -1)
    i, j = np.meshgrid(np.arange(n_major), np.arange(n_minor), indexing="ij")
    a = i * n_minor + j
    b = ((i + 1) % n_major) * n_minor + j
    c = ((i + 1) % n_major) * n_minor + (j + 1) % n_minor
    d = i * n_minor + (j + 1) % n_minor
    F = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])
    return V.reshape(-1, 3), F


def maxrss_mb():
    """Peak resident memory in MB: since the last reset_peak() where Linux
    allows resetting it, else since the start (getrusage maxrss)."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def reset_peak():
    """Start a new peak at the current resident size (Linux clear_refs 5),
    so each stage's own peak shows; False where that is not possible."""
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
        return True
    except OSError:
        return False


def memory_child(build, time_limit):
    """Runs in a fresh interpreter: slice + plan (+ build) the torus
    standing on its rim at 1 mm, print JSON with the peak resident memory after each stage."""
    out = {"imported_mb": maxrss_mb()}
    out["per_stage"] = reset_peak()
    V, F = torus()
    # Stood on its rim (cast along the model's y): 110 mm tall, 110 layers.
    opts = Options(sheet_thickness=1.0, time_limit=time_limit, direction=(0.0, 1.0, 0.0))
    t = time.perf_counter()
    parts = pipeline.load_parts([PartSpec((V, F), "resin_black", "torus")], opts)
    layered = pipeline.make_instance(parts, [Brush(0, brushes.parse("top:30"), "silicone_red", 2.0)], (), opts)
    out.update(triangles=len(F), layers=len(layered.instance.layers),
               elements=sum(len(l.elements) for l in layered.instance.layers),
               sliced_s=time.perf_counter() - t, sliced_mb=maxrss_mb())
    reset_peak()
    t = time.perf_counter()
    plan = pipeline.plan(layered.instance, opts)
    out.update(planned_s=time.perf_counter() - t, planned_mb=maxrss_mb(), casts=plan.summary["casts"],
               verified=bool(pipeline.verify(plan).ok))
    if build:
        reset_peak()
        t = time.perf_counter()
        mold = pipeline.make_parts(plan, layered, opts)
        out.update(parts_s=time.perf_counter() - t)
        with tempfile.TemporaryDirectory() as tmp:
            t1 = time.perf_counter()
            pipeline.write_outputs(mold, plan, opts, os.path.join(tmp, "laser"), step=False)
            out.update(outputs_no_step_s=time.perf_counter() - t1)
            t1 = time.perf_counter()
            pipeline.write_outputs(mold, plan, opts, os.path.join(tmp, "out"))
            out.update(outputs_s=time.perf_counter() - t1)
        out.update(built_s=out["parts_s"] + out["outputs_s"], built_mb=maxrss_mb())
    print(json.dumps(out))


def memory_report(build, time_limit):
    cmd = [sys.executable, __file__, "--memory-child", "--time-limit", str(time_limit)] + (["--build"] if build else [])
    r = subprocess.run(cmd, capture_output=True, text=True)
    lines = [l for l in r.stdout.splitlines() if l.startswith("{")]
    if r.returncode != 0 or not lines:
        tail = (r.stderr or r.stdout).strip().splitlines()[-1:] or [f"exit {r.returncode}"]
        return f"memory run failed: {tail[0]}"
    d = json.loads(lines[-1])
    what = "peak RSS of each stage" if d["per_stage"] else "peak RSS so far"
    text = (f"torus {d['triangles']:,} triangles at 1 mm, top:30 brushed: {d['layers']} layers, "
            f"{d['elements']} elements; resident after imports {d['imported_mb']:.0f} MB; {what}: "
            f"load + slice {d['sliced_mb']:.0f} MB ({d['sliced_s']:.1f} s), "
            f"plan {d['planned_mb']:.0f} MB ({d['planned_s']:.1f} s, {d['casts']} casts, "
            f"verified {d['verified']})")
    if "built_mb" in d:
        text += (f", make_parts + write_outputs {d['built_mb']:.0f} MB ({d['built_s']:.1f} s: parts "
                 f"{d['parts_s']:.1f} s, outputs without STEP {d['outputs_no_step_s']:.1f} s, "
                 f"with STEP {d['outputs_s']:.1f} s)")
    peaks = [d[k] for k in ("sliced_mb", "planned_mb", "built_mb") if k in d]
    text += f"; peak of the run {max(peaks):.0f} MB"
    return text


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--time-limit", type=float, default=TARGET_S - 2, help="planner time limit (s)")
    ap.add_argument("--no-memory", action="store_true", help="skip the 100k-triangle memory run")
    ap.add_argument("--build", action="store_true", help="also build the torus mold in the memory run")
    ap.add_argument("--memory-child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.memory_child:
        memory_child(args.build, args.time_limit)
        return
    print(f"# Public models end to end (3 mm sheets, planner time limit {args.time_limit:g} s)\n")
    print(model_table(args.time_limit))
    if not args.no_memory:
        print()
        print(memory_report(args.build, args.time_limit))


if __name__ == "__main__":
    main()
