"""Headless FreeCAD for the document tests: the FreeCAD that freecadcmd (or
STACKMOLD_FREECAD=/path/to/freecadcmd) names is asked where its Python modules
live (tests/freecad_env.py). Without FreeCAD these tests skip, unless
STACKMOLD_REQUIRE_FREECAD=1 (the README's test command) makes that a failure."""

import os
import sys

import pytest

import freecad_env

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

if ROOT not in sys.path:
    sys.path.insert(0, ROOT)
try:
    _info = freecad_env.probe()
    FREECAD_LIB = _info["lib"]
    if FREECAD_LIB not in sys.path:
        sys.path.append(FREECAD_LIB)
    # FreeCAD's own workbench modules (PartDesign...), as FreeCAD puts them on its path.
    FREECAD_MOD = _info["mod"]
    if os.path.isdir(FREECAD_MOD) and FREECAD_MOD not in sys.path:
        sys.path.append(FREECAD_MOD)
except freecad_env.FreeCADNotFound as exc:
    FREECAD_LIB, _info = f"(no FreeCAD: {exc})", None

try:
    if _info is None:
        raise ImportError(FREECAD_LIB)
    import FreeCAD  # noqa: F401
    import Part  # noqa: F401
    FREECAD_ERROR = None
except Exception as exc:   # ImportError, or a broken FreeCAD install
    FREECAD_ERROR = f"{type(exc).__name__}: {exc}"


@pytest.fixture(autouse=True)
def _freecad():
    """Runs before every other fixture of these tests."""
    if FREECAD_ERROR is None:
        return
    if os.environ.get("STACKMOLD_REQUIRE_FREECAD") == "1":
        pytest.fail(f"STACKMOLD_REQUIRE_FREECAD=1 but FreeCAD cannot be imported from {FREECAD_LIB}: "
                    f"{FREECAD_ERROR}. Install it with: apt-get install freecad-python3, or set STACKMOLD_FREECAD=/path/to/freecadcmd", pytrace=False)
    pytest.skip(f"FreeCAD is not importable ({FREECAD_ERROR}); install freecad-python3")


@pytest.fixture
def doc():
    import FreeCAD
    d = FreeCAD.newDocument("StackMoldTest")
    name = d.Name
    yield d
    if name in FreeCAD.listDocuments():
        FreeCAD.closeDocument(name)
