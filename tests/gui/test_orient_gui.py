"""The Find cast direction command in real FreeCAD under Xvfb: the advisor
runs in its task panel, can be stopped, and OK on the second-best row
gives the mold that direction and thickness with one recompute and one
undo step. The work is done inside FreeCAD by orient_gui_script.py, which
writes a JSON verdict that this side checks (FreeCAD swallows exceptions
and exits 0)."""

import json
import os
import shutil
import subprocess

import pytest

import freecad_env
from test_gui import ROOT, _site_packages, gui_tools  # noqa: F401  (a fixture)

pytestmark = [pytest.mark.gui, pytest.mark.slow]

SCRIPT = os.path.join(ROOT, "tests", "gui", "orient_gui_script.py")


def test_find_cast_direction_in_freecad(gui_tools, tmp_path):
    home = tmp_path / "home"
    home.mkdir()
    out = tmp_path / "out"
    result = tmp_path / "result.json"
    env = dict(os.environ)
    env.update({
        "HOME": str(home),
        "QTWEBENGINE_DISABLE_SANDBOX": "1",
        "PYTHONPATH": _site_packages(),
        "STACKMOLD_GUI_RESULT": str(result),
        "STACKMOLD_GUI_OUT": str(out),
        "STACKMOLD_GUI_TIMEOUT": "150",
    })
    env.pop("XDG_CONFIG_HOME", None)
    env.pop("XDG_DATA_HOME", None)
    mod = freecad_env.user_mod_folder(env)
    assert mod.startswith(str(home)), mod
    os.makedirs(mod, exist_ok=True)
    os.symlink(ROOT, os.path.join(mod, "StackMold"))
    cmd = ["xvfb-run", "-a", "-s", "-screen 0 1400x900x24", freecad_env.freecad_gui(), SCRIPT]
    try:
        proc = subprocess.run(cmd, env=env, cwd=str(tmp_path), capture_output=True, text=True, timeout=200)
    except subprocess.TimeoutExpired as exc:
        pytest.fail(f"FreeCAD did not quit within 200 s: {(exc.stdout or '')[-2000:]}")
    log = (proc.stdout or "")[-4000:] + (proc.stderr or "")[-4000:]
    assert result.exists(), f"FreeCAD wrote no result (exit {proc.returncode}); log:\n{log}"
    report = json.loads(result.read_text())
    failed = {k: v for k, v in report["checks"].items() if not v["ok"]}
    assert not report["errors"], "\n".join(report["errors"]) + "\n" + log
    assert not failed, json.dumps(failed, indent=1)
    assert report["pass"]
    assert os.path.getsize(report["files"]["panel"]) > 10000
    keep = os.environ.get("STACKMOLD_GUI_KEEP")
    if keep:   # the screenshots, to look at
        shutil.copytree(out, keep, dirs_exist_ok=True)
