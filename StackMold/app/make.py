"""Scripting API: make a mold, edit its inputs, add components, export.

    planner = make_mold(doc, [(doc.Body, "resin_black"), (doc.Pad, "silicone_blue")], SheetThickness=3)
    doc.recompute()
    add_component(planner, "led5", (0, 0, 20), (0, 0, 1))
    export(planner, "/tmp/my-mold")
"""

import FreeCAD

from ..core import pipeline
from ..core.errors import InputError, ParameterError, StackMoldError
from . import planner_object as po
from . import children


def _check_material(name):
    from ..core.materials import DEFAULT
    if not isinstance(name, str) or not name:
        raise InputError(f"material {name!r} is not a name", "use one of: " + ", ".join(DEFAULT.names()))


def make_mold(doc, parts, **params):
    """A new planner over `parts` = [(document object, material name), ...].
    Keyword parameters are planner property names (SheetThickness=2,
    CastDirection=(0, 1, 0), Kerf=0.15, ...). Recompute the document to plan."""
    parts = list(parts)
    for entry in parts:
        if not (isinstance(entry, (tuple, list)) and len(entry) == 2):
            raise TypeError("parts must be (document object, material name) pairs")
        _check_material(entry[1])
    unknown = sorted(set(params) - set(po.PROPERTY_NAMES))
    if unknown:
        raise TypeError(f"unknown mold parameter(s) {unknown}; the parameters are: " + ", ".join(po.PROPERTY_NAMES))
    planner = po.make_planner(doc)
    planner.Parts = [o for o, _m in parts]
    planner.Materials = [m for _o, m in parts]
    for name, value in params.items():
        set_parameter(planner, name, value)
    children.ensure_groups(planner)
    return planner


def set_parameter(planner, name, value):
    """Set one planner property from a plain Python value."""
    ptype = planner.getTypeIdOfProperty(name)
    if ptype == "App::PropertyVector" and not isinstance(value, FreeCAD.Vector):
        value = FreeCAD.Vector(*value)
    elif ptype == "App::PropertyLength" and isinstance(value, (int, float)):
        if value < 0:
            raise ParameterError(f"{name} = {value} mm is negative", f"give {name} a length of 0 or more")
        value = float(value)
    setattr(planner, name, value)


def assign_material(planner, obj, material):
    """Give a source part (added to the mold if it is not yet in it) a material."""
    _check_material(material)
    parts, mats = list(planner.Parts), list(planner.Materials)
    mats += [""] * (len(parts) - len(mats))
    names = [o.Name for o in parts]
    if obj.Name in names:
        mats[names.index(obj.Name)] = material
    else:
        parts.append(obj)
        mats.append(material)
    planner.Parts = parts
    planner.Materials = mats[:len(parts)]


def brush(planner, obj, faces, material, depth=2.0, mode="depth"):
    """Paint `material` onto faces ('Face3', ...) of one of the mold's parts,
    `depth` mm into it ('depth' mode) or up to the chord ('chord' mode).
    Brushing a face again replaces its earlier brush."""
    _check_material(material)
    if mode not in ("depth", "chord"):
        raise ParameterError(f"brush mode '{mode}' is unknown", "use 'depth' or 'chord'")
    if depth <= 0:
        raise ParameterError(f"brush depth {depth} mm is not positive", "give a depth like 2 (mm)")
    if obj.Name not in [o.Name for o in planner.Parts]:
        raise InputError(f"'{obj.Label}' is not a part of this mold", "assign it a material first")
    faces = [faces] if isinstance(faces, str) else list(faces)
    for f in faces:
        from .convert import face_index
        face_index(f)
    rows = [r for r in po.brush_rows(planner) if not (r[0][0].Name == obj.Name and r[0][1] in faces)]
    rows += [((obj, f), material, float(depth), mode) for f in faces]
    _set_brushes(planner, rows)


def clear_brushes(planner, obj=None):
    """Remove the brushes of one part, or all of them."""
    rows = [r for r in po.brush_rows(planner) if obj is not None and r[0][0].Name != obj.Name]
    _set_brushes(planner, rows)


def _set_brushes(planner, rows):
    # Stored grouped by object (the order FreeCAD reads a LinkSubList back in),
    # so the per-face lists stay aligned with the faces.
    rows = sorted(rows, key=lambda r: [o.Name for o in planner.Parts].index(r[0][0].Name))
    planner.BrushFaces = [(o, sub) for (o, sub), _m, _d, _md in rows]
    planner.BrushMaterials = [r[1] for r in rows]
    planner.BrushDepths = [r[2] for r in rows]
    planner.BrushModes = [r[3] for r in rows]
    planner.BrushKeys = [f"{o.Name}.{sub}" for (o, sub), _m, _d, _md in rows]


def mark_high_fidelity(planner, obj, faces, on=True):
    faces = [faces] if isinstance(faces, str) else list(faces)
    cur = [(o, s) for o, s in po.flat_subs(planner.HighFidelityFaces)
           if not (o.Name == obj.Name and s in faces)]
    if on:
        cur += [(obj, f) for f in faces]
    planner.HighFidelityFaces = cur


def add_component(planner, kind, point, normal, **dims):
    """A fixture for an embedded component of `kind` (led5, switch6,
    button12, speaker28, box, cylinder) at `point` on the model's surface,
    its axis along `normal`. Dimensions: Width, Depth, Height, Diameter
    (0 = the kind's standard size), Clearance, and Id for its name."""
    if not po.is_planner(planner):
        raise TypeError("add_component needs a mold (the object make_mold returned)")
    cid = dims.pop("Id", None) or dims.pop("id", None)
    return children.make_fixture(planner, kind, tuple(point), tuple(normal), component_id=cid, **dims)


def new_mold(doc, parts, **params):
    """make_mold and its first recompute as one undo step. If the mold cannot
    be planned (an open shell, an unknown material...) nothing is left: no
    mold, no groups, no undo step; the error names the cause and the fix."""
    own = not doc.HasPendingTransaction
    before = {o.Name for o in doc.Objects}
    if own:
        doc.openTransaction("New mold")
    try:
        planner = make_mold(doc, parts, **params)
        doc.recompute()
        ok, why = po.is_up_to_date(planner)
        if not ok:
            status = planner.Status
            raise StackMoldError("no mold made: " + (status.split(": ", 1)[1] if ": " in status else status))
    except BaseException:
        if own:
            doc.abortTransaction()
        for name in [o.Name for o in reversed(doc.Objects) if o.Name not in before]:
            if doc.getObject(name) is not None:      # without undo, abort removes nothing
                doc.removeObject(name)
        raise
    if own:
        doc.commitTransaction()
    return planner


def edit(planner, undo="Edit mold", **params):
    """Set mold parameters and recompute as one undo step (named `undo`):
    undo brings back the parameters and the parts together."""
    doc = planner.Document
    own = not doc.HasPendingTransaction
    if own:
        doc.openTransaction(undo)
    try:
        for name, value in params.items():
            if name not in po.PROPERTY_NAMES + ("MaxSheets", "ShowPreview"):
                raise TypeError(f"unknown mold parameter {name!r}; the parameters are: " + ", ".join(po.PROPERTY_NAMES))
            set_parameter(planner, name, value)
        doc.recompute()
    finally:
        if own:
            doc.commitTransaction()
    return planner


def ensure_result(planner):
    """The planner's in-memory result for the parts in the document. Refused
    when the mold is not up to date (its last recompute failed, or its
    inputs changed since); after opening a file or an undo the result is
    planned again in memory, without touching the document."""
    ok, why = po.is_up_to_date(planner)
    if not ok:
        raise StackMoldError(f"the mold '{planner.Label}' is not up to date: {why}",
                             "fix what its Status says and recompute it, then export")
    res = planner.Proxy.result(planner)
    if res is None or getattr(res, "key", planner.InputsDigest) != planner.InputsDigest:
        inputs = po.gather_inputs(planner)
        key = po.inputs_key(planner, inputs)
        if planner.InputsDigest and key != planner.InputsDigest:
            raise StackMoldError(f"the parts of the mold '{planner.Label}' were built from other inputs",
                                 "recompute the mold, then export")
        res = po.compute(inputs, planner.Proxy._cache, preview=False)
        res.key = key
    check_parts(planner, res)
    return res


def check_parts(planner, res):
    """Every part of the plan has its child in the document and no other
    part is there: an export never leaves one out."""
    have = {}
    for o in children.parts_of(planner):
        have.setdefault(o.PartId, o)
    want = {e.part.id for e in res.parts.values() if e.part.kind != "fixture"}
    missing = sorted(want - set(have))
    extra = sorted(set(have) - want)
    empty = sorted(pid for pid, o in have.items() if o.Shape.isNull())
    if missing or extra or empty:
        what = "; ".join(x for x in (
            f"missing from the document: {', '.join(missing[:8])}" if missing else "",
            f"not in the plan: {', '.join(extra[:8])}" if extra else "",
            f"without a shape: {', '.join(empty[:8])}" if empty else "") if x)
        raise StackMoldError(f"the parts of the mold '{planner.Label}' do not match its plan ({what})",
                             "recompute the mold (it rebuilds deleted parts), then export")


def export(planner, folder, progress=None):
    """Write the same files as `stackmold build` (laser SVG/DXF, STL, STEP,
    manual, report) into `folder`, a new folder or one StackMold wrote
    before (core/outdir.py); returns the core's build result. Refused when
    the mold is not up to date or its parts do not match its plan."""
    res = ensure_result(planner)
    inputs = [planner.Document.FileName] if planner.Document.FileName else []
    from ..core.fabrication import outputs
    own = progress is None
    progress = progress or po.FreeCADProgress()
    from ..core.progress import Cancelled
    try:
        out = outputs.write_outputs(res.mold, with_orientation(planner, res.plan), res.options.checked(), folder,
                                     progress, inputs=inputs)
    except Cancelled:
        raise StackMoldError("the export was cancelled: no file was written or replaced", "export again") from None
    finally:
        if own:
            progress.finish()      # the progress display with Cancel closes with the export
    planner.ExportFolder = out.out_dir
    return out


def export_step(planner, path, overwrite=False):
    """One STEP file of the mold's parts as they are in the document. An
    existing file is replaced only with overwrite=True."""
    import os
    import Import
    from ..core import outdir
    ensure_result(planner)
    path = outdir.check_file(path, overwrite=overwrite, what="STEP file", is_ours=lambda p: False)
    objs = _mold_objects(planner)
    # Import.export picks the format by the extension: keep it on the temp name.
    tmp = os.path.join(os.path.dirname(path), "." + os.path.basename(path) + ".tmp.step")
    try:
        Import.export(objs, tmp)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path


def export_stl(planner, folder):
    """One STL per mold part (named by its label) into `folder`, a new
    folder or one StackMold wrote before (core/outdir.py)."""
    import os
    import Mesh
    import MeshPart
    from ..core import outdir
    ensure_result(planner)
    with outdir.OwnedFolder(folder) as out:
        names = []
        for o in _mold_objects(planner):
            mesh = MeshPart.meshFromShape(Shape=o.Shape, LinearDeflection=0.05, AngularDeflection=0.35)
            name = f"{o.Label}.stl"
            Mesh.Mesh(mesh).write(os.path.join(out.staging, name))
            names.append(name)
        out.commit(names)
    return [os.path.join(out.path, n) for n in names]


def _mold_objects(planner):
    # The preview is not a part to make: it stays out of the mold's files.
    objs = [o for o in planner.InList if children.is_mold_child(o) and not children.is_preview(o)
            and not o.Shape.isNull()]
    return sorted(objs, key=lambda o: o.Label)


def add_example_parts(doc, name):
    """The parts of a built-in example (core.examples) as Part features, each
    with its material in a 'StackMoldMaterial' property; -> [(object, material)]."""
    from ..core import examples
    from ..core.occ import shapes
    from .convert import from_brep
    ex = examples.get(name)
    out = []
    for i, spec in enumerate(ex.parts):
        src = spec.source
        text = src.text if isinstance(src, pipeline.BrepText) else shapes.to_brep_text(src)
        obj = doc.addObject("Part::Feature", (spec.name or f"part{i}").replace(" ", "_"))
        obj.Label = spec.name or obj.Name
        obj.Shape = from_brep(text)
        obj.addProperty("App::PropertyString", "StackMoldMaterial", "StackMold", "Material of this part in a mold")
        obj.StackMoldMaterial = spec.material
        out.append((obj, spec.material))
    return out


def make_example_mold(doc, name, **params):
    """A mold over a built-in example's parts, with the example's thickness
    unless `params` says otherwise. Components of the example become fixtures."""
    from ..core import examples
    ex = examples.get(name)
    parts = add_example_parts(doc, name)
    if ex.options is not None:
        params.setdefault("SheetThickness", ex.options.sheet_thickness)
    planner = make_mold(doc, parts, **params)
    for c in ex.components:
        add_component(planner, c.kind, c.point, c.normal, Id=c.id, **dict(c.dims))
    return planner


# What the cast-direction advisor chose for a mold (the Find cast direction
# panel), kept on the planner so that an export says it, as --direction auto
# does for the CLI (plan.summary["orientation"]).
ORIENTATION_PROPERTY = "OrientationChoice"


def note_orientation(planner, record):
    """Keep the advisor's choice {"chosen": direction, "thickness": mm,
    "casts", "cures", "candidates", ...} on the planner (hidden, JSON)."""
    import json
    if ORIENTATION_PROPERTY not in planner.PropertiesList:
        # hidden output that does not touch the mold: the choice is a note, not an input
        planner.addProperty("App::PropertyString", ORIENTATION_PROPERTY, "Mold",
                            "What Find cast direction chose, and how it compared (JSON)", 4 | 8 | 16)
    setattr(planner, ORIENTATION_PROPERTY, json.dumps(record, sort_keys=True) if record else "")


def orientation_of(planner):
    """The advisor's choice kept on the planner while the mold still casts
    along it with its thickness (a later edit of either makes it stale), else None."""
    import json
    text = getattr(planner, ORIENTATION_PROPERTY, "") if ORIENTATION_PROPERTY in planner.PropertiesList else ""
    try:
        rec = json.loads(text) if text else None
    except ValueError:
        return None
    if not isinstance(rec, dict) or "chosen" not in rec:
        return None
    d = planner.CastDirection
    n = max(1e-12, (d.x * d.x + d.y * d.y + d.z * d.z) ** 0.5)
    c = [float(x) for x in rec["chosen"]]
    m = max(1e-12, sum(x * x for x in c) ** 0.5)
    same = max(abs(a / n - b / m) for a, b in zip((d.x, d.y, d.z), c)) < 1e-5
    if not same or abs(float(rec.get("thickness", -1.0)) - planner.SheetThickness.Value) > 1e-9:
        return None
    return rec


def with_orientation(planner, plan):
    """The plan, with summary["orientation"] when the advisor chose the
    mold's cast direction (what the report and manual say)."""
    rec = orientation_of(planner)
    if rec is None or (plan.summary or {}).get("orientation"):
        return plan
    from dataclasses import replace
    summary = dict(plan.summary or {})
    o = {k: v for k, v in rec.items() if k != "thickness"}
    # the mold's own plan counts (the advisor may not have planned a row it bounded)
    o.update(casts=summary.get("casts", o.get("casts")), cures=summary.get("cures", o.get("cures")))
    summary["orientation"] = o
    return replace(plan, summary=summary)
