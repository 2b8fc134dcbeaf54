"""The App layer stands without the GUI: no module of StackMold.app imports
StackMold.gui, in the source or at run time in a fresh FreeCADCmd."""

import ast
import os
import shutil
import subprocess
import sysconfig

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
APP = os.path.join(ROOT, "StackMold", "app")


def _gui_imports(path):
    tree = ast.parse(open(path, encoding="utf-8").read(), path)
    bad = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            bad += [a.name for a in node.names if a.name.startswith(("StackMold.gui", "FreeCADGui"))]
        elif isinstance(node, ast.ImportFrom):
            mod = node.module or ""
            if (node.level and (mod == "gui" or mod.startswith("gui."))) or mod.startswith("StackMold.gui") \
                    or mod == "FreeCADGui" or (node.level and not mod and any(a.name == "gui" for a in node.names)):
                bad.append("." * node.level + mod)
    return bad


def test_no_app_module_imports_the_gui_in_its_source():
    found = {f: _gui_imports(os.path.join(APP, f)) for f in sorted(os.listdir(APP)) if f.endswith(".py")}
    assert {f: b for f, b in found.items() if b} == {}


_SCRIPT = """
import sys
sys.path.insert(0, {root!r}); sys.path.append({site!r})
import FreeCAD
FreeCAD.GuiUp = True     # as in the GUI: the App layer must still not reach for StackMold.gui
import StackMold
from StackMold.app import make, children, planner_object, convert, steps, views
doc = FreeCAD.newDocument("NoGui")
a = doc.addObject("Part::Box", "A")
p = StackMold.make_mold(doc, [(a, "resin_black")])
doc.recompute()
make.add_component(p, "led5", (5, 5, 10), (0, 0, 1))
doc.recompute()
mods = sorted(m for m in sys.modules if m.startswith("StackMold.gui") or m == "FreeCADGui")
print("RESULT", p.SheetCount, mods)
"""


def test_app_modules_import_no_gui_module_in_a_fresh_freecadcmd(tmp_path):
    exe = shutil.which("freecadcmd") or shutil.which("FreeCADCmd")
    if exe is None:
        pytest.skip("freecadcmd is not installed")
    script = tmp_path / "nogui.py"
    script.write_text(_SCRIPT.format(root=ROOT, site=sysconfig.get_paths()["purelib"]))
    r = subprocess.run([exe, str(script)], capture_output=True, text=True, timeout=300, cwd=str(tmp_path))
    line = [ln for ln in r.stdout.splitlines() if "RESULT" in ln]
    assert line, r.stdout[-2000:] + r.stderr[-2000:]
    assert line[-1].split("RESULT", 1)[1].strip().endswith("[]"), line[-1]
    assert int(line[-1].split()[1]) > 0
