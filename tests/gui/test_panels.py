"""The task panels in real FreeCAD under Xvfb (panels_script.py does the
work and writes its verdict): each fits the default Combo View, and faces
picked through the mold end up in the panel."""

import json
import os

import pytest

from test_gui import ROOT, assert_passed, gui_tools, keep_screenshots, run_in_freecad  # noqa: F401  (a fixture)

pytestmark = [pytest.mark.gui, pytest.mark.slow]
SCRIPT = os.path.join(ROOT, "tests", "gui", "panels_script.py")


def test_panels_fit_and_pick_through_the_mold(gui_tools, tmp_path):
    report, log, out = run_in_freecad(SCRIPT, tmp_path, 150, env_extra={"STACKMOLD_GUI_TIMEOUT": "90"})
    keep_screenshots(out)     # the screenshots of the panels, to look at, even when a check fails
    assert_passed(report, log, "\n" + json.dumps(report.get("sizes")))
    for name in ("planner", "fixture"):
        assert os.path.getsize(report["files"][name]) > 1000
