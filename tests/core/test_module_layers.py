"""The facade sits on top: core.pipeline strings the stages together, and
no stage imports it back (a cycle that made the value types depend on the
facade). Value types live in core.options."""

import ast
from pathlib import Path

CORE = Path(__file__).resolve().parents[2] / "StackMold" / "core"
# modules that drive whole builds and may use the facade
DRIVERS = {"pipeline.py", "orient.py"}


def _imports(path):
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            mod = node.module or ""
            names = [a.name for a in node.names]
            yield mod, names, node.level
        elif isinstance(node, ast.Import):
            for a in node.names:
                yield a.name, [], 0


def test_no_stage_imports_the_facade():
    bad = []
    for f in sorted(CORE.rglob("*.py")):
        if f.name in DRIVERS and f.parent == CORE:
            continue
        for mod, names, level in _imports(f):
            if mod.endswith("pipeline") or (level and mod == "" and "pipeline" in names):
                bad.append(str(f.relative_to(CORE)))
    assert bad == []


def test_the_facade_still_names_the_value_types():
    from StackMold.core import options, pipeline
    for name in ("Options", "PartSpec", "Brush", "ComponentSpec", "BrepText"):
        assert getattr(pipeline, name) is getattr(options, name)
