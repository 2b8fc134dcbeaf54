"""Castability rules 1-3 of mold-model/2 (castability.md): one broken plan
per rule, rejected by the verifier naming the rule (and accepted with that
rule switched off, so each test fails without its rule); the planner's
sprues and vents; regularisation of a thin-walled tube and of a two-material
teapot-like mesh."""

import copy
import math

import numpy as np
import pytest

from StackMold.core import castability, instances, pipeline, planfile, planner
from StackMold.core.castability import THRESHOLDS
from StackMold.core.model import RULES
from StackMold.core.pipeline import Brush, Options, PartSpec
from StackMold.core.verify import verify

import meshes  # tests/core is on sys.path

A, B = instances.A, instances.B


def planned(inst, **th):
    p = planner.plan(inst, time_limit=5.0, castability=dict(THRESHOLDS, **th))
    return p


def slit_instance(length=60.0):
    """A wide compartment (layer 0) whose only opening is a 1.5 mm slit
    (layer 1) at one end: the slit cannot take the pour, and most of the
    ceiling lies far from it."""
    return instances.from_boxes([
        [(A, 0, 0, length, 20)],
        [(A, 1, 9.25, 2.5, 10.75)],
    ])


def test_thresholds_are_the_contract_defaults():
    assert THRESHOLDS == {"min_feature": 1.0, "min_batch_ml": 1.0, "min_inlet": 4.0, "vent_spacing": 20.0,
                          "sheet_density": 0.6, "stock_tolerance": 0.05, "print_clearance": 0.2,
                          "prop_fit": 0.05}
    o = Options()
    assert all(getattr(o, k) == v for k, v in THRESHOLDS.items())
    p = planned(slit_instance())
    assert p.summary["rules"] == RULES == "mold-model/2"
    assert p.summary["castability"] == THRESHOLDS


# -------------------------------------------------------------- rule 1

def test_rule1_rejects_an_element_narrower_than_min_feature(monkeypatch):
    inst = instances.from_boxes([[(A, 0, 0, 20, 20), (B, 20, 0, 20.6, 20)]])
    p = planned(inst)
    # the planner cannot regularise a given instance: it does not claim /2
    assert p.summary["rules"] == "mold-model/1" and "castability_problems" in p.summary
    assert verify(p).ok and verify(p).skipped
    p.summary["rules"] = "mold-model/2"
    res = verify(p)
    assert not res.ok and res.reason.startswith("rule 1") and "e1" in res.reason
    monkeypatch.setattr(castability, "narrow", lambda poly, width: False)
    assert verify(p).ok


def test_rule1_rejects_a_sheet_sliver(monkeypatch):
    # two compartments 0.5 mm apart: the sheet between them cannot be cut
    inst = instances.from_boxes([[(A, 0, 0, 20, 20), (B, 20.5, 0, 40, 20)]])
    p = planned(inst)
    p.summary["rules"] = "mold-model/2"
    res = verify(p)
    assert not res.ok and res.reason.startswith("rule 1") and "sheet 0" in res.reason
    monkeypatch.setattr(castability, "narrow_sheet", lambda poly, width: False)
    assert verify(p).ok


def test_rule1_small_cast_is_legal_but_noted():
    inst = instances.from_boxes([[(A, 0, 0, 20, 20), (B, 20, 0, 25, 5)]])   # B: 75 mm^3 = 0.075 ml
    p = planned(inst)
    res = verify(p)
    assert res.ok and res.rules == "mold-model/2"
    assert any("below the minimum batch" in n for n in res.notes)
    assert [s["step"] for s in p.summary["small_casts"]] == [
        i for i, s in enumerate(p.steps) if s["op"] == "cast" and s["material"] == B]


def test_rule1_regularisation_removes_slivers_and_fills_sheet_slivers():
    from shapely.geometry import box, MultiPolygon
    # a 0.4 mm spike on a square vanishes; the change is how far its tip was out
    spiked = [(A, MultiPolygon([box(0, 0, 10, 10).union(box(10, 4.8, 16, 5.2))]))]
    out, (mm, xy) = castability.regularise_layer(spiked, 1.0, 1e-3)
    assert out[0][1].area == pytest.approx(100, abs=0.01) and mm == pytest.approx(6.0, abs=0.05)
    # a 0.5 mm sheet gap between two squares of different materials is filled
    gap = [(A, MultiPolygon([box(0, 0, 10, 10)])), (B, MultiPolygon([box(10.5, 0, 20, 10)]))]
    out, (mm, xy) = castability.regularise_layer(gap, 1.0, 1e-3)
    total = sum(g.area for _, g in out)
    assert total == pytest.approx(200, abs=0.01) and not any(castability.narrow(g, 1.0) for _, g in out)
    assert mm == pytest.approx(0.5, abs=0.05)   # the A | B interface moved over the gap
    # nothing narrow: nothing changes
    same, (mm, xy) = castability.regularise_layer(gap, 0.4, 1e-3)
    assert xy is None and mm == 0


# -------------------------------------------------------------- rule 2

def test_rule2_planner_declares_a_sprue_and_verifier_needs_it(monkeypatch):
    p = planned(slit_instance())
    assert verify(p).ok and p.summary["rules"] == "mold-model/2"
    assert p.summary["casts"] == 1
    [sp] = p.extra["sprues"]
    assert sp["diameter"] >= 4.0 and sp["layers"] == [1, 1] and p.steps[sp["cast"]]["op"] == "cast"
    # round trip through the plan file keeps the sprue
    back = planfile.loads(planfile.dumps(p))
    assert back.extra["sprues"] == p.extra["sprues"] and verify(back).ok
    broken = copy.deepcopy(back)
    broken.extra["sprues"] = []
    del broken.extra["vents"]        # the vents counted on the sprue for air: rule 3 apart
    res = verify(broken)
    assert not res.ok and res.reason.startswith("rule 2") and "1.50 mm" in res.reason
    monkeypatch.setattr(castability, "pour_spot", lambda *a, **k: True)
    assert verify(broken).ok


def test_rule2_sprue_must_not_open_into_another_cavity():
    p = planned(slit_instance())
    bad = copy.deepcopy(p)
    bad.extra["sprues"][0]["xy"] = [1.75, 10.0]       # over the slit's own layer-1 cavity edge: fine
    bad.extra["sprues"][0]["diameter"] = 3.0          # but narrower than min_inlet
    res = verify(bad)
    assert not res.ok and res.reason.startswith("rule 2")


def test_rule2_without_a_sprue_the_planner_pours_at_another_height():
    # no room for a sprue (over e0, layer 1 is all other cavities): the
    # 1.5 mm slit e1 cannot take the pour into the wide e0, so e0 is cast
    # first; e1 alone is a thin wall, poured where it runs over bare sheet
    inst = instances.from_boxes([
        [(A, 0, 0, 30, 20)],
        [(A, 0, 9.25, 40, 10.75), (B, -5, -5, 30, 9.25), (B, -5, 10.75, 30, 25)],
    ])
    p = planned(inst)
    res = verify(p)
    assert res.ok and p.summary["rules"] == "mold-model/2"
    first = next(s for s in p.steps if s["op"] == "cast")
    assert first["elements"] == ["e0"]          # not e0 + e1 through the slit
    one_shot = planned(inst, min_inlet=1.0)     # a 1 mm inlet: one cast of A takes both
    assert any(s["op"] == "cast" and set(s["elements"]) == {"e0", "e1"} for s in one_shot.steps)


def test_rule2_thin_wall_pours_over_the_sheet_face():
    V, F = meshes.tube(10.0, 8.5, 0.0, 24.0)
    o = Options(time_limit=5.0)
    L = pipeline.make_instance(pipeline.load_parts([PartSpec((V, F), A)], o), options=o)
    p = pipeline.plan(L.instance, o)
    assert p.summary["casts"] == 1 and p.summary["rules"] == "mold-model/2" and verify(p).ok


# -------------------------------------------------------------- rule 3

def test_rule3_vents_cover_the_ceiling_and_verifier_needs_them(monkeypatch):
    p = planned(slit_instance(length=60.0))
    vents = p.extra["vents"]
    assert vents and all(v["layers"] == [1, 1] for v in vents)
    # every ceiling point within vent_spacing/2 of a vent, the slit or the sprue
    from shapely.geometry import Point, box
    pts = [v["xy"] for v in vents] + [sp["xy"] for sp in p.extra["sprues"]]
    slit = box(1, 9.25, 2.5, 10.75)
    for x in np.linspace(0.5, 59.5, 40):
        for y in (0.5, 10, 19.5):
            d = min([math.hypot(x - a, y - b) for a, b in pts] + [slit.distance(Point(x, y))])
            assert d <= 10.0 + 1e-6
    assert verify(p).ok
    broken = copy.deepcopy(p)
    broken.extra["vents"] = vents[:-1]
    res = verify(broken)
    assert not res.ok and res.reason.startswith("rule 3")
    monkeypatch.setattr(castability, "_vent_problem", lambda *a, **k: None)
    assert verify(broken).ok


def test_rule3_not_checked_without_vents_list():
    p = planned(slit_instance())
    del p.extra["vents"]
    res = verify(p)
    assert res.ok and any("rule 3" in s for s in res.skipped)


def test_mold_model_1_plans_still_verify():
    p = planned(slit_instance())
    p.summary["rules"] = "mold-model/1"
    p.extra.clear()
    res = verify(p)
    assert res.ok and res.rules == "mold-model/1" and res.skipped


# -------------------------------------------------------------- models

def _min_cast_ml(plan, spillage=0.15):
    emap = plan.instance.element_map()
    t = plan.instance.sheet_thickness
    return min(sum(emap[i].area for i in s["elements"]) * t / 1000 * (1 + spillage)
               for s in plan.steps if s["op"] == "cast")


def _no_narrow(inst, width=1.0):
    return [e.id for e in inst.elements() if castability.narrow(e.polygon, width)]


def test_tube_with_a_thin_wall():
    V, F = meshes.tube(10.0, 9.5, 0.0, 36.0)        # 0.5 mm wall
    o = Options(time_limit=5.0)
    with pytest.raises(Exception, match="narrower than min_feature"):
        pipeline.make_instance(pipeline.load_parts([PartSpec((V, F), A)], o), options=o)
    o = Options(time_limit=5.0, min_feature=0.4)
    L = pipeline.make_instance(pipeline.load_parts([PartSpec((V, F), A)], o), options=o)
    inst = L.instance
    # no dissolvable slivers in the tube's inside: one element per layer, one cast
    assert all(len(layer.elements) == 1 for layer in inst.layers)
    p = pipeline.plan(inst, o)
    assert p.summary["casts"] == 1 and verify(p).ok
    assert _min_cast_ml(p) >= 1.0 and not _no_narrow(inst, 0.4)


def ball(r=20.0, n=24, m=16):
    """(V, F) of a UV sphere centred at (0, 0, r), wound outward."""
    V = [[0, 0, 0], [0, 0, 2 * r]]
    for i in range(1, m):
        th = math.pi * i / m
        for j in range(n):
            ph = 2 * math.pi * j / n
            V.append([r * math.sin(th) * math.cos(ph), r * math.sin(th) * math.sin(ph), r - r * math.cos(th)])
    V = np.array(V, float)

    def ring(i, j):
        return 2 + (i - 1) * n + (j % n)
    F = []
    for j in range(n):
        F.append((0, ring(1, j + 1), ring(1, j)))
        F.append((1, ring(m - 1, j), ring(m - 1, j + 1)))
    for i in range(1, m - 1):
        for j in range(n):
            a, b, c, d = ring(i, j), ring(i, j + 1), ring(i + 1, j), ring(i + 1, j + 1)
            F += [(a, b, d), (a, d, c)]
    return V, np.array(F)


def test_teapot_like_two_materials_no_slivers_no_tiny_casts():
    V, F = ball()
    o = Options(time_limit=5.0)
    models = pipeline.load_parts([PartSpec((V, F), "resin_white")], o)
    from StackMold.core import brushes
    faces, _ = brushes.take(["top", "25"])
    L = pipeline.make_instance(models, [Brush(0, faces, "silicone_red", 3.0)], options=o)
    inst = L.instance
    assert {e.material for e in inst.elements()} == {"resin_white", "silicone_red"}
    assert not _no_narrow(inst)
    p = pipeline.plan(inst, o)
    res = verify(p)
    assert res.ok and p.summary["rules"] == "mold-model/2", res.reason
    # no cast fills only slivers; the casts below the minimum batch are real
    # features of their own (the red cap's top), listed for the maker
    emap = inst.element_map()
    small = {c["step"] for c in p.summary.get("small_casts", [])}
    for i, s in enumerate(p.steps):
        if s["op"] == "cast":
            assert not any(castability.narrow(emap[e].polygon, 1.0) for e in s["elements"])
            ml = sum(emap[e].area for e in s["elements"]) * 3.0 / 1000 * 1.15
            assert (ml < 1.0) == (i in small)
    assert len([n for n in res.notes if "minimum batch" in n]) == len(small)


def test_exact_elements_follow_the_regularised_polygon():
    # a block with a round hole (exact arcs kept) and a 0.6 mm fin (removed):
    # the fin's layers fall back to the regularised polygon as their face
    import cadquery as cq
    from StackMold.core.occ import section, shapes
    body = cq.Workplane("XY").box(30, 20, 9).translate((0, 0, 4.5)).faces(">Z").workplane().hole(8)
    fin = cq.Workplane("XY").box(10, 0.6, 9).translate((20, 0, 4.5))
    solid = body.union(fin).val().wrapped
    o = Options(time_limit=5.0)
    L = pipeline.make_instance(pipeline.load_parts([PartSpec(pipeline.BrepText(shapes.to_brep_text(solid)), A)],
                                                   o), options=o)
    inst = L.instance
    assert L.regularisation and L.regularisation["max_mm"] == pytest.approx(10.0, abs=0.2)
    assert any("min_feature" in w for w in L.warnings)
    for e in inst.elements():
        assert not castability.narrow(e.polygon, 1.0)
        assert e.polygon.bounds[2] <= 15.0 + 1e-6           # the fin is gone
        from StackMold.core.occ import solids as S
        face = section.face_polygon(S.faces_of(shapes.from_brep_text(e.brep))[0], 0.01)
        assert face.symmetric_difference(e.polygon).area < 0.5, e.id
        assert e.extra.get("brep_exact") is False
    p = pipeline.plan(inst, o)
    assert verify(p).ok and p.summary["rules"] == "mold-model/2"
    assert p.summary["regularisation_mm"] == pytest.approx(10.0, abs=0.2)


@pytest.mark.parametrize("bad", [{"cast": 99}, {"xy": [1]}, {"diameter": -4}, {"layers": [3, 1]}, "x"])
def test_plan_file_names_a_broken_sprue(bad):
    from StackMold.core.errors import PlanFileError
    p = planned(slit_instance())
    d = planfile.plan_to_json(p)
    d["sprues"] = [bad if isinstance(bad, str) else dict(d["sprues"][0], **bad)]
    with pytest.raises(PlanFileError, match=r"sprues\[0\]"):
        planfile.plan_from_json(d)


def test_rule2_placed_occupant_covers_the_inlet():
    # a fixture standing on the top of the only layer leaves a 2 mm strip:
    # no pour inlet while it is placed (its footprint covers like a solid)
    from types import SimpleNamespace
    from shapely.geometry import box
    inst = instances.from_boxes([[(A, 0, 0, 20, 20)]])
    p = planned(inst)
    assert castability.check(p)[0] is None
    inst.occupants = [SimpleNamespace(id="F1", kind="fixture", footprints={0: box(-5, -5, 18, 25)})]
    assert castability.check(p)[0] is None            # not placed by any step: it covers nothing
    i = next(i for i, s in enumerate(p.steps) if s["op"] == "cast")
    p.steps.insert(i, {"op": "insert_fixture", "id": "F1"})
    problem = castability.check(p)[0]
    assert problem and problem[1] == "cast" and problem[2].startswith("rule 2")
    p.steps.insert(i + 1, {"op": "remove_fixture", "id": "F1"})
    assert castability.check(p)[0] is None
