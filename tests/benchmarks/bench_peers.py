"""StackMold side by side with what a mold maker would otherwise use, in the
same run, on the same models and the same planes:

  a. mesh sections to polygons: StackMold's slicer vs FreeCAD's
     Mesh.crossSections + faces vs trimesh's section_multiplane + shapely
  b. exact B-rep sections: StackMold's OCP section vs FreeCAD's
     Part.Shape.slices + faces
  c. end to end on the bunny at 3 mm: `stackmold build` vs Lamina
     (`python -m core.plan --mode stacked` + `python -m core.export --fmt svg`)
  d. planning: the planner vs the method's depth-first search (its pruning
     only, no lower bound) on the worked and built-in examples and small
     random instances (bench_planner.py has the larger scale series)

    .venv/bin/python tests/benchmarks/bench_peers.py [--quick] [--write-results]

Every model is turned to stand on its base, scaled to 100 mm tall and cut
by 33 planes, one per 3 mm sheet at its mid-height. Meshes with open or
duplicate triangles are repaired once (as `--repair` does) and every tool
gets the same repaired mesh, so they all cut the same closed surface.

The peers run in their own interpreters as subprocesses that print JSON:
FreeCAD in its own Python (asked from freecadcmd or STACKMOLD_FREECAD), trimesh and Lamina each in a venv of their own
under $STACKMOLD_BENCH_DIR (default: <system temp>/stackmold-bench), made on
the first run and reused later. Neither is a dependency of StackMold. A peer
that cannot be installed or run is reported as "peer unavailable: why".

Times are the best of a few repeats (the machine is shared); file reading is
not timed for any tool in a and b. Prints a markdown table; asserts nothing.
"""

import argparse
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "tests"))

from StackMold.core import meshio, slicer  # noqa: E402
import freecad_env  # noqa: E402

MODELS = REPO / "tests" / "data" / "models"
WORK = Path(os.environ.get("STACKMOLD_BENCH_DIR", Path(tempfile.gettempdir()) / "stackmold-bench"))
try:
    _FC = freecad_env.probe()
    FREECAD_PYTHON, FREECAD_LIB, FREECAD_WHY = _FC["python"], _FC["lib"], None
except freecad_env.FreeCADNotFound as _exc:
    FREECAD_PYTHON, FREECAD_LIB, FREECAD_WHY = "", "", str(_exc)

HEIGHT = 100.0       # mm, every model
THICKNESS = 3.0      # mm sheets -> 33 layers
LAYERS = int(round(HEIGHT / THICKNESS))
PLANES = (np.arange(LAYERS) + 0.5) * THICKNESS

# name, file, the file's up axis (the bunny scan is Y-up)
MESH_MODELS = [
    ("bunny", "bunny.ply", 1),
    ("teapot", "teapot.stl", 2),
    ("suzanne", "suzanne.ply", 2),
    ("20mm-xyz-cube", "20mm-xyz-cube.stl", 2),
]
BREP_MODEL = "featuretype.STEP"
TORUS_TRIANGLES = 500_000
TARGET_MESH, TARGET_BREP, TARGET_E2E = 5.0, 3.0, 3.0   # speed-ups StackMold aims at

PEER_VENVS = {
    # venv folder: (packages to install, import that proves it works)
    "venv-trimesh": (["trimesh", "shapely", "networkx", "rtree", "scipy"], "import trimesh, shapely, networkx"),
    "venv-lamina": (["lamina3d"], "import core.plan, core.export"),
}


def machine():
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return (f"{platform.system()} {platform.release()}, {os.cpu_count()} cores, {cpu}, "
            f"Python {platform.python_version()}")


# ------------------------------------------------------------------ models

def write_stl(path, V, F):
    """Binary STL (what every peer reads)."""
    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F, dtype=np.int64)
    tri = V[F]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    ln = np.linalg.norm(n, axis=1, keepdims=True)
    n = np.divide(n, ln, out=np.zeros_like(n), where=ln > 0)
    rec = np.zeros(len(F), dtype=[("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")])
    rec["n"] = n
    rec["v"] = tri
    with open(path, "wb") as f:
        f.write(b"stackmold benchmark model".ljust(80, b" "))
        f.write(np.uint32(len(F)).tobytes())
        f.write(rec.tobytes())


def standing(mesh, up):
    """Turn the file's up axis to +Z, scale to HEIGHT and put it on z = 0,
    centred in x and y."""
    V = mesh.vertices
    if up == 1:     # Y-up -> Z-up, a proper rotation (x, y, z) -> (x, -z, y)
        V = np.column_stack([V[:, 0], -V[:, 2], V[:, 1]])
    lo, hi = V.min(axis=0), V.max(axis=0)
    s = HEIGHT / (hi[2] - lo[2])
    c = np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, lo[2]])
    return meshio.Mesh((V - c) * s, mesh.triangles, mesh.name)


def torus(triangles=TORUS_TRIANGLES, R=35.0, r=HEIGHT / 2):
    """A standing ring torus (axis along Y) of about `triangles` triangles,
    HEIGHT tall: sections with holes through its middle layers."""
    n = int(round(np.sqrt(triangles / 2)))
    u = np.linspace(0, 2 * np.pi, n, endpoint=False)
    v = np.linspace(0, 2 * np.pi, n, endpoint=False)
    uu, vv = np.meshgrid(u, v, indexing="ij")
    ring = R + (r * 0.999) * np.cos(vv)
    # axis along Y: the ring lies in the XZ plane
    V = np.stack([ring * np.cos(uu), (r * 0.999) * np.sin(vv), ring * np.sin(uu)], axis=-1).reshape(-1, 3)
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    a = i * n + j
    b = ((i + 1) % n) * n + j
    c = ((i + 1) % n) * n + (j + 1) % n
    d = i * n + (j + 1) % n
    F = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])
    m = meshio.Mesh(V, F, "torus")
    if meshio.signed_volume(m) < 0:
        m = meshio.Mesh(V, F[:, ::-1], "torus")
    lo, hi = m.bounds
    return meshio.Mesh(m.vertices - [0, 0, lo[2]], m.triangles, "torus")


def prepare_meshes(folder, quick):
    """[(name, Mesh, stl path, note)]: each model standing, 100 mm tall,
    repaired once when it is not closed, written as STL for the peers."""
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    for name, fname, up in MESH_MODELS:
        src = MODELS / fname
        if not src.exists():
            print(f"model missing: {src}")
            continue
        mesh = standing(meshio.read_mesh(src), up)
        note = ""
        report = meshio.check_mesh(mesh, intersections=False)
        if report.problems(*mesh.bounds):
            mesh, changes = meshio.repair(mesh)
            note = "repaired: " + "; ".join(changes)
            mesh = standing(mesh, 2)    # closing holes can move the base
        path = folder / f"{name}.stl"
        write_stl(path, mesh.vertices, mesh.triangles)
        # read back: StackMold cuts the very file the peers cut (float32 STL)
        out.append((name, meshio.read_mesh(path), path, note))
    if not quick:
        path = folder / "torus-500k.stl"
        m = torus()
        write_stl(path, m.vertices, m.triangles)
        out.append(("torus (synthetic)", meshio.read_mesh(path), path, ""))
    return out


# ------------------------------------------------------------------- peers

def peer_venv(name, install=True):
    """(python path, None) or (None, why unavailable)."""
    pkgs, probe = PEER_VENVS[name]
    folder = WORK / name
    py = folder / "bin" / "python"

    def works():
        if not py.exists():
            return False
        return subprocess.run([str(py), "-c", probe], cwd=tempfile.gettempdir(),
                              capture_output=True).returncode == 0

    if works():
        return str(py), None
    if not install:
        return None, f"no venv at {folder} (run without --no-install)"
    print(f"setting up {folder} ({' '.join(pkgs)}) ...", flush=True)
    WORK.mkdir(parents=True, exist_ok=True)
    base = getattr(sys, "_base_executable", None) or sys.executable
    r = subprocess.run([base, "-m", "venv", "--clear", str(folder)], capture_output=True, text=True)
    if r.returncode != 0:
        return None, f"cannot create a venv: {(r.stderr or r.stdout).strip().splitlines()[-1:]}"
    r = subprocess.run([str(py), "-m", "pip", "install", "-q", *pkgs], capture_output=True, text=True)
    if r.returncode != 0:
        last = [l for l in (r.stderr or r.stdout).strip().splitlines() if "WARNING" not in l][-1:]
        return None, f"pip install {' '.join(pkgs)} failed: {' '.join(last)}"
    if not works():
        return None, f"{pkgs[0]} installed but `{probe}` fails"
    return str(py), None


def run_peer(python, script, job, timeout=1800, env=None):
    """Run a peer script on a job; (result dict, None) or (None, why)."""
    WORK.mkdir(parents=True, exist_ok=True)
    fd, job_path = tempfile.mkstemp(prefix="job-", suffix=".json", dir=WORK)
    with os.fdopen(fd, "w") as f:
        json.dump(job, f)
    try:
        r = subprocess.run([python, str(HERE / "peers" / script), job_path], capture_output=True,
                           text=True, timeout=timeout, cwd=tempfile.gettempdir(), env=env)
    except subprocess.TimeoutExpired:
        return None, f"{script} took longer than {timeout} s"
    except OSError as exc:
        return None, f"cannot run {python}: {exc.strerror}"
    finally:
        os.unlink(job_path)
    lines = [l for l in r.stdout.splitlines() if l.startswith("{")]
    if r.returncode != 0 or not lines:
        tail = (r.stderr or r.stdout).strip().splitlines()[-1:] or [f"exit {r.returncode}"]
        return None, f"{script} failed: {tail[0]}"
    return json.loads(lines[-1]), None


def freecad_available():
    if FREECAD_WHY or not os.path.exists(FREECAD_PYTHON):
        return FREECAD_WHY or f"{FREECAD_PYTHON} not found"
    r = subprocess.run([FREECAD_PYTHON, "-c", f"import sys; sys.path.append({FREECAD_LIB!r}); "
                        "import FreeCAD, Mesh, Part"], capture_output=True, text=True)
    if r.returncode != 0:
        return "FreeCAD does not import: " + ((r.stderr.strip().splitlines() or ["?"])[-1])
    return None


# ------------------------------------------------------------- StackMold

def best(times):
    return min(times) if times else float("nan")


def stackmold_mesh(mesh, repeat):
    """Slice as layering does (slicer.slice_mesh at the mid-planes), on a
    fresh Mesh each time so its edge and body tables are built in the time."""
    times, secs = [], None
    for _ in range(repeat):
        m = meshio.Mesh(mesh.vertices, mesh.triangles, mesh.name)
        t = time.perf_counter()
        secs = slicer.slice_mesh(m, PLANES)
        times.append(time.perf_counter() - t)
    area = float(sum(p.area for p in secs.polygons))
    tables = []
    for _ in range(repeat):
        m = meshio.Mesh(mesh.vertices, mesh.triangles, mesh.name)
        t = time.perf_counter()
        m.edges()
        m.bodies()
        tables.append(time.perf_counter() - t)
    return {"times": times, "area": area, "fallback": len(secs.fallback_planes), "tables": tables}


def brep_placement(path):
    """(OCP shape standing on z = 0, HEIGHT tall; scale; translation) for
    the STEP file, so FreeCAD can place its own copy identically."""
    from OCP.BRepBuilderAPI import BRepBuilderAPI_Transform
    from OCP.gp import gp_Pnt, gp_Trsf, gp_Vec
    from StackMold.core.occ import shapes
    shape = shapes.read_shape(path)
    lo, hi = shapes.bounds(shape)
    s = HEIGHT / (hi[2] - lo[2])
    trsf = gp_Trsf()
    trsf.SetScale(gp_Pnt(0, 0, 0), s)
    shape = BRepBuilderAPI_Transform(shape, trsf, True).Shape()
    lo, hi = shapes.bounds(shape)
    t = (-(lo[0] + hi[0]) / 2, -(lo[1] + hi[1]) / 2, -lo[2])
    shape = shapes.translated(shape, *t)
    return shape, s, t


def stackmold_brep(shape, repeat, tolerance):
    """Exact sections as layering does: occ.section.section per mid-plane."""
    from StackMold.core.occ import section
    times, secs = [], None
    for _ in range(repeat):
        t = time.perf_counter()
        secs = [section.section(shape, z, tolerance) for z in PLANES]
        times.append(time.perf_counter() - t)
    area = float(sum(p.area for s in secs for p in s.polygons))
    return {"times": times, "area": area, "faces": sum(len(s.faces) for s in secs)}


# ---------------------------------------------------------------- tables

def fmt_s(x):
    if x != x:
        return "-"
    if x < 1:
        return f"{x * 1000:.0f} ms" if x >= 0.01 else f"{x * 1000:.1f} ms"
    return f"{x:.2f} s" if x < 10 else f"{x:.1f} s"


def ratio(peer, ours):
    if peer != peer or ours != ours or ours <= 0:
        return "-"
    return f"{peer / ours:.1f}x"


def area_gap(areas):
    """Largest relative difference of a peer's total section area from
    StackMold's: they all cut the same surface, so it should be small."""
    ref = areas[0]
    gaps = [abs(a - ref) / ref for a in areas[1:] if a == a and ref > 0]
    return f"{max(gaps) * 100:.2f}%" if gaps else "-"


def mesh_table(meshes, ours, fc, tm, fc_why, tm_why):
    met, total = 0, 0
    rows = ["| model | triangles | StackMold | FreeCAD crossSections + faces | trimesh section_multiplane + shapely "
            "| speed-up vs FreeCAD | speed-up vs trimesh | area gap |",
            "|---|---:|---:|---:|---:|---:|---:|---:|"]
    notes = []
    for name, mesh, _, note in meshes:
        o = ours[name]
        t_o = best(o["times"])
        areas = [o["area"]]
        cells = []
        for res, why in ((fc, fc_why), (tm, tm_why)):
            r = (res or {}).get("meshes", {}).get(name)
            if r is None or "error" in r:
                cells.append(float("nan"))
                areas.append(float("nan"))
                if r is not None:
                    notes.append(f"{name}: {r['error']}")
            else:
                cells.append(best(r["times"]))
                areas.append(r["area"])
        if len(areas) == 3 and any(abs(a - areas[0]) > 1e-3 * areas[0] for a in areas[1:] if a == a):
            notes.append(f"{name}: total section area StackMold {areas[0]:.1f}, FreeCAD {areas[1]:.1f}, "
                         f"trimesh {areas[2]:.1f} mm²")
        speedups = [c / t_o for c in cells if c == c and t_o > 0]
        if speedups:
            total += 1
            met += min(speedups) >= TARGET_MESH
        rows.append(f"| {name} | {len(mesh.triangles):,} | {fmt_s(t_o)} | {fmt_s(cells[0])} | {fmt_s(cells[1])} "
                    f"| {ratio(cells[0], t_o)} | {ratio(cells[1], t_o)} | {area_gap(areas)} |")
        if note:
            notes.append(f"{name}: {note}")
        share = best(o["tables"]) / t_o if t_o > 0 else 0
        if share > 0.25:
            notes.append(f"{name}: {share:.0%} of StackMold's time is building the mesh's edge and body "
                         f"tables (meshio.Mesh.edges / bodies, {fmt_s(best(o['tables']))})")
        if o["fallback"]:
            notes.append(f"{name}: StackMold rebuilt {o['fallback']} plane(s) with polygonize (open or "
                         "non-manifold there)")
    for who, why in (("FreeCAD", fc_why), ("trimesh", tm_why)):
        if why:
            notes.append(f"{who}: peer unavailable: {why}")
    if total:
        notes.insert(0, f"target >= {TARGET_MESH:g}x faster than every peer: met on {met} of {total} models")
    return rows, notes


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small models only, fewer repeats, no end to end")
    ap.add_argument("--repeat", type=int, default=5, help="repeats per measurement (best is kept; default 5)")
    ap.add_argument("--no-install", action="store_true", help="do not create the peer venvs")
    ap.add_argument("--no-e2e", action="store_true", help="skip the end-to-end comparison with Lamina")
    ap.add_argument("--dfs-limit", type=float, default=2.0, help="time for the method's DFS per case (s)")
    ap.add_argument("--write-results", action="store_true", help=f"also write the tables to {HERE / 'RESULTS.md'}")
    args = ap.parse_args(argv)
    repeat = 2 if args.quick else max(1, args.repeat)
    t_start = time.perf_counter()

    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    out = [f"# StackMold vs peers\n", f"Machine: {machine()}; load average {load:.1f} when the run began.", "",
           f"Models standing on their base, {HEIGHT:g} mm tall, {LAYERS} sheets of {THICKNESS:g} mm "
           f"(planes at the sheet mid-heights); best of {repeat} runs, file reading not timed.", ""]

    # ---- a. mesh sections
    meshes = prepare_meshes(WORK / "models", args.quick)
    ours = {}
    for name, mesh, _, _ in meshes:
        reps = repeat if len(mesh.triangles) < 100_000 else max(1, min(repeat, 3))
        ours[name] = stackmold_mesh(mesh, reps)
    fc_why = freecad_available()
    fc = None
    job = {"z": PLANES.tolist(), "repeat": repeat,
           "meshes": [{"name": n, "path": str(p)} for n, _, p, _ in meshes]}
    brep_path = MODELS / BREP_MODEL
    shape = None
    if brep_path.exists():
        shape, s, t = brep_placement(brep_path)
        job["brep"] = {"path": str(brep_path), "scale": s, "translate": list(t), "z": PLANES.tolist()}
    if not fc_why:
        print("FreeCAD ...", flush=True)
        fc, fc_why = run_peer(FREECAD_PYTHON, "freecad_slice.py", job,
                              env=dict(os.environ, STACKMOLD_FREECAD_LIB=FREECAD_LIB))
    tm_py, tm_why = peer_venv("venv-trimesh", install=not args.no_install)
    tm = None
    if tm_py:
        print("trimesh ...", flush=True)
        tm, tm_why = run_peer(tm_py, "trimesh_slice.py", {k: v for k, v in job.items() if k != "brep"})
    rows, notes = mesh_table(meshes, ours, fc, tm, fc_why, tm_why)
    versions = []
    if fc:
        versions.append(f"FreeCAD {fc['version']} (OCCT {fc['occt']})")
    if tm:
        versions.append(f"trimesh {tm['version']}")
    out += ["## a. Mesh sections to polygons", "",
            "StackMold: slicer.slice_mesh on a fresh mesh (its edge and body tables built in the time, as in "
            "the pipeline); FreeCAD: Mesh.crossSections, polylines to Part faces (bullseye nesting); trimesh: "
            "section_multiplane on a fresh Trimesh, Path2D.polygons_full. Area gap: largest difference of a "
            "peer's total section area from StackMold's (tools differ where a plane meets a flat face or the "
            "surface crosses itself).", ""] + rows + [""]
    out += [f"- {n}" for n in notes]
    if versions:
        out += [f"- peers: {', '.join(versions)}"]
    out.append("")

    # ---- b. B-rep sections
    out += ["## b. Exact B-rep sections", ""]
    if shape is None:
        out += [f"- model missing: {brep_path}", ""]
    else:
        from StackMold.core.pipeline import Options
        o = stackmold_brep(shape, repeat, Options().chordal_tolerance)
        t_o = best(o["times"])
        fb = (fc or {}).get("brep")
        rows = ["| model | StackMold section (faces + polygons) | FreeCAD slices + faces | FreeCAD slices only "
                "| speed-up vs slices + faces | speed-up vs slices only | area gap |",
                "|---|---:|---:|---:|---:|---:|---:|"]
        if fb and "error" not in fb:
            t_f, t_s = best(fb["times"]), best(fb["slices_only"])
            rows.append(f"| {BREP_MODEL} | {fmt_s(t_o)} | {fmt_s(t_f)} | {fmt_s(t_s)} | {ratio(t_f, t_o)} "
                        f"| {ratio(t_s, t_o)} | {area_gap([o['area'], fb['area']])} |")
            out += rows + [""]
        else:
            rows.append(f"| {BREP_MODEL} | {fmt_s(t_o)} | - | - | - | - | - |")
            why = fb["error"] if fb else fc_why
            out += rows + ["", f"- FreeCAD: peer unavailable: {why}"]
        if fb and "error" not in fb:
            sp = best(fb["times"]) / t_o
            out.append(f"- target >= {TARGET_BREP:g}x faster than FreeCAD slices + faces: "
                       f"{'met' if sp >= TARGET_BREP else 'not met'} ({sp:.1f}x)")
        out += [f"- StackMold: {o['faces']} exact faces in {LAYERS} planes, polygons at the default chordal "
                f"tolerance ({Options().chordal_tolerance} mm)", ""]

    # ---- c. end to end
    if not (args.quick or args.no_e2e):
        out += end_to_end(meshes, args)

    # ---- d. planning
    out += planning(args)

    out.append(f"(bench_peers.py ran {time.perf_counter() - t_start:.0f} s; peer venvs in {WORK})")
    text = "\n".join(out) + "\n"
    print("\n" + text)
    if args.write_results:
        (HERE / "RESULTS.md").write_text(text + f"\nCommand: `.venv/bin/python tests/benchmarks/bench_peers.py"
                                                f"{' --quick' if args.quick else ''} --write-results`\n")
        print(f"written to {HERE / 'RESULTS.md'}")
    return 0


# ------------------------------------------------------------ planning

TARGET_PLAN = 10.0


def planning(args):
    """The planner and the method's DFS on the same instances (both build
    the same rule relations first: rel ms; ceiling = DFS ms / rel ms, the
    most any search on those relations could gain over that DFS run)."""
    sys.path.insert(0, str(HERE))
    import bench_planner as bp
    from StackMold.core import instances, examples, random_instances
    cases = [(n, f()) for n, f in sorted(instances.LAYERED_EXAMPLES.items())]
    cases += [(n, examples.layered(n).instance) for n in examples.NAMES]
    sizes = [(4, 3), (6, 2), (8, 2)] if args.quick else [(l, m) for l in (4, 5, 6, 7, 8) for m in (2, 3)]
    for layers, mats in sizes:
        for seed in range(2 if args.quick else 4):
            cases.append((f"small {layers}x{mats} #{seed}",
                          random_instances.sized(seed * 101 + layers * 7 + mats, layers, mats, elements_per_layer=4)))
    print("planning ...", flush=True)
    rows = [bp.run(name, inst, 10.0, args.dfs_limit) for name, inst in cases]
    out = ["## d. Planning: the planner vs the method's depth-first search", "",
           f"Method DFS: its own pruning only (no lower bound, no memory of states), {args.dfs_limit:g} s "
           "per case, * = did not finish. Times are the best of up to 5 runs.", "",
           "| case | elements | planner | casts | proven | DFS casts | DFS | relations | speed-up | ceiling |",
           "|---|---:|---:|---:|---|---:|---:|---:|---:|---:|"]
    for r in rows:
        out.append(f"| {r['case']} | {r['elements']} | {r['ms']:.1f} ms | {r['casts']} | {r['proven']} | "
                   f"{r['dfs_casts']} | {r['dfs_ms']} ms | {r['rel_ms']} ms | {r['speedup']}x | {r['ceiling']}x |")
    out.append("")
    done = [r for r in rows if r.get("_finished") and r.get("_dfs_casts") is not None]
    fast = [r for r in done if r["_dfs_ms"] >= TARGET_PLAN * r["ms"]]
    slow = [r for r in done if r not in fast]
    more = [r["case"] for r in done if r["casts"] > r["_dfs_casts"]]
    out.append(f"- where the DFS finished ({len(done)} cases): at least {TARGET_PLAN:g}x faster on {len(fast)}"
               + (f", every one where the DFS took {min(r['_dfs_ms'] for r in fast):.0f} ms or more"
                  if fast and (not slow or min(r['_dfs_ms'] for r in fast) > max(r['_dfs_ms'] for r in slow))
                  else ""))
    if slow:
        capped = sum(1 for r in slow if float(r["ceiling"]) < TARGET_PLAN)
        out.append(f"- under {TARGET_PLAN:g}x on {len(slow)}, where the DFS took {min(r['_dfs_ms'] for r in slow):.1f}-"
                   f"{max(r['_dfs_ms'] for r in slow):.1f} ms; on {capped} of them the ceiling is under "
                   f"{TARGET_PLAN:g}x: the DFS's whole run is less than {TARGET_PLAN:g} times the relations build "
                   f"that any planner needs first (target >= {TARGET_PLAN:g}x wherever the DFS finishes: not met)")
    out.append(f"- more casts than the DFS: {', '.join(more) if more else 'never'}; fewer on "
               f"{sum(1 for r in done if r['casts'] < r['_dfs_casts'])} of the finished cases and on "
               f"{sum(1 for r in rows if not r.get('_finished') and r.get('_dfs_casts') is not None and r['casts'] < r['_dfs_casts'])}"
               " where it gave up (it casts one connected group cut at one layer at a time)")
    out.append("")
    return out


# ------------------------------------------------------------ end to end

E2E_REPEAT = 3      # whole command lines, every tool alike: the best of 3 (the machine is shared)


def _wall(cmd, cwd, timeout=1800, repeat=E2E_REPEAT):
    best = float("nan")
    for _ in range(repeat):
        t = time.perf_counter()
        try:
            r = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=timeout)
        except subprocess.TimeoutExpired:
            return float("nan"), f"took longer than {timeout} s"
        dt = time.perf_counter() - t
        if r.returncode != 0:
            tail = [l for l in (r.stderr or r.stdout).strip().splitlines() if l.strip()][-1:] or [f"exit {r.returncode}"]
            return dt, tail[0]
        best = dt if best != best else min(best, dt)
    return best, None


def _count(folder, suffix):
    return sum(1 for _ in Path(folder).rglob(f"*{suffix}")) if Path(folder).exists() else 0


def end_to_end(meshes, args):
    """Wall-clock of whole command lines, interpreter start included, on the
    same STL (the bunny standing, 100 mm tall): StackMold plans, builds the
    exact parts and writes the nested SVG sheets; Lamina plans its stacked
    slices and exports SVG."""
    out = ["## c. End to end: bunny, 3 mm sheets", ""]
    bunny = next((m for m in meshes if m[0] == "bunny"), None)
    if bunny is None:
        return out + ["- bunny model missing", ""]
    stl = str(bunny[2])
    root = WORK / "e2e"
    if root.exists():
        shutil.rmtree(root)
    root.mkdir(parents=True)
    rows = ["| tool | what it does | wall time | outputs |", "|---|---|---:|---|"]
    notes = []

    sm_out = root / "stackmold"
    cmd = [sys.executable, "-m", "StackMold", "build", f"{stl}:resin_black", "--thickness", str(THICKNESS),
           "--repair", "--out", str(sm_out)]
    print("stackmold build ...", flush=True)
    t_sm, err = _wall(cmd, REPO)
    what = "build: slice, plan, verify, exact parts, SVG/DXF/STL/STEP, manual"
    if err:
        notes.append(f"`stackmold build` failed ({err}); measured `stackmold plan` instead")
        cmd = [sys.executable, "-m", "StackMold", "plan", f"{stl}:resin_black", "--thickness", str(THICKNESS),
               "--repair", "--json", str(root / "plan.json")]
        t_sm, err = _wall(cmd, REPO)
        what = "plan only: slice, plan, write the plan JSON"
        if err:
            notes.append(f"`stackmold plan` failed too: {err}")
            t_sm = float("nan")
    rows.append(f"| StackMold | {what} | {fmt_s(t_sm)} | {_count(sm_out, '.svg')} SVG, "
                f"{_count(sm_out, '.dxf')} DXF, {_count(sm_out, '.stl')} STL |")
    t_lean = float("nan")
    if what.startswith("build"):
        # like for like with Lamina's run: plan, exact sheets, nested laser files (no STEP assembly)
        lean_out = root / "stackmold-laser"
        cmd = [sys.executable, "-m", "StackMold", "build", f"{stl}:resin_black", "--thickness", str(THICKNESS),
               "--repair", "--no-step", "--out", str(lean_out)]
        t_lean, err = _wall(cmd, REPO)
        rows.append(f"| StackMold | build --no-step: slice, plan, verify, exact part profiles, SVG/DXF, manual "
                    f"(the B-rep solids are not built: nothing written needs them) | "
                    f"{fmt_s(t_lean) if not err else 'failed: ' + err} | {_count(lean_out, '.svg')} SVG, "
                    f"{_count(lean_out, '.dxf')} DXF |")
        if err:
            t_lean = float("nan")
        cmd = [sys.executable, "-m", "StackMold", "plan", f"{stl}:resin_black", "--thickness", str(THICKNESS),
               "--repair", "--json", str(root / "plan.json")]
        t_plan, err = _wall(cmd, REPO)
        rows.append(f"| StackMold | plan only: slice, plan, write the plan JSON | "
                    f"{fmt_s(t_plan) if not err else 'failed: ' + err} | plan JSON |")

    lam_py, why = peer_venv("venv-lamina", install=not args.no_install)
    t_lam = float("nan")
    if lam_py:
        lam = root / "lamina"
        lam.mkdir()
        print("lamina ...", flush=True)
        t1, err = _wall([lam_py, "-m", "core.plan", stl, "--mode", "stacked", "--set", f"thickness={THICKNESS:g}",
                         "--out", str(lam / "bunny")], str(lam))
        plan = _lamina_plan(lam)
        if err or plan is None:
            why = f"core.plan failed: {err or 'no plan JSON written'}"
        else:
            t2, err = _wall([lam_py, "-m", "core.export", str(plan), "--fmt", "svg", "--out", str(lam / "cut")],
                            str(lam))
            if err:
                why = f"core.export failed: {err}"
            else:
                t_lam = t1 + t2
                rows.append(f"| Lamina | core.plan --mode stacked ({fmt_s(t1)}) + core.export --fmt svg "
                            f"({fmt_s(t2)}) | {fmt_s(t_lam)} | {_count(lam / 'cut', '.svg')} SVG |")
                why = None
    if why:
        rows.append("| Lamina | - | - | - |")
        notes.append(f"Lamina: peer unavailable: {why}")
    out += rows + [""]
    out.append(f"- wall time of each command line, interpreter start included: the fastest of {E2E_REPEAT} runs, "
               "for every tool alike")
    out.append(f"- speed-up of StackMold (build --no-step: plan, exact sheets, nested SVG) vs Lamina: "
               f"{ratio(t_lam, t_lean)} (target >= {TARGET_E2E:g}x: "
               f"{'met' if t_lam == t_lam and t_lean == t_lean and t_lam / t_lean >= TARGET_E2E else 'not met'})")
    out.append(f"- speed-up of the full StackMold build (adds the STEP assembly) vs Lamina: {ratio(t_lam, t_sm)}; "
               "StackMold writes more than Lamina here (DXF, manual and STEP besides the SVG sheets)")
    if lam_py and t_lam == t_lam:
        info = _lamina_info(lam)
        if info:
            out.append(f"- Lamina: {info}")
    out += [f"- {n}" for n in notes]
    out += [""] + stage_times(stl, root / "stages")
    return out + [""]


def stage_times(stl, out_dir):
    """The same build in this process, stage by stage (as cmd_build runs it):
    where StackMold's end-to-end time goes."""
    from StackMold.core import pipeline
    from StackMold.core.progress import NULL as timer
    lines = ["StackMold build of the bunny in-process, stage by stage:", "",
             "| stage | time |", "|---|---:|"]
    opts = pipeline.Options(sheet_thickness=THICKNESS, repair=True)
    steps = []
    try:
        t = time.perf_counter()
        models = pipeline.load_parts([pipeline.PartSpec(stl, "resin_black", "bunny")], opts, timer)
        steps.append(("load + check + repair", time.perf_counter() - t))
        t = time.perf_counter()
        layered = pipeline.make_instance(models, (), (), opts, timer)
        steps.append((f"slice + elements ({len(layered.instance.layers)} layers)", time.perf_counter() - t))
        t = time.perf_counter()
        plan = pipeline.plan(layered.instance, opts, timer)
        steps.append((f"plan ({plan.summary.get('casts')} casts)", time.perf_counter() - t))
        t = time.perf_counter()
        pipeline.verify(plan)
        steps.append(("verify", time.perf_counter() - t))
        t = time.perf_counter()
        mold = pipeline.make_parts(plan, layered, opts, timer)
        steps.append(("exact parts (profiles, labels, slots, vents)", time.perf_counter() - t))
        t = time.perf_counter()
        pipeline.write_outputs(mold, plan, opts, str(out_dir), timer, step=False)
        steps.append(("laser SVG + DXF, manual, plan and report JSON", time.perf_counter() - t))
        t = time.perf_counter()
        solids = [(p.id, p.shape, p.color) for p in mold.parts]
        steps.append(("B-rep solids of every part (built on first use: STEP, FreeCAD)", time.perf_counter() - t))
        t = time.perf_counter()
        from StackMold.core.occ import export
        export.write_step(solids, str(Path(out_dir) / "mold.step"))
        steps.append(("STEP assembly", time.perf_counter() - t))
    except Exception as exc:   # a stage still being finished: show how far it got
        lines.append(f"| stopped: {type(exc).__name__}: {str(exc)[:120]} | - |")
    for name, dt in steps:
        lines.append(f"| {name} | {fmt_s(dt)} |")
    lines.append(f"| total | {fmt_s(sum(dt for _, dt in steps))} |")
    return lines + [""]


def _lamina_info(folder):
    plan = _lamina_plan(folder)
    try:
        d = json.loads(Path(plan).read_text())
    except (OSError, ValueError, TypeError):
        return ""
    counts = d.get("counts", {})
    timing = ", ".join(f"{k} {v:.2f} s" for k, v in (d.get("timing") or {}).items() if isinstance(v, (int, float)))
    notes = [n for n in d.get("notes", []) if "remesh" in n or "watertight" in n]
    return (f"{counts.get('slices', '?')} slices, {counts.get('parts', '?')} parts; its own timing: {timing}"
            + (f"; {notes[0]}" if notes else ""))


def _lamina_plan(folder):
    if (Path(folder) / "bunny.json").exists():   # core.plan --out X writes X.json
        return Path(folder) / "bunny.json"
    found = sorted(Path(folder).rglob("*.json"), key=lambda p: (p.name != "plan.json", len(str(p))))
    return found[0] if found else None


if __name__ == "__main__":
    sys.exit(main())
