"""The progress of a mold recompute (or an export), with Cancel.

FreeCAD 0.20 runs a recompute inside its own progress sequence
("Recompute..."): a Base.ProgressIndicator started by an object's execute
is nested in it and does nothing (its bar does not move and Esc aborts only
between objects, after the slow part). So the GUI gives the recompute its
own dialog: FreeCAD's main window stays locked (application modal) while
the dialog shows the stage and count, and Cancel makes the next progress
report say stop (app/planner_object.FreeCADProgress). It appears only
once a recompute lasts `delay` seconds."""

import time

from PySide import QtCore, QtGui


def tr(text):
    # as widgets.tr, without its FreeCAD imports (this module runs under either Qt binding alone)
    try:
        from FreeCAD import Qt
        return Qt.translate("StackMold", text)
    except (ImportError, AttributeError):
        return QtCore.QCoreApplication.translate("StackMold", text)

STAGES = {   # the core's stage names, as the dialog says them
    "loading": "Reading the parts", "slicing": "Slicing", "elements": "Forming the elements",
    "planning": "Planning the casts", "parts": "Building the parts", "shapes": "Building the solids",
    "nesting": "Nesting", "export": "Writing the files", "manual": "Writing the manual",
}


class RecomputeDialog:
    """One per recompute (FreeCADProgress makes it through its ui factory)."""

    delay = 0.5      # seconds before the dialog shows
    every = 0.1      # seconds between two updates (events pumped, Cancel seen)

    def __init__(self, clock=time.monotonic):
        self.clock = clock
        self.t0 = clock()
        self.last = None
        self.dlg = None
        self.name, self.total = "", 0
        self.cancelled = False

    def _label(self, done, message):
        text = tr(STAGES.get(self.name, self.name.capitalize()))
        if self.total:
            text += f" {min(int(done), self.total)}/{self.total}"
        return "StackMold: " + text + (f"\n{message}" if message else "")

    def stage(self, name, total=None):
        self.name, self.total = name, int(total or 0)
        if self.dlg is not None:
            self.dlg.setMaximum(self.total)     # 0: busy, for the open-ended plan search
            self.dlg.setValue(0)
            self.dlg.setLabelText(self._label(0, ""))

    def _show(self):
        import FreeCADGui as Gui
        dlg = QtGui.QProgressDialog(self._label(0, ""), tr("Cancel"), 0, self.total, Gui.getMainWindow())
        dlg.setWindowTitle("StackMold")
        dlg.setWindowModality(QtCore.Qt.ApplicationModal)
        dlg.setMinimumDuration(0)
        dlg.setAutoClose(False)
        dlg.setAutoReset(False)
        dlg.show()
        self.dlg = dlg

    def report(self, done, message=""):
        """False once the user pressed Cancel."""
        if self.cancelled:
            return False
        now = self.clock()
        if self.last is not None and now - self.last < self.every:
            return True
        self.last = now
        if self.dlg is None:
            if now - self.t0 < self.delay:
                return True
            self._show()
        if self.total:
            self.dlg.setValue(min(int(done), self.total))
        self.dlg.setLabelText(self._label(done, message))
        QtGui.QApplication.processEvents()     # the Cancel click (nothing else: the dialog is modal)
        if self.dlg.wasCanceled():
            self.cancelled = True
        return not self.cancelled

    def close(self):
        if self.dlg is not None:
            self.dlg.close()
            self.dlg.deleteLater()
            self.dlg = None


def register():
    """Recomputes in this GUI show RecomputeDialog."""
    from ..app import planner_object as po
    po.FreeCADProgress.ui_factory = RecomputeDialog
