"""Realistic layered instances for the planner's gap benchmark: real and
made-up models sliced with several material schemes, the way users paint
them. Nothing here needs ../shared: the public models come from
tests/data/models, the knot and the chair are built here.

    from gap_instances import instances          # [(name, Instance)]
    .venv/bin/python tests/benchmarks/gap_instances.py    # list them

Models (about 100 mm, 3 mm sheets unless the name says otherwise):
- knot: a trefoil-knotted tube (r 7 mm), a closed mesh built here;
- bunny: the Stanford bunny scan (Y-up);
- chair: seat, four legs and a slatted back, an exact solid built with
  cadquery and read as STEP (many layers, many small elements);
- teapot, suzanne: public meshes; featuretype: a public STEP part.
Schemes (second and third materials, painted with the CLI's selectors):
- halves: the half with x below the middle, bounded by its chord;
- cap: the top 30 % (chord);
- sphere: a 2 mm-deep patch within 30 % of the size of the middle;
- three: top 30 % and bottom 25 % (chord), three materials.
Trapped regions get the dissolvable fill as in every build; painted
regions below a minimum batch are kept (min_batch_ml 0).

Instances are cached as stackmold-plan JSON under the cache folder
(default: $TMPDIR/stackmold-gap-instances) keyed by name and code version,
so a run of the benchmark re-slices nothing.
"""

import hashlib
import json
import os
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from StackMold.core import brushes, pipeline, planfile  # noqa: E402
from StackMold.core.pipeline import Brush, Options, PartSpec  # noqa: E402

MODELS = ROOT / "tests" / "data" / "models"
SIZE = 100.0
UP = {"bunny": (0.0, 1.0, 0.0)}
BASE = "resin_black"
SECOND, THIRD = "silicone_red", "plaster"


# ------------------------------------------------------------ models

def knot_mesh(n_major=360, n_minor=24, scale=16.0, r=7.0):
    """(V, F): a tube of radius r around a trefoil knot, closed and wound
    outward (parallel-transport frames, so the tube does not twist)."""
    t = np.linspace(0, 2 * np.pi, n_major, endpoint=False)
    C = scale * np.stack([np.sin(t) + 2 * np.sin(2 * t), np.cos(t) - 2 * np.cos(2 * t), -np.sin(3 * t)], -1)
    T = np.roll(C, -1, 0) - np.roll(C, 1, 0)
    T /= np.linalg.norm(T, axis=1)[:, None]
    N = np.zeros_like(T)
    a = np.cross(T[0], [0.0, 0.0, 1.0])
    N[0] = a / np.linalg.norm(a)
    for i in range(1, n_major):
        v = N[i - 1] - T[i] * np.dot(N[i - 1], T[i])
        N[i] = v / np.linalg.norm(v)
    # close the frame: spread the leftover twist along the loop
    end = N[-1] - T[0] * np.dot(N[-1], T[0])
    end /= np.linalg.norm(end)
    B0 = np.cross(T[0], N[0])
    twist = np.arctan2(np.dot(end, B0), np.dot(end, N[0]))
    B = np.cross(T, N)
    ang = -twist * np.arange(n_major) / n_major
    N, B = N * np.cos(ang)[:, None] + B * np.sin(ang)[:, None], B * np.cos(ang)[:, None] - N * np.sin(ang)[:, None]
    v = np.linspace(0, 2 * np.pi, n_minor, endpoint=False)
    V = C[:, None, :] + r * (np.cos(v)[None, :, None] * N[:, None, :] + np.sin(v)[None, :, None] * B[:, None, :])
    i, j = np.meshgrid(np.arange(n_major), np.arange(n_minor), indexing="ij")
    p = i * n_minor + j
    q = ((i + 1) % n_major) * n_minor + j
    s = ((i + 1) % n_major) * n_minor + (j + 1) % n_minor
    u = i * n_minor + (j + 1) % n_minor
    F = np.concatenate([np.stack([p, s, q], -1).reshape(-1, 3), np.stack([p, u, s], -1).reshape(-1, 3)])
    V = V.reshape(-1, 3)
    # wind outward: the signed volume must be positive
    a_, b_, c_ = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    if np.einsum("ij,ij->i", a_, np.cross(b_, c_)).sum() < 0:
        F = F[:, ::-1]
    return V, F


def write_stl(path, V, F):
    tri = V[F]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1), 1e-12)[:, None]
    rec = np.zeros(len(F), dtype=[("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")])
    rec["n"], rec["v"] = n, tri
    with open(path, "wb") as out:
        out.write(b"\0" * 80 + np.uint32(len(F)).tobytes() + rec.tobytes())


def chair_step(path):
    """A chair as one exact solid: 46 x 46 mm seat 5 mm thick on four 5 mm
    legs 45 mm long, a back of two posts and four slats up to 100 mm."""
    import cadquery as cq
    w, leg, seat_z, th = 46.0, 5.0, 45.0, 5.0
    s = cq.Workplane("XY").box(w, w, th, centered=(True, True, False)).translate((0, 0, seat_z))
    for x in (-1, 1):
        for y in (-1, 1):
            s = s.union(cq.Workplane("XY").box(leg, leg, seat_z + 0.5, centered=(True, True, False))
                        .translate((x * (w - leg) / 2, y * (w - leg) / 2, 0)))
    top = 100.0
    for x in (-1, 1):
        s = s.union(cq.Workplane("XY").box(leg, leg, top - seat_z - th + 0.5, centered=(True, True, False))
                    .translate((x * (w - leg) / 2, (w - leg) / 2, seat_z + th - 0.5)))
    for k in range(4):
        z = seat_z + th + 12.0 + 10.0 * k
        s = s.union(cq.Workplane("XY").box(w - 2 * leg + 1.0, 3.0, 4.0, centered=(True, True, False))
                    .translate((0, (w - leg) / 2, z)))
    cq.exporters.export(s, str(path))


def _cache_dir():
    d = Path(os.environ.get("STACKMOLD_GAP_CACHE") or Path(tempfile.gettempdir()) / "stackmold-gap-instances")
    d.mkdir(parents=True, exist_ok=True)
    return d


def model_file(name):
    """Path of model `name` (built into the cache folder when it is made here)."""
    if name == "knot":
        p = _cache_dir() / "knot.stl"
        if not p.exists():
            write_stl(p, *knot_mesh())
        return p
    if name == "chair":
        p = _cache_dir() / "chair.step"
        if not p.exists():
            chair_step(p)
        return p
    return {"bunny": MODELS / "bunny.ply", "teapot": MODELS / "teapot.stl", "suzanne": MODELS / "suzanne.ply",
            "featuretype": MODELS / "featuretype.STEP"}[name]


def _extent(model):
    if model.kind == "mesh":
        return np.ptp(model.mesh.vertices, axis=0)
    from StackMold.core.occ import shapes
    lo, hi = shapes.bounds(model.shape)
    return np.asarray(hi) - np.asarray(lo)


def _parts(name, thickness):
    path = model_file(name)
    # min_batch_ml=0: a painted region below a batch stays its own material
    # (the build would give it to its neighbour), so every scheme keeps the
    # multi-material structure the planner is measured on
    opts = Options(repair=True, sheet_thickness=thickness, direction=UP.get(name, (0.0, 0.0, 1.0)),
                   min_batch_ml=0.0)
    parts = pipeline.load_parts([PartSpec(str(path), BASE)], opts)
    size = float(_extent(parts[0]).max())
    if parts[0].kind == "mesh" and abs(size - SIZE) > 0.5 and name != "knot":
        opts = opts.with_(scale=SIZE / size)
        parts = pipeline.load_parts([PartSpec(str(path), BASE)], opts)
    return opts, parts


def _brushes(scheme, parts):
    """The scheme's brushes, in the model's frame (selectors are resolved
    there whatever the cast direction)."""
    m = parts[0]
    if m.kind == "mesh":
        V = m.mesh.vertices
        lo, hi = V.min(0), V.max(0)
    else:
        from StackMold.core.occ import shapes
        lo, hi = (np.asarray(v) for v in shapes.bounds(m.shape))
    mid = 0.5 * (lo + hi)
    size = float((hi - lo).max())
    if scheme == "halves":
        return [Brush(0, brushes.parse(f"x<{mid[0]:.3f}"), SECOND, 2.0, "chord")]
    if scheme == "cap":
        return [Brush(0, brushes.parse("top:30"), SECOND, 2.0, "chord")]
    if scheme == "sphere":
        c = ",".join(f"{v:.3f}" for v in mid)
        return [Brush(0, brushes.parse(f"near:{c}:{0.3 * size:.3f}"), SECOND, 2.0)]
    if scheme == "three":
        return [Brush(0, brushes.parse("top:30"), SECOND, 2.0, "chord"),
                Brush(0, brushes.parse("bottom:25"), THIRD, 2.0, "chord")]
    raise ValueError(scheme)


# name -> (model, scheme, sheet thickness mm)
CASES = {}
for _model in ("knot", "bunny", "chair", "teapot", "suzanne", "featuretype"):
    for _scheme in ("halves", "cap", "sphere", "three"):
        CASES[f"{_model}-{_scheme}"] = (_model, _scheme, 3.0)
for _model in ("knot", "bunny", "chair"):
    for _scheme in ("halves", "three"):
        CASES[f"{_model}-{_scheme}-2mm"] = (_model, _scheme, 2.0)


SLICING = ("layering.py", "slicer.py", "castability.py", "batches.py", "brushes.py", "meshio.py", "model.py")


def _version():
    """Changes when the slicing code does, so the cache never serves stale
    cuts. STACKMOLD_GAP_VERSION names another version's cuts: an older
    planner can then be run on exactly the instances of this one."""
    if os.environ.get("STACKMOLD_GAP_VERSION"):
        return os.environ["STACKMOLD_GAP_VERSION"]
    h = hashlib.sha256()
    for f in sorted((ROOT / "StackMold" / "core").glob("*.py")):
        if f.name in SLICING:
            h.update(f.read_bytes())
    return h.hexdigest()[:12]


def build(name):
    """The layered Instance of case `name` (sliced now)."""
    model, scheme, t = CASES[name]
    opts, parts = _parts(model, t)
    return pipeline.make_instance(parts, _brushes(scheme, parts), (), opts).instance


def instance(name, cache=True):
    if not cache:
        return build(name)
    p = _cache_dir() / f"{name}-{_version()}.json"
    if p.exists():
        return planfile.instance_from_json(json.loads(p.read_text()))
    inst = build(name)
    tmp = p.with_suffix(".tmp")
    tmp.write_text(json.dumps(planfile.instance_to_json(inst)))
    os.replace(tmp, p)
    return inst


def instances(names=None, cache=True):
    """[(name, Instance)] for `names` (default: every case), skipping a case
    whose model cannot be read here (it is printed to stderr)."""
    out = []
    for name in names or CASES:
        try:
            out.append((name, instance(name, cache)))
        except Exception as exc:        # a benchmark lists what it could not build
            print(f"{name}: not built: {exc}", file=sys.stderr)
    return out


if __name__ == "__main__":
    for name, inst in instances(sys.argv[1:] or None):
        n = sum(len(l.elements) for l in inst.layers)
        print(f"{name:24} layers {len(inst.layers):3}  elements {n:4}  materials {len(inst.used_materials())}")
