"""The embedded-component library: sizes of the parts a mold can hold in
place (LEDs, switches, buttons, speakers) and of generic boxes and
cylinders. Millimetres; `h` runs along the component's axis (its outward
normal) and is centred on the surface point: h/2 inside the cast part,
h/2 exposed in the fixture that holds it (fabrication/fixtures.py)."""

import math

from .errors import ParameterError

# kind -> shape and default dimensions (d = diameter; w x d x h = box).
KINDS = {
    "led5":      {"shape": "cylinder", "d": 5.0, "h": 8.6},
    "switch6":   {"shape": "box", "w": 6.0, "d": 6.0, "h": 5.0},
    "button12":  {"shape": "box", "w": 12.0, "d": 12.0, "h": 7.3},
    "speaker28": {"shape": "cylinder", "d": 28.0, "h": 5.5},
    "box":       {"shape": "box"},
    "cylinder":  {"shape": "cylinder"},
}

_NEEDS = {"box": ("w", "d", "h"), "cylinder": ("d", "h")}


def dimensions(kind, given=None):
    """Full dimensions of a component: the kind's defaults, overridden by
    `given`. Raises ParameterError for an unknown kind or a missing size."""
    if kind not in KINDS:
        raise ParameterError(f"unknown component kind '{kind}'",
                             "use one of: " + ", ".join(KINDS))
    dims = dict(KINDS[kind])
    for k, v in (given or {}).items():
        dims[k] = v
    shape = dims["shape"]
    for k in _NEEDS[shape]:
        v = dims.get(k)
        if not isinstance(v, (int, float)) or not v > 0:
            raise ParameterError(f"component '{kind}' needs a positive '{k}' (mm)",
                                 f"give its {', '.join(_NEEDS[shape])} in mm")
        dims[k] = float(v)
    return dims


def radius(dims):
    """Radius of the smallest cylinder around the component's axis."""
    if dims["shape"] == "cylinder":
        return 0.5 * dims["d"]
    return 0.5 * math.hypot(dims["w"], dims["d"])
