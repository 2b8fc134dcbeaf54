"""The mold as a FreeCAD document, headless: planning, children, parameter
changes, fixtures, failure, save and reopen, export."""

import json

import pytest

pytestmark = pytest.mark.freecad


@pytest.fixture
def fc():
    """FreeCAD and the StackMold app modules (imported only when FreeCAD is there)."""
    import FreeCAD
    import Part
    import StackMold
    from StackMold.app import make, children, planner_object, steps
    from StackMold.core import planfile, pipeline

    class M:
        pass
    m = M()
    m.FreeCAD, m.Part, m.StackMold = FreeCAD, Part, StackMold
    m.make, m.children, m.po, m.steps = make, children, planner_object, steps
    m.planfile, m.pipeline = planfile, pipeline
    return m


def mold_parts(planner, fc):
    return [o for o in planner.InList if fc.children.is_mold_part(o)]


def leftovers(doc):
    """Objects that a finished recompute must not leave behind."""
    return [(o.Name, o.State) for o in doc.Objects
            if "Touched" in o.State or "Invalid" in o.State or getattr(o, "Stale", False)]


def in_mold_frame(shape, planner):
    s = shape.copy()
    s.transformShape(planner.MoldPlacement.inverse().toMatrix())
    return s


def check_mold(planner, fc):
    """Counts, plan and children agree; every part is a valid solid, every
    sheet spans exactly its layer."""
    doc = planner.Document
    assert leftovers(doc) == []
    assert not planner.Status.startswith(("Planning failed", "Internal error")), planner.Status
    plan = fc.planfile.loads(planner.PlanJson)
    assert planner.SheetCount == len(plan.instance.layers)
    assert planner.CastCount == plan.count("cast")
    assert planner.CureCount == plan.count("cure")
    assert planner.CastCount >= planner.LowerBound >= 1
    result = fc.pipeline.verify(plan)
    assert result.ok, f"step {result.step} {result.op}: {result.reason}"
    parts = mold_parts(planner, fc)
    ids = [o.PartId for o in parts]
    assert len(ids) == len(set(ids))
    assert set(ids) == {e.part.id for e in planner.Proxy.result().parts.values() if e.part.kind != "fixture"}
    sheet_layers = sorted({o.Layer for o in parts if o.Kind == "sheet"})
    assert sheet_layers == list(range(planner.SheetCount))
    for o in parts:
        s = o.Shape
        assert not s.isNull(), o.Label
        assert s.isValid(), f"{o.Label} ({o.Kind}) is not a valid solid after the BREP round trip"
        assert s.Solids and s.Volume > 0, o.Label
        assert o.Label == o.Engraved == planner.Proxy.result().entry(o.PartId).part.label
        if o.Kind == "sheet":
            layer = plan.instance.layers[o.Layer]
            bb = in_mold_frame(s, planner).BoundBox
            assert bb.ZMin == pytest.approx(layer.z0, abs=1e-6), o.Label
            assert bb.ZMax == pytest.approx(layer.z1, abs=1e-6), o.Label
    # Children sit in their groups.
    groups = fc.children.groups_of(planner)
    for o in parts:
        role = fc.children.KINDS[o.Kind][0]
        assert o in groups[role].Group, (o.Label, role)
    return plan


def test_figurine_mold_follows_thickness_and_direction(doc, fc):
    planner = fc.make.make_example_mold(doc, "figurine")
    assert planner.SheetThickness.Value == 3.0
    doc.recompute()
    plan = check_mold(planner, fc)
    assert planner.SheetCount == 16
    assert planner.CastCount == 3 and planner.Optimal
    assert planner.PropCount == sum(1 for s in plan.steps if s["op"] == "insert_prop") or planner.PropCount > 0
    assert "verified" in planner.Status
    sheets3 = len([o for o in mold_parts(planner, fc) if o.Kind == "sheet"])

    planner.SheetThickness = 2
    doc.recompute()
    plan2 = check_mold(planner, fc)
    assert plan2.instance.sheet_thickness == 2.0
    assert planner.SheetCount == 24
    assert len([o for o in mold_parts(planner, fc) if o.Kind == "sheet"]) > sheets3
    assert planner.RecomputeTime > 0

    # Cast along -X: the model lies on its side and the sheets stand upright
    # in the document (thin along X).
    planner.CastDirection = fc.FreeCAD.Vector(-1, 0, 0)
    doc.recompute()
    check_mold(planner, fc)
    for o in mold_parts(planner, fc):
        if o.Kind == "sheet":
            bb = o.Shape.BoundBox
            assert bb.XLength == pytest.approx(2.0, abs=1e-6), o.Label
            assert bb.ZLength > 10
    # Back down to 3 mm: fewer sheets again, nothing stale left.
    planner.SheetThickness = 3
    planner.CastDirection = fc.FreeCAD.Vector(0, 0, 1)
    doc.recompute()
    check_mold(planner, fc)
    assert planner.SheetCount == 16 and planner.CastCount == 3


def two_box_mold(doc, fc, **params):
    a = doc.addObject("Part::Box", "Left")
    a.Length, a.Width, a.Height = 10, 10, 12
    b = doc.addObject("Part::Box", "Right")
    b.Length, b.Width, b.Height = 10, 10, 12
    b.Placement.Base = fc.FreeCAD.Vector(10, 0, 0)
    doc.recompute()
    return fc.StackMold.make_mold(doc, [(a, "resin_black"), (b, "silicone_blue")], **params)


def test_two_materials_and_mesh_source(doc, fc):
    import Mesh
    planner = two_box_mold(doc, fc, SheetThickness=3, Margin=5)
    # Replace the second box by a mesh of it: meshes are sources too.
    right = doc.getObject("Right")
    mesh = doc.addObject("Mesh::Feature", "RightMesh")
    mesh.Mesh = Mesh.Mesh(right.Shape.tessellate(0.01))
    planner.Parts = [doc.getObject("Left"), mesh]
    doc.recompute()
    plan = check_mold(planner, fc)
    assert planner.SheetCount == 4
    assert set(plan.instance.used_materials()) == {"resin_black", "silicone_blue"}
    assert planner.CastCount >= 2
    # The outline is the footprint grown by the margin.
    minx, miny, maxx, maxy = plan.instance.outline.bounds
    assert maxx - minx == pytest.approx(20 + 2 * 5, abs=1e-6)


def test_failed_planning_keeps_last_result(doc, fc):
    planner = two_box_mold(doc, fc)
    doc.recompute()
    check_mold(planner, fc)
    before_json = planner.PlanJson
    before = {o.Name: o.Digest for o in mold_parts(planner, fc)}
    planner.SheetThickness = 0
    doc.recompute()
    assert planner.Status.startswith("Planning failed: sheet thickness")
    assert "give a thickness" in planner.Status       # the fix, not just the cause
    assert planner.PlanJson == before_json
    assert {o.Name: o.Digest for o in mold_parts(planner, fc)} == before
    planner.Materials = ["resin_black", "no_such_resin"]
    planner.SheetThickness = 3
    doc.recompute()
    assert "unknown material 'no_such_resin'" in planner.Status
    assert {o.Name: o.Digest for o in mold_parts(planner, fc)} == before
    planner.Materials = ["resin_black", "silicone_red"]
    doc.recompute()
    check_mold(planner, fc)
    assert "silicone_red" in fc.planfile.loads(planner.PlanJson).instance.used_materials()


def test_parameters_map_onto_options(doc, fc):
    planner = two_box_mold(doc, fc, SheetThickness=2.5, Kerf=0.15, BedWidth=300, BedHeight=200,
                           CastDirection=(0, 1, 0), TimeLimit=4, GridMode="off")
    opts = fc.po.options_of(planner)
    assert (opts.sheet_thickness, opts.kerf, opts.bed, opts.direction, opts.time_limit, opts.grid_mode) == \
        (2.5, 0.15, (300.0, 200.0), (0.0, 1.0, 0.0), 4.0, "off")
    # Every user-facing Options field has its planner property.
    mapped = {f.split("[")[0] for f in fc.po.OPTION_FOR.values()}
    internal = {"rotation", "eps_len", "eps_area"}
    assert set(fc.pipeline.Options().to_json()) - internal == mapped
    with pytest.raises(TypeError, match="SheetThicknes"):
        fc.StackMold.make_mold(doc, [(doc.getObject("Left"), "resin_black")], SheetThicknes=3)


def test_preferences_are_the_defaults_of_new_molds(doc, fc):
    prefs = fc.FreeCAD.ParamGet(fc.po.PARAM_PATH)
    prefs.SetFloat("Kerf", 0.22)
    prefs.SetFloat("SheetThickness", 4.0)
    try:
        planner = two_box_mold(doc, fc, SheetThickness=2)
        assert planner.Kerf.Value == pytest.approx(0.22)
        assert planner.SheetThickness.Value == 2.0      # explicit parameters win
    finally:
        prefs.RemFloat("Kerf")
        prefs.RemFloat("SheetThickness")


def test_deleting_a_source_part_keeps_the_other_materials(doc, fc):
    planner = two_box_mold(doc, fc)
    extra = doc.addObject("Part::Box", "Middle")
    fc.make.assign_material(planner, extra, "silicone_red")
    assert list(planner.Materials) == ["resin_black", "silicone_blue", "silicone_red"]
    doc.removeObject("Right")
    assert [o.Name for o in planner.Parts] == ["Left", "Middle"]
    assert list(planner.Materials) == ["resin_black", "silicone_red"]


def test_old_files_get_new_properties(doc, fc):
    planner = two_box_mold(doc, fc)
    planner.removeProperty("Spillage")
    planner.removeProperty("Warnings")
    planner.Proxy.onDocumentRestored(planner)
    assert "Spillage" in planner.PropertiesList and "Warnings" in planner.PropertiesList
    assert planner.Spillage == pytest.approx(fc.pipeline.Options().spillage)
    assert planner.Proxy.__getstate__() == {"type": fc.po.TYPE, "version": 1}
    json.dumps(planner.Proxy.__getstate__())


def untimed(plan_json):
    """The plan without the search's wall-clock times, the one part that may differ."""
    d = json.loads(plan_json)
    d.get("summary", {}).pop("search_ms", None)
    d.get("summary", {}).pop("best_found_ms", None)
    return d


def digests(planner, fc):
    return {o.Label: o.Digest for o in planner.InList if fc.children.is_mold_child(o)}


def test_fixture_edit_updates_only_its_sheets(doc, fc):
    planner = fc.make.make_example_mold(doc, "figurine")
    doc.recompute()
    # on the body's front, in the left half (a component across the two halves' seam is refused)
    led = fc.StackMold.add_component(planner, "led5", (-5, -6, 16.5), (0, -1, 0))
    assert "Touched" in planner.State          # a new component is a planner input
    doc.recompute()
    plan = check_mold(planner, fc)
    assert any(s["op"] in ("insert_component", "insert_fixture") and s["id"] in (led.ComponentId, "F_" + led.ComponentId)
               for s in plan.steps)
    first = list(led.Layers)
    assert len(first) == 2 and first[0] <= first[1]
    assert not led.Shape.isNull() and led.Shape.isValid()
    before = digests(planner, fc)

    led.Point = fc.FreeCAD.Vector(-5, -6, 22.5)     # two layers up
    assert "Touched" in planner.State
    doc.recompute()
    check_mold(planner, fc)
    second = list(led.Layers)
    assert second[0] > first[0]
    after = digests(planner, fc)
    changed = {k for k in after if before.get(k) != after[k]}
    assert led.Label in changed
    sheets = {o.Label: o.Layer for o in mold_parts(planner, fc) if o.Kind == "sheet"}
    near = set(range(first[0] - 1, first[1] + 2)) | set(range(second[0] - 1, second[1] + 2))
    changed_sheets = {k for k in changed if k in sheets}
    assert changed_sheets, "moving the fixture must change the sheets it crosses"
    assert all(sheets[k] in near for k in changed_sheets), (changed_sheets, first, second)
    assert changed - changed_sheets == {led.Label}, "only the fixture and its sheets change"


def test_save_reopen_recompute_is_identical(doc, fc, tmp_path):
    planner = two_box_mold(doc, fc)
    fc.StackMold.add_component(planner, "switch6", (5, 0, 6), (0, -1, 0))
    doc.recompute()
    check_mold(planner, fc)
    plan_json = planner.PlanJson
    shapes = {o.PartId: (o.Digest, o.Shape.Volume) for o in mold_parts(planner, fc)}
    path = str(tmp_path / "mold.FCStd")
    doc.saveAs(path)
    name = planner.Name
    fc.FreeCAD.closeDocument(doc.Name)

    doc2 = fc.FreeCAD.openDocument(path)
    try:
        p2 = doc2.getObject(name)
        assert fc.po.is_planner(p2)
        assert p2.PlanJson == plan_json
        assert {o.PartId: (o.Digest, o.Shape.Volume) for o in mold_parts(p2, fc)} == shapes
        p2.touch()
        doc2.recompute()
        check_mold(p2, fc)
        assert untimed(p2.PlanJson) == untimed(plan_json)
        again = {o.PartId: (o.Digest, o.Shape.Volume) for o in mold_parts(p2, fc)}
        assert again.keys() == shapes.keys()
        for k, (d, v) in shapes.items():
            assert again[k][0] == d, k
            assert again[k][1] == pytest.approx(v, rel=1e-9), k
    finally:
        fc.FreeCAD.closeDocument(doc2.Name)


def test_brushes_and_high_fidelity_faces_are_inputs(doc, fc):
    planner = two_box_mold(doc, fc)
    left = doc.getObject("Left")
    fc.make.brush(planner, left, ["Face1", "Face2"], "silicone_red", depth=2)
    fc.make.brush(planner, left, "Face1", "silicone_green", depth=1.5)   # re-brush replaces
    inputs = fc.po.gather_inputs(planner)
    assert [(b.part, b.faces, b.material, b.depth) for b in inputs.brushes] == \
        [(0, [1], "silicone_red", 2.0), (0, [0], "silicone_green", 1.5)]
    from StackMold.core.errors import StackMoldError
    with pytest.raises(StackMoldError):
        fc.make.brush(planner, left, "Edge1", "silicone_red")
    fc.make.mark_high_fidelity(planner, left, ["Face6"])
    assert fc.po.gather_inputs(planner).high_fidelity == [(0, [5])]
    fc.make.mark_high_fidelity(planner, left, ["Face6"], on=False)
    assert fc.po.gather_inputs(planner).high_fidelity == []
    # Deleting a brushed part drops its brushes and keeps the others matched.
    right = doc.getObject("Right")
    fc.make.brush(planner, right, ["Face3"], "silicone_yellow", depth=1)
    doc.removeObject("Left")
    assert [(b.part, b.faces, b.material) for b in fc.po.gather_inputs(planner).brushes] == \
        [(0, [2], "silicone_yellow")]
    fc.make.clear_brushes(planner)
    assert fc.po.gather_inputs(planner).brushes == []


def test_high_fidelity_faces_get_a_printed_insert(doc, fc):
    ball = doc.addObject("Part::Sphere", "Ball")
    ball.Radius = 9
    doc.recompute()
    planner = fc.StackMold.make_mold(doc, [(ball, "silicone_blue")], SheetThickness=3)
    fc.make.mark_high_fidelity(planner, ball, ["Face1"])
    doc.recompute()
    check_mold(planner, fc)
    inserts = [o for o in mold_parts(planner, fc) if o.Kind == "insert"]
    assert len(inserts) == 1, planner.Status
    assert inserts[0] in fc.children.groups_of(planner)["Inserts"].Group
    # The insert fills the stair steps: it lies inside the cavity, outside the ball.
    ins = inserts[0].Shape
    assert ins.common(ball.Shape).Volume < 1e-3 * ins.Volume
    assert ins.BoundBox.ZMin >= ball.Shape.BoundBox.ZMin - 1e-6
    fc.make.mark_high_fidelity(planner, ball, ["Face1"], on=False)
    doc.recompute()
    assert not [o for o in mold_parts(planner, fc) if o.Kind == "insert"]
    assert leftovers(doc) == []
    # A face that cannot carry an insert is reported; the mold still stands.
    import Mesh
    base = doc.addObject("Mesh::Feature", "Base")
    base.Mesh = Mesh.Mesh(fc.Part.makeBox(10, 10, 10, fc.FreeCAD.Vector(-5, -5, -19)).tessellate(0.01))
    fc.make.assign_material(planner, base, "resin_black")
    fc.make.mark_high_fidelity(planner, base, ["Face1"])     # a mesh: no exact faces to copy
    doc.recompute()
    check_mold(planner, fc)
    assert "no printed insert for part Base" in planner.Status and "mesh" in planner.Status


def test_step_replay_matches_plan(doc, fc):
    from StackMold.core import instances, planner as core_planner
    plan = core_planner.plan(instances.four_layer_ab(), time_limit=5)
    states = fc.steps.replay(plan)
    assert len(states) == len(plan.steps) + 1
    end = states[-1]
    assert end.demolded and not end.props and not end.liquid
    assert end.solid == {e.id for e in plan.instance.elements()}
    casts = [s for s in states if s.casting]
    assert len(casts) == plan.count("cast")
    for st in states:
        assert not (st.liquid & st.solid)
        assert st.casting <= st.liquid


def test_export_writes_build_files(doc, fc, tmp_path):
    planner = two_box_mold(doc, fc)
    doc.recompute()
    out = tmp_path / "out"
    fc.StackMold.export(planner, str(out))
    assert planner.ExportFolder == str(out)
    svgs = list((out / "laser").glob("*.svg"))
    assert svgs, sorted(p.name for p in out.rglob("*"))
    assert (out / "manual" / "index.html").exists()
    assert (out / "report.json").exists()
    step = tmp_path / "mold.step"
    fc.make.export_step(planner, str(step))
    assert step.stat().st_size > 1000
    stls = fc.make.export_stl(planner, str(tmp_path / "stl"))
    assert len(stls) == len(mold_parts(planner, fc))


def previews(planner, fc):
    return sorted((o for o in planner.InList if fc.children.is_preview(o)), key=lambda o: o.Material)


def test_cast_preview_follows_thickness_and_survives_reopen(doc, fc, tmp_path):
    planner = fc.make.make_example_mold(doc, "figurine")
    doc.recompute()
    check_mold(planner, fc)
    assert planner.ShowPreview
    pv = previews(planner, fc)
    assert [o.Material for o in pv] == ["resin_black", "resin_white"]
    group = fc.children.groups_of(planner)["Preview"]
    outline = fc.planfile.loads(planner.PlanJson).instance.outline.bounds
    for o in pv:
        assert o in group.Group
        assert o.Shape.isValid() and len(o.Shape.Solids) == 1 and o.Shape.Volume > 0, o.Label
        assert o.Color.startswith("#")
        # Beside the mold (shifted by the outline width + 20 mm in the mold
        # frame), not on top of the source parts.
        bb = in_mold_frame(o.Shape, planner).BoundBox
        assert bb.XMin >= outline[2] + 20 - 1e-6, o.Label
        assert bb.XMin > max(s.Shape.BoundBox.XMax for s in planner.Parts) + 10
    # Together the preview solids hold about the source parts' volume.
    src = sum(s.Shape.Volume for s in planner.Parts)
    assert sum(o.Shape.Volume for o in pv) == pytest.approx(src, rel=0.15)
    dev3 = planner.MaxDeviation.Value
    assert 0 < dev3 < 3.0
    assert "largest deviation" in planner.Status
    at = planner.DeviationAt

    planner.SheetThickness = 1.5
    doc.recompute()
    check_mold(planner, fc)
    dev15 = planner.MaxDeviation.Value
    assert 0 < dev15 < dev3
    assert planner.DeviationAt != at
    pv15 = previews(planner, fc)
    assert [o.Name for o in pv15] == [o.Name for o in pv]     # updated in place
    assert leftovers(doc) == []

    planner.ShowPreview = False
    doc.recompute()
    assert previews(planner, fc) == [] and leftovers(doc) == []
    assert planner.MaxDeviation.Value == pytest.approx(dev15)   # still measured
    planner.ShowPreview = True
    doc.recompute()
    pv = previews(planner, fc)
    assert len(pv) == 2 and leftovers(doc) == []
    saved = {o.Material: (o.Digest, o.Shape.Volume) for o in pv}

    path = str(tmp_path / "preview.FCStd")
    doc.saveAs(path)
    name = planner.Name
    fc.FreeCAD.closeDocument(doc.Name)
    doc2 = fc.FreeCAD.openDocument(path)
    try:
        p2 = doc2.getObject(name)
        assert {o.Material: (o.Digest, o.Shape.Volume) for o in previews(p2, fc)} == saved
        assert p2.MaxDeviation.Value == pytest.approx(dev15)
        p2.touch()
        doc2.recompute()
        again = {o.Material: (o.Digest, o.Shape.Volume) for o in previews(p2, fc)}
        assert again.keys() == saved.keys()
        for k in saved:
            assert again[k][0] == saved[k][0]
        assert leftovers(doc2) == []
    finally:
        fc.FreeCAD.closeDocument(doc2.Name)
