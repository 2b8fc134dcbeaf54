"""The dependency installer and finder without FreeCAD: which folder, which
pins, which Python, and what the user is told when pip fails."""

import os
import sys
import tomllib
from pathlib import Path

import pytest

from StackMold import deps, installer

ROOT = Path(__file__).resolve().parents[2]


def test_pins_are_pyprojects():
    with open(ROOT / "pyproject.toml", "rb") as f:
        project = tomllib.load(f)["project"]
    assert list(installer.PINNED) == project["dependencies"]
    assert all("==" in p for p in installer.PINNED)
    assert project["requires-python"] == (f">={installer.PYTHON_MIN[0]}.{installer.PYTHON_MIN[1]},"
                                          f"<{installer.PYTHON_MAX[0]}.{installer.PYTHON_MAX[1] + 1}")


def test_package_xml_declares_pythonmin_and_only_resolvable_dependencies():
    import xml.etree.ElementTree as ET
    ns = {"p": "https://wiki.freecad.org/Package_Metadata"}
    root = ET.parse(ROOT / "package.xml").getroot()
    assert root.find("p:pythonmin", ns).text == f"{installer.PYTHON_MIN[0]}.{installer.PYTHON_MIN[1]}"
    wb = root.find("p:content/p:workbench", ns)
    assert wb.find("p:pythonmin", ns).text == root.find("p:pythonmin", ns).text
    declared = [d.text for d in root.iter("{%s}depend" % ns["p"]) if d.get("type") == "python"]
    # The Addon Manager pip-installs a depend by its name, unpinned, and only from
    # its allow-list: OCP would fetch PyPI's unrelated `ocp`; cadquery, svgwrite
    # are not allowed. The pinned set comes from the workbench's own installer.
    assert set(declared) <= {"numpy"}, declared


def test_target_folder_per_freecad_version():
    user = os.path.join("u", "FreeCAD")
    assert installer.additional_packages_dir(user, (0, 20), (3, 11)) == os.path.join(
        user, "AdditionalPythonPackages")
    assert installer.additional_packages_dir(user, (1, 0), (3, 13)) == os.path.join(
        user, "AdditionalPythonPackages", "py313")
    assert installer.additional_packages_dir(user, (1, 1), (3, 11)) == os.path.join(
        user, "AdditionalPythonPackages", "py311")
    assert installer.search_dirs(user, (3, 12)) == [
        os.path.join(user, "AdditionalPythonPackages", "py312"), os.path.join(user, "AdditionalPythonPackages")]


def test_python_range():
    installer.check_python((3, 11, 2))
    installer.check_python((3, 14, 0))
    for old in ((3, 10, 12), (3, 9, 2), (3, 15, 0)):
        with pytest.raises(installer.InstallError, match="need Python 3.11 to 3.14"):
            installer.check_python(old)


def test_find_python_is_the_same_interpreter_not_freecad(tmp_path):
    # sys.executable inside FreeCAD is the freecad binary: it must never be chosen.
    fake = tmp_path / "bin" / "python3"
    fake.parent.mkdir()
    fake.write_text("#!/bin/sh\necho 2 7\n")
    fake.chmod(0o755)
    real = installer.find_python(candidates=[str(fake), sys.executable])
    assert real == sys.executable
    with pytest.raises(installer.InstallError, match="cannot find the python"):
        installer.find_python(home_path=str(tmp_path), base_prefix=str(tmp_path), version=(2, 6))


def test_pip_command_pins_and_targets(tmp_path):
    cmd = installer.pip_command("/x/python3", str(tmp_path))
    assert cmd[:4] == ["/x/python3", "-m", "pip", "install"]
    assert cmd[cmd.index("--target") + 1] == str(tmp_path) and "--upgrade" in cmd
    assert cmd[-len(installer.PINNED):] == list(installer.PINNED)


def test_install_streams_progress_and_explains_failure(tmp_path):
    # A stand-in pip: prints two lines, fails; the result names the folder and the command.
    fake = tmp_path / "python"
    fake.write_text("#!/bin/sh\nif [ \"$3\" = --version ]; then echo pip 1; exit 0; fi\n"
                    "echo Collecting cadquery==2.8.0\necho 'ERROR: No matching distribution' >&2\nexit 1\n")
    fake.chmod(0o755)
    seen = []
    res = installer.install(str(fake), str(tmp_path / "target"), progress=seen.append)
    assert not res.ok and res.returncode == 1
    assert seen == ["Collecting cadquery==2.8.0", "ERROR: No matching distribution"]
    text = res.summary()
    assert "pip failed (exit 1)" in text and str(tmp_path / "target") in text and "--target" in text


def test_ensure_puts_additional_packages_first(tmp_path, monkeypatch):
    user = tmp_path / "FreeCAD"
    versioned = user / "AdditionalPythonPackages" / f"py{sys.version_info[0]}{sys.version_info[1]}"
    for m in deps.REQUIRED:
        (versioned / m).mkdir(parents=True)
        (versioned / m / "__init__.py").write_text("")
    monkeypatch.setattr(deps, "freecad_facts", lambda: (str(user), (1, 0), "/nowhere"))
    monkeypatch.setenv("STACKMOLD_VENV", str(tmp_path / "no-venv"))
    # FreeCAD appends the folder at the end; StackMold's pinned set must win.
    monkeypatch.setattr(sys, "path", list(sys.path) + [str(versioned)])
    deps.ensure()
    assert sys.path[0] == str(versioned) and sys.path.count(str(versioned)) == 1


def test_ensure_names_the_fix_when_nothing_is_found(tmp_path, monkeypatch):
    monkeypatch.setattr(deps, "REQUIRED", ("no_such_module_stackmold",))
    monkeypatch.setattr(deps, "freecad_facts", lambda: (str(tmp_path), (1, 0), "/nowhere"))
    monkeypatch.setenv("STACKMOLD_VENV", str(tmp_path / "no-venv"))
    monkeypatch.setattr(sys, "path", list(sys.path))
    with pytest.raises(ImportError, match="AdditionalPythonPackages.*bootstrap.sh setup"):
        deps.ensure()
