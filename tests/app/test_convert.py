"""Conversions between FreeCAD shapes and the core's values."""

import numpy as np
import pytest

pytestmark = pytest.mark.freecad


@pytest.fixture
def cv():
    from StackMold.app import convert
    return convert


def test_brep_text_round_trip_through_ocp(cv):
    import Part
    from StackMold.core.occ import shapes
    from OCP.BRepCheck import BRepCheck_Analyzer
    cyl = Part.makeCylinder(4, 10).cut(Part.makeBox(2, 2, 10))
    text = cv.to_brep(cyl)
    ocp = shapes.from_brep_text(text)            # FreeCAD's OCCT -> the core's OCCT
    assert BRepCheck_Analyzer(ocp).IsValid()
    assert shapes.volume(ocp) == pytest.approx(cyl.Volume, rel=1e-9)
    back = cv.from_brep(shapes.to_brep_text(ocp))   # and back
    assert back.isValid() and back.Volume == pytest.approx(cyl.Volume, rel=1e-9)
    # Face order survives, so brushed face indices mean the same faces.
    assert [round(f.Area, 6) for f in back.Faces] == [round(f.Area, 6) for f in cyl.Faces]
    assert len(shapes.face_list(ocp)) == len(cyl.Faces)


def test_polygon_face_keeps_holes(cv):
    from shapely.geometry import box
    poly = box(0, 0, 10, 10).difference(box(2, 2, 4, 4)).difference(box(6, 6, 8, 8))
    face = cv.polygon_face(poly, z=3)
    assert face.isValid() and face.Area == pytest.approx(poly.area)
    assert len(face.Wires) == 3
    assert face.BoundBox.ZMin == pytest.approx(3) and face.BoundBox.ZMax == pytest.approx(3)


def test_element_solid_spans_its_layer(cv):
    from StackMold.core import instances
    inst = instances.four_layer_ab()
    e = inst.layers[2].elements[1]
    s = cv.element_solid(e, inst.layers[2])
    assert s.isValid() and s.Volume == pytest.approx(e.polygon.area * 3.0)
    assert (s.BoundBox.ZMin, s.BoundBox.ZMax) == pytest.approx((6.0, 9.0))


def test_mold_placement_undoes_the_core_transform(cv):
    import FreeCAD
    R = ((0.0, 0.0, -1.0), (0.0, 1.0, 0.0), (1.0, 0.0, 0.0))   # model +X -> mold +Z... and so on
    t = (5.0, -2.0, 7.0)
    p_model = np.array([1.0, 2.0, 3.0])
    p_mold = np.array(R) @ p_model + np.array(t)
    back = cv.mold_placement(R, t).multVec(FreeCAD.Vector(*p_mold))
    assert (back.x, back.y, back.z) == pytest.approx(tuple(p_model))


def test_mesh_feature_arrays_are_in_the_document_frame(doc, cv):
    import FreeCAD
    import Mesh
    import Part
    m = doc.addObject("Mesh::Feature", "M")
    m.Mesh = Mesh.Mesh(Part.makeBox(1, 2, 3).tessellate(0.1))
    m.Placement.Base = FreeCAD.Vector(10, 0, 0)
    doc.recompute()
    v, f = cv.mesh_arrays(m.Mesh)
    assert v.shape[1] == 3 and f.shape == (12, 3)
    assert v[:, 0].min() == pytest.approx(10.0) and v[:, 2].max() == pytest.approx(3.0)
    spec = cv.part_spec(m, "plaster")
    assert spec.material == "plaster" and spec.name == "M"


def test_unusable_sources_name_the_fix(doc, cv):
    import Part
    from StackMold.core.errors import InputError
    wire = doc.addObject("Part::Feature", "Wire")
    wire.Shape = Part.makePolygon([(0, 0, 0), (1, 0, 0), (1, 1, 0)])
    with pytest.raises(InputError, match="not a closed solid"):
        cv.part_spec(wire, "resin_black")
    with pytest.raises(InputError, match="select faces"):
        cv.face_index("Edge3")
    assert cv.face_index("Face12") == 11


def test_bodies_and_links_resolve_to_placed_solids(doc, cv):
    import FreeCAD
    from StackMold.core.occ import shapes
    body = doc.addObject("PartDesign::Body", "Body")
    feat = doc.addObject("PartDesign::AdditiveBox", "Block")
    body.addObject(feat)
    feat.Length, feat.Width, feat.Height = 4, 5, 6
    body.Placement.Base = FreeCAD.Vector(0, 0, 10)
    src = doc.addObject("Part::Box", "Src")
    link = doc.addObject("App::Link", "Link")
    link.LinkedObject = src
    link.Placement.Base = FreeCAD.Vector(100, 0, 0)
    doc.recompute()
    for obj, volume, zmin, xmin in ((body, 120.0, 10.0, 0.0), (link, 1000.0, 0.0, 100.0)):
        spec = cv.part_spec(obj, "resin_black")
        shape = shapes.from_brep_text(spec.source.text)
        assert shapes.volume(shape) == pytest.approx(volume)
        lo, _hi = shapes.bounds(shape)
        assert (lo[0], lo[2]) == pytest.approx((xmin, zmin)), lo
