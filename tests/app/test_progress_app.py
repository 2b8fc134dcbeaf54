"""A failed or cancelled recompute in a headless document: the planner is
Invalid, its parts stay the last good mold and are marked as FreeCAD marks
the dependents of a failed object (touched) and Outdated; cancelling goes
through the progress of slicing, planning and part building."""

import pytest

pytestmark = pytest.mark.freecad


@pytest.fixture
def mold():
    import FreeCAD
    from StackMold.app import make
    doc = FreeCAD.newDocument("StackMoldProgress")
    doc.UndoMode = 1
    a = doc.addObject("Part::Box", "Left")
    a.Length, a.Width, a.Height = 10, 10, 12
    b = doc.addObject("Part::Box", "Right")
    b.Length, b.Width, b.Height = 10, 10, 12
    b.Placement.Base = FreeCAD.Vector(10, 0, 0)
    doc.recompute()
    if doc.HasPendingTransaction:
        doc.commitTransaction()
    planner = make.new_mold(doc, [(a, "resin_black"), (b, "silicone_blue")], SheetThickness=3)
    yield doc, planner
    FreeCAD.closeDocument(doc.Name)


def parts(planner):
    from StackMold.app import children
    return {o.PartId: (o.Digest, o.Label) for o in children.parts_of(planner)}


def kids(planner):
    from StackMold.app import children
    return [o for o in planner.InList if (children.is_mold_part(o) or children.is_preview(o)) and not o.Stale]


def test_a_failed_recompute_marks_the_parts_stale(mold):
    from StackMold.app import make
    from StackMold.core.errors import StackMoldError
    doc, planner = mold
    good = parts(planner)
    assert good and not any(o.Outdated or "Touched" in o.State for o in kids(planner))
    make.edit(planner, SheetThickness=1000)
    assert "Invalid" in planner.State
    assert "SheetThickness" in planner.Status and "use at most" in planner.Status, planner.Status
    assert parts(planner) == good                        # the last good mold stays
    assert all(o.Outdated and "Touched" in o.State for o in kids(planner))
    with pytest.raises(StackMoldError, match="not up to date"):
        make.export(planner, doc.Name + "-never-written")
    doc.undo()
    assert planner.SheetThickness.Value == 3 and "Invalid" not in planner.State
    assert not any(o.Outdated or "Touched" in o.State for o in kids(planner))
    doc.redo()
    doc.recompute()                                      # failing again keeps the mark
    assert "Invalid" in planner.State and all(o.Outdated for o in kids(planner))
    make.edit(planner, SheetThickness=2)                 # fixed: fresh parts, no mark
    assert "verified" in planner.Status
    assert not any(o.Outdated or "Touched" in o.State for o in kids(planner))


@pytest.mark.parametrize("stage", ["slicing", "planning", "parts", "shapes"])
def test_cancel_leaves_the_last_good_mold(mold, stage):
    from StackMold.app import make, planner_object as po
    doc, planner = mold
    good = parts(planner)
    undo0 = doc.UndoCount
    ui = _display(stage)
    po.FreeCADProgress.ui_factory = lambda: ui
    try:
        make.edit(planner, SheetThickness=2)
    finally:
        po.FreeCADProgress.ui_factory = None
    assert ui.closed
    assert stage in ui.seen and ui.seen[-1] == stage      # stopped within the stage
    assert planner.Status.startswith("Recompute cancelled"), planner.Status
    assert "Invalid" in planner.State and planner.Outdated
    assert parts(planner) == good
    assert all(o.Outdated and "Touched" in o.State for o in kids(planner))
    assert not [o.Name for o in doc.Objects if getattr(o, "Stale", False)]
    assert doc.UndoCount <= undo0 + 1
    doc.recompute()                                       # again, not cancelled: the 2 mm mold
    assert "verified" in planner.Status and planner.SheetCount == 6
    assert not any(o.Outdated or "Touched" in o.State for o in kids(planner))


def _display(stop_stage):
    class D:
        def __init__(self):
            self.name, self.seen, self.closed = "", [], False

        def stage(self, name, total=None):
            self.name = name

        def report(self, done, message=""):
            self.seen.append(self.name)
            return self.name != stop_stage

        def close(self):
            self.closed = True
    return D()


def test_a_cancelled_plan_search_is_not_kept(mold):
    """The planner returns its best plan so far when told to stop: that plan
    must not be kept as the plan of these inputs."""
    from StackMold.app import planner_object as po
    doc, planner = mold
    inputs = po.gather_inputs(planner)
    cache = po._Cache()
    progress = po.FreeCADProgress()
    progress.ui = _display("planning")
    with pytest.raises(po.RecomputeCancelled):
        po.compute(inputs, cache, progress)
    assert cache.layered is not None and cache.plan is None and cache.plan_key is None


def test_a_cancelled_export_writes_nothing(mold, tmp_path):
    from StackMold.app import make, planner_object as po
    from StackMold.core.errors import StackMoldError
    doc, planner = mold
    progress = po.FreeCADProgress()
    progress.ui = _display("export")
    out = tmp_path / "mold-export"
    with pytest.raises(StackMoldError, match="export was cancelled"):
        make.export(planner, str(out), progress)
    assert "export" in progress.ui.seen
    assert not out.exists()
    make.export(planner, str(out))                       # not cancelled: written
    assert (out / "plan.json").exists()
