"""Runs inside real FreeCAD (under Xvfb), started by test_gui.py:

    freecad tests/gui/gui_script.py

Activates the StackMold workbench, checks its commands, toolbar and menu,
makes a mold of the figurine with the New mold command, plans it, steps to
the middle of the plan, saves screenshots and exports the laser files. It
writes every check into the JSON file named by STACKMOLD_GUI_RESULT and
quits FreeCAD itself (FreeCAD exits 0 even when a command raised, so the
result file is the verdict).
"""

import json
import os
import sys
import time

# the verdict, events and start-up, shared by the GUI test scripts (tests/gui/freecad_script.py)
sys.path.insert(0, os.environ.get("STACKMOLD_GUI_TESTS", os.getcwd()))
from freecad_script import OUT, report, check, finish, process_events, start  # noqa: E402

TIMEOUT = float(os.environ.get("STACKMOLD_GUI_TIMEOUT", "240"))


def main():
    import FreeCAD
    import FreeCADGui as Gui
    from PySide import QtGui

    os.makedirs(OUT, exist_ok=True)
    mw = Gui.getMainWindow()
    mw.resize(1400, 900)
    mw.show()

    wbs = Gui.listWorkbenches()
    check("workbench listed", "StackMoldWorkbench" in wbs, sorted(wbs))
    wb = wbs.get("StackMoldWorkbench")
    icon = getattr(wb, "Icon", "") if wb else ""
    check("workbench icon", isinstance(icon, str) and icon.endswith("StackMold.svg") and os.path.exists(icon), icon)
    Gui.activateWorkbench("StackMoldWorkbench")
    process_events()
    check("workbench active", Gui.activeWorkbench().name() == "StackMoldWorkbench", Gui.activeWorkbench().name())

    from StackMold.gui import commands
    from StackMold.app import make, planner_object as po, children, steps
    listed = set(Gui.listCommands())
    missing = [c for c in commands.MENU if c not in listed]
    check("commands registered", not missing, missing)
    for c in commands.COMMANDS:
        res = c().GetResources()
        if not (os.path.exists(res["Pixmap"]) and res["ToolTip"] and res["MenuText"]):
            check(f"resources of {c.name}", False, res)
    bars = [b for b in mw.findChildren(QtGui.QToolBar) if b.windowTitle() == "StackMold" and b.isVisible()]
    actions = [a.text() for b in bars for a in b.actions()]
    check("toolbar", bars and len([a for a in actions if a]) >= len(commands.TOOLBAR), actions)
    menus = [a.text().replace("&", "") for a in mw.menuBar().actions()]
    check("menu", "StackMold" in menus, menus)

    # New mold from the selected figurine parts.
    doc = FreeCAD.newDocument("StackMoldGui")
    parts = make.add_example_parts(doc, "figurine")
    doc.recompute()
    Gui.Selection.clearSelection()
    active = [c.name for c in commands.COMMANDS if c is not commands.Preferences and c().IsActive()]
    check("commands greyed out without selection or mold", not active, active)
    for o, _m in parts:
        Gui.Selection.addSelection(doc.Name, o.Name)
    check("new mold active with selection", commands.NewMold().IsActive())
    t = time.time()
    Gui.runCommand("StackMold_NewMold")
    report["timings"]["new_mold_s"] = time.time() - t
    planners = [o for o in doc.Objects if po.is_planner(o)]
    if not check("planner made", len(planners) == 1, [o.Name for o in doc.Objects]):
        return
    planner = planners[0]
    check("materials from the parts", list(planner.Materials) == [m for _o, m in parts], list(planner.Materials))
    check("planned", planner.SheetCount == 16 and planner.CastCount == 3, planner.Status)
    check("view providers", planner.ViewObject.Proxy.__class__.__name__ == "ViewProviderPlanner"
          and all(o.ViewObject.Proxy is not None for o in planner.InList if children.is_mold_child(o)))
    sheet = next(o for o in planner.InList if children.is_mold_part(o) and o.Kind == "sheet")
    check("sheet colour", abs(sheet.ViewObject.ShapeColor[0] - int(sheet.Color[1:3], 16) / 255) < 0.01,
          (sheet.ViewObject.ShapeColor, sheet.Color))
    claimed = planner.ViewObject.Proxy.claimChildren()
    check("tree groups", [g.StackMoldRole for g in claimed] == list(children.GROUP_ROLES),
          [g.Label for g in claimed])
    Gui.ActiveDocument.resetEdit()
    Gui.Control.closeDialog()
    process_events()

    # Plan from the toolbar command (one undo step).
    Gui.Selection.clearSelection()
    Gui.Selection.addSelection(doc.Name, planner.Name)
    check("plan active", commands.Plan().IsActive())
    planner.SheetThickness = 3.0
    t = time.time()
    Gui.runCommand("StackMold_Plan")
    report["timings"]["plan_s"] = time.time() - t
    check("plan status", "verified" in planner.Status, planner.Status)
    check("undo steps", "New mold" in doc.UndoNames and "Plan mold" in doc.UndoNames, doc.UndoNames)
    stale = [o.Name for o in doc.Objects if "Touched" in o.State or "Invalid" in o.State]
    check("nothing touched", not stale, stale)

    # Preferences page: values land in the parameter group make_mold reads.
    from StackMold.gui.preferences import PreferencePage
    page = PreferencePage()
    page.loadSettings()
    page.boxes["Kerf"].setProperty("rawValue", 0.12)
    page.saveSettings()
    check("preferences saved", abs(FreeCAD.ParamGet(po.PARAM_PATH).GetFloat("Kerf") - 0.12) < 1e-9)

    # Planner task panel: editing the mold opens it; Quantity boxes; OK applies and recomputes.
    from StackMold.gui.taskpanels import PlannerTaskPanel, FixtureTaskPanel
    from StackMold.gui import qt_buttons
    Gui.ActiveDocument.setEdit(planner.Name)
    process_events()
    check("edit opens the planner panel", bool(Gui.Control.activeDialog()))
    Gui.ActiveDocument.resetEdit()
    process_events()
    check("panel closes", not Gui.Control.activeDialog())
    tp = PlannerTaskPanel(planner)
    check("planner panel", len(tp.material_boxes) == 2
          and abs(tp.lengths["SheetThickness"].property("rawValue") - 3.0) < 1e-9)
    tp.lengths["Margin"].setProperty("rawValue", 12.0)
    tp.accept()
    check("planner panel applies", abs(planner.Margin.Value - 12.0) < 1e-9 and "verified" in planner.Status,
          planner.Status)
    # Apply keeps the panel open and shows the new deviation; Cancel puts the values back.
    tp = PlannerTaskPanel(planner)
    dev3 = planner.MaxDeviation.Value
    tp.lengths["SheetThickness"].setProperty("rawValue", 1.5)
    tp.clicked(qt_buttons.button("Apply"))   # what FreeCAD passes: a plain int
    check("panel apply shows the deviation", planner.SheetThickness.Value == 1.5
          and planner.MaxDeviation.Value != dev3 and f"{planner.MaxDeviation.Value:.2f} mm" in tp.deviation.text(),
          (dev3, planner.MaxDeviation.Value, tp.deviation.text()))
    tp.reject()
    check("panel cancel restores", planner.SheetThickness.Value == 3.0
          and abs(planner.MaxDeviation.Value - dev3) < 1e-9, (planner.SheetThickness.Value, planner.Status))

    # The cast preview: one solid per material, switched off and on by the command.
    previews = [o for o in planner.InList if children.is_preview(o)]
    check("preview solids", len(previews) == 2 and all(o.Shape.isValid() and o.ViewObject.Visibility
                                                       for o in previews), [o.Label for o in previews])
    check("preview colours", all(abs(o.ViewObject.ShapeColor[0] - int(o.Color[1:3], 16) / 255) < 0.01
                                 for o in previews))
    Gui.Selection.clearSelection()
    Gui.Selection.addSelection(doc.Name, planner.Name)
    check("preview command active", commands.Preview().IsActive())
    Gui.runCommand("StackMold_Preview")
    check("preview off", not planner.ShowPreview and not [o for o in planner.InList if children.is_preview(o)])
    Gui.runCommand("StackMold_Preview")
    check("preview on", planner.ShowPreview and len([o for o in planner.InList if children.is_preview(o)]) == 2)

    # A component at a picked point on the body's front face.
    import Part
    body = parts[0][0]
    p = FreeCAD.Vector(-5, -6, 16.5)
    face = next(i for i, f in enumerate(body.Shape.Faces) if f.distToShape(Part.Vertex(p))[0] < 1e-6)
    Gui.Selection.clearSelection()
    Gui.Selection.addSelection(doc.Name, body.Name, f"Face{face + 1}", p.x, p.y, p.z)
    check("add component active", commands.AddComponent().IsActive())
    _o, point, normal = commands.picked_point_and_normal()
    check("picked normal", (normal - FreeCAD.Vector(0, -1, 0)).Length < 1e-6, normal)
    doc.openTransaction("Add component")
    fx = make.add_component(planner, "led5", point, normal)
    doc.recompute()
    doc.commitTransaction()
    first = list(fx.Layers)
    fp = FixtureTaskPanel(fx)
    fp.point[2].setProperty("rawValue", 22.5)   # a length field (Gui::QuantitySpinBox)
    fp.accept()
    check("fixture panel moves it", list(fx.Layers) != first and len(fx.Layers) == 2
          and not fx.Shape.isNull(), (first, list(fx.Layers)))
    check("fixture planned", any(s.get("op") in ("insert_component", "insert_fixture")
                                   for s in json.loads(planner.PlanJson)["steps"]))
    # Undo the edit: the fixture goes back and the mold follows.
    check("edit is one undo step", doc.UndoNames[:1] == ["Edit component"], doc.UndoNames)
    doc.undo()
    doc.recompute()
    check("undo restores the fixture", abs(fx.Point.z - 16.5) < 1e-9 and list(fx.Layers) == first
          and "verified" in planner.Status, (fx.Point, list(fx.Layers), planner.Status))
    stale = [o.Name for o in doc.Objects if "Touched" in o.State or "Invalid" in o.State]
    check("nothing touched after undo", not stale, stale)
    Gui.Selection.clearSelection()
    Gui.Selection.addSelection(doc.Name, planner.Name)

    # Step to the middle of the plan.
    from StackMold.gui.step_player import StepPlayerPanel
    Gui.ActiveDocument.ActiveView.viewIsometric()
    panel = StepPlayerPanel(planner)
    Gui.Control.showDialog(panel)
    mid = steps.middle_cast(panel.player.plan)
    panel.go(mid)
    st = panel.player.states[mid + 1]
    shown = sorted(o.Layer for o in planner.InList
                   if children.is_mold_part(o) and o.Kind == "sheet" and o.ViewObject.Visibility)
    check("step player sheets", shown == list(range(st.height)), (mid, st.height, shown))
    check("step player highlight", panel.player.root.getNumChildren() >= 1 and bool(st.casting),
          panel.player.root.getNumChildren())
    check("step player text", panel.label.text().startswith(f"Step {mid + 1} of"), panel.label.text())
    try:   # a wider task panel, so the instructions read in the screenshot
        from PySide import QtCore
        docks = [d for d in mw.findChildren(QtGui.QDockWidget) if d.isVisible() and d.widget() is not None
                 and mw.dockWidgetArea(d) == QtCore.Qt.LeftDockWidgetArea]
        if docks:
            mw.resizeDocks(docks, [420] * len(docks), QtCore.Qt.Horizontal)
    except Exception:
        pass
    Gui.SendMsgToActiveView("ViewFit")
    process_events(0.5)
    shot = os.path.join(OUT, "view.png")
    Gui.ActiveDocument.ActiveView.saveImage(shot, 1200, 800, "White")
    report["files"]["view"] = shot
    check("screenshot", os.path.exists(shot) and os.path.getsize(shot) > 10000,
          os.path.getsize(shot) if os.path.exists(shot) else None)
    window = os.path.join(OUT, "workbench.png")
    screen = QtGui.QApplication.primaryScreen()
    screen.grabWindow(mw.winId()).save(window)
    report["files"]["window"] = window

    # Export the laser files (the command's folder dialog aside).
    t = time.time()
    commands.export_laser(planner, os.path.join(OUT, "export"))
    report["timings"]["export_s"] = time.time() - t
    svgs = sorted(f for f in os.listdir(os.path.join(OUT, "export", "laser")) if f.endswith(".svg"))
    report["files"]["svg"] = [os.path.join(OUT, "export", "laser", f) for f in svgs]
    check("svg exported", bool(svgs), svgs)
    check("manual command active", commands.OpenManual().IsActive())
    panel.reject()
    process_events()
    hidden = [o.Label for o in planner.InList if children.is_mold_part(o) and not o.ViewObject.Visibility]
    check("step player restores the view", not hidden, hidden)

    # Save and reopen in the GUI: view providers come back from the file.
    path = os.path.join(OUT, "gui-mold.FCStd")
    doc.saveAs(path)
    pname = planner.Name
    FreeCAD.closeDocument(doc.Name)
    doc = FreeCAD.openDocument(path)
    p2 = doc.getObject(pname)
    check("reopened view providers", p2.ViewObject.Proxy is not None and all(
        o.ViewObject.Proxy is not None for o in p2.InList if children.is_mold_child(o)))
    FreeCAD.closeDocument(doc.Name)

    # A mold saved without the GUI gets its view providers when opened here.
    other = os.environ.get("STACKMOLD_GUI_OPEN")
    if other:
        doc = FreeCAD.openDocument(other)
        p3 = next(o for o in doc.Objects if po.is_planner(o))
        kids = [o for o in p3.InList if children.is_mold_part(o)]
        check("headless file: view providers", p3.ViewObject.Proxy is not None and kids
              and all(o.ViewObject.Proxy is not None for o in kids))
        sheet = next(o for o in kids if o.Kind == "sheet")
        check("headless file: colours", abs(sheet.ViewObject.ShapeColor[0] - int(sheet.Color[1:3], 16) / 255) < 0.01,
              (sheet.ViewObject.ShapeColor, sheet.Color))
        check("headless file: tree", len(p3.ViewObject.Proxy.claimChildren()) == len(children.GROUP_ROLES))
        FreeCAD.closeDocument(doc.Name)


start(main, TIMEOUT)
