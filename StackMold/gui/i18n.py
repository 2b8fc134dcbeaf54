"""Translations of the workbench's texts.

The texts are marked in the source with QT_TRANSLATE_NOOP("StackMold", ...)
(command menu texts and tooltips) or go through `tr` / translate("StackMold",
...) (panel labels, messages); FreeCAD loads the compiled translations
(resources/translations/StackMold_<lang>.qm) once InitGui has added that
folder with FreeCADGui.addLanguagePath.

`write_template()` writes resources/translations/StackMold.ts, the template
translators start from, by reading the marked texts out of the source (no
Qt tool needed):

    python -m StackMold.gui.i18n          # rewrites resources/translations/StackMold.ts
"""

import ast
import os
from xml.sax.saxutils import escape

CONTEXT = "StackMold"
ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
FOLDER = os.path.join(ROOT, "resources", "translations")
TEMPLATE = os.path.join(FOLDER, "StackMold.ts")
_MARKERS = ("QT_TRANSLATE_NOOP", "translate", "tr", "_report")   # _report(title, ...) translates its title


def add_language_path(gui=None):
    """Let FreeCAD find the workbench's translations, in the user's language now."""
    if gui is None:
        import FreeCADGui as gui
    if not os.path.isdir(FOLDER):
        return False
    gui.addLanguagePath(FOLDER)
    update = getattr(gui, "updateLocale", None)
    if update is not None:
        update()
    return True


def _source_files():
    pkg = os.path.join(ROOT, "StackMold", "gui")
    out = [os.path.join(ROOT, "InitGui.py")]
    for name in sorted(os.listdir(pkg)):
        if name.endswith(".py"):
            out.append(os.path.join(pkg, name))
    return out


def marked_texts(paths=None):
    """[(file relative to the repository, line, text)] of every literal text
    marked for translation in the context StackMold, in source order."""
    out = []
    for path in paths or _source_files():
        with open(path, encoding="utf-8") as f:
            tree = ast.parse(f.read(), path)
        for node in ast.walk(tree):
            if not isinstance(node, ast.Call):
                continue
            fn = node.func
            name = fn.id if isinstance(fn, ast.Name) else fn.attr if isinstance(fn, ast.Attribute) else ""
            if name not in _MARKERS:
                continue
            args = node.args
            if (name == "tr" and len(args) == 1) or (name == "_report" and args):
                text = args[0]
            elif name != "tr" and len(args) >= 2 and isinstance(args[0], ast.Constant) and args[0].value == CONTEXT:
                text = args[1]
            else:
                continue
            if isinstance(text, ast.Constant) and isinstance(text.value, str) and text.value:
                out.append((os.path.relpath(path, ROOT), node.lineno, text.value))
    return sorted(out, key=lambda t: (t[0], t[1]))


def template(texts):
    """The .ts file (Qt Linguist) of the texts, untranslated."""
    lines = ['<?xml version="1.0" encoding="utf-8"?>', "<!DOCTYPE TS>", '<TS version="2.1">',
             "<context>", f"    <name>{CONTEXT}</name>"]
    seen = set()
    for path, line, text in texts:
        if text in seen:
            continue
        seen.add(text)
        lines += ["    <message>", f'        <location filename="../../{escape(path)}"/>',
                  f"        <source>{escape(text)}</source>",
                  '        <translation type="unfinished"></translation>', "    </message>"]
    lines += ["</context>", "</TS>", ""]
    return "\n".join(lines)


def write_template(path=TEMPLATE):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    tmp = path + ".tmp"
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(template(marked_texts()))
    os.replace(tmp, path)
    return path


if __name__ == "__main__":
    print(write_template())
