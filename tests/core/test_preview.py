"""The cast preview: stair-stepped solids per material, and the deviation
of the cast from the original surface."""

import numpy as np
import pytest

from StackMold.core import pipeline, preview
from StackMold.core.occ import preview_solids as ps


def layered(shapes, t, **opts):
    o = pipeline.Options(sheet_thickness=t, **opts).checked()
    specs = [pipeline.PartSpec(s, m, m) for s, m in shapes]
    return pipeline.make_instance(pipeline.load_parts(specs, o), options=o)


def box(x0, y0, z0, x1, y1, z1):
    from OCP.BRepPrimAPI import BRepPrimAPI_MakeBox
    from OCP.gp import gp_Pnt
    return BRepPrimAPI_MakeBox(gp_Pnt(x0, y0, z0), gp_Pnt(x1, y1, z1)).Shape()


def sphere(r):
    from OCP.BRepPrimAPI import BRepPrimAPI_MakeSphere
    return BRepPrimAPI_MakeSphere(r).Shape()


def test_box_aligned_with_layers_is_cast_exactly():
    L = layered([(box(0, 0, 0, 20, 10, 12), "resin_black")], 3.0)
    dev = preview.deviation(L)
    assert dev.samples > 0
    assert dev.max_mm < 1e-6 and dev.mean_mm < 1e-6
    [(mat, color, shape)] = preview.cast_solids(L)
    assert mat == "resin_black" and color.startswith("#")
    assert ps.is_valid(shape) and ps.solid_count(shape) == 1
    assert ps.volume(shape) == pytest.approx(20 * 10 * 12, rel=1e-6)


def test_sphere_deviation_shrinks_with_thinner_sheets():
    r = 15.0
    devs, centres = {}, {}
    for t in (3.0, 1.5, 0.75):
        L = layered([(sphere(r), "resin_black")], t)
        devs[t] = preview.deviation(L)
        centres[t] = np.array(L.translation)    # the sphere's centre in the mold frame
        [(_, _, shape)] = preview.cast_solids(L)
        assert ps.is_valid(shape) and ps.solid_count(shape) == 1
        # Stair-stepped, but close to the sphere's volume.
        assert ps.volume(shape) == pytest.approx(4 / 3 * np.pi * r ** 3, rel=0.1)
    assert devs[3.0].max_mm > devs[1.5].max_mm > devs[0.75].max_mm > 0
    assert devs[3.0].mean_mm > devs[1.5].mean_mm > devs[0.75].mean_mm > 0
    # Near the poles the step is at most one sheet away, and a flat cap
    # sits about half a sheet from the surface.
    for t, dev in devs.items():
        assert dev.max_mm <= t + 1e-6
        assert dev.max_mm >= 0.25 * t
        # The worst point is a sample of the original surface.
        assert np.linalg.norm(np.array(dev.where) - centres[t]) == pytest.approx(r, abs=0.1)


def test_points_far_off_the_surface_deviate_by_their_distance():
    L = layered([(box(0, 0, 0, 20, 10, 12), "resin_black")], 3.0)
    pts = [(10, 5, 12), (10, -2, 6), (25, 5, 6), (10, 5, 12.5)]
    dev = preview.deviation(L, points=pts)
    assert dev.max_mm == pytest.approx(5.0, abs=1e-6)
    assert dev.where == (25.0, 5.0, 6.0)
    assert dev.mean_mm == pytest.approx((0 + 2 + 5 + 0.5) / 4, abs=1e-6)


def test_two_materials_and_the_dissolvable_fill():
    a, b = box(0, 0, 0, 10, 10, 9), box(10, 0, 0, 20, 10, 9)
    L = layered([(a, "resin_black"), (b, "silicone_blue")], 3.0)
    sol = preview.cast_solids(L)
    assert [m for m, _, _ in sol] == ["resin_black", "silicone_blue"]
    for _, _, s in sol:
        assert ps.volume(s) == pytest.approx(900, rel=1e-6)
    # The shared face between the two materials is reproduced: no deviation.
    assert preview.deviation(L).max_mm < 1e-6
    assert preview.beside_offset(L) > 20


def test_vase_leaves_out_the_beeswax():
    from StackMold.core import examples
    L = examples.layered("vase")
    mats = [m for m, _, _ in preview.cast_solids(L)]
    assert mats == ["plaster"]
    assert any(L.instance.is_dissolvable(e.material) for e in L.instance.elements())


def test_surface_buried_in_a_later_part_is_not_measured():
    # The later part overrides the earlier one where they overlap: the first
    # box's face at x = 20 lies inside the second and is not cast.
    a, b = box(0, 0, 0, 20, 10, 9), box(10, 0, 0, 30, 10, 9)
    L = layered([(a, "resin_black"), (b, "silicone_blue")], 3.0)
    dev = preview.deviation(L)
    assert dev.max_mm < 1e-6
    pts = preview.surface_samples(L)
    assert not np.any((np.abs(pts[:, 0] - L.translation[0] - 20) < 1e-6) & (pts[:, 1] > L.translation[1] + 0.5)
                      & (pts[:, 1] < L.translation[1] + 9.5))
    vols = {m: ps.volume(s) for m, _, s in preview.cast_solids(L)}
    assert vols == pytest.approx({"resin_black": 900, "silicone_blue": 1800}, rel=1e-6)
