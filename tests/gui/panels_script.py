"""Runs inside real FreeCAD (under Xvfb), started by test_panels.py:

    freecad tests/gui/panels_script.py

Opens each StackMold task panel the way a user does (edit the object) in
the Combo View at its default width of 264 px and checks that no field or
button reaches past the panel's visible width; saves a screenshot of each.
Then picks faces "through the mold": a sheet named by Gui.Selection.
addSelection is refused while picking, a model face is accepted and ends up
in the panel's list (brushes, inserts) or sets the component's position.
Writes its JSON verdict to STACKMOLD_GUI_RESULT and quits FreeCAD itself
(FreeCAD swallows exceptions, so the file is the verdict).
"""

import json
import os
import sys
import time

# the verdict, events and start-up, shared by the GUI test scripts (tests/gui/freecad_script.py)
sys.path.insert(0, os.environ.get("STACKMOLD_GUI_TESTS", os.getcwd()))
from freecad_script import OUT, report, check, finish, process_events, start  # noqa: E402

TIMEOUT = float(os.environ.get("STACKMOLD_GUI_TIMEOUT", "120"))
COMBO_WIDTH = int(os.environ.get("STACKMOLD_COMBO_WIDTH", "264"))   # FreeCAD's default Combo View


def combo_view(mw):
    from PySide import QtGui
    docks = [d for d in mw.findChildren(QtGui.QDockWidget) if d.objectName() == "Combo View"]
    return docks[0] if docks else None


def _text(w):
    text = getattr(w, "text", None)
    return text() if callable(text) else (w.title() if hasattr(w, "title") else "")


def overflow(form):
    """(visible width, [widgets reaching past it]) of a panel's form in the task view."""
    from PySide import QtCore, QtGui
    from StackMold.gui import widgets
    area = form.parentWidget()
    while area is not None and not isinstance(area, QtGui.QScrollArea):
        area = area.parentWidget()
    if area is None:
        return 0, ["the panel is not in a scroll area"]
    vp = area.viewport()
    width = vp.width()
    bad = []
    # Walking the children from Python leaves the Gui::QuantitySpinBox fields
    # unusable from Python afterwards (PySide2 in FreeCAD 0.20): the panel
    # is closed with Cancel (which reads no field) after this check.
    for w in [form] + form.findChildren(QtGui.QWidget):
        if not w.isVisible() or w.width() <= 0:
            continue
        left = w.mapTo(vp, QtCore.QPoint(0, 0)).x()
        right = w.mapTo(vp, QtCore.QPoint(w.width(), 0)).x()
        hint = max(w.minimumSizeHint().width(), w.minimumWidth())
        report.setdefault("widest", []).append((hint, type(w).__name__, _text(w)))
        if isinstance(w, QtGui.QAbstractSpinBox):   # its number shown whole (text, arrows, frame)
            need = max(w.minimumSizeHint().width(), widgets.text_width(w, w.text()) + 30)
            if w.width() < need:
                bad.append(f"{type(w).__name__} {_text(w)!r} is cut: {w.width()} of {need} px")
        if left < 0 or right > width + 1:
            bad.append(f"{type(w).__name__} {_text(w)!r}: {left}..{right} px")
    content = area.widget().minimumSizeHint().width() if area.widget() is not None else 0
    if content > width + 1:
        bad.append(f"the task view's content (with FreeCAD's buttons) needs {content} px")
    if area.horizontalScrollBar().isVisible():
        bad.append("the task view scrolls sideways")
    if form.minimumSizeHint().width() > width + 1:
        bad.append(f"the panel needs {form.minimumSizeHint().width()} px")
    return width, bad


def panel_fits(name, mw, form):
    dock = combo_view(mw)
    process_events(0.5)
    width, bad = overflow(form)
    report["sizes"][name] = {"dock": dock.width() if dock else None, "view": width,
                             "needs": form.minimumSizeHint().width()}
    check(f"{name} panel fits the Combo View", width > 0 and not bad, (width, bad[:12]))
    shot = os.path.join(OUT, f"{name}-panel.png")
    (dock or mw).grab().save(shot)
    report["files"][name] = shot
    form.grab().save(os.path.join(OUT, f"{name}-panel-whole.png"))   # below the fold too


def main():
    import FreeCAD
    import FreeCADGui as Gui
    from PySide import QtCore, QtGui

    os.makedirs(OUT, exist_ok=True)
    mw = Gui.getMainWindow()
    mw.resize(1400, 900)
    mw.show()
    Gui.activateWorkbench("StackMoldWorkbench")
    process_events()
    dock = combo_view(mw)
    if not check("combo view shown", dock is not None and dock.isVisible(),
                 [d.objectName() for d in mw.findChildren(QtGui.QDockWidget) if d.isVisible()]):
        return
    mw.resizeDocks([dock], [COMBO_WIDTH], QtCore.Qt.Horizontal)
    process_events()
    check("combo view at its default width", abs(dock.width() - COMBO_WIDTH) <= 2, dock.width())

    from StackMold.app import make, children
    from StackMold.gui import widgets
    doc = FreeCAD.newDocument("Panels")
    a = doc.addObject("Part::Box", "Left")
    b = doc.addObject("Part::Box", "Right")
    b.Placement.Base = FreeCAD.Vector(10, 0, 0)
    doc.recompute()
    planner = make.new_mold(doc, [(a, "resin_black"), (b, "silicone_blue")])
    fx = make.add_component(planner, "led5", (0, 5, 5), (-1, 0, 0))
    doc.recompute()
    Gui.SendMsgToActiveView("ViewFit")
    sheets = [o for o in planner.InList if children.is_mold_part(o) and o.Kind == "sheet"]
    check("mold built", bool(sheets), planner.Status)

    # The user's materials file feeds the material picker.
    mfile = os.path.join(OUT, "my-materials.json")
    with open(mfile, "w") as f:
        json.dump({"my_silicone": {"kind": "silicone", "color": "#ff8800", "density_g_per_ml": 1.1,
                                   "cure_minutes": 240.0, "pot_life_minutes": 30.0}}, f)
    planner.MaterialsFile = mfile

    # ---- the planner panel, opened as a double-click does
    Gui.ActiveDocument.setEdit(planner.Name)
    process_events(0.5)
    panel = planner.ViewObject.Proxy.panel
    check("planner panel open", bool(Gui.Control.activeDialog()) and panel is not None)
    check("lengths are quantity fields", all(box.metaObject().className() == "Gui::QuantitySpinBox"
                                             for box in panel.lengths.values()),
          {n: b.metaObject().className() for n, b in panel.lengths.items()})
    check("material picker from the library", panel.material_boxes[1].currentText() == "silicone_blue"
          and panel.material_boxes[0].count() >= 5, [c.currentText() for c in panel.material_boxes])
    check("picker lists the user's materials", panel.material_boxes[0].findText("my_silicone") >= 0
          and panel.brush_material.findText("my_silicone") >= 0 and not panel.materials_note.isVisible(),
          [panel.material_boxes[0].itemText(i) for i in range(panel.material_boxes[0].count())])
    panel_fits("planner", mw, panel.form)
    panel.reject()
    process_events()
    check("planner panel cancel", not Gui.Control.activeDialog())
    Gui.ActiveDocument.setEdit(planner.Name)
    process_events(0.5)
    panel = planner.ViewObject.Proxy.panel

    # brushes: pick through the mold
    sheet = sheets[0]
    Gui.Selection.clearSelection()
    panel.brush_list.add.setChecked(True)
    process_events()
    unpickable = [o.Name for o in children.parts_of(planner) if not o.ViewObject.Selectable]
    check("mold unpickable while picking", sheet.Name in unpickable
          and len(unpickable) == len(children.parts_of(planner)), unpickable)
    Gui.Selection.addSelection(doc.Name, sheet.Name, "Face1")
    check("gate refuses a sheet", not Gui.Selection.getSelection() and not panel.brush_list.rows,
          ([o.Name for o in Gui.Selection.getSelection()], panel.brush_list.rows))
    Gui.Selection.addSelection(doc.Name, a.Name, "Face6")
    check("model face picked through the mold", panel.brush_list.rows == [(a.Name, "Face6")]
          and panel.brush_list.list.count() == 1, panel.brush_list.rows)
    panel.brush_list.add.setChecked(False)
    process_events()
    check("mold pickable again", all(o.ViewObject.Selectable for o in children.parts_of(planner)))
    Gui.Selection.clearSelection()
    Gui.Selection.addSelection(doc.Name, sheet.Name, "Face1")
    check("gate removed after picking", [o.Name for o in Gui.Selection.getSelection()] == [sheet.Name])
    Gui.Selection.clearSelection()

    # inserts: pick, remove, pick again
    panel.insert_list.add.setChecked(True)
    Gui.Selection.addSelection(doc.Name, b.Name, "Face2")
    Gui.Selection.addSelection(doc.Name, b.Name, "Face4")
    panel.insert_list.add.setChecked(False)
    panel.insert_list.list.item(0).setSelected(True)
    panel.insert_list.remove_selected()
    check("insert list add and remove", panel.insert_list.rows == [(b.Name, "Face4")], panel.insert_list.rows)
    panel.accept()
    process_events()
    check("panel OK stores the picked faces", list(planner.BrushKeys) == [f"{a.Name}.Face6"]
          and [(o.Name, s) for o, subs in planner.HighFidelityFaces for s in (subs if isinstance(subs, (list, tuple)) else [subs])]
          == [(b.Name, "Face4")], (list(planner.BrushKeys), planner.HighFidelityFaces))
    check("planner panel closed", not Gui.Control.activeDialog())
    check("panel OK is one undo step", doc.UndoNames[:1] == ["Edit mold"], doc.UndoNames)
    console = mw.findChild(QtGui.QPlainTextEdit, "Python console")
    text = console.toPlainText() if console is not None else ""
    line = next((l for l in text.splitlines() if "StackMold.gui.taskpanels.edit_mold(App.getDocument('Panels')" in l), "")
    check("console shows the panel's macro line", "'Face6'" in line, text[-600:])
    # Replaying that line gives the same mold: nothing changes, nothing is left touched.
    if line:
        keys = list(planner.BrushKeys)
        exec(line.lstrip(">. "), {"StackMold": __import__("StackMold.gui.taskpanels"), "App": FreeCAD})
        stale = [o.Name for o in doc.Objects if "Touched" in o.State or "Invalid" in o.State]
        check("macro line replays", list(planner.BrushKeys) == keys and not stale, stale)
    report["status_after_brush"] = planner.Status

    # ---- the fixture panel
    Gui.ActiveDocument.setEdit(fx.Name)
    process_events(0.5)
    fpanel = fx.ViewObject.Proxy.panel
    check("fixture panel open", bool(Gui.Control.activeDialog()) and fpanel is not None)
    shown = {p: widgets.value_of(box) for p, box in fpanel.dims.items() if fpanel._dim_rows[p].isVisible()}
    check("standard size shown", shown == {"Diameter": 5.0, "Height": 8.6} and fpanel.standard.isChecked(),
          shown)
    check("position in length fields", all(box.metaObject().className() == "Gui::QuantitySpinBox"
                                           for box in fpanel.point))
    panel_fits("fixture", mw, fpanel.form)
    fpanel.reject()
    process_events()
    Gui.ActiveDocument.setEdit(fx.Name)
    process_events(0.5)
    fpanel = fx.ViewObject.Proxy.panel
    fpanel.pick.setChecked(True)
    Gui.Selection.addSelection(doc.Name, sheet.Name, "Face1", 0.0, 5.0, 5.0)
    check("fixture pick refuses a sheet", fpanel.pick.isChecked())
    face = next(f"Face{i + 1}" for i, f in enumerate(a.Shape.Faces)
                if abs(f.normalAt(0, 0).y + 1) < 1e-9)      # the -y side of the left box
    Gui.Selection.addSelection(doc.Name, a.Name, face, 4.0, 0.0, 6.0)
    p = widgets.vector_value(fpanel.point)
    n = widgets.vector_value(fpanel.normal)
    check("fixture picked on the model", (p - FreeCAD.Vector(4, 0, 6)).Length < 1e-6
          and (n - FreeCAD.Vector(0, -1, 0)).Length < 1e-6 and not fpanel.pick.isChecked(), (p, n))
    check("fixture pick ends picking", all(o.ViewObject.Selectable for o in children.parts_of(planner)))
    fpanel.kind.setCurrentIndex(fpanel.kind.findText("switch6"))
    shown = {p: widgets.value_of(box) for p, box in fpanel.dims.items() if fpanel._dim_rows[p].isVisible()}
    check("other kind shows its standard size", shown == {"Width": 6.0, "Depth": 6.0, "Height": 5.0}, shown)
    fpanel.reject()
    process_events()
    check("fixture panel cancel keeps it", str(fx.Kind) == "led5" and (fx.Point - FreeCAD.Vector(0, 5, 5)).Length < 1e-9)
    # Pick again and OK: the component moves there, in one undo step.
    Gui.ActiveDocument.setEdit(fx.Name)
    process_events()
    fpanel = fx.ViewObject.Proxy.panel
    fpanel.pick.setChecked(True)
    Gui.Selection.addSelection(doc.Name, a.Name, face, 4.0, 0.0, 6.0)
    fpanel.accept()
    process_events()
    check("fixture panel OK moves it", (fx.Point - FreeCAD.Vector(4, 0, 6)).Length < 1e-9
          and (fx.Normal - FreeCAD.Vector(0, -1, 0)).Length < 1e-9 and fx.Diameter.Value == 0
          and doc.UndoNames[:1] == ["Edit component"] and not Gui.Control.activeDialog(),
          (fx.Point, fx.Normal, doc.UndoNames[:2], fx.Status if hasattr(fx, "Status") else ""))


    # ---- Brush material with no face selected: the panel opens, picking
    Gui.Selection.clearSelection()
    Gui.Selection.addSelection(doc.Name, planner.Name)
    Gui.runCommand("StackMold_BrushMaterial")
    process_events()
    panel = planner.ViewObject.Proxy.panel
    check("brush command opens the panel picking", bool(Gui.Control.activeDialog()) and panel is not None
          and panel.brush_list.add.isChecked() and not sheet.ViewObject.Selectable)
    Gui.Selection.addSelection(doc.Name, sheet.Name, "Face1")
    Gui.Selection.addSelection(doc.Name, b.Name, "Face6")
    check("picked from the command", (b.Name, "Face6") in panel.brush_list.rows
          and (sheet.Name, "Face1") not in panel.brush_list.rows, panel.brush_list.rows)
    panel.reject()
    process_events()
    check("cancel ends picking", sheet.ViewObject.Selectable and list(planner.BrushKeys) == [f"{a.Name}.Face6"],
          list(planner.BrushKeys))
    Gui.Selection.clearSelection()
    Gui.Selection.addSelection(doc.Name, sheet.Name, "Face1")
    check("no gate after cancel", [o.Name for o in Gui.Selection.getSelection()] == [sheet.Name])


start(main, TIMEOUT)
