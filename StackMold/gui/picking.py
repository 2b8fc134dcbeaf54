"""Picking faces of the model through the mold.

The sheets, props, brackets and box of a mold cover the model, so a click
aimed at the model's face would hit them. While a panel picks, the mold's
objects are made unpickable (their Selectable is restored afterwards) and a
selection gate lets through only faces of the mold's source parts, so a
click or a scripted Gui.Selection.addSelection on a sheet is refused.
FacePicker calls back with (part, 'FaceN', point) for each accepted face.
FaceList is the panel's list of picked faces with Add and Remove, as
FreeCAD's FEM constraints have."""

import FreeCAD
import FreeCADGui as Gui
from PySide import QtCore, QtGui

from ..app import children
from .widgets import button, button_row, tr


def pickable_parts(planner):
    """{object name: the mold's source part it stands for}: the parts and,
    for a PartDesign Body, its Tip (a click on a Body's face resolves to it)."""
    out = {}
    for o in planner.Parts:
        out[o.Name] = o
        tip = getattr(o, "Tip", None)
        if tip is not None:
            out.setdefault(tip.Name, o)
    return out


def mold_objects(planner):
    """The objects the mold adds to the document (sheets, props, brackets, fixtures, preview)."""
    return [o for o in planner.InList if children.is_mold_child(o)]


class ModelFaceGate:
    """Lets through only faces of the mold's source parts."""

    def __init__(self, doc_name, names):
        self.doc_name = doc_name
        self.names = set(names)
        self.notAllowedReason = ""

    def allow(self, doc, obj, sub):
        ok = (obj is not None and doc is not None and doc.Name == self.doc_name
              and obj.Name in self.names and str(sub or "").startswith("Face"))
        if not ok:
            self.notAllowedReason = tr("Pick a face of the model (the mold is not pickable while picking)")
        return ok


class FacePicker:
    """Picking mode: start() puts up the gate and makes the mold unpickable,
    stop() puts everything back. on_face(part, sub, point) per accepted face."""

    def __init__(self, planner, on_face):
        self.planner = planner
        self.on_face = on_face
        self.active = False
        self._selectable = {}
        self._parts = {}

    def start(self):
        if self.active:
            return
        doc = self.planner.Document
        self._parts = pickable_parts(self.planner)
        Gui.Selection.clearSelection()
        self._selectable = {}
        for o in mold_objects(self.planner):
            vo = getattr(o, "ViewObject", None)
            if vo is not None and "Selectable" in vo.PropertiesList:
                self._selectable[o.Name] = bool(vo.Selectable)
                vo.Selectable = False
        Gui.Selection.addSelectionGate(ModelFaceGate(doc.Name, self._parts))
        Gui.Selection.addObserver(self)
        self.active = True

    def stop(self):
        if not self.active:
            return
        self.active = False
        try:
            Gui.Selection.removeObserver(self)
        finally:
            Gui.Selection.removeSelectionGate()
            doc = self.planner.Document
            for name, was in self._selectable.items():
                o = doc.getObject(name)
                if o is not None and getattr(o, "ViewObject", None) is not None:
                    o.ViewObject.Selectable = was
            self._selectable = {}

    def unpickable(self):
        """Names of the mold objects made unpickable now."""
        return sorted(self._selectable)

    # Selection observer
    def addSelection(self, doc, obj, sub, pnt):
        part = self._parts.get(obj)
        if not self.active or part is None or not str(sub).startswith("Face"):
            return
        face = str(sub).split(".")[-1]
        self.on_face(part, face, FreeCAD.Vector(*pnt) if pnt else FreeCAD.Vector())


def face_normal(part, face, point):
    """The outward normal of a part's face at (the point nearest to) `point`."""
    f = part.Shape.getElement(face)
    u, v = f.Surface.parameter(point)
    return f.normalAt(u, v)


class FaceList:
    """A list of picked faces with Add (toggles picking) and Remove. Each row
    is a key (part name, 'FaceN') with a text; `rows` keeps them in order."""

    def __init__(self, planner, describe=None, on_change=None, add_tip=""):
        self.planner = planner
        self.describe = describe or (lambda part, face: f"{part.Label} · {face}")
        self.on_change = on_change
        self.rows = []           # [(part name, face)]
        self.widget = QtGui.QWidget()
        lay = QtGui.QVBoxLayout(self.widget)
        lay.setContentsMargins(0, 0, 0, 0)
        self.list = QtGui.QListWidget()
        self.list.setSelectionMode(QtGui.QAbstractItemView.ExtendedSelection)
        self.list.setHorizontalScrollBarPolicy(QtCore.Qt.ScrollBarAsNeeded)
        self.list.setMinimumWidth(60)
        self.list.setMaximumHeight(110)
        lay.addWidget(self.list)
        self.add = button(tr("Add"), add_tip or tr("Pick faces of the model in the 3D view; press again to stop"),
                          checkable=True)
        self.remove = button(tr("Remove"), tr("Remove the faces selected in this list"))
        lay.addWidget(button_row(self.add, self.remove))
        self.picker = FacePicker(planner, self._picked)
        self.add.toggled.connect(self._toggle)
        self.remove.clicked.connect(self.remove_selected)

    def _toggle(self, on):
        if on:
            self.picker.start()
            self.add.setText(tr("Done picking"))
        else:
            self.picker.stop()
            self.add.setText(tr("Add"))

    def stop(self):
        if self.add.isChecked():
            self.add.setChecked(False)    # -> _toggle(False)
        self.picker.stop()

    def _picked(self, part, face, point):
        self.add_face(part, face)

    def add_face(self, part, face):
        key = (part.Name, face)
        if key in self.rows:
            return False
        self.rows.append(key)
        self.list.addItem(self.describe(part, face))
        if self.on_change:
            self.on_change()
        return True

    def set_rows(self, rows):
        self.rows = []
        self.list.clear()
        doc = self.planner.Document
        for name, face in rows:
            o = doc.getObject(name)
            if o is not None:
                self.rows.append((name, face))
                self.list.addItem(self.describe(o, face))

    def refresh_texts(self):
        doc = self.planner.Document
        for i, (name, face) in enumerate(self.rows):
            self.list.item(i).setText(self.describe(doc.getObject(name), face))

    def selected(self):
        return sorted({self.list.row(it) for it in self.list.selectedItems()})

    def remove_selected(self):
        for i in reversed(self.selected()):
            self.list.takeItem(i)
            del self.rows[i]
        if self.on_change:
            self.on_change()
