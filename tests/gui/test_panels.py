"""The task panels in real FreeCAD under Xvfb (panels_script.py does the
work and writes its verdict): each fits the default Combo View, and faces
picked through the mold end up in the panel."""

import json
import os
import shutil
import subprocess

import pytest

import freecad_env
from test_gui import ROOT, _missing, _site_packages

pytestmark = [pytest.mark.gui, pytest.mark.slow]
SCRIPT = os.path.join(ROOT, "tests", "gui", "panels_script.py")


def test_panels_fit_and_pick_through_the_mold(tmp_path):
    missing = _missing()
    if missing:
        msg = f"needs {' and '.join(missing)} (apt-get install xvfb freecad)"
        if os.environ.get("STACKMOLD_REQUIRE_GUI") == "1":
            pytest.fail(f"STACKMOLD_REQUIRE_GUI=1 but this machine lacks {msg}", pytrace=False)
        pytest.skip(msg)
    home = tmp_path / "home"
    home.mkdir()
    out = tmp_path / "out"
    result = tmp_path / "result.json"
    env = dict(os.environ)
    env.update({"HOME": str(home), "QTWEBENGINE_DISABLE_SANDBOX": "1", "PYTHONPATH": _site_packages(),
                "STACKMOLD_GUI_RESULT": str(result), "STACKMOLD_GUI_OUT": str(out),
                "STACKMOLD_GUI_TIMEOUT": "90"})
    env.pop("XDG_CONFIG_HOME", None)
    env.pop("XDG_DATA_HOME", None)
    mod = freecad_env.user_mod_folder(env)
    assert mod.startswith(str(home)), mod
    os.makedirs(mod, exist_ok=True)
    os.symlink(ROOT, os.path.join(mod, "StackMold"))
    cmd = ["xvfb-run", "-a", "-s", "-screen 0 1600x1000x24", freecad_env.freecad_gui(), SCRIPT]
    try:
        proc = subprocess.run(cmd, env=env, cwd=str(tmp_path), capture_output=True, text=True, timeout=150)
    except subprocess.TimeoutExpired as exc:
        pytest.fail(f"FreeCAD did not quit within 150 s: {(exc.stdout or '')[-2000:]}")
    log = (proc.stdout or "")[-4000:] + (proc.stderr or "")[-4000:]
    assert result.exists(), f"FreeCAD wrote no result (exit {proc.returncode}); log:\n{log}"
    report = json.loads(result.read_text())
    keep = os.environ.get("STACKMOLD_GUI_KEEP")
    if keep:     # the screenshots of the panels, to look at
        shutil.copytree(out, keep, dirs_exist_ok=True)
    failed = {k: v for k, v in report["checks"].items() if not v["ok"]}
    assert not report["errors"], "\n".join(report["errors"]) + "\n" + log
    assert not failed, json.dumps(failed, indent=1) + "\n" + json.dumps(report["sizes"])
    assert report["pass"]
    for name in ("planner", "fixture"):
        assert os.path.getsize(report["files"][name]) > 1000
