"""The step player: walk through the casting plan in the 3D view.

At a chosen step the view shows the sheets in the box and the props in
place (the others are hidden), what has been cast in its material's colour,
and what is cast in this very step highlighted. The cast material is drawn
in a scene-graph overlay, so the document is not changed.
"""

import FreeCADGui as Gui
from PySide import QtCore, QtGui

from ..app import children, convert, steps
from ..core import planfile, describe
from .qt_buttons import CloseOnly

HIGHLIGHT = (1.0, 0.85, 0.1)
SHEET_TRANSPARENCY = 80


def _plan_of(planner):
    res = planner.Proxy.result(planner) if hasattr(planner, "Proxy") else None
    if res is not None:
        return res.plan
    if not planner.PlanJson:
        raise RuntimeError(f"the mold '{planner.Label}' has no plan yet: recompute it first")
    return planfile.loads(planner.PlanJson)


class StepPlayer:
    """Shows plan steps on the 3D view; close() puts everything back."""

    def __init__(self, planner, view=None):
        self.planner = planner
        self.plan = _plan_of(planner)
        self.states = steps.replay(self.plan)
        self.lines = describe.step_lines(self.plan)
        self.elements = self.plan.instance.element_map()
        self.view = view or Gui.ActiveDocument.ActiveView
        self.objects = [o for o in planner.InList if children.is_mold_child(o)]
        # The source parts and the box walls would hide the stack: put them
        # away while playing, and see through the sheets to the cast material.
        self.sources = [o for o in planner.Parts if o.ViewObject is not None]
        self.saved = {o.Name: (o.ViewObject.Visibility, o.ViewObject.Transparency)
                      for o in self.objects + self.sources if o.ViewObject is not None}
        for o in self.sources:
            o.ViewObject.Visibility = False
        for o in self.objects:
            if getattr(o, "Kind", "") == "sheet" and o.ViewObject is not None:
                o.ViewObject.Transparency = max(o.ViewObject.Transparency, SHEET_TRANSPARENCY)
        self._meshes = {}
        self.current = None
        from pivy import coin
        self.coin = coin
        self.root = coin.SoSeparator()
        self.root.setName("StackMoldStepPlayer")
        self.view.getSceneGraph().addChild(self.root)

    # -- geometry of the cast material, in the document frame
    def _mesh(self, eid):
        if eid not in self._meshes:
            e = self.elements[eid]
            solid = convert.element_solid(e, self.plan.instance.layers[e.layer])
            solid.Placement = self.planner.MoldPlacement.multiply(solid.Placement)
            pts, tris = solid.tessellate(0.1)
            self._meshes[eid] = ([(p.x, p.y, p.z) for p in pts], tris)
        return self._meshes[eid]

    def _node(self, eids, color, transparency, emissive=(0, 0, 0)):
        coin = self.coin
        sep = coin.SoSeparator()
        mat = coin.SoMaterial()
        mat.diffuseColor.setValue(*color)
        mat.emissiveColor.setValue(*emissive)
        mat.transparency.setValue(transparency)
        sep.addChild(mat)
        pts, idx = [], []
        for eid in sorted(eids):
            p, tris = self._mesh(eid)
            base = len(pts)
            pts.extend(p)
            for a, b, c in tris:
                idx.extend((base + a, base + b, base + c, -1))
        if not pts:
            return sep
        coords = coin.SoCoordinate3()
        coords.point.setValues(0, len(pts), pts)
        faces = coin.SoIndexedFaceSet()
        faces.coordIndex.setValues(0, len(idx), idx)
        sep.addChild(coords)
        sep.addChild(faces)
        return sep

    def show(self, index):
        """Show the mold after step `index` (0-based; -1 = the empty box)."""
        index = max(-1, min(index, len(self.plan.steps) - 1))
        st = self.states[index + 1]
        self.current = index
        for o in self.objects:
            vo = o.ViewObject
            if vo is None:
                continue
            vo.Visibility = self._visible(o, st)
        self.root.removeAllChildren()
        by_material = {}
        for eid in (st.solid | st.liquid) - st.casting:
            e = self.elements.get(eid)
            if e is not None:
                by_material.setdefault(e.material, set()).add(eid)
        for mat, eids in sorted(by_material.items()):
            color = convert.color_tuple(self.plan.instance.materials[mat].color)
            liquid = bool(eids & st.liquid)
            self.root.addChild(self._node(eids, color, 0.35 if liquid else 0.0))
        if st.casting:
            e0 = self.elements[sorted(st.casting)[0]]
            color = convert.color_tuple(self.plan.instance.materials[e0.material].color)
            self.root.addChild(self._node(st.casting, color, 0.1, emissive=tuple(0.7 * c for c in HIGHLIGHT)))
        return st

    @staticmethod
    def _visible(o, st):
        if st.demolded:
            return False
        if children.is_fixture(o):
            return (o.ComponentId or o.Name) in st.components
        kind = o.Kind
        if kind == "sheet":
            return 0 <= o.Layer < st.height
        if kind == "prop":
            return (o.ElementId or o.Label) in st.props
        if kind in ("bracket", "wedge"):
            # Clamps go on while something is liquid, sized to the stack.
            return bool(st.liquid) and o.StackHeight in (-1, st.height)
        if kind == "dissolvable":
            return False        # drawn as cast material when it is cast
        if kind == "box_wall":
            return False        # the walls would hide the stack
        if kind == "preview":
            return False        # the finished object is not part of the steps
        return True

    def description(self, index):
        if index < 0:
            return "The empty alignment box."
        return f"Step {index + 1} of {len(self.lines)}: {self.lines[index]}"

    def close(self):
        for o in self.objects + self.sources:
            if o.ViewObject is not None and o.Name in self.saved:
                try:
                    o.ViewObject.Visibility, o.ViewObject.Transparency = self.saved[o.Name]
                except Exception:
                    pass      # deleted while the player was open
        try:
            self.view.getSceneGraph().removeChild(self.root)
        except Exception:
            pass


class StepPlayerPanel(CloseOnly):
    """Task panel: a slider over the steps and the list of instructions."""

    def __init__(self, planner):
        self.player = StepPlayer(planner)
        n = len(self.player.plan.steps)
        self.form = QtGui.QWidget()
        self.form.setWindowTitle("Step through the plan")
        lay = QtGui.QVBoxLayout(self.form)
        self.label = QtGui.QLabel()
        self.label.setWordWrap(True)
        row = QtGui.QHBoxLayout()
        self.prev = QtGui.QPushButton("<")
        self.next = QtGui.QPushButton(">")
        self.slider = QtGui.QSlider(QtCore.Qt.Horizontal)
        self.slider.setRange(-1, n - 1)
        self.spin = QtGui.QSpinBox()
        self.spin.setRange(0, n)
        self.spin.setPrefix("step ")
        self.spin.setSpecialValueText("empty box")
        row.addWidget(self.prev)
        row.addWidget(self.spin, 1)
        row.addWidget(self.next)
        self.list = QtGui.QListWidget()
        self.list.setWordWrap(True)
        self.list.addItems([f"{i + 1}. {t}" for i, t in enumerate(self.player.lines)])
        lay.addLayout(row)
        lay.addWidget(self.slider)
        lay.addWidget(self.label)
        lay.addWidget(self.list)
        self.slider.valueChanged.connect(self.go)
        self.spin.valueChanged.connect(lambda v: self.go(v - 1))
        self.list.currentRowChanged.connect(self.go)
        self.prev.clicked.connect(lambda: self.go((self.player.current or 0) - 1))
        self.next.clicked.connect(lambda: self.go((self.player.current if self.player.current is not None else -1) + 1))
        self.go(steps.middle_cast(self.player.plan))

    def go(self, index):
        if index == self.player.current:
            return
        st = self.player.show(index)
        for w, v in ((self.slider, st.index), (self.spin, st.index + 1), (self.list, st.index)):
            w.blockSignals(True)
            if w is self.list:
                w.setCurrentRow(v)
            else:
                w.setValue(v)
            w.blockSignals(False)
        self.label.setText(self.player.description(st.index))

    def reject(self):
        self.player.close()
        Gui.Control.closeDialog()
        return True

    accept = reject
