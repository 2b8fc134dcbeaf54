"""The planner's children: one Part feature per mold part (sheet, prop,
bracket, box panel, insert, dissolvable fill), the fixtures, and the cast
preview (one solid per material, beside the source parts).

A child's label is the id engraved on the part, its colour the material's
(sheets in the stock colour). Children link to their planner, so FreeCAD
recomputes them after it; their execute() copies the planner's result.
Fixtures are the one kind the user makes: their parameters are planner
inputs, so editing one touches the planner.
"""

import FreeCAD

from . import convert

PART_TYPE = "StackMold::MoldPart"
FIXTURE_TYPE = "StackMold::Fixture"
PREVIEW_TYPE = "StackMold::Preview"

# kind -> (group role, object name stem). Children of one stem form a pool:
# a spare child is reused for a new part id before a new object is made.
KINDS = {
    "sheet": ("Sheets", "Sheet"),
    "prop": ("Props", "Prop"),
    "bracket": ("Brackets", "Bracket"),
    "wedge": ("Brackets", "Wedge"),
    "box_base": ("Box", "BoxPanel"),
    "box_key": ("Box", "BoxKey"),
    "box_wall": ("Box", "BoxPanel"),
    "insert": ("Inserts", "Insert"),
    "dissolvable": ("Fills", "Fill"),
}
OTHER = ("Parts", "MoldPart")
GROUP_ROLES = ("Sheets", "Props", "Brackets", "Box", "Fixtures", "Inserts", "Fills", "Preview")
ICONS = {"sheet": "Sheet", "prop": "Prop", "bracket": "Bracket", "wedge": "Bracket", "box_base": "Box",
         "box_wall": "Box", "box_key": "Box",
         "insert": "Insert", "dissolvable": "Fill", "fixture": "Fixture", "preview": "Preview"}

# Fixture dimension properties -> ComponentSpec.dims keys of the component
# library (core/components.py: w x d x h boxes, d x h cylinders, h along the
# axis); 0 = the kind's standard size. Depth and Diameter share 'd'.
FIXTURE_DIMENSIONS = (("Width", "w"), ("Depth", "d"), ("Height", "h"), ("Diameter", "d"))
FIXTURE_PARAMETERS = ("ComponentId", "Kind", "Point", "Normal", "Clearance") + tuple(p for p, _ in FIXTURE_DIMENSIONS)


def component_kinds():
    """Kinds of embedded components, from the core's component library."""
    try:
        from ..core import components
        return list(components.KINDS)
    except ImportError:
        pass
    return ["led5", "switch6", "button12", "speaker28", "box", "cylinder"]


def component_shape(kind):
    try:
        from ..core import components
        return components.KINDS.get(kind, {}).get("shape", "box")
    except ImportError:
        return "cylinder" if kind in ("led5", "speaker28", "cylinder") else "box"


def fixture_dims(fx):
    """ComponentSpec.dims of a fixture: only the sizes the user gave."""
    cyl = component_shape(str(fx.Kind)) == "cylinder"
    dims = {}
    for prop, key in FIXTURE_DIMENSIONS:
        if (prop == "Depth" and cyl) or (prop == "Diameter" and not cyl):
            continue
        v = float(getattr(fx, prop).Value)
        if v > 0:
            dims[key] = v
    return dims


def _proxy_type(obj):
    return getattr(getattr(obj, "Proxy", None), "Type", None)


def is_mold_part(obj):
    return _proxy_type(obj) == PART_TYPE


def is_fixture(obj):
    return _proxy_type(obj) == FIXTURE_TYPE


def is_preview(obj):
    return _proxy_type(obj) == PREVIEW_TYPE


def is_mold_child(obj):
    return _proxy_type(obj) in (PART_TYPE, FIXTURE_TYPE, PREVIEW_TYPE)


def is_group(obj):
    return obj.isDerivedFrom("App::DocumentObjectGroup") and "StackMoldRole" in obj.PropertiesList


def _add(obj, name, ptype, group, tip, attr=0):
    if name not in obj.PropertiesList:
        obj.addProperty(ptype, name, group, tip, attr)
        return True
    return False


_OUT = 1 | 8


def _ensure_common(obj):
    _add(obj, "Planner", "App::PropertyLink", "StackMold", "The mold this part belongs to")
    obj.setEditorMode("Planner", 1)
    for name, ptype, tip in (("Digest", "App::PropertyString", "Fingerprint of the shape taken from the planner"),
                             ("Stale", "App::PropertyBool", "No longer part of the mold: removed after the recompute")):
        if _add(obj, name, ptype, "StackMold", tip, _OUT):
            obj.setEditorMode(name, 2)
    if _add(obj, "Outdated", "App::PropertyBool", "StackMold",
            "The shape is from the last good recompute: the mold's last recompute failed or was cancelled "
            "(see the mold's Status)", _OUT):
        obj.setEditorMode("Outdated", 1)


def _apply(obj, entry, placement):
    """Take the shape of a result entry, unless it is already the one shown."""
    key = entry.digest + "@" + _placement_key(placement)
    if obj.Digest == key and not obj.Shape.isNull():
        return False
    shape = convert.from_brep(entry.brep)
    shape.Placement = placement.multiply(shape.Placement)
    obj.Shape = shape
    obj.Digest = key
    return True


def _placement_key(pl):
    return ",".join(f"{v:.9g}" for v in tuple(pl.Base) + tuple(pl.Rotation.Q))


class _ProxyState:
    """JSON-safe proxy state: only the type is saved; everything else lives
    in the object's properties."""

    Type = ""

    def __getstate__(self):
        return {"type": self.Type}

    def __setstate__(self, state):
        return None

    dumps = __getstate__
    loads = __setstate__


class _ChildProxy(_ProxyState):
    """What every planner-driven child shares: its read-only properties
    (declared once per class in PROPERTIES), JSON-safe state, upgrade on
    restore, and a shape taken from the planner's last result."""

    PROPERTIES = ()

    def __init__(self, obj):
        obj.Proxy = self
        self._ensure_properties(obj)

    @classmethod
    def _ensure_properties(cls, obj):
        _ensure_common(obj)
        for name, ptype, tip in cls.PROPERTIES:
            if _add(obj, name, ptype, "StackMold", tip, _OUT):
                obj.setEditorMode(name, 1)

    def onDocumentRestored(self, obj):
        self._ensure_properties(obj)
        if _restore_view(obj) and obj.Outdated:
            _look(obj)      # a view provider given now draws it fresh: a stale part stays greyed

    def execute(self, obj):
        planner = obj.Planner
        result = planner.Proxy.result(planner) if planner is not None and hasattr(planner, "Proxy") else None
        if result is None or obj.Stale:
            return      # after opening a file: keep the saved shape until the planner runs
        entry = self._entry(result, obj)
        if entry is not None:
            self._describe(obj, entry.part)
            _apply(obj, entry, result.placement)


class MoldPart(_ChildProxy):
    """Proxy of a sheet, prop, bracket, box panel, insert or fill (Part::FeaturePython)."""

    Type = PART_TYPE
    PROPERTIES = (
        ("PartId", "App::PropertyString", "Id of the part in the mold"),
        ("Engraved", "App::PropertyString", "Text engraved on the part (the object's label follows it)"),
        ("Kind", "App::PropertyString", "sheet, prop, bracket, box_base, box_wall, insert or dissolvable"),
        ("Layer", "App::PropertyInteger", "Layer of the part (-1 for parts of no layer)"),
        ("Material", "App::PropertyString", "Material cast here, or the stock"),
        ("ElementId", "App::PropertyString", "For a prop: the element (compartment) it blocks"),
        ("StackHeight", "App::PropertyInteger", "For a bracket: the number of sheets it clamps (-1 otherwise)"),
        ("Color", "App::PropertyString", "Display colour (#rrggbb)"))

    @staticmethod
    def _entry(result, obj):
        return result.entry(obj.PartId)

    @staticmethod
    def _describe(obj, part):
        _describe(obj, part)

def _describe(obj, part):
    label = part.label or part.id
    if obj.Engraved != label:
        # Only when the engraving changes: FreeCAD may have made the label
        # unique (two molds in one document), and the user may rename it.
        obj.Engraved = label
        obj.Label = label
    values = {"PartId": part.id, "Kind": part.kind, "Layer": -1 if part.layer is None else int(part.layer),
              "Material": part.material or "", "Color": part.color or "#c8b48c",
              "ElementId": str(part.extra.get("element") or (part.label if part.kind == "prop" else "")),
              "StackHeight": int(part.extra.get("stack_height", -1) if part.kind in ("bracket", "wedge") else -1)}
    for k, v in values.items():
        if getattr(obj, k) != v:
            setattr(obj, k, v)
    _color(obj)


def _color(obj):
    if FreeCAD.GuiUp and getattr(obj, "ViewObject", None) is not None:
        try:
            obj.ViewObject.ShapeColor = convert.color_tuple(obj.Color)
        except Exception:
            pass


class PreviewSolid(_ChildProxy):
    """Proxy of a preview child (Part::FeaturePython): the cast object of
    one material as this mold makes it, stair-stepped, beside the source
    parts. Its shape comes from the planner's result like the parts'."""

    Type = PREVIEW_TYPE
    PROPERTIES = (
        ("PreviewId", "App::PropertyString", "Id of the preview solid (one per material)"),
        ("Kind", "App::PropertyString", "Always 'preview'"),
        ("Material", "App::PropertyString", "Material of this part of the cast object"),
        ("Color", "App::PropertyString", "Display colour (#rrggbb)"))

    @staticmethod
    def _entry(result, obj):
        return result.preview.get(obj.PreviewId)

    @staticmethod
    def _describe(obj, part):
        _describe_preview(obj, part)

def _describe_preview(obj, part):
    values = {"PreviewId": part.id, "Kind": "preview", "Material": part.material, "Color": part.color}
    for k, v in values.items():
        if getattr(obj, k) != v:
            setattr(obj, k, v)
    label = f"Preview {part.material}"
    if obj.Label != label and not obj.Label.startswith(label):
        obj.Label = label
    _color(obj)


def previews_of(planner):
    return [o for o in planner.InList if is_preview(o) and not o.Stale]


class Fixture(_ProxyState):
    """Proxy of a fixture: the holder of an embedded component (LED,
    switch...). Its parameters feed the planner; its shape comes back from it."""

    Type = FIXTURE_TYPE

    def __init__(self, obj):
        obj.Proxy = self
        self._ensure_properties(obj)

    @staticmethod
    def _ensure_properties(obj):
        _ensure_common(obj)
        _add(obj, "ComponentId", "App::PropertyString", "Component", "Id of the component, in the plan and on the fixture")
        if _add(obj, "Kind", "App::PropertyEnumeration", "Component", "Kind of component"):
            obj.Kind = component_kinds()
        _add(obj, "Point", "App::PropertyVector", "Component", "Where the component sits on the model's surface")
        if _add(obj, "Normal", "App::PropertyVector", "Component", "Outward axis of the component"):
            obj.Normal = FreeCAD.Vector(0, 0, 1)
        if _add(obj, "Clearance", "App::PropertyLength", "Component", "Play around the component in its holder"):
            obj.Clearance = 0.2
        for prop, _key in FIXTURE_DIMENSIONS:
            _add(obj, prop, "App::PropertyLength", "Dimensions",
                 f"{prop} of the component (0 = the kind's standard size)")
        for name, ptype, tip in (("Layers", "App::PropertyIntegerList", "First and last layer the fixture crosses"),
                                 ("Color", "App::PropertyString", "Display colour (#rrggbb)")):
            if _add(obj, name, ptype, "StackMold", tip, _OUT):
                obj.setEditorMode(name, 1)

    def onDocumentRestored(self, obj):
        self._ensure_properties(obj)
        _restore_view(obj, fixture=True)

    def onChanged(self, obj, prop):
        # A parameter is a planner input: touch the planner (never recompute here).
        if prop not in FIXTURE_PARAMETERS and prop != "Planner":
            return
        doc = obj.Document
        if doc is None or doc.Restoring or "Planner" not in obj.PropertiesList:
            return
        planner = obj.Planner
        if planner is not None and "Touched" not in planner.State:
            planner.touch()

    def execute(self, obj):
        planner = obj.Planner
        result = planner.Proxy.result(planner) if planner is not None and hasattr(planner, "Proxy") else None
        if result is None:
            return
        cid = obj.ComponentId or obj.Name
        comp = next((c for c in result.plan.instance.components if c.id == cid), None)
        layers = list(comp.layers) if comp is not None else []
        if list(obj.Layers) != layers:
            obj.Layers = layers
        entry = result.fixture_entry(cid)
        if entry is not None:
            if obj.Color != (entry.part.color or "#9a9a9a"):
                obj.Color = entry.part.color or "#9a9a9a"
            _color(obj)
            _apply(obj, entry, result.placement)


# ---------------------------------------------------------------- groups and sync

def groups_of(planner):
    """{role: group} of a planner's tidy groups, found by their tag."""
    out = {}
    for o in planner.Document.Objects:
        if is_group(o) and o.StackMoldPlanner == planner.Name:
            out.setdefault(o.StackMoldRole, o)
    return out


def ensure_groups(planner):
    groups = groups_of(planner)
    for role in GROUP_ROLES:
        if role not in groups:
            g = planner.Document.addObject("App::DocumentObjectGroup", role)
            g.Label = role if planner.Label in ("Mold", "") else f"{planner.Label} {role}"
            g.addProperty("App::PropertyString", "StackMoldPlanner", "StackMold", "Name of the mold this group belongs to")
            g.addProperty("App::PropertyString", "StackMoldRole", "StackMold", "Kind of parts in this group")
            for p in ("StackMoldPlanner", "StackMoldRole"):
                g.setEditorMode(p, 2)
            g.StackMoldPlanner = planner.Name
            g.StackMoldRole = role
            groups[role] = g
    return groups


def parts_of(planner):
    return [o for o in planner.InList if is_mold_part(o) and not o.Stale]


def _restore_view(obj, fixture=False):
    """A file saved without the GUI has no view provider proxies: give them
    when it is opened in the GUI, so parts get their icons and colours.
    -> True when it gave one."""
    return _attach_view(obj, fixture)


def _attach_view(obj, fixture=False):
    # The GUI attaches its view providers (app/views.py); never imported here.
    from . import views
    return views.attach(obj, "fixture" if fixture else "part")


def sync(planner, result):
    """Make the planner's children match the result: one child per mold part
    (fixtures excepted: the user owns those). Existing children keep their
    objects by part id; spare ones of the same kind are reused for new ids;
    the rest are removed."""
    doc = planner.Document
    groups = ensure_groups(planner)
    wanted = [e for e in result.parts.values() if e.part.kind != "fixture"]
    existing = parts_of(planner)
    by_stem = {}
    for o in existing:
        by_stem.setdefault(KINDS.get(o.Kind, OTHER)[1], []).append(o)
    want_by_stem = {}
    for e in wanted:
        want_by_stem.setdefault(KINDS.get(e.part.kind, OTHER)[1], []).append(e)

    for stem in sorted(set(by_stem) | set(want_by_stem)):
        have = sorted(by_stem.get(stem, []), key=lambda o: o.Name)
        want = want_by_stem.get(stem, [])
        want_ids = {e.part.id for e in want}
        matched = {o.PartId: o for o in have if o.PartId in want_ids}
        spare = [o for o in have if o.PartId not in matched]
        for e in want:
            obj = matched.get(e.part.id)
            if obj is None:
                obj = spare.pop(0) if spare else _new_part(doc, planner, stem)
            _place(obj, e, result, groups)
        for o in spare:
            # Removing objects during a recompute is unreliable in FreeCAD
            # 0.20 (the deferred removal is replayed by name on later
            # recomputes): mark them, and the recompute observer removes them.
            for g in o.InList:
                if is_group(g):
                    g.removeObject(o)
            o.Stale = True
    for fx in planner.InList:
        if is_fixture(fx):
            g = groups["Fixtures"]
            if fx not in g.Group:
                g.addObject(fx)
    _sync_previews(planner, result, groups["Preview"])


def _sync_previews(planner, result, group):
    """One preview child per entry of result.preview (none when the planner's
    ShowPreview is off), matched by id, spares reused, the rest marked stale."""
    have = sorted(previews_of(planner), key=lambda o: o.Name)
    want = list(result.preview.values())
    want_ids = {e.part.id for e in want}
    matched = {o.PreviewId: o for o in have if o.PreviewId in want_ids}
    spare = [o for o in have if o.PreviewId not in matched]
    for e in want:
        obj = matched.get(e.part.id)
        if obj is None:
            obj = spare.pop(0) if spare else _new_preview(planner)
        _describe_preview(obj, e.part)
        _apply(obj, e, result.placement)
        if obj not in group.Group:
            group.addObject(obj)
    for o in spare:
        group.removeObject(o)
        o.Stale = True


def _new_preview(planner):
    obj = planner.Document.addObject("Part::FeaturePython", "Preview")
    PreviewSolid(obj)
    obj.Planner = planner
    _attach_view(obj)
    return obj


def _new_part(doc, planner, stem):
    obj = doc.addObject("Part::FeaturePython", stem)
    MoldPart(obj)
    obj.Planner = planner
    _attach_view(obj)
    return obj


def _place(obj, entry, result, groups):
    _describe(obj, entry.part)
    _apply(obj, entry, result.placement)
    role = KINDS.get(entry.part.kind, OTHER)[0]
    g = groups.get(role)
    if g is not None and obj not in g.Group:
        for old in obj.InList:
            if is_group(old) and old is not g:
                old.removeObject(obj)
        g.addObject(obj)


def make_fixture(planner, kind, point, normal, component_id=None, **dims):
    doc = planner.Document
    obj = doc.addObject("Part::FeaturePython", "Fixture")
    Fixture(obj)
    if kind not in obj.getEnumerationsOfProperty("Kind"):
        obj.Kind = list(obj.getEnumerationsOfProperty("Kind")) + [kind]
    obj.Kind = kind
    taken = {o.ComponentId for o in planner.InList if is_fixture(o)}
    if component_id is None:
        n = 1
        while f"{kind}_{n}" in taken:
            n += 1
        component_id = f"{kind}_{n}"
    obj.ComponentId = component_id
    obj.Label = component_id
    obj.Point = FreeCAD.Vector(*point)
    n = FreeCAD.Vector(*normal)
    obj.Normal = n.normalize() if n.Length > 0 else FreeCAD.Vector(0, 0, 1)
    aliases = {"w": "Width", "h": "Height", "width": "Width", "depth": "Depth", "height": "Height",
               "diameter": "Diameter"}
    for name in list(dims):
        prop = name if name in {p for p, _ in FIXTURE_DIMENSIONS} else aliases.get(name)
        if prop is not None:
            setattr(obj, prop, float(dims.pop(name)))
    if "d" in dims:    # the library's 'd': diameter of cylinders, depth of boxes
        setattr(obj, "Diameter" if component_shape(kind) == "cylinder" else "Depth", float(dims.pop("d")))
    if "clearance" in dims or "Clearance" in dims:
        obj.Clearance = float(dims.pop("clearance", dims.pop("Clearance", 0.2)))
    if dims:
        raise TypeError(f"unknown fixture dimension(s) {sorted(dims)}; use "
                        + ", ".join(p for p, _ in FIXTURE_DIMENSIONS) + " or Clearance")
    obj.Planner = planner
    ensure_groups(planner)["Fixtures"].addObject(obj)
    _attach_view(obj, fixture=True)
    planner.touch()
    return obj


# ---------------------------------------------------------------- failed recompute

STALE_TRANSPARENCY = 80     # how see-through the parts of a failed mold are drawn
_STALE_GREY = (0.6, 0.6, 0.6)


def _normal_transparency(obj):
    # as the part view provider draws it (gui/viewproviders.py)
    return 55 if getattr(obj, "Kind", "") in ("sheet", "box_base", "box_wall") else 0


def _look(obj):
    """In the GUI: a stale part is drawn greyed and see-through, a good one
    in its own colour."""
    vo = getattr(obj, "ViewObject", None) if FreeCAD.GuiUp else None
    if vo is None:
        return
    try:
        color = convert.color_tuple(obj.Color or "#c8b48c")
        if obj.Outdated:
            vo.ShapeColor = tuple((c + g) / 2 for c, g in zip(color[:3], _STALE_GREY))
            vo.Transparency = STALE_TRANSPARENCY
        else:
            vo.ShapeColor = color
            vo.Transparency = _normal_transparency(obj)
    except Exception:
        pass


def show_state(planner, failed):
    """Mark the planner's parts and previews as FreeCAD marks the dependents
    of a failed object: touched (the tree's needs-recompute mark), plus
    `Outdated` and a greyed, see-through look; `failed=False` clears it.
    Fixtures are the user's own inputs and stay as they are."""
    kids = [o for o in planner.InList if (is_mold_part(o) or is_preview(o)) and not o.Stale]
    for o in kids:
        if "Outdated" not in o.PropertiesList:
            _ensure_common(o)
        if bool(o.Outdated) != bool(failed):
            o.Outdated = bool(failed)
            _look(o)
        if failed and "Touched" not in o.State:
            o.touch()
    return kids


def is_failed(planner):
    return "Invalid" in planner.State or bool(getattr(planner, "Outdated", False))
