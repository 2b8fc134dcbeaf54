"""The vectorised mesh slicer."""

import numpy as np
import pytest
import shapely
from shapely.geometry import Point, box

from StackMold.core import meshio, slicer


def box_mesh(x0=0, y0=0, z0=0, x1=10, y1=10, z1=10):
    V = np.array([[x, y, z] for z in (z0, z1) for y in (y0, y1) for x in (x0, x1)], dtype=float)
    F = np.array([[0, 2, 1], [1, 2, 3], [4, 5, 6], [5, 7, 6], [0, 1, 4], [1, 5, 4],
                  [2, 6, 3], [3, 6, 7], [0, 4, 2], [2, 4, 6], [1, 3, 5], [3, 7, 5]])
    return V, F


def uv_sphere(r=10.0, n=48, center=(0, 0, 0)):
    th = np.linspace(0, np.pi, n + 1)[1:-1]
    ph = np.linspace(0, 2 * np.pi, 2 * n, endpoint=False)
    V = [[0, 0, r]] + [[r * np.sin(t) * np.cos(p), r * np.sin(t) * np.sin(p), r * np.cos(t)]
                       for t in th for p in ph] + [[0, 0, -r]]
    V = np.array(V) + center
    m = 2 * n
    F = []
    for j in range(m):
        F.append([0, 1 + j, 1 + (j + 1) % m])
    for i in range(len(th) - 1):
        for j in range(m):
            a, b = 1 + i * m + j, 1 + i * m + (j + 1) % m
            c, d = a + m, b + m
            F += [[a, c, b], [b, c, d]]
    last = len(V) - 1
    base = 1 + (len(th) - 1) * m
    for j in range(m):
        F.append([base + j, last, base + (j + 1) % m])
    return V, np.array(F)


def mesh(V, F):
    return meshio.Mesh(V, F)


def test_box_sections():
    V, F = box_mesh(0, 0, 0, 10, 20, 9)
    s = slicer.slice_mesh(mesh(V, F), [1.5, 4.5, 7.5, 9.5, -1.0])
    for k in range(3):
        p = s.polygons[k]
        assert len(p.geoms) == 1 and p.is_valid
        assert p.symmetric_difference(box(0, 0, 10, 20)).area < 1e-9
        assert p.geoms[0].exterior.is_ccw    # outward mesh -> counter-clockwise outline
    assert s.polygons[3].is_empty and s.polygons[4].is_empty
    assert not s.fallback_planes


def test_sphere_area_and_unsorted_planes():
    V, F = uv_sphere(10.0, 64)
    m = mesh(V, F)
    assert meshio.check_mesh(m).closed_manifold
    z = np.array([5.0, -3.0, 0.5, 9.0])
    s = slicer.slice_mesh(m, z)
    for zi, p in zip(z, s.polygons):
        assert p.area == pytest.approx(np.pi * (100 - zi * zi), rel=0.03)
        assert len(p.geoms) == 1 and len(p.geoms[0].interiors) == 0


def test_plane_through_vertices():
    V, F = box_mesh(0, 0, 0, 10, 10, 10)
    V2, F2 = box_mesh(2, 2, 10, 8, 8, 20)      # a tower standing on the box
    s = slicer.slice_mesh(mesh(np.vstack([V, V2]), np.vstack([F, F2 + 8])), [0.0, 10.0, 20.0])
    # A vertex on the plane counts as above: the section is the solid just below.
    assert s.polygons[0].is_empty
    assert s.polygons[1].area == pytest.approx(100.0)
    assert s.polygons[2].area == pytest.approx(36.0)
    assert all(p.is_valid for p in s.polygons)


def test_hollow_box_gives_polygon_with_hole():
    Vo, Fo = box_mesh(0, 0, 0, 20, 20, 20)
    Vi, Fi = box_mesh(5, 5, 5, 15, 15, 15)
    V = np.vstack([Vo, Vi])
    F = np.vstack([Fo, Fi[:, ::-1] + 8])     # inner surface faces inward
    s = slicer.slice_mesh(mesh(V, F), [2.0, 10.0])
    assert s.polygons[0].area == pytest.approx(400.0)
    ring = s.polygons[1]
    assert len(ring.geoms) == 1 and len(ring.geoms[0].interiors) == 1
    assert ring.area == pytest.approx(300.0)
    assert not ring.contains(Point(10, 10))


def test_nested_islands_even_odd():
    # A box inside a hollow box's cavity: outline, hole, island.
    Vo, Fo = box_mesh(0, 0, 0, 30, 30, 30)
    Vi, Fi = box_mesh(5, 5, 5, 25, 25, 25)
    Vc, Fc = box_mesh(10, 10, 10, 20, 20, 20)
    m = mesh(np.vstack([Vo, Vi, Vc]), np.vstack([Fo, Fi[:, ::-1] + 8, Fc + 16]))
    p = slicer.slice_mesh(m, [15.0]).polygons[0]
    assert len(p.geoms) == 2 and p.area == pytest.approx(900 - 400 + 100)
    assert p.contains(Point(15, 15)) and not p.contains(Point(7, 7))


def test_overlapping_bodies_are_united():
    V1, F1 = box_mesh(0, 0, 0, 10, 10, 10)
    V2, F2 = box_mesh(5, 0, 0, 15, 10, 10)
    p = slicer.slice_mesh(mesh(np.vstack([V1, V2]), np.vstack([F1, F2 + 8])), [5.0]).polygons[0]
    assert p.is_valid and p.area == pytest.approx(150.0) and len(p.geoms) == 1


def test_open_mesh_falls_back_per_plane():
    V, F = uv_sphere(10.0, 24)
    c = V[F].mean(axis=1)
    keep = np.linalg.norm(c - [10, 0, 0], axis=1) > 3.0      # a hole on the side, at z = 0
    s = slicer.slice_mesh(mesh(V, F[keep]), [5.0, 0.0])
    assert s.fallback_planes == [1]
    assert s.polygons[0].area == pytest.approx(np.pi * 75, rel=0.03)
    assert s.polygons[1].is_valid


def test_segments_keep_their_triangles():
    V, F = box_mesh()
    s = slicer.slice_mesh(mesh(V, F), [5.0])
    side = s.segments(0, triangles=[10, 11])      # the x = 10 side
    assert len(side) == 2 and np.allclose(side[:, :, 0], 10.0)
    assert len(s.segments(0)) == 8


def test_agrees_with_exact_section():
    import cadquery as cq
    from StackMold.core.occ import section, shapes
    solid = (cq.Workplane("XY").box(40, 30, 20).faces(">Z").workplane().hole(12)
             .edges("|Z").fillet(4)).val().wrapped
    V, F, _ = shapes.tessellate(solid, 0.01)
    m = meshio.weld(mesh(V, F))
    assert meshio.check_mesh(m, intersections=False).closed_manifold
    z = [-7.0, 0.3, 6.0]
    secs = slicer.slice_mesh(m, z)
    for zi, p in zip(z, secs.polygons):
        exact = section.section(solid, zi, 0.01).multipolygon
        assert len(exact.geoms) == 1 and len(exact.geoms[0].interiors) == 1
        assert p.symmetric_difference(exact).area < 0.01 * exact.length


def torus_mesh(R=30.0, r=10.0, n_major=120, n_minor=60):
    u = np.linspace(0, 2 * np.pi, n_major, endpoint=False)
    v = np.linspace(0, 2 * np.pi, n_minor, endpoint=False)
    uu, vv = np.meshgrid(u, v, indexing="ij")
    V = np.stack([(R + r * np.cos(vv)) * np.cos(uu), (R + r * np.cos(vv)) * np.sin(uu), r * np.sin(vv)], -1)
    i, j = np.meshgrid(np.arange(n_major), np.arange(n_minor), indexing="ij")
    a = i * n_minor + j
    b = ((i + 1) % n_major) * n_minor + j
    c = ((i + 1) % n_major) * n_minor + (j + 1) % n_minor
    d = i * n_minor + (j + 1) % n_minor
    F = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])
    return V.reshape(-1, 3), F


def test_rings_of_many_planes_nest_only_within_their_plane():
    # Every plane of a torus is an annulus; the rings of all planes lie on
    # top of each other in x, y, and each must find its own hole only.
    R, r = 30.0, 10.0
    z = np.linspace(-9.0, 9.0, 37)
    s = slicer.slice_mesh(mesh(*torus_mesh(R, r)), z)
    assert s.fallback_planes == []
    for h, p in zip(z, s.polygons):
        assert len(p.geoms) == 1 and len(p.geoms[0].interiors) == 1 and p.is_valid
        w = np.sqrt(r * r - h * h)
        assert p.area == pytest.approx(4 * np.pi * R * w, rel=0.02)
        assert not p.contains(Point(0, 0)) and p.contains(Point(R, 0))


def test_edge_keyed_cut_points_give_the_same_sections(monkeypatch):
    V, F = torus_mesh()
    Vo, Fo = box_mesh(-50, -50, -12, 50, 50, 12)
    VV, FF = np.vstack([Vo, V]), np.vstack([Fo, F[:, ::-1] + 8])     # a torus-shaped cavity in a block
    z = np.linspace(-11.0, 11.0, 12)
    a = slicer.slice_mesh(mesh(VV, FF), z)
    monkeypatch.setattr(slicer, "_PAIR_KEY_LIMIT", 0.0)
    b = slicer.slice_mesh(mesh(VV, FF), z)
    for p, q in zip(a.polygons, b.polygons):
        assert p.is_valid and p.symmetric_difference(q).area < 1e-9
    assert a.polygons[0].area == pytest.approx(100 * 100)
    assert a.polygons[6].area < 100 * 100 - 1000
    assert np.array_equal(a.seg_triangle, b.seg_triangle)
