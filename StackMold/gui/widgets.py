"""Small building blocks of the task panels, made to fit FreeCAD's Combo View
(about 264 px wide by default): forms whose labels go above their fields
when a row does not fit, unit-aware length fields (Gui::QuantitySpinBox),
vectors as three stacked fields, a material picker fed by the material
library and the mold's own materials file, and translatable texts."""

import FreeCAD
from PySide import QtCore, QtGui

from .preferences import quantity_box, quantity_value

try:   # FreeCAD 0.20+: the workbench texts go through Qt's translator
    from FreeCAD import Qt as _fcqt
    translate = _fcqt.translate
    QT_TRANSLATE_NOOP = _fcqt.QT_TRANSLATE_NOOP
except (ImportError, AttributeError):   # pragma: no cover - older FreeCAD
    def translate(context, text):
        return QtGui.QApplication.translate(context, text)

    def QT_TRANSLATE_NOOP(context, text):
        return text


def tr(text):
    """`text` in the user's language (context "StackMold")."""
    return translate("StackMold", text)


# Narrowest a field may ask to be: the Combo View less its margins leaves
# about 200 px for a field under its label.
FIELD_MIN_WIDTH = 60


def _narrow(w):
    w.setMinimumWidth(FIELD_MIN_WIDTH)
    return _grow(w)


# A number field has room for this text besides its arrows and frame.
WIDEST_NUMBER = "-10000.00 mm"
ARROWS_WIDTH = 36


def text_width(widget, text):
    fm = widget.fontMetrics()
    return fm.horizontalAdvance(text) if hasattr(fm, "horizontalAdvance") else fm.width(text)


def _grow(w):
    # A number field keeps room for its number, so it is never cut: where
    # the label and the field do not fit side by side the form puts the
    # label above it.
    w.setMinimumWidth(max(text_width(w, WIDEST_NUMBER) + ARROWS_WIDTH, w.minimumSizeHint().width()))
    w.setSizePolicy(QtGui.QSizePolicy.Expanding, QtGui.QSizePolicy.Fixed)
    return w


def form(parent=None):
    """A form whose label goes above its field when the two do not fit side by side."""
    lay = QtGui.QFormLayout(parent)
    lay.setRowWrapPolicy(QtGui.QFormLayout.WrapLongRows)
    lay.setFieldGrowthPolicy(QtGui.QFormLayout.AllNonFixedFieldsGrow)
    return lay


def group(title):
    """(QGroupBox, its form). Keep titles short: a group box is never narrower than its title."""
    box = QtGui.QGroupBox(title)
    return box, form(box)


def note(text=""):
    """A wrapped label that never widens the panel (a long path is cut, its full text in the tooltip)."""
    label = QtGui.QLabel(text)
    label.setWordWrap(True)
    label.setSizePolicy(QtGui.QSizePolicy.Ignored, QtGui.QSizePolicy.Preferred)
    label.setTextInteractionFlags(QtCore.Qt.TextSelectableByMouse)
    label.setToolTip(text)
    return label


def set_note(label, text):
    label.setText(text)
    label.setToolTip(text)


def length(value, minimum=0.0, maximum=10000.0, tip=""):
    """A length field in the user's units (mm, in...) holding `value` mm."""
    box = _grow(quantity_box(value, "mm", minimum, maximum))
    if tip:
        box.setToolTip(tip)
    return box


def value_of(box):
    """A length field's value in mm (a plain spin box's value as it is)."""
    if isinstance(box, QtGui.QDoubleSpinBox):
        return float(box.value())
    return quantity_value(box)


def set_value(box, value):
    if isinstance(box, QtGui.QDoubleSpinBox):
        box.setValue(float(value))
    else:
        box.setProperty("rawValue", float(value))


def number(value, minimum=-1e6, maximum=1e6, decimals=4, suffix=""):
    box = _grow(QtGui.QDoubleSpinBox())
    box.setRange(minimum, maximum)
    box.setDecimals(decimals)
    if suffix:
        box.setSuffix(suffix)
    box.setValue(float(value))
    return box


def vector(vec, unit="mm"):
    """(widget, [x, y, z fields]): three stacked fields, lengths with units
    (unit="mm") or plain numbers for a direction (unit="")."""
    w = QtGui.QWidget()
    lay = QtGui.QFormLayout(w)
    lay.setContentsMargins(0, 0, 0, 0)
    lay.setFieldGrowthPolicy(QtGui.QFormLayout.AllNonFixedFieldsGrow)
    boxes = []
    for axis, v in zip("XYZ", (vec.x, vec.y, vec.z)):
        b = length(v, -1e6, 1e6) if unit else number(v)
        lay.addRow(axis, b)
        boxes.append(b)
    return w, boxes


def add_vector(form_layout, label, vec, unit="mm", tip=""):
    """A vector under its own label line (the three fields get the full width) -> its fields."""
    w, boxes = vector(vec, unit)
    head = QtGui.QLabel(label)
    if tip:
        head.setToolTip(tip)
        w.setToolTip(tip)
    form_layout.addRow(head)
    form_layout.addRow(w)
    return boxes


def vector_value(boxes):
    return FreeCAD.Vector(*[value_of(b) for b in boxes])


def set_vector(boxes, vec):
    for b, v in zip(boxes, (vec[0], vec[1], vec[2])):
        set_value(b, v)


def combo(items=(), current=None):
    """A drop-down list that does not ask for the width of its longest entry."""
    c = _narrow(QtGui.QComboBox())
    c.setSizeAdjustPolicy(QtGui.QComboBox.AdjustToMinimumContentsLengthWithIcon)
    c.setMinimumContentsLength(8)
    c.addItems(list(items))
    if current is not None:
        if c.findText(current) < 0:
            c.addItem(current)
        c.setCurrentIndex(max(c.findText(current), 0))
    return c


def material_library(planner=None):
    """(library, problem): the built-in materials plus the mold's MaterialsFile
    when it has one; problem is the reason that file could not be read, or ""."""
    from ..core.errors import StackMoldError
    from ..core.materials import MaterialLibrary
    lib = MaterialLibrary()
    path = str(getattr(planner, "MaterialsFile", "") or "") if planner is not None else ""
    if path:
        try:
            lib.load_file(path)
        except (StackMoldError, OSError) as exc:
            return lib, tr("Your materials file could not be read") + f": {exc}"
    return lib, ""


def material_combo(names, current=None):
    """A material picker: the library's names, each with its colour; a current
    name missing from the library stays listed (marked), so nothing is changed silently."""
    c = combo()
    for n in names:
        c.addItem(n)
    if current and c.findText(current) < 0:
        c.addItem(current)
        c.setItemData(c.count() - 1, tr("Not in the material library: pick another material"),
                      QtCore.Qt.ToolTipRole)
    if current:
        c.setCurrentIndex(max(c.findText(current), 0))
    return c


def color_materials(combo_box, library):
    """Show each material's colour beside its name."""
    for i in range(combo_box.count()):
        name = combo_box.itemText(i)
        if name in library:
            pix = QtGui.QPixmap(12, 12)
            pix.fill(QtGui.QColor(library[name].color))
            combo_box.setItemIcon(i, QtGui.QIcon(pix))


def button(text, tip="", checkable=False):
    b = QtGui.QPushButton(text)
    b.setSizePolicy(QtGui.QSizePolicy.Expanding, QtGui.QSizePolicy.Fixed)
    b.setMinimumWidth(FIELD_MIN_WIDTH)
    b.setCheckable(checkable)
    if tip:
        b.setToolTip(tip)
    return b


def button_row(*buttons):
    w = QtGui.QWidget()
    lay = QtGui.QHBoxLayout(w)
    lay.setContentsMargins(0, 0, 0, 0)
    for b in buttons:
        lay.addWidget(b)
    return w
