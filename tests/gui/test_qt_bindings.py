"""The task panels' button logic (StackMold/gui/qt_buttons.py) under both Qt
bindings, with real QDialogButtonBox widgets on Qt's offscreen platform:

- PySide2, through FreeCAD's own `PySide` shim (FreeCAD 0.20/1.0 on Debian);
- PySide6 (FreeCAD 1.1's official builds), pip-installed once into a
  throw-away environment under the system temp folder, through a shim laid
  out like FreeCAD 1.1's (PySide.QtGui = PySide6.QtGui + PySide6.QtWidgets).

Under PySide6, int(QDialogButtonBox.Ok | ...) raises TypeError; the panels
must hand FreeCAD plain ints all the same. The dependency install dialog
(StackMold/gui/install_dialog.py) runs under both too, with a stand-in pip. Never skipped: if pip cannot
install PySide6 the test fails with pip's message.
"""

import json
import os
import subprocess
import sys
import tempfile

import pytest

import freecad_env

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
PYSIDE6 = "PySide6-Essentials==6.12.1"
VENV = os.path.join(tempfile.gettempdir(), "stackmold-pyside6-6.12.1")

# Runs in the other interpreter; prints one JSON line.
CHILD = r"""
import json, sys
from StackMold.gui import qt_buttons as qb
B = qb._button_box()
app_mod = sys.modules[B.__module__.split(".")[0] + ".QtWidgets"]
app = app_mod.QApplication.instance() or app_mod.QApplication([])
out = {"binding": B.__module__}
try:
    int(B.Ok | B.Apply | B.Cancel)
    out["plain_int_raises"] = False
except TypeError:
    out["plain_int_raises"] = True

NAMES = ("Ok", "Apply", "Cancel", "Close", "Save", "Discard", "Help", "Reset")

def shown(panel):
    # What FreeCAD's task dialog does: a button box from the int, and clicked(int).
    value = panel.getStandardButtons()
    assert type(value) is int, type(value)
    box = B()
    try:
        box.setStandardButtons(B.StandardButton(value))
    except TypeError:
        box.setStandardButtons(B.StandardButtons(value))
    box.clicked.connect(lambda b: panel.clicked(qb.as_int(box.standardButton(b))))
    names = sorted(n for b in box.buttons() for n in NAMES if qb.is_button(box.standardButton(b), n))
    return box, names

class Planner(qb.OkApplyCancel):
    def __init__(self):
        self.applied = []
    def apply(self):
        self.applied.append(self.pressing)

p = Planner()
box, out["planner"] = shown(p)
for b in box.buttons():
    p.pressing = [n for n in NAMES if qb.is_button(box.standardButton(b), n)][0]
    b.click()
out["planner_applied"] = p.applied

class Player(qb.CloseOnly):
    def clicked(self, value):
        pass

box, out["player"] = shown(Player())
print("RESULT " + json.dumps(out))
"""


# The install dialog's progress and result, with a stand-in pip (no network).
DIALOG_CHILD = r"""
import json, os, sys
from PySide import QtCore, QtGui
app = QtGui.QApplication.instance() or QtGui.QApplication([])
from StackMold.gui import install_dialog
out = {}
for name in ("good", "bad"):
    dlg = install_dialog.InstallDialog(os.path.join(sys.argv[1], name), os.path.join(sys.argv[1], "t-" + name))
    loop = QtCore.QEventLoop()
    dlg.proc.finished.connect(lambda *a: QtCore.QTimer.singleShot(0, loop.quit))
    QtCore.QTimer.singleShot(60000, loop.quit)
    dlg.start()
    (getattr(loop, "exec", None) or loop.exec_)()
    out[name] = {"ok": dlg.ok, "status": dlg.status.text(), "log": dlg.log.toPlainText(),
                 "button": dlg.button.text(), "bar": [dlg.bar.value(), dlg.bar.maximum()]}
print("RESULT " + json.dumps(out))
"""


# The recompute's progress dialog (StackMold/gui/progress_dialog.py): shown,
# counting, and Cancel (pressed by a QTimer) makes the next report say stop.
PROGRESS_CHILD = r"""
import json, sys, types
from PySide import QtCore, QtGui
app = QtGui.QApplication.instance() or QtGui.QApplication([])
sys.modules["FreeCADGui"] = types.SimpleNamespace(getMainWindow=lambda: None)
from StackMold.gui import progress_dialog as pd
d = pd.RecomputeDialog()
d.delay = d.every = 0
out = {}
d.stage("slicing", 4)
out["first"] = d.report(1, "left half")
dlg = d.dlg
out["shown"] = dlg is not None and dlg.isVisible()
out["label"], out["bar"] = dlg.labelText(), [dlg.value(), dlg.maximum()]
out["modal"] = dlg.windowModality() == QtCore.Qt.ApplicationModal
def press():
    [b for b in dlg.findChildren(QtGui.QPushButton) if b.isVisible()][0].click()
QtCore.QTimer.singleShot(0, press)
out["after_cancel"] = d.report(2)
out["later"] = d.report(3)
d.stage("planning")
out["busy"] = dlg.maximum()
d.close()
out["closed"] = d.dlg is None
print("RESULT " + json.dumps(out))
"""


def _check_progress(res):
    assert res["first"] is True and res["shown"] and res["modal"]
    assert res["label"].startswith("StackMold: Slicing 1/4") and "left half" in res["label"]
    assert res["bar"] == [1, 4]
    assert res["after_cancel"] is False and res["later"] is False
    assert res["busy"] == 0 and res["closed"]


@pytest.mark.slow
def test_recompute_progress_cancel_under_pyside6(tmp_path):
    _check_progress(_run(_pyside6_python(), [_pyside6_shim(tmp_path)], PROGRESS_CHILD))


def test_recompute_progress_cancel_under_freecads_pyside2():
    info = freecad_env.probe()
    _check_progress(_run(info["python"], [info["ext"]], PROGRESS_CHILD))


def _fake_pips(folder):
    for name, rc in (("good", 0), ("bad", 3)):
        f = folder / name
        f.write_text("#!/bin/sh\necho Collecting cadquery==2.8.0\necho Downloading cadquery-2.8.0.whl\n"
                     + ("echo Successfully installed cadquery-2.8.0\n" if rc == 0 else
                        "echo 'ERROR: No matching distribution found for cadquery==2.8.0' >&2\n")
                     + f"exit {rc}\n")
        f.chmod(0o755)


def _check_dialog(res):
    good, bad = res["good"], res["bad"]
    assert good["ok"] is True and bad["ok"] is False
    for r in (good, bad):
        assert "--target" in r["log"] and "Collecting cadquery==2.8.0" in r["log"]    # progress shown
        assert r["button"] == "Close" and r["bar"] == [1, 1]
    assert good["status"].startswith("Installed into") and "t-good" in good["status"]
    assert "pip failed (exit 3)" in bad["status"] and "ERROR: No matching distribution" in bad["log"]


def _run(python, pythonpath, child=None, args=()):
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "QT_"))}
    env.update(QT_QPA_PLATFORM="offscreen", PYTHONPATH=os.pathsep.join([ROOT] + pythonpath),
               PYTHONNOUSERSITE="1")
    proc = subprocess.run([python, "-c", child or CHILD, *args], env=env, capture_output=True, text=True,
                          timeout=300)
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT ")]
    assert proc.returncode == 0 and lines, f"exit {proc.returncode}:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    return json.loads(lines[-1][len("RESULT "):])


def _check(res):
    assert res["planner"] == ["Apply", "Cancel", "Ok"]
    assert res["planner_applied"] == ["Apply"]     # Ok and Cancel are FreeCAD's accept()/reject()
    assert res["player"] == ["Close"]


def _pyside6_python():
    py = os.path.join(VENV, "bin", "python")
    ok = os.path.exists(py) and subprocess.run([py, "-c", "import PySide6.QtWidgets"],
                                               capture_output=True).returncode == 0
    if not ok:
        made = subprocess.run([sys.executable, "-m", "venv", "--clear", VENV], capture_output=True, text=True)
        assert made.returncode == 0, f"cannot make {VENV}: {made.stderr[-2000:]}"
        pip = subprocess.run([py, "-m", "pip", "install", "-q", "--disable-pip-version-check", PYSIDE6],
                             capture_output=True, text=True, timeout=1800)
        if pip.returncode != 0:
            pytest.fail(f"pip could not install {PYSIDE6} into {VENV}:\n{pip.stderr[-3000:]}", pytrace=False)
    return py


def _pyside6_shim(tmp_path):
    # FreeCAD 1.1's shim: PySide.QtGui holds PySide6's QtGui and QtWidgets classes.
    shim = tmp_path / "shim" / "PySide"
    shim.mkdir(parents=True)
    (shim / "__init__.py").write_text("from PySide6 import __version__\n")
    (shim / "QtCore.py").write_text("from PySide6.QtCore import *\n")
    (shim / "QtGui.py").write_text("from PySide6.QtGui import *\nfrom PySide6.QtWidgets import *\n")
    return str(tmp_path / "shim")


@pytest.mark.slow
def test_task_panel_buttons_under_pyside6(tmp_path):
    res = _run(_pyside6_python(), [_pyside6_shim(tmp_path)])
    assert res["binding"].startswith("PySide6.")
    assert res["plain_int_raises"]     # the bug this guards against
    _check(res)


def test_task_panel_buttons_under_freecads_pyside2():
    info = freecad_env.probe()
    res = _run(info["python"], [info["ext"], info["lib"]])
    assert res["binding"].startswith("PySide2.")
    _check(res)


@pytest.mark.slow
def test_install_dialog_progress_and_result_under_pyside6(tmp_path):
    _fake_pips(tmp_path)
    _check_dialog(_run(_pyside6_python(), [_pyside6_shim(tmp_path)], DIALOG_CHILD, [str(tmp_path)]))


def test_install_dialog_progress_and_result_under_freecads_pyside2(tmp_path):
    _fake_pips(tmp_path)
    info = freecad_env.probe()
    # No FreeCAD lib on the path: the dialog needs only Qt (and says "restart" when deps stay missing).
    _check_dialog(_run(info["python"], [info["ext"]], DIALOG_CHILD, [str(tmp_path)]))
