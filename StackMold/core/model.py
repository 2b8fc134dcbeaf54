"""Plain values that flow between the stages: a layered instance (layers of
material elements) and a plan (an instance plus steps). Geometry is shapely,
in millimetres, in the mold frame (+Z = cast direction, layer 0 at the bottom).

The rules these values obey are in the mold model (docs: mold-model.md);
the JSON exchange format is `stackmold-plan/1` (see planfile.py).
"""

from dataclasses import dataclass, field
from typing import Optional

from shapely.geometry import Polygon, MultiPolygon
from shapely.ops import unary_union

from .materials import Material

RULES = "mold-model/2"          # what the planner claims (castability.md)
RULES_1 = "mold-model/1"        # plans the verifier still accepts
FORMAT = "stackmold-plan/1"

# Tolerances of the mold model; one place, overridable per instance.
EPS_LEN = 1e-3    # mm: shared boundary longer than this = touching
EPS_AREA = 1e-3   # mm^2: overlap larger than this counts


@dataclass
class Element:
    """One connected region of one material in one layer."""
    id: str
    layer: int
    material: str
    polygon: Polygon
    # Exact section of this element as BREP text of a planar face in z=0,
    # when it came from an exact B-rep; None for meshes and JSON instances.
    brep: Optional[str] = None
    extra: dict = field(default_factory=dict)

    @property
    def area(self):
        return self.polygon.area


@dataclass
class Layer:
    index: int
    z0: float
    z1: float
    elements: list = field(default_factory=list)
    # Exact cavity of the layer (BREP text of planar faces in z=0), if exact.
    cavity_brep: Optional[str] = None
    extra: dict = field(default_factory=dict)

    @property
    def z_mid(self):
        return 0.5 * (self.z0 + self.z1)


@dataclass
class Component:
    """An embedded part (LED, switch...) booked in the plan."""
    id: str
    kind: str
    layers: tuple            # (first, last) layer it spans
    extra: dict = field(default_factory=dict)


@dataclass
class Occupant:
    """Something placed in the box besides sheets and props: a printed
    fixture holding a component, a printed insert or a pin. `footprints`:
    layer -> its section in that layer (mold frame); while placed it covers
    and blocks there like a solid element (castability.md, rule 4)."""
    id: str
    kind: str                # "fixture" | "insert" | "pin"
    footprints: dict         # layer -> shapely Polygon
    component: Optional[str] = None
    extra: dict = field(default_factory=dict)

    @property
    def layers(self):
        ks = sorted(self.footprints)
        return (ks[0], ks[-1]) if ks else (0, -1)


@dataclass
class Instance:
    """The sliced model: what the planner plans and the verifier checks."""
    sheet_thickness: float
    outline: Polygon
    materials: dict               # name -> Material
    layers: list                  # [Layer], index == position
    components: list = field(default_factory=list)
    eps_len: float = EPS_LEN
    eps_area: float = EPS_AREA
    extra: dict = field(default_factory=dict)   # unknown keys, kept on round trip
    occupants: list = field(default_factory=list)   # [Occupant]

    # -- derived views (cheap; callers cache what they need) --
    def elements(self):
        for layer in self.layers:
            yield from layer.elements

    def element_map(self):
        return {e.id: e for e in self.elements()}

    def is_dissolvable(self, material_name):
        m = self.materials.get(material_name)
        return bool(m and m.dissolvable)

    def cavity(self, k):
        """C_k: union of all elements of layer k (empty polygon if none)."""
        if k < 0 or k >= len(self.layers):
            return Polygon()
        return unary_union([e.polygon for e in self.layers[k].elements]) if self.layers[k].elements else Polygon()

    def object_region(self, k):
        """O_k: union of the non-dissolvable elements of layer k."""
        if k < 0 or k >= len(self.layers):
            return Polygon()
        polys = [e.polygon for e in self.layers[k].elements if not self.is_dissolvable(e.material)]
        return unary_union(polys) if polys else Polygon()

    def sheet(self, k):
        """S_k = R - C_k."""
        return self.outline.difference(self.cavity(k))

    def used_materials(self):
        return sorted({e.material for e in self.elements()})


@dataclass
class Plan:
    instance: Instance
    steps: list                       # [dict] with "op" and its fields
    summary: dict = field(default_factory=dict)
    extra: dict = field(default_factory=dict)

    def count(self, *ops):
        return sum(1 for s in self.steps if s.get("op") in ops)


def polygons(geom):
    """The non-empty polygons of a shapely geometry (a polygon, a multi-part
    one or a collection from an overlay), as a list."""
    if geom is None or geom.is_empty:
        return []
    if isinstance(geom, Polygon):
        return [geom]
    return [g for g in getattr(geom, "geoms", []) if isinstance(g, Polygon) and not g.is_empty]


def as_polygon(geom):
    """A single Polygon from a shapely geometry (largest piece if several)."""
    if isinstance(geom, Polygon):
        return geom
    if isinstance(geom, MultiPolygon):
        return max(geom.geoms, key=lambda g: g.area)
    polys = [g for g in getattr(geom, "geoms", []) if isinstance(g, Polygon)]
    return max(polys, key=lambda g: g.area) if polys else Polygon()


@dataclass
class Layered:
    """What slicing hands on: the instance plus what fabrication needs that
    the plan format does not carry (the 3D parts in the mold frame, for
    fixtures and inserts), and the warnings for the user."""
    instance: Instance
    models: list = field(default_factory=list)   # loaded parts, already in the mold frame
    rotation: tuple = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))  # model -> mold
    translation: tuple = (0.0, 0.0, 0.0)         # applied after rotation
    components: list = field(default_factory=list)  # ComponentSpec, in the mold frame
    warnings: list = field(default_factory=list)
    # rule 1: the largest change section regularisation at min_feature made
    # to the object: {"max_mm", "layer", "at": (x, y)} (mold frame), or None
    regularisation: Optional[dict] = None


def linked_groups(n, links):
    """Connected groups of the items 0..n-1 joined by the pairs `links`:
    lists of indices in increasing order, the groups ordered by their first
    index (union-find with path halving)."""
    parent = list(range(n))

    def find(a):
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a
    for a, b in links:
        parent[find(a)] = find(b)
    groups = {}
    for i in range(n):
        groups.setdefault(find(i), []).append(i)
    return list(groups.values())
