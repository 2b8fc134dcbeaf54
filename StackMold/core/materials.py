"""The material library: the one place that knows colours, densities, pot
life and cure times. User materials come from a JSON or TOML file whose
top-level keys are material names (the same fields as below)."""

import json
from dataclasses import dataclass, asdict, field

from .errors import InputError


@dataclass(frozen=True)
class Material:
    name: str
    kind: str                 # resin, silicone, plaster, wax
    color: str                # "#rrggbb", used for drawings, manual and FreeCAD
    density_g_per_ml: float
    pot_life_minutes: float   # working time after mixing
    cure_minutes: float       # time before the next step may touch it
    dissolvable: bool = False
    shore: str = ""           # hardness, where the maker states one
    description: str = ""
    # what does not mix (castability rule 8); each entry names a material,
    # a kind (silicone, resin...) or a cure system (platinum, tin, ...)
    cure_system: str = ""     # platinum, tin, polyurethane, epoxy, gypsum, wax
    inhibited_by: tuple = ()  # cured materials that stop this one curing where it touches them
    no_bond: tuple = ()       # cured materials this one does not stick to
    seal: str = ""            # barrier coat to brush on an inhibiting surface before casting this

    def to_json(self):
        d = asdict(self)
        d.pop("name")
        for k in ("density_g_per_ml", "pot_life_minutes", "cure_minutes"):
            d[k] = float(d[k])   # one spelling, so files round-trip byte for byte
        for k in ("inhibited_by", "no_bond"):
            d[k] = list(d[k])    # JSON and TOML lists
        return d

    @classmethod
    def from_json(cls, name, d, strict=False):
        """A material from its table; `strict` for a user's material file
        (every required field given, no unknown field: a typo must not fall
        back to a default)."""
        from .validate import material_fields
        f = material_fields(name, d, strict=strict)
        defaults = dict(kind="resin", color="#808080", density_g_per_ml=1.1, pot_life_minutes=20.0,
                        cure_minutes=240.0, dissolvable=False, shore="", description="", cure_system="",
                        inhibited_by=(), no_bond=(), seal="")
        fields = dict(defaults, **{k: f[k] for k in defaults if k in f})
        fields["color"] = _color(fields["color"], name)
        return cls(name=name, **fields)


def matches(m, entries):
    """Whether material m is named in `entries` by its name, kind or cure system."""
    return any(x in (m.name, m.kind, m.cure_system) for x in entries if x)


def _color(c, name):
    c = str(c)
    if len(c) != 7 or c[0] != "#" or any(ch not in "0123456789abcdefABCDEF" for ch in c[1:]):
        raise InputError(f"material '{name}' has colour {c!r}", "write it as '#rrggbb'")
    return c.lower()


_BUILTIN = [
    # name, kind, colour, density, pot life, cure, dissolvable, shore, description
    ("resin_black", "resin", "#222222", 1.10, 20, 240, False, "D80", "rigid polyurethane casting resin, black"),
    ("resin_white", "resin", "#eeeeee", 1.10, 20, 240, False, "D80", "rigid polyurethane casting resin, white"),
    ("resin_clear", "resin", "#cfe8f0", 1.12, 30, 1440, False, "D85", "clear epoxy casting resin"),
    ("silicone_blue", "silicone", "#1f5fbf", 1.08, 30, 240, False, "A20", "platinum-cure silicone, shore A20, blue"),
    ("silicone_red", "silicone", "#c0282d", 1.08, 30, 240, False, "A20", "platinum-cure silicone, shore A20, red"),
    ("silicone_green", "silicone", "#2e9e48", 1.08, 30, 240, False, "A20", "platinum-cure silicone, shore A20, green"),
    ("silicone_yellow", "silicone", "#e8c81e", 1.08, 30, 240, False, "A20", "platinum-cure silicone, shore A20, yellow"),
    ("silicone_soft_white", "silicone", "#f4f1ea", 1.07, 45, 360, False, "00-30", "soft platinum-cure silicone, shore 00-30"),
    ("silicone_firm_black", "silicone", "#303030", 1.12, 25, 240, False, "A40", "firm platinum-cure silicone, shore A40"),
    ("plaster", "plaster", "#f2efe6", 1.60, 10, 60, False, "", "casting plaster (gypsum), mixed about 100:70 with water"),
    ("beeswax", "wax", "#e0c060", 0.96, 5, 30, True, "", "beeswax: dissolvable fill, melted out after demolding"),
]

# Rule 8 data of the built-in materials: cure system, inhibitors, no-bond
# partners and the barrier coat. Platinum silicones do not cure against
# tin-cure silicone, latex, sulphur clays and polyurethane (its amine and tin
# catalysts); polyurethane foams and stays tacky on damp gypsum; silicone
# sticks to nothing but fresh silicone of its own kind without a primer.
_PT_SEAL = ("two thin coats of clear acrylic lacquer (or a PVA barrier coat) brushed on the cured surface, "
            "30 min dry between and after coats")
_COMPAT = {
    "resin": dict(cure_system="polyurethane", inhibited_by=("gypsum",), no_bond=("silicone", "wax"),
                  seal="two coats of shellac on the cured plaster, 1 h dry"),
    "silicone": dict(cure_system="platinum", inhibited_by=("tin", "polyurethane", "latex", "sulphur"),
                     no_bond=("silicone", "wax", "resin", "plaster"), seal=_PT_SEAL),
    "plaster": dict(cure_system="gypsum", no_bond=("silicone", "wax")),
    "wax": dict(cure_system="wax"),
}
_EPOXY = dict(cure_system="epoxy", inhibited_by=(), no_bond=("silicone", "wax"))

BUILTIN = {row[0]: Material(*row, **(_EPOXY if row[0] == "resin_clear" else _COMPAT.get(row[1], {})))
           for row in _BUILTIN}

# The sheet stock the mold is cut from: what it needs before the first cast
# (castability rule 9). Porous stock is sealed (or the cast soaks in and
# locks the sheet to the part), every stock gets a release agent.
SHEET_STOCK = {
    "plywood": {"density_g_per_ml": 0.6, "porous": True,
                "seal": "two coats of shellac or acrylic lacquer on every face and cut edge, 1 h dry",
                "release": "a thin film of paste wax (or a spray release for silicone) on every face that meets a cast"},
    "mdf": {"density_g_per_ml": 0.75, "porous": True,
            "seal": "three coats of shellac on every face and cut edge (MDF edges drink), 1 h dry",
            "release": "a thin film of paste wax (or a spray release for silicone) on every face that meets a cast"},
    "acrylic": {"density_g_per_ml": 1.19, "porous": False, "seal": "",
                "release": "a spray release agent (resin and plaster stick to acrylic)"},
}


class MaterialLibrary:
    """Built-in materials plus any the user adds (which may override)."""

    def __init__(self, extra=None):
        self._m = dict(BUILTIN)
        for m in (extra or {}).values():
            self._m[m.name] = m

    def __contains__(self, name):
        return name in self._m

    def __getitem__(self, name):
        try:
            return self._m[name]
        except KeyError:
            close = sorted(self._m)
            raise InputError(f"unknown material '{name}'",
                             "use one of: " + ", ".join(close)
                             + " (or add it with --materials FILE / the mold's MaterialsFile property)") from None

    def names(self):
        return sorted(self._m)

    def add(self, m):
        self._m[m.name] = m

    def load_file(self, path):
        self._m.update(read_material_file(path))
        return self


def read_material_file(path):
    """{name: Material} from a JSON or TOML file."""
    from .inputfiles import read_bytes, MAX_TEXT_BYTES
    raw = read_bytes(path, "material file", MAX_TEXT_BYTES)
    try:
        if str(path).lower().endswith(".toml"):
            import tomllib
            data = tomllib.loads(raw.decode("utf-8"))
        else:
            data = json.loads(raw.decode("utf-8"))
    except Exception as exc:  # any parse error is the user's file
        raise InputError(f"material file {path} is not valid JSON/TOML ({exc})",
                         "fix the syntax; see `stackmold materials --json` for the layout") from None
    if not isinstance(data, dict):
        raise InputError(f"material file {path} must map material names to fields",
                         "see `stackmold materials --json` for the layout")
    found, bad = {}, []
    for name, d in data.items():
        try:
            found[name] = Material.from_json(name, d, strict=True)
        except InputError as exc:
            bad.append(exc.cause)
    if bad:
        raise InputError(f"material file {path}: " + "; ".join(bad),
                         "see `stackmold materials --json` for the fields and their units")
    return found


DEFAULT = MaterialLibrary()
