"""The Find cast direction command in real FreeCAD under Xvfb: the advisor
runs in its task panel, can be stopped, and OK on the second-best row
gives the mold that direction and thickness with one recompute and one
undo step. The work is done inside FreeCAD by orient_gui_script.py, which
writes a JSON verdict that this side checks (FreeCAD swallows exceptions
and exits 0)."""

import os

import pytest

from test_gui import ROOT, assert_passed, gui_tools, keep_screenshots, run_in_freecad  # noqa: F401  (a fixture)

pytestmark = [pytest.mark.gui, pytest.mark.slow]

SCRIPT = os.path.join(ROOT, "tests", "gui", "orient_gui_script.py")


def test_find_cast_direction_in_freecad(gui_tools, tmp_path):
    report, log, out = run_in_freecad(SCRIPT, tmp_path, 200, screen="1400x900x24",
                                      env_extra={"STACKMOLD_GUI_TIMEOUT": "150"})
    assert_passed(report, log)
    assert os.path.getsize(report["files"]["panel"]) > 10000
    keep_screenshots(out)
