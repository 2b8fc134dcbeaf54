"""An Addon Manager install end to end, headless: the workbench's own
installer (StackMold/installer.py) puts the pinned dependencies into a fresh
AdditionalPythonPackages folder of a throw-away FreeCAD user (HOME), and a
fresh freecadcmd with the workbench in that user's Mod folder imports them
from there, with no .venv and no PYTHONPATH in sight.
"""

import json
import os
import subprocess

import pytest

import freecad_env
from StackMold import installer

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

CHILD = r"""
import json, sys
out = {"sys_path": sys.path, "files": {}}
for name in ("cadquery", "OCP", "shapely", "svgwrite", "ezdxf", "numpy"):
    mod = __import__(name)
    out["files"][name] = getattr(mod, "__file__", None) or list(getattr(mod, "__path__", []))[0]
import cadquery as cq
import shapely.geometry as sg
out["box_volume"] = cq.Workplane("XY").box(10, 20, 30).val().Volume()
out["square_area"] = sg.box(0, 0, 3, 4).area
import StackMold.core.examples  # the workbench's own modules load too
print("RESULT " + json.dumps(out))
"""


def _clean_env(home):
    env = {k: v for k, v in os.environ.items()
           if not k.startswith(("PYTHON", "XDG_", "VIRTUAL_ENV")) and k != "STACKMOLD_VENV"}
    env.update(HOME=str(home), STACKMOLD_VENV=str(home / "no-venv"))
    return env


@pytest.mark.slow
def test_installer_fills_additional_packages_and_freecad_imports_from_there(tmp_path):
    fc = freecad_env.probe()
    home = tmp_path / "home"
    home.mkdir()
    env = _clean_env(home)
    user = freecad_env.probe(env=env)
    assert user["user_data"].startswith(str(home))
    fc_version = tuple(int(v) for v in fc["version"].split(".")[:2])
    py_version = tuple(int(v) for v in fc["python_version"].split("."))
    target = installer.additional_packages_dir(user["user_data"], fc_version, py_version)

    lines = []
    res = installer.install(fc["python"], target, progress=lines.append, env=env)
    assert res.ok, res.summary()
    assert lines and "--target" in res.command and target in res.command
    assert any("Successfully installed" in ln for ln in lines)

    mod = os.path.join(user["user_data"], "Mod")
    os.makedirs(mod, exist_ok=True)
    os.symlink(ROOT, os.path.join(mod, "StackMold"))
    script = tmp_path / "imports.py"
    script.write_text(CHILD)
    proc = subprocess.run([fc["freecadcmd"], str(script)], env=env, cwd=str(tmp_path),
                          capture_output=True, text=True, timeout=600)
    got = [ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT ")]
    assert got, f"exit {proc.returncode}:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    out = json.loads(got[-1][len("RESULT "):])
    real_target = os.path.realpath(target)
    for name, path in out["files"].items():
        assert os.path.realpath(path).startswith(real_target + os.sep), (name, path)
    assert not [p for p in out["sys_path"] if ".venv" in p or "no-venv" in p]
    assert abs(out["box_volume"] - 6000.0) < 1e-6 and out["square_area"] == 12.0
