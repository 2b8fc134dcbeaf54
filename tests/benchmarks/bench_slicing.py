"""Slicing timings: the vectorised mesh slicer on a 100k-triangle mesh and
on the bunny, exact OCP sections, the built-in examples, and (where they can
be run) trimesh's section_multiplane and FreeCAD's Mesh.crossSections on the
same meshes.

    .venv/bin/python tests/benchmarks/bench_slicing.py [--trimesh PYTHON]

--trimesh names a Python that has trimesh (a throwaway venv; trimesh is
never a dependency of StackMold). FreeCAD runs under its own Python (asked from
freecadcmd or STACKMOLD_FREECAD: tests/freecad_env.py).
"""

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from StackMold.core import examples, layering, meshio, slicer  # noqa: E402
from StackMold.core.pipeline import Options, PartSpec  # noqa: E402
import freecad_env  # noqa: E402

MODELS = ROOT / "tests" / "data" / "models"


def best(fn, repeat=5):
    times = []
    out = None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return min(times), out


def torus(n_major=250, n_minor=200, R=40.0, r=15.0):
    """A closed torus of 2 * n_major * n_minor triangles."""
    u = np.linspace(0, 2 * np.pi, n_major, endpoint=False)
    v = np.linspace(0, 2 * np.pi, n_minor, endpoint=False)
    uu, vv = np.meshgrid(u, v, indexing="ij")
    V = np.stack([(R + r * np.cos(vv)) * np.cos(uu), (R + r * np.cos(vv)) * np.sin(uu), r * np.sin(vv)], -1)
    V = V.reshape(-1, 3)
    i, j = np.meshgrid(np.arange(n_major), np.arange(n_minor), indexing="ij")
    a = i * n_minor + j
    b = ((i + 1) % n_major) * n_minor + j
    c = ((i + 1) % n_major) * n_minor + (j + 1) % n_minor
    d = i * n_minor + (j + 1) % n_minor
    F = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])
    return V, F


def bunny_mesh():
    m = meshio.read_mesh(MODELS / "bunny.ply")
    m, _ = meshio.repair(m)
    R = layering.rotation_to_z((0, 1, 0))        # the scan is Y-up
    V = m.vertices @ R.T
    V = (V - V.min(0)) * (100.0 / np.ptp(V[:, 2]))   # 100 mm tall
    return meshio.Mesh(V, m.triangles, "bunny")


def planes(m, t=3.0):
    lo, hi = m.bounds
    n = int(np.ceil((hi[2] - lo[2]) / t))
    return lo[2] + (np.arange(n) + 0.5) * t


def run_other(python, code, npz, extra_path=None):
    env = dict(os.environ)
    if extra_path:
        env["PYTHONPATH"] = extra_path
    try:
        r = subprocess.run([python, "-c", code, npz], capture_output=True, text=True, timeout=600, env=env)
    except (OSError, subprocess.TimeoutExpired) as exc:
        return f"not run ({exc})"
    return r.stdout.strip() or f"not run ({r.stderr.strip().splitlines()[-1] if r.stderr.strip() else 'no output'})"


TRIMESH = r"""
import sys, time, numpy as np, trimesh
d = np.load(sys.argv[1])
m = trimesh.Trimesh(d["V"], d["F"], process=False)
z = d["z"]
best = 1e9
for _ in range(3):
    t = time.perf_counter()
    secs = m.section_multiplane(plane_origin=[0, 0, 0], plane_normal=[0, 0, 1], heights=list(z))
    polys = [s.polygons_full if s is not None else [] for s in secs]
    best = min(best, time.perf_counter() - t)
area = sum(p.area for ps in polys for p in ps)
print(f"{best * 1e3:.1f} ms (area sum {area:.1f})")
"""

FREECAD = r"""
import sys, time, numpy as np
import FreeCAD, Mesh
d = np.load(sys.argv[1])
V, F, z = d["V"], d["F"], d["z"]
m = Mesh.Mesh([[tuple(V[i]) for i in f] for f in F])
best = 1e9
for _ in range(3):
    t = time.perf_counter()
    out = m.crossSections([((0, 0, float(h)), (0, 0, 1)) for h in z], 1e-6)
    best = min(best, time.perf_counter() - t)
print(f"{best * 1e3:.1f} ms ({sum(len(s) for s in out)} polylines, no polygons)")
"""


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--trimesh", default="/tmp/trimesh-venv/bin/python",
                    help="a Python with trimesh installed (throwaway venv)")
    args = ap.parse_args()

    V, F = torus()
    big = meshio.Mesh(V, F, "torus")
    zb = np.linspace(-14.5, 14.5, 50)
    # On a fresh mesh each time: its body table is built in the time, as in
    # the pipeline (the slicer needs no edge table).
    t_big, secs = best(lambda: slicer.slice_mesh(meshio.Mesh(V, F, "torus"), zb))
    t_bodies, _ = best(lambda: meshio.Mesh(V, F).bodies(), 3)
    print(f"torus {len(F)} triangles, 50 planes: slice {t_big * 1e3:.1f} ms on a fresh mesh "
          f"(of which the body table {t_bodies * 1e3:.1f} ms), "
          f"{sum(len(p.geoms) for p in secs.polygons)} polygons (area sum {sum(p.area for p in secs.polygons):.1f}), "
          f"fallback planes {secs.fallback_planes}")

    rows = [("torus", big, zb)]
    if (MODELS / "bunny.ply").is_file():
        bunny = bunny_mesh()
        zs = planes(bunny)
        t_b, s = best(lambda: slicer.slice_mesh(meshio.Mesh(bunny.vertices, bunny.triangles), zs), 10)
        print(f"bunny {len(bunny.triangles)} triangles, 100 mm tall, {len(zs)} layers of 3 mm: "
              f"{t_b * 1e3:.1f} ms to shapely polygons on a fresh mesh (area sum {sum(p.area for p in s.polygons):.1f}, "
              f"fallback planes {s.fallback_planes})")
        opts = Options(repair=True, scale=1.0)
        t_l, L = best(lambda: layering.make_instance(
            [layering.Model("mesh", "resin_black", "bunny", mesh=bunny)], options=opts), 3)
        print(f"bunny make_instance (sections, regions, elements): {t_l * 1e3:.1f} ms, "
              f"{sum(len(l.elements) for l in L.instance.layers)} elements")
        rows.append(("bunny", bunny, zs))
        t_load, _ = best(lambda: layering.load_parts([PartSpec(str(MODELS / "bunny.ply"), "resin_black")],
                                                      Options(repair=True)), 1)
        print(f"bunny load + check + repair: {t_load * 1e3:.1f} ms")
    if (MODELS / "featuretype.STEP").is_file():
        from StackMold.core.occ import section, shapes
        shape = shapes.read_shape(MODELS / "featuretype.STEP")
        lo, hi = shapes.bounds(shape)
        zs = lo[2] + (np.arange(int((hi[2] - lo[2]) // 3)) + 0.5) * 3
        t_s, _ = best(lambda: [section.section(shape, z, 0.05) for z in zs], 3)
        print(f"featuretype.STEP exact sections: {len(zs)} planes in {t_s * 1e3:.1f} ms "
              f"({t_s / len(zs) * 1e3:.1f} ms each)")

    for name in examples.NAMES:
        examples.get(name)
        t_e, L = best(lambda: examples.layered(name), 2)
        inst = L.instance
        print(f"example {name}: {len(inst.layers)} layers, {sum(len(l.elements) for l in inst.layers)} "
              f"elements, sliced in {t_e * 1e3:.0f} ms")

    with tempfile.TemporaryDirectory() as tmp:
        for label, m, z in rows:
            npz = os.path.join(tmp, f"{label}.npz")
            np.savez(npz, V=m.vertices, F=m.triangles, z=z)
            if os.path.exists(args.trimesh):
                print(f"trimesh section_multiplane {label}: {run_other(args.trimesh, TRIMESH, npz)}")
            else:
                print(f"trimesh: not run (no {args.trimesh}; make a throwaway venv with trimesh)")
            try:
                fc = freecad_env.probe()
                fc_run = run_other(fc["python"], FREECAD, npz, fc["lib"])
            except freecad_env.FreeCADNotFound as exc:
                fc_run = f"not run ({exc})"
            print(f"FreeCAD Mesh.crossSections {label}: {fc_run}")


if __name__ == "__main__":
    main()
