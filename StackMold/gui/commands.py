"""Toolbar and menu commands. Each command is one undo transaction and is
greyed out while the selection it needs is missing. The work itself is in
plain functions (new_mold, plan, export_laser...) that scripts and tests
call directly; the commands add the dialogs around them."""

import os

import FreeCAD
import FreeCADGui as Gui

import StackMold
from ..app import make, children
from ..app import planner_object as po
from ..core.errors import StackMoldError

DEFAULT_MATERIALS = ("resin_black", "silicone_blue", "silicone_red", "silicone_green",
                     "silicone_yellow", "resin_white", "plaster")


# ---------------------------------------------------------------- helpers

def _qt():
    from PySide import QtGui
    return QtGui


def _report(title, exc):
    """Tell the user what went wrong and what to do, without a traceback."""
    msg = str(exc)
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
    item, ok = QtGui.QInputDialog.getItem(Gui.getMainWindow(), title, "Material:", names,
                                          names.index(current) if current in names else 0, False)
    return item if ok else None


# ---------------------------------------------------------------- work

def new_mold(doc, sources, **params):
    planner = make.make_mold(doc, [(o, material_of(o, i)) for i, o in enumerate(sources)], **params)
    for o in sources:
        if o.ViewObject is not None:
            o.ViewObject.Transparency = max(o.ViewObject.Transparency, 40)
    doc.recompute()
    return planner


def plan(planner):
    planner.touch()
    planner.Document.recompute()
    return planner


def toggle_preview(planner):
    """Switch the cast preview on or off (ShowPreview) and recompute: off
    removes the preview solids, on builds them from the current result."""
    planner.ShowPreview = not planner.ShowPreview
    planner.Document.recompute()
    return planner.ShowPreview


def failed(planner):
    return planner.Status.startswith(("Planning failed", "Internal error"))


def export_laser(planner, folder):
    return make.export(planner, folder)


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
        return {"Pixmap": StackMold.icon(self.icon), "MenuText": self.menu, "ToolTip": self.tip}


class NewMold(_Command):
    name, icon, menu = "StackMold_NewMold", "NewMold", "New mold from selection"
    tip = ("Make a mold from the selected solids, bodies or meshes (a later part overrides earlier ones "
           "where they overlap); each gets a material you can change with Assign material")

    def IsActive(self):
        return _doc() is not None and bool(selected_sources())

    def Activated(self):
        doc = _doc()
        planner = _transaction(doc, "New mold", new_mold, doc, selected_sources())
        if planner is not None and failed(planner):
            _report("New mold", planner.Status)
        if planner is not None and os.environ.get("STACKMOLD_NO_DIALOGS") != "1":
            Gui.ActiveDocument.setEdit(planner.Name)


class AssignMaterial(_Command):
    name, icon, menu = "StackMold_AssignMaterial", "AssignMaterial", "Assign material"
    tip = "Choose the material of the selected source parts (adds them to the mold if needed)"

    def IsActive(self):
        return selected_planner() is not None and bool(selected_sources())

    def Activated(self):
        planner = selected_planner()
        sources = selected_sources()
        names = [o.Name for o in planner.Parts]
        current = planner.Materials[names.index(sources[0].Name)] if sources[0].Name in names else None
        mat = _choose_material("Assign material", current)
        if mat:
            def work():
                for o in sources:
                    make.assign_material(planner, o, mat)
                planner.Document.recompute()
            _transaction(planner.Document, "Assign material", work)


class BrushMaterial(_Command):
    name, icon, menu = "StackMold_BrushMaterial", "BrushMaterial", "Brush material onto faces"
    tip = "Paint another material onto the selected faces, a given depth into the part"

    def IsActive(self):
        return selected_planner() is not None and bool(selected_faces())

    def Activated(self):
        planner = selected_planner()
        mat = _choose_material("Brush material")
        if not mat:
            return
        depth, ok = _qt().QInputDialog.getDouble(Gui.getMainWindow(), "Brush material",
                                                 "Depth into the part (mm):", 2.0, 0.1, 100.0, 2)
        if not ok:
            return

        def work():
            for obj, faces in selected_faces():
                make.brush(planner, obj, faces, mat, depth)
            planner.Document.recompute()
        _transaction(planner.Document, "Brush material", work)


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
    name, icon, menu = "StackMold_AddComponent", "AddComponent", "Add component at picked point"
    tip = "Embed a component (LED, switch, button, speaker...) where you clicked on the model; its fixture holds it"

    def IsActive(self):
        return selected_planner() is not None and picked_point_and_normal() is not None

    def Activated(self):
        planner = selected_planner()
        _obj, point, normal = picked_point_and_normal()
        kinds = children.component_kinds()
        kind, ok = _qt().QInputDialog.getItem(Gui.getMainWindow(), "Add component", "Component:", kinds, 0, False)
        if not ok:
            return

        def work():
            fx = make.add_component(planner, kind, point, normal)
            planner.Document.recompute()
            return fx
        fx = _transaction(planner.Document, "Add component", work)
        if fx is not None and os.environ.get("STACKMOLD_NO_DIALOGS") != "1":
            Gui.ActiveDocument.setEdit(fx.Name)


class HighFidelity(_Command):
    name, icon, menu = "StackMold_HighFidelity", "HighFidelity", "Mark high-fidelity faces"
    tip = "Reproduce the selected faces with a printed insert instead of the stair-stepped sheets (toggles)"

    def IsActive(self):
        return selected_planner() is not None and bool(selected_faces())

    def Activated(self):
        planner = selected_planner()
        marked = {(o.Name, s) for o, s in po.flat_subs(planner.HighFidelityFaces)}

        def work():
            for obj, faces in selected_faces():
                on = [f for f in faces if (obj.Name, f) not in marked]
                off = [f for f in faces if (obj.Name, f) in marked]
                if on:
                    make.mark_high_fidelity(planner, obj, on, True)
                if off:
                    make.mark_high_fidelity(planner, obj, off, False)
            planner.Document.recompute()
        _transaction(planner.Document, "Mark high-fidelity faces", work)


class Plan(_Command):
    name, icon, menu = "StackMold_Plan", "Plan", "Plan the mold"
    tip = "Slice, search the fewest-cast plan, verify it and rebuild the sheets, props and box"

    def IsActive(self):
        return selected_planner() is not None

    def Activated(self):
        planner = selected_planner()
        # The failure is kept in the planner's status (not rolled back), and shown.
        _transaction(planner.Document, "Plan mold", plan, planner)
        if failed(planner):
            _report("Plan the mold", planner.Status)


class StepPlayer(_Command):
    name, icon, menu = "StackMold_StepPlayer", "StepPlayer", "Step through the plan"
    tip = "Show the mold at each step: sheets and props in place, what is cast and what is cast now"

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
    name, icon, menu = "StackMold_Preview", "Preview", "Show or hide the cast preview"
    tip = ("The object as this mold casts it (stair-stepped, in its materials' colours) beside the "
           "original, with the largest deviation in the status; follows thickness and direction")

    def IsActive(self):
        return selected_planner() is not None

    def Activated(self):
        planner = selected_planner()
        on = _transaction(planner.Document, "Toggle cast preview", toggle_preview, planner)
        if on and not failed(planner):
            Gui.getMainWindow().statusBar().showMessage(
                f"StackMold: largest deviation {planner.MaxDeviation.Value:.2f} mm", 10000)


def _choose_folder(title, planner):
    QtGui = _qt()
    start = planner.ExportFolder or os.path.dirname(planner.Document.FileName or "") or os.path.expanduser("~")
    return QtGui.QFileDialog.getExistingDirectory(Gui.getMainWindow(), title, start)


class ExportLaser(_Command):
    name, icon, menu = "StackMold_ExportLaser", "ExportLaser", "Export laser files"
    tip = "Write the SVG/DXF laser files, STL, STEP, the manual and the report into a folder"

    def IsActive(self):
        p = selected_planner()
        return p is not None and bool(p.PlanJson)

    def Activated(self):
        planner = selected_planner()
        folder = _choose_folder("Export the mold into", planner)
        if folder:
            _transaction(planner.Document, "Export laser files", export_laser, planner, folder)


class ExportSTL(_Command):
    name, icon, menu = "StackMold_ExportSTL", "ExportSTL", "Export STL"
    tip = "Write one STL per mold part (for printing or checking) into a folder"

    def IsActive(self):
        p = selected_planner()
        return p is not None and bool(p.PlanJson)

    def Activated(self):
        planner = selected_planner()
        folder = _choose_folder("Export STL files into", planner)
        if folder:
            try:
                make.export_stl(planner, folder)
            except Exception as exc:
                _report("Export STL", exc)


class ExportSTEP(_Command):
    name, icon, menu = "StackMold_ExportSTEP", "ExportSTEP", "Export STEP"
    tip = "Write the mold's parts into one STEP assembly"

    def IsActive(self):
        p = selected_planner()
        return p is not None and bool(p.PlanJson)

    def Activated(self):
        planner = selected_planner()
        path, _f = _qt().QFileDialog.getSaveFileName(Gui.getMainWindow(), "Export STEP", "mold.step",
                                                    "STEP (*.step *.stp)")
        if path:
            try:
                make.export_step(planner, path)
            except Exception as exc:
                _report("Export STEP", exc)


class OpenManual(_Command):
    name, icon, menu = "StackMold_OpenManual", "Manual", "Open the manual"
    tip = "Open the step-by-step casting manual of the last export in the web browser"

    def IsActive(self):
        p = selected_planner()
        return p is not None and bool(p.ExportFolder)

    def Activated(self):
        try:
            open_manual(selected_planner())
        except Exception as exc:
            _report("Open the manual", exc)


class Preferences(_Command):
    name, icon, menu = "StackMold_Preferences", "Preferences", "Preferences..."
    tip = "Default sheet thickness, kerf, laser bed size and colour preset of new molds"

    def IsActive(self):
        return True

    def Activated(self):
        Gui.showPreferences("StackMold")


COMMANDS = (NewMold, AssignMaterial, BrushMaterial, AddComponent, HighFidelity, Plan, Preview, StepPlayer,
            ExportLaser, ExportSTL, ExportSTEP, OpenManual, Preferences)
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
    from . import viewproviders
    viewproviders.attach_all()     # molds opened before the workbench loaded
    _registered = True
