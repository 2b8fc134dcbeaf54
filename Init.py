# StackMold workbench: start-up that runs in FreeCAD with or without the GUI.
# FreeCAD puts this folder (Mod/StackMold) on sys.path, so the package is
# found by import rather than by path arithmetic on this script.
import FreeCAD

try:
    import StackMold.deps
    # FreeCAD's AdditionalPythonPackages folder (where the workbench installs
    # its pinned packages) or .venv beside the workbench, before FreeCAD's Python.
    StackMold.deps.ensure()
except Exception as exc:  # never stop FreeCAD from starting
    FreeCAD.Console.PrintWarning(f"StackMold: {exc}\n")
