"""The StackMold preferences page: defaults for new molds. make_mold reads
the same parameter group (planner_object.PARAM_PATH), so scripts and the
GUI start from the same values."""

import FreeCAD
import FreeCADGui as Gui
from PySide import QtGui

from ..app import planner_object as po
from ..core import pipeline

_D = pipeline.Options()
LENGTHS = (("SheetThickness", "Sheet thickness", _D.sheet_thickness),
           ("Kerf", "Laser kerf", _D.kerf),
           ("BedWidth", "Laser bed width", _D.bed[0]),
           ("BedHeight", "Laser bed height", _D.bed[1]))
PRESETS = ("default", "lightburn", "epilog", "glowforge")


def quantity_box(value, unit="mm", minimum=0.0, maximum=10000.0):
    """A unit-aware spin box (Gui::QuantitySpinBox) holding `value` mm."""
    box = Gui.UiLoader().createWidget("Gui::QuantitySpinBox")
    box.setProperty("unit", unit)
    box.setProperty("minimum", minimum)
    box.setProperty("maximum", maximum)
    box.setProperty("rawValue", float(value))
    return box


def quantity_value(box):
    return float(box.property("rawValue"))


class PreferencePage:
    def __init__(self, parent=None):
        self.form = QtGui.QWidget(parent)
        self.form.setWindowTitle("StackMold")
        lay = QtGui.QFormLayout(self.form)
        self.boxes = {}
        for name, text, default in LENGTHS:
            self.boxes[name] = quantity_box(default)
            lay.addRow(text, self.boxes[name])
        self.preset = QtGui.QComboBox()
        self.preset.addItems(list(PRESETS))
        lay.addRow("Laser colour preset", self.preset)
        note = QtGui.QLabel("Defaults for new molds; each mold keeps its own values in its properties.")
        note.setWordWrap(True)
        lay.addRow(note)

    def loadSettings(self):
        p = FreeCAD.ParamGet(po.PARAM_PATH)
        for name, _text, default in LENGTHS:
            self.boxes[name].setProperty("rawValue", p.GetFloat(name, default))
        i = self.preset.findText(p.GetString("LaserPreset", "default"))
        self.preset.setCurrentIndex(max(i, 0))

    def saveSettings(self):
        p = FreeCAD.ParamGet(po.PARAM_PATH)
        for name, _text, _default in LENGTHS:
            p.SetFloat(name, quantity_value(self.boxes[name]))
        p.SetString("LaserPreset", self.preset.currentText())


def register():
    Gui.addPreferencePage(PreferencePage, "StackMold")
