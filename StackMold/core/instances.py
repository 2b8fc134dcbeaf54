"""Small layered instances made in code: the worked examples of the mold
model, used by tests, `stackmold plan --example`, and benchmarks."""

from shapely.geometry import box

from .materials import DEFAULT
from .model import Instance, Layer, Element


def from_boxes(rows, thickness=3.0, margin=10.0, materials=None, library=DEFAULT):
    """rows[k] = [(material, xmin, ymin, xmax, ymax), ...] for layer k.
    Element ids are e0, e1, ... in reading order; the outline is the
    footprint's bounding box grown by `margin`."""
    layers = []
    n = 0
    xs, ys = [], []
    for k, row in enumerate(rows):
        els = []
        for mat, x0, y0, x1, y1 in row:
            els.append(Element(f"e{n}", k, mat, box(x0, y0, x1, y1)))
            n += 1
            xs += [x0, x1]
            ys += [y0, y1]
        layers.append(Layer(k, k * thickness, (k + 1) * thickness, els))
    outline = box(min(xs) - margin, min(ys) - margin, max(xs) + margin, max(ys) + margin)
    used = sorted({e.material for l in layers for e in l.elements})
    mats = {m: (materials or {}).get(m) or library[m] for m in used}
    return Instance(thickness, outline, mats, layers)


A, B = "resin_black", "silicone_blue"


def four_layer_ab():
    """The method's illustration. Layer 0: A1. Layer 1: A2 | B2 on A1.
    Layer 2: A3 on A2, a narrower B3 on B2 (B2's right part is covered by
    sheet 2). Layer 3: A4 over A3 and B3, overhanging sheet 2 above B2.
    Optimum: 3 casts (A1; B2+B3; A2..A4)."""
    return from_boxes([
        [(A, 0, 0, 20, 10)],                       # e0 = A1
        [(A, 0, 0, 10, 10), (B, 10, 0, 20, 10)],   # e1 = A2, e2 = B2
        [(A, 0, 0, 10, 10), (B, 10, 0, 15, 10)],   # e3 = A3, e4 = B3
        [(A, 0, 0, 20, 10)],                       # e5 = A4
    ])


def figurine_layers():
    """Two-colour figurine: a foot of each colour, a body split in two
    halves that touch, a narrow neck and a head wider than the neck, split
    the same way. Optimum: 3 casts."""
    return from_boxes([
        [(A, 0, 0, 8, 10), (B, 12, 0, 20, 10)],        # feet
        [(A, 0, 0, 10, 10), (B, 10, 0, 20, 10)],       # body
        [(A, 0, 0, 10, 10), (B, 10, 0, 20, 10)],       # body
        [(A, 7, 3, 10, 7), (B, 10, 3, 13, 7)],         # neck
        [(A, 2, 0, 10, 10), (B, 10, 0, 18, 10)],       # head
        [(A, 2, 0, 10, 10), (B, 10, 0, 18, 10)],       # head
    ])


LAYERED_EXAMPLES = {
    "four-layer-ab": four_layer_ab,
    "figurine-layers": figurine_layers,
}
