"""The workbench in real FreeCAD under Xvfb.

FreeCAD discovers the workbench the way a user installs it: HOME is a
temporary folder whose user Mod folder (asked from FreeCAD: <getUserAppDataDir()>/Mod,
~/.local/share/FreeCAD/Mod in 0.20-1.0, .../FreeCAD/v1-1/Mod in 1.1) has a
StackMold link to the repository. The FreeCAD is the one freecadcmd or
STACKMOLD_FREECAD names (tests/freecad_env.py). The script (gui_script.py) does the work inside FreeCAD and
writes a JSON verdict; this side checks it.
"""

import json
import os
import shutil
import subprocess
import sys

import pytest

import freecad_env

pytestmark = [pytest.mark.gui, pytest.mark.slow]

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SCRIPT = os.path.join(ROOT, "tests", "gui", "gui_script.py")


def _missing():
    try:
        gui = freecad_env.freecad_gui()
    except freecad_env.FreeCADNotFound:
        gui = None
    return [t for t, ok in (("xvfb-run", shutil.which("xvfb-run")), ("freecad", gui)) if not ok]


@pytest.fixture
def gui_tools():
    missing = _missing()
    if missing:
        msg = f"needs {' and '.join(missing)} (apt-get install xvfb freecad)"
        if os.environ.get("STACKMOLD_REQUIRE_GUI") == "1":
            pytest.fail(f"STACKMOLD_REQUIRE_GUI=1 but this machine lacks {msg}", pytrace=False)
        pytest.skip(msg)


def _site_packages():
    venv = os.environ.get("STACKMOLD_VENV") or os.path.join(ROOT, ".venv")
    ver = f"python{sys.version_info.major}.{sys.version_info.minor}"
    path = os.path.join(venv, "lib", ver, "site-packages")
    return path if os.path.isdir(path) else ""


def run_in_freecad(script, tmp_path, timeout, screen="1600x1000x24", env_extra=None):
    """Run `script` in real FreeCAD under Xvfb with the workbench installed
    the way a user does it (a StackMold link in a temporary HOME's user Mod
    folder) -> (report the script wrote, log, its output folder). FreeCAD
    swallows exceptions and exits 0, so the script's own verdict is what counts."""
    home = tmp_path / "home"
    home.mkdir()
    out = tmp_path / "out"
    result = tmp_path / "result.json"
    env = dict(os.environ)
    env.update({"HOME": str(home), "QTWEBENGINE_DISABLE_SANDBOX": "1", "PYTHONPATH": _site_packages(),
                "STACKMOLD_GUI_RESULT": str(result), "STACKMOLD_GUI_OUT": str(out),
                "STACKMOLD_GUI_TIMEOUT": str(int(timeout * 0.7)),
                "STACKMOLD_GUI_TESTS": os.path.join(ROOT, "tests", "gui")})
    env.update(env_extra or {})
    env.pop("XDG_CONFIG_HOME", None)
    env.pop("XDG_DATA_HOME", None)
    mod = freecad_env.user_mod_folder(env)
    assert mod.startswith(str(home)), mod
    os.makedirs(mod, exist_ok=True)
    os.symlink(ROOT, os.path.join(mod, "StackMold"))
    cmd = ["xvfb-run", "-a", "-s", f"-screen 0 {screen}", freecad_env.freecad_gui(), script]
    try:
        proc = subprocess.run(cmd, env=env, cwd=str(tmp_path), capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired as exc:
        pytest.fail(f"FreeCAD did not quit within {timeout} s: {(exc.stdout or '')[-2000:]}")
    log = (proc.stdout or "")[-4000:] + (proc.stderr or "")[-4000:]
    assert result.exists(), f"FreeCAD wrote no result (exit {proc.returncode}); log:\n{log}"
    return json.loads(result.read_text()), log, out


def assert_passed(report, log, extra=""):
    failed = {k: v for k, v in report["checks"].items() if not v["ok"]}
    assert not report["errors"], "\n".join(report["errors"]) + "\n" + log
    assert not failed, json.dumps(failed, indent=1) + extra
    assert report["pass"]


def keep_screenshots(out):
    keep = os.environ.get("STACKMOLD_GUI_KEEP")
    if keep:   # e.g. to refresh resources/screenshot.png from a real run, or to look at them
        shutil.copytree(out, keep, dirs_exist_ok=True)


def _headless_mold_file(path):
    """A small mold saved by headless FreeCAD (no view providers in it)."""
    lib = freecad_env.probe()["lib"]
    if lib not in sys.path:
        sys.path.append(lib)
    if ROOT not in sys.path:
        sys.path.insert(0, ROOT)
    import FreeCAD
    import StackMold
    doc = FreeCAD.newDocument("HeadlessMold")
    try:
        a = doc.addObject("Part::Box", "Left")
        b = doc.addObject("Part::Box", "Right")
        b.Placement.Base = FreeCAD.Vector(10, 0, 0)
        doc.recompute()
        planner = StackMold.make_mold(doc, [(a, "resin_black"), (b, "silicone_blue")])
        doc.recompute()
        assert "verified" in planner.Status, planner.Status
        doc.saveAs(str(path))
    finally:
        FreeCAD.closeDocument(doc.Name)


def test_workbench_in_freecad(gui_tools, tmp_path):
    headless = tmp_path / "headless.FCStd"
    _headless_mold_file(headless)
    report, log, out = run_in_freecad(SCRIPT, tmp_path, 300, env_extra={"STACKMOLD_GUI_TIMEOUT": "200",
                                                                          "STACKMOLD_GUI_OPEN": str(headless)})
    assert_passed(report, log)
    assert os.path.getsize(report["files"]["view"]) > 10000
    assert report["files"]["svg"] and all(os.path.exists(f) for f in report["files"]["svg"])
    with open(report["files"]["svg"][0], encoding="utf-8") as f:
        head = f.read(2000)
    assert "<svg" in head and 'width="' in head and "mm" in head
    keep_screenshots(out)
