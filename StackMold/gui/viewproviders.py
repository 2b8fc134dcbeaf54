"""View providers of the planner, its parts and fixtures."""

import FreeCADGui as Gui

import StackMold
from ..app import children, convert


class _JsonState:
    # View providers keep no state of their own in the file.
    def __getstate__(self):
        return {"type": type(self).__name__}

    def __setstate__(self, state):
        return None

    dumps = __getstate__
    loads = __setstate__


class _EditsInTaskPanel:
    """Double-click or Edit opens the task panel named by PANEL."""

    PANEL = ""

    def setEdit(self, vobj, mode=0):
        if mode != 0:
            return None
        from . import taskpanels
        self.panel = getattr(taskpanels, self.PANEL)(vobj.Object)
        Gui.Control.showDialog(self.panel)
        return True

    def unsetEdit(self, vobj, mode=0):
        # Closing the panel any way ends its face picking (gate, unpickable mold).
        panel, self.panel = getattr(self, "panel", None), None
        stop = getattr(panel, "stop_picking", None)
        if stop is not None:
            stop()
        Gui.Control.closeDialog()
        return True

    def doubleClicked(self, vobj):
        Gui.ActiveDocument.setEdit(vobj.Object.Name)
        return True


class ViewProviderPlanner(_EditsInTaskPanel, _JsonState):
    PANEL = "PlannerTaskPanel"

    def __init__(self, vobj):
        vobj.Proxy = self

    def attach(self, vobj):
        self.Object = vobj.Object

    def getIcon(self):
        return StackMold.icon("Planner")

    def claimChildren(self):
        obj = getattr(self, "Object", None)
        if obj is None:
            return []
        groups = children.groups_of(obj)
        return [groups[r] for r in children.GROUP_ROLES if r in groups]

    def setupContextMenu(self, vobj, menu):
        from PySide import QtGui
        act = QtGui.QAction("Step through the plan", menu)
        act.triggered.connect(lambda: _open_player(vobj.Object))
        menu.addAction(act)

    def onDelete(self, vobj, subelements):
        # The parts and groups belong to the mold: they go with it.
        obj = vobj.Object
        doc = obj.Document
        groups = list(children.groups_of(obj).values())
        kids = [o for o in obj.InList if children.is_mold_child(o)]
        for o in kids + groups:
            if doc.getObject(o.Name) is not None:
                doc.removeObject(o.Name)
        return True


def _open_player(planner):
    from .step_player import StepPlayerPanel
    Gui.Control.showDialog(StepPlayerPanel(planner))


class ViewProviderMoldPart(_JsonState):
    def __init__(self, vobj):
        vobj.Proxy = self
        self._style(vobj)

    def attach(self, vobj):
        self.Object = vobj.Object

    def _style(self, vobj):
        obj = vobj.Object
        try:
            vobj.ShapeColor = convert.color_tuple(obj.Color or "#c8b48c")
            vobj.Transparency = 55 if obj.Kind in ("sheet", "box_base", "box_wall") else 0
        except Exception:
            pass

    def updateData(self, obj, prop):
        if prop in ("Color", "Kind") and getattr(obj, "ViewObject", None) is not None:
            self._style(obj.ViewObject)

    def getIcon(self):
        obj = getattr(self, "Object", None)
        kind = getattr(obj, "Kind", "") if obj is not None else ""
        return StackMold.icon(children.ICONS.get(kind, "Sheet"))

    def onDelete(self, vobj, subelements):
        return True


class ViewProviderFixture(_EditsInTaskPanel, ViewProviderMoldPart):
    PANEL = "FixtureTaskPanel"

    def _style(self, vobj):
        try:
            vobj.ShapeColor = convert.color_tuple(vobj.Object.Color or "#9a9a9a")
        except Exception:
            pass

    def getIcon(self):
        return StackMold.icon("Fixture")

    PANEL = "FixtureTaskPanel"


# ---------------------------------------------------------------- attaching

_CLASSES = {"planner": ViewProviderPlanner, "part": ViewProviderMoldPart, "fixture": ViewProviderFixture}


def attach(obj, role):
    """The App layer's hook (app/views.py): give obj its view provider."""
    vo = getattr(obj, "ViewObject", None)
    if vo is not None and getattr(vo, "Proxy", None) is None:
        _CLASSES[role](vo)


def attach_all():
    """View providers for the StackMold objects of the open documents that
    have none (files saved without the GUI, opened before the workbench
    loaded)."""
    import FreeCAD
    from ..app import planner_object as po
    for doc in FreeCAD.listDocuments().values():
        for o in doc.Objects:
            if po.is_planner(o):
                attach(o, "planner")
            elif children.is_fixture(o):
                attach(o, "fixture")
            elif children.is_mold_child(o):
                attach(o, "part")


def _register():
    from ..app import views
    views.register(attach)


_register()
