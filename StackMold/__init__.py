"""StackMold: multi-material, multi-stage laser-cut molds.

`StackMold.core` runs anywhere (plain Python); the document objects
(`StackMold.app`) need FreeCAD and the GUI (`StackMold.gui`) needs FreeCADGui.
The scripting API below imports FreeCAD only when called.
"""

import os

__version__ = "0.1.0"

PACKAGE_DIR = os.path.dirname(os.path.abspath(__file__))
# resources/ sits beside the package in the workbench folder (Mod/StackMold).
RESOURCES = os.path.join(os.path.dirname(PACKAGE_DIR), "resources")


def icon(name):
    return os.path.join(RESOURCES, "icons", name if name.endswith(".svg") else name + ".svg")


def make_mold(doc, parts, **params):
    from .app.make import make_mold as _make
    return _make(doc, parts, **params)


def add_component(planner, kind, point, normal, **dims):
    from .app.make import add_component as _add
    return _add(planner, kind, point, normal, **dims)


def export(planner, folder):
    from .app.make import export as _export
    return _export(planner, folder)
