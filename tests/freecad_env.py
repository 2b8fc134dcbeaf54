"""Which FreeCAD the tests and benchmarks run: found, not assumed.

`STACKMOLD_FREECAD=/path/to/freecadcmd` names it (./bootstrap.sh exports the
one it set up with); otherwise freecadcmd (or FreeCADCmd) on PATH. That
freecadcmd is asked for its library folder, its own Mod folder, its Python
and its user data folder, so Debian 12's 0.20 (/usr/lib/freecad-python3/lib,
Python 3.11), Debian 13's 1.0 (Python 3.13) or an unpacked build all work.
Importable from any test (tests/ is on sys.path through tests/conftest.py)
and from the benchmarks.
"""

import functools
import json
import os
import shutil
import subprocess

OVERRIDE = "STACKMOLD_FREECAD"
_MARK = "STACKMOLD-PROBE "

# Runs inside freecadcmd; one JSON line, found by its mark among FreeCAD's own output.
_PROBE = r"""
import json, os, shutil, sys
import FreeCAD, Part
home = FreeCAD.getHomePath()
v = "%d.%d" % sys.version_info[:2]
cands = [os.path.join(sys.base_prefix, "bin", "python" + v), os.path.join(home, "bin", "python3"),
         os.path.join(home, "bin", "python"), shutil.which("python" + v) or ""]
print("STACKMOLD-PROBE " + json.dumps({
    "lib": os.path.dirname(os.path.abspath(Part.__file__)),
    "mod": os.path.realpath(os.path.join(home, "Mod")),
    "ext": os.path.realpath(os.path.join(home, "Ext")),
    "home": home,
    "python": next((c for c in cands if c and os.access(c, os.X_OK)), ""),
    "python_version": v,
    "version": ".".join(FreeCAD.Version()[:3]),
    "user_data": FreeCAD.getUserAppDataDir(),
}))
"""


class FreeCADNotFound(RuntimeError):
    pass


def freecadcmd():
    """Absolute path of the freecadcmd to use, or FreeCADNotFound saying how to get one."""
    named = os.environ.get(OVERRIDE)
    if named:
        if not (os.path.isfile(named) and os.access(named, os.X_OK)):
            raise FreeCADNotFound(f"{OVERRIDE}={named} is not an executable freecadcmd; "
                                  f"point {OVERRIDE} at one or unset it")
        return os.path.abspath(named)
    for name in ("freecadcmd", "FreeCADCmd"):
        found = shutil.which(name)
        if found:
            return found
    raise FreeCADNotFound("no freecadcmd on PATH: install FreeCAD (Debian: apt-get install freecad-python3) "
                          f"or set {OVERRIDE}=/path/to/freecadcmd")


def freecad_gui(cmd=None):
    """The GUI binary that belongs to freecadcmd: beside it (freecadcmd -> freecad,
    FreeCADCmd -> FreeCAD, freecadcmd-python3 -> freecad-python3), else freecad on PATH."""
    cmd = cmd or freecadcmd()
    folder, name = os.path.split(cmd)
    for gui in (name.replace("cmd", ""), name.replace("Cmd", "")):
        path = os.path.join(folder, gui)
        if gui != name and os.path.isfile(path) and os.access(path, os.X_OK):
            return path
    return shutil.which("freecad") or shutil.which("FreeCAD")


def probe(env=None, cmd=None):
    """What freecadcmd says about itself: lib, mod, ext (its PySide shim), home, python, python_version,
    version, user_data (that one depends on HOME: pass env to ask for another)."""
    if env is None and cmd is None:
        return dict(_probe_default())
    return _run_probe(cmd or freecadcmd(), env)


@functools.lru_cache(maxsize=None)
def _probe_default():
    return tuple(_run_probe(freecadcmd(), None).items())


def _run_probe(cmd, env):
    try:
        proc = subprocess.run([cmd, "-c", _PROBE], capture_output=True, text=True, timeout=120, env=env)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise FreeCADNotFound(f"{cmd} did not run: {exc}") from None
    for line in proc.stdout.splitlines():
        if line.startswith(_MARK):
            info = json.loads(line[len(_MARK):])
            info["freecadcmd"] = cmd
            return info
    raise FreeCADNotFound(f"{cmd} did not answer the probe (exit {proc.returncode}): "
                          f"{(proc.stdout + proc.stderr)[-1000:]}")


def user_mod_folder(env=None):
    """The Mod folder this FreeCAD reads add-ons from for the HOME in env:
    <user data>/Mod, which FreeCAD 1.1 versions (~/.local/share/FreeCAD/v1-1/Mod)."""
    return os.path.join(probe(env=env)["user_data"], "Mod")
