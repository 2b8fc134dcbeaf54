"""Part ids, engraved labels and part names: the one place that spells them.

Ids are stable across recomputes (they derive from layer indices, element
ids, component ids and positions, never from creation order) and safe as
FreeCAD object names (letters, digits, underscore). Labels are the short
text the laser engraves on the part; the manual refers to parts by label.

The engraving font is a single-stroke font (lines only), so a label is a
handful of laser vectors and renders identically everywhere.
"""

from shapely.geometry import LineString
from shapely import affinity

# ------------------------------------------------------------------- ids

def sheet_id(layer, piece=0):
    return f"S{layer:02d}" if piece == 0 else f"S{layer:02d}_{piece}"


def sheet_label(layer, piece=0):
    return f"S{layer:02d}" if piece == 0 else f"S{layer:02d}.{piece}"


def prop_id(element_id):
    return f"P_{_safe(element_id)}"


def prop_label(element_id):
    return str(element_id)


def dissolvable_id(element_id):
    return f"D_{_safe(element_id)}"


def bracket_id(stack_height, index):
    return f"B{stack_height:02d}_{index + 1}"


def bracket_label(stack_height, index):
    return f"B{stack_height:02d}-{index + 1}"


BOX_PANELS = ("base", "front", "back", "left", "right")


def box_id(panel):
    return f"BOX_{panel.upper()}"


def box_label(panel):
    return panel.upper()


def fixture_id(component_id):
    return f"F_{_safe(component_id)}"


def fixture_label(component_id):
    return f"F-{component_id}"


def insert_id(index):
    return f"I_{index + 1:02d}"


def insert_label(index):
    return f"I{index + 1:02d}"


def _pin_number(pin_id):
    digits = "".join(ch for ch in str(pin_id) if ch.isdigit())
    return digits or _safe(pin_id).upper()


def pin_part_id(pin_id):
    """The steel pin of the plan's pin `pin_id` (castability rule 5)."""
    return f"PIN_{_pin_number(pin_id)}"


def bar_id(pin_id):
    """The hold-down bar a pin hangs from, cut from sheet stock."""
    return f"BAR_{_pin_number(pin_id)}"


def bar_label(pin_id):
    return f"BAR{_pin_number(pin_id)}"


def _safe(text):
    return "".join(ch if ch.isalnum() or ch == "_" else "_" for ch in str(text))


# ----------------------------------------------------------------- names

KIND_NAMES = {
    "sheet": "sheet", "prop": "prop", "bracket": "bracket", "box_base": "box base",
    "box_wall": "box wall", "fixture": "fixture", "insert": "insert",
    "dissolvable": "dissolvable fill", "wedge": "wedge", "box_key": "box key post",
    "pin": "steel pin", "bar": "hold-down bar",
}


def part_name(part):
    """What a maker calls the part, e.g. 'sheet S03 (layer 3)'."""
    kind = KIND_NAMES.get(part.kind, part.kind)
    if part.kind == "sheet":
        return f"sheet {part.label} (layer {part.layer})"
    if part.kind == "prop":
        return f"prop {part.label} (layer {part.layer})"
    if part.kind == "dissolvable":
        return f"{kind} {part.extra.get('element', part.label)} (layer {part.layer})"
    if part.kind == "bracket":
        return f"bracket {part.label} (stack of {part.extra.get('stack_height')} sheets)"
    if part.kind == "pin":
        return f"steel pin {part.label} ({part.extra.get('diameter_mm', 0):g} x {part.extra.get('length_mm', 0):g} mm)"
    if part.kind == "bar":
        return f"hold-down bar {part.label} (for pin {part.extra.get('pin')})"
    if part.kind == "wedge":
        return f"wedge {part.label} (for bracket {part.extra.get('bracket')})"
    return f"{kind} {part.label}"


# ----------------------------------------------------------- stroke font
# Glyphs on a 4 x 6 grid (x 0..4, y 0..6, baseline y=0); each stroke is a
# polyline written as "xy xy ...".
_GLYPHS = {
    "0": ["10 30 41 45 36 16 05 01 10", "41 05"],
    "1": ["15 26 20", "10 30"],
    "2": ["05 16 36 45 44 00 40"],
    "3": ["05 16 36 45 44 33 13", "33 42 41 30 10 01"],
    "4": ["36 02 42", "34 30"],
    "5": ["46 06 03 33 42 41 30 10 01"],
    "6": ["45 36 16 05 01 10 30 41 42 33 13 02"],
    "7": ["06 46 10"],
    "8": ["13 02 01 10 30 41 42 33 13 04 05 16 36 45 44 33"],
    "9": ["01 10 30 41 45 36 16 05 04 13 33 44"],
    "A": ["00 05 16 36 45 40", "03 43"],
    "B": ["00 06 36 45 44 33 03", "33 42 41 30 00"],
    "C": ["45 36 16 05 01 10 30 41"],
    "D": ["00 06 26 44 42 20 00"],
    "E": ["40 00 06 46", "03 33"],
    "F": ["00 06 46", "03 33"],
    "G": ["45 36 16 05 01 10 30 41 43 23"],
    "H": ["00 06", "40 46", "03 43"],
    "I": ["10 30", "16 36", "20 26"],
    "J": ["46 41 30 10 01"],
    "K": ["00 06", "46 02", "13 40"],
    "L": ["06 00 40"],
    "M": ["00 06 23 46 40"],
    "N": ["00 06 40 46"],
    "O": ["10 30 41 45 36 16 05 01 10"],
    "P": ["00 06 36 45 44 33 03"],
    "Q": ["10 30 41 45 36 16 05 01 10", "22 40"],
    "R": ["00 06 36 45 44 33 03", "23 40"],
    "S": ["45 36 16 05 04 13 33 42 41 30 10 01"],
    "T": ["06 46", "20 26"],
    "U": ["06 01 10 30 41 46"],
    "V": ["06 20 46"],
    "W": ["06 10 23 30 46"],
    "X": ["00 46", "06 40"],
    "Y": ["06 23 46", "23 20"],
    "Z": ["06 46 00 40"],
    "-": ["13 33"],
    "_": ["00 40"],
    ".": ["10 20 21 11 10"],
    ":": ["21 22", "24 25"],
    "/": ["00 46"],
    "+": ["13 33", "22 24"],
    "#": ["11 15", "31 35", "02 42", "04 44"],
    " ": [],
}
_UNKNOWN = ["00 40 46 06 00"]
ADVANCE = 6.0      # grid units per character
CAP = 6.0          # grid units of the capital height
SMALL_CAPS = 0.7   # size of lower-case letters relative to capitals


def text_size(text, height):
    """(width, height) in mm of `text` engraved with capital height `height`."""
    u = height / CAP
    n = len(text)
    return ((n * ADVANCE - 2.0) * u if n else 0.0, height)


def text_strokes(text, height, x=0.0, y=0.0, angle=0.0):
    """The label as LineStrings (mm), lower-left corner at (x, y), rotated
    by `angle` degrees about that corner."""
    u = height / CAP
    lines = []
    for i, ch in enumerate(str(text)):
        strokes = _GLYPHS.get(ch.upper(), _UNKNOWN)
        ox = i * ADVANCE
        # lower case as small capitals, so 'e12' and 'E12' stay apart
        k = SMALL_CAPS if ch.islower() else 1.0
        for s in strokes:
            pts = [((ox + k * int(p[0]) + (1 - k) * 2.0) * u, k * int(p[1]) * u) for p in s.split()]
            if len(pts) >= 2:
                lines.append(LineString(pts))
    if angle:
        lines = [affinity.rotate(ln, angle, origin=(0, 0)) for ln in lines]
    if x or y:
        lines = [affinity.translate(ln, x, y) for ln in lines]
    return lines


# ------------------------------------------------- faces that touch the cast

ENGRAVE_MARGIN = 1.0    # mm kept between any engraving and a cast it could be moulded into
FACES = ("top", "bottom")


def _clear(piece, cast, margin):
    if cast is None or cast.is_empty:
        return piece
    return piece.difference(cast.buffer(margin))


def engraving_face(piece, above, below, margin=ENGRAVE_MARGIN):
    """(face, region): the face of a flat part to engrave and the part of
    it that touches no cast. A part's top face lies against the cavity of
    the layer above (`above`), its bottom face against the layer below
    (`below`); whatever is engraved there is moulded into the object. The
    face with more free area wins (top on a tie: cut as drawn)."""
    top = _clear(piece, above, margin)
    bottom = _clear(piece, below, margin)
    if top.area + 1e-6 >= bottom.area:
        return "top", top
    return "bottom", bottom


def through_free(piece, above, below, margin=ENGRAVE_MARGIN):
    """The part of the piece where neither face touches a cast: where a
    perforation (cut through the sheet) may go."""
    return _clear(_clear(piece, above, margin), below, margin)


def mirrored_strokes(strokes, box):
    """Label strokes mirrored across their box's vertical centre line. A
    part engraved on its bottom face is cut face down (mirrored on the
    bed); its label, mirrored once here and once with the part, still
    reads the right way on the bed and on the part."""
    from shapely.affinity import scale
    if not strokes or box is None:
        return strokes
    cx = 0.5 * (box.bounds[0] + box.bounds[2])
    return [scale(s, xfact=-1.0, yfact=1.0, origin=(cx, 0.0)) for s in strokes]
