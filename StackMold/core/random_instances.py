"""Random layered instances that a mold maker could actually face.

Each layer is a grid of square cells. A layer's occupied cells form a blob
(grown from a few seeds, and mostly kept over the layer below so the object
is stacked, not floating); each occupied cell gets a material, often the one
of the cell below or beside it, so materials form columns and patches as in
a real multi-colour part. Elements are the 4-connected same-material patches
of a layer: they partition the layer's cavity and share exact edges.

Empty cells enclosed by the object in a layer would be trapped sheet islands;
they are filled with the dissolvable material (or an object material when
`dissolvable` is off), as the mold model's dissolvable regions prescribe.
"""

import random

from shapely.geometry import box
from shapely.geometry.polygon import orient
from shapely.ops import unary_union

from .materials import DEFAULT
from .model import Instance, Layer, Element, as_polygon

MATERIALS = ("resin_black", "silicone_blue", "silicone_red", "resin_white",
             "silicone_green", "silicone_yellow", "plaster", "silicone_soft_white")
DISSOLVABLE = "beeswax"


def _neighbours(x, y, nx, ny):
    for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1)):
        a, b = x + dx, y + dy
        if 0 <= a < nx and 0 <= b < ny:
            yield a, b


def _grow(rng, nx, ny, fill, prev):
    """Occupied cells of one layer."""
    target = max(1, int(round(fill * nx * ny)))
    if prev:
        # mostly keep the footprint below, with some cells dropped or added
        cells = {c for c in prev if rng.random() < 0.85}
        if not cells:
            cells = {rng.choice(sorted(prev))}
    else:
        cells = {(rng.randrange(nx), rng.randrange(ny))}
    frontier_tries = 0
    while len(cells) < target and frontier_tries < 4 * nx * ny:
        frontier_tries += 1
        x, y = rng.choice(sorted(cells))
        nb = list(_neighbours(x, y, nx, ny))
        cells.add(rng.choice(nb) if nb else (x, y))
    while len(cells) > target + nx * ny // 4:
        cells.discard(rng.choice(sorted(cells)))
    return cells or {(0, 0)}


def _enclosed(cells, nx, ny):
    """Empty cells not 4-connected to the grid border through empty cells."""
    empty = {(x, y) for x in range(nx) for y in range(ny)} - cells
    outside = set()
    stack = [c for c in empty if c[0] in (0, nx - 1) or c[1] in (0, ny - 1)]
    outside.update(stack)
    while stack:
        x, y = stack.pop()
        for c in _neighbours(x, y, nx, ny):
            if c in empty and c not in outside:
                outside.add(c)
                stack.append(c)
    return empty - outside


def random_instance(seed=0, layers=6, grid=(3, 3), materials=2, fill=0.7,
                    coherence=0.6, cell=5.0, thickness=3.0, margin=5.0,
                    dissolvable=True, library=DEFAULT):
    """A random valid layered instance (deterministic for a seed).

    layers: number of layers; grid: cells per layer (nx, ny); materials:
    how many object materials (<= len(MATERIALS)); fill: occupied fraction
    of the grid per layer; coherence: chance that a cell copies the material
    of the cell below or beside it."""
    rng = random.Random(seed)
    nx, ny = grid
    mats = list(MATERIALS[:max(1, min(materials, len(MATERIALS)))])
    prev_cells = None
    prev_mat = {}
    out_layers = []
    n = 0
    for k in range(layers):
        cells = _grow(rng, nx, ny, fill, prev_cells)
        mat = {}
        for c in sorted(cells):
            r = rng.random()
            if c in prev_mat and r < coherence:
                mat[c] = prev_mat[c]
                continue
            side = [mat[b] for b in _neighbours(*c, nx, ny) if b in mat]
            if side and r < coherence + (1 - coherence) * 0.4:
                mat[c] = rng.choice(side)
            else:
                mat[c] = rng.choice(mats)
        for c in sorted(_enclosed(cells, nx, ny)):
            cells.add(c)
            mat[c] = DISSOLVABLE if dissolvable else rng.choice(mats)
        # elements: 4-connected patches of one material
        seen = set()
        elements = []
        for c in sorted(cells):
            if c in seen:
                continue
            m = mat[c]
            patch = [c]
            seen.add(c)
            i = 0
            while i < len(patch):
                for b in _neighbours(*patch[i], nx, ny):
                    if b in cells and b not in seen and mat[b] == m:
                        seen.add(b)
                        patch.append(b)
                i += 1
            poly = unary_union([box(x * cell, y * cell, (x + 1) * cell, (y + 1) * cell) for x, y in patch])
            poly = orient(as_polygon(poly.buffer(0)), 1.0)
            elements.append(Element(f"e{n}", k, m, poly))
            n += 1
        out_layers.append(Layer(k, k * thickness, (k + 1) * thickness, elements))
        prev_cells = cells
        prev_mat = mat
    outline = box(-margin, -margin, nx * cell + margin, ny * cell + margin)
    used = sorted({e.material for l in out_layers for e in l.elements})
    return Instance(thickness, outline, {m: library[m] for m in used}, out_layers)


def sized(seed, layers, materials, elements_per_layer=4, fill=0.75, coherence=0.6):
    """An instance of about `elements_per_layer` elements per layer, for
    the scale series: the grid grows with the element count."""
    side = 2
    while side * side * fill < elements_per_layer * 1.6:
        side += 1
    return random_instance(seed=seed, layers=layers, grid=(side, side), materials=materials,
                           fill=fill, coherence=coherence)
