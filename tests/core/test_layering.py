"""Parts -> layered instance: frame, layer grid, overrides, brushes,
dissolvable fills, components, checks."""

from pathlib import Path

import numpy as np
import pytest
import shapely
from shapely.geometry import Point, box

from StackMold.core import layering, pipeline
from StackMold.core.errors import InputError, MeshError, ParameterError, StackMoldError
from StackMold.core.pipeline import Brush, BrepText, ComponentSpec, Options, PartSpec

from public_models import MODELS  # tests/data/models; tests/core is on sys.path
needs_models = pytest.mark.skipif(not MODELS.is_dir(), reason="shared models folder not present")


def box_mesh(x0=0, y0=0, z0=0, x1=10, y1=10, z1=10):
    V = np.array([[x, y, z] for z in (z0, z1) for y in (y0, y1) for x in (x0, x1)], dtype=float)
    F = np.array([[0, 2, 1], [1, 2, 3], [4, 5, 6], [5, 7, 6], [0, 1, 4], [1, 5, 4],
                  [2, 6, 3], [3, 6, 7], [0, 4, 2], [2, 4, 6], [1, 3, 5], [3, 7, 5]])
    return V, F


def layered(parts, brushes=(), components=(), **kw):
    o = Options(**kw)
    return pipeline.make_instance(pipeline.load_parts(parts, o), brushes, components, o)


def check_partition(inst):
    for k, layer in enumerate(inst.layers):
        els = layer.elements
        cav = inst.cavity(k)
        assert abs(sum(e.area for e in els) - cav.area) < 1e-6 * max(cav.area, 1)
        for i in range(len(els)):
            assert els[i].polygon.is_valid and els[i].polygon.geom_type == "Polygon"
            for j in range(i + 1, len(els)):
                assert els[i].polygon.intersection(els[j].polygon).area < 1e-6


def test_grid_and_ids():
    L = layered([PartSpec(box_mesh(0, 0, 5, 20, 10, 17), "resin_black")], sheet_thickness=3.0, margin=5)
    inst = L.instance
    assert len(inst.layers) == 4
    assert [(l.z0, l.z1) for l in inst.layers] == [(0, 3), (3, 6), (6, 9), (9, 12)]
    assert [e.id for e in inst.elements()] == ["e0", "e1", "e2", "e3"]
    assert inst.outline.equals(box(-5, -5, 25, 15))
    assert L.translation == (0.0, 0.0, -5.0)
    # The offset lifts the model within the grid; the fifth layer's mid-plane
    # (13.5) is above the top (13): that layer is dropped, with a warning.
    L2 = layered([PartSpec(box_mesh(0, 0, 5, 20, 10, 17), "resin_black")], layer_offset=1.0)
    assert len(L2.instance.layers) == 4 and L2.translation[2] == pytest.approx(-4.0)
    assert any("top 1 mm" in w for w in L2.warnings)
    # On a sphere the offset changes the contours.
    import cadquery as cq
    ball = cq.Workplane("XY").sphere(10).val().wrapped
    a = layered([PartSpec(ball, "resin_black")]).instance
    b = layered([PartSpec(ball, "resin_black")], layer_offset=1.0).instance
    assert a.layers[0].elements[0].area != pytest.approx(b.layers[0].elements[0].area, rel=1e-3)


def test_thickness_checks(monkeypatch):
    part = [PartSpec(box_mesh(0, 0, 0, 10, 10, 32), "resin_black")]
    with pytest.raises(ParameterError) as err:
        layered(part, sheet_thickness=50)
    assert "sheet thickness 50 mm is larger than the model (32 mm tall); use at most 32 mm" in str(err.value)
    with pytest.raises(ParameterError):
        layered(part, sheet_thickness=0)
    with pytest.raises(ParameterError) as err:
        layered(part, sheet_thickness=0.01)
    assert "more than 2000" in str(err.value)
    monkeypatch.setattr(layering, "MAX_LAYERS", 10)
    o = Options(sheet_thickness=2.0)
    with pytest.raises(ParameterError):
        layering.make_instance(layering.load_parts(part, o), options=o)
    L = layering.make_instance(layering.load_parts(part, o), options=o, force=True)
    assert len(L.instance.layers) == 16


def test_later_part_overrides_and_partition():
    a = PartSpec(box_mesh(0, 0, 0, 30, 20, 9), "resin_black", "base")
    b = PartSpec(box_mesh(10, 5, 3, 20, 15, 12), "silicone_blue", "insert")
    inst = layered([a, b]).instance
    check_partition(inst)
    l1 = inst.layers[1]
    assert sorted(e.material for e in l1.elements) == ["resin_black", "silicone_blue"]
    black = next(e for e in l1.elements if e.material == "resin_black")
    assert len(black.polygon.interiors) == 1 and black.area == pytest.approx(600 - 100)
    assert inst.layers[0].elements[0].area == pytest.approx(600)
    assert [e.material for e in inst.layers[3].elements] == ["silicone_blue"]
    # Reversed order: the base wins everywhere it is.
    inst2 = layered([b, a]).instance
    assert {e.material for e in inst2.layers[1].elements} == {"resin_black"}


def test_orientation_rotated_model_gives_same_layers():
    V, F = box_mesh(0, 0, 0, 12, 8, 21)
    V2 = np.c_[V[:, 2], V[:, 0], V[:, 1]]       # the same block lying along x
    ref = layered([PartSpec((V, F), "resin_black")]).instance
    rot = layered([PartSpec((V2, F), "resin_black")], direction=(1, 0, 0)).instance
    assert len(rot.layers) == len(ref.layers) == 7
    for a, b in zip(ref.layers, rot.layers):
        assert a.elements[0].area == pytest.approx(b.elements[0].area)
    # The same for an exact solid, and with an explicit rotation matrix.
    import cadquery as cq
    lying = cq.Workplane("XY").box(21, 12, 8).edges("|X").fillet(2).val().wrapped
    standing = cq.Workplane("XY").box(12, 8, 21).edges("|Z").fillet(2).val().wrapped
    a = layered([PartSpec(standing, "resin_black")]).instance
    b = layered([PartSpec(lying, "resin_black")], direction=(1, 0, 0)).instance
    c = layered([PartSpec(lying, "resin_black")], rotation=(0, 1, 0, 0, 0, 1, 1, 0, 0)).instance
    assert len(a.layers) == len(b.layers) == len(c.layers) == 7
    for la, lb, lc in zip(a.layers, b.layers, c.layers):
        assert la.elements[0].area == pytest.approx(lb.elements[0].area, rel=1e-6)
        assert la.elements[0].area == pytest.approx(lc.elements[0].area, rel=1e-6)
    R = layering.rotation_to_z((1, 0, 0))
    assert np.allclose(R @ [1, 0, 0], [0, 0, 1]) and np.isclose(np.linalg.det(R), 1)
    assert np.allclose(layering.rotation_to_z((0, 0, -1)) @ [0, 0, -1], [0, 0, 1])
    with pytest.raises(ParameterError):
        layered([PartSpec((V, F), "resin_black")], rotation=(1, 0, 0, 0, 1, 0, 0, 0, -1))
    with pytest.raises(ParameterError):
        layered([PartSpec((V, F), "resin_black")], direction=(0, 0, 0))


def test_brushes_on_mesh_depth_and_chord():
    V, F = box_mesh(0, 0, 0, 20, 10, 9)
    part = PartSpec((V, F), "resin_black")
    side = [10, 11]       # the x = 20 side
    inst = layered([part], [Brush(0, side, "silicone_red", depth=2.0)], min_batch_ml=0).instance   # brush geometry, not batches
    check_partition(inst)
    for layer in inst.layers:
        red = [e for e in layer.elements if e.material == "silicone_red"]
        assert len(red) == 1 and red[0].area == pytest.approx(20.0, rel=1e-6)
        assert red[0].polygon.bounds[0] == pytest.approx(18.0)
    # Chord mode on two sides meeting at a corner: the triangle under the chord.
    inst = layered([part], [Brush(0, [10, 11, 6, 7], "silicone_red", mode="chord")], min_batch_ml=0).instance
    red = [e for e in inst.layers[0].elements if e.material == "silicone_red"][0]
    assert red.area == pytest.approx(0.5 * 20 * 10, rel=1e-6)   # corner (20,10), chord (20,0)-(0,10)


def test_brush_on_brep_faces():
    import cadquery as cq
    from StackMold.core.occ import shapes
    solid = cq.Workplane("XY").box(20, 10, 9).translate((10, 5, 4.5)).val().wrapped
    faces = shapes.face_list(solid)
    xmax = [i for i, f in enumerate(faces) if np.isclose(shapes.bounds(f)[0][0], 20)]
    assert len(xmax) == 1
    inst = layered([PartSpec(solid, "resin_black")], [Brush(0, xmax, "silicone_red", depth=2.0)], min_batch_ml=0).instance
    check_partition(inst)
    red = [e for e in inst.layers[1].elements if e.material == "silicone_red"][0]
    assert red.area == pytest.approx(20.0, rel=1e-4)
    with pytest.raises(ParameterError):
        layered([PartSpec(solid, "resin_black")], [Brush(0, [99], "silicone_red")])


def test_exact_sections_keep_arcs_and_match_mesh():
    import cadquery as cq
    from OCP.BRepAdaptor import BRepAdaptor_Curve
    from OCP.GeomAbs import GeomAbs_Circle
    from StackMold.core.occ import section, shapes
    solid = cq.Workplane("XY").box(40, 30, 12).faces(">Z").workplane().hole(10).val().wrapped
    L = layered([PartSpec(BrepText(shapes.to_brep_text(solid)), "plaster")], sheet_thickness=3,
                chordal_tolerance=0.01)
    inst = L.instance
    e = inst.layers[1].elements[0]
    kinds = [BRepAdaptor_Curve(x).GetType() for x in section.edges_of(shapes.from_brep_text(e.brep))]
    assert GeomAbs_Circle in kinds
    assert inst.layers[1].cavity_brep and len(e.polygon.interiors) == 1
    assert e.area == pytest.approx(40 * 30 - np.pi * 25, rel=1e-3)
    # The tessellated solid slices to the same polygons.
    V, F, _ = shapes.tessellate(solid, 0.01)
    M = layered([PartSpec((V, F), "plaster")], sheet_thickness=3).instance
    for a, b in zip(inst.layers, M.layers):
        assert a.elements[0].polygon.symmetric_difference(b.elements[0].polygon).area < 0.5


def test_dissolvable_fill_of_a_trapped_island():
    # A cup upside down: the inside is an island under the cup's top.
    import cadquery as cq
    cup = (cq.Workplane("XY").box(30, 30, 15).translate((0, 0, 7.5))
           .cut(cq.Workplane("XY").box(20, 20, 10).translate((0, 0, 5)))
           .union(cq.Workplane("XY").box(30, 30, 1).translate((0, 0, -10)))).val().wrapped
    # The cup stands on a separate plate below, so the inside is enclosed.
    inst = layered([PartSpec(cup, "plaster")], sheet_thickness=3).instance
    wax = [e for e in inst.elements() if e.material == "beeswax"]
    assert wax and inst.is_dissolvable("beeswax")
    for e in wax:
        assert e.area == pytest.approx(400, rel=1e-6)
        assert inst.object_region(e.layer).intersection(e.polygon).area < 1e-6
    check_partition(inst)


def test_components_and_library():
    V, F = box_mesh(0, 0, 0, 40, 40, 30)
    comps = [ComponentSpec("led1", "led5", (20, 20, 30), (0, 0, 1)),
             ComponentSpec("sw", "box", (0, 20, 15), (-1, 0, 0), dims={"w": 4, "d": 4, "h": 3})]
    L = layered([PartSpec((V, F), "resin_black")], components=comps)
    c = {x.id: x for x in L.instance.components}
    # 8.6 mm long, centred on the surface point at the top (z = 30): its
    # lower half and pocket reach into layer 8; layer 9 is the top layer
    assert c["led1"].layers == (8, 9)
    # A 4 x 4 box on its side around z = 15: its twist about the axis is free,
    # so it spans its circumscribed cylinder (radius 2.83 + clearance).
    assert c["sw"].layers == (3, 6)
    assert L.components[0].dims["d"] == 5.0
    with pytest.raises(ParameterError):
        layered([PartSpec((V, F), "resin_black")], components=[ComponentSpec("x", "box", (0, 0, 0), (0, 0, 1))])


def test_part_outside_the_others_is_reported():
    L = layered([PartSpec(box_mesh(), "resin_black"), PartSpec(box_mesh(30, 0, 0, 40, 10, 10), "silicone_blue")])
    assert any("does not touch" in w for w in L.warnings)


def test_bad_inputs_have_clear_errors(tmp_path):
    (tmp_path / "empty.step").write_text("")
    (tmp_path / "junk.step").write_text("not a step file")
    (tmp_path / "m.dwg").write_text("x")
    for name in ("empty.step", "junk.step", "m.dwg", "missing.stl"):
        with pytest.raises(InputError) as err:
            layered([PartSpec(str(tmp_path / name), "resin_black")])
        assert name in str(err.value) and err.value.fix
    with pytest.raises(InputError):
        layered([PartSpec(box_mesh(), "no_such_material")])
    with pytest.raises(InputError):
        layered([PartSpec(BrepText("garbage"), "resin_black")])
    with pytest.raises(InputError):
        layered([PartSpec(42, "resin_black")])
    V, F = box_mesh()
    with pytest.raises(MeshError) as err:
        layered([PartSpec((V, F[:-1]), "resin_black")])
    assert "--repair" in str(err.value)
    L = layered([PartSpec((V, F[:-1]), "resin_black")], repair=True)
    assert any("repaired" in w for w in L.warnings) and len(L.instance.layers) == 3


@needs_models
@pytest.mark.parametrize("name,kw", [
    ("teapot.stl", dict(repair=True)),
    ("bunny.ply", dict(repair=True, scale=645, direction=(0, 1, 0))),
    ("suzanne.ply", dict(repair=True, scale=40)),
    ("featuretype.STEP", {}),
    ("20mm-xyz-cube.stl", {}),
    ("multibody.stl", dict(repair=True, scale=100)),
    ("busted.STL", dict(repair=True)),
    ("soup.stl", dict(repair=True)),
    ("teapot.stl", {}),
    ("bunny.ply", dict(scale=645)),
])
def test_public_models(name, kw):
    try:
        L = layered([PartSpec(str(MODELS / name), "resin_black")], **kw)
    except StackMoldError as err:
        assert name in ("soup.stl", "teapot.stl", "bunny.ply") and not kw.get("repair") or name == "soup.stl"
        assert err.fix and ("watertight" in str(err) or "soup" in str(err))
        return
    inst = L.instance
    assert 3 <= len(inst.layers) <= 60 and any(l.elements for l in inst.layers)
    check_partition(inst)
    if name == "bunny.ply":
        assert len(inst.layers) == 33
    if name == "featuretype.STEP":
        assert all(e.brep for e in inst.elements())


# ------------------------------------------------------------ face selectors

def test_selector_parsing_and_errors():
    from StackMold.core import brushes
    assert list(brushes.parse("3,5-9")) == [3, 5, 6, 7, 8, 9]
    assert brushes.parse("z>40").args == (2, ">", 40.0)
    assert brushes.parse("x<-2.5").args == (0, "<", -2.5)
    assert brushes.parse("top:15").args == (15.0,)
    assert brushes.parse("normal:-x:30").args == ((-1.0, 0.0, 0.0), 30.0)
    d, ang = brushes.parse("normal:0,0,2:45").args
    assert d == pytest.approx((0, 0, 1)) and ang == 45
    assert brushes.parse("near:1,2,3:4").args == ((1.0, 2.0, 3.0), 4.0)
    # Selectors with arguments take several ':'-separated tokens.
    sel, used = brushes.take(["near", "1,2,3", "4", "silicone_red", "3"])
    assert sel.kind == "near" and used == 3
    for bad in ["top:0", "top:150", "normal:+q:30", "normal:+z:200", "near:1,2:3", "near:1,2,3:0",
                "bunny", "5-2", "z>abc", "top", "3:4"]:
        with pytest.raises(ParameterError):
            brushes.parse(bad)


def tall_box():
    """A 10 x 10 x 20 box standing at z = 5 (its base goes to z = 0)."""
    return box_mesh(0, 0, 5, 10, 10, 25)


def test_selectors_pick_faces_in_the_mold_frame():
    from StackMold.core import brushes
    V, F = tall_box()
    from StackMold.core import meshio
    m = layering.Model("mesh", "resin_black", "box", mesh=meshio.Mesh(V, F))
    base = 5.0    # the lowest point is z = 0 for the selectors
    # Centroids of the side triangles lie at 1/3 and 2/3 of the height.
    top = brushes.resolve(brushes.parse("normal:+z:10"), m, base)
    assert sorted(top.tolist()) == [2, 3]
    assert sorted(brushes.resolve(brushes.parse("normal:-z:10"), m, base).tolist()) == [0, 1]
    assert sorted(brushes.resolve(brushes.parse("top:10"), m, base).tolist()) == [2, 3]
    hi = brushes.resolve(brushes.parse("z>10"), m, base)
    assert set(top.tolist()) < set(hi.tolist()) and not set(hi.tolist()) & {0, 1}
    assert sorted(brushes.resolve(brushes.parse("z<0.5"), m, base).tolist()) == [0, 1]
    # A point just off the middle of the x = 10 wall: only that wall's triangles.
    near = brushes.resolve(brushes.parse("near:10.5,5,10:1"), m, base)
    assert sorted(near.tolist()) == [10, 11]
    # A side view (normals within 45 degrees of +x) is the same wall.
    assert sorted(brushes.resolve(brushes.parse("normal:+x:45"), m, base).tolist()) == [10, 11]


def stacked_box(rows=10, size=10.0, height=20.0):
    """A closed box whose walls are cut into `rows` bands in z: triangles
    small enough in z for height selectors to split it."""
    c = np.array([[0, 0], [size, 0], [size, size], [0, size]], dtype=float)
    V = np.array([[x, y, k * height / rows] for k in range(rows + 1) for x, y in c])
    F = []
    for k in range(rows):
        for i in range(4):
            j = (i + 1) % 4
            a, b, cc, d = k * 4 + i, k * 4 + j, (k + 1) * 4 + j, (k + 1) * 4 + i
            F += [[a, b, cc], [a, cc, d]]
    t = rows * 4
    F += [[0, 2, 1], [0, 3, 2], [t, t + 1, t + 2], [t, t + 2, t + 3]]
    return V, np.array(F)


def test_selector_brushes_split_a_part_by_height():
    from StackMold.core import brushes
    parts = [PartSpec(stacked_box(), "resin_black")]
    L = layered(parts, [Brush(0, brushes.parse("z>10"), "silicone_red", 2.0)], sheet_thickness=2.0, min_batch_ml=0)
    assert not any("repaired" in w or "inside out" in w for w in L.warnings)
    mats = [{e.material for e in l.elements} for l in L.instance.layers]
    assert len(mats) == 10
    assert all(m == {"resin_black"} for m in mats[:5])                   # below z = 10
    assert all(m == {"resin_black", "silicone_red"} for m in mats[5:])    # a 2 mm band inside the wall
    red = [e for e in L.instance.layers[7].elements if e.material == "silicone_red"]
    assert sum(e.area for e in red) == pytest.approx(100 - 36, rel=1e-6)
    assert any("paints" in w and "z>10" in w for w in L.warnings)
    check_partition(L.instance)
    # A cap: the top 15 % of the height, painted through the whole section.
    L = layered(parts, [Brush(0, brushes.parse("top:15"), "silicone_red", 20.0)], sheet_thickness=2.0, min_batch_ml=0)
    mats = [{e.material for e in l.elements} for l in L.instance.layers]
    assert mats[-1] == {"silicone_red"} and mats[0] == {"resin_black"}
    with pytest.raises(ParameterError, match="picks no triangles"):
        layered(parts, [Brush(0, brushes.parse("z>100"), "silicone_red")])


def test_selectors_on_brep_faces():
    from StackMold.core import brushes
    from StackMold.core.occ import shapes
    import cadquery as cq
    cyl = cq.Workplane("XY").circle(10).extrude(12).val().wrapped
    m = layering.Model("brep", "resin_black", "cyl", shape=cyl)
    tops = brushes.resolve(brushes.parse("normal:+z:5"), m, 0.0)
    assert len(tops) == 1
    lo, hi = shapes.bounds(shapes.face_list(cyl)[int(tops[0])])
    assert lo[2] == pytest.approx(12, abs=1e-6) and hi[2] == pytest.approx(12, abs=1e-6)
    side = brushes.resolve(brushes.parse("near:10,0,6:0.5"), m, 0.0)
    assert len(side) == 1 and side[0] != tops[0]
    L = layered([PartSpec(cyl, "resin_black")], [Brush(0, brushes.parse("near:10,0,6:0.5"), "silicone_red", 2.0)])
    assert all({"resin_black", "silicone_red"} <= {e.material for e in l.elements} for l in L.instance.layers)
