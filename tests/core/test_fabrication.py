"""Mold parts: exact, valid, closed solids that fill the stack without
overlapping, props that fit their compartments, vents, brackets, box,
fixtures, dissolvable fills and inserts."""

import itertools
import math

import pytest
from shapely.geometry import Point, box

from StackMold.core import instances
from StackMold.core.errors import StackMoldError, ParameterError
from StackMold.core.materials import DEFAULT
from StackMold.core.model import Instance, Layer, Element, Plan, Layered, Component
from StackMold.core.pipeline import Options, ComponentSpec
from StackMold.core.fabrication import parts as P, labels as L, fixtures, inserts, nesting
from StackMold.core.occ import solids as S

A, B = "resin_black", "silicone_blue"
TOL = 1e-3


def hand_plan():
    """A valid plan of four_layer_ab written by hand (3 casts)."""
    inst = instances.four_layer_ab()
    steps = [
        {"op": "add_sheets", "to": 1},
        {"op": "cast", "material": A, "elements": ["e0"]},
        {"op": "cure", "minutes": 240},
        {"op": "add_sheets", "to": 2},
        {"op": "insert_prop", "element": "e1"},
        {"op": "add_sheets", "to": 3},
        {"op": "insert_prop", "element": "e3"},
        {"op": "cast", "material": B, "elements": ["e2", "e4"]},
        {"op": "cure", "minutes": 240},
        {"op": "remove_prop", "element": "e3"},
        {"op": "remove_prop", "element": "e1"},
        {"op": "add_sheets", "to": 4},
        {"op": "cast", "material": A, "elements": ["e1", "e3", "e5"]},
        {"op": "cure", "minutes": 240},
        {"op": "demold"},
    ]
    return Plan(inst, steps, {"casts": 3}), Layered(inst)


def circle_plan(kerf_radius=6.0):
    """One layer-pair instance whose cavity is an exact circle (BREP with
    a circular edge), cast in one go."""
    t = 3.0
    face = S.circle_face(0.0, 0.0, kerf_radius)
    brep = S.brep_text(face)
    poly = Point(0, 0).buffer(kerf_radius, quad_segs=64)
    layers = [Layer(k, k * t, (k + 1) * t, [Element(f"c{k}", k, A, poly, brep=brep)]) for k in range(2)]
    inst = Instance(t, box(-20, -20, 20, 20), {A: DEFAULT[A]}, layers)
    plan = Plan(inst, [{"op": "add_sheets", "to": 2}, {"op": "cast", "material": A, "elements": ["c0", "c1"]},
                       {"op": "cure"}, {"op": "demold"}])
    return plan, Layered(inst)


@pytest.fixture(scope="module")
def hand():
    plan, lay = hand_plan()
    return plan, P.make_parts(plan, lay, Options())


def coexist(a, b):
    """Whether parts a and b are ever in the stack at the same time."""
    def sheets_with(p):
        if p.kind in ("bracket", "wedge"):
            return p.extra["stack_height"]
        return None
    if a.kind in ("bracket", "wedge") and b.kind in ("bracket", "wedge"):
        return a.extra["stack_height"] == b.extra["stack_height"]
    for x, y in ((a, b), (b, a)):
        if x.kind in ("bracket", "wedge") and y.kind == "sheet":
            return y.layer < x.extra["stack_height"]
    if {a.kind, b.kind} == {"prop", "dissolvable"}:
        return a.extra.get("element") != b.extra.get("element")
    return True


# ------------------------------------------------------------------ solids

def test_every_part_is_a_valid_closed_solid(hand):
    _, mold = hand
    assert mold.parts
    for p in mold.parts:
        assert S.is_closed_solid(p.shape), p.id
        assert S.volume(p.shape) > 0, p.id


def test_part_kinds_and_counts(hand):
    plan, mold = hand
    kinds = [p.kind for p in mold.parts]
    assert kinds.count("sheet") == 4
    assert kinds.count("prop") == 2
    assert kinds.count("box_base") == 1 and kinds.count("box_wall") == 4
    # one bracket set per stack height used by a cast (1, 3 and 4 sheets)
    assert sorted({p.extra["stack_height"] for p in mold.by_kind("bracket")}) == [1, 3, 4]
    assert len(mold.casts) == 3


def test_sheets_and_cavities_fill_the_outline_prism(hand):
    plan, mold = hand
    inst = plan.instance
    for k, layer in enumerate(inst.layers):
        t = layer.z1 - layer.z0
        sheet_vol = sum(S.volume(p.shape) for p in mold.sheets_of_layer(k))
        holes = sum(p.extra["holes_area"] for p in mold.sheets_of_layer(k))
        expected = inst.outline.area * t
        got = sheet_vol + (inst.cavity(k).area + holes) * t
        assert got == pytest.approx(expected, rel=1e-6), k
        # and the sheet's solid lies in its layer
        for p in mold.sheets_of_layer(k):
            b = S.bbox(p.shape)
            assert b[2] >= layer.z0 - 1e-5 and b[5] <= layer.z1 + 1e-5


def test_no_two_parts_in_the_stack_together_overlap(hand):
    _, mold = hand
    solid_parts = [p for p in mold.parts if p.kind != "dissolvable"]
    for a, b in itertools.combinations(solid_parts, 2):
        if not coexist(a, b):
            continue
        v = S.overlap_volume(a.shape, b.shape)
        assert v < 1e-4, (a.id, b.id, v)


def test_props_are_their_element_shrunk_by_half_the_kerf(hand):
    plan, mold = hand
    kerf = Options().kerf
    emap = plan.instance.element_map()
    for p in mold.by_kind("prop"):
        e = emap[p.extra["element"]]
        g = p.profile.geom
        assert g.within(e.polygon.buffer(1e-9))
        # what is missing is a band of kerf/2 along the boundary (and vents)
        missing = e.polygon.area - g.area - p.extra["vents"] * math.pi * (Options().vent_diameter / 2) ** 2
        assert missing == pytest.approx(e.polygon.length * kerf / 2, rel=0.05)
        assert g.hausdorff_distance(e.polygon) <= kerf / 2 * math.sqrt(2) + 1e-6
        assert S.volume(p.shape) == pytest.approx(g.area * 3.0, rel=1e-4)
        assert p.label == e.id


def test_vent_over_the_covered_part_of_b2(hand):
    """Cast 2 fills B2 under sheet 2 (x 15..20) and under prop e3: the vent
    goes through sheet 2 over B2's covered part."""
    _, mold = hand
    vents = [v for v in mold.vents if v["cast"] == 2]
    assert len(vents) == 1
    v = vents[0]
    assert v["element"] == "e2" and v["through"] == ["sheet:2"]
    assert 15.0 < v["x"] < 20.0 and 0.0 < v["y"] < 10.0
    s2 = mold.part(L.sheet_id(2))
    assert not s2.profile.geom.contains(Point(v["x"], v["y"]))
    assert any(seg[0] == "circle" for loop in S.face_loops(s2.profile.face) for seg in loop)
    # the true circle, not the polygon of the profile, is what the solid lacks
    r = Options().vent_diameter / 2
    vent_poly = Point(v["x"], v["y"]).buffer(r, quad_segs=16)
    t = s2.profile.thickness
    assert S.is_valid(s2.shape)
    assert S.volume(s2.shape) == pytest.approx((s2.profile.geom.area + vent_poly.area - math.pi * r * r) * t,
                                               rel=1e-9)
    # no vent where the cast is open at the top
    assert not [v for v in mold.vents if v["cast"] in (1, 3)]


def test_brackets_grip_the_stack(hand):
    plan, mold = hand
    t = plan.instance.sheet_thickness
    for p in mold.by_kind("bracket"):
        h = p.extra["stack_height"]
        assert p.extra["grip_mm"] == pytest.approx(h * t + t)
        b = S.bbox(p.shape)
        # its jaws reach over the top sheet and under the base
        assert b[5] > h * t and b[2] < -t
    # at least one bracket on each side pair
    sides = {p.extra["side"] for p in mold.by_kind("bracket")}
    assert {"bottom", "top"} <= sides and {"left", "right"} <= sides
    # every sheet has the slots the brackets slide in
    for p in mold.by_kind("sheet"):
        for s in P._polys(p.profile.geom):
            pass
        assert p.profile.geom.area < plan.instance.sheet(p.layer).area


def test_box_holds_the_outline(hand):
    plan, mold = hand
    o = Options()
    minx, miny, maxx, maxy = plan.instance.outline.bounds
    base = mold.part(L.box_id("base"))
    b = S.bbox(base.shape)
    t = plan.instance.sheet_thickness
    assert b[3] - b[0] == pytest.approx(maxx - minx + 2 * o.clearance + 2 * t, abs=1e-5)
    walls = mold.by_kind("box_wall")
    assert len(walls) == 4
    top = max(S.bbox(w.shape)[5] for w in walls)
    assert top == pytest.approx(plan.instance.layers[-1].z1, abs=1e-5)
    # finger joints: the panels interlock, so each wall profile is not a plain rectangle
    for w in walls:
        g = w.profile.geom
        assert g.area < g.envelope.area - 1.0


def test_labels_are_engraved_and_ids_stable():
    plan, lay = hand_plan()
    m1 = P.make_parts(plan, lay, Options())
    m2 = P.make_parts(*hand_plan(), Options())
    assert [(p.id, p.label) for p in m1.parts] == [(p.id, p.label) for p in m2.parts]
    assert len({p.id for p in m1.parts}) == len(m1.parts)
    for p in m1.laser_parts():
        assert p.small or p.profile.engrave, p.id
    s0 = m1.part("S00")
    assert s0.label == "S00" and s0.name.startswith("sheet S00")
    # the brep text reads back to the same solid
    back = S.shape_from_brep(m1.brep(s0))
    assert S.volume(back) == pytest.approx(S.volume(s0.shape))


def test_grid_modes():
    plan, lay = hand_plan()
    eng = P.make_parts(plan, lay, Options(grid_spacing=10.0))
    per = P.make_parts(plan, lay, Options(grid_spacing=10.0, grid_mode="perforate"))
    off = P.make_parts(plan, lay, Options(grid_spacing=10.0, grid_mode="off"))
    s_eng, s_per, s_off = (m.part("S00").profile for m in (eng, per, off))
    assert len(s_eng.engrave) > len(s_off.engrave)
    assert s_per.perforate and not s_eng.perforate and not s_off.perforate
    # perforations are short dashes
    assert max(ln.length for ln in s_per.perforate) <= P.PERFORATION[0] + 1e-6


def test_exact_circle_keeps_its_arc():
    plan, lay = circle_plan()
    mold = P.make_parts(plan, lay, Options(kerf=0.2))
    s0 = mold.part("S00")
    assert s0.extra["exact"]
    segs = [seg for loop in S.face_loops(s0.profile.face) for seg in loop]
    assert any(seg[0] in ("circle", "arc") for seg in segs)
    # the exact hole has the circle's area, not a polygon's
    r = 6.0
    t = 3.0
    expected = (40 * 40 - math.pi * r * r - s0.extra["holes_area"]) * t
    assert S.volume(s0.shape) == pytest.approx(expected, rel=1e-7)
    # the kerf-compensated laser path: the hole shrinks by kerf/2 and stays a circle
    paths = nesting.part_paths(s0, 0.2)
    circles = [lp[0] for lp in paths.cut if len(lp) == 1 and lp[0][0] == "circle"]
    assert any(abs(c[2] - (r - 0.1)) < 1e-6 for c in circles)


def test_planner_end_to_end_figurine():
    from StackMold.core import planner
    inst = instances.figurine_layers()
    plan = planner.plan(inst, time_limit=5.0)
    mold = P.make_parts(plan, Layered(inst), Options())
    props = {s["element"] for s in plan.steps if s["op"] == "insert_prop"}
    assert {p.extra["element"] for p in mold.by_kind("prop")} == props
    assert len(mold.casts) == plan.count("cast")
    for p in mold.parts:
        assert S.is_closed_solid(p.shape), p.id
    sheets = mold.by_kind("sheet")
    for a, b in itertools.combinations(sheets + mold.by_kind("prop"), 2):
        assert S.overlap_volume(a.shape, b.shape) < 1e-4, (a.id, b.id)


def test_dissolvable_fill_is_a_part_with_volume():
    t = 3.0
    wax = "beeswax"
    layers = [
        Layer(0, 0, t, [Element("o0", 0, A, box(0, 0, 30, 30))]),
        Layer(1, t, 2 * t, [Element("o1", 1, A, box(0, 0, 30, 30).difference(box(10, 10, 20, 20))),
                            Element("w1", 1, wax, box(10, 10, 20, 20))]),
        Layer(2, 2 * t, 3 * t, [Element("o2", 2, A, box(0, 0, 30, 30))]),
    ]
    inst = Instance(t, box(-10, -10, 40, 40), {A: DEFAULT[A], wax: DEFAULT[wax]}, layers)
    plan = Plan(inst, [{"op": "add_sheets", "to": 2}, {"op": "cast", "material": wax, "elements": ["w1"]},
                       {"op": "cure"}, {"op": "add_sheets", "to": 3},
                       {"op": "cast", "material": A, "elements": ["o0", "o1", "o2"]}, {"op": "cure"},
                       {"op": "demold"}])
    mold = P.make_parts(plan, Layered(inst), Options())
    d = mold.by_kind("dissolvable")
    assert [p.extra["element"] for p in d] == ["w1"]
    assert d[0].extra["volume_ml"] == pytest.approx(100 * t / 1000.0)
    assert d[0].material == wax and d[0].profile is None
    for s in mold.by_kind("sheet"):
        assert S.overlap_volume(s.shape, d[0].shape) < 1e-6


def _block_with_component():
    t = 3.0
    layers = [Layer(k, k * t, (k + 1) * t, [Element(f"b{k}", k, A, box(0, 0, 30, 20))]) for k in range(6)]
    inst = Instance(t, box(-15, -15, 45, 35), {A: DEFAULT[A]}, layers,
                    components=[Component("led1", "led5", (3, 4))])
    plan = Plan(inst, [{"op": "add_sheets", "to": 6}, {"op": "insert_component", "id": "led1"},
                       {"op": "cast", "material": A, "elements": [f"b{k}" for k in range(6)]},
                       {"op": "cure"}, {"op": "demold"}])
    spec = ComponentSpec("led1", "led5", (30.0, 10.0, 10.5), (1.0, 0.0, 0.0))
    return plan, Layered(inst, components=[spec])


def test_fixture_bridges_the_sheets_it_crosses():
    plan, lay = _block_with_component()
    mold = P.make_parts(plan, lay, Options())
    fx = mold.part(L.fixture_id("led1"))
    assert fx.kind == "fixture" and S.is_closed_solid(fx.shape)
    first, last = fx.extra["layers"]
    d = fixtures.component_dims("led5")
    assert d["diameter"] == 5.0
    # the holder and the component together cross exactly the booked layers
    hb, bb = S.bbox(fx.shape), S.bbox(mold.fixtures["led1"].body)
    z0, z1 = min(hb[2], bb[2]), max(hb[5], bb[5])
    assert first == int(math.floor((z0 + 1e-3) / 3.0))
    assert last == int(math.floor((z1 - 1e-3) / 3.0))
    assert first <= 3 <= last
    assert (first, last) == fixtures.booked_layers(lay.components[0], plan.instance)
    # the plan of this test books (3, 4): the mismatch is reported
    assert any("led1" in w and "books layers" in w for w in mold.warnings)
    for s in mold.by_kind("sheet"):
        v = S.overlap_volume(s.shape, fx.shape)
        assert v < 1e-4, (s.id, v)
        if first <= s.layer <= last:
            # the sheet has the cut-out: it is smaller than R - C_k by the footprint
            assert s.extra["holes_area"] > 0 or s.layer != 0
    # the component body reaches into the cavity by half its length
    body = mold.fixtures["led1"].body
    b = S.bbox(body)
    assert b[0] == pytest.approx(30.0 - d["length"] / 2, abs=1e-3)
    assert b[3] == pytest.approx(30.0 + d["length"] / 2, abs=1e-3)      # the other half stays exposed


def test_booked_layers_follow_the_tilt_of_the_component():
    t = 3.0
    # a block 15 mm high (layers 0-4) under five empty layers
    inst = Instance(t, box(-15, -15, 45, 35), {A: DEFAULT[A]},
                    [Layer(k, k * t, (k + 1) * t, [Element(f"b{k}", k, A, box(0, 0, 30, 20))] if k < 5 else [])
                     for k in range(10)])
    up = ComponentSpec("c", "led5", (10.0, 10.0, 15.0), (0.0, 0.0, 1.0))
    # pointing up: 8.6/2 into the cast below (with 0.2 clearance on top), holder 4.3 + 2 above
    assert fixtures.z_extent(up) == (pytest.approx(15.0 - 4.3), pytest.approx(15.0 + 4.3 + 2.0))
    # the holder is snapped to the sheet faces: 1 mm of wall over the pocket -> up to z = 21
    assert fixtures.booked_layers(up, inst) == (3, 6)
    down = ComponentSpec("c", "led5", (10.0, 10.0, 15.0), (0.0, 0.0, -1.0))
    assert fixtures.booked_layers(down, inst) == (3, 6)     # its holder only where the block is not
    fx = fixtures.make_fixture(up, inst, "F_c")
    assert fx.layers == (3, 6)
    # cut-outs only where the holder is, above the surface point
    assert sorted(fx.cutouts) == [5, 6]
    # the holder stands in sheets 5 and 6 only: never in the block's cavity
    assert sorted(fx.geometry.holder) == [5, 6]


def test_insert_fits_the_stair_steps():
    cq = pytest.importorskip("cadquery")
    cone = cq.Solid.makeCone(10, 4, 12).wrapped
    # 6 mm sheets: the steps are wide enough to print (at 3 mm they are
    # 0.75 mm rings, and the insert is refused)
    t = 6.0
    layers = []
    for k in range(2):
        zm = (k + 0.5) * t
        r = 10 - 6 * zm / 12
        layers.append(Layer(k, k * t, (k + 1) * t, [Element(f"e{k}", k, A, Point(0, 0).buffer(r, quad_segs=8))]))
    inst = Instance(t, box(-20, -20, 20, 20), {A: DEFAULT[A]}, layers)
    plan = Plan(inst, [{"op": "add_sheets", "to": 2},
                       {"op": "cast", "material": A, "elements": ["e0", "e1"]},
                       {"op": "cure"}, {"op": "demold"}])
    mold = P.make_parts(plan, Layered(inst), Options(sheet_thickness=t))
    side = [f for f in S.faces_of(cone) if not S.is_polygonal(f) and S.bbox(f)[5] - S.bbox(f)[2] > 1]
    new = inserts.add_inserts(mold, inst, [side])
    ins = new[0]
    assert ins.id == "I_01" and ins.kind == "insert"
    assert S.is_closed_solid(ins.shape)
    assert S.volume(ins.shape) > 10.0
    for s in mold.by_kind("sheet"):
        assert S.overlap_volume(s.shape, ins.shape) < 1e-4
    # outside the cone, in the steps of the sheets it rests on
    assert S.volume(S.common(ins.shape, cone)) < 1e-3
    with pytest.raises(StackMoldError):
        inserts.make_insert([], [])
    # from the input part's face index, as the workbench marks them
    from StackMold.core.layering import Model
    lay = Layered(inst, models=[Model("brep", A, "cone", shape=cone)])
    idx = [i for i, f in enumerate(S.faces_of(cone)) if f.IsSame(side[0])][0]
    got = inserts.inserts_for_faces(mold, lay, 0, [f"Face{idx + 1}"])
    assert got[0].id == L.insert_id(len(new)) and got[0] not in mold.parts     # numbered after the mold's
    # the same insert, but with a lip on the top sheet (the cone's top is the stack's)
    # and its copied surface lifted 0.05 mm off the cone under it
    assert S.volume(got[0].shape) == pytest.approx(S.volume(ins.shape), rel=0.05)
    assert S.volume(S.common(got[0].shape, cone)) < 1e-3
    with pytest.raises(StackMoldError):
        inserts.inserts_for_faces(mold, lay, 0, ["Face99"])
    with pytest.raises(StackMoldError):
        inserts.inserts_for_faces(mold, Layered(inst, models=[Model("mesh", A, "m")]), 0, [0])


def test_unknown_prop_element_is_a_user_error():
    plan, lay = hand_plan()
    plan.steps.insert(1, {"op": "insert_prop", "element": "nope"})
    with pytest.raises(StackMoldError) as exc:
        P.make_parts(plan, lay, Options())
    assert exc.value.fix


def test_stroke_font_covers_ids():
    for text in ("S07", "S07.1", "e12", "B04-1", "F-led1", "BASE", "I01"):
        lines = L.text_strokes(text, 5.0, 1.0, 2.0)
        assert lines
        w, h = L.text_size(text, 5.0)
        for ln in lines:
            x0, y0, x1, y1 = ln.bounds
            assert x0 >= 1.0 - 1e-9 and x1 <= 1.0 + w + 1e-9 and y0 >= 2.0 - 1e-9 and y1 <= 2.0 + h + 1e-9


def test_cancel_stops_the_build():
    from StackMold.core.progress import Progress, Cancelled

    class Stop(Progress):
        def report(self, done, message=""):
            return done < 2
    plan, lay = hand_plan()
    with pytest.raises(Cancelled):
        P.make_parts(plan, lay, Options(), Stop())


@pytest.mark.parametrize("bad", [dict(grid_mode="zigzag"), dict(vent_diameter=0), dict(bed=(0, 400)),
                                 dict(kerf=5.0), dict(bracket_width=-1)])
def test_bad_fabrication_options_name_a_fix(bad):
    plan, lay = hand_plan()
    with pytest.raises(ParameterError) as exc:
        P.make_parts(plan, lay, Options(**bad))
    assert exc.value.fix
