"""Task panels: the planner (parts and materials, mold parameters, brushes
and inserts picked on the model, cast preview and its deviation, status)
and a fixture (component kind, its standard or own size, position picked on
the model). OK applies the values as one undo step and recomputes; Cancel
leaves the object as it was. The planner panel also has Apply: it
recomputes and shows the new deviation with the panel still open, so the
thickness and direction can be chosen by eye (Cancel then puts back the
values the panel opened with).

Both fit FreeCAD's default Combo View (about 264 px): one column of short
group boxes, labels above their fields where a row would not fit, vectors
as three stacked fields (gui/widgets.py)."""

import FreeCAD
import FreeCADGui as Gui
from PySide import QtGui

from ..app import children, make
from ..app import planner_object as po
from ..core.errors import StackMoldError
from . import widgets as W
from .picking import FaceList, FacePicker, face_normal
from .qt_buttons import OkApplyCancel
from .widgets import QT_TRANSLATE_NOOP, tr

# Planner properties shown as length fields, with their label.
PLANNER_LENGTHS = (("SheetThickness", QT_TRANSLATE_NOOP("StackMold", "Sheet thickness")),
                   ("LayerOffset", QT_TRANSLATE_NOOP("StackMold", "Layer offset")),
                   ("Margin", QT_TRANSLATE_NOOP("StackMold", "Wall margin")),
                   ("Kerf", QT_TRANSLATE_NOOP("StackMold", "Laser kerf")),
                   ("Clearance", QT_TRANSLATE_NOOP("StackMold", "Box clearance")),
                   ("BedWidth", QT_TRANSLATE_NOOP("StackMold", "Bed width")),
                   ("BedHeight", QT_TRANSLATE_NOOP("StackMold", "Bed height")),
                   ("GridSpacing", QT_TRANSLATE_NOOP("StackMold", "Break-away grid")),
                   ("VentDiameter", QT_TRANSLATE_NOOP("StackMold", "Vent diameter")))
BRUSH_MODES = ("depth", "chord")


def _tip(obj, prop):
    try:
        return obj.getDocumentationOfProperty(prop)
    except Exception:
        return ""


def _mold_rows(planner):
    """[(part name, 'FaceN', material, depth, mode)] of the planner's brushes
    (empty when its brush lists are out of step: the status says why)."""
    try:
        return [(o.Name, sub, m, float(d), mode) for (o, sub), m, d, mode in po.brush_rows(planner)]
    except StackMoldError:
        return []


def _ref(obj):
    return f"App.getDocument({obj.Document.Name!r}).getObject({obj.Name!r})"


def plain(values):
    """The panel's values as plain Python (tuples for vectors), for a macro line."""
    out = dict(values)
    v = out["CastDirection"]
    out["CastDirection"] = (float(v[0]), float(v[1]), float(v[2]))
    out["Brushes"] = [tuple(r) for r in out["Brushes"]]
    out["Inserts"] = [tuple(r) for r in out["Inserts"]]
    return out


# What the last edit_mold run by Gui.doCommand raised (doCommand gives nothing back).
_last = {}


def edit_mold(planner, values):
    """Set what the planner panel edits and recompute: `values` as plain()
    gives them (lengths in mm, CastDirection (x, y, z), Materials,
    MaterialsFile, TimeLimit, ShowPreview, Brushes [(part, 'FaceN',
    material, depth, mode)], Inserts [(part, 'FaceN')]); only what changed
    is set. The panel runs it through Gui.doCommand (one undo step)."""
    _last.clear()
    try:
        set_values(planner, values)
        planner.Document.recompute()
    except BaseException as exc:
        _last["error"] = exc
        raise
    return planner


def set_values(p, values):
    doc = p.Document
    if "MaterialsFile" in values and str(p.MaterialsFile or "") != values["MaterialsFile"]:
        p.MaterialsFile = values["MaterialsFile"]
    if list(p.Materials) != list(values["Materials"]):
        p.Materials = list(values["Materials"])
    for name, _text in PLANNER_LENGTHS:
        if name in values and abs(getattr(p, name).Value - values[name]) > 1e-12:
            setattr(p, name, float(values[name]))
    direction = FreeCAD.Vector(*values["CastDirection"])
    if (direction - p.CastDirection).Length > 1e-12:
        p.CastDirection = direction
    if abs(p.TimeLimit - values["TimeLimit"]) > 1e-12:
        p.TimeLimit = float(values["TimeLimit"])
    if bool(p.ShowPreview) != bool(values["ShowPreview"]):
        p.ShowPreview = bool(values["ShowPreview"])
    brushes = [tuple(r) for r in values.get("Brushes", ())]
    if sorted(_mold_rows(p)) != sorted(brushes):
        make.clear_brushes(p)
        for name, face, m, d, mode in brushes:
            make.brush(p, doc.getObject(name), [face], m, d, mode)
    inserts = [tuple(r) for r in values.get("Inserts", ())]
    have = [(o.Name, s) for o, s in po.flat_subs(p.HighFidelityFaces)]
    if sorted(have) != sorted(inserts):
        p.HighFidelityFaces = [(doc.getObject(n), s) for n, s in inserts if doc.getObject(n)]


class PlannerTaskPanel(OkApplyCancel):
    # OK and Cancel on top: three standard buttons do not fit the Combo View,
    # so Apply is a button of the panel (clicked(Apply) still applies).
    BUTTONS = ("Ok", "Cancel")

    def __init__(self, planner):
        self.planner = planner
        self.library, problem = W.material_library(planner)
        names = self.library.names()
        self.form = QtGui.QWidget()
        self.form.setWindowTitle(tr("Mold") + f": {planner.Label}")
        lay = QtGui.QVBoxLayout(self.form)

        parts, pl = W.group(tr("Parts and materials"))
        pl.addRow(W.note(tr("Later parts override earlier ones where they overlap.")))
        self.material_boxes = []
        mats = list(planner.Materials) + [""] * (len(planner.Parts) - len(planner.Materials))
        for o, m in zip(planner.Parts, mats):
            c = W.material_combo(names, m or None)
            W.color_materials(c, self.library)
            pl.addRow(o.Label, c)
            self.material_boxes.append(c)
        # The user's own materials (MaterialsFile): picked here, listed at once.
        self.materials_file = QtGui.QLineEdit(str(planner.MaterialsFile or ""))
        self.materials_file.setMinimumWidth(W.FIELD_MIN_WIDTH)
        self.materials_file.setPlaceholderText(tr("none: the built-in library"))
        self.materials_file.setToolTip(_tip(planner, "MaterialsFile"))
        browse = QtGui.QToolButton()
        browse.setText("...")
        browse.setToolTip(tr("Choose a JSON or TOML file of your own materials"))
        browse.clicked.connect(self._browse_materials)
        row = QtGui.QWidget()
        rl = QtGui.QHBoxLayout(row)
        rl.setContentsMargins(0, 0, 0, 0)
        rl.addWidget(self.materials_file)
        rl.addWidget(browse)
        pl.addRow(QtGui.QLabel(tr("Your materials file")))
        pl.addRow(row)
        self.materials_file.editingFinished.connect(self.reload_materials)
        self.materials_note = W.note(problem)
        self.materials_note.setVisible(bool(problem))
        pl.addRow(self.materials_note)
        lay.addWidget(parts)

        params, fl = W.group(tr("Mold"))
        self.lengths = {}
        for name, text in PLANNER_LENGTHS:
            self.lengths[name] = W.length(getattr(planner, name).Value, tip=_tip(planner, name))
            fl.addRow(tr(text), self.lengths[name])
        self.direction = W.add_vector(fl, tr("Cast direction"), planner.CastDirection, unit="",
                                      tip=_tip(planner, "CastDirection"))
        self.time_limit = W.number(planner.TimeLimit, 0.1, 3600, 1, " s")
        fl.addRow(tr("Planning time limit"), self.time_limit)
        lay.addWidget(params)

        # Brushes: faces picked on the model, each with its material and depth.
        brushes, bl = W.group(tr("Brushes"))
        bl.addRow(W.note(tr("Paint another material onto faces of the model: press Add and click the faces.")))
        self.brush = {}     # (part name, face) -> (material, depth, mode)
        self.brush_list = FaceList(planner, self._describe_brush, on_change=self._brushes_changed,
                                   add_tip=tr("Pick faces of the model to brush with the material below; "
                                              "press again to stop"))
        bl.addRow(self.brush_list.widget)
        self.brush_material = W.material_combo(names, "silicone_red" if "silicone_red" in names else None)
        W.color_materials(self.brush_material, self.library)
        bl.addRow(tr("Material"), self.brush_material)
        self.brush_depth = W.length(2.0, 0.01, 1000.0, tip=tr("How far the brushed material reaches into the part"))
        bl.addRow(tr("Depth"), self.brush_depth)
        self.brush_mode = W.combo(BRUSH_MODES, "depth")
        self.brush_mode.setToolTip(tr("depth: the given depth into the part; chord: up to the chord of the face"))
        bl.addRow(tr("Mode"), self.brush_mode)
        lay.addWidget(brushes)
        for r in _mold_rows(planner):
            self.brush[(r[0], r[1])] = tuple(r[2:])
        self.brush_list.set_rows([(r[0], r[1]) for r in _mold_rows(planner)])
        self.brush_list.list.itemSelectionChanged.connect(self._show_selected_brush)
        self.brush_material.activated.connect(self._edit_selected_brushes)
        self.brush_mode.activated.connect(self._edit_selected_brushes)
        self.brush_depth.editingFinished.connect(self._edit_selected_brushes)

        inserts, il = W.group(tr("Inserts"))
        il.addRow(W.note(tr("Faces reproduced by a printed insert instead of the stair-stepped sheets.")))
        self.insert_list = FaceList(planner, add_tip=tr("Pick faces of the model to reproduce with an insert; "
                                                        "press again to stop"))
        self.insert_list.set_rows([(o.Name, s) for o, s in po.flat_subs(planner.HighFidelityFaces)])
        il.addRow(self.insert_list.widget)
        lay.addWidget(inserts)
        # Picking for one list stops the other: one gate at a time.
        self.brush_list.add.toggled.connect(lambda on: on and self.insert_list.stop())
        self.insert_list.add.toggled.connect(lambda on: on and self.brush_list.stop())

        prev, vl = W.group(tr("Cast preview"))
        self.show_preview = QtGui.QCheckBox(tr("Show the cast"))
        self.show_preview.setToolTip(tr("Show the object as this mold casts it beside the original"))
        self.show_preview.setChecked(bool(planner.ShowPreview))
        vl.addRow(self.show_preview)
        self.deviation = W.note()
        vl.addRow(self.deviation)
        lay.addWidget(prev)

        self.status = W.note()
        lay.addWidget(self.status)
        self.apply_button = W.button(tr("Apply"), tr("Apply the values and recompute the mold, keeping this "
                                                     "panel open (Cancel still puts the old values back)"))
        self.apply_button.clicked.connect(self.apply)
        lay.addWidget(self.apply_button)
        self.original = self._values()
        self.refresh()

    # ---------------------------------------------------------- materials
    def _browse_materials(self):
        path, _f = QtGui.QFileDialog.getOpenFileName(self.form, tr("Your materials file"),
                                                     self.materials_file.text(), "Materials (*.json *.toml)")
        if path:
            self.materials_file.setText(path)
            self.reload_materials()

    def reload_materials(self):
        """List the library with the file now named (its problem shown, if any)."""
        from ..core.errors import StackMoldError as _E
        from ..core.materials import MaterialLibrary
        lib, problem = MaterialLibrary(), ""
        path = self.materials_file.text().strip()
        if path:
            try:
                lib.load_file(path)
            except (_E, OSError) as exc:
                problem = tr("Your materials file could not be read") + f": {exc}"
        self.library = lib
        for c in self.material_boxes + [self.brush_material]:
            current = c.currentText()
            c.clear()
            c.addItems(lib.names())
            if current and c.findText(current) < 0:
                c.addItem(current)
            c.setCurrentIndex(max(c.findText(current), 0))
            W.color_materials(c, lib)
        W.set_note(self.materials_note, problem)
        self.materials_note.setVisible(bool(problem))

    # ---------------------------------------------------------- brushes
    def _describe_brush(self, part, face):
        m, d, mode = self.brush.get((part.Name, face), (self.brush_material.currentText(),
                                                        W.value_of(self.brush_depth), self.brush_mode.currentText()))
        how = f"{d:g} mm" if mode == "depth" else tr("to the chord")
        return f"{part.Label} · {face}: {m}, {how}"

    def _brushes_changed(self):
        rows = set(self.brush_list.rows)
        for key in rows - set(self.brush):
            self.brush[key] = (self.brush_material.currentText(), W.value_of(self.brush_depth),
                               self.brush_mode.currentText())
        for key in set(self.brush) - rows:
            del self.brush[key]
        self.brush_list.refresh_texts()

    def _show_selected_brush(self):
        sel = self.brush_list.selected()
        if not sel:
            return
        m, d, mode = self.brush[self.brush_list.rows[sel[0]]]
        self.brush_material.setCurrentIndex(max(self.brush_material.findText(m), 0))
        W.set_value(self.brush_depth, d)
        self.brush_mode.setCurrentIndex(max(self.brush_mode.findText(mode), 0))

    def _edit_selected_brushes(self, *_args):
        for i in self.brush_list.selected():
            self.brush[self.brush_list.rows[i]] = (self.brush_material.currentText(), W.value_of(self.brush_depth),
                                                   self.brush_mode.currentText())
        self.brush_list.refresh_texts()

    def stop_picking(self):
        self.brush_list.stop()
        self.insert_list.stop()

    # ---------------------------------------------------------- values
    def _values(self):
        p = self.planner
        out = {name: getattr(p, name).Value for name in self.lengths}
        out.update(Materials=list(p.Materials), CastDirection=FreeCAD.Vector(p.CastDirection),
                   TimeLimit=float(p.TimeLimit), ShowPreview=bool(p.ShowPreview),
                   MaterialsFile=str(p.MaterialsFile or ""), Brushes=_mold_rows(p), Inserts=[(o.Name, s) for o, s in po.flat_subs(p.HighFidelityFaces)])
        return out

    def refresh(self):
        """Show the planner's status and deviation as they are now."""
        p = self.planner
        W.set_note(self.status, p.Status or tr("Not planned yet: press Apply or OK to plan."))
        if p.SheetCount and p.MaxDeviation.Value > 0:
            at = p.DeviationAt
            W.set_note(self.deviation, tr("Largest deviation") + f" {p.MaxDeviation.Value:.2f} mm "
                       + tr("at") + f" ({at.x:.1f}, {at.y:.1f}, {at.z:.1f}), "
                       + tr("mean") + f" {p.MeanDeviation.Value:.2f} mm")
        else:
            W.set_note(self.deviation, tr("Deviation: not measured yet"))

    def _form_values(self):
        out = {name: W.value_of(box) for name, box in self.lengths.items()}
        out.update(Materials=[c.currentText() for c in self.material_boxes],
                   CastDirection=W.vector_value(self.direction),
                   TimeLimit=self.time_limit.value(), ShowPreview=self.show_preview.isChecked(),
                   MaterialsFile=self.materials_file.text().strip(), Brushes=[key + tuple(self.brush[key]) for key in self.brush_list.rows],
                   Inserts=list(self.insert_list.rows))
        return out

    def _commit(self, values, title="Edit mold"):
        """Apply `values` as one undo step, through Gui.doCommand so that the
        Python console shows the line a macro replays."""
        doc = self.planner.Document
        Gui.addModule("StackMold.gui.taskpanels")
        line = f"StackMold.gui.taskpanels.edit_mold({_ref(self.planner)}, {plain(values)!r})"
        _last.clear()
        doc.openTransaction(title)
        err = None
        try:
            Gui.doCommand(line)
        except Exception as exc:     # FreeCAD mostly prints instead of raising
            err = exc
        err = _last.get("error", err)
        if isinstance(err, StackMoldError):
            doc.abortTransaction()
            raise err
        doc.commitTransaction()
        if err is not None:
            raise err

    def _try_commit(self, values, title="Edit mold"):
        try:
            self._commit(values, title)
        except StackMoldError as exc:
            W.set_note(self.status, str(exc))
            return False
        return True

    def apply(self):
        """Apply and recompute, keeping the panel open."""
        if self._try_commit(self._form_values()):
            self.refresh()

    def accept(self):
        if not self._try_commit(self._form_values()):
            return False       # the panel stays open with the reason
        self.stop_picking()
        Gui.ActiveDocument.resetEdit()
        return True

    def reject(self):
        self.stop_picking()
        if self._values() != self.original:
            self._try_commit(self.original, "Cancel mold edit")
        Gui.ActiveDocument.resetEdit()
        return True


def edit_component(fx, values):
    """Set a fixture's ComponentId, Kind, sizes (Width, Depth, Height,
    Diameter: 0 = the kind's standard), Clearance, Point (x, y, z) and
    Normal (x, y, z) from plain values and recompute; only what changed is
    set. The fixture panel runs it through Gui.doCommand (one undo step)."""
    _last.clear()
    try:
        if "ComponentId" in values and fx.ComponentId != values["ComponentId"]:
            fx.ComponentId = values["ComponentId"]
            fx.Label = values["ComponentId"]
        if "Kind" in values and str(fx.Kind) != values["Kind"]:
            fx.Kind = values["Kind"]
        for prop in [p for p, _k in children.FIXTURE_DIMENSIONS] + ["Clearance"]:
            if prop in values and abs(getattr(fx, prop).Value - float(values[prop])) > 1e-12:
                setattr(fx, prop, float(values[prop]))
        p = FreeCAD.Vector(*values.get("Point", fx.Point))
        n = FreeCAD.Vector(*values.get("Normal", fx.Normal))
        if (p - fx.Point).Length > 1e-12:
            fx.Point = p
        if n.Length > 0 and (n - fx.Normal).Length > 1e-12:
            fx.Normal = n
        fx.Document.recompute()
    except BaseException as exc:
        _last["error"] = exc
        raise
    return fx


def _shape(kind):
    return children.component_shape(kind) or "box"


def _standard(kind):
    """{property: mm} of a kind's standard size ({} for box and cylinder, which have none)."""
    from ..core import components
    spec = components.KINDS.get(kind, {})
    out = {}
    for prop, key in children.FIXTURE_DIMENSIONS:
        if prop in _dims_for(kind) and key in spec:
            out[prop] = float(spec[key])
    return out


def _dims_for(kind):
    return ("Diameter", "Height") if _shape(kind) == "cylinder" else ("Width", "Depth", "Height")


def describe_size(kind, dims):
    """'Ø 5 x 8.6 mm' or '6 x 6 x 5 mm' (width x depth x height)."""
    if not dims:
        return ""
    if _shape(kind) == "cylinder":
        return f"Ø {dims.get('Diameter', 0):g} x {dims.get('Height', 0):g} mm"
    return " x ".join(f"{dims.get(p, 0):g}" for p in ("Width", "Depth", "Height")) + " mm"


class FixtureTaskPanel:
    def __init__(self, fixture):
        self.fixture = fixture
        self.planner = getattr(fixture, "Planner", None)
        self.form = QtGui.QWidget()
        self.form.setWindowTitle(tr("Component") + f": {fixture.Label}")
        lay = QtGui.QVBoxLayout(self.form)

        comp, cl = W.group(tr("Component"))
        self.cid = QtGui.QLineEdit(fixture.ComponentId)
        self.cid.setMinimumWidth(W.FIELD_MIN_WIDTH)
        cl.addRow(tr("Id"), self.cid)
        self.kind = W.combo(list(fixture.getEnumerationsOfProperty("Kind")), str(fixture.Kind))
        cl.addRow(tr("Kind"), self.kind)
        lay.addWidget(comp)

        size, sl = W.group(tr("Size"))
        self.standard = QtGui.QCheckBox(tr("Standard size"))
        self.standard.setToolTip(tr("Use the kind's standard size from the component library"))
        sl.addRow(self.standard)
        self.standard_note = W.note()
        sl.addRow(self.standard_note)
        self.dims, self._dim_rows = {}, {}
        for prop, _key in children.FIXTURE_DIMENSIONS:
            row = QtGui.QWidget()
            rl = W.form(row)
            rl.setContentsMargins(0, 0, 0, 0)
            self.dims[prop] = W.length(getattr(fixture, prop).Value, tip=_tip(fixture, prop))
            rl.addRow(tr(prop), self.dims[prop])
            sl.addRow(row)
            self._dim_rows[prop] = row
        self.clearance = W.length(fixture.Clearance.Value, tip=_tip(fixture, "Clearance"))
        sl.addRow(tr("Clearance"), self.clearance)
        lay.addWidget(size)

        pos, pl = W.group(tr("Position"))
        self.pick = W.button(tr("Pick on the model"), tr("Click a face of the model: the component goes "
                                                        "there, its axis along the face's outward normal"),
                             checkable=True)
        pl.addRow(self.pick)
        self.point = W.add_vector(pl, tr("Point"), fixture.Point, unit="mm", tip=_tip(fixture, "Point"))
        self.normal = W.add_vector(pl, tr("Axis (outward)"), fixture.Normal, unit="", tip=_tip(fixture, "Normal"))
        lay.addWidget(pos)
        self.status = W.note()
        lay.addWidget(self.status)

        self.picker = FacePicker(self.planner, self._picked) if self.planner is not None else None
        self.pick.setEnabled(self.picker is not None)
        self.pick.toggled.connect(self._toggle_pick)
        given = {p: getattr(fixture, p).Value for p in _dims_for(str(fixture.Kind))}
        self._show_kind(str(fixture.Kind), use_standard=not any(v > 0 for v in given.values()))
        self.kind.currentIndexChanged.connect(lambda _i: self._show_kind(self.kind.currentText(), True))
        self.standard.toggled.connect(self._standard_toggled)

    def _show_kind(self, kind, use_standard):
        std = _standard(kind)
        for prop, row in self._dim_rows.items():
            row.setVisible(prop in _dims_for(kind))
        self.standard.setVisible(bool(std))
        self.standard.setChecked(bool(std) and use_standard)
        if std:
            W.set_note(self.standard_note, tr("Standard size of") + f" {kind}: {describe_size(kind, std)}")
        else:
            W.set_note(self.standard_note, tr("Give the size of the component") + ": "
                       + ", ".join(tr(p) for p in _dims_for(kind)))
        self._standard_toggled(self.standard.isChecked())

    def _standard_toggled(self, on):
        std = _standard(self.kind.currentText())
        for prop in _dims_for(self.kind.currentText()):
            box = self.dims[prop]
            if on and prop in std:
                W.set_value(box, std[prop])      # show the actual standard value
            box.setEnabled(not on)

    def _toggle_pick(self, on):
        if self.picker is None:
            return
        if on:
            self.picker.start()
        else:
            self.picker.stop()

    def _picked(self, part, face, point):
        W.set_vector(self.point, point)
        try:
            W.set_vector(self.normal, face_normal(part, face, point))
        except Exception:       # a mesh has no face surface: keep the axis
            pass
        W.set_note(self.status, tr("Picked") + f" {part.Label} · {face}")
        self.pick.setChecked(False)

    def dimensions(self):
        """{property: mm} to store: 0 everywhere for the standard size, else the fields of the kind."""
        kind = self.kind.currentText()
        use = () if _standard(kind) and self.standard.isChecked() else _dims_for(kind)
        return {prop: (W.value_of(box) if prop in use else 0.0) for prop, box in self.dims.items()}

    def accept(self):
        fx = self.fixture
        doc = fx.Document
        self.stop_picking()
        p, n = W.vector_value(self.point), W.vector_value(self.normal)
        values = dict(ComponentId=self.cid.text(), Kind=self.kind.currentText(), Clearance=W.value_of(self.clearance),
                      Point=(p.x, p.y, p.z), Normal=(n.x, n.y, n.z), **self.dimensions())
        Gui.addModule("StackMold.gui.taskpanels")
        _last.clear()
        doc.openTransaction("Edit component")
        try:
            Gui.doCommand(f"StackMold.gui.taskpanels.edit_component({_ref(fx)}, {values!r})")
        finally:
            doc.commitTransaction()
        if "error" in _last:
            W.set_note(self.status, str(_last["error"]))
            return False
        Gui.ActiveDocument.resetEdit()
        return True

    def stop_picking(self):
        if self.picker is not None:
            self.pick.setChecked(False)
            self.picker.stop()

    def reject(self):
        self.stop_picking()
        Gui.ActiveDocument.resetEdit()
        return True


def open_for_picking(planner, what="brushes"):
    """Open the planner's panel (or use it, when open) with face picking on
    for its brushes or its inserts: the mold cannot be clicked, the model's
    faces can. -> the panel."""
    vp = planner.ViewObject.Proxy
    panel = getattr(vp, "panel", None)
    if panel is None or not Gui.Control.activeDialog():
        if Gui.Control.activeDialog():
            raise StackMoldError("another task panel is open", "close it (OK or Cancel), then pick the faces")
        Gui.ActiveDocument.setEdit(planner.Name)
        panel = vp.panel
    faces = panel.brush_list if what == "brushes" else panel.insert_list
    faces.add.setChecked(True)
    return panel
