"""The document tells the truth about the mold: a failed recompute is marked
failed and its last good parts stale, exports refuse a failed, stale or
incomplete mold, a failed New mold leaves nothing, one edit is one undo
step, and undo/redo give a mold whose parts match its plan."""

import os

import pytest

from test_document import check_mold, mold_parts, two_box_mold, leftovers

pytestmark = pytest.mark.freecad


@pytest.fixture
def fc():
    import FreeCAD
    import Part
    import StackMold
    from StackMold.app import make, children, planner_object
    from StackMold.core import planfile, pipeline
    from StackMold.core.errors import StackMoldError

    class M:
        pass
    m = M()
    m.FreeCAD, m.Part, m.StackMold = FreeCAD, Part, StackMold
    m.make, m.children, m.po = make, children, planner_object
    m.planfile, m.pipeline, m.Error = planfile, pipeline, StackMoldError
    return m


def digests(planner, fc):
    return {o.Name: o.Digest for o in mold_parts(planner, fc)}


def sheets(planner, fc):
    return sorted((o for o in mold_parts(planner, fc) if o.Kind == "sheet"), key=lambda o: o.Layer)


def matches_fresh_recompute(planner, fc):
    """The document equals what a fresh recompute of the same inputs makes."""
    doc = planner.Document
    before = {o.Name: (o.PartId, o.Label, o.Engraved, o.Digest) for o in mold_parts(planner, fc)}
    plan = planner.PlanJson
    planner.touch()
    doc.recompute()
    after = {o.Name: (o.PartId, o.Label, o.Engraved, o.Digest) for o in mold_parts(planner, fc)}
    return before == after and planner.PlanJson == plan


# ------------------------------------------------------------------ failure is visible

def test_a_failed_recompute_marks_the_mold_invalid_and_its_parts_stale(doc, fc, tmp_path):
    planner = two_box_mold(doc, fc)
    doc.recompute()
    check_mold(planner, fc)
    assert planner.Outdated is False
    before = digests(planner, fc)
    planner.SheetThickness = 1000
    doc.recompute()
    assert "Invalid" in planner.State                       # FreeCAD's own failure mark
    assert planner.Outdated is True
    assert planner.Status.startswith("Planning failed: sheet thickness 1000 mm")
    assert digests(planner, fc) == before                   # the last good parts stay, marked stale
    for export in (lambda: fc.StackMold.export(planner, str(tmp_path / "out")),
                   lambda: fc.make.export_stl(planner, str(tmp_path / "stl")),
                   lambda: fc.make.export_step(planner, str(tmp_path / "m.step"))):
        with pytest.raises(fc.Error, match="not up to date: its last recompute failed .Planning failed: sheet thickness 1000"):
            export()
    assert os.listdir(tmp_path) == []
    planner.SheetThickness = 3
    doc.recompute()
    check_mold(planner, fc)
    assert planner.Outdated is False and "Invalid" not in planner.State
    res = fc.StackMold.export(planner, str(tmp_path / "out"))
    assert "plan.json" in res.files


def test_export_refuses_a_mold_whose_inputs_changed(doc, fc, tmp_path):
    planner = two_box_mold(doc, fc)
    doc.recompute()
    planner.SheetThickness = 4
    with pytest.raises(fc.Error, match="inputs changed since the last recompute"):
        fc.StackMold.export(planner, str(tmp_path / "out"))
    assert not (tmp_path / "out").exists()


def test_a_deleted_part_is_rebuilt_and_never_silently_left_out(doc, fc, tmp_path):
    planner = two_box_mold(doc, fc)
    doc.recompute()
    gone = sheets(planner, fc)[1]
    pid, label = gone.PartId, gone.Label
    doc.removeObject(gone.Name)
    # Not yet rebuilt: no export leaves the part out.
    for export in (lambda: fc.StackMold.export(planner, str(tmp_path / "out")),
                   lambda: fc.make.export_stl(planner, str(tmp_path / "stl")),
                   lambda: fc.make.export_step(planner, str(tmp_path / "m.step"))):
        with pytest.raises(fc.Error):
            export()
    doc.recompute()
    check_mold(planner, fc)
    back = [o for o in sheets(planner, fc) if o.PartId == pid]
    assert len(back) == 1 and back[0].Label == label
    stls = fc.make.export_stl(planner, str(tmp_path / "stl"))
    assert len(stls) == len(mold_parts(planner, fc))


def test_check_parts_names_a_missing_part(doc, fc):
    planner = two_box_mold(doc, fc)
    doc.recompute()
    res = planner.Proxy.result()
    fc.make.check_parts(planner, res)
    s = sheets(planner, fc)[0]
    s.Stale = True           # as if it had gone
    with pytest.raises(fc.Error, match=f"missing from the document: {s.PartId}"):
        fc.make.check_parts(planner, res)


# ------------------------------------------------------------------ New mold rolls back

def open_shell(doc, fc):
    box = fc.Part.makeBox(10, 10, 10)
    shell = fc.Part.Shell(box.Faces[:-1])       # the lid is missing
    o = doc.addObject("Part::Feature", "OpenBox")
    o.Shape = shell
    doc.recompute()
    return o


@pytest.mark.parametrize("undo", [1, 0])
def test_a_failed_new_mold_leaves_nothing(doc, fc, undo):
    doc.UndoMode = undo
    o = open_shell(doc, fc)
    if doc.HasPendingTransaction:
        doc.commitTransaction()
    names, steps = [x.Name for x in doc.Objects], doc.UndoCount
    with pytest.raises(fc.Error, match="not a closed solid"):
        fc.make.new_mold(doc, [(o, "resin_black")])
    assert [x.Name for x in doc.Objects] == names
    assert doc.UndoCount == steps and not doc.HasPendingTransaction


def test_new_mold_is_one_undo_step(doc, fc):
    doc.UndoMode = 1
    a = doc.addObject("Part::Box", "A")
    doc.recompute()
    if doc.HasPendingTransaction:      # FreeCAD opened one for the box
        doc.commitTransaction()
    steps = doc.UndoCount
    planner = fc.make.new_mold(doc, [(a, "resin_black")])
    check_mold(planner, fc)
    assert doc.UndoCount == steps + 1 and doc.UndoNames[0] == "New mold"
    doc.undo()
    assert [x.Name for x in doc.Objects] == ["A"]


# ------------------------------------------------------------------ size guard

def test_too_many_sheets_are_refused_before_slicing_naming_the_property(doc, fc):
    planner = two_box_mold(doc, fc)
    doc.recompute()
    assert planner.MaxSheets == fc.po.MAX_SHEETS
    n = len(doc.Objects)
    planner.SheetThickness = 0.01
    doc.recompute()
    assert "Invalid" in planner.State
    assert "about 1200 sheets" in planner.Status and "MaxSheets" in planner.Status
    assert len(doc.Objects) == n
    planner.SheetThickness = 3
    planner.MaxSheets = 3
    doc.recompute()
    assert "about 4 sheets" in planner.Status and "raise the mold's MaxSheets property to 4" in planner.Status
    planner.MaxSheets = 4
    doc.recompute()
    check_mold(planner, fc)


# ------------------------------------------------------------------ undo and redo

def undoable_mold(doc, fc):
    doc.UndoMode = 1
    a = doc.addObject("Part::Box", "Left")
    a.Length, a.Width, a.Height = 10, 10, 12
    b = doc.addObject("Part::Box", "Right")
    b.Length, b.Width, b.Height = 10, 10, 12
    b.Placement.Base = fc.FreeCAD.Vector(10, 0, 0)
    doc.recompute()
    if doc.HasPendingTransaction:
        doc.commitTransaction()
    return fc.make.new_mold(doc, [(a, "resin_black"), (b, "silicone_blue")], SheetThickness=3)


def consistent(planner, fc, thickness):
    plan = check_mold(planner, fc)
    assert planner.SheetThickness.Value == thickness
    assert plan.instance.sheet_thickness == thickness
    assert len(sheets(planner, fc)) == planner.SheetCount
    for o in mold_parts(planner, fc):
        assert o.Label == o.Engraved
    return plan


def test_an_edit_is_one_undo_step_and_undo_redo_give_a_consistent_mold(doc, fc):
    planner = undoable_mold(doc, fc)
    consistent(planner, fc, 3)
    steps = doc.UndoCount
    fc.make.edit(planner, SheetThickness=4)
    consistent(planner, fc, 4)
    assert doc.UndoCount == steps + 1 and doc.UndoNames[0] == "Edit mold"
    fc.make.edit(planner, SheetThickness=2)
    consistent(planner, fc, 2)
    assert planner.SheetCount == 6 and doc.UndoCount == steps + 2
    doc.undo()
    consistent(planner, fc, 4)
    assert planner.SheetCount == 3
    doc.undo()
    consistent(planner, fc, 3)
    assert planner.SheetCount == 4
    doc.redo()
    consistent(planner, fc, 4)
    doc.redo()
    consistent(planner, fc, 2)
    assert doc.UndoCount == steps + 2 and doc.RedoCount == 0
    assert matches_fresh_recompute(planner, fc)


def test_a_recompute_outside_a_step_is_its_own_named_step(doc, fc):
    planner = undoable_mold(doc, fc)
    doc.openTransaction("Edit SheetThickness")     # as the property editor does
    planner.SheetThickness = 4
    doc.commitTransaction()
    doc.recompute()
    consistent(planner, fc, 4)
    assert doc.UndoNames[:2] == ["Recompute mold", "Edit SheetThickness"]
    assert "Delete" not in doc.UndoNames
    doc.undo()       # the recompute: the old parts, with the new thickness: touched, not hidden
    assert "Touched" in planner.State
    assert [o for o in mold_parts(planner, fc) if o.Stale] == []
    doc.undo()
    consistent(planner, fc, 3)
    doc.redo()
    doc.redo()
    consistent(planner, fc, 4)


def test_undoing_a_failed_edit_gives_back_a_valid_mold(doc, fc, tmp_path):
    planner = undoable_mold(doc, fc)
    fc.make.edit(planner, SheetThickness=1000)
    assert "Invalid" in planner.State and planner.Outdated
    doc.undo()
    consistent(planner, fc, 3)
    assert "Invalid" not in planner.State and not planner.Outdated
    assert "plan.json" in fc.StackMold.export(planner, str(tmp_path / "out")).files
    doc.redo()
    assert planner.Outdated and fc.po.is_up_to_date(planner)[0] is False
    with pytest.raises(fc.Error, match="not up to date"):
        fc.StackMold.export(planner, str(tmp_path / "out2"))
