"""Where the GUI attaches its view providers to the document objects.

The App layer never imports the GUI package: the GUI registers one
function here when it loads (StackMold.gui.viewproviders), and the App
layer calls `attach(obj, role)` for the objects it creates or restores.
Headless, or before the GUI has loaded, nothing is attached; view
providers saved in a file resolve by their class path
(StackMold.gui.viewproviders.ViewProvider...) as FreeCAD opens it."""

import FreeCAD

ROLES = ("planner", "part", "fixture")
_attacher = []


def register(fn):
    """fn(obj, role) gives obj.ViewObject its view provider."""
    _attacher[:] = [fn]


def attach(obj, role):
    if role not in ROLES:
        raise ValueError(f"unknown view role {role!r}")
    if not (FreeCAD.GuiUp and _attacher):
        return False
    vo = getattr(obj, "ViewObject", None)
    if vo is None or getattr(vo, "Proxy", None) is not None:
        return False
    _attacher[0](obj, role)
    return True
