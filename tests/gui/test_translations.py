"""The workbench's texts are translatable: every command's menu text and
tooltip is marked QT_TRANSLATE_NOOP("StackMold", ...), the template in
resources/translations lists every marked text, and InitGui points
FreeCAD at that folder. (Reads the source: no FreeCAD needed.)"""

import ast
import os
import xml.etree.ElementTree as ET

from StackMold.gui import i18n

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def _command_texts():
    tree = ast.parse(open(os.path.join(ROOT, "StackMold", "gui", "commands.py"), encoding="utf-8").read())
    out = {}
    for cls in (n for n in tree.body if isinstance(n, ast.ClassDef) and n.name != "_Command"):
        for st in cls.body:
            if isinstance(st, ast.Assign) and any(isinstance(t, ast.Name) and t.id in ("menu", "tip")
                                                  for t in st.targets):
                out[(cls.name, st.targets[0].id)] = st.value
    return out


def test_command_texts_are_marked_for_translation():
    texts = _command_texts()
    assert len(texts) >= 20
    unmarked = [k for k, v in texts.items()
                if not (isinstance(v, ast.Call) and getattr(v.func, "id", "") == "QT_TRANSLATE_NOOP"
                        and v.args[0].value == "StackMold" and isinstance(v.args[1].value, str))]
    assert not unmarked, unmarked


def _listed(path):
    root = ET.parse(path).getroot()
    assert root.tag == "TS" and root.find("context/name").text == "StackMold"
    return {m.find("source").text for m in root.iter("message")}


def test_the_template_lists_the_command_texts():
    listed = _listed(i18n.TEMPLATE)
    commands = {v.args[1].value for v in _command_texts().values() if isinstance(v, ast.Call)}
    missing = sorted(commands - listed)
    assert not missing, f"run `python -m StackMold.gui.i18n` to refresh {i18n.TEMPLATE}: {missing[:5]}"


def test_the_generated_template_lists_every_marked_text(tmp_path):
    path = i18n.write_template(str(tmp_path / "StackMold.ts"))
    marked = {t for _f, _l, t in i18n.marked_texts()}
    assert {"New mold from selection", "Export laser files", "Cancel", "Material"} <= marked
    assert _listed(path) == marked


def test_language_path_is_added_at_start_up():
    calls = []

    class Gui:
        def addLanguagePath(self, path):
            calls.append(("path", path))

        def updateLocale(self):
            calls.append(("locale",))
    assert i18n.add_language_path(Gui())
    assert calls == [("path", os.path.join(ROOT, "resources", "translations")), ("locale",)]
    init = open(os.path.join(ROOT, "InitGui.py"), encoding="utf-8").read()
    assert "i18n.add_language_path(Gui)" in init
