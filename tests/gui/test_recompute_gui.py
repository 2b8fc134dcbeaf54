"""A failed and a cancelled recompute in real FreeCAD under Xvfb
(recompute_script.py does the work and writes its verdict): the last good
mold stays, marked stale; export refuses; 
Cancel in the progress dialog stops a recompute with at most one undo step."""

import os

import pytest

from test_gui import ROOT, assert_passed, gui_tools, keep_screenshots, run_in_freecad  # noqa: F401  (a fixture)

pytestmark = [pytest.mark.gui, pytest.mark.slow]
SCRIPT = os.path.join(ROOT, "tests", "gui", "recompute_script.py")


def test_failed_and_cancelled_recompute(gui_tools, tmp_path):
    report, log, out = run_in_freecad(SCRIPT, tmp_path, 180, env_extra={"STACKMOLD_GUI_TIMEOUT": "120"})
    keep_screenshots(out)
    assert_passed(report, log)
    for name in ("failed-thickness", "cancelled-slicing", "cancelled-shapes"):
        path = report["files"][name]
        assert str(path).startswith(str(tmp_path))
        with open(path, "rb") as f:
            assert f.read(8) == b"\x89PNG\r\n\x1a\n", name
        assert os.path.getsize(path) > 10000, name
