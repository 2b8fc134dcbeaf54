"""Planar sections of a triangle mesh at many heights at once, vectorised
with numpy: no Python loop over triangles or segments.

1. Every (triangle, plane) pair that crosses is found from the triangles'
   z-ranges (`searchsorted` on the sorted plane heights).
2. A vertex exactly on a plane counts as above it, so each crossing triangle
   has one lone vertex and its two sides at that vertex are cut. The cut
   point is keyed by (plane, the side's two vertex indices): both triangles
   of an edge get the very same point, so loops close exactly.
3. Segments are oriented from the winding (outward surface -> exterior loops
   counter-clockwise seen from +Z), so every cut point starts one segment
   and ends one: a permutation. Its cycles (the loops) are found by pointer
   jumping, the order within a cycle by list ranking.
4. Loops are nested by the even-odd rule within each body (connected piece
   of the mesh), all planes in one spatial-tree query; several bodies in one
   plane combine by the nonzero winding rule (overlapping bodies unite,
   inward-wound cavity shells subtract).

Planes where the mesh is open, non-manifold or wound inconsistently fall back
to GEOS polygonize of that plane's segments (same even-odd rule).
"""

from dataclasses import dataclass, field

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Polygon
from shapely.ops import unary_union

# Cut points are keyed by (plane, vertex pair) as one int64 while that fits;
# beyond it (meshes of ~10^8 vertices) by (plane, mesh edge index).
_PAIR_KEY_LIMIT = 2.0 ** 62

# Lone vertex of a crossing triangle, by the above-pattern a0 + 2 a1 + 4 a2.
_LONE = np.array([-1, 0, 1, 2, 2, 1, 0, -1])


@dataclass
class MeshSections:
    """Sections of one mesh at `z` (in the order given)."""
    z: np.ndarray
    polygons: list                          # [MultiPolygon] per plane
    seg_start: np.ndarray = None            # Kx2 xy, oriented segments of all planes
    seg_end: np.ndarray = None
    seg_triangle: np.ndarray = None         # mesh triangle each segment lies on
    seg_plane: np.ndarray = None            # index into z
    fallback_planes: list = field(default_factory=list)   # planes rebuilt with polygonize

    def segments(self, plane, triangles=None):
        """Segments of one plane as (K,2,2) coordinates, optionally only those
        lying on the given triangles (a face brush)."""
        sel = self.seg_plane == plane
        if triangles is not None:
            sel &= np.isin(self.seg_triangle, np.asarray(triangles, dtype=np.int64))
        return np.stack([self.seg_start[sel], self.seg_end[sel]], axis=1)


def slice_mesh(mesh, z, with_segments=True):
    """Sections of `mesh` (meshio.Mesh) at heights `z` -> MeshSections."""
    z = np.asarray(z, dtype=np.float64).ravel()
    nplanes = len(z)
    order = np.argsort(z, kind="stable")
    zs = z[order]
    V, F = mesh.vertices, mesh.triangles
    empty = MeshSections(z, [MultiPolygon() for _ in range(nplanes)],
                         np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0, np.int64), np.zeros(0, np.int64))
    if len(F) == 0 or nplanes == 0:
        return empty

    Tz = V[:, 2][F]
    # Column-wise min/max: numpy's reduce along a length-3 axis is slow.
    lo = np.searchsorted(zs, np.minimum(np.minimum(Tz[:, 0], Tz[:, 1]), Tz[:, 2]), side="right")
    hi = np.searchsorted(zs, np.maximum(np.maximum(Tz[:, 0], Tz[:, 1]), Tz[:, 2]), side="right")
    cnt = hi - lo
    total = int(cnt.sum())
    if total == 0:
        return empty
    tri = np.repeat(np.arange(len(F)), cnt)
    plane_s = lo[tri] + (np.arange(total) - np.repeat(np.cumsum(cnt) - cnt, cnt))
    p = zs[plane_s]
    above = Tz[tri] >= p[:, None]
    lone = _LONE[above[:, 0] + 2 * above[:, 1] + 4 * above[:, 2]]
    rows = np.arange(total)
    lone_above = above[rows, lone]
    # The cut sides: lone vertex -> next, previous -> lone vertex. A cut
    # point is keyed by (plane, undirected vertex pair), so both triangles of
    # a side get the very same point; only the crossing sides are keyed (no
    # edge table of the whole mesh).
    Ft = F[tri]
    v_lone = Ft[rows, lone]
    v_next = Ft[rows, (lone + 1) % 3]
    v_prev = Ft[rows, (lone + 2) % 3]
    nv = np.int64(max(len(V), 1))
    if nplanes * float(nv) * float(nv) < _PAIR_KEY_LIMIT:
        kx = (plane_s * nv + np.minimum(v_lone, v_next)) * nv + np.maximum(v_lone, v_next)
        ky = (plane_s * nv + np.minimum(v_lone, v_prev)) * nv + np.maximum(v_lone, v_prev)
    else:   # huge meshes: key by mesh edge index instead
        E, side_edge = mesh.edges()
        nE = max(len(E), 1)
        kx = plane_s * nE + side_edge[tri, lone]
        ky = plane_s * nE + side_edge[tri, (lone + 2) % 3]
    start_key = np.where(lone_above, kx, ky)
    end_key = np.where(lone_above, ky, kx)
    keys, first, inv = np.unique(np.concatenate([start_key, end_key]), return_index=True, return_inverse=True)
    a_node, b_node = inv[:total], inv[total:]
    # One point per key, from the two vertices of its side (ordered by index).
    seg_of = first % total
    is_x = (first < total) == lone_above[seg_of]    # the key is the lone->next side
    u = v_lone[seg_of]
    w = np.where(is_x, v_next[seg_of], v_prev[seg_of])
    ia, ib = np.minimum(u, w), np.maximum(u, w)
    node_plane = plane_s[seg_of]
    kz = zs[node_plane]
    va, vb = V[ia], V[ib]
    t = (kz - va[:, 2]) / (vb[:, 2] - va[:, 2])
    pts = va[:, :2] + t[:, None] * (vb[:, :2] - va[:, :2])
    nn = len(keys)

    outs = np.bincount(a_node, minlength=nn)
    ins = np.bincount(b_node, minlength=nn)
    bad_node = (outs != 1) | (ins != 1)
    bad_plane = np.zeros(nplanes, dtype=bool)
    bad_plane[node_plane[bad_node]] = True
    seg_bad = bad_plane[plane_s]

    bodies = mesh.bodies()
    polys_sorted = [[] for _ in range(nplanes)]     # fallback planes: [(body, Polygon)]
    good = ~seg_bad
    P = np.empty(0, dtype=object)
    Pp = Pb = np.zeros(0, dtype=np.int64)
    if good.any():
        P, Pp, Pb = _loops_to_polygons(pts, a_node[good], b_node[good], plane_s[good], bodies[tri[good]], nn)
    fallback = []
    for k in np.flatnonzero(bad_plane):
        sel = plane_s == k
        segs = np.stack([pts[a_node[sel]], pts[b_node[sel]]], axis=1)
        polys_sorted[k] = _polygonize_even_odd(segs, bodies[tri[sel]])
        fallback.append(int(order[k]))

    # A body wound inward (negative volume) is a cavity shell of a solid.
    # (Only several bodies combine by sign; one body needs no volumes.)
    nbodies = int(bodies.max()) + 1
    if nbodies > 1:
        Tv = V[F]
        vol = np.einsum("ij,ij->i", Tv[:, 0], np.cross(Tv[:, 1], Tv[:, 2]))
        body_sign = np.where(np.bincount(bodies, weights=vol) < 0, -1, 1)
    else:
        body_sign = np.ones(1, dtype=np.int64)
    polygons = [None] * nplanes
    if len(P):
        # Planes of one body whose loops all make valid polygons are the
        # polygons themselves: one bulk call for all of them.
        valid = shapely.is_valid(P)
        pairs = np.unique(Pp * nbodies + Pb)
        slow = np.bincount(pairs // nbodies, minlength=nplanes) > 1
        slow |= np.bincount(Pp, weights=~valid, minlength=nplanes) > 0
        fast = ~slow[Pp]
        if fast.any():
            o = np.flatnonzero(fast)
            o = o[np.argsort(Pp[o], kind="stable")]
            ks, dense = np.unique(Pp[o], return_inverse=True)
            for k, mp in zip(ks, shapely.multipolygons(P[o], indices=dense)):
                polygons[order[k]] = mp
        for k in np.flatnonzero(slow):
            sel = np.flatnonzero(Pp == k)
            polygons[order[k]] = _assemble([(int(Pb[i]), P[i]) for i in sel], body_sign)
    for k in range(nplanes):
        if polygons[order[k]] is None:
            polygons[order[k]] = _assemble(polys_sorted[k], body_sign)
    out = MeshSections(z, polygons, fallback_planes=sorted(fallback))
    if with_segments:
        out.seg_start = pts[a_node]
        out.seg_end = pts[b_node]
        out.seg_triangle = tri
        out.seg_plane = order[plane_s]
    return out


def _cycles(succ):
    """Cycle label (smallest member) and position along the cycle, for a
    permutation `succ`, by pointer jumping (log n vectorised rounds)."""
    n = len(succ)
    lab = np.arange(n)
    jump = succ.copy()
    span = 1
    while span < n:
        lab = np.minimum(lab, lab[jump])
        jump = jump[jump]
        span *= 2
        if (lab[succ] == lab).all():
            break   # constant along every cycle: each holds its cycle's minimum
    while not (lab[succ] == lab).all():   # finish (only for very long cycles)
        lab = np.minimum(lab, lab[succ])
    # List ranking: cut each cycle before its root, count steps to the cut.
    root = lab
    nxt = np.where(succ == root, np.arange(n), succ)
    dist = (nxt != np.arange(n)).astype(np.int64)
    while True:
        moving = nxt[nxt] != nxt
        dist = dist + np.where(nxt != np.arange(n), dist[nxt], 0)
        nxt = nxt[nxt]
        if not moving.any():
            break
    return lab, dist


def _loops_to_polygons(pts, a_node, b_node, plane, body, nn):
    """Loops of all planes -> (Polygon array, plane, body), nested by the
    even-odd rule within each plane and body."""
    ns = len(a_node)
    start_of = np.full(nn, -1, dtype=np.int64)
    start_of[a_node] = np.arange(ns)
    succ = start_of[b_node]
    lab, dist = _cycles(succ)
    # Root first (largest distance to the cut), then along the cycle.
    order = np.lexsort((-dist, lab))
    lab_o = lab[order]
    first = np.flatnonzero(np.r_[True, lab_o[1:] != lab_o[:-1]])
    sizes = np.diff(np.r_[first, ns])
    ok = sizes >= 3
    ring_of = np.repeat(np.arange(len(first)), sizes)
    keep = ok[ring_of]
    coords = pts[a_node[order[keep]]]
    none = (np.empty(0, dtype=object), np.zeros(0, np.int64), np.zeros(0, np.int64))
    if len(coords) == 0:
        return none
    nring = int(ok.sum())
    ring_ids = np.repeat(np.arange(nring), sizes[ok])
    ring_plane = plane[order[first[ok]]]
    ring_body = body[order[first[ok]]]
    start = np.r_[0, np.cumsum(sizes[ok])[:-1]]
    depth, par = _nest(coords, ring_ids, start, ring_plane, ring_body)
    # Every even-depth ring is a shell; an odd one is a hole of its parent.
    shell = depth % 2 == 0
    poly_of = np.full(nring, -1, dtype=np.int64)
    poly_of[shell] = np.arange(int(shell.sum()))
    hole = ~shell & (par >= 0)
    poly_of[hole] = poly_of[par[hole]]
    hole &= poly_of >= 0
    use = shell | hole
    # Shell first, then its holes, polygon by polygon (shapely's layout).
    ro = np.flatnonzero(use)
    ro = ro[np.lexsort((~shell[ro], poly_of[ro]))]
    rings = shapely.linearrings(coords, indices=ring_ids)
    polys = shapely.polygons(rings[ro], indices=poly_of[ro])
    si = np.flatnonzero(shell)
    return polys, ring_plane[si], ring_body[si]


def _nest(coords, ring_ids, start, ring_plane, ring_body):
    """Even-odd depth and direct parent (-1: none) of every loop among the
    loops of the same plane and body. The loops of different planes are
    moved apart in x first, so the tree only pairs loops of one plane."""
    n = len(start)
    span = float(np.ptp(coords[:, 0])) + 1.0
    x0 = float(coords[:, 0].min())
    moved = coords.copy()
    moved[:, 0] = (moved[:, 0] - x0) + ring_plane[ring_ids] * (2.0 * span)
    shells = shapely.polygons(shapely.linearrings(moved, indices=ring_ids))
    tree = shapely.STRtree(shells)
    pi, si = tree.query(shapely.points(moved[start]), predicate="within")
    same = (ring_plane[pi] == ring_plane[si]) & (ring_body[pi] == ring_body[si]) & (pi != si)
    pi, si = pi[same], si[same]
    depth = np.bincount(pi, minlength=n)
    par = np.full(n, -1, dtype=np.int64)
    direct = depth[si] == depth[pi] - 1
    par[pi[direct]] = si[direct]
    return depth, par


def _polygonize_even_odd(segs, body):
    """Polygons from loose segments of one plane (open or non-manifold
    meshes): faces of the noded linework, combined by the even-odd rule per
    body, then united."""
    items = []
    for b in np.unique(body):
        lines = shapely.linestrings(segs[body == b])
        lines = lines[~shapely.is_empty(lines)]
        if len(lines) == 0:
            continue
        faces = shapely.get_parts(shapely.polygonize(shapely.get_parts(shapely.union_all(lines))))
        acc = Polygon()
        for f in faces:
            acc = acc.symmetric_difference(Polygon(f.exterior))
        for g in getattr(acc, "geoms", [acc]):
            if isinstance(g, Polygon) and not g.is_empty:
                items.append((int(b), g))
    return items


def _assemble(items, body_sign):
    """One valid MultiPolygon per plane. One body: its even-odd polygons.
    Several: the nonzero winding rule over the bodies (outward bodies count
    +1, inward cavity shells -1), evaluated on the faces of their combined
    outlines, so overlapping bodies unite and cavities stay open."""
    if not items:
        return MultiPolygon()
    polys = [p for _, p in items]
    bad = ~shapely.is_valid(np.array(polys, dtype=object))
    if bad.any():
        polys = [shapely.make_valid(p) if b else p for p, b in zip(polys, bad)]
    bodies = sorted({b for b, _ in items})
    if len(bodies) == 1:
        geom = unary_union(polys) if bad.any() else (MultiPolygon(polys) if len(polys) > 1 else polys[0])
        return as_multipolygon(geom)
    per_body = {b: shapely.union_all([p for (bb, _), p in zip(items, polys) if bb == b]) for b in bodies}
    if all(body_sign[b] > 0 for b in bodies):
        return as_multipolygon(shapely.union_all(list(per_body.values())))
    lines = shapely.union_all([shapely.boundary(g) for g in per_body.values()])
    faces = shapely.get_parts(shapely.polygonize(shapely.get_parts(lines)))
    if len(faces) == 0:
        return MultiPolygon()
    pts = shapely.point_on_surface(faces)
    w = np.zeros(len(faces), dtype=np.int64)
    for b, g in per_body.items():
        w += body_sign[b] * shapely.contains(g, pts)
    keep = faces[w > 0]
    return as_multipolygon(shapely.union_all(keep)) if len(keep) else MultiPolygon()


def as_multipolygon(geom):
    if geom is None or geom.is_empty:
        return MultiPolygon()
    if isinstance(geom, MultiPolygon):
        return geom
    if isinstance(geom, Polygon):
        return MultiPolygon([geom])
    return MultiPolygon([g for g in shapely.get_parts(geom) if isinstance(g, Polygon) and not g.is_empty])
