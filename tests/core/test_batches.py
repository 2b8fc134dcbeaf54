"""Minimum batches (castability rule 1, min_batch_ml): no cast of a few
drops where the mold can do better (StackMold.core.batches)."""

import numpy as np
import pytest

from StackMold.core import batches, pipeline, planner
from StackMold.core.castability import narrow
from StackMold.core.pipeline import PartSpec
from StackMold.core.progress import NULL
from StackMold.core.relations import Relations

import meshes  # tests/core is on sys.path


def _cylinder(r, z0, z1, n=48):
    a = 2 * np.pi * np.arange(n) / n
    V = [[r * np.cos(t), r * np.sin(t), z] for z in (z0, z1) for t in a] + [[0, 0, z0], [0, 0, z1]]
    F = []
    for i in range(n):
        j = (i + 1) % n
        F += [(i, j, n + j), (i, n + j, n + i), (2 * n, j, i), (2 * n + 1, n + i, n + j)]
    return np.array(V, float), np.array(F)


def _build(parts, **kw):
    o = pipeline.Options(time_limit=5.0, **kw)
    models = pipeline.load_parts(parts, o)
    layered = pipeline.make_instance(models, options=o)
    plan = pipeline.plan(layered.instance, o, NULL)
    return layered, plan


def _casts_ml(plan):
    inst = plan.instance
    emap = inst.element_map()
    return [(s["material"], sum(emap[i].polygon.area for i in s["elements"]) * inst.sheet_thickness / 1000 * 1.15)
            for s in plan.steps if s.get("op") == "cast"]


def _cap_parts():
    # a 2 mm silicone band round the top of a resin body, like a brushed
    # teapot lid: the silicone part is larger, the body overrides most of it
    cap = meshes.box(-7, -7, 12, 7, 7, 18)
    body = meshes.box(-5, -5, 0, 5, 5, 18)
    return [PartSpec(cap, "silicone_red", "cap"), PartSpec(body, "resin_white", "body")]


def test_a_band_of_silicone_below_a_batch_becomes_the_body():
    layered, plan = _build(_cap_parts())
    inst = plan.instance
    # 2 layers of a 96 mm^2 band, 0.66 ml with spillage: no batch of silicone anywhere
    assert {e.material for e in inst.elements()} == {"resin_white"}
    assert not plan.summary.get("small_casts")
    assert all(ml >= 1.0 for _, ml in _casts_ml(plan))
    (a,) = inst.extra["small_regions"]
    assert a["material"] == "silicone_red" and a["into"] == "resin_white" and a["ml"] == pytest.approx(0.662, abs=0.01)
    assert any("silicone_red" in w and "minimum batch" in w for w in layered.warnings)
    assert pipeline.verify(plan).ok


def test_the_band_stays_when_the_batch_is_smaller():
    layered, plan = _build(_cap_parts(), min_batch_ml=0.5)
    assert {e.material for e in plan.instance.elements()} == {"resin_white", "silicone_red"}
    assert "small_regions" not in plan.instance.extra


def test_a_whole_part_below_a_batch_stays_and_is_reported():
    # a 6 x 6 x 6 mm bead of its own at the top of the body: the maker mixes
    # the minimum batch for it (legal, reported)
    body = meshes.box(-8, -8, 0, 8, 8, 18)
    bead = meshes.box(-3, -3, 12, 3, 3, 18)
    layered, plan = _build([PartSpec(body, "resin_white", "body"), PartSpec(bead, "silicone_red", "bead")])
    assert "silicone_red" in {e.material for e in plan.instance.elements()}
    assert "small_regions" not in plan.instance.extra
    assert plan.summary.get("small_casts")
    assert pipeline.verify(plan).ok


@pytest.mark.parametrize("wall", [0.5, 0.8])
@pytest.mark.parametrize("core", ["beeswax", "silicone_red"])
def test_thin_walled_tube_around_a_core(wall, core):
    tube = meshes.tube(10.0, 10.0 - wall, 0.0, 36.0)
    layered, plan = _build([PartSpec(tube, "resin_black", "tube"), PartSpec(_cylinder(10.0 - wall, 0.0, 36.0), core, "core")])
    inst = plan.instance
    assert not plan.summary.get("small_casts")
    assert all(ml >= 1.0 for _, ml in _casts_ml(plan))
    assert not [e.id for e in inst.elements() if narrow(e.polygon, 1.0)]
    # the wall cannot be cut at min_feature 1 mm: the warning names the part
    assert any("part 'tube'" in w and "gone" in w and core in w for w in layered.warnings)
    assert pipeline.verify(plan).ok


def test_small_casts_of_one_material_are_merged():
    # one resin block 10 x 10 x 12 mm: layer by layer it is four casts of
    # 0.35 ml; joined they are one batch
    o = pipeline.Options()
    models = pipeline.load_parts([PartSpec(meshes.box(0, 0, 0, 10, 10, 12), "resin_white", "block")], o)
    inst = pipeline.make_instance(models, options=o).instance
    rel = Relations(inst)
    base = planner.baseline(rel)
    assert len(base) == 4
    merged = batches.merge_small_casts(rel, base, 1.0, 0.15)
    assert len(merged) == 1 and merged[0].X == rel.full
    # nothing to do when every cast is a batch
    assert len(batches.merge_small_casts(rel, base, 0.3, 0.15)) == 4


@pytest.mark.parametrize("wall,min_feature", [(0.5, 0.4), (0.8, 0.5)])
def test_thin_wall_kept_at_a_finer_feature_size_is_one_cast(wall, min_feature):
    """A laser that cuts the wall: its sections and the core's, each simplified
    on its own, overhang each other by hundredths of a millimetre from layer
    to layer; aligned, the wall and the core are one cast each, not a cast
    per layer or two of a fraction of a millimetre."""
    tube = meshes.tube(10.0, 10.0 - wall, 0.0, 36.0)
    layered, plan = _build([PartSpec(tube, "resin_black", "tube"),
                            PartSpec(_cylinder(10.0 - wall, 0.0, 36.0), "beeswax", "core")], min_feature=min_feature)
    inst = plan.instance
    assert {e.material for e in inst.elements()} == {"resin_black", "beeswax"}
    assert plan.summary["casts"] == 2
    assert all(ml >= 1.0 for _, ml in _casts_ml(plan))
    assert not [e.id for e in inst.elements() if narrow(e.polygon, min_feature)]
    assert pipeline.verify(plan).ok
