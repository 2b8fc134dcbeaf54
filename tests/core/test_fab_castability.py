"""Castability rules 6-9 (castability.md) in what is cut, fitted, sealed
and written: one test per rule, each breaking it and expecting it to be
refused or detected, and the laser path bug that cut a prop as a chord."""

import math
import os
import shutil
import xml.etree.ElementTree as ET

import pytest
from shapely import affinity
from shapely.geometry import Point, box
from shapely.ops import unary_union

from StackMold.core import compat, verify
from StackMold.core.castability import THRESHOLDS
from StackMold.core.materials import DEFAULT, Material
from StackMold.core.model import Instance, Layer, Element, Plan, Layered
from StackMold.core.pipeline import Options
from StackMold.core.fabrication import parts as P, nesting, manual, outputs, dxf
from StackMold.core.segments import loops_region
from StackMold.core.occ import solids as S

RESIN, SILICONE, WAX = "resin_black", "silicone_blue", "beeswax"
T = 3.0


def _slab_plan():
    """Four layers in a 100 x 60 outline: a column of discs and a column
    of squares under a wide slab in layer 3, so sheet 2's top face lies
    under the slab; prop q0 (layer 0) comes out from under two sheets."""
    disc = Point(50, 30).buffer(5, quad_segs=16)
    sq = box(20, 20, 30, 40)
    els = [[Element(f"d{k}", k, RESIN, disc), Element(f"q{k}", k, RESIN, sq)] for k in range(3)]
    els.append([Element("s3", 3, RESIN, box(15, 12, 85, 48))])
    layers = [Layer(k, k * T, (k + 1) * T, els[k]) for k in range(4)]
    inst = Instance(T, box(0, 0, 100, 60), {RESIN: DEFAULT[RESIN]}, layers)
    steps = [{"op": "add_sheets", "to": 3}, {"op": "insert_prop", "element": "q0"},
             {"op": "cast", "material": RESIN, "elements": ["d0", "d1", "d2"]}, {"op": "cure"},
             {"op": "remove_prop", "element": "q0"},
             {"op": "cast", "material": RESIN, "elements": ["q0", "q1", "q2"]}, {"op": "cure"},
             {"op": "add_sheets", "to": 4},
             {"op": "cast", "material": RESIN, "elements": ["s3"]}, {"op": "cure"}, {"op": "demold"}]
    return Plan(inst, steps, {}), Layered(inst)


@pytest.fixture(scope="module")
def slab():
    plan, lay = _slab_plan()
    o = Options(kerf=0.3, grid_spacing=10.0)
    return plan, P.make_parts(plan, lay, o), o


# ---------------------------------------------------------------- rule 6

def _on_cast(p, inst, lines):
    n = len(inst.layers)
    face = p.extra.get("engraved_face") or "top"
    k = p.layer
    cast = inst.cavity(k + 1) if face == "top" and k + 1 < n else inst.cavity(k - 1) if face == "bottom" and k > 0 \
        else None
    if cast is None or cast.is_empty:
        return 0.0
    zone = cast.buffer(THRESHOLDS.get("engrave_margin", 1.0) - 0.05)
    return sum(ln.intersection(zone).length for ln in lines)


def test_rule6_engraving_only_on_faces_that_touch_no_cast(slab, tmp_path):
    plan, mold, o = slab
    inst = plan.instance
    for p in mold.by_kind("sheet", "prop"):
        assert _on_cast(p, inst, p.profile.engrave + p.profile.perforate) == 0.0, p.id
    base = mold.part("BOX_BASE")          # the first cast stands on it
    assert sum(ln.intersection(inst.cavity(0).buffer(0.95)).length for ln in base.profile.engrave) == 0.0
    # sheet 2 lies under the slab: it is engraved underneath, and the files say so
    s1 = mold.part("S02")
    assert s1.extra["engraved_face"] == "bottom" and s1.profile.engrave
    assert nesting.part_paths(s1, o.kerf).face == "bottom"
    res = outputs.write_outputs(mold, plan, o, tmp_path / "m", step=False)
    svg = open(os.path.join(res.out_dir, "laser", "sheet_01.svg"), encoding="utf-8").read()
    assert 'id="S02-engrave" data-face="bottom"' in svg
    assert dxf.ENGRAVE_BOTTOM in open(os.path.join(res.out_dir, "laser", "sheet_01.dxf")).read()
    html = open(os.path.join(res.out_dir, "manual", "index.html"), encoding="utf-8").read()
    assert "Engraved side <b>down</b>" in html


def test_rule6_perforations_avoid_both_faces(tmp_path):
    plan, lay = _slab_plan()
    mold = P.make_parts(plan, lay, Options(grid_spacing=10.0, grid_mode="perforate"))
    inst = plan.instance
    for p in mold.by_kind("sheet"):
        zone = unary_union([inst.cavity(k) for k in (p.layer - 1, p.layer + 1) if 0 <= k < len(inst.layers)])
        assert sum(ln.intersection(zone.buffer(0.95)).length for ln in p.profile.perforate) == 0.0, p.id


# ---------------------------------------------------------------- rule 7

def test_rule7_brackets_clamp_any_stack_within_the_stock_tolerance(slab):
    _, mold, _ = slab
    tol = THRESHOLDS["stock_tolerance"]
    brackets = mold.by_kind("bracket")
    assert brackets
    wedges = {w.extra["bracket"]: w for w in mold.by_kind("wedge")}
    for b in brackets:
        g = b.extra["grip_mm"]
        assert b.extra["grip_min_mm"] <= g * (1 - tol) + 1e-6, b.id
        assert b.extra["grip_max_mm"] >= g * (1 + tol) - 1e-6, b.id
        # the jaws stand apart by more than the thickest stack: measured on the cut profile
        x = b.profile.geom.bounds[0] + Options().bracket_width + 1.0     # just past the stem
        col = b.profile.geom.intersection(box(x, -1e3, x + 0.01, 1e3))
        ys = sorted(y for g_ in getattr(col, "geoms", [col]) for y in (g_.bounds[1], g_.bounds[3]))
        gap = max(ys[i + 1] - ys[i] for i in range(1, len(ys) - 1, 2))
        assert gap >= g * (1 + tol), b.id
        w = wedges[b.id]                      # a wedge, cut, takes up the rest
        assert w.profile is not None and S.is_closed_solid(w.shape)
        assert w.extra["thick_mm"] - w.extra["thin_mm"] >= 2 * tol * g


def test_rule7_printed_parts_get_their_clearance_in_the_sheets():
    from test_fabrication import _block_with_component
    plan, lay = _block_with_component()
    mold = P.make_parts(plan, lay, Options())
    fx = next(iter(mold.fixtures.values()))
    pc = THRESHOLDS["print_clearance"]
    for k, foot in fx.cutouts.items():
        sheet = unary_union([p.profile.geom for p in mold.sheets_of_layer(k)])
        # nothing of the sheet within the clearance around the fixture's footprint
        assert sheet.intersection(foot.buffer(pc - 0.01, join_style=2)).area < 1e-6, k


def test_rule7_props_slide_in_and_can_be_pulled_out(slab):
    plan, mold, o = slab
    emap = plan.instance.element_map()
    fit = THRESHOLDS["prop_fit"]
    prop = mold.part("P_q0")
    e = emap["q0"]
    # cut to the compartment less prop_fit per side, whatever the kerf (0.3 here)
    want = e.polygon.buffer(-fit, join_style=2)
    outer = box(*prop.profile.geom.bounds)
    assert outer.symmetric_difference(box(*want.bounds)).area < 1e-6
    # the laser path is the prop grown by half the kerf
    region = loops_region([lp for lp in nesting.part_paths(prop, o.kerf).cut if lp[0][0] != "circle"])
    assert region.area == pytest.approx(want.buffer(o.kerf / 2, join_style=2).area, rel=1e-3)
    # it comes out 6 mm deep, twice its thickness: a hook hole
    assert prop.extra["depth_mm"] > T
    assert "hook" in prop.extra["pull"]
    holes = [c for _, cs in prop.profile.flat.pieces for c in cs]
    assert len(holes) == prop.extra["vents"] + 1


def test_rule7_a_sheet_fits_the_box_one_way_only(slab):
    plan, mold, _ = slab
    R = plan.instance.outline
    post = mold.part("BOX_KEY")
    b = S.bbox(post.shape)
    foot = box(b[0], b[1], b[3], b[4])
    cx, cy = R.centroid.x, R.centroid.y
    for p in mold.by_kind("sheet"):
        if not p.extra["frame"]:
            continue
        g = p.profile.geom
        assert not g.intersects(foot), p.id                                     # as cut: fits
        assert affinity.rotate(g, 180, origin=(cx, cy)).intersects(foot), p.id   # turned round: does not
        assert affinity.scale(g, -1, 1, origin=(cx, cy)).intersects(foot), p.id  # turned over: does not


def test_sprues_are_cut_through_the_sheets_they_cross():
    plan, lay = _slab_plan()
    plan.extra["sprues"] = [{"id": "sp1", "cast": 0, "xy": [70.0, 30.0], "diameter": 4.0, "layers": [1, 2]}]
    mold = P.make_parts(plan, lay, Options())
    hole = Point(70, 30).buffer(1.9)
    for k in range(3):       # layer 3 is the slab's cavity there
        sheet = unary_union([p.profile.geom for p in mold.sheets_of_layer(k)])
        assert sheet.intersects(hole) == (k == 0), k
        flat = [c for p in mold.sheets_of_layer(k) for _, cs in p.profile.flat.pieces for c in cs] \
            if all(p.profile.flat is not None for p in mold.sheets_of_layer(k)) else []
        if k in (1, 2) and flat:
            assert (70.0, 30.0, 2.0) in flat          # a true circle for the laser


# ---------------------------------------------------------------- rule 8

def _silicone_on_resin():
    inst = Instance(T, box(0, 0, 60, 60), {RESIN: DEFAULT[RESIN], SILICONE: DEFAULT[SILICONE]},
                    [Layer(0, 0, T, [Element("r0", 0, RESIN, box(10, 10, 50, 50))]),
                     Layer(1, T, 2 * T, [Element("s1", 1, SILICONE, box(15, 15, 45, 45))])])
    steps = [{"op": "add_sheets", "to": 1}, {"op": "cast", "material": RESIN, "elements": ["r0"]},
             {"op": "cure"}, {"op": "add_sheets", "to": 2},
             {"op": "cast", "material": SILICONE, "elements": ["s1"]}, {"op": "cure"}, {"op": "demold"}]
    return Plan(inst, steps, {"rules": "mold-model/2"})


def test_rule8_a_cast_against_an_inhibiting_cure_needs_a_seal():
    plan = _silicone_on_resin()
    assert DEFAULT[SILICONE].inhibited_by and DEFAULT[SILICONE].seal
    res = verify.verify(plan)
    assert not res.ok and res.step == 4 and "seal" in res.reason and RESIN in res.reason
    sealed = compat.with_seals(plan)
    seals = [s for s in sealed.steps if s["op"] == "seal"]
    assert seals == [{"op": "seal", "interface": [RESIN, SILICONE], "product": DEFAULT[SILICONE].seal,
                      "elements": ["r0"]}]
    assert verify.verify(sealed).ok, verify.verify(sealed).describe()
    assert sealed.summary["seals"] == 1
    # silicone does not bond to resin: reported, with advice
    assert {"cured": RESIN, "cast": SILICONE, "elements": ["r0"]} in sealed.summary["no_bond"]
    assert compat.no_bond_interfaces(sealed)[0][:2] == (RESIN, SILICONE)
    # a seal before the resin has cured is refused
    early = Plan(plan.instance, [plan.steps[0], {"op": "seal", "interface": [RESIN, SILICONE]}] + plan.steps[1:],
                 plan.summary)
    r2 = verify.verify(early)
    assert not r2.ok and r2.op == "seal"


def test_rule8_library_fields_round_trip():
    m = Material.from_json("x", {"kind": "silicone", "inhibited_by": ["tin", "resin_black"], "no_bond": "wax",
                                 "seal": "lacquer", "cure_system": "platinum"})
    assert m.inhibited_by == ("tin", "resin_black") and m.no_bond == ("wax",)
    assert Material.from_json("x", m.to_json()) == m


# ---------------------------------------------------------------- rule 9

def _wax_plan():
    """A wax cast beside a tiny resin one (0.1 ml, below min_batch_ml)."""
    inst = Instance(T, box(0, 0, 60, 40), {RESIN: DEFAULT[RESIN], WAX: DEFAULT[WAX]},
                    [Layer(0, 0, T, [Element("r0", 0, RESIN, box(10, 10, 16, 16)),
                                     Element("w0", 0, WAX, box(40, 15, 50, 25))])])
    steps = [{"op": "add_sheets", "to": 1}, {"op": "insert_prop", "element": "w0"},
             {"op": "cast", "material": RESIN, "elements": ["r0"]}, {"op": "cure"},
             {"op": "remove_prop", "element": "w0"},
             {"op": "cast", "material": WAX, "elements": ["w0"]}, {"op": "cure"}, {"op": "demold"}]
    return Plan(inst, steps, {}), Layered(inst)


def test_rule9_manual_seals_releases_melts_wax_and_mixes_minimum_batches(tmp_path):
    plan, lay = _wax_plan()
    o = Options()
    mold = P.make_parts(plan, lay, o)
    res = outputs.write_outputs(mold, plan, o, tmp_path / "m", step=False)
    html = open(os.path.join(res.out_dir, "manual", "index.html"), encoding="utf-8").read()
    assert "Before the first cast" in html and "<b>Seal</b>" in html and "<b>Release</b>" in html
    assert "Brush release agent on it first" in html            # every prop
    assert "melted, not mixed" in html and "beeswax mixed and degassed" not in html
    assert "Minimum batch" in html                                  # the resin is 0.1 ml
    assert "oven" in html                                           # how to melt the fill out


def test_rule9_top_views_draw_only_the_vents_of_their_cast(slab):
    plan, mold, _ = slab
    stack = manual._Stack(mold, plan)
    mold.vents = [{"cast": 1, "x": 30.0, "y": 30.0, "layer": 0, "diameter": 3.0, "through": []},
                  {"cast": 2, "x": 70.0, "y": 30.0, "layer": 0, "diameter": 3.0, "through": []}]
    state = {e.id: "empty" for e in plan.instance.elements()}
    one = stack.top_view(3, state, [], "t", (), 1)
    assert one.count('class="vent"') == 1


# ------------------------------------------------- the files agree (laser path)

# turtle prop P_e29 (layer 7): a sphere's section with the neck cylinder's;
# OCCT's kerf offset of its shrunk face dropped every edge but one arc
E29 = os.path.join(os.path.dirname(__file__), "data", "turtle_e29.brep")


def test_a_prop_whose_offset_drops_edges_is_still_cut_whole():
    text = open(E29).read()
    face = S.faces_from_brep(text)[0]
    from StackMold.core.segments import loops_region as region_of
    geom = region_of(S.face_loops(face)).buffer(0)
    off = S.offset_face(face, -0.05)
    prof = P.Profile(geom.buffer(-0.05, join_style=2), off)
    part = type("Part", (), {"profile": prof, "extra": {}, "id": "P_e29"})()
    pp = nesting.part_paths(part, 0.1)
    got = loops_region(pp.cut)
    want = prof.geom.buffer(0.05)
    assert got.symmetric_difference(want).area < 0.02 * want.area


def test_a_prop_shrunk_with_sharp_inner_corners_is_cut_with_its_arcs():
    face = S.faces_from_brep(open(E29).read())[0]
    geom = loops_region(S.face_loops(face)).buffer(0)
    off = P._shrunk_face(face, 0.05)
    assert off is not None
    prof = P.Profile(geom.buffer(-0.05, join_style=2), off)
    part = type("Part", (), {"profile": prof, "extra": {}, "id": "P_e29"})()
    pp = nesting.part_paths(part, 0.1)
    assert any(s[0] == "arc" for lp in pp.cut for s in lp)          # exact, not a polygon
    got = loops_region(pp.cut)
    assert got.symmetric_difference(geom).area < 0.02 * geom.area   # back on the compartment's outline
