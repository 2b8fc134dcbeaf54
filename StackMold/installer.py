"""Install StackMold's pinned Python dependencies where FreeCAD looks for them.

An Addon Manager install has no .venv beside the workbench and the Addon
Manager installs only allow-listed packages, unpinned. So the workbench
installs the pinned set itself (the versions the test suite ran against) with
`python -m pip install --target DIR`, run by the Python FreeCAD runs, into
FreeCAD's own AdditionalPythonPackages folder:

- FreeCAD 0.21 and later put <user data>/AdditionalPythonPackages/py3XX on
  sys.path at start-up (a folder per Python, as their Addon Manager does);
- FreeCAD 0.20 puts <user data>/AdditionalPythonPackages itself there.

This module imports no FreeCAD: the caller passes the user data folder, the
FreeCAD version and the home path (deps.py and gui/install_dialog.py do).
"""

import os
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass, field

# The same pins as pyproject.toml's [project] dependencies (a test keeps them equal).
PINNED = (
    "cadquery==2.8.0",
    "cadquery-ocp==7.9.3.1.1",
    "pyparsing==3.3.3",
    "numpy==2.4.6",
    "shapely==2.2.0",
    "scipy==1.17.1",
    "svgwrite==1.4.3",
    "ezdxf==1.4.5",
)
PYTHON_MIN = (3, 11)    # cadquery 2.8, numpy 2.4 and scipy 1.17 need it
PYTHON_MAX = (3, 14)    # the newest Python cadquery-ocp 7.9.3.1.1 has wheels for


class InstallError(RuntimeError):
    """Why the dependencies cannot be installed, and what to do instead."""


@dataclass
class InstallResult:
    ok: bool
    target: str
    command: list
    returncode: int
    log: list = field(default_factory=list)

    def summary(self):
        if self.ok:
            return f"StackMold's Python packages are installed in {self.target}."
        tail = "\n".join(self.log[-12:])
        return (f"pip failed (exit {self.returncode}) installing into {self.target}:\n{tail}\n\n"
                f"You can run the same command in a terminal:\n{' '.join(self.command)}")


def additional_packages_dir(user_data, freecad_version=(1, 0), python=sys.version_info):
    """The AdditionalPythonPackages folder this FreeCAD puts on sys.path for this Python."""
    base = os.path.join(user_data, "AdditionalPythonPackages")
    if tuple(int(v) for v in freecad_version[:2]) < (0, 21):
        return base
    return os.path.join(base, f"py{python[0]}{python[1]}")


def search_dirs(user_data, python=sys.version_info):
    """Every AdditionalPythonPackages folder any FreeCAD version uses for this Python."""
    base = os.path.join(user_data, "AdditionalPythonPackages")
    return [os.path.join(base, f"py{python[0]}{python[1]}"), base]


def check_python(version=sys.version_info):
    if not PYTHON_MIN <= tuple(version[:2]) <= PYTHON_MAX:
        have = ".".join(str(v) for v in version[:3])
        raise InstallError(
            f"this FreeCAD runs Python {have}; StackMold's pinned packages need Python "
            f"{PYTHON_MIN[0]}.{PYTHON_MIN[1]} to {PYTHON_MAX[0]}.{PYTHON_MAX[1]}: use a FreeCAD "
            "built with such a Python (FreeCAD 0.20 on Debian 12, 1.0 on Debian 13, 1.0/1.1 official builds)")


def _same_python(exe, version):
    try:
        out = subprocess.run([exe, "-c", "import sys; print(*sys.version_info[:2])"],
                             capture_output=True, text=True, timeout=60)
    except (OSError, subprocess.TimeoutExpired):
        return False
    return out.returncode == 0 and out.stdout.split() == [str(version[0]), str(version[1])]


def find_python(home_path="", base_prefix=sys.base_prefix, version=sys.version_info, candidates=None):
    """The python executable of the interpreter FreeCAD runs (inside FreeCAD,
    sys.executable is the freecad binary itself): FreeCAD 1.x's own answer when
    given, else python3.X under its prefix, python3 beside FreeCAD (official
    builds, AppImage), or python3.X on PATH; always checked to be the same Python."""
    v = f"{version[0]}.{version[1]}"
    cands = list(candidates or [])
    cands += [os.path.join(base_prefix, "bin", "python" + v), os.path.join(base_prefix, "bin", "python3"),
              os.path.join(home_path, "bin", "python3"), os.path.join(home_path, "bin", "python"),
              os.path.join(base_prefix, "python.exe"), os.path.join(home_path, "bin", "python.exe"),
              shutil.which("python" + v) or "", shutil.which("python3") or ""]
    for exe in cands:
        if exe and os.path.isfile(exe) and os.access(exe, os.X_OK) and _same_python(exe, version):
            return exe
    raise InstallError(f"cannot find the python{v} executable FreeCAD runs (looked for "
                       f"{', '.join(c for c in cands if c)}); install StackMold's packages with that "
                       f"Python: python{v} -m pip install --target <FreeCAD user data>/AdditionalPythonPackages/"
                       f"py{version[0]}{version[1]} {' '.join(PINNED)}")


def _has_pip(python):
    try:
        return subprocess.run([python, "-m", "pip", "--version"], capture_output=True,
                              timeout=120).returncode == 0
    except (OSError, subprocess.TimeoutExpired):
        return False


def pip_python(python, scratch=None):
    """`python` when it has pip; else a helper venv made from it (Debian 13's
    FreeCAD Python has no pip). pip in that venv installs for the same Python."""
    if _has_pip(python):
        return python
    scratch = scratch or tempfile.gettempdir()
    out = subprocess.run([python, "-c", "import sys; print('%d%d' % sys.version_info[:2])"],
                         capture_output=True, text=True)
    helper = os.path.join(scratch, f"stackmold-pip-py{out.stdout.strip() or 'x'}")
    helper_py = os.path.join(helper, "Scripts" if os.name == "nt" else "bin",
                             "python.exe" if os.name == "nt" else "python")
    if not (os.path.exists(helper_py) and _has_pip(helper_py)):
        made = subprocess.run([python, "-m", "venv", "--clear", helper], capture_output=True, text=True)
        if made.returncode != 0 or not _has_pip(helper_py):
            raise InstallError(f"{python} has no pip and cannot make a venv with one "
                               f"({(made.stderr or made.stdout).strip()[-300:]}); install pip for it "
                               "(Debian: apt-get install python3-pip) and try again")
    return helper_py


def pip_command(python, target, packages=PINNED):
    # --upgrade: replace whatever an earlier, unpinned install (e.g. the Addon
    # Manager's ezdxf) left in the folder by the pinned version.
    return [python, "-m", "pip", "install", "--disable-pip-version-check", "--no-input", "--upgrade",
            "--target", target, *packages]


def install(python, target, packages=PINNED, progress=None, env=None):
    """Run pip (FreeCAD's Python's, or a helper venv's when it has none);
    progress(line) gets every line of its output as it comes.
    Returns an InstallResult (never raises for pip's own failure)."""
    os.makedirs(target, exist_ok=True)
    try:
        cmd = pip_command(pip_python(python), target, packages)
    except InstallError as exc:
        return InstallResult(False, target, pip_command(python, target, packages), -1, [str(exc)])
    log = []
    run_env = dict(os.environ if env is None else env)
    # FreeCAD's own PYTHONHOME/PYTHONPATH must not leak into pip's interpreter.
    for k in ("PYTHONHOME", "PYTHONPATH", "PYTHONSTARTUP"):
        run_env.pop(k, None)
    try:
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                env=run_env, bufsize=1)
    except OSError as exc:
        return InstallResult(False, target, cmd, -1, [f"cannot run {python}: {exc}"])
    for line in proc.stdout:
        line = line.rstrip()
        log.append(line)
        if progress:
            progress(line)
    rc = proc.wait()
    return InstallResult(rc == 0, target, cmd, rc, log)
