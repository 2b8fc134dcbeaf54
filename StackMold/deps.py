"""Find StackMold's Python dependencies when running inside FreeCAD.

The set-up script installs cadquery, shapely, svgwrite and ezdxf into a
virtual environment beside the workbench (`.venv`, made from the Python
FreeCAD uses). When FreeCAD's own Python does not have them, this puts that
environment's site-packages first on sys.path, so the versions the tests ran
against are the ones imported.
"""

import glob
import importlib.util
import os
import sys

from . import PACKAGE_DIR

REQUIRED = ("shapely", "OCP", "svgwrite", "ezdxf")


def missing():
    return [m for m in REQUIRED if importlib.util.find_spec(m) is None]


def venv_site_packages():
    root = os.environ.get("STACKMOLD_VENV") or os.path.join(os.path.dirname(PACKAGE_DIR), ".venv")
    ver = f"python{sys.version_info.major}.{sys.version_info.minor}"
    hits = glob.glob(os.path.join(root, "lib", ver, "site-packages"))
    return hits[0] if hits else None


def ensure():
    """Make the dependencies importable, or raise naming what is missing."""
    if not missing():
        return
    site = venv_site_packages()
    if site and site not in sys.path:
        sys.path.insert(0, site)
        importlib.invalidate_caches()
    still = missing()
    if still:
        raise ImportError(
            "missing Python packages " + ", ".join(still)
            + "; run `./bootstrap.sh setup` in the StackMold folder (it makes .venv), "
            "or install them into FreeCAD's Python")
