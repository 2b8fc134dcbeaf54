"""The built-in parametric examples slice into their documented structure."""

import pytest
from shapely.geometry import Point
from shapely.ops import unary_union

from StackMold.core import examples
from StackMold.core.errors import InputError


@pytest.fixture(scope="module")
def sliced():
    return {name: examples.layered(name) for name in examples.NAMES}


def check_partition(inst):
    for k, layer in enumerate(inst.layers):
        cav = inst.cavity(k)
        assert abs(sum(e.area for e in layer.elements) - cav.area) < 1e-6 * max(cav.area, 1)
        els = layer.elements
        for i in range(len(els)):
            assert els[i].polygon.is_valid and els[i].brep
            for j in range(i + 1, len(els)):
                assert els[i].polygon.intersection(els[j].polygon).area < 1e-6


def test_names_and_unknown():
    assert examples.NAMES == ("figurine", "headset", "turtle", "vase")
    with pytest.raises(InputError) as err:
        examples.get("dragon")
    assert "figurine" in str(err.value) and "vase" in str(err.value)


@pytest.mark.parametrize("name", examples.NAMES)
def test_modest_size_exact_and_partitioned(sliced, name):
    inst = sliced[name].instance
    n_el = sum(len(l.elements) for l in inst.layers)
    assert 15 <= len(inst.layers) <= 40 and 20 <= n_el <= 150
    assert [e.id for e in inst.elements()] == [f"e{i}" for i in range(n_el)]
    assert all(l.cavity_brep for l in inst.layers)
    check_partition(inst)
    ex = examples.get(name)
    assert {p.material for p in ex.parts} <= set(inst.used_materials())


def test_figurine_structure(sliced):
    inst = sliced["figurine"].instance
    assert len(inst.layers) == 16 and inst.used_materials() == ["resin_black", "resin_white"]
    feet = inst.layers[0].elements
    assert sorted(e.material for e in feet) == ["resin_black", "resin_white"]
    assert feet[0].polygon.distance(feet[1].polygon) > 1.0           # feet apart
    body = inst.layers[4].elements
    assert len(body) == 2 and body[0].polygon.intersection(body[1].polygon).length > 10   # halves touch
    width = lambda k: inst.cavity(k).bounds[2] - inst.cavity(k).bounds[0]
    neck = min(range(9, 14), key=width)
    assert width(neck) < 8 and max(width(k) for k in range(neck, 16)) > 12   # head wider than neck
    assert all(not inst.is_dissolvable(e.material) for e in inst.elements())


def test_headset_structure(sliced):
    L = sliced["headset"]
    inst = L.instance
    assert inst.used_materials() == ["resin_black", "silicone_blue", "silicone_red"]
    comps = {c.id: c for c in inst.components}
    assert set(comps) == {"speaker_left", "speaker_right"} and all(c.kind == "speaker28" for c in comps.values())
    blue = [e for e in inst.elements() if e.material == "silicone_blue"]
    first, last = comps["speaker_left"].layers
    assert min(e.layer for e in blue) <= first <= last <= max(e.layer for e in blue)
    assert len(L.components) == 2 and L.components[0].dims["d"] == 28.0


def test_turtle_structure(sliced):
    inst = sliced["turtle"].instance
    assert inst.used_materials() == ["silicone_firm_black", "silicone_green", "silicone_soft_white",
                                     "silicone_yellow"]
    legs = [e for e in inst.layers[0].elements]
    assert len(legs) == 4 and all(e.material == "silicone_firm_black" for e in legs)
    top = inst.layers[-1].elements
    assert [e.material for e in top] == ["silicone_green"]


def test_vase_needs_beeswax_under_the_shoulder(sliced):
    inst = sliced["vase"].instance
    assert inst.used_materials() == ["beeswax", "plaster"]
    wax = [e for e in inst.elements() if e.material == "beeswax"]
    assert wax and inst.is_dissolvable("beeswax")
    for e in wax:
        # An annulus inside the bulb: around the open neck, under plaster above.
        assert len(e.polygon.interiors) == 1 and not e.polygon.contains(Point(0, 0))
        above = unary_union([inst.object_region(j) for j in range(e.layer + 1, len(inst.layers))])
        assert e.polygon.difference(above).area < 1e-6
        assert e.extra.get("brep_exact") is False
    top_wax = max(e.layer for e in wax)
    assert top_wax < len(inst.layers) - 3      # nothing trapped in the neck


def test_figurine_optimum_is_three_casts(sliced):
    planner = pytest.importorskip("StackMold.core.planner")
    from StackMold.core import verify
    plan = planner.plan(sliced["figurine"].instance, time_limit=20)
    assert plan.count("cast") == 3 and plan.summary.get("optimal")
    assert verify.verify(plan).ok


def test_vase_bound_sees_the_plaster_around_the_wax(sliced):
    # the foot is capped (wax rests on it alone), the shell below the
    # shoulder carries wax and the shell above stands on it: plaster three
    # times, wax once, and the bound knows it before the search
    planner = pytest.importorskip("StackMold.core.planner")
    from StackMold.core.castability import THRESHOLDS
    # with a 3.5 mm pour inlet (mold-model/2 rule 2) the bound is reached
    plan = planner.plan(sliced["vase"].instance, time_limit=20, castability=dict(THRESHOLDS, min_inlet=3.5))
    assert plan.summary["casts"] == 4 == plan.summary["lower_bound_casts"]
    assert [st["material"] for st in plan.steps if st["op"] == "cast"].count("plaster") == 3
    # at the default 4 mm the wax cannot be poured through the 3.93 mm ring
    # it opens into at the neck (layer 15): that ring is cast on its own
    # (the root bound stays 4; the finished search proves the 5)
    plan = planner.plan(sliced["vase"].instance, time_limit=20)
    assert plan.summary["casts"] == 5 and plan.summary["proven"] is True
    assert plan.summary["lower_bound_casts"] == 5 and plan.summary["gap"] == 0
    assert plan.summary["rules"] == "mold-model/2"
