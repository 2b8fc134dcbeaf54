"""The Planner document object: one mold.

Its inputs are the source parts with their materials, face brushes,
high-fidelity faces, the fixtures that link to it, and the mold parameters
(one property per core Options field, in OPTION_PROPERTIES). Its execute()
calls the core once with all of them, keeps the result in memory, writes the
read-only outputs (counts, plan JSON, plan text, status) and brings its
children (sheets, props, brackets, box panels, inserts, fills) in line with
the result, plus the cast preview (the stair-stepped object per material,
beside the mold) and its deviation from the original. The children take their shapes from that result in their own
execute(), which FreeCAD runs after the planner because they link to it.

Adding and removing children, as FreeCAD 0.20.2 behaves (headless and GUI):
objects removed during a recompute are removed after it, but by name and
again on later recomputes, so a new object taking a removed one's name gets
deleted; and objects added during the planner's execute are touched right
after it (FreeCAD touches every dependent) but are not in that recompute's
list. So execute() creates the new children (shape set at once) and only
marks the surplus ones stale; a document observer then removes the stale
ones and recomputes the new ones when the recompute is over. Nothing is left
touched or stale, and nothing recomputes from onChanged().

A failed recompute raises, so FreeCAD marks the planner Invalid; the last
good children stay and `Outdated` says they no longer match the inputs.
`InputsDigest` and `PartIds` record what the children were built from, so
that after an undo or redo the observer can tell a consistent mold (nothing
to recompute) from one that needs a recompute. A recompute outside any
transaction is made one named undo step ("Recompute mold").
"""

import time
from dataclasses import dataclass, field

import FreeCAD

from ..core import pipeline, planfile, describe
from ..core.errors import StackMoldError, InputError, ParameterError
from ..core.progress import Progress, Cancelled
from . import convert

TYPE = "StackMold::Planner"
PARAM_PATH = "User parameter:BaseApp/Preferences/Mod/StackMold"

_D = pipeline.Options()

# The one table from planner properties to core Options fields:
# (property, FreeCAD type, group, Options field, default, tooltip).
# BedWidth/BedHeight are the two halves of Options.bed.
OPTION_PROPERTIES = (
    ("SheetThickness", "App::PropertyLength", "Mold", "sheet_thickness", _D.sheet_thickness,
     "Thickness of the sheet stock: the model is cut into layers of this thickness, one sheet each"),
    ("CastDirection", "App::PropertyVector", "Mold", "direction", _D.direction,
     "Direction the material is poured in, in the document frame; it becomes the mold's up"),
    ("LayerOffset", "App::PropertyLength", "Mold", "layer_offset", _D.layer_offset,
     "Shifts the layer grid by this much (less than the sheet thickness)"),
    ("Margin", "App::PropertyLength", "Mold", "margin", _D.margin,
     "Width of sheet wall kept around the model's footprint"),
    ("Scale", "App::PropertyFloat", "Input", "scale", _D.scale,
     "Scale applied to meshes, which carry no units (e.g. 1000 for metres)"),
    ("Repair", "App::PropertyBool", "Input", "repair", _D.repair,
     "Close small holes and fix the winding of meshes, reporting what changed"),
    ("ChordalTolerance", "App::PropertyLength", "Input", "chordal_tolerance", _D.chordal_tolerance,
     "How closely the planning polygons follow curved section edges"),
    ("MinFeature", "App::PropertyLength", "Input", "min_feature", _D.min_feature,
     "Parts narrower than this cannot be cut or filled: sections are regularised at it, the change reported"),
    # castability thresholds of mold-model/2 (castability.md)
    ("MinBatch", "App::PropertyFloat", "Castability", "min_batch_ml", _D.min_batch_ml,
     "Smallest batch (ml) worth mixing; smaller casts are reported"),
    ("MinInlet", "App::PropertyLength", "Castability", "min_inlet", _D.min_inlet,
     "Every pour opening holds a disc this wide, or the plan cuts a sprue"),
    ("VentSpacing", "App::PropertyLength", "Castability", "vent_spacing", _D.vent_spacing,
     "No covered ceiling point is farther than half this from a vent"),
    ("SheetDensity", "App::PropertyFloat", "Castability", "sheet_density", _D.sheet_density,
     "Density of the sheet stock (g/ml): island pieces lighter than the liquid float"),
    ("StockTolerance", "App::PropertyFloat", "Castability", "stock_tolerance", _D.stock_tolerance,
     "Thickness tolerance of the stock, as a fraction"),
    ("PrintClearance", "App::PropertyLength", "Castability", "print_clearance", _D.print_clearance,
     "Clearance per side for printed parts in the sheets"),
    ("PropFit", "App::PropertyLength", "Castability", "prop_fit", _D.prop_fit,
     "Clearance per side for props in their compartments"),
    ("TimeLimit", "App::PropertyFloat", "Planning", "time_limit", _D.time_limit,
     "Seconds the planner may search for fewer casts; the best plan found so far is kept"),
    ("Seed", "App::PropertyInteger", "Planning", "seed", _D.seed,
     "Tie-break seed of the planner: the same seed gives the same plan"),
    ("AllowManySheets", "App::PropertyBool", "Mold", "force", _D.force,
     "Accept more than 2000 sheets (otherwise such a thickness is refused as a likely typo)"),
    ("Kerf", "App::PropertyLength", "Laser", "kerf", _D.kerf,
     "Width the laser burns away; outlines are compensated by half of it (0 = off)"),
    ("BedWidth", "App::PropertyLength", "Laser", "bed[0]", _D.bed[0],
     "Width of the laser bed (the stock sheet size)"),
    ("BedHeight", "App::PropertyLength", "Laser", "bed[1]", _D.bed[1],
     "Height of the laser bed (the stock sheet size)"),
    ("PartSpacing", "App::PropertyLength", "Laser", "part_spacing", _D.part_spacing,
     "Gap between parts nested on one stock sheet"),
    ("LaserPreset", "App::PropertyString", "Laser", "laser_preset", _D.laser_preset,
     "Colour convention of the SVG files (default, lightburn, epilog, glowforge)"),
    ("GridSpacing", "App::PropertyLength", "Sheets", "grid_spacing", _D.grid_spacing,
     "Spacing of the break-away grid on the sheets"),
    ("GridMode", "App::PropertyEnumeration", "Sheets", "grid_mode", ("engrave", "perforate", "off"),
     "Break-away grid: engraved lines, perforated lines, or none"),
    ("VentDiameter", "App::PropertyLength", "Sheets", "vent_diameter", _D.vent_diameter,
     "Diameter of the air vents cut over covered compartments"),
    ("BracketWidth", "App::PropertyLength", "Box", "bracket_width", _D.bracket_width,
     "Width of the clamps that squeeze the stack"),
    ("Clearance", "App::PropertyLength", "Box", "clearance", _D.clearance,
     "Play between the sheets and the alignment box walls"),
    ("Spillage", "App::PropertyFloat", "Casting", "spillage", _D.spillage,
     "Extra material to mix for each cast, as a fraction (0.15 = 15 %)"),
    ("DissolvableMaterial", "App::PropertyString", "Casting", "dissolvable", _D.dissolvable,
     "Material cast into trapped regions that cannot be cut from a sheet (melted out after demolding)"),
    ("MaterialsFile", "App::PropertyFile", "Casting", "materials_file", "",
     "Your own materials (JSON or TOML), added to the built-in library"),
)

# Inputs that are not Options fields.
INPUT_PROPERTIES = (
    ("Parts", "App::PropertyLinkList", "Input", "Source parts; a later part overrides earlier ones where they overlap"),
    ("Materials", "App::PropertyStringList", "Input", "Material of each source part, in the order of Parts"),
    ("BrushFaces", "App::PropertyLinkSubList", "Brush", "Faces painted with another material"),
    ("BrushMaterials", "App::PropertyStringList", "Brush", "Material of each brushed face"),
    ("BrushDepths", "App::PropertyFloatList", "Brush", "Depth (mm) the brushed material reaches into the part, per face"),
    ("BrushModes", "App::PropertyStringList", "Brush", "'depth' or 'chord', per brushed face"),
    ("BrushKeys", "App::PropertyStringList", "Brush", "'Object.FaceN' each brush row is for (keeps rows and faces matched)"),
    ("HighFidelityFaces", "App::PropertyLinkSubList", "Inserts", "Faces reproduced by a printed insert instead of the stair-stepped sheets"),
)

_OUT = 1 | 8   # read-only in the editor, and changing it does not touch the object
OUTPUT_PROPERTIES = (
    ("SheetCount", "App::PropertyInteger", "Number of sheets (layers)"),
    ("CastCount", "App::PropertyInteger", "Number of casts in the plan"),
    ("CureCount", "App::PropertyInteger", "Number of cures in the plan"),
    ("PropCount", "App::PropertyInteger", "Number of props to cut"),
    ("LowerBound", "App::PropertyInteger", "No plan can have fewer casts than this"),
    ("Optimal", "App::PropertyBool", "The planner proved the cast count minimal"),
    ("PlanningTime", "App::PropertyFloat", "Seconds the plan search took"),
    ("RecomputeTime", "App::PropertyFloat", "Seconds the whole last recompute took"),
    ("PlanJson", "App::PropertyString", "The plan as stackmold-plan/1 JSON"),
    ("PlanText", "App::PropertyString", "The plan as numbered instructions"),
    ("Status", "App::PropertyString", "Outcome of the last recompute, or why it failed and what to do"),
    ("Warnings", "App::PropertyStringList", "Warnings from slicing (thin slivers, split layers...)"),
    ("MoldPlacement", "App::PropertyPlacement", "Where the mold frame (cast direction up) sits in the document"),
    ("ExportFolder", "App::PropertyString", "Folder of the last export"),
    ("Outdated", "App::PropertyBool",
     "The parts shown are the last good mold, not the current inputs: the last recompute failed (see Status)"),
    ("MaxDeviation", "App::PropertyLength",
     "Largest distance between the original surface and the stair-stepped cast"),
    ("MeanDeviation", "App::PropertyLength", "Mean distance between the original surface and the cast"),
    ("DeviationAt", "App::PropertyVector", "Where the largest deviation is, in the document frame"),
)

OPTION_FOR = {p[0]: p[3] for p in OPTION_PROPERTIES}
# Sheets a document may hold before a recompute is refused: each layer makes
# a sheet and its props as document objects, far slower than files.
MAX_SHEETS = 300
PROPERTY_NAMES = tuple(p[0] for p in OPTION_PROPERTIES) + tuple(p[0] for p in INPUT_PROPERTIES)


def is_planner(obj):
    return obj is not None and getattr(getattr(obj, "Proxy", None), "Type", None) == TYPE


def _add(obj, name, ptype, group, tip, attr=0):
    if name not in obj.PropertiesList:
        obj.addProperty(ptype, name, group, tip, attr)
        return True
    return False


def _ensure_properties(obj):
    """Add whatever properties this object lacks, so files saved by an older
    version open with the new ones at their defaults."""
    prefs = FreeCAD.ParamGet(PARAM_PATH)
    for name, ptype, group, _field, default, tip in OPTION_PROPERTIES:
        if _add(obj, name, ptype, group, tip):
            if ptype == "App::PropertyEnumeration":
                setattr(obj, name, list(default))
                setattr(obj, name, default[0])
            elif ptype == "App::PropertyVector":
                setattr(obj, name, FreeCAD.Vector(*default))
            elif default is not None:
                setattr(obj, name, _preference(prefs, name, default))
    for name, ptype, group, tip in INPUT_PROPERTIES:
        if _add(obj, name, ptype, group, tip) and name == "BrushKeys":
            obj.setEditorMode(name, 2)
    for name, ptype, tip in OUTPUT_PROPERTIES:
        if _add(obj, name, ptype, "Result", tip, _OUT):
            obj.setEditorMode(name, 1)
    if _add(obj, "ShowPreview", "App::PropertyBool", "Preview",
            "Show the cast object as it comes out of this mold, beside the source parts"):
        obj.ShowPreview = True
    if _add(obj, "MaxSheets", "App::PropertyInteger", "Mold",
            "Most sheets a recompute may build in the document; above it the recompute is refused "
            "before slicing (raise it to allow more)"):
        obj.MaxSheets = MAX_SHEETS
    if _add(obj, "InputsDigest", "App::PropertyString", "Result",
            "Fingerprint of the inputs the parts were built from", _OUT):
        obj.setEditorMode("InputsDigest", 2)
    if _add(obj, "PartIds", "App::PropertyStringList", "Result",
            "Ids of the parts (fixtures aside) the last good recompute made", _OUT):
        obj.setEditorMode("PartIds", 2)
    if _add(obj, "PartNames", "App::PropertyStringList", "Input",
            "Names of the parts the Materials list was written for", _OUT):
        obj.setEditorMode("PartNames", 2)
        obj.PartNames = [o.Name for o in obj.Parts]


def _preference(prefs, name, default):
    """The user's default from the preferences page, else the core default."""
    if isinstance(default, bool):
        return default
    if isinstance(default, float):
        v = prefs.GetFloat(name, float("nan"))
        return default if v != v else v
    if isinstance(default, str):
        return prefs.GetString(name, default) or default
    return default


def options_of(obj):
    """The core Options from the planner's properties (the one mapping)."""
    kw = {}
    bed = [None, None]
    for name, ptype, _group, fieldname, _default, _tip in OPTION_PROPERTIES:
        v = getattr(obj, name)
        if ptype == "App::PropertyLength":
            v = float(v.Value) if hasattr(v, "Value") else float(v)
        elif ptype == "App::PropertyVector":
            v = (float(v.x), float(v.y), float(v.z))
        elif ptype == "App::PropertyFile":
            v = v or None
        elif ptype == "App::PropertyFloat":
            v = float(v)
        elif ptype == "App::PropertyBool":
            v = bool(v)
        elif ptype == "App::PropertyInteger":
            v = int(v)
        else:
            v = str(v)
        if fieldname.startswith("bed["):
            bed[int(fieldname[4])] = v
        else:
            kw[fieldname] = v
    kw["bed"] = tuple(bed)
    if kw["direction"] == (0.0, 0.0, 0.0):
        raise ParameterError("the cast direction is the zero vector",
                             "set CastDirection to the direction you pour in, e.g. (0, 0, 1)")
    return pipeline.Options(**kw)


# ---------------------------------------------------------------- inputs

def flat_subs(linksub):
    """[(obj, 'Face3'), ...] from a LinkSubList value, in stored order
    (FreeCAD groups consecutive subelements of one object)."""
    out = []
    for o, subs in linksub:
        if isinstance(subs, str):
            subs = (subs,)
        out.extend((o, s) for s in subs)
    return out


def fixtures_of(obj):
    from .children import is_fixture
    return sorted((o for o in obj.InList if is_fixture(o)), key=lambda o: o.ComponentId or o.Name)


@dataclass
class Inputs:
    specs: list
    brushes: list
    components: list
    options: pipeline.Options
    high_fidelity: list = field(default_factory=list)   # [(part index, [face indices])]


def gather_inputs(obj):
    parts = list(obj.Parts)
    mats = list(obj.Materials)
    if not parts:
        raise InputError("the mold has no source parts",
                         "select solids or meshes and use New mold, or add them to Parts")
    if len(mats) != len(parts):
        raise InputError(f"{len(parts)} parts but {len(mats)} materials",
                         "assign one material to each part (Assign material)")
    for o, m in zip(parts, mats):
        if not m:
            raise InputError(f"part '{o.Label}' has no material", "assign it one (Assign material)")
    options = options_of(obj)
    specs = [convert.part_spec(o, m) for o, m in zip(parts, mats)]
    index = {o.Name: i for i, o in enumerate(parts)}

    brushes = brushes_of(obj, index)

    comps = []
    for fx in fixtures_of(obj):
        comps.append(pipeline.ComponentSpec(
            id=fx.ComponentId or fx.Name, kind=str(fx.Kind),
            point=tuple(fx.Point), normal=tuple(fx.Normal),
            dims=_fixture_dims(fx), clearance=float(fx.Clearance.Value)))

    hf = {}
    for o, sub in flat_subs(obj.HighFidelityFaces):
        if o.Name in index:
            hf.setdefault(index[o.Name], set()).add(convert.face_index(sub))
    return Inputs(specs, brushes, comps, options, [(p, sorted(fs)) for p, fs in sorted(hf.items())])


def brush_rows(obj):
    """[((object, 'FaceN'), material, depth, mode)] of the planner's brushes.
    The rows are matched to the faces by BrushKeys, so a face dropped from
    BrushFaces (its part deleted) drops its own row and no other."""
    faces = flat_subs(obj.BrushFaces)
    rows = list(zip(obj.BrushMaterials, obj.BrushDepths, obj.BrushModes))
    keys = list(obj.BrushKeys)
    if len(keys) == len(rows):
        by_key = dict(zip(keys, rows))
        out = []
        for o, sub in faces:
            row = by_key.get(f"{o.Name}.{sub}")
            if row is None:
                raise InputError(f"brushed face {o.Label}.{sub} has no brush material",
                                 "brush it again (Brush material onto faces)")
            out.append(((o, sub),) + tuple(row))
        return out
    if len(rows) != len(faces):
        raise InputError("the brush lists are out of step (faces, materials, depths, modes)",
                         "brush the faces again, or clear BrushFaces and the brush lists")
    return [((o, sub),) + tuple(r) for (o, sub), r in zip(faces, rows)]


def brushes_of(obj, index):
    groups = {}
    for (o, sub), m, d, mode in brush_rows(obj):
        if o.Name not in index:
            raise InputError(f"brushed face {o.Label}.{sub} is not on one of the mold's parts",
                             "brush faces of the parts listed in Parts")
        groups.setdefault((index[o.Name], m, float(d), mode), []).append(convert.face_index(sub))
    return [pipeline.Brush(part=p, faces=sorted(set(fs)), material=m, depth=d, mode=mode)
            for (p, m, d, mode), fs in groups.items()]


def _fixture_dims(fx):
    from .children import fixture_dims
    return fixture_dims(fx)


# ---------------------------------------------------------------- result

@dataclass
class PreviewPart:
    """What a preview child shows: the cast object of one material."""
    id: str
    material: str
    color: str
    volume: float


@dataclass
class PartEntry:
    part: object        # fabrication MoldPart
    brep: str
    digest: str


@dataclass
class Result:
    layered: object
    plan: object
    mold: object
    options: object
    verified: object
    placement: object           # FreeCAD.Placement, mold frame -> document
    parts: dict                 # part id -> PartEntry (ordered as the core gave them)
    preview: dict = field(default_factory=dict)   # preview id -> PartEntry (cast object per material)
    deviation: object = None    # core.preview.Deviation, mold frame
    plan_seconds: float = 0.0
    timings: dict = field(default_factory=dict)   # seconds per stage of the last recompute
    notes: list = field(default_factory=list)     # what the user should know beyond warnings

    def entry(self, part_id):
        return self.parts.get(part_id)

    def fixture_entry(self, component_id):
        try:
            from ..core.fabrication.labels import fixture_id
            fid = fixture_id(component_id)
        except ImportError:
            fid = component_id
        for e in self.parts.values():
            p = e.part
            if p.kind == "fixture" and (p.id == fid or p.extra.get("component") == component_id):
                return e
        return None


_SLICING_FIELDS = ("sheet_thickness", "direction", "rotation", "layer_offset", "margin", "scale",
                   "repair", "eps_len", "eps_area", "chordal_tolerance", "min_feature", "materials_file")


class _Cache:
    """The stages' last results, so that a change that only affects the
    laser parts (kerf, bed...) does not slice and search again."""

    def __init__(self):
        self.layered_key = self.plan_key = None
        self.layered = self.plan = None
        self.plan_seconds = 0.0
        self.preview_key = self.deviation_key = None
        self.preview = self.deviation = None


def _key(*items):
    import json
    return convert.digest(json.dumps(items, sort_keys=True, default=repr))


class FreeCADProgress(Progress):
    """Core progress onto FreeCAD's progress indicator: the status-bar bar
    in the GUI, where Esc (confirmed) aborts; printed lines headless. The
    indicator raises when the user aborted: report() then returns False,
    and keeps returning False for every later stage (`cancelled`).
    Inside a recompute FreeCAD 0.20 nests that indicator in its own, where
    it does nothing: the GUI then sets `ui_factory`, whose object (stage,
    report -> False when the user cancelled, close) shows the progress
    with Cancel (gui/progress_dialog.py). `on_report` (a callable or None)
    runs at each report, e.g. for a test to cancel."""

    on_report = None       # class-wide hook: called with the progress at each report
    ui_factory = None      # class-wide: makes the GUI's progress display, or None headless

    def __init__(self, every=0.2):
        self.bar = None
        factory = FreeCADProgress.ui_factory
        try:
            self.ui = factory() if factory is not None else None
        except Exception:
            self.ui = None
        self.cancelled = False
        self.name, self.total, self.steps = "", 0, 0
        self.every = every
        self._last = 0.0

    def stage(self, name, total=None):
        self.close()
        self.name, self.total, self.steps = name, int(total or 0), 0
        if self.cancelled:
            return
        if self.ui is not None:
            self.ui.stage(name, total)
        try:
            self.bar = FreeCAD.Base.ProgressIndicator()
            self.bar.start(f"StackMold: {name}", self.total)
        except Exception:
            self.bar = None

    def cancel(self):
        self.cancelled = True

    def report(self, done, message=""):
        hook = FreeCADProgress.on_report
        if hook is not None:
            hook(self)
        if self.cancelled:
            return False
        if self.ui is not None and self.ui.report(done, message) is False:
            self.cancelled = True
            return False
        if self.bar is None:
            return True
        now = time.perf_counter()
        # A known total moves the bar one step per unit; an open-ended stage
        # (the plan search) only pulses it, a few times a second.
        want = min(int(done), self.total) if self.total else self.steps + (now - self._last >= self.every)
        try:
            while self.steps < want:
                self.steps += 1
                self._last = now
                self.bar.next(True)
        except RuntimeError:     # "abort progress indicator": the user pressed Esc and confirmed
            self.cancelled = True
            self.bar = None
            return False
        except Exception:
            pass
        return True

    def close(self):
        if self.bar is not None:
            try:
                self.bar.stop()
            except Exception:
                pass
            self.bar = None

    def finish(self):
        """The recompute is over: close the GUI's display too."""
        self.close()
        if self.ui is not None:
            try:
                self.ui.close()
            except Exception:
                pass


class RecomputeCancelled(StackMoldError):
    """The user stopped a recompute (Cancel in the GUI's progress dialog)."""


def compute(inputs, cache=None, progress=None, preview=True):
    """Run the core on the inputs; reuse the cache's slicing and plan when
    their inputs did not change. Result.timings holds seconds per stage.
    `preview`: also build the cast preview solids (the deviation is always
    measured)."""
    cache = cache or _Cache()
    progress = progress or FreeCADProgress()
    opts = inputs.options.checked()
    timings = {}
    clock = [time.perf_counter()]

    def lap(name):
        now = time.perf_counter()
        timings[name] = timings.get(name, 0.0) + now - clock[0]
        clock[0] = now

    try:
        lkey = _key([convert.spec_digest(s) for s in inputs.specs],
                    [vars(b) for b in inputs.brushes], [vars(c) for c in inputs.components],
                    {f: getattr(opts, f) for f in _SLICING_FIELDS})
        if lkey != cache.layered_key or cache.layered is None:
            models = pipeline.load_parts(inputs.specs, opts, progress)
            cache.layered = pipeline.make_instance(models, inputs.brushes, inputs.components, opts, progress)
            cache.layered_key, cache.plan_key = lkey, None
        layered = cache.layered
        lap("slice")
        pkey = _key(lkey, opts.time_limit, opts.seed, opts.min_inlet, opts.vent_spacing, opts.min_batch_ml,
                    opts.vent_diameter, opts.spillage)
        if pkey != cache.plan_key or cache.plan is None:
            t = time.perf_counter()
            plan = pipeline.plan(layered.instance, opts, progress)
            if getattr(progress, "cancelled", False):
                raise Cancelled()       # the best plan so far: never kept as the plan of these inputs
            cache.plan = plan
            cache.plan_seconds = time.perf_counter() - t
            cache.plan_key = pkey
        plan = cache.plan
        lap("plan")
        verified = pipeline.verify(plan)
        lap("verify")
        mold = pipeline.make_parts(plan, layered, opts, progress, high_fidelity=inputs.high_fidelity)
        notes = list(getattr(mold, "insert_notes", []))
        lap("parts")
        parts = {}
        progress.stage("shapes", total=len(mold.parts))
        for i, p in enumerate(mold.parts):      # the solids are built here, one per part
            text = mold.brep(p)
            parts[p.id] = PartEntry(p, text, convert.digest(text))
            if progress.report(i + 1, p.id) is False:
                raise Cancelled()
        lap("brep")
    except Cancelled:
        raise RecomputeCancelled("the recompute was cancelled", "recompute the mold to build it again") from None
    finally:
        if isinstance(progress, FreeCADProgress):
            progress.finish()
    placement = convert.mold_placement(layered.rotation, layered.translation)
    res = Result(layered, plan, mold, opts, verified, placement, parts, cache.plan_seconds)
    res.deviation, res.preview = _preview(layered, lkey, inputs.high_fidelity, cache, preview)
    lap("preview")
    res.timings = timings
    res.notes = notes
    return res


def _preview(layered, lkey, high_fidelity, cache, with_solids):
    """(deviation, {id: PartEntry}) of the layered instance, from the cache
    when the slicing did not change."""
    from ..core import preview as pv
    dkey = _key(lkey, high_fidelity)
    if cache.deviation_key != dkey or cache.deviation is None:
        cache.deviation = pv.deviation(layered, high_fidelity)
        cache.deviation_key = dkey
    if not with_solids:
        return cache.deviation, {}
    if cache.preview_key != lkey or cache.preview is None:
        from ..core.occ import preview_solids as ps
        dx = pv.beside_offset(layered)
        entries = {}
        for mat, color, shape in pv.cast_solids(layered):
            shape = ps.translated(shape, dx)
            text = ps.to_brep(shape)
            pid = f"preview:{mat}"
            entries[pid] = PartEntry(PreviewPart(pid, mat, color, ps.volume(shape)), text, convert.digest(text))
        cache.preview, cache.preview_key = entries, lkey
    return cache.deviation, cache.preview


# ---------------------------------------------------------------- proxy

class Planner:
    """Proxy of the planner object (App::FeaturePython)."""

    Type = TYPE

    def __init__(self, obj):
        obj.Proxy = self
        _ensure_properties(obj)
        self._runtime()

    def _runtime(self):
        self._cache = _Cache()
        self._result = None
        self._results = {}      # inputs key -> Result of the last few recomputes (undo, redo)

    # JSON-safe state: the result is recomputed, the shapes are in the file.
    def __getstate__(self):
        return {"type": TYPE, "version": 1}

    def __setstate__(self, state):
        self._runtime()
        return None

    dumps = __getstate__
    loads = __setstate__

    def onDocumentRestored(self, obj):
        _ensure_properties(obj)
        self._runtime()
        # Saved without the GUI: the GUI gives it its view provider now.
        from . import views
        views.attach(obj, "planner")

    def onChanged(self, obj, prop):
        # Never recompute here: FreeCAD touches the object and recomputes it.
        if prop == "Parts":
            _realign_materials(obj)

    def result(self, obj=None):
        return getattr(self, "_result", None)

    def execute(self, obj):
        t0 = time.perf_counter()
        if not hasattr(self, "_cache"):
            self._runtime()
        try:
            inputs = gather_inputs(obj)
            key = inputs_key(obj, inputs)
            t_inputs = time.perf_counter() - t0
            check_size(obj, inputs)
            result = self._results.get(key)      # the same inputs (undo, redo): the same mold
            if result is None:
                result = compute(inputs, self._cache, preview=bool(getattr(obj, "ShowPreview", True)))
        except RecomputeCancelled as exc:
            obj.Status = ("Recompute cancelled: the parts shown are the last good mold, not the current inputs; "
                          "recompute the mold to build it")
            obj.Outdated = True
            FreeCAD.Console.PrintWarning(f"StackMold ({obj.Label}): {exc}\n")
            raise
        except StackMoldError as exc:
            # Keep the last good children, visibly out of date, and fail the
            # recompute: FreeCAD marks the planner Invalid and shows the error.
            hint = _property_hint(str(exc)) if isinstance(exc, ParameterError) else ""
            obj.Status = f"Planning failed: {exc}{hint}"
            obj.Outdated = True
            FreeCAD.Console.PrintError(f"StackMold ({obj.Label}): {exc}\n")
            raise
        except Exception as exc:
            obj.Status = f"Internal error: {type(exc).__name__}: {exc}"
            obj.Outdated = True
            raise
        self._result = result
        result.key = key
        self._results[key] = result
        while len(self._results) > 4:
            self._results.pop(next(iter(self._results)))
        result.timings["inputs"] = t_inputs
        t = time.perf_counter()
        publish(obj, result)
        from . import children
        children.sync(obj, result)
        result.timings["children"] = time.perf_counter() - t
        obj.RecomputeTime = time.perf_counter() - t0


def _property_hint(text):
    """' (the mold's SheetThickness property)' when a core message names an
    option in words ('sheet thickness') but not the property the user edits."""
    low = text.lower()
    names = [name for name, _t, _g, fieldname, _d, _tip in OPTION_PROPERTIES
             if "[" not in fieldname and fieldname.replace("_", " ") in low and name not in text]
    return f" (the mold's {', '.join(names)} propert{'ies' if len(names) > 1 else 'y'})" if names else ""


def _realign_materials(obj):
    """Keep each part's material when Parts changes under us (a source part
    deleted from the document drops out of the link list)."""
    doc = obj.Document
    if doc is None or doc.Restoring or "PartNames" not in obj.PropertiesList:
        return
    names = [o.Name for o in obj.Parts]
    old, mats = list(obj.PartNames), list(obj.Materials)
    if names == old:
        return
    if len(old) == len(mats) and len(mats) != len(names):
        by_name = dict(zip(old, mats))
        obj.Materials = [by_name.get(n, "") for n in names]
    obj.PartNames = names


def publish(obj, result):
    plan = result.plan
    sm = plan.summary or {}
    inst = plan.instance
    obj.SheetCount = len(inst.layers)
    obj.CastCount = int(sm.get("casts", plan.count("cast")))
    obj.CureCount = int(sm.get("cures", plan.count("cure")))
    obj.PropCount = sum(1 for e in result.parts.values() if e.part.kind == "prop")
    obj.LowerBound = int(sm.get("lower_bound_casts", 0) or 0)
    obj.Optimal = bool(sm.get("optimal", False))
    obj.PlanningTime = float(sm["search_ms"]) / 1000.0 if isinstance(sm.get("search_ms"), (int, float)) \
        else float(result.plan_seconds)
    obj.PlanJson = planfile.dumps(plan)
    obj.PlanText = describe.describe_plan(plan)
    obj.Warnings = [str(w) for w in result.layered.warnings]
    obj.MoldPlacement = result.placement
    status = (f"{obj.SheetCount} sheets, {obj.CastCount} casts ({describe.bound_text(sm)}), "
              f"{obj.CureCount} cures")
    v = result.verified
    if v is not None:
        status += "; verified" if v.ok else f"; VERIFICATION FAILED at step {v.step}: {v.reason}"
    if obj.Warnings:
        status += f"; {len(obj.Warnings)} warning(s)"
    dev = result.deviation
    if dev is not None:
        at = result.placement.multVec(FreeCAD.Vector(*dev.where))
        obj.MaxDeviation = dev.max_mm
        obj.MeanDeviation = dev.mean_mm
        obj.DeviationAt = at
        status += f"; largest deviation {dev.max_mm:.2f} mm at ({at.x:.1f}, {at.y:.1f}, {at.z:.1f})"
    for note in result.notes:
        status += f"; {note}"
    obj.Status = status
    obj.Outdated = False
    obj.InputsDigest = getattr(result, "key", "") or ""
    ids = sorted(e.part.id for e in result.parts.values() if e.part.kind != "fixture")
    if list(obj.PartIds) != ids:
        obj.PartIds = ids


def make_planner(doc, name="Mold"):
    obj = doc.addObject("App::FeaturePython", name)
    Planner(obj)
    from . import views
    views.attach(obj, "planner")
    return obj


def inputs_key(obj, inputs):
    """Fingerprint of everything a recompute builds from."""
    return _key([convert.spec_digest(s) for s in inputs.specs], [vars(b) for b in inputs.brushes],
                [vars(c) for c in inputs.components], repr(inputs.options), inputs.high_fidelity,
                bool(getattr(obj, "ShowPreview", True)))


def estimate_sheets(obj, inputs=None):
    """Sheets the mold will have, from the source parts' bounding boxes
    along the cast direction (before any slicing)."""
    opts = inputs.options if inputs is not None else options_of(obj)
    d = FreeCAD.Vector(*opts.direction)
    if d.Length == 0 or opts.sheet_thickness <= 0:
        return 0
    d = d.normalize()
    lo, hi = float("inf"), float("-inf")
    for o in obj.Parts:
        try:
            bb = o.Mesh.BoundBox if convert.is_mesh(o) else o.Shape.BoundBox
        except Exception:
            continue
        if not bb.isValid():
            continue
        for x in (bb.XMin, bb.XMax):
            for y in (bb.YMin, bb.YMax):
                for z in (bb.ZMin, bb.ZMax):
                    v = FreeCAD.Vector(x, y, z).dot(d)
                    lo, hi = min(lo, v), max(hi, v)
    if hi < lo:
        return 0
    scale = opts.scale if any(convert.is_mesh(o) for o in obj.Parts) else 1.0
    import math
    return int(math.ceil(((hi - lo) * scale + opts.layer_offset) / opts.sheet_thickness - 1e-9))


def check_size(obj, inputs):
    """Refuse, before slicing, a mold with more sheets than MaxSheets."""
    n = estimate_sheets(obj, inputs)
    limit = int(getattr(obj, "MaxSheets", MAX_SHEETS) or MAX_SHEETS)
    if n > limit:
        raise ParameterError(f"about {n} sheets of {inputs.options.sheet_thickness:g} mm, more than MaxSheets = {limit} "
                             "(each sheet and its props become document objects)",
                             f"check SheetThickness, or raise the mold's MaxSheets property to {n} or more")
    return n


def is_up_to_date(obj):
    """(True, '') when the parts in the document are the mold of the current
    inputs, else (False, why)."""
    if "Invalid" in obj.State or getattr(obj, "Outdated", False):
        return False, f"its last recompute failed ({obj.Status})"
    if "Touched" in obj.State:
        return False, "its inputs changed since the last recompute"
    return True, ""


# ---------------------------------------------------------------- finishing

class _RecomputeObserver:
    """Finishes what a planner's execute() cannot do during a recompute:
    removes the children it marked stale, and brings up to date the
    children it created (FreeCAD touches every dependent right after the
    planner's execute, and the new ones were not in that recompute's list).
    So no child is left stale or touched."""

    busy = False
    opened = None      # name of the document whose recompute this observer made an undo step for

    def slotBeforeRecomputeDocument(self, doc):
        # A recompute outside any transaction (the property editor commits
        # its edit first) still adds and removes children: make that one
        # named undo step rather than a hidden "Delete" one.
        if self.busy or not doc.UndoMode or doc.HasPendingTransaction or doc.Transacting:
            return
        if any(is_planner(o) and "Touched" in o.State for o in doc.Objects):
            doc.openTransaction("Recompute mold")
            self.opened = doc.Name

    def slotDeletedObject(self, obj):
        # A part of the mold deleted by hand comes back at the next recompute.
        if self.busy:
            return
        try:
            from .children import is_mold_child
            doc = obj.Document
            if doc is None or doc.Transacting or doc.Recomputing or not is_mold_child(obj) or obj.Stale:
                return
            planner = obj.Planner
            if planner is not None and is_planner(planner) and "Touched" not in planner.State:
                planner.touch()
        except Exception:
            pass

    def slotUndoDocument(self, doc):
        self._after_undo(doc)

    def slotRedoDocument(self, doc):
        self._after_undo(doc)

    def _after_undo(self, doc):
        """Undo and redo restore the children and outputs saved with the
        inputs in one step: when the inputs are those the outputs were
        built from, the mold is up to date (nothing to recompute) and its
        in-memory result is the one of those inputs, if still known."""
        from .children import is_mold_child, is_group, parts_of
        for planner in [o for o in doc.Objects if is_planner(o)]:
            proxy = planner.Proxy
            try:
                key = inputs_key(planner, gather_inputs(planner))
            except Exception:
                key = None
            ids = sorted(o.PartId for o in parts_of(planner))
            if key is None or key != planner.InputsDigest or planner.Outdated or ids != sorted(planner.PartIds):
                proxy._result = None
                if "Touched" not in planner.State:
                    planner.touch()
                continue
            proxy._result = getattr(proxy, "_results", {}).get(key)
            if "Invalid" in planner.State and proxy._result is not None:
                # Back to a good state after a failed recompute: clear FreeCAD's
                # failure mark by recomputing it from the kept result (same parts).
                planner.recompute()
            from .children import show_state
            show_state(planner, False)
            planner.purgeTouched()
            for o in doc.Objects:
                if (is_mold_child(o) and o.Planner == planner) or \
                        (is_group(o) and o.StackMoldPlanner == planner.Name):
                    o.purgeTouched()

    def slotRecomputedDocument(self, doc):
        if self.busy:
            return
        from .children import is_mold_child, is_group, show_state, is_failed
        self.busy = True
        try:
            for o in list(doc.Objects):
                if is_mold_child(o) and getattr(o, "Stale", False):
                    doc.removeObject(o.Name)
            for o in list(doc.Objects):
                if is_planner(o):
                    show_state(o, is_failed(o))    # a failed mold's parts look stale, as FreeCAD marks dependents
            for o in list(doc.Objects):
                if "Touched" not in o.State:
                    continue
                if is_mold_child(o):
                    planner = getattr(o, "Planner", None)
                    if planner is not None and "Touched" not in planner.State and "Invalid" not in planner.State:
                        o.recompute()
                        o.purgeTouched()
                elif is_group(o):
                    o.purgeTouched()
        finally:
            self.busy = False
            if self.opened == doc.Name:
                self.opened = None
                if doc.HasPendingTransaction:
                    doc.commitTransaction()


_observer = None


def install_observer():
    global _observer
    if _observer is None:
        _observer = _RecomputeObserver()
        FreeCAD.addDocumentObserver(_observer)


install_observer()
