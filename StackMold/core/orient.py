"""The cast-direction and sheet-thickness advisor: which way up, and which
stock, gives the fewest casts and cures.

The direction a part happens to be modelled in is often many casts worse
than the best one, so the advisor slices and plans the loaded parts along a
set of candidate directions (the 26 directions of a 3x3x3 grid, the parts'
principal axes, the normals of their largest flat faces, and optionally a
Fibonacci sphere) for each stock thickness, and ranks the results: fewest
casts, then cures, then the time to a finished part plus a user-weighted
deviation from the model.

Work is shared out to a process pool; a candidate whose planner lower bound
is already above the best cast count found so far is not planned at all
(it cannot win), which is most of them on real models. The rest are ranked
on plans made without the castability annotation (sprues and vents change
no step, so casts, cures and times are the same) and a sampled deviation;
only a candidate that is the best so far when its worker is done is kept,
and the one ranked first is then evaluated fully (castability rules, the
deviation on every surface sample) from what its worker kept, split over
the pool: the ranking is the one an exhaustive run gives, and the best's
figures are exact. Parts are loaded and
checked once; each candidate only rotates and re-slices them. Brush
selectors are resolved once, in the model's own frame, so `top:30` paints
the same faces whatever direction is tried.

Plain Python (no FreeCAD); OCP only through the layering of B-rep parts."""

import math
import multiprocessing as mp
import os
import pickle
import time
from dataclasses import dataclass, field, asdict, replace

import numpy as np

from .errors import StackMoldError, ParameterError
from .progress import Cancelled
from .progress import NULL

FORMAT = "stackmold-orient/1"
SAME_DIRECTION_DEG = 0.5       # candidates closer than this are one candidate
FLAT_FACE_SHARE = 0.03         # a flat face counts if it holds this share of the surface area
FLAT_FACES = 6                 # at most this many flat-face normals (each both ways)
CUT_SPEED_MM_S = 15.0          # laser cutting speed in 3 mm plywood, a typical figure
HANDLING_MINUTES = {"cast": 10.0, "add_sheets": 1.0, "remove_sheets": 1.0, "insert_prop": 0.5,
                    "remove_prop": 0.5}   # bench time per operation, besides curing
PREFER_WEIGHT_H_PER_MM = {"speed": 0.0, "balanced": 1.0, "fidelity": 24.0}


@dataclass
class Evaluation:
    """One candidate (direction, thickness) and what its mold costs."""
    direction: tuple
    thickness: float
    sources: tuple = ()           # grid, principal, face, sphere, given
    casts: int = None
    cures: int = None
    sheet_ops: int = None
    prop_ops: int = None
    sheets: int = None
    stack_height_mm: float = None
    max_deviation_mm: float = None
    mean_deviation_mm: float = None
    sampled_deviation_mm: float = None   # max over DEVIATION_SAMPLES points: what the ranking compares
    problems: int = None          # castability rules the plan breaks (None: not checked, see `exact`)
    exact: bool = False           # figures of the full evaluation: castability checked, deviation on every sample
    dissolvable_ml: float = None
    lower_bound: int = None
    proven: bool = False
    pruned: bool = False          # its lower bound was above the best cast count found: not planned
    laser_minutes: float = None
    cure_hours: float = None
    total_hours: float = None
    seconds: float = 0.0
    error: str = ""

    @property
    def planned(self):
        return self.casts is not None

    def to_json(self):
        d = asdict(self)
        d["direction"] = [round(x, 6) for x in self.direction]
        for k in ("stack_height_mm", "max_deviation_mm", "mean_deviation_mm", "sampled_deviation_mm",
                  "dissolvable_ml", "laser_minutes", "cure_hours", "total_hours", "seconds"):
            if d[k] is not None:
                d[k] = round(d[k], 4)
        d["sources"] = list(self.sources)
        return d


@dataclass
class Advice:
    evaluations: list             # ranked: best first
    prefer: str = "balanced"
    seconds: float = 0.0
    jobs: int = 1
    pruned: int = 0
    pareto: list = field(default_factory=list)   # indices into evaluations: casts vs max deviation

    @property
    def best(self):
        return self.evaluations[0] if self.evaluations and self.evaluations[0].planned else None

    def to_json(self):
        return {"format": FORMAT, "prefer": self.prefer, "seconds": round(self.seconds, 3), "jobs": self.jobs,
                "pruned": self.pruned, "best": self.best.to_json() if self.best else None,
                "pareto": self.pareto, "candidates": [e.to_json() for e in self.evaluations]}


# ------------------------------------------------------------- candidates

def _unit(v):
    v = np.asarray(v, dtype=float)
    n = np.linalg.norm(v)
    return v / n if n > 0 else None


def grid_directions():
    """The 26 directions of a 3x3x3 grid."""
    return [(i, j, k) for i in (-1, 0, 1) for j in (-1, 0, 1) for k in (-1, 0, 1) if (i, j, k) != (0, 0, 0)]


def fibonacci_sphere(n):
    """n nearly evenly spread unit vectors."""
    out = []
    golden = math.pi * (3.0 - math.sqrt(5.0))
    for i in range(n):
        z = 1.0 - 2.0 * (i + 0.5) / n
        r = math.sqrt(max(0.0, 1.0 - z * z))
        out.append((r * math.cos(golden * i), r * math.sin(golden * i), z))
    return out


def _surface(models):
    """All parts' triangles (vertices Nx3, triangles Mx3) in the model frame."""
    Vs, Fs, n = [], [], 0
    for m in models:
        if m.kind == "mesh":
            V, F = m.mesh.vertices, m.mesh.triangles
        else:
            from .occ import shapes
            V, F, _ = shapes.tessellate(m.shape, tolerance=0.2, angular=0.5)
        Vs.append(np.asarray(V, float))
        Fs.append(np.asarray(F, np.int64) + n)
        n += len(V)
    if not Vs:
        return np.zeros((0, 3)), np.zeros((0, 3), np.int64)
    return np.vstack(Vs), np.vstack(Fs)


def model_directions(models):
    """[(direction, source)]: the principal axes of the surface (both ways)
    and the normals of its largest flat faces (both ways: a flat face on the
    base plate or as the open top)."""
    V, F = _surface(models)
    if len(F) == 0:
        return []
    T = V[F]
    cross = np.cross(T[:, 1] - T[:, 0], T[:, 2] - T[:, 0])
    area = 0.5 * np.linalg.norm(cross, axis=1)
    ok = area > 0
    T, cross, area = T[ok], cross[ok], area[ok]
    out = []
    c = T.mean(axis=1)
    mean = (c * area[:, None]).sum(0) / area.sum()
    d = c - mean
    cov = (d * area[:, None]).T @ d / area.sum()
    _, vecs = np.linalg.eigh(cov)
    for i in range(3):
        out += [(tuple(vecs[:, i]), "principal"), (tuple(-vecs[:, i]), "principal")]
    normals = cross / (2.0 * area[:, None])
    key = np.round(normals, 3)
    groups, inv = np.unique(key, axis=0, return_inverse=True)
    sums = np.bincount(inv.ravel(), weights=area)
    for g in np.argsort(-sums)[:FLAT_FACES]:
        if sums[g] < FLAT_FACE_SHARE * area.sum():
            break
        nrm = _unit(groups[g])
        if nrm is not None:
            out += [(tuple(nrm), "face"), (tuple(-nrm), "face")]
    return out


def candidates(models, sphere=0, given=None, kinds=None):
    """[(unit direction, (sources...))], near-duplicates merged. `kinds`:
    the sources to draw on ("grid", "principal", "face", "sphere"; default
    all); the given direction is always one."""
    raw = [(d, "grid") for d in grid_directions()] + model_directions(models)
    raw += [(d, "sphere") for d in fibonacci_sphere(sphere)]
    if kinds is not None:
        raw = [(d, src) for d, src in raw if src in set(kinds)]
    if given is not None:
        raw.insert(0, (given, "given"))
    cos_same = math.cos(math.radians(SAME_DIRECTION_DEG))
    out = []
    for d, src in raw:
        u = _unit(d)
        if u is None:
            continue
        for i, (v, srcs) in enumerate(out):
            if float(np.dot(u, v)) >= cos_same:
                if src not in srcs:
                    out[i] = (v, srcs + (src,))
                break
        else:
            out.append((u, (src,)))
    return [(tuple(float(x) for x in v), s) for v, s in out]


# ------------------------------------------------------------- evaluation

DEVIATION_SAMPLES = 2000      # surface points per candidate; the chosen one is measured on all of them


def _samples(layered, samples):
    """Surface points for the deviation: `samples` of them drawn with a
    fixed seed (the same ones for every candidate), or all (0)."""
    from . import preview
    P = preview.surface_samples(layered)
    if samples and len(P) > samples:
        P = P[np.random.default_rng(0).choice(len(P), samples, replace=False)]
    return P


def _figures(ev, layered, plan_, samples=DEVIATION_SAMPLES):
    from . import preview
    inst = plan_.instance
    s = plan_.summary
    ev.casts, ev.cures = s["casts"], s["cures"]
    ev.sheet_ops, ev.prop_ops = s["sheet_ops"], s["prop_ops"]
    ev.lower_bound, ev.proven = s["lower_bound_casts"], bool(s["optimal"])
    ev.sheets = len(inst.layers)
    ev.stack_height_mm = ev.sheets * inst.sheet_thickness
    t = inst.sheet_thickness
    ev.dissolvable_ml = sum(e.area for e in inst.elements() if inst.is_dissolvable(e.material)) * t / 1000.0
    # cut length: every sheet's outline and cavity edges, and every prop's outline
    cut = 0.0
    for k, layer in enumerate(inst.layers):
        cut += inst.outline.length + inst.cavity(k).boundary.length
    els = inst.element_map()
    cut += sum(els[st["element"]].polygon.length for st in plan_.steps if st["op"] == "insert_prop"
               and st.get("element") in els)
    ev.laser_minutes = cut / CUT_SPEED_MM_S / 60.0
    cure_min = sum(float(st.get("minutes", 0)) for st in plan_.steps if st["op"] == "cure")
    handling = sum(HANDLING_MINUTES.get(st["op"], 0.0) for st in plan_.steps)
    ev.cure_hours = cure_min / 60.0
    ev.total_hours = (cure_min + handling + ev.laser_minutes) / 60.0
    dv = preview.deviation(layered, points=_samples(layered, samples))
    ev.max_deviation_mm, ev.mean_deviation_mm = dv.max_mm, dv.mean_mm
    ev.sampled_deviation_mm = dv.max_mm


def _castability(ev, plan_, opts):
    """The castability rules on a plan made without them (the planner's own
    annotate step, on the same steps): sprues, vents and what is broken."""
    from . import castability
    th = castability.thresholds({k: getattr(opts, k) for k in castability.THRESHOLDS})
    problems = castability.annotate(plan_, th, vent_diameter=opts.vent_diameter, spillage=opts.spillage)
    ev.problems = len(problems)
    if problems:
        ev.proven = False     # as the planner says: a mold-model/1 fallback, not the proven optimum
    return problems


def _exactly(ev, layered, plan_, opts, annotated):
    """The full figures of a candidate that may be the best: castability
    checked and the deviation measured on every surface sample. The ranking
    keeps comparing the sampled deviation, so it does not change."""
    from . import preview
    if not annotated:
        _castability(ev, plan_, opts)
    dv = preview.deviation(layered, points=_samples(layered, 0))
    ev.max_deviation_mm, ev.mean_deviation_mm = dv.max_mm, dv.mean_mm
    ev.exact = True


def evaluate(models, brushes, components, options, direction, thickness, sources=(), best_casts=None,
             time_limit=None, samples=DEVIATION_SAMPLES, screen=False, best_key=None, prefer="balanced", keep=None):
    """One candidate: slice, bound, and plan unless its bound is above
    `best_casts` (a shared value, or an int, or None).

    `screen`: plan without the castability annotation (sprues, vents: the
    same steps, so the same casts, cures and times) for ranking; `best_key`
    (a shared best rank key, see _BestKey) then says whether this candidate
    is the best so far, and only then is it evaluated fully (_exactly), or,
    given a list `keep`, its (layered, plan, options) are put there for the
    caller to finish. Without `best_key` a screened candidate is left screened."""
    from . import pipeline, planner, bounds
    from .relations import Relations
    t0 = time.perf_counter()
    ev = Evaluation(tuple(direction), float(thickness), tuple(sources))
    opts = options.with_(direction=tuple(direction), rotation=None, sheet_thickness=float(thickness))
    if time_limit is not None:
        opts = opts.with_(time_limit=float(time_limit))
    try:
        layered = pipeline.make_instance(models, brushes, components, opts)
        inst = layered.instance
        ev.sheets = len(inst.layers)
        ev.stack_height_mm = ev.sheets * inst.sheet_thickness
        best = _read(best_casts)
        rel = Relations(inst)        # built once: the bound and the planner share it
        if best is not None:
            # the cheap proven bounds first: no plan when they cannot win
            ev.lower_bound, _ = bounds.root_bound(
                rel, planner.Search(rel, time.perf_counter() + opts.time_limit).lower_bound(0), 0.0)
        if best is not None and ev.lower_bound > best:
            ev.pruned = True
        else:
            plan_ = planner.plan(inst, time_limit=opts.time_limit, seed=opts.seed,
                                 castability={k: getattr(opts, k) for k in pipeline.THRESHOLDS},
                                 vent_diameter=opts.vent_diameter, spillage=opts.spillage, annotate=not screen,
                                 relations=rel)
            if not screen:
                ev.problems = len(plan_.summary.get("castability_problems", ()))
            _figures(ev, layered, plan_, samples)
            _lower(best_casts, ev.casts)
            if best_key is not None and best_key.offer(rank_key(ev, prefer)):
                if keep is not None:
                    keep.append((layered, plan_, opts))
                else:
                    _exactly(ev, layered, plan_, opts, annotated=not screen)
    except StackMoldError as exc:
        ev.error = str(exc)
    except Exception as exc:      # one direction's fault must not end the search: it is listed with its cause
        ev.error = f"this direction could not be sliced or planned ({type(exc).__name__}: {exc})"
    ev.seconds = time.perf_counter() - t0
    return ev


def _read(best):
    if best is None or isinstance(best, int):
        return best
    v = best.value
    return None if v < 0 else v


def _lower(best, casts):
    if best is None or isinstance(best, int):
        return
    with best.get_lock():
        if best.value < 0 or casts < best.value:
            best.value = casts


class _LocalBest:
    """The best cast count so far in one process (the pool shares an mp.Value
    with the same two members)."""
    def __init__(self):
        self.value = -1

    def get_lock(self):
        import contextlib
        return contextlib.nullcontext()


class _BestKey:
    """The best rank key found so far, shared by the pool's workers (an
    mp.Array of three doubles, or a plain list in one process)."""
    def __init__(self, ctx=None):
        inf = float("inf")
        self.key = ctx.Array("d", [inf, inf, inf]) if ctx is not None else [inf, inf, inf]

    def offer(self, key):
        """True when `key` (a planned candidate's rank_key) is at least as
        good as every one offered before; it becomes the best."""
        k = tuple(float(x) for x in key[1:])
        lock = self.key.get_lock() if hasattr(self.key, "get_lock") else None
        if lock is None:
            return self._offer(k)
        with lock:
            return self._offer(k)

    def _offer(self, k):
        if k <= tuple(self.key[:]):
            self.key[:] = list(k)
            return True
        return False


# What every candidate shares. Spawned workers (see advise) get the parts
# once, in their initializer, as plain data: meshes as arrays, B-reps as BREP text.
_JOB = {}


def _work(item):
    """-> (index, Evaluation, what the best so far needs to be finished: its
    (layered, plan, options), pickled in a worker, or None)."""
    i, direction, thickness, sources = item
    j = _JOB
    keep = []
    ev = evaluate(j["models"], j["brushes"], j["components"], j["options"], direction, thickness, sources,
                  j["best"], j["time_limit"], j["samples"], screen=j["screen"], best_key=j["best_key"],
                  prefer=j["prefer"], keep=keep)
    if not keep:
        return i, ev, None
    if not j.get("worker"):
        return i, ev, keep[0]
    try:
        return i, ev, pickle.dumps(keep[0], protocol=pickle.HIGHEST_PROTOCOL)
    except Exception:
        # B-rep parts (OCCT shapes) do not pickle: this worker finishes it now
        _exactly(ev, *keep[0], annotated=not j["screen"])
        return i, ev, None


# The best candidate's full evaluation, in parts the pool runs side by side:
# the castability rules on its plan, and its deviation on every surface
# sample in FINISH_SPLIT shares (the largest of the shares' maxima is the max).
FINISH_SPLIT = 2


def _finish_part(task):
    what, kept, share = task
    layered, plan_, opts = pickle.loads(kept) if isinstance(kept, bytes) else kept
    if what == "castability":
        ev = Evaluation((0.0, 0.0, 1.0), 0.0)
        _castability(ev, plan_, opts)
        return what, ev.problems
    from . import preview
    P = _samples(layered, 0)[share::FINISH_SPLIT]
    if len(P) == 0:
        return what, (0.0, 0.0, 0)
    dv = preview.deviation(layered, points=P)
    return what, (dv.max_mm, dv.mean_mm, len(P))


def _finish(ev, kept, screen, run=map):
    """The best candidate evaluated fully from what its worker kept (`run`:
    the pool's map, or the built-in one)."""
    tasks = ([("castability", kept, 0)] if screen else []) + [("deviation", kept, k) for k in range(FINISH_SPLIT)]
    worst, total, n = 0.0, 0.0, 0
    for what, out in run(_finish_part, tasks):
        if what == "castability":
            ev.problems = out
            if out:
                ev.proven = False
        else:
            worst, total, n = max(worst, out[0]), total + out[1] * out[2], n + out[2]
    if n:
        ev.max_deviation_mm, ev.mean_deviation_mm = worst, total / n
    ev.exact = True


def _portable(models):
    out = []
    for m in models:
        if m.kind == "mesh":
            out.append(m)
        else:
            from .occ import shapes
            out.append(replace(m, shape=shapes.to_brep_text(m.shape)))
    return out


def _init(best, best_key, models, job):
    for m in models:
        if m.kind != "mesh" and isinstance(m.shape, str):
            from .occ import shapes
            m.shape = shapes.from_brep_text(m.shape)
    _JOB.update(job, models=models, best=best, best_key=best_key, worker=True)


def rank_key(ev, prefer="balanced"):
    w = PREFER_WEIGHT_H_PER_MM[prefer]
    if not ev.planned:
        # unplanned last: pruned ones by their bound, failed ones at the very end
        return (1 if ev.pruned else 2, ev.lower_bound if ev.lower_bound is not None else 1 << 30, 0.0, 0.0)
    # the sampled deviation, the same for every candidate (the best's exact one is measured on all samples)
    dev = ev.sampled_deviation_mm if ev.sampled_deviation_mm is not None else ev.max_deviation_mm
    return (0, ev.casts, ev.cures, ev.total_hours + w * (dev or 0.0))


def pareto(evals):
    """Indices of the planned evaluations no other beats on both casts and max deviation."""
    pts = [(i, e.casts, e.max_deviation_mm) for i, e in enumerate(evals) if e.planned]
    out = []
    for i, c, d in pts:
        if not any((c2 <= c and d2 <= d) and (c2 < c or d2 < d) for _, c2, d2 in pts):
            out.append(i)
    return out


def resolve_brushes(models, brushes):
    """Brush selectors resolved once, in the model's own frame (as every
    slicing resolves them), so the candidates do not resolve them again."""
    from .layering import _resolve_brushes, _lowest_z
    return _resolve_brushes(models, brushes, _lowest_z(models))[0]


def advise(models, brushes=(), components=(), options=None, thicknesses=None, sphere=0, jobs=None,
           prefer="balanced", time_limit=None, prune=True, given=None, progress=NULL, screen=True,
           samples=DEVIATION_SAMPLES, kinds=None):
    """-> Advice: every candidate direction x thickness, ranked.

    `time_limit`: the planner's per candidate (default: the options' own,
    at most 2 s); `prune=False` plans every candidate (the exhaustive
    reference the pruning is measured against). `screen`: rank on plans
    without the castability annotation (the same casts, cures and times)
    and evaluate fully only each candidate that is the best so far when it
    is done, so the best's figures are exact; `screen=False` evaluates
    every candidate fully (the reference the screening is measured against).
    `samples`: surface points the ranking compares deviations on.
    `kinds`: which candidate sources to try (see candidates; default all)."""
    from .options import Options
    if prefer not in PREFER_WEIGHT_H_PER_MM:
        raise ParameterError(f"--prefer '{prefer}' is not one of {', '.join(PREFER_WEIGHT_H_PER_MM)}",
                             "use speed, balanced or fidelity")
    options = (options or Options()).checked()
    thicknesses = [float(t) for t in (thicknesses or [options.sheet_thickness])]
    for t in thicknesses:
        options.with_(sheet_thickness=t).checked()
    models = list(models)
    brushes = resolve_brushes(models, list(brushes))
    tl = min(options.time_limit, 2.0) if time_limit is None else float(time_limit)
    dirs = candidates(models, sphere, given, kinds)
    items = [(i, d, t, s) for i, (t, (d, s)) in enumerate((t, ds) for t in thicknesses for ds in dirs)]
    jobs = max(1, min(jobs or os.cpu_count() or 1, len(items)))
    t0 = time.perf_counter()
    progress.stage("orienting", total=len(items))
    results = [None] * len(items)
    job = dict(brushes=brushes, components=list(components), options=options, time_limit=tl, screen=bool(screen),
               prefer=prefer, samples=int(samples))
    _JOB.update(job, models=models, worker=False)
    kept = {}                 # index -> what its worker kept, for each candidate that was the best so far

    def take(i, ev, k):
        results[i] = ev
        if k is not None:
            kept[i] = k
            # only the best so far (and ties) can be ranked first: let the rest go
            key = rank_key(ev, prefer)
            for j in [j for j in kept if rank_key(results[j], prefer) > key]:
                del kept[j]

    def finish(ranked, run=map):
        top = ranked[0] if ranked else None
        if top is not None and top.planned and not top.exact:
            i = next(j for j, e in enumerate(results) if e is top)
            if i in kept:
                _finish(top, kept[i], bool(screen), run)
    if jobs > 1:
        # fork is quick and safe while OCCT is not loaded (mesh parts); with
        # OCCT's threads in the process a fork can deadlock, so spawn then
        import sys
        forkable = "fork" in mp.get_all_start_methods() and not any(m.startswith("OCP") for m in sys.modules)
        ctx = mp.get_context("fork" if forkable else "spawn")
        best = ctx.Value("i", -1) if prune else None
        pool = ctx.Pool(jobs, initializer=_init,
                        initargs=(best, _BestKey(ctx), models if forkable else _portable(models), job))
        try:
            for n, (i, ev, k) in enumerate(pool.imap_unordered(_work, items), 1):
                take(i, ev, k)
                if progress.report(n, _label(ev)) is False:
                    raise Cancelled()
            ranked = sorted(results, key=lambda e: rank_key(e, prefer))
            finish(ranked, pool.map)
            pool.close()
        except BaseException:
            pool.terminate()      # cancel: no worker is left running
            raise
        finally:
            pool.join()
    else:
        _JOB["best"] = _LocalBest() if prune else None
        _JOB["best_key"] = _BestKey()
        for n, item in enumerate(items, 1):
            i, ev, k = _work(item)
            take(i, ev, k)
            if progress.report(n, _label(ev)) is False:
                raise Cancelled()
        ranked = sorted(results, key=lambda e: rank_key(e, prefer))
        finish(ranked)
    if ranked and ranked[0].planned and not ranked[0].exact:
        # nothing kept of it (it was not the best when done: a tie, or a
        # worker's failure): its full evaluation now, with the same sampled deviation
        top = ranked[0]
        exact = evaluate(models, brushes, list(components), options, top.direction, top.thickness, top.sources,
                         None, tl, int(samples), best_key=_BestKey(), prefer=prefer)
        if exact.planned and exact.casts == top.casts and exact.exact:
            exact.seconds += top.seconds
            ranked[0] = exact
    adv = Advice(ranked, prefer, time.perf_counter() - t0, jobs, sum(1 for e in ranked if e.pruned))
    adv.pareto = pareto(ranked)
    if adv.best is None:
        errors = sorted({e.error for e in ranked if e.error})
        raise ParameterError("no candidate cast direction gives a mold" +
                             (f": {errors[0]}" if errors else ""),
                             "check the parts, or give a cast direction with --direction")
    return adv


def choice_record(adv, ev):
    """How a chosen candidate compared, for the plan summary's
    "orientation" (what the report and manual say): its direction, casts
    and cures, its rank among the candidates, the best's casts, what +Z
    needs, and what the direction it replaces (the candidate "given") needs."""
    def need(e):
        return None if e is None else e.casts if e.planned else e.lower_bound

    plus_z = next((e for e in adv.evaluations if e.direction == (0.0, 0.0, 1.0)
                   and e.thickness == ev.thickness), None)
    given = next((e for e in adv.evaluations if "given" in e.sources and e.thickness == ev.thickness), None)
    rec = {"chosen": [round(x, 6) for x in ev.direction], "casts": ev.casts if ev.planned else None,
           "cures": ev.cures if ev.planned else None, "candidates": len(adv.evaluations),
           "rank": next(i for i, e in enumerate(adv.evaluations, 1) if e is ev),
           "best_casts": adv.best.casts if adv.best else None,
           "plus_z_casts": need(plus_z), "plus_z_planned": bool(plus_z and plus_z.planned)}
    if given is not None:
        rec.update(previous=[round(x, 6) for x in given.direction], previous_casts=need(given),
                   previous_planned=bool(given.planned))
    return rec


def _label(ev):
    d = ",".join(f"{x:.2f}" for x in ev.direction)
    return f"{d} @ {ev.thickness:g} mm: " + (f"{ev.casts} casts" if ev.planned else
                                             "pruned" if ev.pruned else "no mold")


# ------------------------------------------------------------- reporting

def table(adv, limit=None):
    """The ranked candidates as text."""
    head = (f"{'#':>3} {'direction':>22} {'mm':>4} {'casts':>5} {'cures':>5} {'props':>5} {'sheets':>6} "
            f"{'height':>7} {'maxdev':>7} {'wax ml':>7} {'laser min':>9} {'total h':>8}  proven")
    rows = [head]
    for i, e in enumerate(adv.evaluations[:limit] if limit else adv.evaluations, 1):
        d = "(" + ", ".join(f"{x:+.3f}" for x in e.direction) + ")"
        if e.planned:
            rows.append(f"{i:>3} {d:>22} {e.thickness:>4g} {e.casts:>5} {e.cures:>5} {e.prop_ops:>5} "
                        f"{e.sheets:>6} {e.stack_height_mm:>7.1f} {e.max_deviation_mm:>7.2f} "
                        f"{e.dissolvable_ml:>7.1f} {e.laser_minutes:>9.1f} {e.total_hours:>8.1f}  "
                        f"{'yes' if e.proven else f'gap {e.casts - e.lower_bound}'}")
        elif e.pruned:
            rows.append(f"{i:>3} {d:>22} {e.thickness:>4g} {'>=' + str(e.lower_bound):>5}   (not planned: "
                        f"its lower bound is above the best)")
        else:
            rows.append(f"{i:>3} {d:>22} {e.thickness:>4g}     -   {e.error[:70]}")
    return "\n".join(rows)


def _polar(d, c, R):
    """Chart position of a direction: the distance from the centre is its
    angle from +Z (0 at the centre, horizontal on the dashed ring, -Z on the
    outer ring), the angle is its azimuth."""
    x, y, z = d
    r = R * math.acos(max(-1.0, min(1.0, z))) / math.pi
    az = math.atan2(y, x)
    return c + r * math.cos(az), c - r * math.sin(az)


def chart_svg(adv, size=360):
    """Casts per direction as a polar chart seen from above (+Z up, the
    upper hemisphere inside the circle's inner half, the lower outside),
    each candidate a dot coloured by its cast count: a small SVG for the
    report, the manual and the workbench."""
    planned = [e for e in adv.evaluations if e.planned]
    if not planned:
        return ""
    lo = min(e.casts for e in planned)
    hi = max(e.casts for e in planned)
    c = size / 2.0
    R = size * 0.42
    parts = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{size}" height="{size + 30}" '
             f'viewBox="0 0 {size} {size + 30}" font-family="sans-serif" font-size="11">',
             f'<rect width="100%" height="100%" fill="#ffffff"/>',
             f'<circle cx="{c}" cy="{c}" r="{R}" fill="none" stroke="#999"/>',
             f'<circle cx="{c}" cy="{c}" r="{R / 2}" fill="none" stroke="#ccc" stroke-dasharray="3,3"/>',
             f'<text x="{c + 3}" y="{c - R / 2 - 3}" fill="#777">horizontal</text>',
             f'<text x="{c + 3}" y="{c - 3}" fill="#777">+Z</text>',
             f'<text x="{c - 40}" y="{c - R - 4}" fill="#777">-Z (outer ring)</text>']
    best = adv.best
    for e in adv.evaluations:
        if e.pruned and e.lower_bound is not None:   # not planned: its bound was already worse
            px, py = _polar(e.direction, c, R)
            parts.append(f'<circle cx="{px:.1f}" cy="{py:.1f}" r="6" fill="#eee" stroke="#aaa">'
                         f'<title>at least {e.lower_bound} casts (not planned)</title></circle>')
    for e in sorted(planned, key=lambda e: -e.casts):
        x, y, z = e.direction
        px, py = _polar(e.direction, c, R)
        f = 0.0 if hi == lo else (e.casts - lo) / (hi - lo)
        col = f"#{int(40 + 200 * f):02x}{int(170 - 120 * f):02x}{int(90 - 40 * f):02x}"
        ring = ' stroke="#000" stroke-width="2"' if e is best else ""
        parts.append(f'<circle cx="{px:.1f}" cy="{py:.1f}" r="7" fill="{col}"{ring}>'
                     f'<title>{x:+.2f},{y:+.2f},{z:+.2f} at {e.thickness:g} mm: {e.casts} casts</title></circle>')
        parts.append(f'<text x="{px:.1f}" y="{py + 3.5:.1f}" text-anchor="middle" font-size="8" '
                     f'fill="#fff">{e.casts}</text>')
    parts.append(f'<text x="8" y="{size + 12}">casts per cast direction; grey: not planned (its bound was worse)'
                 f'</text>')
    parts.append(f'<text x="8" y="{size + 26}">best, ringed: {best.casts} casts along '
                 f'{best.direction[0]:+.2f},{best.direction[1]:+.2f},{best.direction[2]:+.2f}</text>')
    parts.append("</svg>")
    return "\n".join(parts)
