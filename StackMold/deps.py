"""Find StackMold's Python dependencies when running inside FreeCAD.

Looked for, in this order:
1. FreeCAD's own Python (installed by you or your distribution);
2. FreeCAD's AdditionalPythonPackages folder for the running Python: where
   the workbench's own installer (installer.py, offered on first activation
   of the workbench) and the Addon Manager put packages;
3. a virtual environment beside the workbench (`.venv`, made by
   `./bootstrap.sh setup`; STACKMOLD_VENV names another).
Folders 2 and 3 go first on sys.path, so the pinned versions installed there
win over older ones of FreeCAD's Python (Debian 12's numpy 1.24, say).
"""

import glob
import importlib
import importlib.util
import os
import sys

from . import PACKAGE_DIR
from . import installer

REQUIRED = ("cadquery", "OCP", "shapely", "svgwrite", "ezdxf")


def missing():
    return [m for m in REQUIRED if importlib.util.find_spec(m) is None]


def venv_site_packages():
    root = os.environ.get("STACKMOLD_VENV") or os.path.join(os.path.dirname(PACKAGE_DIR), ".venv")
    ver = f"python{sys.version_info.major}.{sys.version_info.minor}"
    hits = glob.glob(os.path.join(root, "lib", ver, "site-packages"))
    return hits[0] if hits else None


def freecad_facts():
    """(user data folder, FreeCAD version, home path), or None outside FreeCAD."""
    try:
        import FreeCAD
    except ImportError:
        return None
    version = tuple(int(v) for v in FreeCAD.Version()[:2])
    return FreeCAD.getUserAppDataDir(), version, FreeCAD.getHomePath()


def install_target():
    """Where the installer puts the pinned set: the AdditionalPythonPackages
    folder this FreeCAD puts on sys.path itself (next start-ups find it too)."""
    facts = freecad_facts()
    if facts is None:
        raise installer.InstallError("not running inside FreeCAD: use ./bootstrap.sh setup instead")
    return installer.additional_packages_dir(facts[0], facts[1])


def search_path():
    facts = freecad_facts()
    dirs = installer.search_dirs(facts[0]) if facts else []
    return [d for d in dirs + [venv_site_packages()] if d and os.path.isdir(d)]


def _holds_ours(folder):
    return any(os.path.isdir(os.path.join(folder, m)) for m in REQUIRED)


def _prepend(folders):
    for site in reversed(folders):
        if site in sys.path:
            sys.path.remove(site)
        sys.path.insert(0, site)
    importlib.invalidate_caches()


def ensure():
    """Make the dependencies importable, or raise naming what is missing."""
    # FreeCAD appends AdditionalPythonPackages to sys.path; the pinned set
    # installed there must come before FreeCAD's Python's own (older) numpy.
    _prepend([d for d in search_path() if d != venv_site_packages() and _holds_ours(d)])
    if not missing():
        return
    _prepend(search_path())
    still = missing()
    if still:
        raise ImportError(
            "missing Python packages " + ", ".join(still)
            + "; activate the StackMold workbench to install them into FreeCAD's "
            "AdditionalPythonPackages folder, or run `./bootstrap.sh setup` in the StackMold folder "
            "(it makes .venv)")
