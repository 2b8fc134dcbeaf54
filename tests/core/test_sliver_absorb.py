"""Rule 1 after the brushes: a material piece narrower than min_feature
left by a brush's chord, a lip or a fill goes to the piece of another
material it touches (layering._absorb_slivers), so no element is a sliver."""

import sys
from pathlib import Path

from shapely.geometry import box

from StackMold.core import castability, layering

ROOT = Path(__file__).resolve().parents[2]


def test_a_strip_between_the_chord_and_the_contour_joins_its_neighbour():
    a = box(0, 0, 20, 20)
    strip = box(20, 0, 20.3, 20)          # 0.3 mm of the second material
    pieces, moved = layering._absorb_slivers([("resin_black", a), ("silicone_red", strip)], 1.0)
    assert moved is not None and abs(moved.area - strip.area) < 1e-6
    assert [m for m, _ in pieces] == ["resin_black"]
    assert abs(pieces[0][1].area - 20 * 20.3) < 1e-6
    assert not any(castability.narrow(p, 1.0) for _, p in pieces)


def test_only_the_narrow_part_of_a_piece_moves():
    """A silicone body with a 0.4 mm tail along the resin: the tail joins
    the resin, the body stays silicone."""
    a = box(0, 0, 20, 20)
    body = box(20, 0, 30, 20).union(box(0, 20, 30, 20.4))
    pieces, moved = layering._absorb_slivers([("resin_black", a), ("silicone_red", body)], 1.0)
    assert moved is not None
    areas = sorted((m, round(p.area, 3)) for m, p in pieces)
    assert ("silicone_red", round(10 * 20.4, 3)) in areas or ("silicone_red", 200.0) in areas
    assert any(m == "resin_black" and p.area > 400.0 + 7.0 for m, p in pieces)
    assert not any(castability.narrow(p, 1.0) for _, p in pieces)


def test_a_sliver_touching_nothing_stays():
    a = box(0, 0, 20, 20)
    far = box(40, 0, 40.3, 20)
    pieces, moved = layering._absorb_slivers([("resin_black", a), ("silicone_red", far)], 1.0)
    assert moved is None and len(pieces) == 2


def test_a_painted_teapot_has_no_element_narrower_than_min_feature():
    """The README teapot's top cap as a chord brush left a 0.006 mm resin
    sliver along the chord: the plan then broke rule 1."""
    from StackMold.core import brushes, pipeline
    from StackMold.core.pipeline import Brush, Options, PartSpec
    path = ROOT / "tests" / "data" / "models" / "teapot.stl"
    opts = Options(repair=True)
    parts = pipeline.load_parts([PartSpec(str(path), "resin_black")], opts)
    import numpy as np
    size = float(np.ptp(parts[0].mesh.vertices, axis=0).max())
    opts = opts.with_(scale=100.0 / size)
    parts = pipeline.load_parts([PartSpec(str(path), "resin_black")], opts)
    inst = pipeline.make_instance(parts, [Brush(0, brushes.parse("top:30"), "silicone_red", 2.0, "chord")],
                                  (), opts).instance
    thin = [e.id for e in inst.elements() if castability.narrow(e.polygon, opts.min_feature)]
    assert thin == []
