"""Whole molds of random unions of boxes and faceted spheres (any number of
parts and materials, several sheet thicknesses and kerfs): every build
either completes with valid, closed solids for every laser part, whose
volume is its profile's area times the thickness, or fails with a
StackMoldError. Some seeds once gave a sheet whose holes touch at a point
(an invalid OCCT face), a prop narrower than the kerf, or a prop whose
vents overlap."""

import random

import numpy as np
import pytest

from StackMold.core import pipeline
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
    for p in mold.laser_parts():
        assert S.is_closed_solid(p.shape), p.id
        area = p.profile.flat.area if p.profile.flat is not None else S.area(p.profile.face)
        assert S.volume(p.shape) == pytest.approx(area * p.profile.thickness, rel=1e-6, abs=1e-9), p.id
