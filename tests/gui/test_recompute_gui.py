"""A failed and a cancelled recompute in real FreeCAD under Xvfb
(recompute_script.py does the work and writes its verdict): the last good
mold stays, marked stale; export refuses; 
Cancel in the progress dialog stops a recompute with at most one undo step."""

import os

import pytest

from test_gui import ROOT, assert_passed, gui_tools, keep_screenshots, run_in_freecad  # noqa: F401  (a fixture)

pytestmark = [pytest.mark.gui, pytest.mark.slow]
SCRIPT = os.path.join(ROOT, "tests", "gui", "recompute_script.py")


def _failed_mold_file(path):
    """A mold whose last recompute failed, saved by headless FreeCAD (no view providers in it)."""
    from test_gui import _headless_mold_file
    _headless_mold_file(path)
    import FreeCAD
    from StackMold.app import make, planner_object as po
    doc = FreeCAD.openDocument(str(path))
    try:
        planner = next(o for o in doc.Objects if po.is_planner(o))
        make.edit(planner, SheetThickness=1000)
        assert "Invalid" in planner.State and planner.Outdated
        doc.save()
    finally:
        FreeCAD.closeDocument(doc.Name)


def test_failed_and_cancelled_recompute(gui_tools, tmp_path):
    failed = tmp_path / "failed.FCStd"
    _failed_mold_file(failed)
    report, log, out = run_in_freecad(SCRIPT, tmp_path, 180, env_extra={"STACKMOLD_GUI_TIMEOUT": "120",
                                                                          "STACKMOLD_GUI_OPEN": str(failed)})
    keep_screenshots(out)
    assert_passed(report, log)
    for name in ("failed-thickness", "cancelled-slicing", "cancelled-shapes"):
        path = report["files"][name]
        assert str(path).startswith(str(tmp_path))
        with open(path, "rb") as f:
            assert f.read(8) == b"\x89PNG\r\n\x1a\n", name
        assert os.path.getsize(path) > 10000, name
