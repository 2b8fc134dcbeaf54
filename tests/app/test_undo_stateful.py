"""Random sequences of edits, failing edits, deleted parts, recomputes, undos
and redos on a mold document: after each step, a mold that says it is up to
date is exactly what a fresh recompute of its inputs makes, and one that is
not says so (touched or invalid), never by showing stale parts."""

import json

import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import settings, HealthCheck                                  # noqa: E402
from hypothesis import strategies as st                                       # noqa: E402
from hypothesis.stateful import RuleBasedStateMachine, rule, precondition, invariant   # noqa: E402

pytestmark = pytest.mark.freecad

THICKNESSES = (2.0, 3.0, 4.0, 1000.0)    # 1000 mm fails: thicker than the model


def untimed(plan_json):
    d = json.loads(plan_json)
    d.get("summary", {}).pop("search_ms", None)
    d.pop("timings", None)
    return d


class MoldDocument(RuleBasedStateMachine):
    def __init__(self):
        super().__init__()
        import FreeCAD
        from StackMold.app import make, children, planner_object
        self.FreeCAD, self.make, self.children, self.po = FreeCAD, make, children, planner_object
        self.doc = FreeCAD.newDocument("StackMoldStateful")
        self.doc.UndoMode = 1
        a = self.doc.addObject("Part::Box", "Left")
        a.Length, a.Width, a.Height = 10, 10, 12
        b = self.doc.addObject("Part::Box", "Right")
        b.Length, b.Width, b.Height = 10, 10, 12
        b.Placement.Base = FreeCAD.Vector(10, 0, 0)
        self.doc.recompute()
        if self.doc.HasPendingTransaction:
            self.doc.commitTransaction()
        self.planner = make.new_mold(self.doc, [(a, "resin_black"), (b, "silicone_blue")], SheetThickness=3)
        self.first = self.doc.UndoCount       # never undo the mold itself away

    def teardown(self):
        self.FreeCAD.closeDocument(self.doc.Name)

    @rule(t=st.sampled_from(THICKNESSES))
    def edit(self, t):
        self.make.edit(self.planner, SheetThickness=t)

    @rule(t=st.sampled_from(THICKNESSES))
    def edit_then_recompute_apart(self, t):
        self.doc.openTransaction("Edit SheetThickness")   # as the property editor does
        self.planner.SheetThickness = t
        self.doc.commitTransaction()
        self.doc.recompute()

    @precondition(lambda self: self.children.parts_of(self.planner))
    @rule(i=st.integers(0, 50))
    def delete_a_part(self, i):
        parts = sorted(self.children.parts_of(self.planner), key=lambda o: o.Name)
        self.doc.openTransaction("Delete")
        self.doc.removeObject(parts[i % len(parts)].Name)
        self.doc.commitTransaction()

    @rule()
    def recompute(self):
        self.doc.recompute()

    @precondition(lambda self: self.doc.UndoCount > self.first)
    @rule()
    def undo(self):
        self.doc.undo()

    @precondition(lambda self: self.doc.RedoCount > 0)
    @rule()
    def redo(self):
        self.doc.redo()

    @invariant()
    def document_tells_the_truth(self):
        p, children = self.planner, self.children
        for o in self.doc.Objects:
            assert not getattr(o, "Stale", False), o.Name
        ok, why = self.po.is_up_to_date(p)
        touched = [o.Name for o in self.doc.Objects if "Touched" in o.State and o is not p]
        if not ok:
            return       # it says so: the user recomputes
        assert touched == [], touched
        fresh = self.po.compute(self.po.gather_inputs(p), preview=True)
        want = {e.part.id: e for e in fresh.parts.values() if e.part.kind != "fixture"}
        parts = children.parts_of(p)
        assert sorted(o.PartId for o in parts) == sorted(want), (p.SheetThickness, p.Status)
        for o in parts:
            e = want[o.PartId]
            assert o.Digest.split("@")[0] == e.digest, o.Label
            assert o.Label == o.Engraved == (e.part.label or e.part.id)
        assert p.SheetCount == len(fresh.plan.instance.layers)
        assert p.SheetThickness.Value == fresh.plan.instance.sheet_thickness
        assert untimed(p.PlanJson)["steps"] == untimed(self.po.planfile.dumps(fresh.plan))["steps"]


MoldDocument.TestCase.settings = settings(max_examples=6, stateful_step_count=8, deadline=None,
                                          suppress_health_check=list(HealthCheck))
test_undo_redo_keep_the_mold_true = MoldDocument.TestCase
