"""Runs inside real FreeCAD (under Xvfb), started by test_orient_gui.py:

    freecad tests/gui/orient_gui_script.py

Makes a mold of a two-material figurine of mesh boxes, runs Find cast
direction from its command, stops one run and lets another finish, picks
the second-best row, presses the task dialog's OK and checks the mold:
that direction and thickness, recomputed exactly once, one undo step. It
writes every check into the JSON file named by STACKMOLD_GUI_RESULT and
quits FreeCAD itself.
"""

import json
import os
import sys
import time

# the verdict, events and start-up, shared by the GUI test scripts (tests/gui/freecad_script.py)
sys.path.insert(0, os.environ.get("STACKMOLD_GUI_TESTS", os.getcwd()))
from freecad_script import OUT, report, check, finish, process_events, start  # noqa: E402

TIMEOUT = float(os.environ.get("STACKMOLD_GUI_TIMEOUT", "150"))

# the figurine: feet, body, neck and a head wider than the neck, black left of x = 0 and white right
BOXES = (
    ((-8, -4, 0, -2, 4, 4), "resin_black"), ((2, -4, 0, 8, 4, 4), "resin_white"),
    ((-6, -4, 4, 0, 4, 16), "resin_black"), ((0, -4, 4, 6, 4, 16), "resin_white"),
    ((-2, -2, 16, 0, 2, 20), "resin_black"), ((0, -2, 16, 2, 2, 20), "resin_white"),
    ((-7, -7, 20, 0, 7, 30), "resin_black"), ((0, -7, 20, 7, 7, 30), "resin_white"),
)
START_THICKNESS = 4.0
TRY = "3, 5"


def box_mesh(x0, y0, z0, x1, y1, z1):
    import FreeCAD
    import Mesh
    V = [FreeCAD.Vector(x, y, z) for x in (x0, x1) for y in (y0, y1) for z in (z0, z1)]
    F = [(0, 2, 3), (0, 3, 1), (4, 5, 7), (4, 7, 6), (0, 1, 5), (0, 5, 4),
         (2, 6, 7), (2, 7, 3), (0, 4, 6), (0, 6, 2), (1, 3, 7), (1, 7, 5)]
    return Mesh.Mesh([[V[a], V[b], V[c]] for a, b, c in F])


def ok_button(mw):
    from PySide import QtGui
    for box in mw.findChildren(QtGui.QDialogButtonBox):
        b = box.button(QtGui.QDialogButtonBox.Ok)
        if b is not None and b.isVisible():
            return b
    return None


def main():
    import FreeCAD
    import FreeCADGui as Gui
    from PySide import QtGui

    os.makedirs(OUT, exist_ok=True)
    mw = Gui.getMainWindow()
    mw.resize(1400, 900)
    mw.show()
    Gui.activateWorkbench("StackMoldWorkbench")
    process_events()
    from StackMold.gui import commands, orient_panel
    from StackMold.app import make, planner_object as po
    check("command registered", "StackMold_FindDirection" in Gui.listCommands())
    check("command in the toolbar and menu", "StackMold_FindDirection" in commands.TOOLBAR
          and "StackMold_FindDirection" in commands.MENU)

    doc = FreeCAD.newDocument("OrientGui")
    parts = []
    for i, (b, mat) in enumerate(BOXES):
        o = doc.addObject("Mesh::Feature", f"Box{i}")
        o.Mesh = box_mesh(*b)
        parts.append((o, mat))
    doc.recompute()
    Gui.Selection.clearSelection()
    check("command greyed out without a mold", not commands.FindDirection().IsActive())
    planner = make.new_mold(doc, parts, SheetThickness=START_THICKNESS)
    if not check("mold planned", "verified" in planner.Status, planner.Status):
        return
    Gui.Selection.addSelection(doc.Name, planner.Name)
    check("command active with the mold selected", commands.FindDirection().IsActive())

    # The command opens the panel and starts a run at once; Stop cancels it.
    Gui.runCommand("StackMold_FindDirection")
    panel = orient_panel.current
    if not check("panel open", panel is not None and bool(Gui.Control.activeDialog())):
        return
    check("command greyed out while the panel is open", not commands.FindDirection().IsActive())
    check("panel starts with the mold's thickness", panel.thicknesses.text() == f"{START_THICKNESS:g}",
          panel.thicknesses.text())
    check("run under way", panel.run is not None and panel.run.running and panel.stop_button.isEnabled())
    panel.stop_button.click()
    panel.wait(60)
    run = panel.run
    check("stop cancels the run", run.finished and run.cancelled and run.advice is None
          and run.done < run.total and panel.table.rowCount() == 0 and "Cancelled" in panel.status.text(),
          (run.finished, run.cancelled, run.done, run.total, panel.status.text()))
    check("worker ended", not run.thread.is_alive())

    # A full run at two thicknesses.
    panel.thicknesses.setText(TRY)
    t = time.time()
    panel.run_button.click()
    check("run again", panel.run is not run and panel.run.running)
    # the bar and the status follow the run while it goes
    seen, end = set(), time.time() + 90
    while panel.run.running and time.time() < end:
        QtGui.QApplication.processEvents()
        if 0 < panel.bar.value() < panel.bar.maximum() and " of " in panel.status.text() \
                and not panel.run_button.isEnabled() and panel.stop_button.isEnabled():
            seen.add(panel.bar.value())
        time.sleep(0.02)
    check("progress shown", len(seen) >= 2, sorted(seen))
    finished = panel.wait(30)
    report["timings"]["advisor_s"] = time.time() - t
    adv = panel.advice
    if not check("advice shown", finished and adv is not None and adv.best is not None, panel.status.text()):
        return
    evs = adv.evaluations
    check("thicknesses tried", {e.thickness for e in evs} == {3.0, 5.0}, sorted({e.thickness for e in evs}))
    check("table rows", panel.table.rowCount() == len(evs) and panel.table.columnCount() == 9,
          (panel.table.rowCount(), len(evs)))
    header = [panel.table.horizontalHeaderItem(c).text() for c in range(panel.table.columnCount())]
    check("table columns", header == list(orient_panel.COLUMNS), header)
    check("best row first", panel.table.item(0, 2).text() == str(adv.best.casts)
          and panel.picked() is evs[0], panel.table.item(0, 2).text())
    pm = panel.chart.pixmap()
    check("chart drawn", pm is not None and not pm.isNull() and pm.width() <= orient_panel.CHART_WIDTH,
          None if pm is None else (pm.width(), pm.height()))
    check("panel fits the combo view", panel.form.minimumSizeHint().width() <= 320,
          panel.form.minimumSizeHint().width())

    # Pick the second-best row.
    panel.table.selectRow(1)
    process_events(0.3)
    ev = panel.picked()
    check("second row picked", ev is evs[1] and "OK casts along" in panel.pick.text(), panel.pick.text())
    check("second row differs from the mold", (tuple(planner.CastDirection) != ev.direction)
          or abs(planner.SheetThickness.Value - ev.thickness) > 1e-9)
    Gui.SendMsgToActiveView("ViewFit")
    process_events(0.3)
    pm = panel.chart.pixmap()
    check("chart fits the panel", pm is not None and pm.width() <= panel.chart.width() + 1,
          None if pm is None else (pm.width(), panel.chart.width()))
    shot = os.path.join(OUT, "orient_panel.png")
    QtGui.QApplication.primaryScreen().grabWindow(mw.winId()).save(shot)
    report["files"]["panel"] = shot

    # OK: one recompute of the mold, one undo step. (FreeCAD keeps the proxy's
    # execute from when the object was made, so count through an observer.)
    class Recomputes:
        def __init__(self):
            self.objects, self.documents = [], 0

        def slotRecomputedObject(self, obj):
            if obj.Document.Name == doc.Name and po.is_planner(obj):
                self.objects.append(obj.Name)

        def slotRecomputedDocument(self, d):
            if d.Name == doc.Name:
                self.documents += 1

    seen = Recomputes()
    FreeCAD.addDocumentObserver(seen)
    undo_before = list(doc.UndoNames)
    try:
        ok = ok_button(mw)
        check("task dialog OK button", ok is not None)
        if ok is not None:
            ok.click()
        else:
            panel.accept()
        process_events(0.5)
    finally:
        FreeCAD.removeDocumentObserver(seen)
    check("panel closed", not Gui.Control.activeDialog() and orient_panel.current is None)
    check("recomputed once", seen.objects == [planner.Name] and seen.documents == 1,
          (seen.objects, seen.documents))
    d = planner.CastDirection
    check("cast direction set", max(abs(a - b) for a, b in zip((d.x, d.y, d.z), ev.direction)) < 1e-9,
          (d, ev.direction))
    check("sheet thickness set", abs(planner.SheetThickness.Value - ev.thickness) < 1e-9,
          (planner.SheetThickness.Value, ev.thickness))
    check("mold as advised", "verified" in planner.Status and planner.CastCount == ev.casts
          and planner.CureCount == ev.cures, (planner.Status, ev.casts, ev.cures))
    undo_after = list(doc.UndoNames)
    check("one undo step", len(undo_after) == len(undo_before) + 1, (undo_before, undo_after))
    check("the undo step says what it did", undo_after[:1] == ["Set cast direction"], undo_after)
    stale = [o.Name for o in doc.Objects if "Touched" in o.State or "Invalid" in o.State]
    check("nothing touched", not stale, stale)
    Gui.SendMsgToActiveView("ViewFit")
    process_events(0.3)
    view = os.path.join(OUT, "view.png")
    Gui.ActiveDocument.ActiveView.saveImage(view, 1000, 700, "White")
    report["files"]["view"] = view

    # The export's report and manual say which direction was chosen and how it compared.
    from StackMold.app import make
    folder = os.path.join(OUT, "export")
    make.export(planner, folder)
    with open(os.path.join(folder, "report.json")) as f:
        o = json.load(f).get("orientation") or {}
    check("report says the chosen direction", o.get("chosen") is not None
          and max(abs(a - b) for a, b in zip(o["chosen"], ev.direction)) < 1e-5, o)
    best = panel.advice.best
    check("report says how it compared", o.get("rank") == 2 and o.get("casts") == ev.casts
          and o.get("best_casts") == best.casts and o.get("candidates") == len(panel.advice.evaluations)
          and o.get("previous") == [0.0, 0.0, 1.0] and "plus_z_casts" in o, o)
    with open(os.path.join(folder, "manual", "index.html")) as f:
        html = f.read()
    check("manual says the chosen direction", 'id="orientation"' in html, html[:200])

    # Undo brings back the direction and the thickness together.
    doc.undo()
    doc.recompute()
    d = planner.CastDirection
    check("undo restores", (d.x, d.y, d.z) == (0.0, 0.0, 1.0) and planner.SheetThickness.Value == START_THICKNESS
          and "verified" in planner.Status, (d, planner.SheetThickness.Value, planner.Status))
    check("after undo the choice is not the mold's", make.orientation_of(planner) is None,
          getattr(planner, make.ORIENTATION_PROPERTY, None))


start(main, TIMEOUT)
