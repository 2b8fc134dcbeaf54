"""Mesh reading, checking and repair."""

import struct
import zipfile
from pathlib import Path

import numpy as np
import pytest

from StackMold.core import meshio
from StackMold.core.errors import InputError

from public_models import MODELS  # tests/data/models; tests/core is on sys.path


def box_mesh(x0=0, y0=0, z0=0, x1=10, y1=10, z1=10):
    V = np.array([[x, y, z] for z in (z0, z1) for y in (y0, y1) for x in (x0, x1)], dtype=float)
    F = np.array([[0, 2, 1], [1, 2, 3], [4, 5, 6], [5, 7, 6], [0, 1, 4], [1, 5, 4],
                  [2, 6, 3], [3, 6, 7], [0, 4, 2], [2, 4, 6], [1, 3, 5], [3, 7, 5]])
    return V, F


def write_binary_stl(path, V, F):
    with open(path, "wb") as f:
        f.write(b"\0" * 80 + struct.pack("<I", len(F)))
        for t in F:
            f.write(struct.pack("<12fH", 0, 0, 0, *V[t].ravel(), 0))


def write_ascii_stl(path, V, F):
    lines = ["solid test"]
    for t in F:
        lines += ["  facet normal 0 0 0", "    outer loop"]
        lines += [f"      vertex {x:.6e} {y:.6e} {z:.6e}" for x, y, z in V[t]]
        lines += ["    endloop", "  endfacet"]
    Path(path).write_text("\n".join(lines + ["endsolid test"]))


def same_surface(m, V, F):
    a = np.sort(np.round(m.vertices[m.triangles], 6).reshape(-1, 9), axis=0)
    b = np.sort(np.round(V[F], 6).reshape(-1, 9), axis=0)
    return m.triangles.shape == F.shape and np.allclose(a, b)


def test_stl_binary_and_ascii(tmp_path):
    V, F = box_mesh()
    write_binary_stl(tmp_path / "b.stl", V, F)
    write_ascii_stl(tmp_path / "a.stl", V, F)
    for name in ("a.stl", "b.stl"):
        m = meshio.read_mesh(tmp_path / name)
        assert len(m.vertices) == 8 and len(m.triangles) == 12   # welded
        assert same_surface(m, V, F)
        rep = meshio.check_mesh(m)
        assert rep.closed_manifold and not rep.inverted and rep.intersecting_pairs == 0
        assert meshio.signed_volume(m) == pytest.approx(1000.0)


def test_obj_ply_3mf(tmp_path):
    V, F = box_mesh()
    obj = ["v %g %g %g" % tuple(v) for v in V] + ["f %d/1 %d %d" % tuple(t + 1) for t in F]
    (tmp_path / "m.obj").write_text("\n".join(obj))
    head = f"ply\nformat ascii 1.0\nelement vertex 8\nproperty float x\nproperty float y\nproperty float z\n" \
           f"element face 12\nproperty list uchar int vertex_indices\nend_header\n"
    (tmp_path / "a.ply").write_text(head + "\n".join("%g %g %g" % tuple(v) for v in V) + "\n"
                                    + "\n".join("3 %d %d %d" % tuple(t) for t in F) + "\n")
    bhead = head.replace("ascii", "binary_little_endian").encode()
    body = V.astype("<f4").tobytes() + b"".join(struct.pack("<B3i", 3, *t) for t in F)
    (tmp_path / "b.ply").write_bytes(bhead + body)
    verts = "".join(f'<vertex x="{x}" y="{y}" z="{z}"/>' for x, y, z in V)
    tris = "".join(f'<triangle v1="{a}" v2="{b}" v3="{c}"/>' for a, b, c in F)
    xml = ('<?xml version="1.0"?><model unit="centimeter" xmlns="http://schemas.microsoft.com/3dmanufacturing/core/2015/02">'
           f'<resources><object id="1" type="model"><mesh><vertices>{verts}</vertices><triangles>{tris}</triangles>'
           '</mesh></object></resources><build><item objectid="1"/></build></model>')
    with zipfile.ZipFile(tmp_path / "m.3mf", "w") as z:
        z.writestr("3D/3dmodel.model", xml)
    for name, scale in (("m.obj", 1), ("a.ply", 1), ("b.ply", 1), ("m.3mf", 10)):
        m = meshio.read_mesh(tmp_path / name)
        assert same_surface(m, V * scale, F), name


def test_bad_files_name_the_file(tmp_path):
    V, F = box_mesh()
    write_binary_stl(tmp_path / "cut.stl", V, F)
    data = (tmp_path / "cut.stl").read_bytes()
    (tmp_path / "cut.stl").write_bytes(data[:-30])
    (tmp_path / "empty.stl").write_bytes(b"")
    (tmp_path / "x.xyz").write_text("1 2 3")
    (tmp_path / "bad.ply").write_text("ply\nformat ascii 1.0\nelement vertex 8\nproperty float x\n"
                                      "property float y\nproperty float z\nend_header\n1 2 3\n")
    for name, words in (("cut.stl", "truncated"), ("empty.stl", "empty"), ("x.xyz", "unknown model format"),
                        ("bad.ply", "bad.ply"), ("missing.stl", "cannot read")):
        with pytest.raises(InputError) as err:
            meshio.read_mesh(tmp_path / name)
        assert name in str(err.value) and words in str(err.value)
        assert err.value.fix


def test_open_mesh_is_reported_and_repaired():
    V, F = box_mesh(z1=30)
    m = meshio.Mesh(V, np.delete(F, [2, 3], axis=0))      # the top is open
    rep = meshio.check_mesh(m)
    assert rep.open_edges == 4 and len(rep.open_loops) == 1 and not rep.watertight
    text = rep.problems(*m.bounds, name="box")[0]
    assert "4 open edges" in text and "around z=30 (the top)" in text
    fixed, changes = meshio.repair(m)
    assert meshio.check_mesh(fixed).closed_manifold
    assert any("closed 1 hole" in c for c in changes)
    assert meshio.signed_volume(fixed) == pytest.approx(3000.0)


def test_base_hole_is_located_at_the_base():
    V, F = box_mesh()
    rep = meshio.check_mesh(meshio.Mesh(V, F[2:]))
    assert "around z=0 (the base)" in rep.problems(*meshio.Mesh(V, F).bounds, name="box")[0]


def test_winding_duplicates_and_inversion_repaired():
    V, F = box_mesh()
    G = F.copy()
    G[3] = G[3][::-1]
    m = meshio.Mesh(V, np.vstack([G, G[:1]]))
    rep = meshio.check_mesh(m)
    assert rep.misoriented_edges > 0
    fixed, changes = meshio.repair(m)
    assert meshio.check_mesh(fixed).closed_manifold and len(fixed.triangles) == 12
    assert any("duplicate" in c for c in changes) and any("flipped 1" in c for c in changes)
    inside_out, changes = meshio.repair(meshio.Mesh(V, F[:, ::-1]))
    assert meshio.signed_volume(inside_out) > 0 and any("outward" in c for c in changes)


def test_self_intersection_found():
    V1, F1 = box_mesh()
    V2, F2 = box_mesh(3, 4, 5, 13, 14, 15)
    both = meshio.Mesh(np.vstack([V1, V2]), np.vstack([F1, F2 + 8]))
    pairs, checked = meshio.self_intersections(both)
    assert len(pairs) > 0 and checked == "all"
    assert (pairs[:, 0] < 12).all() and (pairs[:, 1] >= 12).all()
    apart = meshio.Mesh(np.vstack([V1, V2 + 20]), np.vstack([F1, F2 + 8]))
    assert len(meshio.self_intersections(apart)[0]) == 0
    assert meshio.check_mesh(apart).bodies == 2


def test_soup_is_not_repaired():
    rng = np.random.default_rng(1)
    V = rng.random((30, 3))
    m = meshio.Mesh(V, np.arange(30).reshape(10, 3))
    rep = meshio.check_mesh(m)
    assert rep.is_soup and "triangle soup" in rep.problems(*m.bounds, name="s")[0]


@pytest.mark.skipif(not MODELS.is_dir(), reason="shared models folder not present")
@pytest.mark.parametrize("name", ["teapot.stl", "bunny.ply", "suzanne.ply", "20mm-xyz-cube.stl",
                                  "multibody.stl", "busted.STL", "soup.stl"])
def test_public_meshes_read_and_check(name):
    m = meshio.read_mesh(MODELS / name)
    assert len(m.triangles) > 0 and np.isfinite(m.vertices).all()
    rep = meshio.check_mesh(m)
    if name in ("teapot.stl", "bunny.ply", "suzanne.ply"):
        assert rep.open_edges > 0
    if name == "bunny.ply":
        assert "lowest y" in rep.problems(*m.bounds, name="bunny")[0]
    if name == "multibody.stl":
        assert rep.bodies == 2
    if name == "soup.stl":
        assert rep.is_soup


def _reference_labels(a, b, n):
    """Plain union-find: the smallest node of each component."""
    up = list(range(n))

    def root(x):
        while up[x] != x:
            up[x] = up[up[x]]
            x = up[x]
        return x

    for x, y in zip(a.tolist(), b.tolist()):
        rx, ry = root(x), root(y)
        if rx != ry:
            up[max(rx, ry)] = min(rx, ry)
    return np.array([root(x) for x in range(n)])


def test_component_labels_are_the_smallest_node():
    rng = np.random.default_rng(7)
    for n in (1, 7, 300, 5000):
        for m in (0, n // 2 + 1, 2 * n):
            a, b = rng.integers(0, n, m), rng.integers(0, n, m)
            lab = meshio._labels(a, b, n)
            assert np.array_equal(lab, _reference_labels(a, b, n))
    # a long chain in scrambled order, and one numbered against itself
    n = 2000
    p = np.random.default_rng(3).permutation(n)
    assert not meshio._labels(p[:-1], p[1:], n).any()
    assert not meshio._labels(np.arange(n - 1, 0, -1), np.arange(n - 2, -1, -1), n).any()
    # Two boxes apart: two bodies, numbered in order of their first triangle.
    V = np.array([[x, y, z] for z in (0, 1) for y in (0, 1) for x in (0, 1)], dtype=float)
    F = np.array([[0, 2, 1], [1, 2, 3], [4, 5, 6], [5, 7, 6], [0, 1, 4], [1, 5, 4],
                  [2, 6, 3], [3, 6, 7], [0, 4, 2], [2, 4, 6], [1, 3, 5], [3, 7, 5]])
    m = meshio.Mesh(np.vstack([V + 5, V]), np.vstack([F + 8, F]))
    assert m.bodies().tolist() == [0] * 12 + [1] * 12
    assert meshio.Mesh(V, F).bodies().tolist() == [0] * 12
