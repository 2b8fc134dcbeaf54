"""What the demo's fixture and printed insert do to the mold, measured on
the built parts (works on any StackMold version on sys.path):

    PYTHONPATH=/usr/lib/freecad-python3/lib .venv/bin/python tests/benchmarks/occupants_demo.py

Prints, for the figurine demo (its LED and insert as `stackmold demo` adds
them): the LED point's depth under the outer surface, the holder's overlap
with the object and with the props placed when it goes in, whether it rests
on a sheet, the widest pour opening of every cast poured with it in place,
and for each printed insert its shells, zero-area triangles, volume inside
the object, overlaps with props and the holder, and the step placing it.
"""

import os
import sys
import tempfile

import numpy as np
from shapely.geometry import Polygon
from shapely.ops import polylabel, unary_union

from StackMold import cli
from StackMold.core import examples, pipeline, verify
from StackMold.core.fabrication import inserts as INS
from StackMold.core.occ import solids as S
from StackMold.core.occ.section import section


class Args:
    component = cli.DEMO_EXTRAS["figurine"]["component"]
    insert = cli.DEMO_EXTRAS["figurine"]["insert"]


def footprints(shape, inst):
    out = {}
    b = S.bbox(shape)
    for layer in inst.layers:
        lo, hi = max(b[2], layer.z0), min(b[5], layer.z1)
        if hi - lo <= 1e-3:
            continue
        polys = [p for z in (lo + 0.02, 0.5 * (lo + hi), hi - 0.02) for p in section(shape, z).polygons]
        if polys:
            out[layer.index] = unary_union(polys).buffer(0)
    return out, b


def widest(region):
    """Diameter of the largest disc in a region (0 if empty)."""
    best = 0.0
    for p in getattr(region, "geoms", [region]):
        if isinstance(p, Polygon) and p.area > 1e-6:
            c = polylabel(p, tolerance=0.02)
            best = max(best, 2 * p.exterior.distance(c) if not p.interiors else
                       2 * min([p.exterior.distance(c)] + [h.distance(c) for h in p.interiors]))
    return best


def common_volume(a, bs):
    tot = 0.0
    for s in S.solids_of(a):
        for b in bs:
            for t in S.solids_of(b):
                try:
                    tot += S.volume(S.common(s, t))
                except Exception:
                    pass
    return tot


def stl_report(path):
    from StackMold.core import meshio
    with open(path, "rb") as f:
        data = f.read()
    n = int(np.frombuffer(data[80:84], "<u4")[0])
    v = np.frombuffer(data[84:84 + 50 * n], dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]))["v"]
    area = 0.5 * np.linalg.norm(np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]), axis=1)
    m = meshio.read_mesh(path)
    rep = meshio.check_mesh(m, intersections=False)
    return n, int((area < 1e-9).sum()), rep.bodies, rep.open_edges, rep.nonmanifold_edges


def main():
    ex = examples.get("figurine")
    opts = ex.options.checked()
    models = pipeline.load_parts(ex.parts, opts)
    try:
        comps = cli._components(Args)
        lay = pipeline.make_instance(models, ex.brushes, comps, opts)
    except Exception as exc:
        print(f"component refused: {exc}")
        return 1
    inst = lay.instance
    hf = cli._inserts(Args, lay)
    if hasattr(INS, "insert_occupants"):
        INS.insert_occupants(lay, hf, opts)
    plan = pipeline.plan(inst, opts)
    print(f"plan: {verify.verify(plan).describe()}")
    mold = pipeline.make_parts(plan, lay, opts, high_fidelity=hf)
    objects = [m.shape for m in lay.models]
    t = inst.sheet_thickness
    spec = lay.components[0]
    p, nv = np.array(spec.point), np.array(spec.normal)
    def point_inside(shape, q):
        from OCP.BRepClass3d import BRepClass3d_SolidClassifier
        from OCP.TopAbs import TopAbs_IN, TopAbs_ON
        from OCP.gp import gp_Pnt
        return BRepClass3d_SolidClassifier(shape, gp_Pnt(*map(float, q)), 1e-6).State() in (TopAbs_IN, TopAbs_ON)
    depth = 0.0
    while depth < 20 and any(point_inside(o, p + (depth + 0.01) * nv) for o in objects):
        depth += 0.01
    print(f"LED {spec.id} at {tuple(round(float(x), 2) for x in p)} axis {tuple(round(float(x), 2) for x in nv)}: "
          f"{depth:.2f} mm under the outer surface along its axis")
    fx = next(iter(mold.fixtures.values()))
    holder = fx.shape
    fps, hb = footprints(holder, inst)
    print(f"holder {fx.id}: {S.volume(holder):.0f} mm³, z {hb[2]:.2f}..{hb[5]:.2f}, layers {sorted(fps)}")
    print(f"  inside the object: {common_volume(holder, objects):.0f} mm³ "
          f"(component body inside: {common_volume(fx.body, objects):.0f} mm³)")
    bottom = min(fps) if fps else None
    on_face = bottom is not None and abs(hb[2] - inst.layers[bottom].z0) < 1e-3
    rests = bottom is not None and bottom > 0 and fps[bottom].intersection(inst.sheet(bottom - 1)).area > 0.01
    print(f"  bottom at a sheet face: {on_face}; rests on sheet {bottom - 1 if bottom else '-'}: {rests or bottom == 0}")
    # the state when it goes in and the casts poured with it
    ids = {fx.id, fx.component}
    at = next(i for i, s in enumerate(plan.steps) if s.get("id") in ids)
    states = verify.replay(plan)
    st = states[at]["status"]
    els = {e.id: e for e in inst.elements()}
    coll = []
    for eid, s in st.items():
        e = els[eid]
        if s == "prop" and e.layer in fps:
            a = fps[e.layer].intersection(e.polygon).area
            if a > 1e-3:
                coll.append((eid, a * t))
    print(f"  placed at step {at + 1}; collides with props: " +
          (", ".join(f"{eid} {v:.0f} mm³" for eid, v in coll) if coll else "none"))
    sheets = 0
    for i, s in enumerate(plan.steps[:at + 1]):
        sheets = states[i]["sheets"]
    for i in range(at + 1, len(plan.steps)):
        s = plan.steps[i]
        if s["op"] != "cast":
            continue
        H = states[i - 1]["sheets"]
        top = [els[e].polygon for e in s["elements"] if els[e].layer == H - 1]
        region = unary_union(top) if top else Polygon()
        for eid, stt in states[i - 1]["status"].items():
            if els[eid].layer >= H and stt != "empty":
                region = region.difference(els[eid].polygon)
        free = widest(region)
        cover = unary_union([g for k, g in fps.items() if k >= H - 1]) if fps else Polygon()
        with_fx = region.difference(cover)
        # and the printed inserts placed before this cast (all of them when no step places them)
        ins = []
        for part in mold.by_kind("insert"):
            k_in = next((j for j, x in enumerate(plan.steps) if x.get("id") == part.id), None)
            if k_in is None or k_in < i:
                f2, b2 = footprints(part.shape, inst)
                ins += [g for k, g in f2.items() if k >= H - 1]
                top_z = inst.layers[-1].z1
                if b2[5] > top_z + 0.1:
                    ins += list(section(part.shape, 0.5 * (top_z + b2[5])).polygons)
        with_all = with_fx.difference(unary_union(ins)) if ins else with_fx
        print(f"  cast at step {i + 1} ({s['material']}): top layer {H - 1}, open {region.area:.1f} mm² "
              f"(widest opening {free:.1f} mm) -> with the holder {with_fx.area:.1f} mm² "
              f"(widest {widest(with_fx):.1f} mm), and the inserts {with_all.area:.1f} mm² "
              f"(widest {widest(with_all):.1f} mm)")
    head = [m for m in objects]
    for part in mold.by_kind("insert"):
        sh = part.shape
        v = S.volume(sh)
        inside = common_volume(sh, head)
        ifps, _ = footprints(sh, inst)
        step = next((i for i, s in enumerate(plan.steps) if s.get("id") == part.id), None)
        when = step if step is not None else at
        props = sum(ifps[els[e].layer].intersection(els[e].polygon).area * t
                    for e, stt in states[when]["status"].items() if stt == "prop" and els[e].layer in ifps)
        with_holder = common_volume(sh, [holder])
        path = os.path.join(tempfile.mkdtemp(), part.id + ".stl")
        from StackMold.core.occ.export import write_stl
        write_stl(sh, path)
        n, zero, bodies, open_e, nonman = stl_report(path)
        print(f"insert {part.id}: {v:.0f} mm³, {inside:.0f} mm³ inside the object, closed solid "
              f"{S.is_closed_solid(sh)}; STL {n} triangles, {bodies} shells, {zero} zero-area, "
              f"{open_e} open and {nonman} non-manifold edges; props under it {props:.0f} mm³, "
              f"holder {with_holder:.1f} mm³; placed by "
              f"{'step ' + str(step + 1) if step is not None else 'no step'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
