"""The GUI commands in real FreeCAD under Xvfb: a failed New mold leaves
nothing (no object, no undo step, no task panel), commands show their macro
line in the Python console, a failed plan is Invalid and its export writes
nothing, the export goes into a new `<document>-mold` folder beside the saved
document and leaves the document's folder as it was, a folder of other files
is refused, and Plan is one undo step. (Kept beside the document tests: the
GUI test folder is being ported to Qt6 separately.)"""

import json
import os
import shutil
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

SCRIPT = r'''
import json, os, sys, time, traceback
RESULT = os.environ["CHK_RESULT"]; WORK = os.environ["CHK_WORK"]
report = {"checks": {}, "errors": []}
def check(name, ok, detail=""):
    report["checks"][name] = {"ok": bool(ok), "detail": str(detail)[:1500]}
def finish():
    with open(RESULT, "w") as f:
        json.dump(report, f, indent=1)
    os._exit(0)
def main():
    import FreeCAD, FreeCADGui as Gui, Part
    from PySide import QtGui
    Gui.activateWorkbench("StackMoldWorkbench")
    from StackMold.gui import commands
    from StackMold.app import planner_object as po, children
    doc = FreeCAD.newDocument("Safety")
    doc.UndoMode = 1
    shell = doc.addObject("Part::Feature", "OpenBox")
    shell.Shape = Part.Shell(Part.makeBox(10, 10, 10).Faces[:-1])
    doc.recompute()
    if doc.HasPendingTransaction: doc.commitTransaction()
    names, steps = [o.Name for o in doc.Objects], doc.UndoCount
    Gui.Selection.clearSelection(); Gui.Selection.addSelection(doc.Name, shell.Name)
    Gui.runCommand("StackMold_NewMold")
    check("failed new mold leaves nothing", [o.Name for o in doc.Objects] == names, [o.Name for o in doc.Objects])
    check("failed new mold leaves no undo step", doc.UndoCount == steps, doc.UndoNames)
    check("no task panel", Gui.Control.activeDialog() is False or not Gui.Control.activeDialog())
    a = doc.addObject("Part::Box", "Left"); b = doc.addObject("Part::Box", "Right")
    b.Placement.Base = FreeCAD.Vector(10, 0, 0)
    doc.recompute()
    if doc.HasPendingTransaction: doc.commitTransaction()
    Gui.Selection.clearSelection()
    for o in (a, b): Gui.Selection.addSelection(doc.Name, o.Name)
    Gui.runCommand("StackMold_NewMold")
    planners = [o for o in doc.Objects if po.is_planner(o)]
    check("mold made", len(planners) == 1 and "verified" in planners[0].Status, [o.Name for o in doc.Objects])
    p = planners[0]
    console = Gui.getMainWindow().findChild(QtGui.QPlainTextEdit, "Python console")
    text = console.toPlainText() if console is not None else ""
    check("console shows the macro line", "StackMold.gui.commands.new_mold(App.getDocument('Safety')" in text, text[-800:])
    proj = os.path.join(WORK, "proj"); os.makedirs(os.path.join(proj, "photos"))
    open(os.path.join(proj, "notes.txt"), "w").write("notes")
    open(os.path.join(proj, "photos", "a.jpg"), "w").write("jpg")
    doc.saveAs(os.path.join(proj, "safety.FCStd"))
    before = sorted(os.listdir(proj))
    Gui.Selection.clearSelection(); Gui.Selection.addSelection(doc.Name, p.Name)
    p.SheetThickness = 1000
    Gui.runCommand("StackMold_Plan")
    check("failed plan is invalid", "Invalid" in p.State and p.Outdated, (p.State, p.Status))
    Gui.runCommand("StackMold_ExportLaser")
    check("export of a failed mold writes nothing", sorted(os.listdir(proj)) == before, os.listdir(proj))
    p.SheetThickness = 3
    Gui.runCommand("StackMold_Plan")
    check("plan again", "Invalid" not in p.State and not p.Outdated, p.Status)
    check("proposed folder", commands.proposed_export_folder(p) == os.path.join(proj, "safety-mold"), commands.proposed_export_folder(p))
    Gui.runCommand("StackMold_ExportLaser")
    out = os.path.join(proj, "safety-mold")
    check("export into <document>-mold", os.path.exists(os.path.join(out, "plan.json")), os.listdir(proj))
    check("project files intact", sorted(os.listdir(proj)) == sorted(before + ["safety-mold"]) and
          open(os.path.join(proj, "notes.txt")).read() == "notes", os.listdir(proj))
    Gui.runCommand("StackMold_ExportLaser")   # again: an earlier StackMold export, replaced
    check("second export same folder", p.ExportFolder == out, p.ExportFolder)
    try:
        commands._do(doc, "Export laser files", f"StackMold.gui.commands.export_laser({commands._ref(p)}, {proj!r})")
    except Exception as exc:
        report["errors"].append("raised: " + repr(exc))
    check("foreign folder refused", sorted(os.listdir(proj)) == sorted(before + ["safety-mold"]), os.listdir(proj))
    steps = doc.UndoCount
    doc.openTransaction("Edit"); p.SheetThickness = 4; doc.commitTransaction()
    Gui.runCommand("StackMold_Plan")
    check("plan is one undo step", doc.UndoCount == steps + 2 and doc.UndoNames[0] == "Plan mold", doc.UndoNames)
def run():
    try:
        main()
    except Exception:
        report["errors"].append(traceback.format_exc())
    finish()
os.environ["STACKMOLD_NO_DIALOGS"] = "1"
from PySide import QtCore
QtCore.QTimer.singleShot(500, run)
QtCore.QTimer.singleShot(150000, finish)
'''


def _tools():
    missing = [t for t in ("xvfb-run", "freecad") if shutil.which(t) is None]
    if missing:
        msg = f"needs {' and '.join(missing)} (apt-get install xvfb freecad)"
        if os.environ.get("STACKMOLD_REQUIRE_GUI") == "1":
            pytest.fail(f"STACKMOLD_REQUIRE_GUI=1 but this machine lacks {msg}", pytrace=False)
        pytest.skip(msg)


def test_commands_keep_files_and_document_true_in_the_gui(tmp_path):
    import subprocess
    _tools()
    home = tmp_path / "home"
    mod = home / ".local" / "share" / "FreeCAD" / "Mod"
    mod.mkdir(parents=True)
    os.symlink(ROOT, mod / "StackMold")
    work = tmp_path / "work"
    work.mkdir()
    script = tmp_path / "script.py"
    script.write_text(SCRIPT)
    result = tmp_path / "result.json"
    ver = f"python{sys.version_info.major}.{sys.version_info.minor}"
    site = os.path.join(os.environ.get("STACKMOLD_VENV") or os.path.join(ROOT, ".venv"), "lib", ver, "site-packages")
    env = dict(os.environ, HOME=str(home), QTWEBENGINE_DISABLE_SANDBOX="1", PYTHONPATH=site,
               CHK_RESULT=str(result), CHK_WORK=str(work))
    env.pop("XDG_CONFIG_HOME", None)
    env.pop("XDG_DATA_HOME", None)
    proc = subprocess.run(["xvfb-run", "-a", "-s", "-screen 0 1600x1000x24", "freecad", str(script)],
                          env=env, cwd=str(tmp_path), capture_output=True, text=True, timeout=300)
    log = (proc.stdout or "")[-3000:] + (proc.stderr or "")[-3000:]
    assert result.exists(), f"FreeCAD wrote no result (exit {proc.returncode}); log:\n{log}"
    report = json.loads(result.read_text())
    assert not report["errors"], "\n".join(report["errors"])
    failed = {k: v for k, v in report["checks"].items() if not v["ok"]}
    assert not failed, json.dumps(failed, indent=1)
    assert len(report["checks"]) == 14
