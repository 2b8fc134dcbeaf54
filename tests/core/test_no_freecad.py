"""The core and the command line must run where FreeCAD is absent."""

import subprocess
import sys
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

SCRIPT = textwrap.dedent("""
    import importlib, importlib.abc, pkgutil, sys
    sys.path = [p for p in sys.path if "freecad" not in p.lower()]

    class NoFreeCAD(importlib.abc.MetaPathFinder):
        def find_spec(self, name, path=None, target=None):
            if name.split(".")[0] in ("FreeCAD", "FreeCADGui", "Part", "Mesh", "PySide", "PySide2"):
                raise ImportError("FreeCAD is not available here")
            return None

    sys.meta_path.insert(0, NoFreeCAD())
    import StackMold, StackMold.core, StackMold.cli
    names = [m.name for m in pkgutil.walk_packages(StackMold.core.__path__, "StackMold.core.")]
    for n in names:
        importlib.import_module(n)
    bad = [m for m in sys.modules if m.split(".")[0] in ("FreeCAD", "FreeCADGui", "Part")]
    assert not bad, bad
    print("imported", len(names), "core modules")
""")


def test_core_imports_without_freecad():
    r = subprocess.run([sys.executable, "-c", SCRIPT], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "imported" in r.stdout


def test_app_is_not_imported_by_the_package():
    import StackMold
    assert "StackMold.app" not in sys.modules or "FreeCAD" in sys.modules
    assert Path(StackMold.icon("StackMold")).name == "StackMold.svg"
