"""First activation of the workbench without its Python packages (an Addon
Manager install): offer to install the pinned set into FreeCAD's own
AdditionalPythonPackages folder, show pip's progress, and say clearly how it
went. Qt through FreeCAD's PySide shim (PySide2 or PySide6); FreeCAD itself
is only asked where its user data folder and its Python are (deps.py)."""

import importlib
import os
import sys

from PySide import QtCore, QtGui

from .. import deps, installer
from .qt_buttons import as_int

TITLE = "StackMold: Python packages"


def _exec(dialog):
    run = getattr(dialog, "exec", None) or getattr(dialog, "exec_")
    return run()


def _freecad_python_candidates():
    try:   # FreeCAD 1.0 and later know their Python
        from freecad.utils import get_python_exe
        exe = get_python_exe()
        return [exe] if exe else []
    except Exception:
        return []


class InstallDialog(QtGui.QDialog):
    """Runs `python -m pip install --target TARGET <pins>` in a QProcess (the
    GUI stays responsive), shows every line pip prints, then the result."""

    def __init__(self, python, target, packages=installer.PINNED, parent=None):
        super().__init__(parent)
        self.setWindowTitle(TITLE)
        self.target = target
        self.command = installer.pip_command(python, target, packages)
        self.ok = None
        lay = QtGui.QVBoxLayout(self)
        self.status = QtGui.QLabel(f"Installing {len(packages)} pinned packages into\n{target}")
        self.status.setWordWrap(True)
        lay.addWidget(self.status)
        self.bar = QtGui.QProgressBar()
        self.bar.setRange(0, 0)          # pip gives no overall percentage: busy until done
        lay.addWidget(self.bar)
        self.log = QtGui.QPlainTextEdit()
        self.log.setReadOnly(True)
        self.log.setMinimumSize(640, 240)
        lay.addWidget(self.log)
        self.button = QtGui.QPushButton("Cancel")
        self.button.clicked.connect(self._button)
        lay.addWidget(self.button)
        self.proc = QtCore.QProcess(self)
        self.proc.setProcessChannelMode(QtCore.QProcess.ProcessChannelMode.MergedChannels)
        env = QtCore.QProcessEnvironment.systemEnvironment()
        for k in ("PYTHONHOME", "PYTHONPATH", "PYTHONSTARTUP"):   # FreeCAD's own, not pip's
            env.remove(k)
        self.proc.setProcessEnvironment(env)
        self.proc.readyReadStandardOutput.connect(self._read)
        self.proc.finished.connect(self._finished)

    def start(self):
        os.makedirs(self.target, exist_ok=True)
        self.log.appendPlainText(" ".join(self.command))
        self.proc.start(self.command[0], self.command[1:])

    def _read(self):
        text = bytes(self.proc.readAllStandardOutput()).decode("utf-8", "replace")
        for line in text.splitlines():
            if line.strip():
                self.log.appendPlainText(line)
                self.status.setText(line[:200])

    def _finished(self, code, _status=None):
        self._read()
        self.bar.setRange(0, 1)
        self.bar.setValue(1)
        self.ok = code == 0
        if self.ok:
            self.status.setText(ready_message(self.target))
        else:
            self.status.setText(f"pip failed (exit {code}); nothing of StackMold changed. The log below says "
                                f"why; you can run the same command in a terminal:\n{' '.join(self.command)}")
        self.button.setText("Close")

    def _button(self):
        if self.ok is None and self.proc.state() != QtCore.QProcess.ProcessState.NotRunning:
            self.proc.kill()
            return
        self.accept()

    def run(self):
        self.start()
        _exec(self)
        return bool(self.ok)


def ready_message(target):
    """After a successful install: ready now, or after a restart when FreeCAD
    had already loaded older versions (of numpy, say) this session."""
    try:
        deps.ensure()
        for name in deps.REQUIRED:
            importlib.import_module(name)
        importlib.import_module("shapely.geometry")
        return f"Installed into {target}. StackMold is ready."
    except Exception as exc:
        return (f"Installed into {target}. Restart FreeCAD to use them "
                f"(this session had already loaded other versions: {type(exc).__name__}: {exc}).")


def offer(parent=None):
    """True when StackMold's packages are importable: already, or installed now."""
    try:
        deps.ensure()
        return True
    except ImportError:
        pass
    missing = deps.missing()
    try:
        installer.check_python(sys.version_info)
        target = deps.install_target()
        facts = deps.freecad_facts()
        python = installer.find_python(home_path=facts[2], candidates=_freecad_python_candidates())
    except installer.InstallError as exc:
        QtGui.QMessageBox.critical(parent, TITLE, f"StackMold needs {', '.join(missing)}, "
                                                  f"but cannot install them: {exc}")
        return False
    yes, no = QtGui.QMessageBox.StandardButton.Yes, QtGui.QMessageBox.StandardButton.No
    answer = QtGui.QMessageBox.question(
        parent, TITLE,
        f"StackMold needs Python packages this FreeCAD does not have: {', '.join(missing)}.\n\n"
        f"Install the versions StackMold is tested with ({', '.join(installer.PINNED)}) into FreeCAD's "
        f"folder for add-on packages,\n{target}\nnow? pip downloads them (a few hundred MB) from PyPI "
        "with FreeCAD's Python; nothing else on your system changes.",
        yes | no, yes)
    if as_int(answer) != as_int(yes):
        QtGui.QMessageBox.information(parent, TITLE, "StackMold stays inactive. Activate the workbench again to "
                                      f"install, or run:\n{' '.join(installer.pip_command(python, target))}")
        return False
    QtGui.QApplication.setOverrideCursor(QtCore.Qt.CursorShape.WaitCursor)
    try:   # a helper venv when FreeCAD's Python has no pip of its own (a few seconds)
        python = installer.pip_python(python)
    except installer.InstallError as exc:
        QtGui.QApplication.restoreOverrideCursor()
        QtGui.QMessageBox.critical(parent, TITLE, str(exc))
        return False
    QtGui.QApplication.restoreOverrideCursor()
    dialog = InstallDialog(python, target, parent=parent)
    return dialog.run() and "ready" in dialog.status.text()
