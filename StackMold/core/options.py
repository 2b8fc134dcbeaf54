"""The parameters and inputs of a mold as plain values: the options (every
user-facing parameter, declared once), the parts, brushes and embedded
components. The stages (core.pipeline and the modules behind it) take
these; none of them imports FreeCAD."""

from dataclasses import dataclass, field, asdict, replace
from typing import Optional, Sequence

from .castability import THRESHOLDS
from .errors import ParameterError


@dataclass(frozen=True)
class Options:
    """Every user-facing parameter, declared once. FreeCAD planner
    properties and CLI flags map onto these names."""
    sheet_thickness: float = 3.0       # mm; also the stock thickness of the sheets
    direction: tuple = (0.0, 0.0, 1.0)  # cast direction in the model's frame -> mold +Z
    rotation: Optional[tuple] = None    # 3x3 row-major rotation model->mold; overrides direction
    layer_offset: float = 0.0          # mm, phase of the layer grid, 0 <= offset < thickness
    margin: float = 10.0               # mm of sheet wall around the model's footprint
    scale: float = 1.0                 # applied to meshes (no units in STL/PLY/OBJ)
    repair: bool = False               # close small holes / fix winding in meshes, and report it
    eps_len: float = 1e-3
    eps_area: float = 1e-3
    chordal_tolerance: float = 0.05    # mm, polygons from exact sections for planning
    min_feature: float = THRESHOLDS["min_feature"]   # mm, narrower cannot be cut or filled (rule 1)
    # castability thresholds of mold-model/2 (castability.md; defaults in core.castability)
    min_batch_ml: float = THRESHOLDS["min_batch_ml"]    # ml, smallest batch worth mixing
    min_inlet: float = THRESHOLDS["min_inlet"]          # mm, pour opening must hold this disc
    vent_spacing: float = THRESHOLDS["vent_spacing"]    # mm, covered ceiling within half of it from a vent
    sheet_density: float = THRESHOLDS["sheet_density"]  # g/ml, island pieces lighter float
    stock_tolerance: float = THRESHOLDS["stock_tolerance"]  # fraction of the sheet thickness
    print_clearance: float = THRESHOLDS["print_clearance"]  # mm per side, printed parts in sheets
    prop_fit: float = THRESHOLDS["prop_fit"]            # mm per side, props slide in
    time_limit: float = 10.0           # s, planner
    seed: int = 0                      # planner tie-breaks; same seed, same plan
    dissolvable: str = "beeswax"       # material cast into trapped island regions
    force: bool = False                # accept more than layering.MAX_LAYERS sheets
    # fabrication
    kerf: float = 0.1                  # mm, laser kerf width (0 = off)
    clearance: float = 0.5             # mm, alignment box inner clearance
    bed: tuple = (600.0, 400.0)        # mm, laser bed (stock sheet) size
    part_spacing: float = 3.0          # mm between nested parts
    grid_spacing: float = 30.0         # mm, break-away grid
    grid_mode: str = "engrave"         # engrave | perforate | off
    vent_diameter: float = 3.0         # mm
    bracket_width: float = 12.0        # mm
    laser_preset: str = "default"      # colour preset of the SVG (see fabrication)
    spillage: float = 0.15             # extra material to mix, fraction
    materials_file: Optional[str] = None

    def checked(self):
        t = self.sheet_thickness
        if not (isinstance(t, (int, float)) and t == t) or t <= 0:
            raise ParameterError(f"sheet thickness {t} mm is not positive",
                                 "give a thickness like 3 (mm), the stock you will laser-cut")
        if not 0 <= self.layer_offset < t:
            raise ParameterError(f"layer offset {self.layer_offset} mm is outside [0, {t})",
                                 "give an offset smaller than the sheet thickness")
        if self.scale <= 0:
            raise ParameterError(f"scale {self.scale} is not positive", "give e.g. 1000 for metres (--scale 1000 / Scale)")
        if self.time_limit <= 0:
            raise ParameterError(f"time limit {self.time_limit} s is not positive", "give e.g. --time-limit 10")
        if self.margin < 0 or self.kerf < 0 or self.clearance < 0:
            raise ParameterError("margin, kerf and clearance cannot be negative", "use 0 to switch them off")
        for name in THRESHOLDS:
            v = getattr(self, name)
            if not isinstance(v, (int, float)) or isinstance(v, bool) or not v == v or v < 0:
                raise ParameterError(f"{name.replace('_', ' ')} {v!r} is not a number >= 0",
                                     f"give e.g. {THRESHOLDS[name]:g} (the default), or 0 to switch the rule off")
        if self.sheet_density <= 0:
            raise ParameterError("sheet density must be positive", "give e.g. 0.6 (g/ml, plywood)")
        from .validate import check_options   # finite and in range, every field
        return check_options(self)

    def with_(self, **kw):
        return replace(self, **kw)

    def to_json(self):
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(self).items()}


@dataclass
class PartSpec:
    """One input part. `source` is a file path, BREP text (`BrepText`), an
    OCP TopoDS_Shape, or a mesh `(vertices Nx3, triangles Mx3)`."""
    source: object
    material: str
    name: str = ""


@dataclass(frozen=True)
class BrepText:
    text: str


@dataclass
class Brush:
    """A face-brush region: faces of part `part` (indices in that part's face
    order, or a selector string of core.brushes such as "top:15" or
    "near:0,0,40:8"), painted `material` to `depth` mm into the part
    ('depth' mode) or bounded by the brushed contour and its chord ('chord')."""
    part: int
    faces: Sequence[int]
    material: str
    depth: float = 2.0
    mode: str = "depth"


@dataclass
class ComponentSpec:
    """An embedded component placed at `point` on the surface, its axis along
    `normal` (outward), with kind-specific dimensions."""
    id: str
    kind: str
    point: tuple
    normal: tuple
    dims: dict = field(default_factory=dict)
    clearance: float = 0.2
