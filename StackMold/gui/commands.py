"""Toolbar and menu commands. Each command is one undo transaction and is
greyed out while the selection it needs is missing. The work itself is in
plain functions (new_mold, plan, export_laser...) that scripts and tests
call directly; the commands add the dialogs around them and run the work
through Gui.doCommand, so the Python console shows the line a macro
would replay."""

import os

import FreeCAD
import FreeCADGui as Gui

import StackMold
from ..app import make, children
from ..app import planner_object as po
from ..core.errors import StackMoldError
from .widgets import QT_TRANSLATE_NOOP, translate, tr

DEFAULT_MATERIALS = ("resin_black", "silicone_blue", "silicone_red", "silicone_green",
                     "silicone_yellow", "resin_white", "plaster")


# ---------------------------------------------------------------- helpers

def _qt():
    from PySide import QtGui
    return QtGui


def _report(title, exc):
    """Tell the user what went wrong and what to do, without a traceback."""
    msg = str(exc)
    title = tr(title)
    FreeCAD.Console.PrintError(f"StackMold: {title}: {msg}\n")
    try:
        mw = Gui.getMainWindow()
        mw.statusBar().showMessage(f"StackMold: {title}: {msg}", 15000)
        if os.environ.get("STACKMOLD_NO_DIALOGS") != "1":
            _qt().QMessageBox.warning(mw, f"StackMold: {title}", msg)
    except Exception:
        pass


def _transaction(doc, name, fn, *args):
    """Run fn(*args) as one undo step; roll back if it fails."""
    doc.openTransaction(name)
    try:
        out = fn(*args)
    except Exception as exc:
        doc.abortTransaction()
        _report(name, exc)
        if not isinstance(exc, StackMoldError):
            raise
        return None
    doc.commitTransaction()
    return out


def _doc():
    return FreeCAD.ActiveDocument


# What the last work function run through _do returned or raised: a line
# run by Gui.doCommand gives back neither.
_last = {}


def _recorded(fn):
    import functools

    @functools.wraps(fn)
    def run(*args, **kw):
        _last.clear()
        try:
            _last["result"] = fn(*args, **kw)
        except BaseException as exc:
            _last["error"] = exc
            raise
        return _last["result"]
    return run


def _ref(obj):
    """The Python a macro uses for a document object."""
    return f"App.getDocument({obj.Document.Name!r}).getObject({obj.Name!r})"


def _do(doc, name, line, keep_on_error=False):
    """Run `line` (a call of a function of this module) through Gui.doCommand
    as one undo step named `name`. A failure is rolled back (unless
    keep_on_error: a failed plan keeps its status) and reported; -> the
    function's result, or None after a failure."""
    Gui.addModule("StackMold.gui.commands")
    _last.clear()
    doc.openTransaction(name)
    err = None
    try:
        Gui.doCommand(line)
    except Exception as exc:
        err = exc
    err = _last.get("error", err)
    if err is not None and not keep_on_error:
        doc.abortTransaction()
    else:
        doc.commitTransaction()
    if err is not None:
        _report(name, err)
        if not isinstance(err, StackMoldError):
            FreeCAD.Console.PrintError(f"StackMold: {name}: {type(err).__name__}: {err}\n")
        return None
    return _last.get("result")


def selected_planner():
    """The mold the selection belongs to (the planner, one of its parts, or
    a source part of exactly one mold), else the only mold of the document."""
    doc = _doc()
    if doc is None:
        return None
    for o in Gui.Selection.getSelection():
        if po.is_planner(o):
            return o
        if children.is_mold_child(o) and o.Planner is not None:
            return o.Planner
        owners = [p for p in o.InList if po.is_planner(p)]
        if len(owners) == 1:
            return owners[0]
    planners = [o for o in doc.Objects if po.is_planner(o)]
    return planners[0] if len(planners) == 1 else None


def _solid_like(o):
    if po.is_planner(o) or children.is_mold_child(o):
        return False
    if o.isDerivedFrom("Mesh::Feature"):
        return True
    try:
        import Part
        return not Part.getShape(o).isNull() and bool(Part.getShape(o).Solids or Part.getShape(o).Shells)
    except Exception:
        return False


def selected_sources():
    return [o for o in Gui.Selection.getSelection() if _solid_like(o)]


def selected_faces():
    """[(object, ['Face3', ...])] of the selected faces."""
    out = []
    for sx in Gui.Selection.getSelectionEx():
        faces = [s for s in sx.SubElementNames if s.startswith("Face")]
        if faces:
            out.append((sx.Object, faces))
    return out


def material_of(obj, i):
    """A source part's material: its own 'Material'/'StackMoldMaterial'
    property when it names a library material, else the next default."""
    from ..core.materials import DEFAULT
    for prop in ("StackMoldMaterial", "Material"):
        v = getattr(obj, prop, None)
        if isinstance(v, str) and v in DEFAULT:
            return v
    return DEFAULT_MATERIALS[i % len(DEFAULT_MATERIALS)]


def _choose_material(title, current=None):
    from ..core.materials import DEFAULT
    names = DEFAULT.names()
    QtGui = _qt()
    item, ok = QtGui.QInputDialog.getItem(Gui.getMainWindow(), tr(title), tr("Material:"), names,
                                          names.index(current) if current in names else 0, False)
    return item if ok else None


# ---------------------------------------------------------------- work

@_recorded
def new_mold(doc, sources, **params):
    """A planned mold over `sources`, or StackMoldError and nothing left
    behind (make.new_mold rolls a failed mold back)."""
    planner = make.new_mold(doc, [(o, material_of(o, i)) for i, o in enumerate(sources)], **params)
    for o in sources:
        if o.ViewObject is not None:
            o.ViewObject.Transparency = max(o.ViewObject.Transparency, 40)
    return planner


@_recorded
def plan(planner, max_sheets=None):
    """Recompute the mold; max_sheets raises its MaxSheets first (in the same undo step)."""
    if max_sheets is not None and max_sheets > planner.MaxSheets:
        planner.MaxSheets = int(max_sheets)
    planner.touch()
    planner.Document.recompute()
    return planner


def confirm_size(planner):
    """Ask before a mold far larger than MaxSheets is built -> (go on, MaxSheets to use)."""
    try:
        n = po.estimate_sheets(planner)
    except StackMoldError:
        return True, None
    if n <= planner.MaxSheets:
        return True, None
    if os.environ.get("STACKMOLD_NO_DIALOGS") == "1":
        return True, None       # the recompute refuses it, naming MaxSheets
    QtGui = _qt()
    answer = QtGui.QMessageBox.question(
        Gui.getMainWindow(), tr("StackMold: a very large mold"),
        tr("With SheetThickness {t} mm this mold has about {n} sheets, more than its MaxSheets ({limit}). "
           "Every sheet and its props become document objects, and planning and building them may take "
           "minutes.\n\nBuild it anyway (MaxSheets becomes {n})?").format(
            t=f"{planner.SheetThickness.Value:g}", n=n, limit=planner.MaxSheets),
        QtGui.QMessageBox.Yes | QtGui.QMessageBox.No, QtGui.QMessageBox.No)
    return answer == QtGui.QMessageBox.Yes, n


@_recorded
def assign_material(planner, sources, material):
    for o in sources:
        make.assign_material(planner, o, material)
    planner.Document.recompute()


@_recorded
def brush_faces(planner, faces, material, depth):
    """faces: [(object, ['Face3', ...])]."""
    for obj, names in faces:
        make.brush(planner, obj, names, material, depth)
    planner.Document.recompute()


@_recorded
def add_component(planner, kind, point, normal):
    fx = make.add_component(planner, kind, tuple(point), tuple(normal))
    planner.Document.recompute()
    return fx


@_recorded
def toggle_high_fidelity(planner, faces):
    """Mark the unmarked faces of `faces` ([(object, ['Face3', ...])]) and unmark the marked ones."""
    marked = {(o.Name, s) for o, s in po.flat_subs(planner.HighFidelityFaces)}
    for obj, names in faces:
        on = [f for f in names if (obj.Name, f) not in marked]
        off = [f for f in names if (obj.Name, f) in marked]
        if on:
            make.mark_high_fidelity(planner, obj, on, True)
        if off:
            make.mark_high_fidelity(planner, obj, off, False)
    planner.Document.recompute()


def _faces_arg(faces):
    return "[" + ", ".join(f"({_ref(o)}, {list(names)!r})" for o, names in faces) + "]"


@_recorded
def toggle_preview(planner):
    """Switch the cast preview on or off (ShowPreview) and recompute: off
    removes the preview solids, on builds them from the current result."""
    planner.ShowPreview = not planner.ShowPreview
    planner.Document.recompute()
    return planner.ShowPreview


def failed(planner):
    return planner.Status.startswith(("Planning failed", "Internal error"))


@_recorded
def export_laser(planner, folder):
    """make.export: refuses a stale or failed mold and a folder StackMold
    did not write (core/outdir.py); -> the build result (files written)."""
    return make.export(planner, folder)


def proposed_export_folder(planner):
    """Where an export goes by default: the last export folder if StackMold
    wrote it, else a new `<document>-mold` folder next to the saved
    document (in the home folder for an unsaved one)."""
    from ..core import outdir
    last = planner.ExportFolder
    if last and os.path.isdir(last) and outdir.read_manifest(last) is not None:
        return last
    fname = planner.Document.FileName
    if fname:
        base = os.path.join(os.path.dirname(fname), os.path.splitext(os.path.basename(fname))[0] + "-mold")
    else:
        base = os.path.join(os.path.expanduser("~"), (planner.Document.Label or "mold") + "-mold")
    path, n = base, 2
    while os.path.exists(path) and outdir.read_manifest(path) is None:
        path = f"{base}-{n}"
        n += 1
    return path


def export_folder_question(folder):
    """None when `folder` may be written without asking; else the question
    to ask (an earlier StackMold export there), or OutputError when the core
    refuses it (not StackMold's, read-only...)."""
    from ..core import outdir
    path = outdir.check_folder(folder)
    m = outdir.read_manifest(path) if os.path.isdir(path) else None
    if m is None:
        return None
    return (f"{path} holds an earlier StackMold export ({len(m.get('files', []))} files). Replace it?\n\n"
            "Only the files StackMold wrote there are replaced; anything you added stays.")


def open_manual(planner):
    folder = planner.ExportFolder
    path = os.path.join(folder, "manual", "index.html") if folder else ""
    if not path or not os.path.exists(path):
        raise StackMoldError("there is no manual yet", "export the laser files first (it writes the manual)")
    from PySide import QtCore
    QtGui = _qt()
    QtGui.QDesktopServices.openUrl(QtCore.QUrl.fromLocalFile(path))
    return path


# ---------------------------------------------------------------- commands

class _Command:
    name = ""
    icon = ""
    menu = ""
    tip = ""

    def GetResources(self):
        # FreeCAD looks Python commands' texts up under the command's name:
        # give it them already in the user's language (context StackMold).
        return {"Pixmap": StackMold.icon(self.icon), "MenuText": translate("StackMold", self.menu),
                "ToolTip": translate("StackMold", self.tip)}


class NewMold(_Command):
    name, icon = "StackMold_NewMold", "NewMold"
    menu = QT_TRANSLATE_NOOP("StackMold", "New mold from selection")
    tip = QT_TRANSLATE_NOOP("StackMold",
                            "Make a mold from the selected solids, bodies or meshes (a later part overrides earlier ones "
                            "where they overlap); each gets a material you can change with Assign material")

    def IsActive(self):
        return _doc() is not None and bool(selected_sources())

    def Activated(self):
        doc = _doc()
        refs = ", ".join(_ref(o) for o in selected_sources())
        planner = _do(doc, "New mold", f"StackMold.gui.commands.new_mold(App.getDocument({doc.Name!r}), [{refs}])")
        if planner is not None and os.environ.get("STACKMOLD_NO_DIALOGS") != "1":
            Gui.ActiveDocument.setEdit(planner.Name)


class AssignMaterial(_Command):
    name, icon = "StackMold_AssignMaterial", "AssignMaterial"
    menu = QT_TRANSLATE_NOOP("StackMold", "Assign material")
    tip = QT_TRANSLATE_NOOP("StackMold",
                            "Choose the material of the selected source parts (adds them to the mold if needed)")

    def IsActive(self):
        return selected_planner() is not None and bool(selected_sources())

    def Activated(self):
        planner = selected_planner()
        sources = selected_sources()
        names = [o.Name for o in planner.Parts]
        current = planner.Materials[names.index(sources[0].Name)] if sources[0].Name in names else None
        mat = _choose_material("Assign material", current)
        if mat:
            refs = "[" + ", ".join(_ref(o) for o in sources) + "]"
            _do(planner.Document, "Assign material",
                f"StackMold.gui.commands.assign_material({_ref(planner)}, {refs}, {mat!r})")


class BrushMaterial(_Command):
    name, icon = "StackMold_BrushMaterial", "BrushMaterial"
    menu = QT_TRANSLATE_NOOP("StackMold", "Brush material onto faces")
    tip = QT_TRANSLATE_NOOP("StackMold",
                            "Paint another material onto the selected faces, a given depth into the part; with no face "
                            "selected, pick them through the mold in the mold's panel")

    def IsActive(self):
        return selected_planner() is not None

    def Activated(self):
        planner = selected_planner()
        if not selected_faces():      # pick them through the mold, in the panel
            _pick_in_panel(planner, "brushes")
            return
        mat = _choose_material("Brush material")
        if not mat:
            return
        depth, ok = _qt().QInputDialog.getDouble(Gui.getMainWindow(), tr("Brush material"),
                                                 tr("Depth into the part (mm):"), 2.0, 0.1, 100.0, 2)
        if not ok:
            return

        _do(planner.Document, "Brush material", f"StackMold.gui.commands.brush_faces({_ref(planner)}, "
            f"{_faces_arg(selected_faces())}, {mat!r}, {float(depth)!r})")


def _pick_in_panel(planner, what):
    from .taskpanels import open_for_picking
    try:
        open_for_picking(planner, what)
    except StackMoldError as exc:
        _report("Pick faces", exc)


def picked_point_and_normal():
    """The picked point on a selected face and the face's outward normal there."""
    for sx in Gui.Selection.getSelectionEx():
        if not sx.PickedPoints:
            continue
        p = sx.PickedPoints[0]
        normal = FreeCAD.Vector(0, 0, 1)
        for sub in sx.SubObjects:
            if sub.ShapeType == "Face":
                u, v = sub.Surface.parameter(p)
                normal = sub.normalAt(u, v)
                break
        return sx.Object, p, normal
    return None


class AddComponent(_Command):
    name, icon = "StackMold_AddComponent", "AddComponent"
    menu = QT_TRANSLATE_NOOP("StackMold", "Add component at picked point")
    tip = QT_TRANSLATE_NOOP("StackMold",
                            "Embed a component (LED, switch, button, speaker...) where you clicked on the model; its fixture holds it")

    def IsActive(self):
        return selected_planner() is not None and picked_point_and_normal() is not None

    def Activated(self):
        planner = selected_planner()
        _obj, point, normal = picked_point_and_normal()
        kinds = children.component_kinds()
        kind, ok = _qt().QInputDialog.getItem(Gui.getMainWindow(), tr("Add component"), tr("Component:"), kinds, 0,
                                              False)
        if not ok:
            return

        fx = _do(planner.Document, "Add component",
                 f"StackMold.gui.commands.add_component({_ref(planner)}, {kind!r}, "
                 f"{tuple(float(x) for x in point)!r}, {tuple(float(x) for x in normal)!r})")
        if fx is not None and os.environ.get("STACKMOLD_NO_DIALOGS") != "1":
            Gui.ActiveDocument.setEdit(fx.Name)


class HighFidelity(_Command):
    name, icon = "StackMold_HighFidelity", "HighFidelity"
    menu = QT_TRANSLATE_NOOP("StackMold", "Mark high-fidelity faces")
    tip = QT_TRANSLATE_NOOP("StackMold",
                            "Reproduce the selected faces with a printed insert instead of the stair-stepped sheets (toggles); "
                            "with no face selected, pick them through the mold in the mold's panel")

    def IsActive(self):
        return selected_planner() is not None

    def Activated(self):
        planner = selected_planner()
        if not selected_faces():      # pick them through the mold, in the panel
            _pick_in_panel(planner, "inserts")
            return
        _do(planner.Document, "Mark high-fidelity faces",
            f"StackMold.gui.commands.toggle_high_fidelity({_ref(planner)}, {_faces_arg(selected_faces())})")


class Plan(_Command):
    name, icon = "StackMold_Plan", "Plan"
    menu = QT_TRANSLATE_NOOP("StackMold", "Plan the mold")
    tip = QT_TRANSLATE_NOOP("StackMold",
                            "Slice, search the fewest-cast plan, verify it and rebuild the sheets, props and box")

    def IsActive(self):
        return selected_planner() is not None

    def Activated(self):
        planner = selected_planner()
        go, n = confirm_size(planner)
        if not go:
            return
        arg = f", max_sheets={n}" if n else ""
        # The failure is kept in the planner's status (not rolled back), and shown.
        _do(planner.Document, "Plan mold", f"StackMold.gui.commands.plan({_ref(planner)}{arg})", keep_on_error=True)
        if failed(planner):
            _report("Plan the mold", planner.Status)


class FindDirection(_Command):
    name, icon = "StackMold_FindDirection", "FindDirection"
    menu = QT_TRANSLATE_NOOP("StackMold", "Find cast direction")
    tip = QT_TRANSLATE_NOOP("StackMold",
                            "Rank the cast directions and sheet thicknesses of the mold by casts, cures and time; "
                            "pick one to set CastDirection and SheetThickness and recompute")

    def IsActive(self):
        return selected_planner() is not None and not Gui.Control.activeDialog()

    def Activated(self):
        from .orient_panel import open_panel
        try:
            open_panel(selected_planner())
        except Exception as exc:
            _report("Find cast direction", exc)


class StepPlayer(_Command):
    name, icon = "StackMold_StepPlayer", "StepPlayer"
    menu = QT_TRANSLATE_NOOP("StackMold", "Step through the plan")
    tip = QT_TRANSLATE_NOOP("StackMold",
                            "Show the mold at each step: sheets and props in place, what is cast and what is cast now")

    def IsActive(self):
        p = selected_planner()
        return p is not None and bool(p.PlanJson) and not Gui.Control.activeDialog()

    def Activated(self):
        from .step_player import StepPlayerPanel
        try:
            Gui.Control.showDialog(StepPlayerPanel(selected_planner()))
        except Exception as exc:
            _report("Step through the plan", exc)


class Preview(_Command):
    name, icon = "StackMold_Preview", "Preview"
    menu = QT_TRANSLATE_NOOP("StackMold", "Show or hide the cast preview")
    tip = QT_TRANSLATE_NOOP("StackMold",
                            "The object as this mold casts it (stair-stepped, in its materials' colours) beside the "
                            "original, with the largest deviation in the status; follows thickness and direction")

    def IsActive(self):
        return selected_planner() is not None

    def Activated(self):
        planner = selected_planner()
        on = _do(planner.Document, "Toggle cast preview", f"StackMold.gui.commands.toggle_preview({_ref(planner)})")
        if on and not failed(planner):
            Gui.getMainWindow().statusBar().showMessage(
                "StackMold: " + tr("largest deviation {d} mm").format(d=f"{planner.MaxDeviation.Value:.2f}"), 10000)


def _choose_folder(title, planner):
    """Ask for an export folder, proposing a new `<document>-mold` one; asks
    before replacing an earlier export and offers a free folder when the
    chosen one is not StackMold's. -> folder or None."""
    from ..core import outdir
    QtGui = _qt()
    mw = Gui.getMainWindow()
    folder = proposed_export_folder(planner)
    if os.environ.get("STACKMOLD_NO_DIALOGS") != "1":
        folder, _f = QtGui.QFileDialog.getSaveFileName(
            mw, tr(title) + " " + tr("(a new folder, or an earlier StackMold export)"), folder, "Folder (*)", "",
            QtGui.QFileDialog.DontConfirmOverwrite)
    while folder:
        try:
            question = export_folder_question(folder)
        except outdir.OutputError as exc:
            alt = outdir.free_alternative(folder) if os.path.isdir(folder) else None
            if os.environ.get("STACKMOLD_NO_DIALOGS") == "1" or alt is None:
                _report(title, exc)
                return None
            answer = QtGui.QMessageBox.question(mw, f"StackMold: {tr(title)}",
                                                f"{exc}\n\n" + tr("Export into {folder} instead?").format(folder=alt),
                                                QtGui.QMessageBox.Yes | QtGui.QMessageBox.No, QtGui.QMessageBox.Yes)
            if answer != QtGui.QMessageBox.Yes:
                return None
            folder = alt
            continue
        if question and os.environ.get("STACKMOLD_NO_DIALOGS") != "1":
            answer = QtGui.QMessageBox.question(mw, f"StackMold: {tr(title)}", question,
                                                QtGui.QMessageBox.Yes | QtGui.QMessageBox.No, QtGui.QMessageBox.No)
            if answer != QtGui.QMessageBox.Yes:
                return None
        return folder
    return None


def _written(title, folder, files):
    """Tell which files an export wrote (report view, status bar, a dialog)."""
    msg = tr("{n} files written to {folder}").format(n=len(files), folder=folder)
    FreeCAD.Console.PrintMessage(f"StackMold: {title}: {msg}:\n" + "".join(f"  {f}\n" for f in files))
    try:
        mw = Gui.getMainWindow()
        mw.statusBar().showMessage(f"StackMold: {msg}", 15000)
        if os.environ.get("STACKMOLD_NO_DIALOGS") != "1":
            shown = "\n".join(files[:15]) + ("\n" + tr("... and {n} more").format(n=len(files) - 15)
                                              if len(files) > 15 else "")
            _qt().QMessageBox.information(mw, f"StackMold: {tr(title)}", f"{msg}:\n\n{shown}")
    except Exception:
        pass


@_recorded
def export_stl(planner, folder):
    return make.export_stl(planner, folder)


@_recorded
def export_step(planner, path):
    return make.export_step(planner, path, overwrite=True)    # the file dialog asked


class ExportLaser(_Command):
    name, icon = "StackMold_ExportLaser", "ExportLaser"
    menu = QT_TRANSLATE_NOOP("StackMold", "Export laser files")
    tip = QT_TRANSLATE_NOOP("StackMold",
                            "Write the SVG/DXF laser files, STL, STEP, the manual and the report into a folder")

    def IsActive(self):
        p = selected_planner()
        return p is not None and bool(p.PlanJson)

    def Activated(self):
        planner = selected_planner()
        folder = _choose_folder("Export the mold into", planner)
        if folder:
            res = _do(planner.Document, "Export laser files",
                      f"StackMold.gui.commands.export_laser({_ref(planner)}, {folder!r})")
            if res is not None:
                _written("Export laser files", res.out_dir, res.files)


class ExportSTL(_Command):
    name, icon = "StackMold_ExportSTL", "ExportSTL"
    menu = QT_TRANSLATE_NOOP("StackMold", "Export STL")
    tip = QT_TRANSLATE_NOOP("StackMold", "Write one STL per mold part (for printing or checking) into a folder")

    def IsActive(self):
        p = selected_planner()
        return p is not None and bool(p.PlanJson)

    def Activated(self):
        planner = selected_planner()
        folder = _choose_folder("Export STL files into", planner)
        if folder:
            paths = _do(planner.Document, "Export STL", f"StackMold.gui.commands.export_stl({_ref(planner)}, {folder!r})")
            if paths is not None:
                _written("Export STL", folder, [os.path.basename(p) for p in paths])


class ExportSTEP(_Command):
    name, icon = "StackMold_ExportSTEP", "ExportSTEP"
    menu = QT_TRANSLATE_NOOP("StackMold", "Export STEP")
    tip = QT_TRANSLATE_NOOP("StackMold", "Write the mold's parts into one STEP assembly")

    def IsActive(self):
        p = selected_planner()
        return p is not None and bool(p.PlanJson)

    def Activated(self):
        planner = selected_planner()
        path, _f = _qt().QFileDialog.getSaveFileName(Gui.getMainWindow(), tr("Export STEP"), "mold.step",
                                                    "STEP (*.step *.stp)")
        if path:
            out = _do(planner.Document, "Export STEP", f"StackMold.gui.commands.export_step({_ref(planner)}, {path!r})")
            if out is not None:
                _written("Export STEP", os.path.dirname(out), [os.path.basename(out)])


class OpenManual(_Command):
    name, icon = "StackMold_OpenManual", "Manual"
    menu = QT_TRANSLATE_NOOP("StackMold", "Open the manual")
    tip = QT_TRANSLATE_NOOP("StackMold", "Open the step-by-step casting manual of the last export in the web browser")

    def IsActive(self):
        p = selected_planner()
        return p is not None and bool(p.ExportFolder)

    def Activated(self):
        try:
            open_manual(selected_planner())
        except Exception as exc:
            _report("Open the manual", exc)


class Preferences(_Command):
    name, icon = "StackMold_Preferences", "Preferences"
    menu = QT_TRANSLATE_NOOP("StackMold", "Preferences...")
    tip = QT_TRANSLATE_NOOP("StackMold", "Default sheet thickness, kerf, laser bed size and colour preset of new molds")

    def IsActive(self):
        return True

    def Activated(self):
        Gui.showPreferences("StackMold")


COMMANDS = (NewMold, AssignMaterial, BrushMaterial, AddComponent, HighFidelity, Plan, Preview, StepPlayer,
            ExportLaser, ExportSTL, ExportSTEP, OpenManual, Preferences)
_at = COMMANDS.index(Plan) + 1
COMMANDS = COMMANDS[:_at] + (FindDirection,) + COMMANDS[_at:]     # beside Plan
TOOLBAR = [c.name for c in COMMANDS if c is not Preferences]
MENU = [c.name for c in COMMANDS]

_registered = False


def register():
    global _registered
    if _registered:
        return
    for c in COMMANDS:
        Gui.addCommand(c.name, c())
    from . import preferences
    preferences.register()
    from . import progress_dialog
    progress_dialog.register()      # recomputes show their progress, with Cancel
    from . import viewproviders
    viewproviders.attach_all()     # molds opened before the workbench loaded
    _registered = True
