"""The cast preview: the object as it comes out of the mold, and how far it
lies from the original.

The cast object is, per material, the union of that material's elements
extruded over their layers (the exact section face where slicing kept one):
the stair-stepped solid, in the mold frame. The dissolvable fill is left out
because it is melted out after demolding.

The deviation samples the original surface (mesh vertices and triangle
centres, or a tessellation of the B-rep) in the mold frame; surface of a
part buried inside a later (overriding) B-rep part is not cast and is left
out. A point at height z in layer k is as far from the stair-stepped surface
as the nearer of: the 2D distance from (x, y) to the boundary of the
material regions of layer k (the sheet walls), and the distance to the step
faces in the planes of the layer's top and bottom, which cover where the
material changes between layer k and the one above (resp. below): the
height to the plane where (x, y) is over a step face, and the hypotenuse of
height and horizontal distance beside one.
"""

from dataclasses import dataclass

import numpy as np
import shapely
from shapely.ops import unary_union

# Tessellation tolerance of B-rep surfaces for the deviation samples (mm):
# fine enough that chordal error stays well below any sheet thickness.
SAMPLE_TOLERANCE = 0.05


@dataclass
class Deviation:
    max_mm: float
    where: tuple          # (x, y, z) of the largest deviation, mold frame
    mean_mm: float
    samples: int = 0
    # the part of it rule 1's regularisation at min_feature made (mm), already
    # in max_mm: the instance's elements are the regularised sections
    regularisation_mm: float = 0.0


def _object_materials(inst):
    return sorted({e.material for e in inst.elements() if not inst.is_dissolvable(e.material)})


def cast_solids(layered):
    """[(material, '#rrggbb', OCP solid)] of the cast object in the mold
    frame, one per cast material (dissolvable fill excluded)."""
    from .occ import preview_solids as ps
    inst = layered.instance
    out = []
    for mat in _object_materials(inst):
        prisms = []
        for layer in inst.layers:
            faces = []
            for e in layer.elements:
                if e.material == mat:
                    faces.extend(ps.profile_faces(e.polygon, e.brep))
            prisms.append(ps.layer_prism(faces, layer.z0, layer.z1))
        shape = ps.fuse_all(prisms)
        if shape is None:
            continue
        m = inst.materials.get(mat)
        out.append((mat, getattr(m, "color", None) or "#808080", shape))
    return out


def beside_offset(layered, gap=20.0):
    """X shift that puts the preview beside the mold: the outline width + gap."""
    b = layered.instance.outline.bounds
    return (b[2] - b[0]) + gap if len(b) == 4 else gap


def surface_samples(layered, high_fidelity=()):
    """Points (N x 3) on the original surface, mold frame. Faces listed in
    `high_fidelity` [(part index, [face indices])] are left out: a printed
    insert reproduces them, so they do not stair-step."""
    skip = {p: set(fs) for p, fs in high_fidelity}
    pts, owner = [], []
    for i, m in enumerate(layered.models):
        if m.mesh is not None:
            V = np.asarray(m.mesh.vertices, float)
            T = np.asarray(m.mesh.triangles, np.int64)
            ids = None
        elif m.shape is not None:
            from .occ import preview_solids as ps
            V, T, ids = ps.tessellate(m.shape, SAMPLE_TOLERANCE)
        else:
            continue
        if len(V) == 0:
            continue
        if ids is not None and i in skip:
            keep = ~np.isin(ids, list(skip[i]))
            T = T[keep]
            V = V[np.unique(T)] if len(T) else V[:0]
            if len(V) == 0:
                continue
            pts.append(V)
            owner.append(np.full(len(V), i))
            continue
        pts.append(V)
        owner.append(np.full(len(V), i))
        if len(T):
            pts.append(V[T].mean(axis=1))
            owner.append(np.full(len(T), i))
    if not pts:
        return np.zeros((0, 3))
    P, owner = np.vstack(pts), np.concatenate(owner)
    return P[~_buried(layered.models, P, owner)]


def _buried(models, P, owner):
    """Samples of a part that lie inside a later B-rep part: a later part
    overrides an earlier one where they overlap, so that surface is not cast."""
    out = np.zeros(len(P), bool)
    for j, m in enumerate(models):
        if m.shape is None or m.mesh is not None:
            continue
        cand = np.nonzero((owner < j) & ~out)[0]
        if len(cand) == 0:
            continue
        from .occ import preview_solids as ps
        lo, hi = P[owner == j].min(axis=0), P[owner == j].max(axis=0)
        box = np.all((P[cand] > lo - 1e-6) & (P[cand] < hi + 1e-6), axis=1)
        cand = cand[box]
        out[cand] = ps.inside(m.shape, P[cand])
    return out


def deviation(layered, high_fidelity=(), points=None):
    """Deviation of the stair-stepped cast from the original surface."""
    inst = layered.instance
    P = surface_samples(layered, high_fidelity) if points is None else np.asarray(points, float)
    n = len(inst.layers)
    if n == 0 or len(P) == 0:
        return Deviation(0.0, (0.0, 0.0, 0.0), 0.0, 0,
                         float((getattr(layered, "regularisation", None) or {}).get("max_mm", 0.0) or 0.0))
    mats = _object_materials(inst)
    regions, steps = [], []
    for layer in inst.layers:
        row = []
        for mat in mats:
            polys = [e.polygon for e in layer.elements if e.material == mat]
            # one piece (most layers) needs no union
            g = (polys[0] if len(polys) == 1 else unary_union(polys)) if polys else None
            if g is not None:
                shapely.prepare(g)
            row.append(g)
        regions.append(row)
    # Step faces in the plane between layers k and k + 1: where the material
    # (or its absence) changes from one to the other.
    empty = shapely.Polygon()
    for k in range(n + 1):
        below = regions[k - 1] if k > 0 else [None] * len(mats)
        above = regions[k] if k < n else [None] * len(mats)
        parts = [p for p in (shapely.symmetric_difference(a or empty, b or empty) for a, b in zip(below, above))
                 if not p.is_empty]
        g = (parts[0] if len(parts) == 1 else unary_union(parts)) if parts else empty
        steps.append(None if g.is_empty else g)
    z0 = np.array([l.z0 for l in inst.layers])
    z1 = np.array([l.z1 for l in inst.layers])

    outlines = {}

    def outline(k):
        # the layer's material boundaries, once per layer (dist runs twice)
        if k not in outlines:
            bounds = [g.boundary for g in regions[k] if g is not None and not g.is_empty]
            outlines[k] = None if not bounds else bounds[0] if len(bounds) == 1 else unary_union(bounds)
        return outlines[k]

    def dist(k_of, Q):
        d = np.full(len(Q), np.inf)
        for k in np.unique(k_of):
            sel = np.nonzero(k_of == k)[0]
            x, y, z = Q[sel, 0], Q[sel, 1], Q[sel, 2]
            line = outline(k)
            dk = np.full(len(sel), np.inf)
            if line is not None:
                dk = shapely.distance(line, shapely.points(x, y))
            # Below the first / above the last layer the point is off the stack.
            dk = dk + np.maximum(z0[k] - z, 0.0) + np.maximum(z - z1[k], 0.0)
            pts = shapely.points(x, y)
            for plane, gap in ((k + 1, np.abs(z1[k] - z)), (k, np.abs(z - z0[k]))):
                if steps[plane] is not None:
                    dk = np.minimum(dk, np.hypot(shapely.distance(steps[plane], pts), gap))
            d[sel] = dk
        return d

    lo = np.clip(np.searchsorted(z1, P[:, 2], side="left"), 0, n - 1)
    hi = np.clip(np.searchsorted(z1, P[:, 2], side="right"), 0, n - 1)
    d = dist(lo, P)
    # A point on a layer boundary belongs to both layers: the nearer counts
    # (a corner on the bottom edge of a wider layer is reproduced exactly).
    both = np.nonzero(lo != hi)[0]
    if len(both):
        d[both] = np.minimum(d[both], dist(hi[both], P[both]))
    d = np.where(np.isfinite(d), d, 0.0)
    i = int(np.argmax(d))
    reg = getattr(layered, "regularisation", None) or {}
    return Deviation(float(d[i]), tuple(float(v) for v in P[i]), float(d.mean()), len(P),
                     float(reg.get("max_mm", 0.0) or 0.0))
