"""Occupants (fixtures, printed inserts, pins) and floating islands:
castability.md rules 4 and 5, the planner's placing steps and the demo."""

import json
import os

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st
from shapely.geometry import Point, box

from StackMold.core import occupants, pipeline, planfile, planner, verify
from StackMold.core.castability import THRESHOLDS
from StackMold.core.errors import ParameterError
from StackMold.core.materials import DEFAULT
from StackMold.core.model import Element, Instance, Layer, Occupant, Plan
from StackMold.core.pipeline import ComponentSpec, Options, PartSpec

from meshes import box as box_mesh

A = "resin_black"
T = 3.0


def add(k):
    return {"op": "add_sheets", "to": k}


def block(n=6, hole=None, outline=(-15, -15, 45, 35)):
    """A 30 x 20 block of n layers, optionally with a round hole through it."""
    poly = box(0, 0, 30, 20)
    if hole is not None:
        poly = poly.difference(hole)
    layers = [Layer(k, k * T, (k + 1) * T, [Element(f"b{k}", k, A, poly)]) for k in range(n)]
    return Instance(T, box(*outline), {A: DEFAULT[A]}, layers)


def side_led(inst, z):
    """The real fixture of an LED on the block's side face x = 30 at height z."""
    spec = ComponentSpec("led", "led5", (30.0, 10.0, z), (1.0, 0.0, 0.0))
    occ = occupants.fixture_occupant(spec, inst, "F_led")
    inst.occupants.append(occ)
    return occ


def run(inst, steps, rules=None):
    plan = Plan(inst, steps, {"rules": rules} if rules else {})
    return verify.verify(plan)


def cast_all(inst):
    return [{"op": "cast", "material": A, "elements": [e.id for e in inst.elements()]}, {"op": "cure"},
            {"op": "demold"}]


# ------------------------------------------------------------ rule 4

def test_fixture_on_a_side_face_sits_in_the_sheets_beside_the_cavity():
    inst = block()
    occ = side_led(inst, 7.5)
    # holder snapped to sheet faces with 1 mm of wall: z 3..12 -> layers 1..3, on sheet 0
    assert occ.layers == (1, 3)
    pk = occupants.pockets(occ)
    for k, fp in occ.footprints.items():
        # only the component's inner half is in the cavity; the holder is all sheet
        assert fp.intersection(inst.cavity(k)).area == pytest.approx(pk[k].area, abs=1e-6)
    ok = run(inst, [add(4), {"op": "insert_fixture", "id": "F_led"}, add(6)] + cast_all(inst))
    assert ok.ok, ok.describe()
    # lowered in after the sheets above it, it would have to pass through them
    late = run(inst, [add(6), {"op": "insert_fixture", "id": "F_led"}])
    assert not late.ok and "sheet 4 above it is already in the box" in late.reason


def test_fixture_colliding_with_a_prop_is_rejected():
    inst = block()
    side_led(inst, 4.5)             # its pocket reaches into b0
    res = run(inst, [add(6), {"op": "insert_prop", "element": "b0"}, {"op": "insert_fixture", "id": "F_led"}])
    assert not res.ok and res.step == 2
    assert "collides with b0" in res.reason and "prop" in res.reason


def test_fixture_covering_the_top_leaves_no_pour_opening():
    inst = block()
    top = box(-5, 0, 30, 20)            # over the whole top of b5, resting on sheet 4 at x < 0
    inst.occupants.append(Occupant("F_lid", "fixture", {5: top}, None,
                                   {"pockets": {"5": planfile.wkt(box(0, 0, 30, 20))}}))
    res = run(inst, [add(6), {"op": "insert_fixture", "id": "F_lid"}] + cast_all(inst))
    assert not res.ok and res.op == "cast"
    assert "covered by the placed fixtures" in res.reason
    # and the function the inlet rule uses says what it covers
    assert occupants.covered_by_occupants(inst, 5).area == pytest.approx(top.area)


def test_occupant_over_an_empty_cavity_is_not_supported():
    inst = block()
    inst.occupants.append(Occupant("I_x", "insert", {3: box(5, 5, 10, 10)}))
    res = run(inst, [add(6), {"op": "insert_insert", "id": "I_x"}])
    assert not res.ok and "not supported" in res.reason


def test_sheet_under_a_fixture_cannot_be_lifted():
    inst = block()
    side_led(inst, 7.5)             # rests on sheet 0
    res = run(inst, [add(4), {"op": "insert_fixture", "id": "F_led"}, add(6), {"op": "remove_sheets", "to": 0}])
    assert not res.ok and "sheet 0 cannot be lifted" in res.reason and "F_led" in res.reason


def test_fixture_on_top_that_closes_the_pour_opening_is_refused():
    # a 6 x 6 column: an LED on its top leaves no 4 mm opening beside the holder
    V, F = box_mesh(0, 0, 0, 6, 6, 12)
    with pytest.raises(ParameterError) as err:
        _layered([PartSpec((V, F), A)], [ComponentSpec("led", "led5", (3, 3, 12), (0, 0, 1))])
    assert "pour opening" in str(err.value) and err.value.fix


def test_component_point_inside_the_model_is_refused_and_near_points_snap():
    V, F = box_mesh(0, 0, 0, 40, 40, 30)
    with pytest.raises(ParameterError) as err:
        _layered([PartSpec((V, F), A)], [ComponentSpec("led", "led5", (20, 20, 26), (0, 0, 1))])
    assert "4.0 mm" in str(err.value)
    L = _layered([PartSpec((V, F), A)], [ComponentSpec("led", "led5", (20, 20, 29.6), (0, 0, 1))])
    assert L.components[0].point[2] == pytest.approx(30.0, abs=0.05)


def test_occupants_and_pins_round_trip_in_the_plan_file(tmp_path):
    inst = block(hole=Point(15, 10).buffer(4, 32))
    side_led(inst, 7.5)
    plan = planner.plan(inst, 2.0)
    assert [s["op"] for s in plan.steps].count("insert_pin") == 1
    assert [s["op"] for s in plan.steps].count("insert_fixture") == 1
    path = tmp_path / "plan.json"
    planfile.write(plan, str(path))
    d = json.loads(path.read_text())
    assert [o["id"] for o in d["occupants"]] == ["F_led"] and set(d["occupants"][0]["footprints"]) == {"1", "2", "3"}
    assert d["pins"][0]["layers"] == [0, 5] and d["pins"][0]["anchor"] == "base plate"
    back = planfile.read(str(path))
    o = back.instance.occupants[0]
    assert o.kind == "fixture" and o.component == "led"
    assert o.footprints[2].symmetric_difference(inst.occupants[0].footprints[2]).area < 1e-4
    assert verify.verify_file(str(path))[0] == 0


# ------------------------------------------------------------ rule 5

def test_island_in_a_denser_liquid_must_be_pinned():
    inst = block(hole=Point(15, 10).buffer(4, 32))      # 6 loose discs in resin
    plan = planner.plan(inst, 2.0)
    pins = inst.extra["pins"]
    assert len(pins) == 1 and pins[0]["pieces"] == [0, 1, 2, 3, 4, 5]
    plan.summary["rules"] = "mold-model/2"
    assert verify.verify(plan).ok
    # without the pin the discs float up
    inst.extra.pop("pins")
    plan.steps = [s for s in plan.steps if s["op"] != "insert_pin"]
    res = verify.verify(plan)
    assert not res.ok and res.op == "cast" and "float up" in res.reason and "sheet 5" in res.reason
    # a mold-model/1 plan without pins is not checked for it (and says so)
    plan.summary["rules"] = "mold-model/1"
    assert verify.verify(plan).ok
    sim = verify.Simulator(inst)
    assert occupants.skipped(sim)
    # a liquid lighter than the sheet does not lift it
    from dataclasses import replace
    inst.materials[A] = replace(DEFAULT[A], density_g_per_ml=0.5)
    plan.summary["rules"] = "mold-model/2"
    assert verify.verify(plan).ok


def test_island_held_by_the_sheet_above_needs_no_pin():
    # the disc of sheet 0 (in a hole of b0) lies under a frame piece of sheet 1 (b1 is a strip beside it)
    layers = [Layer(0, 0, T, [Element("b0", 0, A, box(0, 0, 30, 20).difference(Point(15, 10).buffer(4, 32)))]),
              Layer(1, T, 2 * T, [Element("b1", 1, A, box(0, 0, 30, 4))])]
    inst = Instance(T, box(-15, -15, 45, 35), {A: DEFAULT[A]}, layers)
    plan = planner.plan(inst, 2.0)
    assert not inst.extra.get("pins")
    plan.summary["rules"] = "mold-model/2"
    assert verify.verify(plan).ok, verify.verify(plan).describe()


# ------------------------------------------------------------ the demo

def _layered(parts, components=(), **kw):
    o = Options(**kw)
    return pipeline.make_instance(pipeline.load_parts(parts, o), [], components, o)


def _watertight(path):
    from StackMold.core import meshio
    m = meshio.read_mesh(str(path))
    V = np.round(np.asarray(m.vertices, float), 5)
    _, inv = np.unique(V, axis=0, return_inverse=True)
    F = inv.reshape(-1)[np.asarray(m.triangles)]
    E = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
    _, counts = np.unique(E, axis=0, return_counts=True)
    return len(F) > 0 and bool((counts == 2).all())


def _inlets(plan, min_inlet):
    """Per cast: does the open top of its elements hold a disc of min_inlet,
    unless it had none to start with (a narrow top is rule 2's business,
    not the occupants')?"""
    sim = verify.Simulator(plan.instance)
    g = sim.g
    out = []
    for i, s in enumerate(plan.steps):
        if s["op"] == "cast":
            top = [g.index[e] for e in s["elements"] if g.layer[g.index[e]] == sim.H - 1]
            region = box(0, 0, 0, 0).union(g.polys[top[0]]) if top else box(0, 0, 0, 0)
            for j in top[1:]:
                region = region.union(g.polys[j])
            for j in range(len(g.els)):
                if g.layer[j] >= sim.H and sim.status[j] != "empty":
                    region = region.difference(g.polys[j])
            had = not region.buffer(-0.5 * min_inlet).is_empty
            region = region.difference(occupants.sim_cover(sim, sim.H - 1))
            out.append(not had or not region.buffer(-0.5 * min_inlet).is_empty)
        assert sim.apply(s, i) is None
    return out


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    pytest.importorskip("cadquery")
    from StackMold.cli import _components, _inserts
    from StackMold.core import examples
    from StackMold.core.fabrication.inserts import insert_occupants

    class Args:
        component = examples.DEMO_EXTRAS["figurine"]["component"]
        insert = examples.DEMO_EXTRAS["figurine"]["insert"]
    ex = examples.get("figurine")
    opts = ex.options.checked()
    lay = pipeline.make_instance(pipeline.load_parts(ex.parts, opts), ex.brushes, _components(Args), opts)
    hf = _inserts(Args, lay)
    notes = insert_occupants(lay, hf, opts)
    plan = pipeline.plan(lay.instance, opts)
    out = tmp_path_factory.mktemp("demo")
    mold = pipeline.make_parts(plan, lay, opts, high_fidelity=hf)
    pipeline.write_outputs(mold, plan, opts, str(out), step=False)
    return plan, out, notes, lay


def test_demo_builds_and_verifies(demo):
    plan, out, notes, lay = demo
    assert verify.verify(plan).ok
    assert verify.verify_file(str(out / "plan.json"))[0] == 0
    ops = [s["op"] for s in plan.steps]
    assert ops.count("insert_fixture") == 1 and ops.count("insert_insert") >= 1
    # every occupant goes in during the build-up for the cast that fills its pocket
    # (only sheets and props go in after it), as soon as its own sheets are in
    for k, s in enumerate(plan.steps):
        if s["op"] in ("insert_fixture", "insert_insert"):
            nxt = next(x for x in plan.steps[k:] if x["op"] not in occupants.OPS + ("add_sheets", "insert_prop"))
            assert nxt["op"] == "cast"
            o = occupants.all_occupants(plan.instance)[s["id"]]
            assert verify.replay(plan)[k]["sheets"] == min(o.layers[1] + 1, len(plan.instance.layers))
    manual = (out / "manual" / "index.html").read_text()
    assert "Place fixture F_led5_1" in manual and "Place printed insert I_01" in manual


def test_demo_insert_is_a_watertight_solid_outside_the_object(demo):
    from StackMold.core.occ import solids as S
    plan, out, notes, lay = demo
    stls = sorted((out / "print").glob("I_*.stl"))
    assert stls
    for p in stls:
        assert _watertight(p), p.name
    for part in lay.insert_parts.values():
        for ins in part:
            assert S.is_closed_solid(ins.shape)
            for m in lay.models:
                assert S.volume(S.common(ins.shape, m.shape)) < 0.05
    assert _watertight(next((out / "print").glob("F_*.stl")))


def test_demo_fixture_and_insert_leave_a_pour_opening(demo):
    plan, out, notes, lay = demo
    assert all(_inlets(plan, THRESHOLDS["min_inlet"]))
    # the fixture does not reach into the object beyond its pocket, nor collides with props (verified above)
    fx = next(o for o in plan.instance.occupants if o.kind == "fixture")
    pk = occupants.pockets(fx)
    for k, fp in fx.footprints.items():
        assert fp.intersection(plan.instance.cavity(k)).difference(pk.get(k, box(0, 0, 0, 0))).area < 1e-3


# ------------------------------------------------------------ random molds

@settings(max_examples=6, deadline=None, suppress_health_check=list(HealthCheck))
@given(w=st.floats(14, 30), d=st.floats(14, 30), h=st.floats(12, 24), top=st.floats(6, 12),
       side=st.sampled_from([(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1)]),
       frac=st.floats(0.25, 0.75))
def test_random_molds_with_a_component_keep_inlets_and_never_collide(w, d, h, top, side, frac):
    # two materials stacked, a component on a face of the lower block
    lower = box_mesh(0, 0, 0, w, d, h)
    upper = box_mesh(w * 0.25, d * 0.25, h, w * 0.75, d * 0.75, h + top)
    nx, ny, nz = side
    if nz:
        point = (w * 0.1 + 3.0, d * 0.5, h)           # on the lower block's top, beside the upper one
    else:
        x = w if nx > 0 else (0.0 if nx < 0 else w * frac)
        y = d if ny > 0 else (0.0 if ny < 0 else d * frac)
        point = (x, y, h * frac)
    parts = [PartSpec(lower, A), PartSpec(upper, "resin_white")]
    try:
        lay = _layered(parts, [ComponentSpec("led", "led5", point, side)])
    except ParameterError as exc:
        assert exc.fix        # refused with a reason and a fix
        return
    plan = pipeline.plan(lay.instance, Options())
    res = verify.verify(plan)
    assert res.ok, res.describe()
    assert all(_inlets(plan, THRESHOLDS["min_inlet"]))


def test_island_over_a_cavity_hangs_from_a_hold_down_bar():
    # a blind hole from the top: the discs of sheets 2 and 3 stand on the block's layer 1
    hole = Point(15, 10).buffer(4, 32)
    layers = [Layer(k, k * T, (k + 1) * T,
                    [Element(f"b{k}", k, A, box(0, 0, 30, 20) if k < 2 else box(0, 0, 30, 20).difference(hole))])
              for k in range(4)]
    inst = Instance(T, box(-15, -15, 45, 35), {A: DEFAULT[A]}, layers)
    plan = planner.plan(inst, 2.0)
    pins = inst.extra["pins"]
    assert len(pins) == 1 and pins[0]["anchor"] == "bar" and pins[0]["layers"] == [2, 3]
    plan.summary["rules"] = "mold-model/2"
    assert verify.verify(plan).ok, verify.verify(plan).describe()
    # the bar lies on the top sheet: it covers what it crosses, and the manual says how to hold it
    bar = occupants.all_occupants(inst)[pins[0]["id"]]
    assert bar.extra.get("above")
    assert "hold-down bar" in occupants.describe_step({"op": "insert_pin", "id": pins[0]["id"]}, inst)


@settings(max_examples=3, deadline=None, suppress_health_check=list(HealthCheck))
@given(w=st.floats(18, 28), d=st.floats(16, 24), h=st.floats(9, 15), rise=st.floats(3, 6),
       zled=st.floats(0.35, 0.65))
def test_random_exact_molds_with_a_component_and_an_insert(w, d, h, rise, zled):
    """An exact block with a dome on top: a printed insert copies the dome,
    an LED looks out of a side. The plan places both; they never collide,
    every cast keeps its pour opening, the insert is a closed solid
    outside the object."""
    cq = pytest.importorskip("cadquery")
    from StackMold.core import brushes
    from StackMold.core.fabrication.inserts import insert_occupants
    from StackMold.core.occ import solids as S
    r = (min(w, d) / 2 - 1) ** 2 / (2 * rise) + rise / 2          # sphere through the dome's rim
    dome = cq.Workplane("XY").sphere(r).translate((0, 0, h / 2 + rise - r))
    body = cq.Workplane("XY").box(w, d, h).union(
        dome.intersect(cq.Workplane("XY").box(w, d, rise + 1).translate((0, 0, h / 2 + (rise + 1) / 2))))
    shape = body.translate((0, 0, h / 2)).val().wrapped
    opts = Options(sheet_thickness=T).checked()
    spec = ComponentSpec("led", "led5", (w / 2, 0.0, h * zled), (1.0, 0.0, 0.0))
    try:
        lay = pipeline.make_instance(pipeline.load_parts([PartSpec(shape, A, "block")], opts), [], [spec], opts)
    except ParameterError as exc:
        assert exc.fix
        return
    sel, _ = brushes.take(["top", "20"])
    faces = [int(f) for f in brushes.resolve(sel, lay.models[0])]
    insert_occupants(lay, [(0, faces)], opts)
    plan = pipeline.plan(lay.instance, opts)
    res = verify.verify(plan)
    assert res.ok, res.describe()
    assert all(_inlets(plan, THRESHOLDS["min_inlet"]))
    for parts in lay.insert_parts.values():
        for p in parts:
            assert S.is_closed_solid(p.shape)
            assert S.volume(S.common(p.shape, shape)) < 0.05
            assert any(s.get("id") == p.id for s in plan.steps)


# --- small islands and hold-down bars -----------------------------------------

def test_hold_down_bar_keeps_clear_of_the_pour():
    """The nearest way to the frame runs over the compartment being cast;
    the bar takes another way and leaves it open."""
    from types import SimpleNamespace
    outline = box(0, 0, 100, 100)
    g = SimpleNamespace(outline=outline, inst=SimpleNamespace(sheet_thickness=3.0))
    island = Point(20, 50).buffer(3)
    pour = box(0, 40, 16, 60)            # between the island and the nearest edge
    pin = occupants._bar_pin(g, 5, 2, island, "pin_1", 2.0, 3.0, 6, liquid=[pour])
    bar = occupants._parse(pin["bar"])
    assert bar.intersection(pour).area < 1e-6, bar.wkt
    # without the compartment to keep clear the bar takes the nearest edge, through it
    near = occupants._parse(occupants._bar_pin(g, 5, 2, island, "pin_1", 2.0, 3.0, 6)["bar"])
    assert near.intersection(pour).area > 1.0


def test_tiny_sheet_islands_are_filled_and_narrow_rests_go_with_the_wax():
    from shapely.geometry import MultiPolygon, Polygon
    from StackMold.core import castability, layering
    ring = Polygon(box(0, 0, 40, 40).exterior, [box(10, 10, 11.5, 11.5).exterior, box(20, 20, 30, 30).exterior])
    regs, _ = castability.regularise_layer([("resin_black", MultiPolygon([ring]))], 1.0, 1e-3)
    holes = [Polygon(r).area for _, g in regs for p in g.geoms for r in p.interiors]
    assert holes == [pytest.approx(100.0)]          # the 1.5 mm island is object now, the 10 mm one stays
    # an island of layer 0 mostly under the object of layer 1: the 2.5 mm strip left beside
    # the trapped part cannot take a pin, so it is cast in wax with the rest
    below = MultiPolygon([Polygon(box(0, 0, 40, 40).exterior, [box(10, 10, 30, 30).exterior])])
    above = MultiPolygon([box(0, 0, 40, 27.5)])
    fills, _ = layering._dissolvable([below, above], pipeline.Options())
    assert fills[0].area == pytest.approx(400.0, rel=1e-6)
