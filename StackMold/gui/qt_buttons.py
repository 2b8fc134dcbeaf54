"""The task panels' standard buttons, the same under PySide2 and PySide6.

FreeCAD's task dialog asks a panel's getStandardButtons() for a plain int and
calls clicked(int) with the button pressed. PySide2's enums convert with
int(); PySide6's are Python enums, where int(QDialogButtonBox.Ok | ...) raises
TypeError and `.value` is the number. Everything here goes through as_int, so
the panels work in FreeCAD 0.20/1.0 (Qt5) and FreeCAD 1.1 (Qt6).

Imports no FreeCAD: FreeCAD's `PySide` shim when it is there, else PySide6 or
PySide2 themselves (so the button logic can be tested under both bindings).
"""

import importlib


def _button_box():
    try:
        from PySide import QtGui  # FreeCAD's shim: the QtWidgets classes are in QtGui
        return QtGui.QDialogButtonBox
    except (ImportError, AttributeError):
        pass
    for binding in ("PySide6", "PySide2"):
        try:
            return importlib.import_module(binding + ".QtWidgets").QDialogButtonBox
        except ImportError:
            continue
    raise ImportError("no Qt binding: neither FreeCAD's PySide nor PySide6/PySide2 can be imported")


def as_int(flag):
    """A Qt enum or flag (PySide2 or PySide6) as the plain int FreeCAD exchanges."""
    if isinstance(flag, int):
        return int(flag)
    try:
        return int(flag)
    except TypeError:        # PySide6: enum.Flag
        return int(flag.value)


def button(name):
    """The int of one standard button, e.g. button("Apply")."""
    box = _button_box()
    enum = getattr(box, "StandardButton", None)
    value = getattr(enum, name, None) if enum is not None else None
    return as_int(value if value is not None else getattr(box, name))


def standard_buttons(*names):
    """The int FreeCAD's getStandardButtons() wants, e.g. standard_buttons("Ok", "Cancel")."""
    value = 0
    for name in names:
        value |= button(name)
    return value


def is_button(value, name):
    """Whether clicked()'s argument (an int, or a Qt enum) is that standard button."""
    return as_int(value) == button(name)


class OkApplyCancel:
    """Ok, Apply and Cancel: Apply calls self.apply() and keeps the panel open
    (FreeCAD calls accept()/reject() for Ok/Cancel itself)."""
    BUTTONS = ("Ok", "Apply", "Cancel")

    def getStandardButtons(self):
        return standard_buttons(*self.BUTTONS)

    def clicked(self, value):
        if is_button(value, "Apply"):
            self.apply()


class CloseOnly:
    """A single Close button (FreeCAD calls reject() for it)."""
    BUTTONS = ("Close",)

    def getStandardButtons(self):
        return standard_buttons(*self.BUTTONS)
