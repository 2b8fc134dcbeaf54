"""Whole molds of random unions of boxes and faceted spheres, and of exact
boxes, cylinders and spheres, with any number of parts and materials and
several sheet thicknesses and kerfs: every build either completes with
valid, closed solids for every laser part (for meshes, each of volume
profile area x thickness), or fails with a StackMoldError. Seeds here once
gave a sheet whose holes touch at a point (an invalid OCCT face), a prop
narrower than the kerf, a prop whose vents overlap, and an OCCT crash in
the kerf offset of a small round hole."""

import random

import numpy as np
import pytest

from StackMold.core import pipeline, readback
from StackMold.core.errors import StackMoldError
from StackMold.core.occ import solids as S

from meshes import box  # tests/core is on sys.path

MATERIALS = ["resin_black", "resin_white", "silicone_red", "plaster"]
# a spread of seeds, and the ones that found the two bugs above
SEEDS = list(range(0, 24)) + [81, 98, 163, 252, 272, 392, 796, 901]


def sphere(r, n, m):
    """A UV sphere of n segments and m rings standing on z = 0."""
    th = np.linspace(0, np.pi, m + 1)
    ph = np.linspace(0, 2 * np.pi, n, endpoint=False)
    V = [(0, 0, r)] + [(r * np.sin(t) * np.cos(p), r * np.sin(t) * np.sin(p), r * np.cos(t))
                       for t in th[1:-1] for p in ph] + [(0, 0, -r)]
    V = np.array(V) + (0, 0, r)
    F = [(0, 1 + j, 1 + (j + 1) % n) for j in range(n)]
    for i in range(m - 2):
        for j in range(n):
            a, b = 1 + i * n + j, 1 + i * n + (j + 1) % n
            F += [(a, a + n, b + n), (a, b + n, b)]
    last, base = len(V) - 1, 1 + (m - 2) * n
    F += [(last, base + (j + 1) % n, base + j) for j in range(n)]
    return V, np.array(F)


def random_parts(seed):
    rng = random.Random(seed)
    specs = []
    for i in range(rng.randint(1, 5)):
        x0, y0, z0 = rng.uniform(0, 30), rng.uniform(0, 30), rng.uniform(0, 20)
        if rng.random() < 0.5:
            V, F = box(x0, y0, z0, x0 + rng.uniform(2, 25), y0 + rng.uniform(2, 25), z0 + rng.uniform(2, 20))
        else:
            V, F = sphere(rng.uniform(3, 15), rng.randint(8, 40), rng.randint(6, 20))
            V = V + (x0, y0, z0)
        specs.append(pipeline.PartSpec((V, F), rng.choice(MATERIALS), f"p{i}"))
    o = pipeline.Options(sheet_thickness=rng.choice([1.5, 2.0, 3.0]), time_limit=2.0,
                         kerf=rng.choice([0.0, 0.1, 0.2]))
    return specs, o


@pytest.mark.parametrize("seed", SEEDS)
def test_random_mold_parts_are_valid_solids(seed, tmp_path):
    specs, o = random_parts(seed)
    try:
        layered = pipeline.make_instance(pipeline.load_parts(specs, o), options=o)
        plan = pipeline.plan(layered.instance, o)
        mold = pipeline.make_parts(plan, layered, o)
        pipeline.write_outputs(mold, plan, o, str(tmp_path / "out"), step=False)
    except StackMoldError as exc:
        assert exc.cause and exc.fix
        return
    assert pipeline.verify(plan).ok
    back = readback.check_build(str(tmp_path / "out"), plan)     # the files say what the plan says
    assert back.ok, back.describe()
    for p in mold.laser_parts():
        assert S.is_closed_solid(p.shape), p.id
        area = p.profile.flat.area if p.profile.flat is not None else S.area(p.profile.face)
        assert S.volume(p.shape) == pytest.approx(area * p.profile.thickness, rel=1e-6, abs=1e-9), p.id


def random_solids(seed):
    """Exact boxes, cylinders and spheres (cadquery), the B-rep path."""
    import cadquery as cq
    rng = random.Random(seed)
    specs = []
    for i in range(rng.randint(1, 4)):
        x0, y0, z0 = rng.uniform(0, 30), rng.uniform(0, 30), rng.uniform(0, 15)
        k = rng.random()
        if k < 0.33:
            w = cq.Workplane().box(rng.uniform(3, 25), rng.uniform(3, 25), rng.uniform(3, 20), centered=False)
        elif k < 0.66:
            w = cq.Workplane().cylinder(rng.uniform(3, 20), rng.uniform(2, 12), centered=(True, True, False))
        else:
            w = cq.Workplane().sphere(rng.uniform(3, 12)).translate((0, 0, 12))
        specs.append(pipeline.PartSpec(w.translate((x0, y0, z0)).val().wrapped, rng.choice(MATERIALS), f"p{i}"))
    o = pipeline.Options(sheet_thickness=rng.choice([2.0, 3.0]), time_limit=2.0, kerf=rng.choice([0.0, 0.1]))
    return specs, o


# seed 11 has a sheet with a small round hole on which OCCT's 2D offset
# (the kerf) crashed the process
@pytest.mark.parametrize("seed", list(range(0, 8)) + [11])
def test_random_exact_molds_build(seed, tmp_path):
    specs, o = random_solids(seed)
    layered = pipeline.make_instance(pipeline.load_parts(specs, o), options=o)
    plan = pipeline.plan(layered.instance, o)
    assert pipeline.verify(plan).ok
    mold = pipeline.make_parts(plan, layered, o)
    res = pipeline.write_outputs(mold, plan, o, str(tmp_path / "out"), step=False)
    assert res.report["laser"]["stock_sheets"] >= 1
    back = readback.check_build(res.out_dir, plan)
    assert back.ok, back.describe()
    for p in mold.laser_parts():
        assert S.is_closed_solid(p.shape), p.id
