"""Time to the first refusal for inputs refused on size (the target is
under 2 s each: a model that cannot be built here is said so at once, not
after the slow stages). Each case runs the real command in a child process;
best and worst of 3 runs.

    .venv/bin/python tests/benchmarks/bench_refusals.py
"""

import os
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests" / "core"))
from meshes import box, write_stl  # noqa: E402


def _3mf(path, V, F):
    verts = "".join(f'<vertex x="{x}" y="{y}" z="{z}"/>' for x, y, z in V)
    tris = "".join(f'<triangle v1="{a}" v2="{b}" v3="{c}"/>' for a, b, c in F)
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("3D/3dmodel.model",
                   '<?xml version="1.0"?><model unit="inch" xmlns="http://schemas.microsoft.com/3dmanufacturing/'
                   'core/2015/02"><resources><object id="1" type="model"><mesh><vertices>' + verts +
                   '</vertices><triangles>' + tris + '</triangles></mesh></object></resources><build>'
                   '<item objectid="1"/></build></model>')


def main():
    d = Path(tempfile.mkdtemp(prefix="stackmold-bench-refusals-"))
    write_stl(d / "cube.stl", *box(0, 0, 0, 1e6, 1e6, 1e6))
    write_stl(d / "slab.stl", *box(0, 0, 0, 1e5, 1e5, 9))
    write_stl(d / "box.stl", *box(0, 0, 0, 30, 30, 30))
    V, F = box(0, 0, 0, 40, 30, 2)          # a 40-inch panel, 3MF in inches
    _3mf(d / "panel.3mf", V, F)
    os.mkfifo(d / "pipe.stl")
    cases = [
        ("1e6 mm cube, --force", ["plan", f"{d}/cube.stl:resin_black", "--force"]),
        ("30 mm box at 0.001 mm, --force", ["plan", f"{d}/box.stl:resin_black", "--thickness", "0.001", "--force"]),
        ("100 m slab, 3 layers, build", ["build", f"{d}/slab.stl:resin_black", "--out", f"{d}/o1"]),
        ("40-inch 3MF panel, build", ["build", f"{d}/panel.3mf:resin_black", "--out", f"{d}/o2"]),
        ("FIFO named .stl", ["plan", f"{d}/pipe.stl:resin_black"]),
        ("30 mm box at 0.01 mm", ["plan", f"{d}/box.stl:resin_black", "--thickness", "0.01"]),
    ]
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    print(f"{'case':34} {'exit':>4} {'best s':>7} {'worst s':>8}  message")
    for name, argv in cases:
        times, r = [], None
        for _ in range(3):
            t0 = time.perf_counter()
            r = subprocess.run([sys.executable, "-m", "StackMold", *argv], capture_output=True, text=True,
                               timeout=600, env=env, cwd=d)
            times.append(time.perf_counter() - t0)
        msg = (r.stderr.strip().splitlines() or [""])[-1][:90]
        print(f"{name:34} {r.returncode:>4} {min(times):7.2f} {max(times):8.2f}  {msg}")


if __name__ == "__main__":
    main()
