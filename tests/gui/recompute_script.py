"""Runs inside real FreeCAD (under Xvfb), started by test_recompute_gui.py:

    freecad tests/gui/recompute_script.py

A failed recompute and a cancelled one, the way a user meets them:
(a) an impossible SheetThickness (larger than the part, then 0.01 mm): the
mold is Invalid, its Status names the property and a fix, the last good
parts stay, marked stale (touched, Outdated, drawn greyed and see-through),
and export refuses; undo brings the good mold back as it was.
(b) Cancel in the recompute's progress dialog (pressed by a QTimer once
the recompute reaches a stage): the mold stays as before, Outdated, consistent, with at most one
new undo step; the next recompute builds the mold of the new inputs.
A screenshot of the window after each case is checked to be a real image.
Writes its JSON verdict to STACKMOLD_GUI_RESULT and quits FreeCAD itself.
"""

import os
import sys

# the verdict, events and start-up, shared by the GUI test scripts (tests/gui/freecad_script.py)
sys.path.insert(0, os.environ.get("STACKMOLD_GUI_TESTS", os.getcwd()))
from freecad_script import OUT, report, check, finish, process_events, start  # noqa: E402

TIMEOUT = float(os.environ.get("STACKMOLD_GUI_TIMEOUT", "120"))


def screenshot(name):
    """Grab the main window into OUT/<name>.png; check it is a real picture
    (loads, window-sized, more than one colour)."""
    import FreeCADGui as Gui
    from PySide import QtGui
    process_events(0.3)
    mw = Gui.getMainWindow()
    path = os.path.join(OUT, f"{name}.png")
    QtGui.QApplication.primaryScreen().grabWindow(mw.winId()).save(path)
    img = QtGui.QImage(path)
    colours = set()
    if not img.isNull():
        for i in range(0, img.width(), max(1, img.width() // 40)):
            for j in range(0, img.height(), max(1, img.height() // 40)):
                colours.add(img.pixel(i, j))
    check(f"screenshot {name}", not img.isNull() and img.width() >= 400 and img.height() >= 300
          and len(colours) > 20, (path, img.width(), img.height(), len(colours)))
    report["files"][name] = path
    return path


def snapshot(planner):
    """What the user has of the mold: its parts by id (digest, label, engraving)."""
    from StackMold.app import children
    return {o.PartId: (o.Digest, o.Label, o.Engraved) for o in children.parts_of(planner)}


def consistent(doc, planner):
    """No child left stale, the parts are those PartIds names, labels follow engravings."""
    from StackMold.app import children
    parts = children.parts_of(planner)
    stale = [o.Name for o in doc.Objects if getattr(o, "Stale", False)]
    return (not stale and sorted(o.PartId for o in parts) == sorted(planner.PartIds)
            and all(o.Label == o.Engraved for o in parts)), stale


def looks_stale(planner, want):
    from StackMold.app import children
    kids = [o for o in planner.InList if (children.is_mold_part(o) or children.is_preview(o)) and not o.Stale]
    bad = []
    for o in kids:
        vo = o.ViewObject
        stale = bool(o.Outdated) and "Touched" in o.State and vo.Transparency == children.STALE_TRANSPARENCY
        fresh = not o.Outdated and "Touched" not in o.State and vo.Transparency != children.STALE_TRANSPARENCY
        if not (stale if want else fresh):
            bad.append((o.Label, bool(o.Outdated), list(o.State), vo.Transparency))
    return bool(kids) and not bad, bad[:5]


class CancelAtStage:
    """At the first report of `stage`, a QTimer presses the Cancel button of
    the recompute's progress dialog, as a user does."""

    def __init__(self, stage):
        self.stage = stage
        self.armed = False
        self.dialog_seen = False
        self.dialog_text = ""
        self.after = set()      # stages reported after the press was scheduled
        self.stages = []

    def __call__(self, progress):
        from PySide import QtCore
        if progress.name not in self.stages:
            self.stages.append(progress.name)
        if self.armed:
            self.after.add(progress.name)
            return
        if progress.name == self.stage:
            self.armed = True
            QtCore.QTimer.singleShot(0, self.press)

    def press(self):
        from PySide import QtGui
        import FreeCADGui as Gui
        dlgs = [d for d in Gui.getMainWindow().findChildren(QtGui.QProgressDialog) if d.isVisible()]
        self.dialog_seen = bool(dlgs)
        if dlgs:
            self.dialog_text = dlgs[0].labelText()
            buttons = [b for b in dlgs[0].findChildren(QtGui.QPushButton) if b.isVisible()]
            if buttons:
                buttons[0].click()


def failed_thickness(doc, planner):
    from StackMold.app import make, planner_object as po
    from StackMold.core.errors import StackMoldError
    from StackMold.gui import commands
    good = snapshot(planner)
    undo0 = doc.UndoCount
    make.edit(planner, SheetThickness=1000)
    check("a: planner invalid", "Invalid" in planner.State, planner.State)
    check("a: status names the property and a fix", "SheetThickness" in planner.Status
          and "use at most" in planner.Status, planner.Status)
    check("a: last good parts stay", snapshot(planner) == good)
    ok, why = looks_stale(planner, True)
    check("a: parts marked stale (touched, Outdated, see-through)", ok, why)
    check("a: one undo step", doc.UndoCount == undo0 + 1, doc.UndoNames[:3])
    ok, stale = consistent(doc, planner)
    check("a: consistent", ok, stale)
    folder = os.path.join(OUT, "export-failed")
    try:
        commands.export_laser(planner, folder)
        refused = ""
    except StackMoldError as exc:
        refused = str(exc)
    check("a: export refuses", "not up to date" in refused and not os.path.exists(folder), refused)
    check("a: still up to date says no", not po.is_up_to_date(planner)[0])
    screenshot("failed-thickness")
    # 0.01 mm: refused before slicing, the property named, nothing built
    make.edit(planner, SheetThickness=0.01)
    check("a: 0.01 mm refused", "Invalid" in planner.State and "MaxSheets" in planner.Status
          and "SheetThickness" in planner.Status and snapshot(planner) == good, planner.Status)
    doc.undo()
    doc.undo()
    process_events()
    check("a: undo brings the good mold back", "Invalid" not in planner.State and not planner.Outdated
          and planner.SheetThickness.Value == 3.0 and snapshot(planner) == good, (planner.State, planner.Status))
    ok, why = looks_stale(planner, False)
    check("a: parts look fresh again", ok, why)


def cancelled(doc, planner, stage, thickness):
    from StackMold.app import make, planner_object as po
    tag = f"b ({stage})"
    good = snapshot(planner)
    t0 = planner.SheetThickness.Value
    undo0 = doc.UndoCount
    from StackMold.gui import progress_dialog
    cancel = CancelAtStage(stage)
    po.FreeCADProgress.on_report = cancel
    progress_dialog.RecomputeDialog.delay = 0      # shown at once (a user sees it after half a second)
    try:
        make.edit(planner, SheetThickness=thickness)
    finally:
        po.FreeCADProgress.on_report = None
        progress_dialog.RecomputeDialog.delay = 0.5
    process_events()
    check(f"{tag}: progress dialog shown", cancel.dialog_seen and "StackMold" in cancel.dialog_text,
          (cancel.stages, cancel.dialog_text))
    # the press is a Qt event: the recompute sees it at the next report that
    # lets events through, at the latest early in the next stage
    order = ["loading", "slicing", "elements", "planning", "parts", "shapes", "export"]
    allowed = {stage} | set(order[order.index(stage) + 1:order.index(stage) + 2])
    check(f"{tag}: stopped within the stage or at the start of the next", cancel.after <= allowed,
          (cancel.after, cancel.stages))
    from PySide import QtGui
    import FreeCADGui as Gui
    left = [d for d in Gui.getMainWindow().findChildren(QtGui.QProgressDialog) if d.isVisible()]
    check(f"{tag}: dialog closed", not left)
    check(f"{tag}: cancelled, Outdated", "Invalid" in planner.State and planner.Outdated
          and planner.Status.startswith("Recompute cancelled"), (planner.State, planner.Status))
    check(f"{tag}: the mold as before", snapshot(planner) == good)
    ok, why = looks_stale(planner, True)
    check(f"{tag}: parts marked stale", ok, why)
    ok, stale = consistent(doc, planner)
    check(f"{tag}: consistent", ok, stale)
    check(f"{tag}: at most one undo step", doc.UndoCount <= undo0 + 1, (undo0, doc.UndoNames[:3]))
    screenshot(f"cancelled-{stage}")
    # recompute again: the mold of the new inputs (nothing of the cancelled run kept)
    doc.recompute()
    process_events()
    layers = round(12 / thickness)
    check(f"{tag}: recompute builds it", "Invalid" not in planner.State and not planner.Outdated
          and planner.SheetCount == layers and "verified" in planner.Status, (planner.SheetCount, planner.Status))
    ok, why = looks_stale(planner, False)
    check(f"{tag}: parts look fresh", ok, why)
    make.edit(planner, SheetThickness=t0)


def main():
    import FreeCAD
    import FreeCADGui as Gui
    os.makedirs(OUT, exist_ok=True)
    mw = Gui.getMainWindow()
    mw.resize(1400, 900)
    mw.show()
    Gui.activateWorkbench("StackMoldWorkbench")
    process_events()
    from StackMold.app import make
    doc = FreeCAD.newDocument("StackMoldRecompute")
    a = doc.addObject("Part::Box", "Left")
    a.Length, a.Width, a.Height = 10, 10, 12
    b = doc.addObject("Part::Box", "Right")
    b.Length, b.Width, b.Height = 10, 10, 12
    b.Placement.Base = FreeCAD.Vector(10, 0, 0)
    doc.recompute()
    planner = make.new_mold(doc, [(a, "resin_black"), (b, "silicone_blue")], SheetThickness=3)
    Gui.SendMsgToActiveView("ViewFit")
    check("mold made", "verified" in planner.Status, planner.Status)
    failed_thickness(doc, planner)
    cancelled(doc, planner, "slicing", 2.0)
    cancelled(doc, planner, "shapes", 1.5)
    # a failed mold saved without the GUI: its parts are drawn stale when opened here
    other = os.environ.get("STACKMOLD_GUI_OPEN")
    if other:
        from StackMold.app import children, planner_object as po
        doc = FreeCAD.openDocument(other)
        p = next(o for o in doc.Objects if po.is_planner(o))
        kids = [o for o in p.InList if children.is_mold_part(o)]
        bad = [(o.Label, o.Outdated, o.ViewObject.Transparency) for o in kids
               if not (o.Outdated and o.ViewObject.Proxy is not None
                       and o.ViewObject.Transparency == children.STALE_TRANSPARENCY)]
        check("headless failed file: parts drawn stale", kids and not bad, bad[:5])
        FreeCAD.closeDocument(doc.Name)


start(main, TIMEOUT)
