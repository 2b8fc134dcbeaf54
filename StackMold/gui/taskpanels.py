"""Task panels: the planner (parts and materials, mold parameters, cast
preview and its deviation, status) and a fixture (component kind, size,
position). OK applies the values as one undo step and recomputes; Cancel
leaves the object as it was. The planner panel also has Apply: it
recomputes and shows the new deviation with the panel still open, so the
thickness and direction can be chosen by eye (Cancel then puts back the
values the panel opened with)."""

import FreeCAD
import FreeCADGui as Gui
from PySide import QtGui

from ..app import children
from ..core.materials import DEFAULT
from .preferences import quantity_box, quantity_value
from .qt_buttons import OkApplyCancel

# Planner properties shown as Quantity spin boxes, with their label.
PLANNER_LENGTHS = (("SheetThickness", "Sheet thickness"), ("LayerOffset", "Layer offset"),
                   ("Margin", "Wall margin"), ("Kerf", "Laser kerf"), ("Clearance", "Box clearance"),
                   ("BedWidth", "Bed width"), ("BedHeight", "Bed height"), ("GridSpacing", "Break-away grid"),
                   ("VentDiameter", "Vent diameter"))


def _vector_row(vec):
    row = QtGui.QWidget()
    lay = QtGui.QHBoxLayout(row)
    lay.setContentsMargins(0, 0, 0, 0)
    boxes = []
    for v in (vec.x, vec.y, vec.z):
        b = QtGui.QDoubleSpinBox()
        b.setRange(-1e6, 1e6)
        b.setDecimals(4)
        b.setValue(v)
        lay.addWidget(b)
        boxes.append(b)
    return row, boxes


class PlannerTaskPanel(OkApplyCancel):   # Ok, Apply (calls apply()), Cancel
    def __init__(self, planner):
        self.planner = planner
        self.form = QtGui.QWidget()
        self.form.setWindowTitle(f"Mold: {planner.Label}")
        lay = QtGui.QVBoxLayout(self.form)

        parts = QtGui.QGroupBox("Parts and materials (later parts override earlier ones)")
        pl = QtGui.QFormLayout(parts)
        self.material_boxes = []
        mats = list(planner.Materials) + [""] * (len(planner.Parts) - len(planner.Materials))
        for o, m in zip(planner.Parts, mats):
            c = QtGui.QComboBox()
            c.addItems(DEFAULT.names())
            if m and c.findText(m) < 0:
                c.addItem(m)
            c.setCurrentIndex(max(c.findText(m), 0))
            pl.addRow(o.Label, c)
            self.material_boxes.append(c)
        lay.addWidget(parts)

        params = QtGui.QGroupBox("Mold")
        fl = QtGui.QFormLayout(params)
        self.lengths = {}
        for name, text in PLANNER_LENGTHS:
            self.lengths[name] = quantity_box(getattr(planner, name).Value)
            fl.addRow(text, self.lengths[name])
        row, self.direction = _vector_row(planner.CastDirection)
        fl.addRow("Cast direction", row)
        self.time_limit = QtGui.QDoubleSpinBox()
        self.time_limit.setRange(0.1, 3600)
        self.time_limit.setSuffix(" s")
        self.time_limit.setValue(planner.TimeLimit)
        fl.addRow("Planning time limit", self.time_limit)
        lay.addWidget(params)

        prev = QtGui.QGroupBox("Cast preview")
        vl = QtGui.QVBoxLayout(prev)
        self.show_preview = QtGui.QCheckBox("Show the cast object beside the original")
        self.show_preview.setChecked(bool(planner.ShowPreview))
        vl.addWidget(self.show_preview)
        self.deviation = QtGui.QLabel()
        self.deviation.setWordWrap(True)
        vl.addWidget(self.deviation)
        lay.addWidget(prev)

        self.status = QtGui.QLabel()
        self.status.setWordWrap(True)
        lay.addWidget(self.status)
        self.original = self._values()
        self.refresh()

    def _values(self):
        p = self.planner
        out = {name: getattr(p, name).Value for name in self.lengths}
        out.update(Materials=list(p.Materials), CastDirection=FreeCAD.Vector(p.CastDirection),
                   TimeLimit=float(p.TimeLimit), ShowPreview=bool(p.ShowPreview))
        return out

    def refresh(self):
        """Show the planner's status and deviation as they are now."""
        p = self.planner
        self.status.setText(p.Status or "Not planned yet: press Apply or OK to plan.")
        if p.SheetCount and p.MaxDeviation.Value > 0:
            at = p.DeviationAt
            self.deviation.setText(f"Largest deviation {p.MaxDeviation.Value:.2f} mm at "
                                   f"({at.x:.1f}, {at.y:.1f}, {at.z:.1f}), mean {p.MeanDeviation.Value:.2f} mm")
        else:
            self.deviation.setText("Deviation: not measured yet")

    def _set(self, values):
        p = self.planner
        if list(p.Materials) != values["Materials"]:
            p.Materials = values["Materials"]
        for name in self.lengths:
            if abs(getattr(p, name).Value - values[name]) > 1e-12:
                setattr(p, name, values[name])
        if (values["CastDirection"] - p.CastDirection).Length > 1e-12:
            p.CastDirection = values["CastDirection"]
        if abs(p.TimeLimit - values["TimeLimit"]) > 1e-12:
            p.TimeLimit = values["TimeLimit"]
        if bool(p.ShowPreview) != values["ShowPreview"]:
            p.ShowPreview = values["ShowPreview"]

    def _form_values(self):
        out = {name: quantity_value(box) for name, box in self.lengths.items()}
        out.update(Materials=[c.currentText() for c in self.material_boxes],
                   CastDirection=FreeCAD.Vector(*[b.value() for b in self.direction]),
                   TimeLimit=self.time_limit.value(), ShowPreview=self.show_preview.isChecked())
        return out

    def _commit(self, values, title="Edit mold"):
        doc = self.planner.Document
        doc.openTransaction(title)
        try:
            self._set(values)
            doc.recompute()
        finally:
            doc.commitTransaction()

    def apply(self):
        """Apply and recompute, keeping the panel open."""
        self._commit(self._form_values())
        self.refresh()

    def accept(self):
        self._commit(self._form_values())
        Gui.ActiveDocument.resetEdit()
        return True

    def reject(self):
        if self._values() != self.original:
            self._commit(self.original, "Cancel mold edit")
        Gui.ActiveDocument.resetEdit()
        return True


class FixtureTaskPanel:
    def __init__(self, fixture):
        self.fixture = fixture
        self.form = QtGui.QWidget()
        self.form.setWindowTitle(f"Component: {fixture.Label}")
        fl = QtGui.QFormLayout(self.form)
        self.cid = QtGui.QLineEdit(fixture.ComponentId)
        fl.addRow("Id", self.cid)
        self.kind = QtGui.QComboBox()
        self.kind.addItems(list(fixture.getEnumerationsOfProperty("Kind")))
        self.kind.setCurrentIndex(max(self.kind.findText(str(fixture.Kind)), 0))
        fl.addRow("Kind", self.kind)
        self.dims = {}
        for prop, _key in children.FIXTURE_DIMENSIONS:
            self.dims[prop] = quantity_box(getattr(fixture, prop).Value)
            fl.addRow(f"{prop} (0 = standard)", self.dims[prop])
        self.clearance = quantity_box(fixture.Clearance.Value)
        fl.addRow("Clearance", self.clearance)
        row, self.point = _vector_row(fixture.Point)
        fl.addRow("Position", row)
        row, self.normal = _vector_row(fixture.Normal)
        fl.addRow("Axis (outward)", row)

    def accept(self):
        fx = self.fixture
        doc = fx.Document
        doc.openTransaction("Edit component")
        try:
            if fx.ComponentId != self.cid.text():
                fx.ComponentId = self.cid.text()
                fx.Label = self.cid.text()
            if str(fx.Kind) != self.kind.currentText():
                fx.Kind = self.kind.currentText()
            for prop, box in self.dims.items():
                v = quantity_value(box)
                if abs(getattr(fx, prop).Value - v) > 1e-12:
                    setattr(fx, prop, v)
            if abs(fx.Clearance.Value - quantity_value(self.clearance)) > 1e-12:
                fx.Clearance = quantity_value(self.clearance)
            p = FreeCAD.Vector(*[b.value() for b in self.point])
            n = FreeCAD.Vector(*[b.value() for b in self.normal])
            if (p - fx.Point).Length > 1e-12:
                fx.Point = p
            if n.Length > 0 and (n - fx.Normal).Length > 1e-12:
                fx.Normal = n
            doc.recompute()
        finally:
            doc.commitTransaction()
        Gui.ActiveDocument.resetEdit()
        return True

    def reject(self):
        Gui.ActiveDocument.resetEdit()
        return True
