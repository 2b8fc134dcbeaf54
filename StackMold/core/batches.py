"""Minimum batches (castability.md rule 1, `min_batch_ml`).

A maker mixes at least `min_batch_ml` of a material for a cast; a cast that
needs less wastes the rest and, when it is a few drops, is a sign of a
region the mold cannot really make. Two places keep casts above the batch:

- `absorb_small_regions` (layering, right after the section regularisation,
  before elements are formed): a 3-D region of one material (its pieces
  connected across layers) whose batch, volume x (1 + spillage), is below
  `min_batch_ml` and that is not a whole part becomes the material it shares
  most contact with, when no cast of its material can reach a batch anyway
  (all of that material together is below it). The object's shape does not
  change, only which material fills that region; each absorbed region is
  reported with its volume. A whole part smaller than a batch stays (legal
  and reported: the manual says to mix the minimum batch), and so does a
  region that touches no other material.
- `merge_small_casts` (the planner, on its best cast sequence): a cast below
  the batch joins an earlier or later cast of the same material when every
  cast in between stays feasible and the steps can still be written.

Plain shapely; no FreeCAD.
"""

import time

import shapely
from shapely.geometry import MultiPolygon
from shapely.ops import unary_union

from .model import linked_groups, polygons

CONTACT_TOL = 1e-4     # mm: pieces this close share a boundary


def _mp(g):
    return g if isinstance(g, MultiPolygon) else MultiPolygon(polygons(g))


def _union(geoms):
    geoms = [g for g in geoms if g is not None and not g.is_empty]
    return _mp(unary_union(geoms)) if geoms else MultiPolygon()


def regions_3d(all_regions, eps_area):
    """Connected 3-D regions of each material: [(material, [(layer, piece)])],
    pieces of one material linked when they overlap between neighbouring
    layers (within a layer a material's pieces are already disjoint)."""
    nodes = []            # (layer, material, piece)
    by_layer_mat = {}
    for k, regs in enumerate(all_regions):
        for m, g in regs:
            for p in polygons(g):
                if p.area > eps_area:
                    by_layer_mat.setdefault((k, m), []).append(len(nodes))
                    nodes.append((k, m, p))

    def links():
        for (k, m), ids in by_layer_mat.items():
            for b in by_layer_mat.get((k + 1, m), []):
                pb = nodes[b][2]
                for a in ids:
                    pa = nodes[a][2]
                    if pa.intersects(pb) and pa.intersection(pb).area > eps_area:
                        yield a, b
    groups = linked_groups(len(nodes), links())
    out = []
    for ids in groups:
        m = nodes[ids[0]][1]
        out.append((m, [(nodes[i][0], nodes[i][2]) for i in sorted(ids)]))
    return out


def _contact(pieces, regs, m, t):
    """{other material: contact area in mm^2} of the pieces [(layer, piece)]
    of material m with the other materials: side walls (shared boundary
    length x t) and the faces above and below (overlap with the layers
    next to it)."""
    out = {}
    for k, p in pieces:
        grown = p.buffer(CONTACT_TOL)
        for kk, w in ((k, t), (k - 1, None), (k + 1, None)):
            if not 0 <= kk < len(regs):
                continue
            for other, g in regs[kk].items():
                if other == m or g.is_empty or not grown.intersects(g):
                    continue
                a = grown.intersection(g.boundary).length * w if w else p.intersection(g).area
                if a > 0:
                    out[other] = out.get(other, 0.0) + a
    return out


def absorb_small_regions(all_regions, t, min_batch_ml, spillage=0.15, whole_parts=(), eps_area=1e-6):
    """all_regions: per layer [(material, MultiPolygon)] (regularised).
    `whole_parts`: [(material, {layer: polygon})] of the parts that are by
    themselves below a batch (they stay). -> (regions, absorbed, changed)
    with absorbed [{"material", "into", "ml", "layers": [lo, hi]}] (ml: the
    region's batch) and changed {layer: geometry that changed material}."""
    if min_batch_ml <= 0 or not all_regions:
        return all_regions, [], {}
    factor = t / 1000.0 * (1.0 + spillage)
    # a region is only absorbed while its material's total is below a
    # batch, and totals only grow by absorbing: where every material's
    # total makes a batch (one material always), nothing moves
    first = {}
    for layer in all_regions:
        for m, g in layer:
            first[m] = first.get(m, 0.0) + g.area * factor
    if len(first) < 2 or all(v >= min_batch_ml for v in first.values()):
        return all_regions, [], {}
    regions = regions_3d(all_regions, eps_area)
    total = {}
    for m, pieces in regions:
        total[m] = total.get(m, 0.0) + sum(p.area for _, p in pieces) * factor

    def whole(m, pieces):
        vol = sum(p.area for _, p in pieces)
        for pm, fps in whole_parts:
            if pm != m:
                continue
            inside = sum(p.intersection(fps[k]).area for k, p in pieces if k in fps)
            if inside >= 0.5 * vol:
                return True
        return False

    regs = [{m: _mp(g) for m, g in layer} for layer in all_regions]
    absorbed, changed = [], {}
    for m, pieces in sorted(regions, key=lambda r: sum(p.area for _, p in r[1])):
        ml = sum(p.area for _, p in pieces) * factor
        if ml >= min_batch_ml or total.get(m, 0.0) >= min_batch_ml or whole(m, pieces):
            continue
        contact = _contact(pieces, regs, m, t)
        if not contact:
            continue            # nothing else touches it: an object of its own
        into = max(sorted(contact), key=lambda o: contact[o])
        for k, p in pieces:
            regs[k][m] = _mp(regs[k][m].difference(p))
            regs[k][into] = _union([regs[k].get(into, MultiPolygon()), p])
            changed[k] = _union([changed.get(k, MultiPolygon()), p])
        total[m] -= ml
        total[into] = total.get(into, 0.0) + ml
        ks = [k for k, _ in pieces]
        absorbed.append({"material": m, "into": into, "ml": round(ml, 3), "layers": [min(ks), max(ks)]})
    if not absorbed:
        return all_regions, [], {}
    out = []
    for layer in regs:
        out.append([(m, g) for m, g in sorted(layer.items()) if not g.is_empty])
    return out, absorbed, changed


def absorbed_warning(absorbed, min_batch_ml):
    """One line for the maker naming what changed material and why."""
    parts = [f"{a['ml']:.2g} ml of {a['material']} in layers {a['layers'][0]}-{a['layers'][1]} became {a['into']}"
             if a["layers"][0] != a["layers"][1] else
             f"{a['ml']:.2g} ml of {a['material']} in layer {a['layers'][0]} became {a['into']}"
             for a in absorbed]
    mats = sorted({a["material"] for a in absorbed})
    return (f"regions below the minimum batch of {min_batch_ml:g} ml (and their material nowhere reaches a batch) "
            f"were given to the material they touch most: {'; '.join(parts[:6])}{'...' if len(parts) > 6 else ''}; "
            f"give {', '.join(mats)} more volume (a deeper brush), or a smaller --min-batch if you mix less")


# ------------------------------------------------------------ planner side

def _ml(rel, X, spillage):
    return rel.volume_ml(X) * (1.0 + spillage)


def _feasible(search, seq, start, S0):
    """Phases rebuilt from (material, X) from index `start` on with the
    cured set S0 before them, or None when one of them is infeasible."""
    rel = search.rel
    S, out = S0, []
    hmin = rel.hmin(S)
    for m, X in seq[start:]:
        ph, _ = search.phase(S, X, hmin, m)
        if ph is None:
            return None
        out.append(ph)
        S |= X
        hmin = max(hmin, ph.hmin)
    return out


def merge_small_casts(rel, phases, min_batch_ml, spillage=0.15, deadline=None, build=None):
    """The planner's cast sequence with each cast below the batch joined to
    another cast of the same material where every phase stays feasible
    (and `build`, when given, can write the steps of the result: it raises
    otherwise). Fewer casts never hurt: a merge is kept only when the
    sequence stays valid."""
    if min_batch_ml <= 0 or not phases:
        return phases
    from .planner import Search
    search = Search(rel, deadline if deadline is not None else time.perf_counter() + 1.0)
    best = list(phases)
    changed = True
    while changed:
        changed = False
        if deadline is not None and time.perf_counter() > deadline:
            break
        small = [j for j, p in enumerate(best) if _ml(rel, p.X, spillage) < min_batch_ml]
        for j in sorted(small, key=lambda j: _ml(rel, best[j].X, spillage)):
            pj = best[j]
            # nearest casts of the same material first
            others = sorted((i for i, p in enumerate(best) if i != j and p.material == pj.material),
                            key=lambda i: abs(i - j))
            for i in others:
                if deadline is not None and time.perf_counter() > deadline:
                    return best
                seq = [(p.material, p.X) for p in best]
                # j's elements go with cast i; everything before the first
                # of the two is as it was
                keep = [s for n, s in enumerate(seq) if n != j]
                at = i if i < j else i - 1
                keep[at] = (pj.material, seq[i][1] | seq[j][1])
                start = min(i, j)
                S0 = 0
                for _, X in keep[:start]:
                    S0 |= X
                tail = _feasible(search, keep, start, S0)
                if tail is None:
                    continue
                cand = best[:start] + tail
                if build is not None:
                    try:
                        build(cand)
                    except RuntimeError:
                        continue
                best = cand
                changed = True
                break
            if changed:
                break
    return best
