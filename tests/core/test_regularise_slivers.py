"""Rule 1's opening must not leave slivers of its own: the mitre corners of
the dilation can reach across a narrow gap of the section, and the
intersection with the section then kept a cut-off sliver (suzanne x40,
layer 20: a resin element 0.009 mm wide, and a sheet the STEP writer could
not close). The section is stored as WKT (a mesh section, 2 parts)."""

from pathlib import Path

import shapely

from StackMold.core import castability
from StackMold.core.layering import GRID

DATA = Path(__file__).parent / "data" / "suzanne_layer20.wkt"
WIDTH = 1.0


def _section():
    return shapely.from_wkt(DATA.read_text())


def test_opening_keeps_no_cut_off_sliver():
    opened = castability.opening(_section(), WIDTH)
    pieces = castability.polygons(opened)
    assert pieces
    for p in pieces:
        # every piece of an opening holds a square of side min_feature
        assert not p.buffer(-0.45 * WIDTH, **castability.MITRE).is_empty, (p.area, p.bounds)


def test_regularised_layer_has_no_piece_narrower_than_min_feature():
    new, (mm, _) = castability.regularise_layer([("resin_black", _section())], WIDTH, 1e-3, grid=GRID)
    pieces = [p for _, g in new for p in castability.polygons(g)]
    assert len(pieces) == 2             # the two parts of the section, nothing more
    assert all(p.area > 1.0 for p in pieces)
    assert mm > 0                       # the narrow parts did go


def test_opening_of_a_plain_square_is_the_square():
    sq = shapely.box(0, 0, 10, 10)
    assert abs(castability.opening(sq, WIDTH).area - 100.0) < 1e-6
    # a strip narrower than the width goes whole
    assert castability.opening(shapely.box(0, 0, 10, 0.5), WIDTH).is_empty
