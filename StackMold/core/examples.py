"""The method's four objects as parametric exact models (cadquery), made in
code: no files. Each example is a set of parts with materials, optional
brushes and components, and the options it is meant to be sliced with.

- figurine: two colours; a foot of each colour, a body split into two halves
  in contact, a narrow neck and a head wider than the neck split the same
  way. 48 mm tall: 16 layers at 3 mm; optimum 3 casts.
- headset: a rigid resin_black headband with a soft silicone ear pad at each
  end (silicone_blue left, silicone_red right), a speaker28 in each pad.
  101 mm tall: 34 layers at 3 mm.
- turtle: a shell (silicone_green) on a belly plate (silicone_soft_white),
  a head (silicone_yellow) and four legs (silicone_firm_black). 47 mm tall:
  16 layers at 3 mm.
- vase: a hollow plaster vase whose bulb is wider than its neck: the inside
  of the bulb under the shoulder is trapped and filled with beeswax.
  56 mm tall: 19 layers at 3 mm.
"""

from dataclasses import dataclass, field
from functools import lru_cache

from .errors import InputError

NAMES = ("figurine", "headset", "turtle", "vase")

# What `stackmold demo` adds to an example so that every kind of output
# shows: an LED looking out of the figurine's face (left half of the head,
# on the surface, axis along the outward normal: its holder sits in the
# sheets beside the head, so the head is still poured from the top) and a
# printed insert that reproduces the top of the left half of its head.
DEMO_EXTRAS = {
    "figurine": {"component": ["led5:-5,-5.5902,40.5:-0.66667,-0.74536,0"], "insert": ["0:top:20"]},
}


@dataclass
class Example:
    name: str
    description: str
    parts: list                 # [pipeline.PartSpec]
    brushes: list = field(default_factory=list)
    components: list = field(default_factory=list)
    options: object = None      # pipeline.Options


def _cq():
    import cadquery as cq
    return cq


def _solid(wp):
    """The OCP shape of a cadquery workplane's single result."""
    return wp.val().wrapped


def _half(cq, shape, left, size=200.0):
    """The half of `shape` with x < 0 (left) or x > 0."""
    x = -size / 2 if left else size / 2
    return shape.intersect(cq.Workplane("XY").box(size, size, size).translate((x, 0, 0)))


@lru_cache(maxsize=None)
def _figurine_shapes():
    cq = _cq()
    body = (cq.Workplane("XY").box(20, 12, 24).edges("|Z").fillet(3).translate((0, 0, 18)))
    neck = cq.Workplane("XY").circle(3).extrude(7).translate((0, 0, 29.5))
    head = cq.Workplane("XY").sphere(7.5).translate((0, 0, 40.5))
    upper = body.union(neck).union(head)
    left_foot = cq.Workplane("XY").box(8, 10, 6).edges("|Z").fillet(1.5).translate((-6, 0, 3))
    right_foot = cq.Workplane("XY").box(8, 10, 6).edges("|Z").fillet(1.5).translate((6, 0, 3))
    a = _half(cq, upper, True).union(left_foot)
    b = _half(cq, upper, False).union(right_foot)
    return _solid(a), _solid(b)


@lru_cache(maxsize=None)
def _headset_shapes():
    cq = _cq()
    # Headband: a half ring in the XZ plane (radii 55..61, 16 mm deep) with
    # straight legs down to the pads' axis.
    ring = (cq.Workplane("XZ").circle(61).circle(55).extrude(8, both=True)
            .intersect(cq.Workplane("XY").box(200, 40, 100).translate((0, 0, 50))))
    legs = [cq.Workplane("XY").box(6, 16, 20).translate((s * 58, 0, -10)) for s in (-1, 1)]
    band = ring.union(legs[0]).union(legs[1])
    # Ear pads: cushions on the inner side of the legs, axis along X.
    pads = [cq.Workplane("YZ").circle(20).extrude(14).edges().chamfer(3)
            .translate((s * 55 - (14 if s > 0 else 0), 0, -20)) for s in (-1, 1)]
    return _solid(band), _solid(pads[0]), _solid(pads[1])


@lru_cache(maxsize=None)
def _turtle_shapes():
    cq = _cq()
    belly = cq.Workplane("XY").ellipse(34, 28).extrude(8).translate((0, 0, 12))
    legs = cq.Workplane("XY").pushPoints([(20, 20), (20, -20), (-20, 20), (-20, -20)]).circle(6).extrude(14)
    shell = (cq.Workplane("XY").sphere(33).translate((0, 0, 14))
             .intersect(cq.Workplane("XY").box(100, 100, 40).translate((0, 0, 39))))
    head = (cq.Workplane("XY").sphere(9).translate((40, 0, 24))
            .union(cq.Workplane("YZ").circle(5).extrude(10).translate((28, 0, 22))))
    return _solid(belly), _solid(legs), _solid(shell), _solid(head)


@lru_cache(maxsize=None)
def _vase_shape():
    cq = _cq()
    cut_base = cq.Workplane("XY").box(100, 100, 100).translate((0, 0, 50))
    outer = (cq.Workplane("XY").sphere(28).translate((0, 0, 24)).intersect(cut_base)
             .union(cq.Workplane("XY").circle(10).extrude(16).translate((0, 0, 40)))
             .union(cq.Workplane("XY").circle(13).circle(7).extrude(3).translate((0, 0, 53))))
    inner = (cq.Workplane("XY").sphere(25).translate((0, 0, 24))
             .intersect(cq.Workplane("XY").box(100, 100, 100).translate((0, 0, 53)))
             .union(cq.Workplane("XY").circle(7).extrude(30).translate((0, 0, 35))))
    return _solid(outer.cut(inner))


def get(name):
    """The example `name` (see NAMES)."""
    from .options import ComponentSpec, Options, PartSpec
    if name == "figurine":
        a, b = _figurine_shapes()
        return Example(name, "two-colour figurine: feet, body halves, neck and a head wider than the "
                             "neck; 16 layers at 3 mm; optimum 3 casts",
                       [PartSpec(a, "resin_black", "left half"), PartSpec(b, "resin_white", "right half")],
                       options=Options(sheet_thickness=3.0))
    if name == "headset":
        band, left, right = _headset_shapes()
        comps = [ComponentSpec("speaker_left", "speaker28", (-41.0, 0.0, -20.0), (1.0, 0.0, 0.0)),
                 ComponentSpec("speaker_right", "speaker28", (41.0, 0.0, -20.0), (-1.0, 0.0, 0.0))]
        return Example(name, "headset: rigid resin headband, soft silicone ear pads in two colours with "
                             "a speaker28 in each; 34 layers at 3 mm",
                       [PartSpec(band, "resin_black", "headband"), PartSpec(left, "silicone_blue", "left pad"),
                        PartSpec(right, "silicone_red", "right pad")],
                       components=comps, options=Options(sheet_thickness=3.0))
    if name == "turtle":
        belly, legs, shell, head = _turtle_shapes()
        return Example(name, "multi-colour silicone turtle: shell, belly plate, head and four legs in "
                             "four silicones; 16 layers at 3 mm",
                       [PartSpec(belly, "silicone_soft_white", "belly"), PartSpec(legs, "silicone_firm_black", "legs"),
                        PartSpec(shell, "silicone_green", "shell"), PartSpec(head, "silicone_yellow", "head")],
                       options=Options(sheet_thickness=3.0))
    if name == "vase":
        return Example(name, "plaster vase with a bulb wider than its neck: the trapped inside of the bulb "
                             "is filled with beeswax; 19 layers at 3 mm",
                       [PartSpec(_vase_shape(), "plaster", "vase")], options=Options(sheet_thickness=3.0))
    raise InputError(f"unknown example '{name}'", "use one of: " + ", ".join(NAMES))


def layered(name, options=None, progress=None):
    """Load and slice the example -> model.Layered."""
    from . import layering
    from .progress import NULL
    ex = get(name)
    opts = (options or ex.options).checked()
    progress = progress or NULL
    models = layering.load_parts(ex.parts, opts, progress)
    return layering.make_instance(models, ex.brushes, ex.components, opts, progress)
